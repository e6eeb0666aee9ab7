//! The output-error Gauss-Newton iteration with analytic sensitivities.
#![allow(non_snake_case)]

use crate::crb::{coloured_residual_std, crb_std, pseudo_inverse_blocked, singular};
use crate::sensitivity::{Evaluation, cost, evaluate, ml_cost, r_from_rss, residual_covariance};
pub use crate::sensitivity::{simulate, simulate_outputs};
use crate::{OeError, Parameters, Structure};
use nalgebra::{DMatrix, DVector};

/// One maneuver: inputs and measured outputs (the states) at a fixed sample interval.
#[derive(Clone, Debug, PartialEq)]
pub struct Maneuver {
    /// Sample interval [s].
    pub dt_s: f64,
    /// Inputs, N x m (perturbations from trim), held over each interval.
    pub u: DMatrix<f64>,
    /// Measured outputs z, N x n (perturbations from trim).
    pub z: DMatrix<f64>,
    /// Inputs at the sample instants, N x m, for an output's direct feedthrough
    /// y(t_k) = C x(t_k) + D u(t_k) (an accelerometer): `u` itself for an input held
    /// between samples, the sample for one taken over its interval at the mean of its ends.
    pub u_direct: DMatrix<f64>,
}

impl Maneuver {
    /// A maneuver whose inputs are held between samples (`u_direct` = `u`).
    pub fn held(dt_s: f64, u: DMatrix<f64>, z: DMatrix<f64>) -> Self {
        Self {
            dt_s,
            u_direct: u.clone(),
            u,
            z,
        }
    }
}

/// Iteration settings.
#[derive(Clone, Debug, PartialEq)]
pub struct OeConfig {
    /// Iteration limit.
    pub max_iterations: usize,
    /// Converged when the relative cost change is below this...
    pub cost_rel_tol: f64,
    /// ... and the Gauss-Newton step would move every parameter by less than this fraction
    /// of its standard error (0.1: a change no user can see against the uncertainty) ...
    pub step_over_std_tol: f64,
    /// ... and R changed by less than this fraction of its own relative standard error,
    /// sqrt(2/N) for N samples (an R entry estimated from N residuals is known no better).
    pub r_tol_in_std: f64,
    /// Singular values of M below this fraction of the largest are cut (SVD pseudo-inverse).
    pub svd_cutoff: f64,
    /// Also converged when this many accepted steps in a row each lowered the
    /// maximum-likelihood cost by less than `stall_cost` (with R settled): the cost has
    /// stopped improving, though the Gauss-Newton step still points along a flat valley.
    pub stall_iterations: usize,
    /// The cost decrease, in log-likelihood units, below which a step counts as stalled.
    /// A decrease of 0.01 is what a move of 0.14 standard errors along the best-determined
    /// direction gives (2 dJ = (step / sigma)^2).
    pub stall_cost: f64,
    /// The iteration.
    pub method: OeMethod,
}

/// How the output-error cost is minimised.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum OeMethod {
    /// Levenberg-Marquardt on Gauss-Newton and R-relaxed Newton steps ([`fit`]).
    LevenbergMarquardt,
    /// argmin's trust region with Steihaug's subproblem on the same cost
    /// ([`crate::trust_region`]; needs the `argmin` feature), for comparison.
    ArgminTrustRegion,
}

impl Default for OeConfig {
    fn default() -> Self {
        Self {
            max_iterations: 30,
            cost_rel_tol: 1e-6,
            step_over_std_tol: 0.1,
            r_tol_in_std: 0.1,
            svd_cutoff: 1e-10,
            stall_iterations: 3,
            stall_cost: 0.01,
            method: OeMethod::LevenbergMarquardt,
        }
    }
}

/// What one iteration did, for progress reports.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct IterationReport {
    /// Iteration number, from 1.
    pub iteration: usize,
    /// Maximum-likelihood cost (N/2) ln det R after the step and the R update.
    pub cost: f64,
    /// Largest |step| / standard error over the parameters.
    pub max_step_over_std: f64,
    /// Relative cost change.
    pub relative_cost_change: f64,
    /// Largest relative change of an R entry.
    pub r_change: f64,
    /// Largest |gradient_i| times the parameter's standard error: the first-order cost
    /// decrease available per standard error of movement (dimensionless), near zero at a
    /// minimum.
    pub gradient_scaled: f64,
    /// The Levenberg-Marquardt factor mu of the accepted step (near 0: the Gauss-Newton
    /// step; large: a short step along the gradient).
    pub lm_mu: f64,
}

/// Sees each iteration (the solver itself never prints).
pub trait Observer {
    /// Called after every accepted step.
    fn iteration(&mut self, report: &IterationReport);
}

/// An observer that ignores everything.
#[derive(Clone, Copy, Debug, Default)]
pub struct Silent;

impl Observer for Silent {
    fn iteration(&mut self, _report: &IterationReport) {}
}

/// Why the iteration stopped.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum StopReason {
    /// Cost, parameters and R all converged.
    Converged,
    /// The cost stopped improving ([`OeConfig::stall_iterations`] steps each under
    /// [`OeConfig::stall_cost`]) while the Gauss-Newton step would still move a parameter by
    /// `step_over_std` standard errors: a flat valley of the cost, whose poorly determined
    /// directions the correlations name.
    Stalled {
        /// Largest |step| / standard error of the step not taken.
        step_over_std: f64,
    },
    /// No step along the Gauss-Newton direction lowered the cost: at the minimum to
    /// rounding.
    NoDescent,
}

/// The identified model and its statistics.
#[derive(Clone, Debug)]
pub struct OeResult {
    /// Identified parameters.
    pub params: Parameters,
    /// theta.
    pub theta: DVector<f64>,
    /// Standard errors of theta: Cramer-Rao bounds corrected for coloured residuals
    /// (Morelli & Klein 1997), the ones to trust.
    pub theta_std: DVector<f64>,
    /// Plain Cramer-Rao bounds sqrt(diag M^-1), valid only for white residuals.
    pub theta_std_white: DVector<f64>,
    /// Names of theta's entries.
    pub theta_names: Vec<String>,
    /// Measurement noise covariance R (diagonal) estimated from the residuals (3.42).
    pub r_hat: DVector<f64>,
    /// Maximum-likelihood cost (N/2) ln det R after each iteration. (The weighted cost J of
    /// (3.38) is N n / 2 once R is re-estimated from the same residuals (3.42), so it cannot
    /// show progress; ln det R falls as the fit improves.)
    pub cost_history: Vec<f64>,
    /// Gauss-Newton steps taken (the evaluation after the last one confirmed convergence).
    pub iterations: usize,
    /// Why it stopped.
    pub stop_reason: StopReason,
    /// Fisher information matrix M (3.40).
    pub information: DMatrix<f64>,
}

/// Smallest R entry, so that a perfectly fitted output cannot get an infinite weight.
pub(crate) const R_FLOOR: f64 = 1e-12;

/// First, smallest and largest Levenberg-Marquardt factor mu in (M + mu diag M) dtheta = g.
const LM_MU_START: f64 = 1e-3;
const LM_MU_MIN: f64 = 1e-9;
const LM_MU_MAX: f64 = 1e6;

/// Output-error fit (thesis Sec. 3.2.2; Klein & Morelli 2006 ch. 6).
///
/// Gauss-Newton: $M = \sum_k S_k^\top R^{-1} S_k$ (3.40),
/// $\Delta\theta = M^{-1}\sum_k S_k^\top R^{-1} v_k$ (3.41), with S = dy/dtheta from the exact
/// sensitivity recursion, damped as Levenberg-Marquardt (Marquardt's scaling, mu from the
/// gain ratio, Nielsen's update) on the maximum-likelihood cost (N/2) ln det R, with R
/// re-estimated from the residuals after every step, $R = \mathrm{diag}(\frac1N\sum v v^\top)$
/// (3.42). Each damping tries the Gauss-Newton step, which holds R, and the Newton step of
/// the cost with R re-estimated, and takes the better. The fit stops when the last step's
/// relative cost change and change of R are below their tolerances and the Gauss-Newton step
/// from the current parameters would move none of them by more than its tolerance in
/// standard errors, or when the cost has stopped improving for
/// [`OeConfig::stall_iterations`] steps ([`StopReason::Stalled`]). The result (its
/// parameters, M, and both kinds of standard error) is that of the one evaluation that
/// passed the test; [`OeResult::iterations`] counts the steps taken.
///
/// # Errors
/// [`OeError::Data`] for inconsistent data, [`OeError::Diverged`] when the model blows up in
/// simulation, [`OeError::NotConverged`] at the iteration limit,
/// [`OeError::SingularInformationMatrix`] when parameters are not identifiable.
pub fn fit(
    structure: &Structure,
    initial: &Parameters,
    maneuvers: &[Maneuver],
    config: &OeConfig,
) -> Result<OeResult, OeError> {
    fit_observed(structure, initial, maneuvers, config, &mut Silent)
}

/// [`fit`], reporting each iteration to `observer`.
///
/// # Errors
/// As [`fit`].
pub fn fit_observed(
    structure: &Structure,
    initial: &Parameters,
    maneuvers: &[Maneuver],
    config: &OeConfig,
    observer: &mut dyn Observer,
) -> Result<OeResult, OeError> {
    Ok(fit_deferred(structure, initial, maneuvers, config, observer, None)?.with_standard_errors())
}

/// An output-error fit before its coloured-residual standard errors are formed, with the
/// evaluation at its parameters and the inverse of that evaluation's M, from which they come
/// ([`Self::with_standard_errors`]). A caller that goes on from the fit (the delay fit,
/// [`crate::delay`]) starts from the evaluation instead of simulating again, and forms the
/// standard errors only of the fit it keeps.
pub(crate) struct Deferred<'a> {
    structure: &'a Structure,
    /// The fit, its `theta_std` not yet formed (NaN).
    pub(crate) result: OeResult,
    /// The evaluation at `result.params` and `result.r_hat`.
    pub(crate) evaluation: Evaluation,
    m_inv: DMatrix<f64>,
}

impl Deferred<'_> {
    /// The fit with its coloured-residual standard errors.
    pub(crate) fn with_standard_errors(mut self) -> OeResult {
        self.result.theta_std =
            coloured_residual_std(self.structure, &self.evaluation, &self.m_inv);
        self.result
    }
}

/// [`fit_observed`] up to its coloured-residual standard errors ([`Deferred`]). `first`, where
/// the caller has it, is the evaluation at `initial` with R from its residuals (3.42), which
/// the first iteration then takes instead of its own.
///
/// # Errors
/// As [`fit`].
pub(crate) fn fit_deferred<'a>(
    structure: &'a Structure,
    initial: &Parameters,
    maneuvers: &[Maneuver],
    config: &OeConfig,
    observer: &mut dyn Observer,
    mut first: Option<Evaluation>,
) -> Result<Deferred<'a>, OeError> {
    check_data(structure, initial, maneuvers)?;
    let fitted = Fitted {
        structure,
        cutoff: config.svd_cutoff,
        names: structure.names(maneuvers.len()),
    };
    if config.method == OeMethod::ArgminTrustRegion {
        return fitted.by_trust_region(initial, maneuvers, config);
    }
    let mut p = initial.clone();
    let mut theta = structure.pack(&p);
    let names = structure.names(maneuvers.len());
    // Start R from the residuals of the initial model (3.42).
    let n = structure.n_out();
    let mut r = residual_covariance(structure, &p, maneuvers)
        .map_err(|why| OeError::Diverged { iteration: 0, why })?;
    let mut cost_history = Vec::new();
    let mut last_rel_change = f64::INFINITY;
    let mut last_r_change = f64::INFINITY;
    // Accepted steps in a row that lowered the cost by less than `stall_cost`.
    let mut stalled_steps = 0;
    let mut mu = LM_MU_START;
    let mut taken_mu = mu;
    let n_total: usize = maneuvers.iter().map(|m| m.z.nrows()).sum();
    let r_rel_tol = config.r_tol_in_std * (2.0 / n_total as f64).sqrt();
    let ml_cost = |r: &DVector<f64>| ml_cost(r, n_total);
    // Evaluation `iteration` is at the parameters after `iteration - 1` accepted steps; the
    // last one allowed only confirms convergence.
    for iteration in 1..=config.max_iterations + 1 {
        let ev = match first.take() {
            Some(ev) => ev,
            None => evaluate(structure, &p, maneuvers, &r)
                .map_err(|why| OeError::Diverged { iteration, why })?,
        };
        // (3.41), with one inverse serving the step and the standard errors.
        let (m_inv, rank) = pseudo_inverse_blocked(
            &ev.information,
            structure.n_shared(),
            structure.n_per_maneuver(),
            config.svd_cutoff,
        );
        if rank < theta.len() {
            return Err(singular(&ev.information, rank, &names, config.svd_cutoff));
        }
        let r_coupling = r_coupling(&ev, n_total);
        let step = convergence_step(&m_inv, &r_coupling, &ev.gradient);
        let crb_std = m_inv.diagonal().map(|v| v.max(0.0).sqrt());
        let step_over_std = |step: &DVector<f64>| max_step_over_std(step, &crb_std);
        // Converged when the last step changed the cost and R by less than their
        // tolerances and the step from here ([`convergence_step`]) moves no parameter by more
        // than `step_over_std_tol` of its standard error: the parameters, M and the standard
        // errors are then those of this very evaluation.
        if last_rel_change < config.cost_rel_tol
            && last_r_change < r_rel_tol
            && step_over_std(&step) < config.step_over_std_tol
        {
            return Ok(fitted.finish(p, r, cost_history, iteration - 1, ev, m_inv));
        }
        if config.stall_iterations > 0 && stalled_steps >= config.stall_iterations {
            let step_over_std = step_over_std(&step);
            let mut fit = fitted.finish(p, r, cost_history, iteration - 1, ev, m_inv);
            fit.result.stop_reason = StopReason::Stalled { step_over_std };
            return Ok(fit);
        }
        if iteration > config.max_iterations {
            break;
        }
        // Levenberg-Marquardt with Marquardt's scaling on the maximum-likelihood cost
        // L = (N/2) ln det R(theta), R re-estimated from the residuals (3.42), whose gradient
        // is g. Two models of its curvature give two candidate steps at each damping mu:
        // Gauss-Newton's M, which holds R, and M less what the re-estimation of R takes
        // back, H = M - (2/N) sum_i h_i h_i' (h_i: output i's share of g), which matters
        // near the minimum where the outputs pull the parameters different ways (there
        // holding R makes the iteration crawl, R and theta relaxing in turn). The candidate
        // with the lower cost is taken; mu follows its gain ratio, actual over predicted
        // decrease (Nielsen's update).
        let ml_now = ml_cost(&r);
        let try_step = |step: DVector<f64>, curvature_step: DVector<f64>| {
            let predicted = step.dot(&ev.gradient) - 0.5 * curvature_step.dot(&step);
            let trial_theta = &theta + &step;
            let mut trial = p.clone();
            structure.unpack(&trial_theta, &mut trial);
            let (_, rss) = cost(structure, &trial, maneuvers, &r).ok()?;
            let trial_r = r_from_rss(structure, &rss, n_total);
            let ml = ml_cost(&trial_r);
            (ml < ml_now && predicted > 0.0).then(|| Trial {
                gain: (ml_now - ml) / predicted,
                ml,
                step,
                theta: trial_theta,
                params: trial,
                r: trial_r,
            })
        };
        let mut accepted: Option<Trial> = None;
        let mut growth = 2.0;
        while accepted.is_none() && mu <= LM_MU_MAX {
            let mut damped = ev.information.clone();
            for i in 0..damped.nrows() {
                damped[(i, i)] *= 1.0 + mu;
            }
            let (damped_inv, _) = pseudo_inverse_blocked(
                &damped,
                structure.n_shared(),
                structure.n_per_maneuver(),
                config.svd_cutoff,
            );
            let gauss_newton = &damped_inv * &ev.gradient;
            let m_step = &ev.information * &gauss_newton;
            let held = try_step(gauss_newton, m_step);
            // H + mu diag M is not positive definite far from the minimum: no such candidate.
            let relaxed = newton_step(&damped_inv, &r_coupling, &ev.gradient).and_then(|d| {
                let h_step = &ev.information * &d - &r_coupling * (r_coupling.transpose() * &d);
                try_step(d, h_step)
            });
            accepted = match (held, relaxed) {
                (Some(a), Some(b)) => Some(if b.ml < a.ml { b } else { a }),
                (a, b) => a.or(b),
            };
            match &accepted {
                Some(t) => {
                    taken_mu = mu;
                    mu = (mu * (1.0 - (2.0 * t.gain - 1.0).powi(3)).max(1.0 / 3.0))
                        .clamp(LM_MU_MIN, LM_MU_MAX);
                }
                None => {
                    mu *= growth;
                    growth *= 2.0;
                }
            }
        }
        let Some(Trial {
            step: taken_step,
            theta: new_theta,
            params: new_p,
            r: r_new,
            ..
        }) = accepted
        else {
            // No descent along the Gauss-Newton direction: at the minimum to rounding.
            cost_history.push(ml_cost(&r));
            let mut fit = fitted.finish(p, r, cost_history, iteration - 1, ev, m_inv);
            fit.result.stop_reason = StopReason::NoDescent;
            return Ok(fit);
        };
        let gradient_scaled = ev
            .gradient
            .iter()
            .zip(crb_std.iter())
            .map(|(g, s)| (g * s).abs())
            .fold(0.0, f64::max);
        let max_step_over_std = step_over_std(&taken_step);
        theta = new_theta;
        p = new_p;
        // (3.42) from the accepted step's residuals.
        last_r_change = (0..n)
            .map(|i| ((r_new[i] - r[i]) / r[i]).abs())
            .fold(0.0, f64::max);
        r = r_new;
        // With R re-estimated from the residuals, J = N n / 2 whatever the fit, so the cost
        // that measures progress is the maximum-likelihood one, (N/2) ln det R (Klein &
        // Morelli 2006, eq. 6.26), which the relaxation of R and theta drives down.
        let cost_now = ml_cost(&r);
        last_rel_change = cost_history.last().map_or(f64::INFINITY, |&c: &f64| {
            (c - cost_now).abs() / c.abs().max(1.0)
        });
        let decrease = cost_history.last().map_or(f64::INFINITY, |&c| c - cost_now);
        if decrease < config.stall_cost && last_r_change < r_rel_tol {
            stalled_steps += 1;
        } else {
            stalled_steps = 0;
        }
        cost_history.push(cost_now);
        observer.iteration(&IterationReport {
            iteration,
            cost: cost_now,
            max_step_over_std,
            relative_cost_change: last_rel_change,
            r_change: last_r_change,
            gradient_scaled,
            lm_mu: taken_mu,
        });
    }
    Err(OeError::NotConverged {
        iterations: config.max_iterations,
        cost: cost_history.last().copied().unwrap_or(f64::NAN),
        relative_change: last_rel_change,
    })
}

/// U with U U' = (2/N) sum_i h_i h_i', what the re-estimation of R takes back from M's
/// curvature (h_i: output i's share of the gradient).
pub(crate) fn r_coupling(ev: &Evaluation, n_total: usize) -> DMatrix<f64> {
    &ev.output_gradients * (2.0 / n_total as f64).sqrt()
}

/// The step the convergence test measures: the Newton step of the cost with R re-estimated
/// where its curvature is positive definite (holding R shortens it exactly where the
/// iteration would crawl), else the Gauss-Newton one.
pub(crate) fn convergence_step(
    m_inv: &DMatrix<f64>,
    r_coupling: &DMatrix<f64>,
    gradient: &DVector<f64>,
) -> DVector<f64> {
    newton_step(m_inv, r_coupling, gradient).unwrap_or_else(|| m_inv * gradient)
}

/// The largest |step_i| / std_i.
pub(crate) fn max_step_over_std(step: &DVector<f64>, std: &DVector<f64>) -> f64 {
    step.iter()
        .zip(std.iter())
        .map(|(d, s)| d.abs() / s.max(f64::MIN_POSITIVE))
        .fold(0.0, f64::max)
}

/// A candidate step that lowered the maximum-likelihood cost.
struct Trial {
    /// Actual over predicted cost decrease.
    gain: f64,
    /// The cost after it.
    ml: f64,
    step: DVector<f64>,
    theta: DVector<f64>,
    params: Parameters,
    /// R re-estimated from its residuals (3.42).
    r: DVector<f64>,
}

/// The solution of (A - U U') x = g from A^-1 (Woodbury: A^-1 g + A^-1 U C^-1 U' A^-1 g,
/// C = I - U' A^-1 U), or None when A - U U' is not positive definite (C is not).
fn newton_step(a_inv: &DMatrix<f64>, u: &DMatrix<f64>, g: &DVector<f64>) -> Option<DVector<f64>> {
    let a_inv_u = a_inv * u;
    let c = DMatrix::identity(u.ncols(), u.ncols()) - u.transpose() * &a_inv_u;
    let c_chol = c.cholesky()?;
    let a_inv_g = a_inv * g;
    Some(&a_inv_g + &a_inv_u * c_chol.solve(&(a_inv_u.transpose() * g)))
}

struct Fitted<'a> {
    structure: &'a Structure,
    cutoff: f64,
    names: Vec<String>,
}

impl<'a> Fitted<'a> {
    /// The result at the converged parameters: M and the white-residual standard errors from
    /// the evaluation at those parameters and the final R, kept with the inverse of that M the
    /// iteration formed for the coloured-residual ones ([`Deferred`]).
    fn finish(
        &self,
        params: Parameters,
        r_hat: DVector<f64>,
        cost_history: Vec<f64>,
        iterations: usize,
        evaluation: Evaluation,
        m_inv: DMatrix<f64>,
    ) -> Deferred<'a> {
        let theta_names = self.names.clone();
        // theta is what the parameters pack to (the iteration unpacked them from it).
        let theta = self.structure.pack(&params);
        let information = evaluation.information.clone();
        let theta_std_white = crb_std(&information, self.cutoff);
        Deferred {
            structure: self.structure,
            result: OeResult {
                params,
                theta_std: DVector::from_element(theta.len(), f64::NAN),
                theta,
                theta_std_white,
                theta_names,
                r_hat,
                cost_history,
                iterations,
                stop_reason: StopReason::Converged,
                information,
            },
            evaluation,
            m_inv,
        }
    }
}

impl<'a> Fitted<'a> {
    /// [`OeMethod::ArgminTrustRegion`]: the run's end, with M and the standard errors there;
    /// `iterations` is the first iterate that met the step test.
    #[cfg(feature = "argmin")]
    fn by_trust_region(
        &self,
        initial: &Parameters,
        maneuvers: &[Maneuver],
        config: &OeConfig,
    ) -> Result<Deferred<'a>, OeError> {
        let run = crate::trust_region::fit_trust_region(
            self.structure,
            initial,
            maneuvers,
            config.max_iterations as u64,
            config.step_over_std_tol,
            config.svd_cutoff,
        )
        .map_err(|why| OeError::Diverged { iteration: 0, why })?;
        let Some(iterations) = run.converged_at else {
            return Err(OeError::NotConverged {
                iterations: config.max_iterations,
                cost: run.cost_history.last().copied().unwrap_or(f64::NAN),
                relative_change: f64::NAN,
            });
        };
        let r = residual_covariance(self.structure, &run.params, maneuvers)
            .map_err(|why| OeError::Diverged { iteration: 0, why })?;
        let ev = evaluate(self.structure, &run.params, maneuvers, &r)
            .map_err(|why| OeError::Diverged { iteration: 0, why })?;
        let (m_inv, _) = pseudo_inverse_blocked(
            &ev.information,
            self.structure.n_shared(),
            self.structure.n_per_maneuver(),
            self.cutoff,
        );
        Ok(self.finish(run.params, r, run.cost_history, iterations, ev, m_inv))
    }

    #[cfg(not(feature = "argmin"))]
    fn by_trust_region(
        &self,
        _initial: &Parameters,
        _maneuvers: &[Maneuver],
        _config: &OeConfig,
    ) -> Result<Deferred<'a>, OeError> {
        Err(OeError::Data(
            "the argmin trust region needs aerofit-sysid built with the `argmin` feature".into(),
        ))
    }
}

fn check_data(
    structure: &Structure,
    p: &Parameters,
    maneuvers: &[Maneuver],
) -> Result<(), OeError> {
    let bad = |m: String| Err(OeError::Data(m));
    if maneuvers.is_empty() {
        return bad("no maneuvers".to_owned());
    }
    let (n, n_out, m) = (structure.n(), structure.n_out(), structure.m());
    if p.a.shape() != (n, n)
        || p.b.shape() != (n, m)
        || p.bias.len() != maneuvers.len()
        || p.x0.len() != maneuvers.len()
    {
        return bad("parameter shapes do not match the structure and maneuver count".to_owned());
    }
    let dt = maneuvers[0].dt_s;
    for (k, man) in maneuvers.iter().enumerate() {
        if man.u.ncols() != m
            || man.z.ncols() != n_out
            || man.u.nrows() != man.z.nrows()
            || man.u_direct.shape() != man.u.shape()
        {
            return bad(format!(
                "maneuver {k}: inputs {:?} and outputs {:?} do not match {n_out} outputs, {m} inputs",
                man.u.shape(),
                man.z.shape()
            ));
        }
        if man.u.nrows() < 10 {
            return bad(format!("maneuver {k} has only {} samples", man.u.nrows()));
        }
        if (man.dt_s - dt).abs() > 1e-9 * dt || dt <= 0.0 {
            return bad(format!(
                "maneuver {k}: sample interval {} s differs from {dt} s",
                man.dt_s
            ));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use aerofit_testkit::central_difference_jacobian;

    fn small_problem() -> (Structure, Parameters, Vec<Maneuver>) {
        let names = |v: &[&str]| v.iter().map(|s| (*s).to_owned()).collect::<Vec<_>>();
        let structure = Structure {
            states: names(&["x1", "x2"]),
            inputs: names(&["u1"]),
            free_a: vec![(0, 0), (0, 1), (1, 0), (1, 1)],
            free_b: vec![(0, 0), (1, 0)],
            free_bias: vec![0, 1],
            estimate_x0: true,
            // An accelerometer-like output on row 0, so its sensitivities are checked too.
            extra_outputs: vec![crate::ExtraOutput {
                name: "a1".to_owned(),
                row: Some(0),
                c_offset: DVector::from_vec(vec![0.3, -0.1]),
            }],
            unmeasured: Vec::new(),
        };
        let p = Parameters {
            a: DMatrix::from_row_slice(2, 2, &[-0.5, 1.0, -2.0, -0.8]),
            b: DMatrix::from_row_slice(2, 1, &[0.3, -1.2]),
            bias: vec![DVector::from_vec(vec![0.05, -0.02]); 2],
            x0: vec![
                DVector::from_vec(vec![0.1, -0.2]),
                DVector::from_vec(vec![0.0, 0.3]),
            ],
        };
        let man = |phase: f64| {
            Maneuver::held(
                0.05,
                DMatrix::from_fn(80, 1, |i, _| ((i as f64) * 0.2 + phase).sin()),
                DMatrix::from_fn(80, 3, |i, j| 0.01 * (i as f64 + j as f64).cos()),
            )
        };
        (structure, p, vec![man(0.0), man(1.0)])
    }

    /// The gradient of the cost from the analytic sensitivities equals a central difference of
    /// the cost: g = -dJ/dtheta (with R fixed). Central differences at h = 1e-6 are good to
    /// about 1e-8 relative here.
    #[test]
    fn analytic_gradient_matches_finite_differences_of_the_cost() {
        let (structure, p, maneuvers) = small_problem();
        let r = DVector::from_vec(vec![0.01, 0.02, 0.005]);
        let ev = evaluate(&structure, &p, &maneuvers, &r).expect("evaluates");
        let theta = structure.pack(&p);
        let cost_of = |th: &DVector<f64>| {
            let mut q = p.clone();
            structure.unpack(th, &mut q);
            DVector::from_element(1, cost(&structure, &q, &maneuvers, &r).expect("finite").0)
        };
        let fd = central_difference_jacobian(cost_of, &theta, 1e-6);
        for j in 0..theta.len() {
            let analytic = -ev.gradient[j];
            assert!(
                (analytic - fd[(0, j)]).abs() <= 1e-6 * fd[(0, j)].abs().max(1.0),
                "theta[{j}]: analytic {analytic}, finite difference {}",
                fd[(0, j)]
            );
        }
    }
}
