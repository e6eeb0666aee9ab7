//! Equation-error start: least squares on smoothed state derivatives (thesis Sec. 3.2.2,
//! "Initialization"; Klein & Morelli 2006 ch. 5).

use crate::{Maneuver, Parameters, Structure};
use nalgebra::{DMatrix, DVector};

/// Half-width of the centred moving average applied before differentiating [samples].
const SMOOTH_HALF: usize = 2;

fn smooth(z: &DMatrix<f64>) -> DMatrix<f64> {
    let n = z.nrows();
    DMatrix::from_fn(n, z.ncols(), |k, j| {
        let lo = k.saturating_sub(SMOOTH_HALF);
        let hi = (k + SMOOTH_HALF).min(n - 1);
        z.view((lo, j), (hi - lo + 1, 1)).sum() / (hi - lo + 1) as f64
    })
}

/// Central-difference derivative of each column (one-sided at the ends).
fn derivative(x: &DMatrix<f64>, dt: f64) -> DMatrix<f64> {
    let n = x.nrows();
    DMatrix::from_fn(n, x.ncols(), |k, j| {
        let (a, b) = (k.saturating_sub(1), (k + 1).min(n - 1));
        (x[(b, j)] - x[(a, j)]) / ((b - a) as f64 * dt)
    })
}

/// Equation-error estimate of the free entries, each row of x_dot = A x + B u + bias on its
/// own, with the fixed entries of `fixed` moved to the left-hand side.
///
/// $$ \dot{\tilde x}_i - \sum_{j\ \mathrm{fixed}} A_{ij}\tilde x_j = \sum_{j\ \mathrm{free}} A_{ij}\tilde x_j
///    + \sum_{j\ \mathrm{free}} B_{ij} u_j + b_{i,maneuver} $$
///
/// with x-tilde the smoothed measured states and u the inputs at the same instants
/// ([`Maneuver::u_direct`]); solved by SVD least squares. The initial states are the
/// smoothed first samples.
pub fn equation_error(
    structure: &Structure,
    fixed: &Parameters,
    maneuvers: &[Maneuver],
) -> Parameters {
    let n = structure.n();
    let n_man = maneuvers.len();
    let mut p = fixed.clone();
    // The states are the first n outputs (extra outputs such as accelerometers follow).
    let smoothed: Vec<DMatrix<f64>> = maneuvers
        .iter()
        .map(|m| smooth(&m.z.columns(0, n).into_owned()))
        .collect();
    let derivs: Vec<DMatrix<f64>> = smoothed
        .iter()
        .zip(maneuvers)
        .map(|(x, m)| derivative(x, m.dt_s))
        .collect();
    let total: usize = maneuvers.iter().map(|m| m.z.nrows()).sum();
    for row in 0..n {
        let cols_a: Vec<usize> = structure
            .free_a
            .iter()
            .filter(|(i, _)| *i == row)
            .map(|&(_, j)| j)
            .collect();
        let cols_b: Vec<usize> = structure
            .free_b
            .iter()
            .filter(|(i, _)| *i == row)
            .map(|&(_, j)| j)
            .collect();
        let has_bias = structure.free_bias.contains(&row);
        let n_reg = cols_a.len() + cols_b.len() + if has_bias { n_man } else { 0 };
        if n_reg == 0 {
            continue;
        }
        let mut x = DMatrix::zeros(total, n_reg);
        let mut y = DVector::zeros(total);
        let mut r = 0;
        for (k, m) in maneuvers.iter().enumerate() {
            for s in 0..m.z.nrows() {
                let mut lhs = derivs[k][(s, row)];
                for j in 0..n {
                    if !cols_a.contains(&j) {
                        lhs -= fixed.a[(row, j)] * smoothed[k][(s, j)];
                    }
                }
                for j in 0..structure.m() {
                    if !cols_b.contains(&j) {
                        lhs -= fixed.b[(row, j)] * m.u_direct[(s, j)];
                    }
                }
                y[r] = lhs;
                for (c, &j) in cols_a.iter().enumerate() {
                    x[(r, c)] = smoothed[k][(s, j)];
                }
                for (c, &j) in cols_b.iter().enumerate() {
                    x[(r, cols_a.len() + c)] = m.u_direct[(s, j)];
                }
                if has_bias {
                    x[(r, cols_a.len() + cols_b.len() + k)] = 1.0;
                }
                r += 1;
            }
        }
        // Normal equations by Cholesky (the regressor matrix is tall and thin); SVD only when
        // they are singular.
        let xtx = x.tr_mul(&x);
        let xty = x.tr_mul(&y);
        let sol = match xtx.clone().cholesky() {
            Some(chol) => chol.solve(&xty),
            None => match xtx.svd(true, true).solve(&xty, 1e-12) {
                Ok(sol) => sol,
                Err(_) => continue,
            },
        };
        for (c, &j) in cols_a.iter().enumerate() {
            p.a[(row, j)] = sol[c];
        }
        for (c, &j) in cols_b.iter().enumerate() {
            p.b[(row, j)] = sol[cols_a.len() + c];
        }
        if has_bias {
            for k in 0..n_man {
                p.bias[k][row] = sol[cols_a.len() + cols_b.len() + k];
            }
        }
    }
    for (k, x) in smoothed.iter().enumerate() {
        p.x0[k] = x.row(0).transpose();
    }
    p
}
