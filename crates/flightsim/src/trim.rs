//! Trim: straight flight at a flight-path angle, and the steady coordinated turn.
#![allow(non_snake_case)]

use crate::SimError;
use crate::airframe::{Airframe, Controls};
use crate::eom::{RigidBodyState, derivatives};
use aerofit_core::{AirData, Euler, G0_MPS2, quat_ned_body_from_euler};
use nalgebra::{DMatrix, DVector, Vector3};

/// What to trim for.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TrimSpec {
    /// True airspeed [m/s].
    pub airspeed_mps: f64,
    /// Bank angle [rad]; 0 for straight flight, else a steady coordinated turn.
    pub bank_rad: f64,
    /// Flight-path angle gamma [rad], positive climbing.
    pub gamma_rad: f64,
    /// Height above sea level [m].
    pub altitude_m: f64,
}

impl TrimSpec {
    /// Straight and level flight at `airspeed_mps` and `altitude_m`.
    pub fn straight_and_level(airspeed_mps: f64, altitude_m: f64) -> Self {
        Self {
            airspeed_mps,
            bank_rad: 0.0,
            gamma_rad: 0.0,
            altitude_m,
        }
    }
}

/// A trimmed flight condition.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TrimPoint {
    /// The specification trimmed for.
    pub spec: TrimSpec,
    /// Angle of attack [rad].
    pub alpha_rad: f64,
    /// Sideslip [rad].
    pub beta_rad: f64,
    /// Attitude (heading 0).
    pub euler: Euler,
    /// Body rates [rad/s] (zero in straight flight).
    pub omega_body_radps: Vector3<f64>,
    /// Turn rate psi-dot [rad/s].
    pub turn_rate_radps: f64,
    /// Control positions that hold the trim.
    pub controls: Controls,
}

impl TrimPoint {
    /// Air-relative velocity [u, v, w] in body axes [m/s].
    pub fn v_air_body_mps(&self) -> Vector3<f64> {
        AirData {
            airspeed_mps: self.spec.airspeed_mps,
            alpha_rad: self.alpha_rad,
            beta_rad: self.beta_rad,
        }
        .uvw()
    }

    /// The rigid-body state of the trim at a position and heading, flying in `wind_ned_mps`.
    pub fn state(
        &self,
        pos_ned_m: Vector3<f64>,
        psi_rad: f64,
        wind_ned_mps: &Vector3<f64>,
    ) -> RigidBodyState {
        let euler = Euler {
            psi_rad,
            ..self.euler
        };
        let quat_ned_body = quat_ned_body_from_euler(&euler);
        RigidBodyState {
            pos_ned_m,
            v_body_mps: self.v_air_body_mps()
                + quat_ned_body.inverse_transform_vector(wind_ned_mps),
            quat_ned_body,
            omega_body_radps: self.omega_body_radps,
        }
    }
}

/// Pitch attitude that gives flight-path angle gamma at alpha, beta, phi.
///
/// $$ \sin\gamma = a\sin\theta - b\cos\theta,\quad a = \cos\alpha\cos\beta,\quad
///    b = \sin\phi\sin\beta + \cos\phi\sin\alpha\cos\beta $$
///
/// # References
/// Stevens & Lewis, *Aircraft Control and Simulation*, 3rd ed., eq. (3.6-3) (rate-of-climb constraint).
fn theta_for_gamma(alpha: f64, beta: f64, phi: f64, gamma: f64) -> f64 {
    let a = alpha.cos() * beta.cos();
    let b = phi.sin() * beta.sin() + phi.cos() * alpha.sin() * beta.cos();
    let r = a.hypot(b);
    b.atan2(a) + (gamma.sin() / r).clamp(-1.0, 1.0).asin()
}

/// Scale of each unknown (alpha, beta, de, da, dr [rad], rpm, turn rate [rad/s]) in the Newton solve.
const UNKNOWN_SCALE: [f64; 7] = [1.0, 1.0, 1.0, 1.0, 1.0, 1000.0, 1.0];
const MAX_NEWTON_ITERATIONS: usize = 60;
/// Residual accelerations below this [m/s^2, rad/s^2] count as trimmed.
const RESIDUAL_TOL: f64 = 1e-10;

struct Candidate {
    point: TrimPoint,
    residual: DVector<f64>,
}

fn evaluate(airframe: &Airframe, spec: &TrimSpec, z: &DVector<f64>) -> Candidate {
    let turning = spec.bank_rad.abs() > 0.0;
    let (alpha, beta) = (z[0], z[1]);
    let controls = Controls {
        elevator_rad: z[2],
        aileron_rad: z[3],
        rudder_rad: z[4],
        rpm: z[5],
    };
    let turn_rate = if turning { z[6] } else { 0.0 };
    let phi = spec.bank_rad;
    let theta = theta_for_gamma(alpha, beta, phi, spec.gamma_rad);
    let euler = Euler {
        phi_rad: phi,
        theta_rad: theta,
        psi_rad: 0.0,
    };
    // Body rates of a steady turn: (3.16) inverted with phi_dot = theta_dot = 0.
    let omega = turn_rate
        * Vector3::new(
            -theta.sin(),
            phi.sin() * theta.cos(),
            phi.cos() * theta.cos(),
        );
    let point = TrimPoint {
        spec: *spec,
        alpha_rad: alpha,
        beta_rad: beta,
        euler,
        omega_body_radps: omega,
        turn_rate_radps: turn_rate,
        controls,
    };
    let state = point.state(
        Vector3::new(0.0, 0.0, -spec.altitude_m),
        0.0,
        &Vector3::zeros(),
    );
    let d = derivatives(airframe, &state, &controls, &Vector3::zeros());
    let mut residual = DVector::zeros(if turning { 7 } else { 6 });
    residual.fixed_rows_mut::<3>(0).copy_from(&d.v_body_dot);
    residual.fixed_rows_mut::<3>(3).copy_from(&d.omega_body_dot);
    if turning {
        // Coordinated: no lateral specific force (the ball is centred).
        residual[6] = d.f_body_mps2.y;
    }
    Candidate { point, residual }
}

fn newton(airframe: &Airframe, spec: &TrimSpec) -> Option<TrimPoint> {
    let turning = spec.bank_rad.abs() > 0.0;
    let n = if turning { 7 } else { 6 };
    let p = &airframe.propeller;
    let mut z = DVector::zeros(n);
    z[0] = 0.05;
    z[5] = 0.5 * (p.rpm_min + p.rpm_max);
    if turning {
        z[6] = G0_MPS2 * spec.bank_rad.tan() / spec.airspeed_mps;
    }
    let mut current = evaluate(airframe, spec, &z);
    for _ in 0..MAX_NEWTON_ITERATIONS {
        if current.residual.amax() < RESIDUAL_TOL {
            return Some(current.point);
        }
        let mut jac = DMatrix::zeros(n, n);
        for j in 0..n {
            let h = 1e-6 * UNKNOWN_SCALE[j];
            let mut zp = z.clone();
            zp[j] += h;
            let mut zm = z.clone();
            zm[j] -= h;
            let col = (evaluate(airframe, spec, &zp).residual
                - evaluate(airframe, spec, &zm).residual)
                / (2.0 * h);
            jac.set_column(j, &col);
        }
        let step = jac.lu().solve(&(-&current.residual))?;
        // Damped Newton: halve the step until the residual falls.
        let mut lambda = 1.0;
        loop {
            let mut trial_z = &z + &step * lambda;
            trial_z[0] = trial_z[0].clamp(-0.5, 0.7);
            let trial = evaluate(airframe, spec, &trial_z);
            if trial.residual.norm() < current.residual.norm() || lambda < 1e-4 {
                z = trial_z;
                current = trial;
                break;
            }
            lambda *= 0.5;
        }
    }
    (current.residual.amax() < RESIDUAL_TOL).then_some(current.point)
}

fn check_limits(airframe: &Airframe, point: &TrimPoint) -> Result<(), String> {
    let alpha_stall = airframe.aero.alpha_stall_rad();
    if point.alpha_rad > alpha_stall {
        return Err(format!(
            "it needs alpha {:.1} deg, beyond the stall at {:.1} deg",
            point.alpha_rad.to_degrees(),
            alpha_stall.to_degrees()
        ));
    }
    let p = &airframe.propeller;
    if point.controls.rpm > p.rpm_max || point.controls.rpm < p.rpm_min {
        return Err(format!(
            "it needs {:.0} rpm, outside the propeller's {:.0}-{:.0} rpm",
            point.controls.rpm, p.rpm_min, p.rpm_max
        ));
    }
    let limit = airframe.actuators.deflection_max_rad;
    let c = &point.controls;
    for (name, value) in [
        ("elevator", c.elevator_rad),
        ("aileron", c.aileron_rad),
        ("rudder", c.rudder_rad),
    ] {
        if value.abs() > limit {
            return Err(format!(
                "it needs {name} {:.1} deg, beyond the {:.0} deg limit",
                value.to_degrees(),
                limit.to_degrees()
            ));
        }
    }
    Ok(())
}

/// Trims the airframe for `spec`.
///
/// Solves the six (straight) or seven (turn: plus turn rate, with zero lateral specific
/// force) nonlinear equations `v_body_dot = 0`, `omega_body_dot = 0` of thesis (3.9), (3.10)
/// for alpha, beta, elevator, aileron, rudder and rpm by damped Newton iteration with a
/// central-difference Jacobian. The pitch attitude follows from the flight-path angle.
///
/// # Errors
/// [`SimError::Trim`] when no trim exists: the airspeed is below what the airframe can hold
/// (alpha past the stall, or the propeller cannot make the thrust), with the lowest airspeed
/// that does trim in the message; or a control would have to pass its limit.
pub fn trim(airframe: &Airframe, spec: &TrimSpec) -> Result<TrimPoint, SimError> {
    if !(spec.airspeed_mps.is_finite() && spec.airspeed_mps > 0.0) {
        return Err(SimError::Config(format!(
            "airspeed must be a positive number of m/s, got {}",
            spec.airspeed_mps
        )));
    }
    if spec.bank_rad.abs() >= 80f64.to_radians() {
        return Err(SimError::Config(format!(
            "bank angle {:.0} deg is not a steady turn this simulator trims (|bank| < 80 deg)",
            spec.bank_rad.to_degrees()
        )));
    }
    let outcome = match newton(airframe, spec) {
        Some(point) => check_limits(airframe, &point).map(|()| point),
        None => Err("the trim equations have no solution".to_owned()),
    };
    outcome.map_err(|why| {
        let lowest = lowest_trim_airspeed(airframe, spec, 4.0 * spec.airspeed_mps);
        let hint = match lowest {
            Some(v) if v > spec.airspeed_mps => format!(
                "; the airspeed is below what the {} can hold: the lowest it trims at in this condition is about {v:.1} m/s",
                airframe.name
            ),
            _ => String::new(),
        };
        SimError::Trim(format!(
            "cannot trim the {} at {:.1} m/s, bank {:.0} deg: {why}{hint}",
            airframe.name,
            spec.airspeed_mps,
            spec.bank_rad.to_degrees()
        ))
    })
}

fn trims_within_limits(airframe: &Airframe, spec: &TrimSpec) -> bool {
    newton(airframe, spec).is_some_and(|p| check_limits(airframe, &p).is_ok())
}

/// Lowest airspeed that trims within limits, by bisection between the requested speed and
/// `v_high_mps`; `None` when even that does not trim.
fn lowest_trim_airspeed(airframe: &Airframe, spec: &TrimSpec, v_high_mps: f64) -> Option<f64> {
    let at = |v: f64| TrimSpec {
        airspeed_mps: v,
        ..*spec
    };
    let (mut lo, mut hi) = (spec.airspeed_mps, v_high_mps);
    if !trims_within_limits(airframe, &at(hi)) {
        return None;
    }
    for _ in 0..30 {
        let mid = 0.5 * (lo + hi);
        if trims_within_limits(airframe, &at(mid)) {
            hi = mid;
        } else {
            lo = mid;
        }
        if hi - lo < 0.05 {
            break;
        }
    }
    Some(hi)
}

/// The 1-g stall speed [m/s]: the lowest airspeed at which straight and level flight trims
/// within the airframe's limits at `altitude_m` (to 0.05 m/s), found by stepping up from
/// 2 m/s in 2 m/s steps to the first speed that trims, then bisecting; `None` if nothing up
/// to 150 m/s trims.
pub fn stall_speed_mps(airframe: &Airframe, altitude_m: f64) -> Option<f64> {
    let spec = |v: f64| TrimSpec {
        airspeed_mps: v,
        bank_rad: 0.0,
        gamma_rad: 0.0,
        altitude_m,
    };
    let mut v = 2.0;
    while v <= 150.0 {
        if trims_within_limits(airframe, &spec(v + 2.0)) {
            return lowest_trim_airspeed(airframe, &spec(v), v + 2.0);
        }
        v += 2.0;
    }
    None
}
