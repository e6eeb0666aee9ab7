//! Exact zero-order-hold discretisation.
#![allow(non_snake_case)]

use nalgebra::{DMatrix, DVector};

/// The discrete-time system x_{k+1} = Phi x_k + Gamma u_k + gamma_bias.
#[derive(Clone, Debug, PartialEq)]
pub struct Discrete {
    /// State transition Phi = e^{A dt}.
    pub phi: DMatrix<f64>,
    /// Input matrix Gamma = (int_0^dt e^{A s} ds) B.
    pub gamma: DMatrix<f64>,
    /// Bias term (int_0^dt e^{A s} ds) bias.
    pub gamma_bias: DVector<f64>,
}

/// Zero-order-hold discretisation of x_dot = A x + B u + bias over `dt_s`.
///
/// $$ \exp\left(\begin{bmatrix}A & B & b\\ 0 & 0 & 0\end{bmatrix}\Delta t\right) =
///    \begin{bmatrix}\Phi & \Gamma & \gamma_b\\ 0 & I & 0 \\ 0 & 0 & 1\end{bmatrix} $$
///
/// exact for inputs held constant over each sample interval, which is how the flight
/// computer applied and logged them.
///
/// # References
/// Van Loan, "Computing integrals involving the matrix exponential", IEEE TAC 23(3), 1978.
pub fn discretise(a: &DMatrix<f64>, b: &DMatrix<f64>, bias: &DVector<f64>, dt_s: f64) -> Discrete {
    let n = a.nrows();
    let m = b.ncols();
    let mut aug = DMatrix::zeros(n + m + 1, n + m + 1);
    aug.view_mut((0, 0), (n, n)).copy_from(a);
    aug.view_mut((0, n), (n, m)).copy_from(b);
    aug.view_mut((0, n + m), (n, 1)).copy_from(bias);
    let e = (aug * dt_s).exp();
    Discrete {
        phi: e.view((0, 0), (n, n)).into_owned(),
        gamma: e.view((0, n), (n, m)).into_owned(),
        gamma_bias: e.view((0, n + m), (n, 1)).column(0).into_owned(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn scalar_system_matches_closed_form() {
        // x_dot = a x + b u + c: Phi = e^{a dt}, Gamma = b (e^{a dt} - 1)/a.
        let (a, b, c, dt) = (-2.0, 3.0, 0.5, 0.02);
        let d = discretise(
            &DMatrix::from_element(1, 1, a),
            &DMatrix::from_element(1, 1, b),
            &DVector::from_element(1, c),
            dt,
        );
        let phi = (a * dt).exp();
        assert!((d.phi[(0, 0)] - phi).abs() < 1e-14);
        assert!((d.gamma[(0, 0)] - b * (phi - 1.0) / a).abs() < 1e-14);
        assert!((d.gamma_bias[0] - c * (phi - 1.0) / a).abs() < 1e-14);
    }
}
