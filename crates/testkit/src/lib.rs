//! Test helpers for the aerofit workspace (dev-dependency only, never published): where the
//! fixture flights are, and a central-difference Jacobian to check analytic derivatives
//! against.
#![deny(missing_docs)]

use nalgebra::{DMatrix, DVector};
use std::path::PathBuf;

/// The workspace root (this crate sits at `crates/testkit`).
pub fn workspace_root() -> PathBuf {
    PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../.."))
}

/// `flights/`, the bundled sample flights.
pub fn bundled_flights_dir() -> PathBuf {
    workspace_root().join("flights")
}

/// `flights/jsbsim/`, the independent JSBSim flights bundled with the workspace (Parquet, with
/// their sidecars; `flights/jsbsim/README.md` says how they were made).
///
/// # Panics
/// When the folder is absent: tests that need independent data must fail loudly, not pass
/// silently on a checkout without it.
pub fn jsbsim_flights_dir() -> PathBuf {
    let dir = bundled_flights_dir().join("jsbsim");
    assert!(
        dir.is_dir(),
        "{} is missing: the bundled JSBSim flights are needed by this test",
        dir.display()
    );
    dir
}

/// `flights/jsbsim/NAME.parquet`, one bundled JSBSim flight by its name.
///
/// # Panics
/// When the file is absent (see [`jsbsim_flights_dir`]).
pub fn jsbsim_flight(name: &str) -> PathBuf {
    let path = jsbsim_flights_dir().join(format!("{name}.parquet"));
    assert!(path.is_file(), "{} is missing", path.display());
    path
}

/// Central-difference Jacobian df/dx at `x` with step `h` per coordinate.
///
/// $$ J_{ij} = \frac{f_i(x + h e_j) - f_i(x - h e_j)}{2h} $$
///
/// Truncation error O(h^2 f'''), rounding O(eps |f| / h).
pub fn central_difference_jacobian(
    f: impl Fn(&DVector<f64>) -> DVector<f64>,
    x: &DVector<f64>,
    h: f64,
) -> DMatrix<f64> {
    let n = x.len();
    let m = f(x).len();
    let mut jac = DMatrix::zeros(m, n);
    for j in 0..n {
        let mut xp = x.clone();
        xp[j] += h;
        let mut xm = x.clone();
        xm[j] -= h;
        jac.set_column(j, &((f(&xp) - f(&xm)) / (2.0 * h)));
    }
    jac
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn jacobian_of_a_known_function() {
        // f(x) = [x0^2 x1, sin(x1)]: J = [[2 x0 x1, x0^2], [0, cos(x1)]].
        let f = |x: &DVector<f64>| DVector::from_vec(vec![x[0] * x[0] * x[1], x[1].sin()]);
        let x = DVector::from_vec(vec![1.5, -0.7]);
        let jac = central_difference_jacobian(f, &x, 1e-5);
        let want = DMatrix::from_row_slice(2, 2, &[2.0 * 1.5 * -0.7, 2.25, 0.0, (-0.7f64).cos()]);
        assert!((jac - want).amax() < 1e-9);
    }
}
