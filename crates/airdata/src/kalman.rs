//! The gated Joseph-form measurement update every filter here uses (thesis (4.25), (4.26)).

use crate::Innovation;
use nalgebra::{SMatrix, SVector};

/// Applies `nu = z - h(x)` with Jacobian `H` and noise `R` to the covariance `p` and returns
/// the error-state correction `dx` with the innovation record, or only the record if the
/// normalised innovation squared `nu' S^-1 nu` exceeds `gate_chi2` (or S is not positive
/// definite), in which case `p` is untouched.
///
/// $$ S = HPH^\top + R,\quad K = PH^\top S^{-1},\quad \delta x = K\nu,\quad
///    P \leftarrow (I-KH)P(I-KH)^\top + KRK^\top $$
///
/// The Joseph form is evaluated as `A = P - K (H P)`, `P = A - (A H') K' + K R K'` (the same
/// matrix with no n x n x n product), then symmetrised.
pub fn joseph_update<const N: usize, const M: usize>(
    p: &mut SMatrix<f64, N, N>,
    nu: &SVector<f64, M>,
    h: &SMatrix<f64, M, N>,
    r: &SMatrix<f64, M, M>,
    gate_chi2: f64,
) -> (Option<SVector<f64, N>>, Innovation) {
    let ph = *p * h.transpose();
    let s = h * ph + r;
    let rejected = |nis: f64| {
        (
            None,
            Innovation {
                nis,
                dof: M,
                accepted: false,
                inflated: false,
            },
        )
    };
    let Some(s_chol) = s.cholesky() else {
        return rejected(f64::INFINITY);
    };
    let nis = nu.dot(&s_chol.solve(nu));
    // A NaN NIS fails the gate too.
    let within = matches!(
        nis.partial_cmp(&gate_chi2),
        Some(std::cmp::Ordering::Less | std::cmp::Ordering::Equal)
    );
    if !within {
        return rejected(nis);
    }
    let k = s_chol.solve(&ph.transpose()).transpose();
    let dx = k * nu;
    let a = *p - k * ph.transpose();
    let ah = a * h.transpose();
    *p = a - ah * k.transpose() + k * r * k.transpose();
    symmetrize(p);
    (
        Some(dx),
        Innovation {
            nis,
            dof: M,
            accepted: true,
            inflated: false,
        },
    )
}

/// The factor `l >= 1` by which P must grow for the innovation `nu` to be as likely as its
/// degrees of freedom say: `nu' (l HPH' + R)^-1 nu = M` (bisection on `log l`; the left side
/// falls monotonically in `l`). `None` if even `l = 1e12` does not get there.
pub fn consistent_scale<const M: usize>(
    nu: &SVector<f64, M>,
    hph: &SMatrix<f64, M, M>,
    r: &SMatrix<f64, M, M>,
) -> Option<f64> {
    let nis_at = |l: f64| {
        (hph * l + r)
            .cholesky()
            .map_or(f64::INFINITY, |c| nu.dot(&c.solve(nu)))
    };
    let target = M as f64;
    if nis_at(1.0) <= target {
        return Some(1.0);
    }
    if nis_at(1e12) > target {
        return None;
    }
    let (mut lo, mut hi) = (0.0f64, 12.0f64); // log10 of l
    for _ in 0..40 {
        let mid = 0.5 * (lo + hi);
        if nis_at(10f64.powf(mid)) > target {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    Some(10f64.powf(hi))
}

/// `P <- (P + P') / 2` in place (the same bits as the expression, without its two
/// temporaries: each pair is averaged once and written to both places).
pub(crate) fn symmetrize<const N: usize>(p: &mut SMatrix<f64, N, N>) {
    for j in 0..N {
        for i in (j + 1)..N {
            let v = 0.5 * (p[(i, j)] + p[(j, i)]);
            p[(i, j)] = v;
            p[(j, i)] = v;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Matrix2, Vector2};

    /// The Joseph update of a scalar state measured directly is the textbook one:
    /// P+ = P R / (P + R), x+ = x + P / (P + R) nu.
    #[test]
    fn scalar_update_matches_the_closed_form() {
        let mut p = SMatrix::<f64, 1, 1>::new(4.0);
        let (dx, inn) = joseph_update(
            &mut p,
            &SVector::<f64, 1>::new(2.0),
            &SMatrix::<f64, 1, 1>::new(1.0),
            &SMatrix::<f64, 1, 1>::new(1.0),
            10.0,
        );
        assert!((p[(0, 0)] - 0.8).abs() < 1e-12);
        assert!((dx.unwrap()[0] - 1.6).abs() < 1e-12);
        assert!((inn.nis - 0.8).abs() < 1e-12); // 2^2 / (4 + 1)
    }

    #[test]
    fn an_innovation_beyond_the_gate_leaves_p_alone() {
        let mut p = Matrix2::new(1.0, 0.2, 0.2, 2.0);
        let before = p;
        let (dx, inn) = joseph_update(
            &mut p,
            &Vector2::new(30.0, 0.0),
            &Matrix2::identity(),
            &Matrix2::identity(),
            9.0,
        );
        assert!(dx.is_none() && !inn.accepted);
        assert_eq!(p, before);
    }

    #[test]
    fn consistent_scale_brings_the_nis_to_its_degrees_of_freedom() {
        let nu = Vector2::new(10.0, -4.0);
        let hph = Matrix2::new(1.0, 0.1, 0.1, 0.5);
        let r = Matrix2::identity() * 0.1;
        let l = consistent_scale(&nu, &hph, &r).unwrap();
        let nis = nu.dot(&(hph * l + r).cholesky().unwrap().solve(&nu));
        assert!((nis - 2.0).abs() < 1e-6, "nis {nis} at l = {l}");
    }
}
