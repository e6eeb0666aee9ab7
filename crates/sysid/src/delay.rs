//! Pure time delays of the inputs (issue 17): the logged value of an input acts on the
//! aircraft a delay tau later (surface-position sensors, AHRS filters, a command that reaches
//! the surface after the servo's dead time), and a fit that ignores tau biases the damping
//! and control derivatives. Each input's tau is a parameter of the output-error fit, estimated
//! with its Cramer-Rao standard error where the data identify it, and otherwise held at 0.
//!
//! The delayed input over sample interval k is the interval value (see [`crate::inputs`])
//! tau earlier, interpolated between samples (a fractional delay): with s = tau / dt = m + f,
//!
//! $$ u_\tau[k] = (1 - f)\,u[k - m] + f\,u[k - m - 1] $$
//!
//! which is exact for a command held between samples. The output sensitivity to tau_j is the
//! model's response to d u_tau / d tau_j = (u[k - m - 1] - u[k - m]) / dt through B's column
//! j, so tau joins the Gauss-Newton iteration as one more column of S. From the fit at the
//! starting delays, Gauss-Newton steps of every parameter and delay together (the joint
//! information matrix, R held; halved until the maximum-likelihood cost falls) run until the
//! delay step is below 5% of its standard error; then the output-error fit of the other
//! parameters converges at the final delays (where no step improved on the fit it started
//! from, that fit is kept as it was). The standard errors of every parameter then
//! come from the joint information matrix, corrected for coloured residuals like the rest
//! ([`crate::crb`]).

use crate::crb::{
    ParameterPass, coloured_std, coloured_std_of, pseudo_inverse, pseudo_inverse_blocked,
};
use crate::discretise::discretise;
use crate::oe::fit_deferred;
use crate::sensitivity::{
    Evaluation, Propagator, cost, evaluate, ml_cost, r_from_rss, transposed_view,
};
use crate::{Maneuver, OeConfig, OeError, OeResult, Parameters, Silent, Structure};
use nalgebra::{DMatrix, DVector};

/// Upper end of the delays searched [s]: real chains lag 10-100 ms.
pub const MAX_SEARCH_DELAY_S: f64 = 0.25;

/// Delay steps below this fraction of their standard error end the iteration.
const STEP_OVER_STD_TOL: f64 = 0.05;

/// Most delay steps, each followed by a refit of the other parameters.
const MAX_DELAY_STEPS: usize = 12;

/// How the inputs' delays are treated.
#[derive(Clone, Debug, Default, PartialEq)]
pub enum DelayChoice {
    /// Each input's delay estimated where the data identify it, otherwise held at 0.
    #[default]
    Auto,
    /// Every delay held at 0 (unless given).
    Off,
}

/// What the fit concluded about one input's delay.
#[derive(Clone, Debug, PartialEq)]
pub enum DelayStatus {
    /// Estimated: `std_s` is its standard error.
    Estimated,
    /// Held at 0: the data place it only to `std_s`, more than half a sample interval.
    NotIdentifiable,
    /// Held at 0: the estimate lies within two standard errors of 0 (or below it).
    NotSignificant {
        /// The free estimate [s].
        estimate_s: f64,
    },
    /// Held at the value the user gave.
    Given,
    /// Delays turned off (`--input-delay none`).
    Off,
}

/// One input's delay in a fit.
#[derive(Clone, Debug, PartialEq)]
pub struct DelayEstimate {
    /// The input (flight-log column).
    pub input: String,
    /// The delay the model carries [s].
    pub delay_s: f64,
    /// Its standard error [s], or for a delay held at 0 the standard error it would have had
    /// (0 where none was computed: given or off).
    pub std_s: f64,
    /// How it was reached.
    pub status: DelayStatus,
}

impl std::fmt::Display for DelayEstimate {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let ms = |s: f64| 1e3 * s;
        match &self.status {
            DelayStatus::Estimated => write!(
                f,
                "{}: delay {:.1} +- {:.1} ms (estimated)",
                self.input,
                ms(self.delay_s),
                ms(self.std_s)
            ),
            DelayStatus::NotIdentifiable => write!(
                f,
                "{}: delay held at 0: the data place it only to +- {:.1} ms, more than half a sample",
                self.input,
                ms(self.std_s)
            ),
            DelayStatus::NotSignificant { estimate_s } => write!(
                f,
                "{}: delay held at 0: estimated {:.1} +- {:.1} ms, not distinguishable from 0",
                self.input,
                ms(*estimate_s),
                ms(self.std_s)
            ),
            DelayStatus::Given => write!(
                f,
                "{}: delay {:.1} ms (given)",
                self.input,
                ms(self.delay_s)
            ),
            DelayStatus::Off => write!(f, "{}: delay 0 (delays off)", self.input),
        }
    }
}

/// `x` at interval `k` delayed by `s` samples (fractional), indices clamped to the record.
pub(crate) fn delayed(x: &[f64], k: usize, s: f64) -> f64 {
    let (m, f) = split(s);
    (1.0 - f) * at(x, k as isize - m) + f * at(x, k as isize - m - 1)
}

/// d [`delayed`] / ds (the right derivative at whole samples).
pub(crate) fn delayed_rate(x: &[f64], k: usize, s: f64) -> f64 {
    let (m, _) = split(s);
    at(x, k as isize - m - 1) - at(x, k as isize - m)
}

fn split(s: f64) -> (isize, f64) {
    let m = s.floor();
    (m as isize, s - m)
}

fn at(x: &[f64], i: isize) -> f64 {
    x[i.clamp(0, x.len() as isize - 1) as usize]
}

/// The data a delay fit needs beyond the maneuvers: each flight's interval input values
/// (perturbations from trim) over the whole record, so that a delayed maneuver reaches
/// before its own first sample, and where each maneuver starts.
pub(crate) struct DelayData<'a> {
    /// The fit's structure (its first `n_inputs` inputs are the delayed ones).
    pub(crate) structure: &'a Structure,
    /// `[flight][input][sample]` interval values, perturbations from trim.
    pub(crate) histories: &'a [Vec<Vec<f64>>],
    /// The same at the sample instants ([`Maneuver::u_direct`]).
    pub(crate) sample_histories: &'a [Vec<Vec<f64>>],
    /// Per maneuver: its flight and its first sample in that flight.
    pub(crate) starts: &'a [(usize, usize)],
    /// Number of real (delayed) inputs.
    pub(crate) n_inputs: usize,
}

impl DelayData<'_> {
    /// Writes the inputs delayed by `delays_s` into the maneuvers' first `n_inputs` columns.
    pub(crate) fn apply(&self, maneuvers: &mut [Maneuver], delays_s: &[f64]) {
        for (man, &(f, start)) in maneuvers.iter_mut().zip(self.starts) {
            let dt = man.dt_s;
            for (j, &tau) in delays_s.iter().enumerate().take(self.n_inputs) {
                let (history, samples) = (&self.histories[f][j], &self.sample_histories[f][j]);
                for k in 0..man.u.nrows() {
                    man.u[(k, j)] = delayed(history, start + k, tau / dt);
                    man.u_direct[(k, j)] = delayed(samples, start + k, tau / dt);
                }
            }
        }
    }

    /// Per maneuver, the outputs' sensitivities to the delays of `which`, weighted by
    /// R^-1/2, in the layout of [`crate::sensitivity::WeightedPass::rows_t`].
    fn sensitivities(
        &self,
        p: &Parameters,
        maneuvers: &[Maneuver],
        delays_s: &[f64],
        which: &[usize],
        r: &DVector<f64>,
    ) -> Vec<DMatrix<f64>> {
        let st = self.structure;
        let (n, n_out) = (st.n(), st.n_out());
        let w_sqrt = DVector::from_fn(r.len(), |i, _| {
            if st.is_measured(i) {
                1.0 / r[i].sqrt()
            } else {
                0.0
            }
        });
        maneuvers
            .iter()
            .zip(self.starts)
            .map(|(man, &(f, start))| {
                let dt = man.dt_s;
                let d = discretise(&p.a, &p.b, &DVector::zeros(n), dt);
                let len = man.u.nrows();
                let mut s = DMatrix::zeros(which.len(), len * n_out);
                let extras: Vec<(DVector<f64>, DVector<f64>)> = st
                    .extra_outputs
                    .iter()
                    .map(|out| (out.c_row(&p.a), out.d_row(&p.b)))
                    .collect();
                for (e, &j) in which.iter().enumerate() {
                    let (history, samples) = (&self.histories[f][j], &self.sample_histories[f][j]);
                    let gamma = d.gamma.column(j);
                    let mut x = DVector::zeros(n);
                    let mut x_next = DVector::zeros(n);
                    for k in 0..len {
                        let du = delayed_rate(history, start + k, delays_s[j] / dt) / dt;
                        let du_direct = delayed_rate(samples, start + k, delays_s[j] / dt) / dt;
                        for i in 0..n {
                            s[(e, k * n_out + i)] = w_sqrt[i] * x[i];
                        }
                        for (q, (c, d)) in extras.iter().enumerate() {
                            let y = c.dot(&x) + d[j] * du_direct;
                            s[(e, k * n_out + n + q)] = w_sqrt[n + q] * y;
                        }
                        // x <- Phi x + gamma du, in place.
                        x_next.gemv(1.0, &d.phi, &x, 0.0);
                        x_next.axpy(du, &gamma, 1.0);
                        std::mem::swap(&mut x, &mut x_next);
                    }
                }
                s
            })
            .collect()
    }
}

/// The index in [`Joint`]'s order of the fit's parameter `i`, with `q` delays after the
/// `n_shared` shared ones.
fn joint_index(i: usize, n_shared: usize, q: usize) -> usize {
    if i < n_shared { i } else { i + q }
}

/// The joint information of the fit's parameters and the delays of `which`, ordered
/// [shared A and B, the delays, per-maneuver parameters], with its gradient, from an
/// evaluation of the fit and the delays' sensitivities.
struct Joint {
    information: DMatrix<f64>,
    gradient: DVector<f64>,
    /// Per maneuver: the weighted sensitivities to the delays, in the layout of the
    /// evaluation's passes.
    delay_rows_t: Vec<DMatrix<f64>>,
    /// Per maneuver: the joint index of each local parameter, the delays last.
    locals: Vec<Vec<usize>>,
}

/// The evaluation at the fit `oe`'s parameters and R.
pub(crate) fn evaluate_at(
    st: &Structure,
    oe: &OeResult,
    maneuvers: &[Maneuver],
) -> Result<Evaluation, OeError> {
    evaluate(st, &oe.params, maneuvers, &oe.r_hat)
        .map_err(|why| OeError::Diverged { iteration: 0, why })
}

/// [`Joint`] from the evaluation `ev` at the fit `oe` (its parameters and R, the maneuvers
/// carrying the inputs at `delays_s`).
fn joint(
    data: &DelayData<'_>,
    ev: &Evaluation,
    oe: &OeResult,
    maneuvers: &[Maneuver],
    delays_s: &[f64],
    which: &[usize],
) -> Joint {
    let st = data.structure;
    let (n_shared, q) = (st.n_shared(), which.len());
    let n_theta = ev.information.nrows();
    let to_joint = |i: usize| joint_index(i, n_shared, q);
    let mut information = DMatrix::zeros(n_theta + q, n_theta + q);
    let mut gradient = DVector::zeros(n_theta + q);
    for i in 0..n_theta {
        gradient[to_joint(i)] = ev.gradient[i];
        for j in 0..n_theta {
            information[(to_joint(i), to_joint(j))] = ev.information[(i, j)];
        }
    }
    let delay_rows_t = data.sensitivities(&oe.params, maneuvers, delays_s, which, &oe.r_hat);
    let mut locals = Vec::with_capacity(maneuvers.len());
    for (k, (pass, s)) in ev.passes.iter().zip(&delay_rows_t).enumerate() {
        let local: Vec<usize> = Propagator::local(st, k)
            .into_iter()
            .map(to_joint)
            .chain(n_shared..n_shared + q)
            .collect();
        let tau_tau = s * transposed_view(s);
        let theta_tau = &pass.rows_t * transposed_view(s);
        let g_tau = s * &pass.residual;
        let n_local = pass.rows_t.nrows();
        for e in 0..q {
            gradient[n_shared + e] += g_tau[e];
            for e2 in 0..q {
                information[(n_shared + e, n_shared + e2)] += tau_tau[(e, e2)];
            }
            for a in 0..n_local {
                let g = local[a];
                information[(g, n_shared + e)] += theta_tau[(a, e)];
                information[(n_shared + e, g)] += theta_tau[(a, e)];
            }
        }
        locals.push(local);
    }
    Joint {
        information,
        gradient,
        delay_rows_t,
        locals,
    }
}

impl Joint {
    /// The inverse of the joint information, and the delays' coloured-residual standard
    /// errors [s] from it (by projection), with `ev` the evaluation the joint came from.
    fn delay_std_s(
        &self,
        st: &Structure,
        ev: &Evaluation,
        cutoff: f64,
    ) -> (DMatrix<f64>, Vec<f64>) {
        let (inv, _) = pseudo_inverse(&self.information, cutoff);
        let n_shared = st.n_shared();
        let q = self.information.nrows() - ev.information.nrows();
        let delays: Vec<usize> = (n_shared..n_shared + q).collect();
        let std_s = coloured_std_of(st.n_out(), &self.passes(st.n_out(), ev), &inv, &delays);
        (inv, std_s)
    }

    /// The passes over the joint parameters, with `ev` the evaluation the joint came from.
    fn passes<'a>(&'a self, n_out: usize, ev: &'a Evaluation) -> Vec<ParameterPass<'a>> {
        ev.passes
            .iter()
            .zip(&self.delay_rows_t)
            .zip(&self.locals)
            .map(|((pass, delay_rows_t), local)| {
                ParameterPass::new(n_out, pass, Some(delay_rows_t), local.clone())
            })
            .collect()
    }
}

/// `refit`, started from `before`'s parameters, with the iterations and cost history of both.
fn continued(before: OeResult, mut refit: OeResult) -> OeResult {
    refit.iterations += before.iterations;
    let mut history = before.cost_history;
    history.append(&mut refit.cost_history);
    refit.cost_history = history;
    refit
}

/// The standard errors [s] of the delays of `which` at the fit `oe` (`ev` its evaluation)
/// and the delays `delays_s`, coloured-residual corrected, as [`fit_delays`] reports them:
/// how well the data place each, before it is estimated.
pub(crate) fn delay_std_s(
    data: &DelayData<'_>,
    ev: &Evaluation,
    oe: &OeResult,
    maneuvers: &[Maneuver],
    delays_s: &[f64],
    which: &[usize],
    cfg: &OeConfig,
) -> Vec<f64> {
    joint(data, ev, oe, maneuvers, delays_s, which)
        .delay_std_s(data.structure, ev, cfg.svd_cutoff)
        .1
}

/// The result of [`fit_delays`].
pub(crate) struct DelayFit {
    /// The output-error fit at the final delays, its standard errors not yet formed
    /// ([`Self::with_standard_errors`]).
    pub(crate) oe: OeResult,
    /// Every input's delay [s] (those not in `which` as given).
    pub(crate) delays_s: Vec<f64>,
    /// Standard errors of the delays of `which` [s], in that order, coloured-residual
    /// corrected.
    pub(crate) std_s: Vec<f64>,
    /// The joint information at the final fit and delays, and its inverse.
    joint: Joint,
    joint_inv: DMatrix<f64>,
    /// The evaluation the joint information came from: the refit's, or none where the fit
    /// is the converged one [`fit_delays`] was given with its evaluation.
    evaluation: Option<Evaluation>,
}

impl DelayFit {
    /// The fit with the standard errors of all its parameters from the joint information,
    /// coloured-residual corrected and white, in the fit's own order; `converged` is the
    /// evaluation [`fit_delays`] was given, if it was.
    pub(crate) fn with_standard_errors(
        self,
        n_out: usize,
        n_shared: usize,
        converged: Option<&Evaluation>,
    ) -> OeResult {
        let q = self.std_s.len();
        let from_joint = |i: usize| joint_index(i, n_shared, q);
        let Some(ev) = self.evaluation.as_ref().or(converged) else {
            unreachable!("a delay fit without a refit starts from a converged evaluation")
        };
        let coloured = coloured_std(n_out, &self.joint.passes(n_out, ev), &self.joint_inv);
        let mut oe = self.oe;
        let n_theta = oe.theta.len();
        oe.theta_std = DVector::from_fn(n_theta, |i, _| coloured[from_joint(i)]);
        oe.theta_std_white = DVector::from_fn(n_theta, |i, _| {
            self.joint_inv[(from_joint(i), from_joint(i))]
                .max(0.0)
                .sqrt()
        });
        oe
    }
}

/// Estimates the delays of the inputs `which`, starting from `delays_s` (the others are held
/// at their values there) and from the fit `oe` made at those delays; `maneuvers` end
/// carrying the inputs at the final delays. `converged` is the evaluation at `oe` where `oe`
/// is a converged fit at these delays (as it comes from the fit without them): where no
/// joint step improves on it, it is the fit at the final delays, with no refit.
///
/// # Errors
/// An output-error failure of one of the refits.
pub(crate) fn fit_delays(
    data: &DelayData<'_>,
    maneuvers: &mut [Maneuver],
    mut oe: OeResult,
    converged: Option<&Evaluation>,
    mut delays_s: Vec<f64>,
    which: &[usize],
    cfg: &OeConfig,
) -> Result<DelayFit, OeError> {
    let st = data.structure;
    let (n_shared, q) = (st.n_shared(), which.len());
    let n_total: usize = maneuvers.iter().map(|m| m.z.nrows()).sum();
    let from_joint = |i: usize| joint_index(i, n_shared, q);
    // The joint information at `oe` while it is still the converged fit that came in.
    let mut unmoved = None;
    // The evaluation at `oe` where the iteration stops on one after a step of its own (so
    // that `oe`'s R is the one from the residuals there, not one from other delays): the
    // refit's first.
    let mut at_stop = None;
    let mut stepped = false;
    for step_index in 0..MAX_DELAY_STEPS {
        let own = match (step_index, converged) {
            (0, Some(_)) => None,
            _ => Some(evaluate_at(st, &oe, maneuvers)?),
        };
        let Some(ev) = own.as_ref().or(converged) else {
            unreachable!("the caller's evaluation serves only the first step")
        };
        let j = joint(data, ev, &oe, maneuvers, &delays_s, which);
        // The Gauss-Newton step of every parameter and delay together, from the joint
        // information (R held, as in the output-error iteration's held candidate).
        let (inv, _) = pseudo_inverse_blocked(
            &j.information,
            n_shared + q,
            st.n_per_maneuver(),
            cfg.svd_cutoff,
        );
        let step = &inv * &j.gradient;
        let small = (0..q).all(|e| {
            let k = n_shared + e;
            step[k].abs() <= STEP_OVER_STD_TOL * inv[(k, k)].max(0.0).sqrt().max(f64::MIN_POSITIVE)
        });
        // A step along it, halved until the maximum-likelihood cost falls; the maneuvers
        // back at the current delays where none does.
        let accepted = !small && {
            let cost_before = ml_cost(&oe.r_hat, n_total);
            let mut accepted = false;
            let mut scale = 1.0;
            for _ in 0..4 {
                let mut trial_delays = delays_s.clone();
                for (e, &i) in which.iter().enumerate() {
                    trial_delays[i] =
                        (delays_s[i] + scale * step[n_shared + e]).clamp(0.0, MAX_SEARCH_DELAY_S);
                }
                let trial_theta = DVector::from_fn(oe.theta.len(), |i, _| {
                    oe.theta[i] + scale * step[from_joint(i)]
                });
                let mut trial = oe.params.clone();
                st.unpack(&trial_theta, &mut trial);
                data.apply(maneuvers, &trial_delays);
                if let Ok((_, rss)) = cost(st, &trial, maneuvers, &oe.r_hat) {
                    let r = r_from_rss(st, &rss, n_total);
                    let ml = ml_cost(&r, n_total);
                    if ml <= cost_before {
                        oe.params = trial;
                        oe.theta = trial_theta;
                        oe.r_hat = r;
                        oe.cost_history.push(ml);
                        oe.iterations += 1;
                        delays_s = trial_delays;
                        accepted = true;
                        break;
                    }
                }
                scale *= 0.5;
            }
            if !accepted {
                data.apply(maneuvers, &delays_s);
            }
            accepted
        };
        if !accepted {
            if step_index == 0 && converged.is_some() {
                unmoved = Some(j);
            }
            at_stop = own.filter(|_| stepped);
            break;
        }
        stepped = true;
    }
    let (joint_at_end, evaluation) = match unmoved {
        // No step from the converged fit: it is the fit at these delays.
        Some(j) => (j, None),
        None => {
            // The other parameters converged at the final delays, by the fit's own test (R
            // re-estimated, the step under its tolerance in standard errors); its own
            // standard errors are not formed, they come from the joint information at its
            // evaluation.
            // (From the evaluation the iteration stopped on, where it has one: its R is the
            // one from the residuals there, as the refit's own start would be.)
            let refit = fit_deferred(st, &oe.params, maneuvers, cfg, &mut Silent, at_stop)?;
            oe = continued(oe, refit.result);
            let j = joint(data, &refit.evaluation, &oe, maneuvers, &delays_s, which);
            (j, Some(refit.evaluation))
        }
    };
    let Some(ev) = evaluation.as_ref().or(converged) else {
        unreachable!("no refit only from a converged evaluation")
    };
    let (joint_inv, std_s) = joint_at_end.delay_std_s(st, ev, cfg.svd_cutoff);
    Ok(DelayFit {
        oe,
        delays_s,
        std_s,
        joint: joint_at_end,
        joint_inv,
        evaluation,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A held step delayed by 1.5 samples is half way up over the interval one sample after
    /// the step and whole the next; its rate in s is the step itself there.
    #[test]
    fn a_fractional_delay_interpolates_between_samples() {
        let close = |a: f64, b: f64| (a - b).abs() < 1e-15;
        let step = [0.0, 0.0, 0.0, 1.0, 1.0, 1.0, 1.0];
        let shifted: Vec<f64> = (0..step.len()).map(|k| delayed(&step, k, 1.5)).collect();
        let expected = [0.0, 0.0, 0.0, 0.0, 0.5, 1.0, 1.0];
        assert!(
            shifted.iter().zip(expected).all(|(a, b)| close(*a, b)),
            "{shifted:?}"
        );
        assert!(close(delayed_rate(&step, 4, 1.5), -1.0));
        assert!(close(delayed_rate(&step, 6, 1.5), 0.0));
        // Whole samples shift exactly; before the record the first sample holds.
        assert!(close(delayed(&step, 3, 2.0), 0.0));
        assert!(close(delayed(&step, 5, 2.0), 1.0));
        assert!(close(delayed(&[5.0, 6.0], 0, 3.0), 5.0));
        // The rate is the derivative of the interpolation within a sample.
        let h = 1e-6;
        let fd = (delayed(&step, 4, 1.3 + h) - delayed(&step, 4, 1.3 - h)) / (2.0 * h);
        assert!((fd - delayed_rate(&step, 4, 1.3)).abs() < 1e-9);
    }
}
