//! The output-error Gauss-Newton iteration with analytic sensitivities.
#![allow(non_snake_case)]

use crate::discretise::{Discrete, discretise};
use crate::{OeError, Parameters, Structure};
use nalgebra::{DMatrix, DVector};
use rayon::prelude::*;

/// One maneuver: inputs and measured outputs (the states) at a fixed sample interval.
#[derive(Clone, Debug, PartialEq)]
pub struct Maneuver {
    /// Sample interval [s].
    pub dt_s: f64,
    /// Inputs, N x m (perturbations from trim), held over each interval.
    pub u: DMatrix<f64>,
    /// Measured outputs z, N x n (perturbations from trim).
    pub z: DMatrix<f64>,
}

/// Iteration settings.
#[derive(Clone, Debug, PartialEq)]
pub struct OeConfig {
    /// Iteration limit.
    pub max_iterations: usize,
    /// Converged when the relative cost change is below this...
    pub cost_rel_tol: f64,
    /// ... and every parameter moved by less than this fraction of its standard error ...
    pub step_over_std_tol: f64,
    /// ... and R changed by less than this relative amount.
    pub r_rel_tol: f64,
    /// Singular values of M below this fraction of the largest are cut (SVD pseudo-inverse).
    pub svd_cutoff: f64,
}

impl Default for OeConfig {
    fn default() -> Self {
        Self {
            max_iterations: 30,
            cost_rel_tol: 1e-6,
            step_over_std_tol: 0.01,
            r_rel_tol: 1e-3,
            svd_cutoff: 1e-10,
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
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StopReason {
    /// Cost, parameters and R all converged.
    Converged,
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
    /// Iterations run.
    pub iterations: usize,
    /// Why it stopped.
    pub stop_reason: StopReason,
    /// Fisher information matrix M (3.40).
    pub information: DMatrix<f64>,
}

/// Model outputs y (N x n) of maneuver `k` under `p`.
pub fn simulate(p: &Parameters, k: usize, maneuver: &Maneuver) -> DMatrix<f64> {
    let d = discretise(&p.a, &p.b, &p.bias[k], maneuver.dt_s);
    run(&d, &p.x0[k], maneuver)
}

/// Model outputs (N x n_out: the states, then the structure's extra outputs) of maneuver `k`.
pub fn simulate_outputs(
    structure: &Structure,
    p: &Parameters,
    k: usize,
    maneuver: &Maneuver,
) -> DMatrix<f64> {
    let x = simulate(p, k, maneuver);
    if structure.extra_outputs.is_empty() {
        return x;
    }
    let n = structure.n();
    let n_samples = x.nrows();
    let mut y = DMatrix::zeros(n_samples, structure.n_out());
    y.view_mut((0, 0), (n_samples, n)).copy_from(&x);
    for (q, e) in structure.extra_outputs.iter().enumerate() {
        let c = p.a.row(e.row).transpose() + &e.c_offset;
        let d = p.b.row(e.row).transpose();
        for t in 0..n_samples {
            y[(t, n + q)] = x.row(t).dot(&c.transpose())
                + maneuver.u.row(t).dot(&d.transpose())
                + p.bias[k][e.row];
        }
    }
    y
}

fn run(d: &Discrete, x0: &DVector<f64>, maneuver: &Maneuver) -> DMatrix<f64> {
    let n_samples = maneuver.u.nrows();
    let n = x0.len();
    let m = maneuver.u.ncols();
    let mut y = DMatrix::zeros(n_samples, n);
    let mut x = x0.clone();
    let mut x_next = DVector::zeros(n);
    let mut u = DVector::zeros(m);
    for k in 0..n_samples {
        for i in 0..n {
            y[(k, i)] = x[i];
        }
        for j in 0..m {
            u[j] = maneuver.u[(k, j)];
        }
        x_next.copy_from(&d.gamma_bias);
        x_next.gemv(1.0, &d.phi, &x, 1.0);
        x_next.gemv(1.0, &d.gamma, &u, 1.0);
        std::mem::swap(&mut x, &mut x_next);
    }
    y
}

/// Discrete sensitivity blocks of one shared parameter: d(Phi), d(Gamma), d(G) where
/// G = int_0^dt e^{A s} ds (so d(gamma_bias) = dG * bias).
struct SensitivityBlocks {
    d_phi: DMatrix<f64>,
    d_gamma: DMatrix<f64>,
    d_g: DMatrix<f64>,
}

/// Exact derivatives of the discretisation with respect to A_ij or B_ij, from the matrix
/// exponential of the sensitivity-augmented system (Van Loan 1978):
///
/// $$ \exp\left(\begin{bmatrix}A & 0 & B & I\\ \partial A & A & \partial B & 0\\ 0&0&0&0\end{bmatrix}\Delta t\right)
///    = \begin{bmatrix}\Phi & 0 & \Gamma & G\\ \partial\Phi & \Phi & \partial\Gamma & \partial G\\ 0&0&I&0\end{bmatrix} $$
fn sensitivity_blocks(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    da: &DMatrix<f64>,
    db: &DMatrix<f64>,
    dt: f64,
) -> SensitivityBlocks {
    let n = a.nrows();
    let m = b.ncols();
    let size = 2 * n + m + n;
    let mut z = DMatrix::zeros(size, size);
    z.view_mut((0, 0), (n, n)).copy_from(a);
    z.view_mut((0, 2 * n), (n, m)).copy_from(b);
    z.view_mut((0, 2 * n + m), (n, n)).fill_with_identity();
    z.view_mut((n, 0), (n, n)).copy_from(da);
    z.view_mut((n, n), (n, n)).copy_from(a);
    z.view_mut((n, 2 * n), (n, m)).copy_from(db);
    let e = (z * dt).exp();
    SensitivityBlocks {
        d_phi: e.view((n, 0), (n, n)).into_owned(),
        d_gamma: e.view((n, 2 * n), (n, m)).into_owned(),
        d_g: e.view((n, 2 * n + m), (n, n)).into_owned(),
    }
}

/// G = int_0^dt e^{A s} ds.
fn integral_of_exp(a: &DMatrix<f64>, dt: f64) -> DMatrix<f64> {
    let n = a.nrows();
    let mut z = DMatrix::zeros(2 * n, 2 * n);
    z.view_mut((0, 0), (n, n)).copy_from(a);
    z.view_mut((0, n), (n, n)).fill_with_identity();
    (z * dt).exp().view((0, n), (n, n)).into_owned()
}

/// Residuals, cost terms, M and the gradient for the current parameters.
struct Evaluation {
    cost: f64,
    information: DMatrix<f64>,
    gradient: DVector<f64>,
}

/// Cost only (for step acceptance).
/// The cost J under `r`, and the residual sum of squares per output (from which R is
/// re-estimated without simulating again).
fn cost(
    structure: &Structure,
    p: &Parameters,
    maneuvers: &[Maneuver],
    r: &DVector<f64>,
) -> Result<(f64, DVector<f64>), String> {
    let mut j = 0.0;
    let mut rss = DVector::zeros(structure.n_out());
    for (k, m) in maneuvers.iter().enumerate() {
        let y = simulate_outputs(structure, p, k, m);
        let v = &m.z - &y;
        for ((col, rr), acc) in v.column_iter().zip(r.iter()).zip(rss.iter_mut()) {
            let sq = col.norm_squared();
            j += 0.5 * sq / rr;
            *acc += sq;
        }
    }
    if j.is_finite() {
        Ok((j, rss))
    } else {
        Err(format!("cost {j}"))
    }
}

#[allow(clippy::too_many_lines)]
/// A per-sample callback: (sample, residual v, S = dy/dtheta).
type Visit<'a> = dyn FnMut(usize, &DVector<f64>, &DMatrix<f64>) + 'a;

/// Fixed-size copies of the sensitivity recursion for four states and up to two inputs.
struct Fast4 {
    phi: nalgebra::Matrix4<f64>,
    d_phi: Vec<nalgebra::Matrix4<f64>>,
    d_gamma: Vec<nalgebra::Matrix4x2<f64>>,
    constant: Vec<nalgebra::Vector4<f64>>,
}

/// The discretisation and its sensitivity blocks for one parameter set.
struct Propagator {
    d0: Discrete,
    g_int: DMatrix<f64>,
    blocks: Vec<SensitivityBlocks>,
    /// [dPhi_c dGamma_c] of every shared parameter c stacked row-wise, (n n_shared) x
    /// (n + m), so that all shared sensitivity inputs are one matrix-vector product.
    stacked: DMatrix<f64>,
}

impl Propagator {
    fn new(structure: &Structure, p: &Parameters, dt: f64) -> Self {
        let n = structure.n();
        let m_in = structure.m();
        let d0 = discretise(&p.a, &p.b, &DVector::zeros(n), dt);
        let g_int = integral_of_exp(&p.a, dt);
        let blocks: Vec<SensitivityBlocks> = structure
            .free_a
            .iter()
            .map(|&(i, j)| {
                let mut da = DMatrix::zeros(n, n);
                da[(i, j)] = 1.0;
                sensitivity_blocks(&p.a, &p.b, &da, &DMatrix::zeros(n, m_in), dt)
            })
            .chain(structure.free_b.iter().map(|&(i, j)| {
                // dGamma/dB_ij = G e_i e_j^T; A does not change.
                let mut d_gamma = DMatrix::zeros(n, m_in);
                d_gamma.set_column(j, &g_int.column(i));
                SensitivityBlocks {
                    d_phi: DMatrix::zeros(n, n),
                    d_gamma,
                    d_g: DMatrix::zeros(n, n),
                }
            }))
            .collect();
        let n_shared = blocks.len();
        let mut stacked = DMatrix::zeros(n * n_shared, n + m_in);
        for (c, bl) in blocks.iter().enumerate() {
            stacked.view_mut((c * n, 0), (n, n)).copy_from(&bl.d_phi);
            stacked
                .view_mut((c * n, n), (n, m_in))
                .copy_from(&bl.d_gamma);
        }
        Self {
            d0,
            g_int,
            blocks,
            stacked,
        }
    }

    /// The theta indices that move maneuver `k`: the shared ones, then its own.
    fn local(structure: &Structure, k: usize) -> Vec<usize> {
        let offset = structure.maneuver_offset(k);
        (0..structure.n_shared())
            .chain(offset..offset + structure.n_per_maneuver())
            .collect()
    }

    /// Runs maneuver `k`, calling `visit(sample, residual v, S)` with S = dy/dtheta (n x
    /// local) at every sample.
    fn run(
        &self,
        structure: &Structure,
        p: &Parameters,
        k: usize,
        man: &Maneuver,
        visit: &mut Visit<'_>,
    ) -> Result<(), String> {
        let n = structure.n();
        let m_in = structure.m();
        let n_shared = structure.n_shared();
        let n_local = n_shared + structure.n_per_maneuver();
        let bias = &p.bias[k];
        let gamma_bias = &self.g_int * bias;
        // Per-maneuver constant parts of the sensitivity recursion: dG b for shared
        // parameters, G e_i for bias parameters.
        let constant: Vec<DVector<f64>> = (0..n_local)
            .map(|c| {
                if c < n_shared {
                    &self.blocks[c].d_g * bias
                } else if c - n_shared < structure.free_bias.len() {
                    self.g_int
                        .column(structure.free_bias[c - n_shared])
                        .into_owned()
                } else {
                    DVector::zeros(n)
                }
            })
            .collect();
        let fast4 = (n == 4 && m_in <= 2).then(|| Fast4 {
            phi: nalgebra::Matrix4::from_fn(|i, j| self.d0.phi[(i, j)]),
            d_phi: self
                .blocks
                .iter()
                .map(|bl| nalgebra::Matrix4::from_fn(|i, j| bl.d_phi[(i, j)]))
                .collect(),
            d_gamma: self
                .blocks
                .iter()
                .map(|bl| {
                    nalgebra::Matrix4x2::from_fn(
                        |i, j| if j < m_in { bl.d_gamma[(i, j)] } else { 0.0 },
                    )
                })
                .collect(),
            constant: constant
                .iter()
                .map(|c| nalgebra::Vector4::new(c[0], c[1], c[2], c[3]))
                .collect(),
        });
        // Buffers, so that the sample loop does not allocate.
        let n_out = structure.n_out();
        let mut sens = DMatrix::zeros(n, n_local);
        let mut next_sens = DMatrix::zeros(n, n_local);
        // Output sensitivities: the states' rows, then the extra outputs' rows.
        let mut out_sens = DMatrix::zeros(n_out, n_local);
        let extras: Vec<(DVector<f64>, DVector<f64>)> = structure
            .extra_outputs
            .iter()
            .map(|e| {
                (
                    p.a.row(e.row).transpose() + &e.c_offset,
                    p.b.row(e.row).transpose(),
                )
            })
            .collect();
        if structure.estimate_x0 {
            // Initial sensitivities of x0 entries are unit vectors.
            let x0_start = n_shared + structure.free_bias.len();
            for i in 0..n {
                sens[(i, x0_start + i)] = 1.0;
            }
        }
        let mut x = p.x0[k].clone();
        let mut x_next = DVector::zeros(n);
        let mut v = DVector::zeros(n_out);
        let mut u = DVector::zeros(m_in);
        let mut xu = DVector::zeros(n + m_in);
        let mut forced = DVector::zeros(n * n_shared);
        for step in 0..man.u.nrows() {
            for j in 0..m_in {
                u[j] = man.u[(step, j)];
            }
            for i in 0..n {
                v[i] = man.z[(step, i)] - x[i];
            }
            if extras.is_empty() {
                visit(step, &v, &sens);
            } else {
                out_sens.view_mut((0, 0), (n, n_local)).copy_from(&sens);
                for (q, (e, (c_row, d_row))) in
                    structure.extra_outputs.iter().zip(&extras).enumerate()
                {
                    let o = n + q;
                    v[o] = man.z[(step, o)] - (c_row.dot(&x) + d_row.dot(&u) + bias[e.row]);
                    for c in 0..n_local {
                        // y_e = C x + D u + b: C dx/dtheta, plus the direct terms of the
                        // parameters of its own row.
                        let mut d = c_row.dot(&sens.column(c));
                        if c < structure.free_a.len() {
                            let (i, j) = structure.free_a[c];
                            if i == e.row {
                                d += x[j];
                            }
                        } else if c < n_shared {
                            let (i, j) = structure.free_b[c - structure.free_a.len()];
                            if i == e.row {
                                d += u[j];
                            }
                        } else if c - n_shared < structure.free_bias.len()
                            && structure.free_bias[c - n_shared] == e.row
                        {
                            d += 1.0;
                        }
                        out_sens[(o, c)] = d;
                    }
                }
                visit(step, &v, &out_sens);
            }
            // x_{k+1} = Phi x_k + Gamma u_k + gamma_b.
            x_next.copy_from(&gamma_bias);
            x_next.gemv(1.0, &self.d0.phi, &x, 1.0);
            x_next.gemv(1.0, &self.d0.gamma, &u, 1.0);
            // S_{k+1} = Phi S_k + [dPhi x_k + dGamma u_k + dG b] per shared parameter.
            if let Some(fast) = &fast4 {
                // Four states (every aircraft axis): fixed-size 4x4 products the compiler
                // unrolls, instead of the general routines' dispatch.
                let x4 = nalgebra::Vector4::new(x[0], x[1], x[2], x[3]);
                let u2 = nalgebra::Vector2::new(u[0], if m_in > 1 { u[1] } else { 0.0 });
                for c in 0..n_local {
                    let s4 = nalgebra::Vector4::new(
                        sens[(0, c)],
                        sens[(1, c)],
                        sens[(2, c)],
                        sens[(3, c)],
                    );
                    let mut next = fast.phi * s4 + fast.constant[c];
                    if c < n_shared {
                        next += fast.d_phi[c] * x4 + fast.d_gamma[c] * u2;
                    }
                    next_sens.column_mut(c).copy_from(&next);
                }
            } else {
                next_sens.gemm(1.0, &self.d0.phi, &sens, 0.0);
                xu.rows_mut(0, n).copy_from(&x);
                xu.rows_mut(n, m_in).copy_from(&u);
                forced.gemv(1.0, &self.stacked, &xu, 0.0);
                for (c, add) in constant.iter().enumerate() {
                    let mut target = next_sens.column_mut(c);
                    target += add;
                    if c < n_shared {
                        target += forced.rows(c * n, n);
                    }
                }
            }
            std::mem::swap(&mut sens, &mut next_sens);
            std::mem::swap(&mut x, &mut x_next);
            if !x.iter().all(|v| v.is_finite() && v.abs() < 1e6) {
                return Err(format!(
                    "maneuver {k} state reached {:.3e} at sample {step}",
                    x.amax()
                ));
            }
        }
        Ok(())
    }
}

/// One maneuver's share of the cost, M and the gradient.
struct ManeuverSums {
    cost: f64,
    information: DMatrix<f64>,
    gradient: DVector<f64>,
}

fn evaluate(
    structure: &Structure,
    p: &Parameters,
    maneuvers: &[Maneuver],
    r: &DVector<f64>,
) -> Result<Evaluation, String> {
    let n = structure.n_out();
    let n_theta = structure.n_theta(maneuvers.len());
    let n_local = structure.n_shared() + structure.n_per_maneuver();
    let prop = Propagator::new(structure, p, maneuvers[0].dt_s);
    let r_inv = r.map(|x| 1.0 / x);
    // Maneuvers are independent given theta: each is run on its own thread (rayon), and
    // the per-maneuver sums are added in maneuver order, so the result does not depend on
    // the number of threads.
    let per_maneuver: Vec<Result<ManeuverSums, String>> = maneuvers
        .par_iter()
        .enumerate()
        .map(|(k, man)| {
            let len = man.z.nrows();
            // All samples' S rows stacked as the columns of an n_local x (len n) matrix,
            // weighted by R^-1/2, so that M = S' R^-1 S and g = S' R^-1 v are one large
            // product each (3.40), (3.41); each sample writes contiguous memory.
            let mut rows_t = DMatrix::zeros(n_local, len * n);
            let mut residual = DVector::zeros(len * n);
            let mut cost = 0.0;
            prop.run(structure, p, k, man, &mut |step, v, sens| {
                for i in 0..n {
                    cost += 0.5 * v[i] * v[i] * r_inv[i];
                    let w = r_inv[i].sqrt();
                    residual[step * n + i] = w * v[i];
                    let mut col = rows_t.column_mut(step * n + i);
                    for c in 0..n_local {
                        col[c] = w * sens[(i, c)];
                    }
                }
            })?;
            let m_local = &rows_t * rows_t.transpose();
            let gradient = &rows_t * &residual;
            Ok(ManeuverSums {
                cost,
                information: m_local,
                gradient,
            })
        })
        .collect();
    let mut information = DMatrix::zeros(n_theta, n_theta);
    let mut gradient = DVector::zeros(n_theta);
    let mut cost = 0.0;
    for (k, result) in per_maneuver.into_iter().enumerate() {
        let ManeuverSums {
            cost: c,
            information: m_local,
            gradient: g_local,
        } = result?;
        cost += c;
        let local = Propagator::local(structure, k);
        for (a_idx, &ga) in local.iter().enumerate() {
            gradient[ga] += g_local[a_idx];
            for (b_idx, &gb) in local.iter().enumerate() {
                information[(ga, gb)] += m_local[(a_idx, b_idx)];
            }
        }
    }
    Ok(Evaluation {
        cost,
        information,
        gradient,
    })
}

/// Longest residual-autocorrelation lag used by the coloured-residual correction [samples].
const MAX_CORRELATION_LAG: usize = 100;

/// Standard errors corrected for coloured residuals (Morelli & Klein 1997).
///
/// $$ \mathrm{Cov}(\hat\theta) = M^{-1}\Big[\sum_i\sum_j S_i^\top R^{-1}\hat R_{vv}(i-j)R^{-1}S_j\Big]M^{-1} $$
///
/// with the residual autocovariance per output estimated from the residuals, summed out to
/// the lag where the autocorrelation first falls below zero (at most 100 samples), within
/// each maneuver. Plain Cramer-Rao bounds assume white residuals and understate the real
/// scatter 2-5 times when modelling error colours them.
///
/// # References
/// Morelli & Klein, "Accuracy of aerodynamic model parameters estimated from flight test
/// data", J. Guidance 20(1), 1997; Klein & Morelli 2006, §6.4.
fn coloured_residual_std(
    structure: &Structure,
    p: &Parameters,
    maneuvers: &[Maneuver],
    r: &DVector<f64>,
    cutoff: f64,
) -> Result<(DMatrix<f64>, DVector<f64>), String> {
    let n = structure.n_out();
    let n_theta = structure.n_theta(maneuvers.len());
    let prop = Propagator::new(structure, p, maneuvers[0].dt_s);
    // The same sensitivity pass gives M (3.40) and the coloured middle term.
    let mut information = DMatrix::zeros(n_theta, n_theta);
    let mut middle = DMatrix::zeros(n_theta, n_theta);
    for (k, man) in maneuvers.iter().enumerate() {
        let local = Propagator::local(structure, k);
        let mut residuals: Vec<DVector<f64>> = Vec::with_capacity(man.z.nrows());
        let mut sens: Vec<DMatrix<f64>> = Vec::with_capacity(man.z.nrows());
        prop.run(structure, p, k, man, &mut |_, v, s| {
            residuals.push(v.clone());
            sens.push(s.clone());
        })?;
        let len = residuals.len();
        let n_local = local.len();
        for i in 0..n {
            // Autocovariance of output i's residual within the maneuver, to the first lag
            // where it is no longer positive.
            let mean = residuals.iter().map(|v| v[i]).sum::<f64>() / len as f64;
            let autocov = |lag: usize| {
                (0..len - lag)
                    .map(|t| (residuals[t][i] - mean) * (residuals[t + lag][i] - mean))
                    .sum::<f64>()
                    / len as f64
            };
            let mut lags = vec![autocov(0)];
            for lag in 1..MAX_CORRELATION_LAG.min(len / 4) {
                let c = autocov(lag);
                if c <= 0.0 {
                    break;
                }
                lags.push(c);
            }
            // sum_t sum_tau c(tau) a_t b_{t+tau}^T = A^T B~ with B~ the rows filtered by the
            // symmetric FIR c(|tau|): one matrix product instead of one per lag.
            let rows = DMatrix::from_fn(len, n_local, |t, c| sens[t][(i, c)]);
            let mut filtered = &rows * lags[0];
            for (lag, &c) in lags.iter().enumerate().skip(1) {
                let span = len - lag;
                // Column-major storage: run down each column on the raw slices.
                let src_all = rows.as_slice();
                for (dst, src) in filtered
                    .as_mut_slice()
                    .chunks_exact_mut(len)
                    .zip(src_all.chunks_exact(len))
                {
                    for (d, s) in dst[..span].iter_mut().zip(&src[lag..]) {
                        *d += c * s;
                    }
                    for (d, s) in dst[lag..].iter_mut().zip(&src[..span]) {
                        *d += c * s;
                    }
                }
            }
            let rows_t = rows.transpose();
            let block = &rows_t * filtered;
            let gram = &rows_t * &rows;
            let w = 1.0 / (r[i] * r[i]);
            for (ai, &ga) in local.iter().enumerate() {
                for (bi, &gb) in local.iter().enumerate() {
                    middle[(ga, gb)] += w * block[(ai, bi)];
                    information[(ga, gb)] += gram[(ai, bi)] / r[i];
                }
            }
        }
    }
    let (m_inv, _) = pseudo_inverse(&information, cutoff);
    let cov = &m_inv * middle * &m_inv;
    Ok((information, cov.diagonal().map(|v| v.max(0.0).sqrt())))
}

/// M scaled to unit diagonal, D^-1 M D^-1 with D = sqrt(diag M), so that the singular-value
/// cut-off compares parameters of different units fairly (an rpm derivative is 1e-3 of a
/// rate derivative), and the scale D.
fn scaled(information: &DMatrix<f64>) -> (DMatrix<f64>, DVector<f64>) {
    let d = information
        .diagonal()
        .map(|v| v.max(f64::MIN_POSITIVE).sqrt());
    let m = DMatrix::from_fn(information.nrows(), information.ncols(), |i, j| {
        information[(i, j)] / (d[i] * d[j])
    });
    (m, d)
}

/// Inverse of M through its diagonally scaled form, and the rank kept.
///
/// Cholesky first (M is symmetric positive semi-definite); when a Cholesky pivot of the
/// scaled matrix falls below `cutoff` the matrix is near-singular and the SVD pseudo-inverse
/// drops the singular values below `cutoff` times the largest instead.
fn pseudo_inverse(information: &DMatrix<f64>, cutoff: f64) -> (DMatrix<f64>, usize) {
    let (m, d) = scaled(information);
    let n = information.nrows();
    let unscale = |inv: &DMatrix<f64>| DMatrix::from_fn(n, n, |i, j| inv[(i, j)] / (d[i] * d[j]));
    if let Some(chol) = m.clone().cholesky() {
        let smallest_pivot = chol
            .l_dirty()
            .diagonal()
            .iter()
            .fold(f64::INFINITY, |a, &b| a.min(b * b));
        if smallest_pivot > cutoff {
            return (unscale(&chol.inverse()), n);
        }
    }
    let svd = m.svd(true, true);
    let eps = cutoff * svd.singular_values.max();
    let rank = svd.singular_values.iter().filter(|&&s| s > eps).count();
    let inv = svd
        .pseudo_inverse(eps)
        .unwrap_or_else(|_| DMatrix::zeros(n, n));
    (unscale(&inv), rank)
}

/// Smallest R entry, so that a perfectly fitted output cannot get an infinite weight.
const R_FLOOR: f64 = 1e-12;

/// Step halvings tried before Levenberg-Marquardt damping.
const MAX_HALVINGS: usize = 10;
/// First and largest Levenberg-Marquardt factor mu in (M + mu diag M) dtheta = g.
const LM_MU_START: f64 = 1e-3;
const LM_MU_MAX: f64 = 1e3;

/// Output-error fit (thesis Sec. 3.2.2; Klein & Morelli 2006 ch. 6).
///
/// Gauss-Newton: $M = \sum_k S_k^\top R^{-1} S_k$ (3.40),
/// $\Delta\theta = M^{-1}\sum_k S_k^\top R^{-1} v_k$ (3.41), with S = dy/dtheta from the exact
/// sensitivity recursion; a step that raises the cost is halved up to 10 times, then damped
/// (Levenberg-Marquardt, mu from 1e-3 to 1e3) before the fit is declared converged. R is
/// re-estimated from the residuals after every step, $R = \mathrm{diag}(\frac1N\sum v v^\top)$
/// (3.42), and the fit stops when the relative cost change, every parameter change relative
/// to its standard error and the relative change of R are all below their tolerances.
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
    check_data(structure, initial, maneuvers)?;
    let fitted = Fitted {
        structure,
        maneuvers,
        cutoff: config.svd_cutoff,
        names: structure.names(maneuvers.len()),
    };
    let mut p = initial.clone();
    let mut theta = structure.pack(&p);
    let names = structure.names(maneuvers.len());
    // Start R from the residuals of the initial model (3.42).
    let n = structure.n_out();
    let mut r = residual_covariance(structure, &p, maneuvers)
        .map_err(|why| OeError::Diverged { iteration: 0, why })?;
    let mut cost_history = Vec::new();
    let mut last_rel_change = f64::INFINITY;
    let n_total: usize = maneuvers.iter().map(|m| m.z.nrows()).sum();
    for iteration in 1..=config.max_iterations {
        let ev = evaluate(structure, &p, maneuvers, &r)
            .map_err(|why| OeError::Diverged { iteration, why })?;
        // (3.41), with one inverse serving the step and the standard errors.
        let (m_inv, rank) = pseudo_inverse(&ev.information, config.svd_cutoff);
        let mut step = &m_inv * &ev.gradient;
        let crb_std = m_inv.diagonal().map(|v| v.max(0.0).sqrt());
        if rank < theta.len() {
            return Err(singular(&ev.information, rank, &names, config.svd_cutoff));
        }
        // Step halving until the cost falls (same R for the comparison), then
        // Levenberg-Marquardt damping (M + mu diag M) when halving does not help.
        let try_step = |step: &DVector<f64>| {
            let trial_theta = &theta + step;
            let mut trial = p.clone();
            structure.unpack(&trial_theta, &mut trial);
            match cost(structure, &trial, maneuvers, &r) {
                Ok((j, rss)) if j <= ev.cost => Some((trial_theta, trial, rss)),
                _ => None,
            }
        };
        let mut accepted = None;
        for _ in 0..MAX_HALVINGS {
            accepted = try_step(&step);
            if accepted.is_some() {
                break;
            }
            step *= 0.5;
        }
        if accepted.is_none() {
            let mut mu = LM_MU_START;
            while accepted.is_none() && mu <= LM_MU_MAX {
                let mut damped = ev.information.clone();
                for i in 0..damped.nrows() {
                    damped[(i, i)] *= 1.0 + mu;
                }
                let (damped_inv, _) = pseudo_inverse(&damped, config.svd_cutoff);
                step = &damped_inv * &ev.gradient;
                accepted = try_step(&step);
                mu *= 10.0;
            }
        }
        let Some((new_theta, new_p, rss)) = accepted else {
            // No descent along the Gauss-Newton direction: at the minimum to rounding.
            cost_history.push(0.5 * n_total as f64 * r.iter().map(|v| v.ln()).sum::<f64>());
            return fitted.finish(p, theta, r, cost_history, iteration);
        };
        let gradient_scaled = ev
            .gradient
            .iter()
            .zip(crb_std.iter())
            .map(|(g, s)| (g * s).abs())
            .fold(0.0, f64::max);
        let max_step_over_std = step
            .iter()
            .zip(crb_std.iter())
            .map(|(d, s)| d.abs() / s.max(f64::MIN_POSITIVE))
            .fold(0.0, f64::max);
        theta = new_theta;
        p = new_p;
        // (3.42) from the accepted step's residuals.
        let r_new = (rss / n_total as f64).map(|x| x.max(R_FLOOR));
        let r_change = (0..n)
            .map(|i| ((r_new[i] - r[i]) / r[i]).abs())
            .fold(0.0, f64::max);
        r = r_new;
        // With R re-estimated from the residuals, J = N n / 2 whatever the fit, so the cost
        // that measures progress is the maximum-likelihood one, (N/2) ln det R (Klein &
        // Morelli 2006, eq. 6.26), which the relaxation of R and theta drives down.
        let ml_cost = 0.5 * n_total as f64 * r.iter().map(|v| v.ln()).sum::<f64>();
        last_rel_change = cost_history.last().map_or(f64::INFINITY, |&c: &f64| {
            (c - ml_cost).abs() / c.abs().max(1.0)
        });
        cost_history.push(ml_cost);
        observer.iteration(&IterationReport {
            iteration,
            cost: ml_cost,
            max_step_over_std,
            relative_cost_change: last_rel_change,
            r_change,
            gradient_scaled,
        });
        if last_rel_change < config.cost_rel_tol
            && max_step_over_std < config.step_over_std_tol
            && r_change < config.r_rel_tol
        {
            return fitted.finish(p, theta, r, cost_history, iteration);
        }
    }
    Err(OeError::NotConverged {
        iterations: config.max_iterations,
        cost: cost_history.last().copied().unwrap_or(f64::NAN),
        relative_change: last_rel_change,
    })
}

struct Fitted<'a> {
    structure: &'a Structure,
    maneuvers: &'a [Maneuver],
    cutoff: f64,
    names: Vec<String>,
}

impl Fitted<'_> {
    /// The result at the converged parameters: M and both kinds of standard error from one
    /// final sensitivity pass with the final R.
    fn finish(
        &self,
        params: Parameters,
        theta: DVector<f64>,
        r_hat: DVector<f64>,
        cost_history: Vec<f64>,
        iterations: usize,
    ) -> Result<OeResult, OeError> {
        let theta_names = self.names.clone();
        let (information, theta_std) =
            coloured_residual_std(self.structure, &params, self.maneuvers, &r_hat, self.cutoff)
                .map_err(|why| OeError::Diverged {
                    iteration: iterations,
                    why,
                })?;
        let theta_std_white = crb_std(&information, self.cutoff);
        Ok(OeResult {
            params,
            theta,
            theta_std,
            theta_std_white,
            theta_names,
            r_hat,
            cost_history,
            iterations,
            stop_reason: StopReason::Converged,
            information,
        })
    }
}

/// M^-1 through the scaled pseudo-inverse (cut-off 1e-10).
pub(crate) fn covariance(information: &DMatrix<f64>) -> DMatrix<f64> {
    pseudo_inverse(information, 1e-10).0
}

/// Cramer-Rao standard errors sqrt(diag(M^-1)) through the scaled pseudo-inverse.
fn crb_std(information: &DMatrix<f64>, cutoff: f64) -> DVector<f64> {
    pseudo_inverse(information, cutoff)
        .0
        .diagonal()
        .map(|v| v.max(0.0).sqrt())
}

fn singular(information: &DMatrix<f64>, rank: usize, names: &[String], cutoff: f64) -> OeError {
    let svd = scaled(information).0.svd(false, true);
    let eps = cutoff * svd.singular_values.max();
    let mut weak = Vec::new();
    if let Some(v_t) = &svd.v_t {
        for (k, s) in svd.singular_values.iter().enumerate() {
            if *s <= eps {
                // The parameter that dominates the null direction.
                let row = v_t.row(k);
                let idx = row
                    .iter()
                    .enumerate()
                    .max_by(|x, y| x.1.abs().total_cmp(&y.1.abs()))
                    .map_or(0, |(i, _)| i);
                weak.push(names[idx].clone());
            }
        }
    }
    OeError::SingularInformationMatrix {
        rank,
        n_theta: names.len(),
        names: weak,
    }
}

/// R = diag(1/N sum v v') over all maneuvers (3.42), floored to avoid a zero weight.
fn residual_covariance(
    structure: &Structure,
    p: &Parameters,
    maneuvers: &[Maneuver],
) -> Result<DVector<f64>, String> {
    let n = structure.n_out();
    let mut sum = DVector::zeros(n);
    let mut count = 0usize;
    for (k, m) in maneuvers.iter().enumerate() {
        let v = &m.z - simulate_outputs(structure, p, k, m);
        for i in 0..n {
            sum[i] += v.column(i).norm_squared();
        }
        count += m.z.nrows();
    }
    let r = sum / count as f64;
    if !r.iter().all(|x| x.is_finite()) {
        return Err("non-finite residuals".to_owned());
    }
    Ok(r.map(|x| x.max(R_FLOOR)))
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
        if man.u.ncols() != m || man.z.ncols() != n_out || man.u.nrows() != man.z.nrows() {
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
                row: 0,
                c_offset: DVector::from_vec(vec![0.3, -0.1]),
            }],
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
        let man = |phase: f64| Maneuver {
            dt_s: 0.05,
            u: DMatrix::from_fn(80, 1, |i, _| ((i as f64) * 0.2 + phase).sin()),
            z: DMatrix::from_fn(80, 3, |i, j| 0.01 * (i as f64 + j as f64).cos()),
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
