//! Numerical linearisation of the simulator about a trim, in the model-file-v1 structure.
#![allow(non_snake_case)]

use crate::airframe::{Airframe, Controls};
use crate::eom::{RigidBodyState, derivatives};
use crate::trim::TrimPoint;
use aerofit_core::{Euler, euler_rates, quat_ned_body_from_euler};
use aerofit_model::{Axis, AxisModel, LinearModel, Trim};
use nalgebra::{DMatrix, DVector, SVector, Vector3};

/// Index of the reduced state `[u v w p q r phi theta]` the thesis's linear models use.
pub mod idx {
    /// Air-relative body x velocity u [m/s].
    pub const U: usize = 0;
    /// Air-relative body y velocity v [m/s].
    pub const V: usize = 1;
    /// Air-relative body z velocity w [m/s].
    pub const W: usize = 2;
    /// Roll rate p [rad/s].
    pub const P: usize = 3;
    /// Pitch rate q [rad/s].
    pub const Q: usize = 4;
    /// Yaw rate r [rad/s].
    pub const R: usize = 5;
    /// Roll angle phi [rad].
    pub const PHI: usize = 6;
    /// Pitch angle theta [rad].
    pub const THETA: usize = 7;
    /// Number of reduced states.
    pub const N: usize = 8;
    /// Longitudinal states in model-file order (u, w, q, theta).
    pub const LONGITUDINAL: [usize; 4] = [U, W, Q, THETA];
    /// Lateral states in model-file order (v, p, r, phi).
    pub const LATERAL: [usize; 4] = [V, P, R, PHI];
}

/// Index of the control vector `[elevator aileron rudder rpm]`.
mod input_idx {
    pub const ELEVATOR: usize = 0;
    pub const AILERON: usize = 1;
    pub const RUDDER: usize = 2;
    pub const RPM: usize = 3;
}

type Reduced = SVector<f64, { idx::N }>;

fn controls_from(u: &[f64; 4]) -> Controls {
    Controls {
        elevator_rad: u[input_idx::ELEVATOR],
        aileron_rad: u[input_idx::AILERON],
        rudder_rad: u[input_idx::RUDDER],
        rpm: u[input_idx::RPM],
    }
}

/// The reduced nonlinear model x_dot = f(x, u) in still air: (3.9), (3.10) and the Euler
/// kinematics (3.16), heading-free (flat earth).
fn reduced_dynamics(airframe: &Airframe, altitude_m: f64, x: &Reduced, u: &[f64; 4]) -> Reduced {
    let euler = Euler {
        phi_rad: x[idx::PHI],
        theta_rad: x[idx::THETA],
        psi_rad: 0.0,
    };
    let omega = Vector3::new(x[idx::P], x[idx::Q], x[idx::R]);
    let state = RigidBodyState {
        pos_ned_m: Vector3::new(0.0, 0.0, -altitude_m),
        v_body_mps: Vector3::new(x[idx::U], x[idx::V], x[idx::W]),
        quat_ned_body: quat_ned_body_from_euler(&euler),
        omega_body_radps: omega,
    };
    let d = derivatives(airframe, &state, &controls_from(u), &Vector3::zeros());
    let rates = euler_rates(&euler, &omega); // (3.16)
    let mut x_dot = Reduced::zeros();
    x_dot[idx::U] = d.v_body_dot.x;
    x_dot[idx::V] = d.v_body_dot.y;
    x_dot[idx::W] = d.v_body_dot.z;
    x_dot[idx::P] = d.omega_body_dot.x;
    x_dot[idx::Q] = d.omega_body_dot.y;
    x_dot[idx::R] = d.omega_body_dot.z;
    x_dot[idx::PHI] = rates.x;
    x_dot[idx::THETA] = rates.y;
    x_dot
}

/// Full Jacobians of the reduced model at a trim.
#[derive(Clone, Debug, PartialEq)]
pub struct Linearisation {
    /// df/dx, 8x8, states [u v w p q r phi theta].
    pub a: DMatrix<f64>,
    /// df/du, 8x4, inputs [elevator aileron rudder rpm].
    pub b: DMatrix<f64>,
    /// f at the trim (zero to the trim tolerance).
    pub x_dot_trim: DVector<f64>,
}

/// Relative central-difference steps: states and surfaces, and rpm.
const STEP_STATE: f64 = 1e-5;
const STEP_RPM: f64 = 1e-2;

/// Central-difference Jacobians of the reduced model at `trim`.
///
/// $$ A_{ij} \approx \frac{f_i(x + h e_j, u) - f_i(x - h e_j, u)}{2h} $$
///
/// with h = 1e-5 (m/s, rad/s, rad) and 1e-2 rpm: truncation O(h^2) ~ 1e-10 relative to the
/// curvature, rounding O(eps/h) ~ 1e-11.
pub fn linearise(airframe: &Airframe, trim: &TrimPoint) -> Linearisation {
    let v_air = trim.v_air_body_mps();
    let mut x0 = Reduced::zeros();
    x0[idx::U] = v_air.x;
    x0[idx::V] = v_air.y;
    x0[idx::W] = v_air.z;
    x0[idx::P] = trim.omega_body_radps.x;
    x0[idx::Q] = trim.omega_body_radps.y;
    x0[idx::R] = trim.omega_body_radps.z;
    x0[idx::PHI] = trim.euler.phi_rad;
    x0[idx::THETA] = trim.euler.theta_rad;
    let c = &trim.controls;
    let u0 = [c.elevator_rad, c.aileron_rad, c.rudder_rad, c.rpm];
    let h_alt = trim.spec.altitude_m;
    let f = |x: &Reduced, u: &[f64; 4]| reduced_dynamics(airframe, h_alt, x, u);
    let mut a = DMatrix::zeros(idx::N, idx::N);
    for j in 0..idx::N {
        let mut xp = x0;
        xp[j] += STEP_STATE;
        let mut xm = x0;
        xm[j] -= STEP_STATE;
        let col = (f(&xp, &u0) - f(&xm, &u0)) / (2.0 * STEP_STATE);
        a.column_mut(j).copy_from(&col);
    }
    let mut b = DMatrix::zeros(idx::N, 4);
    for j in 0..4 {
        let h = if j == input_idx::RPM {
            STEP_RPM
        } else {
            STEP_STATE
        };
        let mut up = u0;
        up[j] += h;
        let mut um = u0;
        um[j] -= h;
        let col = (f(&x0, &up) - f(&x0, &um)) / (2.0 * h);
        b.column_mut(j).copy_from(&col);
    }
    let x_dot_trim = DVector::from_column_slice(f(&x0, &u0).as_slice());
    Linearisation { a, b, x_dot_trim }
}

impl Linearisation {
    /// The decoupled block of one axis: A (4x4), B (4x2), bias (4) in model-file order.
    pub fn axis_block(&self, axis: Axis) -> (DMatrix<f64>, DMatrix<f64>, DVector<f64>) {
        let (states, inputs) = match axis {
            Axis::Longitudinal => (idx::LONGITUDINAL, [input_idx::ELEVATOR, input_idx::RPM]),
            Axis::Lateral => (idx::LATERAL, [input_idx::AILERON, input_idx::RUDDER]),
        };
        let a = DMatrix::from_fn(4, 4, |i, j| self.a[(states[i], states[j])]);
        let b = DMatrix::from_fn(4, 2, |i, j| self.b[(states[i], inputs[j])]);
        let bias = DVector::from_fn(4, |i, _| self.x_dot_trim[states[i]]);
        (a, b, bias)
    }
}

/// The linearisation as an `aerofit-linear-model`: the ground truth the identifier is tested
/// against. Cross-axis terms of a turning trim are dropped, as the model-file structure does.
pub fn linear_model(airframe: &Airframe, trim: &TrimPoint) -> LinearModel {
    let lin = linearise(airframe, trim);
    let v_air = trim.v_air_body_mps();
    let c = &trim.controls;
    let mut values = Trim::new();
    for (name, value) in [
        ("airspeed_mps", trim.spec.airspeed_mps),
        ("alpha_rad", trim.alpha_rad),
        ("beta_rad", trim.beta_rad),
        ("u_mps", v_air.x),
        ("v_mps", v_air.y),
        ("w_mps", v_air.z),
        ("p_radps", trim.omega_body_radps.x),
        ("q_radps", trim.omega_body_radps.y),
        ("r_radps", trim.omega_body_radps.z),
        ("phi_rad", trim.euler.phi_rad),
        ("theta_rad", trim.euler.theta_rad),
        ("elevator_rad", c.elevator_rad),
        ("aileron_rad", c.aileron_rad),
        ("rudder_rad", c.rudder_rad),
        ("rpm", c.rpm),
    ] {
        values.set(name, value);
    }
    let v = trim.spec.airspeed_mps;
    let mut model = LinearModel::new(airframe.name, values, [v, v]);
    let (a, b, bias) = lin.axis_block(Axis::Longitudinal);
    model.longitudinal = Some(AxisModel::from_matrices(
        &Axis::Longitudinal.states(),
        &["elevator_rad", "rpm"],
        &a,
        &b,
        &bias,
    ));
    let (a, b, bias) = lin.axis_block(Axis::Lateral);
    model.lateral = Some(AxisModel::from_matrices(
        &Axis::Lateral.states(),
        &["aileron_rad", "rudder_rad"],
        &a,
        &b,
        &bias,
    ));
    model.provenance.tool = format!(
        "aerofit-flightsim {} linearisation",
        env!("CARGO_PKG_VERSION")
    );
    model
}
