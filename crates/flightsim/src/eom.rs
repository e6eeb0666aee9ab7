//! Flat-earth rigid-body equations of motion and their RK4 integration.
#![allow(non_snake_case)]

use crate::airframe::{AeroState, Airframe, Controls, ForceModel};
use aerofit_core::{AirData, Atmosphere, Euler, G0_MPS2, euler_from_quat_ned_body};
use nalgebra::{Quaternion, UnitQuaternion, Vector3};

/// The rigid-body state the simulator integrates.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RigidBodyState {
    /// Position in the local NED frame [m].
    pub pos_ned_m: Vector3<f64>,
    /// Velocity relative to the earth, in body axes [m/s] (the u, v, w of thesis (3.9) when the
    /// air is still).
    pub v_body_mps: Vector3<f64>,
    /// Attitude, body to NED. Integrated as a quaternion so that no attitude is singular;
    /// Euler angles are derived for output.
    pub quat_ned_body: UnitQuaternion<f64>,
    /// Body rates [p, q, r] relative to the earth [rad/s].
    pub omega_body_radps: Vector3<f64>,
}

/// Time derivative of [`RigidBodyState`], and the specific force an accelerometer at the CG reads.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StateDerivative {
    /// d pos_ned / dt [m/s].
    pub pos_ned_dot: Vector3<f64>,
    /// d v_body / dt [m/s^2].
    pub v_body_dot: Vector3<f64>,
    /// d quat / dt (not unit) [1/s].
    pub quat_dot: Quaternion<f64>,
    /// d omega_body / dt [rad/s^2].
    pub omega_body_dot: Vector3<f64>,
    /// Specific force (aerodynamic plus thrust over mass), body axes [m/s^2].
    pub f_body_mps2: Vector3<f64>,
}

impl RigidBodyState {
    /// Euler angles of the attitude.
    pub fn euler(&self) -> Euler {
        euler_from_quat_ned_body(&self.quat_ned_body)
    }

    /// Velocity relative to the air mass, body axes [m/s].
    pub fn v_air_body_mps(&self, wind_ned_mps: &Vector3<f64>) -> Vector3<f64> {
        self.v_body_mps - self.quat_ned_body.inverse_transform_vector(wind_ned_mps)
    }

    /// Velocity relative to the earth, NED [m/s].
    pub fn v_ned_mps(&self) -> Vector3<f64> {
        self.quat_ned_body.transform_vector(&self.v_body_mps)
    }
}

/// The flight condition of a state in a given wind.
pub fn aero_state(
    state: &RigidBodyState,
    wind_ned_mps: &Vector3<f64>,
    controls: &Controls,
) -> AeroState {
    let air = AirData::from_uvw(&state.v_air_body_mps(wind_ned_mps));
    AeroState {
        airspeed_mps: air.airspeed_mps,
        alpha_rad: air.alpha_rad,
        beta_rad: air.beta_rad,
        omega_body_radps: state.omega_body_radps,
        controls: *controls,
    }
}

/// The equations of motion [thesis (3.9), (3.10)] with quaternion kinematics.
///
/// $$ \dot{\mathbf v}_B = \frac{\mathbf F_B}{m} + C_{body,ned}\begin{bmatrix}0\\0\\g\end{bmatrix} - \boldsymbol\omega_B\times\mathbf v_B $$
///
/// $$ I\dot{\boldsymbol\omega}_B = \mathbf M_B - \boldsymbol\omega_B\times I\boldsymbol\omega_B $$
///
/// $$ \dot{\mathbf q}_{ned,body} = \tfrac12\,\mathbf q_{ned,body}\otimes(0,\boldsymbol\omega_B),\qquad \dot{\mathbf p}_{ned} = C_{ned,body}\mathbf v_B $$
///
/// Component-wise these are exactly (3.9) and (3.10) (for example
/// `T + X - m g sin(theta) = m (u_dot + q w - r v)`); the vector form also carries the product
/// of inertia Ixz. Flat, non-rotating earth; gravity is the standard g0 (the thesis's flat-earth
/// assumption).
///
/// `v_body_mps` is relative to the earth; the forces see the velocity relative to the air,
/// `v_body - C_body_ned wind_ned`.
pub fn derivatives(
    airframe: &Airframe,
    state: &RigidBodyState,
    controls: &Controls,
    wind_ned_mps: &Vector3<f64>,
) -> StateDerivative {
    let atmosphere = Atmosphere::isa(-state.pos_ned_m.z);
    let aero = aero_state(state, wind_ned_mps, controls);
    let fm = airframe.force_moment(&aero, &atmosphere);
    let m = airframe.mass.mass_kg;
    let w = state.omega_body_radps;
    let g_body = state
        .quat_ned_body
        .inverse_transform_vector(&Vector3::new(0.0, 0.0, G0_MPS2));
    let f_body_mps2 = fm.force_body_n / m;
    let v_body_dot = f_body_mps2 + g_body - w.cross(&state.v_body_mps); // (3.9)
    let inertia = airframe.mass.inertia();
    let omega_body_dot = inertia
        .lu()
        .solve(&(fm.moment_body_nm - w.cross(&(inertia * w)))) // (3.10)
        .expect("invariant: the inertia tensor of an airframe is positive definite");
    let quat_dot = state.quat_ned_body.quaternion() * Quaternion::new(0.0, w.x, w.y, w.z) * 0.5;
    StateDerivative {
        pos_ned_dot: state.v_ned_mps(),
        v_body_dot,
        quat_dot,
        omega_body_dot,
        f_body_mps2,
    }
}

fn advance(state: &RigidBodyState, d: &StateDerivative, h: f64) -> RigidBodyState {
    RigidBodyState {
        pos_ned_m: state.pos_ned_m + d.pos_ned_dot * h,
        v_body_mps: state.v_body_mps + d.v_body_dot * h,
        // Normalised at every stage: nalgebra rotates with the unit-quaternion formula, which
        // for |q| != 1 stretches the rotated part of a vector by |q|^2.
        quat_ned_body: UnitQuaternion::from_quaternion(
            state.quat_ned_body.quaternion() + d.quat_dot * h,
        ),
        omega_body_radps: state.omega_body_radps + d.omega_body_dot * h,
    }
}

/// One classical fourth-order Runge-Kutta step of `dt_s` with controls and wind held over the
/// step (they are sampled at the integration rate). Returns the new state and the specific
/// force at the start of the step.
pub fn rk4_step(
    airframe: &Airframe,
    state: &RigidBodyState,
    controls: &Controls,
    wind_ned_mps: &Vector3<f64>,
    dt_s: f64,
) -> (RigidBodyState, Vector3<f64>) {
    let k1 = derivatives(airframe, state, controls, wind_ned_mps);
    let k2 = derivatives(
        airframe,
        &advance(state, &k1, 0.5 * dt_s),
        controls,
        wind_ned_mps,
    );
    let k3 = derivatives(
        airframe,
        &advance(state, &k2, 0.5 * dt_s),
        controls,
        wind_ned_mps,
    );
    let k4 = derivatives(airframe, &advance(state, &k3, dt_s), controls, wind_ned_mps);
    let sixth = dt_s / 6.0;
    let q = state.quat_ned_body.quaternion()
        + (k1.quat_dot + k2.quat_dot * 2.0 + k3.quat_dot * 2.0 + k4.quat_dot) * sixth;
    let next = RigidBodyState {
        pos_ned_m: state.pos_ned_m
            + (k1.pos_ned_dot + 2.0 * k2.pos_ned_dot + 2.0 * k3.pos_ned_dot + k4.pos_ned_dot)
                * sixth,
        v_body_mps: state.v_body_mps
            + (k1.v_body_dot + 2.0 * k2.v_body_dot + 2.0 * k3.v_body_dot + k4.v_body_dot) * sixth,
        quat_ned_body: UnitQuaternion::from_quaternion(q),
        omega_body_radps: state.omega_body_radps
            + (k1.omega_body_dot
                + 2.0 * k2.omega_body_dot
                + 2.0 * k3.omega_body_dot
                + k4.omega_body_dot)
                * sixth,
    };
    (next, k1.f_body_mps2)
}
