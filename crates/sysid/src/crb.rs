//! Information-matrix inversion and standard errors: Cramer-Rao bounds, with the correction
//! for coloured residuals.
#![allow(non_snake_case)]

use crate::sensitivity::{Evaluation, Propagator, WeightedPass, transposed_view};
use crate::{OeError, Structure};
use nalgebra::{DMatrix, DVector};

/// Longest residual-autocorrelation lag used by the coloured-residual correction [samples].
pub(crate) const MAX_CORRELATION_LAG: usize = 100;

/// Standard errors corrected for coloured residuals (Morelli & Klein 1997).
///
/// $$ \mathrm{Cov}(\hat\theta) = M^{-1}\Big[\sum_i\sum_j S_i^\top R^{-1}\hat R_{vv}(i-j)R^{-1}S_j\Big]M^{-1} $$
///
/// with the residual autocovariance per output estimated from the residuals, summed out to
/// the lag where the autocorrelation first falls below zero (at most 100 samples), within
/// each maneuver. Plain Cramer-Rao bounds assume white residuals and understate the real
/// scatter 2-5 times when modelling error colours them.
///
/// Works from the evaluation's own weighted pass (sensitivities and residuals times
/// R^-1/2) and the inverse of its M that the iteration already formed (`m_inv`), so M and
/// the middle term come from the same parameters and R with no second simulation: with
/// both sides weighted, the weighted autocovariance carries the remaining R^-1 R^-1.
///
/// # References
/// Morelli & Klein, "Accuracy of aerodynamic model parameters estimated from flight test
/// data", J. Guidance 20(1), 1997; Klein & Morelli 2006, §6.4.
pub(crate) fn coloured_residual_std(
    structure: &Structure,
    evaluation: &Evaluation,
    m_inv: &DMatrix<f64>,
) -> DVector<f64> {
    let passes: Vec<ParameterPass<'_>> = evaluation
        .passes
        .iter()
        .enumerate()
        .map(|(k, pass)| {
            ParameterPass::new(
                structure.n_out(),
                pass,
                None,
                Propagator::local(structure, k),
            )
        })
        .collect();
    coloured_std(structure.n_out(), &passes, m_inv)
}

/// One maneuver's weighted sensitivities (`rows_t`, local parameters by `n_out` samples'
/// columns, as [`crate::sensitivity::WeightedPass`]) with, in `extra_rows_t`, those of further
/// parameters in the same layout (the delays, [`crate::delay`]), its weighted residuals and
/// their autocovariances, and the global index of each local parameter (`rows_t`'s, then
/// `extra_rows_t`'s).
pub(crate) struct ParameterPass<'a> {
    pub(crate) rows_t: &'a DMatrix<f64>,
    pub(crate) extra_rows_t: Option<&'a DMatrix<f64>>,
    pub(crate) residual: &'a DVector<f64>,
    /// Per output, [`residual_autocovariance`] of its residual.
    pub(crate) autocovariance: &'a [Vec<f64>],
    pub(crate) local: Vec<usize>,
}

impl<'a> ParameterPass<'a> {
    pub(crate) fn new(
        n: usize,
        pass: &'a WeightedPass,
        extra_rows_t: Option<&'a DMatrix<f64>>,
        local: Vec<usize>,
    ) -> Self {
        Self {
            rows_t: &pass.rows_t,
            extra_rows_t,
            residual: &pass.residual,
            autocovariance: pass.autocovariance(n),
            local,
        }
    }

    /// Output i's sensitivity column at sample t over every local parameter, into `dst`.
    fn gather(&self, n: usize, i: usize, t: usize, dst: &mut [f64]) {
        let n_rows = self.rows_t.nrows();
        let col = t * n + i;
        dst[..n_rows].copy_from_slice(&self.rows_t.as_slice()[col * n_rows..(col + 1) * n_rows]);
        if let Some(extra) = self.extra_rows_t {
            let n_extra = extra.nrows();
            dst[n_rows..].copy_from_slice(&extra.as_slice()[col * n_extra..(col + 1) * n_extra]);
        }
    }
}

/// [`coloured_residual_std`] over any parameter set: `m_inv` is the inverse information
/// matrix of all the parameters the passes' `local` indices name.
pub(crate) fn coloured_std(
    n: usize,
    passes: &[ParameterPass<'_>],
    m_inv: &DMatrix<f64>,
) -> DVector<f64> {
    let n_theta = m_inv.nrows();
    let mut middle = DMatrix::zeros(n_theta, n_theta);
    for pass in passes {
        let local = &pass.local;
        let n_local = local.len();
        let len = pass.residual.len() / n;
        for i in 0..n {
            // Output i's weighted sensitivity columns, gathered contiguously.
            let mut rows = DMatrix::zeros(n_local, len);
            for (t, dst) in rows.as_mut_slice().chunks_exact_mut(n_local).enumerate() {
                pass.gather(n, i, t, dst);
            }
            let lags = &pass.autocovariance[i];
            // sum_t sum_s c(|t - s|) a_t a_s^T = c(0) A A^T + L + L^T with
            // L = sum_t a_t f_t^T, f_t = sum_{tau >= 1} c(tau) a_{t + tau}: one one-sided FIR
            // and two matrix products instead of a product per lag. In column-major storage
            // a shift of `lag` samples is a shift of `lag n_local` entries, so each lag is one
            // contiguous multiply-add.
            let mut ahead = DMatrix::zeros(n_local, len);
            let src = rows.as_slice();
            let dst = ahead.as_mut_slice();
            for (lag, &c) in lags.iter().enumerate().skip(1) {
                let shift = lag * n_local;
                for (d, s) in dst[..src.len() - shift].iter_mut().zip(&src[shift..]) {
                    *d += c * s;
                }
            }
            let one_sided = &rows * transposed_view(&ahead);
            let gram = &rows * transposed_view(&rows);
            let block = gram * lags[0] + &one_sided + one_sided.transpose();
            for (ai, &ga) in local.iter().enumerate() {
                for (bi, &gb) in local.iter().enumerate() {
                    middle[(ga, gb)] += block[(ai, bi)];
                }
            }
        }
    }
    let cov = m_inv * middle * m_inv;
    cov.diagonal().map(|v| v.max(0.0).sqrt())
}

/// The autocovariance of one output's residual `res` within a maneuver, from lag 0 to the
/// last lag before it is first no longer positive (at most [`MAX_CORRELATION_LAG`], and a
/// quarter of the maneuver).
pub(crate) fn residual_autocovariance(res: &[f64]) -> Vec<f64> {
    let len = res.len();
    let mean = res.iter().sum::<f64>() / len as f64;
    let autocov = |lag: usize| {
        (0..len - lag)
            .map(|t| (res[t] - mean) * (res[t + lag] - mean))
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
    lags
}

/// [`coloured_std`] of the parameters `which` alone: the coloured-residual variance of
/// parameter j is `v' Mid v` with `v = M^-1 e_j`, so each output's sensitivities are first
/// projected on v (one sequence per output and maneuver) and the residual autocovariance
/// applied to that sequence, instead of forming the whole middle term.
pub(crate) fn coloured_std_of(
    n: usize,
    passes: &[ParameterPass<'_>],
    m_inv: &DMatrix<f64>,
    which: &[usize],
) -> Vec<f64> {
    let mut variance = vec![0.0; which.len()];
    for pass in passes {
        let local = &pass.local;
        let n_local = local.len();
        let len = pass.residual.len() / n;
        // Per parameter of `which`, its column of M^-1 over the pass's local parameters.
        let directions: Vec<Vec<f64>> = which
            .iter()
            .map(|&j| local.iter().map(|&g| m_inv[(g, j)]).collect())
            .collect();
        let mut column = vec![0.0; n_local];
        for i in 0..n {
            let lags = &pass.autocovariance[i];
            // b[e][t]: output i's sensitivity at sample t projected on direction e.
            let mut b = vec![vec![0.0; len]; which.len()];
            for t in 0..len {
                pass.gather(n, i, t, &mut column);
                for (b_e, v) in b.iter_mut().zip(&directions) {
                    b_e[t] = column.iter().zip(v).map(|(a, v)| a * v).sum();
                }
            }
            for (var, b) in variance.iter_mut().zip(&b) {
                // sum_t sum_s c(|t - s|) b_t b_s.
                *var += lags[0] * b.iter().map(|x| x * x).sum::<f64>();
                for (lag, &c) in lags.iter().enumerate().skip(1) {
                    *var += 2.0
                        * c
                        * b[..len - lag]
                            .iter()
                            .zip(&b[lag..])
                            .map(|(x, y)| x * y)
                            .sum::<f64>();
                }
            }
        }
    }
    variance.into_iter().map(|v| v.max(0.0).sqrt()).collect()
}

/// M scaled to unit diagonal, D^-1 M D^-1 with D = sqrt(diag M), so that the singular-value
/// cut-off compares parameters of different units fairly (an rpm derivative is 1e-3 of a
/// rate derivative), and the scale D.
pub(crate) fn scaled(information: &DMatrix<f64>) -> (DMatrix<f64>, DVector<f64>) {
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
pub(crate) fn pseudo_inverse(information: &DMatrix<f64>, cutoff: f64) -> (DMatrix<f64>, usize) {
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

/// [`pseudo_inverse`] exploiting the structure of M: the per-maneuver parameters (initial
/// state, bias) of different maneuvers do not interact, so M = [[A, B], [B', D]] with D
/// block-diagonal (one `n_per` block per maneuver). Then, with S = A - B D^-1 B' (the Schur
/// complement, n_shared square),
///
/// $$ M^{-1} = \begin{bmatrix} S^{-1} & -S^{-1} X^\top \\ -X S^{-1} & D^{-1} + X S^{-1} X^\top \end{bmatrix},\quad X = D^{-1} B^\top $$
///
/// costs O(n_man n_per^3 + n_shared^3) instead of O((n_shared + n_man n_per)^3). Falls back
/// to the general path when a Cholesky pivot of a block falls below `cutoff`.
pub(crate) fn pseudo_inverse_blocked(
    information: &DMatrix<f64>,
    n_shared: usize,
    n_per: usize,
    cutoff: f64,
) -> (DMatrix<f64>, usize) {
    let n = information.nrows();
    if n_per == 0 || n <= n_shared || !(n - n_shared).is_multiple_of(n_per) {
        return pseudo_inverse(information, cutoff);
    }
    let (m, d) = scaled(information);
    let n_man = (n - n_shared) / n_per;
    let pivots_ok = |chol: &nalgebra::Cholesky<f64, nalgebra::Dyn>| {
        chol.l_dirty().diagonal().iter().all(|&l| l * l > cutoff)
    };
    let mut x_blocks = Vec::with_capacity(n_man);
    let mut d_invs = Vec::with_capacity(n_man);
    let mut schur = m.view((0, 0), (n_shared, n_shared)).into_owned();
    for k in 0..n_man {
        let o = n_shared + k * n_per;
        let Some(chol) = m.view((o, o), (n_per, n_per)).into_owned().cholesky() else {
            return pseudo_inverse(information, cutoff);
        };
        if !pivots_ok(&chol) {
            return pseudo_inverse(information, cutoff);
        }
        let b_t = m.view((o, 0), (n_per, n_shared)).into_owned();
        let x = chol.solve(&b_t); // D_k^-1 B_k'
        schur -= b_t.transpose() * &x;
        d_invs.push(chol.inverse());
        x_blocks.push(x);
    }
    let Some(s_chol) = schur.cholesky() else {
        return pseudo_inverse(information, cutoff);
    };
    if !pivots_ok(&s_chol) {
        return pseudo_inverse(information, cutoff);
    }
    let s_inv = s_chol.inverse();
    let mut inv = DMatrix::zeros(n, n);
    inv.view_mut((0, 0), (n_shared, n_shared)).copy_from(&s_inv);
    let xs: Vec<DMatrix<f64>> = x_blocks.iter().map(|x| x * &s_inv).collect(); // X_k S^-1
    for k in 0..n_man {
        let o = n_shared + k * n_per;
        let top_right = -xs[k].transpose();
        inv.view_mut((0, o), (n_shared, n_per))
            .copy_from(&top_right);
        inv.view_mut((o, 0), (n_per, n_shared))
            .copy_from(&top_right.transpose());
        for (l, x_l) in x_blocks.iter().enumerate().skip(k) {
            let ol = n_shared + l * n_per;
            let mut block = &xs[k] * x_l.transpose();
            if k == l {
                block += &d_invs[k];
            }
            inv.view_mut((o, ol), (n_per, n_per)).copy_from(&block);
            if l != k {
                inv.view_mut((ol, o), (n_per, n_per))
                    .copy_from(&block.transpose());
            }
        }
    }
    (
        DMatrix::from_fn(n, n, |i, j| inv[(i, j)] / (d[i] * d[j])),
        n,
    )
}

/// M^-1 through the scaled pseudo-inverse (cut-off 1e-10).
pub(crate) fn covariance(information: &DMatrix<f64>) -> DMatrix<f64> {
    pseudo_inverse(information, 1e-10).0
}

/// Cramer-Rao standard errors sqrt(diag(M^-1)) through the scaled pseudo-inverse.
pub(crate) fn crb_std(information: &DMatrix<f64>, cutoff: f64) -> DVector<f64> {
    pseudo_inverse(information, cutoff)
        .0
        .diagonal()
        .map(|v| v.max(0.0).sqrt())
}

pub(crate) fn singular(
    information: &DMatrix<f64>,
    rank: usize,
    names: &[String],
    cutoff: f64,
) -> OeError {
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

#[cfg(test)]
mod tests {
    use super::*;

    /// Uniform numbers in [-0.5, 0.5) from a linear congruential generator seeded `seed`.
    fn uniform(mut seed: u64) -> impl FnMut() -> f64 {
        move || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        }
    }

    /// The block inverse equals the general one on a random SPD matrix of the OE shape.
    #[test]
    fn block_inverse_matches_the_general_inverse() {
        let (n_shared, n_per, n_man) = (5, 3, 4);
        let n = n_shared + n_per * n_man;
        // SPD with the OE sparsity: J' J where maneuver blocks of J do not overlap.
        let mut j = DMatrix::zeros(3 * n, n);
        let mut next = uniform(7);
        for r in 0..3 * n {
            let k = r % n_man;
            for c in 0..n_shared {
                j[(r, c)] = next();
            }
            for c in 0..n_per {
                j[(r, n_shared + k * n_per + c)] = next();
            }
        }
        let m = j.transpose() * &j + DMatrix::identity(n, n) * 1e-3;
        let (general, _) = pseudo_inverse(&m, 1e-12);
        let (blocked, rank) = pseudo_inverse_blocked(&m, n_shared, n_per, 1e-12);
        assert_eq!(rank, n);
        let err = (&general - &blocked).amax() / general.amax();
        assert!(err < 1e-10, "relative difference {err}");
    }

    /// The projected coloured-residual standard errors of a few parameters equal those
    /// entries of the full ones, on passes with coloured residuals (a first-order filter of
    /// white noise, so that several lags count) and overlapping local parameters.
    #[test]
    fn projected_coloured_std_matches_the_full_one() {
        let mut next = uniform(11);
        let (n_out, n_theta, len) = (3, 9, 400);
        let locals = [vec![0, 1, 2, 3, 4, 5], vec![0, 1, 2, 6, 7, 8]];
        // The last local parameter of each pass comes as an extra row.
        let mut weighted = Vec::new();
        let mut extras = Vec::new();
        for local in &locals {
            let rows_t = DMatrix::from_fn(local.len() - 1, len * n_out, |_, _| next());
            extras.push(DMatrix::from_fn(1, len * n_out, |_, _| next()));
            let mut coloured = vec![0.0; n_out];
            let residual = DVector::from_fn(len * n_out, |k, _| {
                let c = &mut coloured[k % n_out];
                *c = 0.9 * *c + next();
                *c
            });
            weighted.push(WeightedPass::new(rows_t, residual));
        }
        let passes: Vec<ParameterPass<'_>> = locals
            .iter()
            .zip(weighted.iter().zip(&extras))
            .map(|(local, (pass, extra))| {
                ParameterPass::new(n_out, pass, Some(extra), local.clone())
            })
            .collect();
        assert!(passes[0].autocovariance[0].len() > 3, "coloured residuals");
        let a = DMatrix::from_fn(n_theta, n_theta, |_, _| next());
        let m_inv = &a * a.transpose() + DMatrix::identity(n_theta, n_theta);
        let full = coloured_std(n_out, &passes, &m_inv);
        let which = [1, 4, 8];
        let projected = coloured_std_of(n_out, &passes, &m_inv, &which);
        for (&j, p) in which.iter().zip(&projected) {
            assert!(
                ((p - full[j]) / full[j]).abs() < 1e-12,
                "{j}: {p} against {}",
                full[j]
            );
        }
    }
}
