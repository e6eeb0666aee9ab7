//! The gravity and kinematic terms of the rigid-body equations that a linear axis model's
//! fixed entries leave out, computed from the measured attitude, rates and air velocity and
//! added to the state derivatives as a known forcing.
//!
//! The linear models (thesis App. C) fix the gravity and Euler-kinematic entries at the
//! trim attitude, and their free entries absorb the kinematic terms linear in a rate
//! (X_q holds -w0, Z_q holds +u0, ...). In a bank or a pitch excursion the rest is not
//! small: in a 30 deg turn the linear theta_dot = q makes theta ramp at the turn's pitch
//! rate, and g (1 - cos phi) is 1.3 m/s^2 of vertical force. Fitting a linear model to such
//! records makes the fit absorb the missing physics in its aerodynamic derivatives, or not
//! converge. The forcing is the nonlinear term (thesis (3.9), (3.10): flat-earth body-axis
//! equations, Euler angles) minus its linearisation about the trim, each in the state's
//! derivative unit (m/s^2 or rad/s), so that with it the aerodynamic part of the model is
//! what is identified; the estimator (Filter 2) carries the same terms in full.
//!
//! Longitudinal (u, w, q, theta), with phi0 = 0 as the structure takes it:
//! - f_u = -g (sin(theta) - sin(theta0) - cos(theta0) dtheta) + dr dv - dq dw
//! - f_w = g (cos(theta) cos(phi) - cos(theta0) + sin(theta0) dtheta) + dq du - dp dv
//! - f_theta = q cos(phi) - r sin(phi) - dq
//!
//! Lateral (v, p, r, phi), about the trim bank phi0:
//! - f_v = g (cos(theta) sin(phi) - cos(theta0) sin(phi0) - cos(theta0) cos(phi0) dphi)
//!   + dp dw - dr du
//! - f_phi = tan(theta) (q sin(phi) + r cos(phi)) - tan(theta0) cos(phi0) dr
//!
//! (d meaning minus the trim: the last terms are -(d_omega x dV), the rate-velocity product
//! beyond its linear part.) These are exactly the terms Filter 2 carries beyond the linear
//! model (gravity from the full attitude, thesis (3.43), the Euler kinematics (3.16) and
//! the same rate-velocity product), so the model is identified as the estimator uses it.
//! The inertia coupling of the rate rows is left out (it needs the inertias, which logs
//! rarely carry). A cross-axis column the log lacks counts as its trim value.

use crate::prepare::AxisSignals;
use aerofit_core::AirData;
use aerofit_flightlog::{FlightLog, columns as col};
use aerofit_model::Axis;
use nalgebra::DMatrix;

/// Standard gravity [m/s^2], as in the structure's fixed entries.
const G_MPS2: f64 = 9.80665;

/// How the kinematics enter an identification or validation: `Nonlinear` adds the forcing
/// of this module, `Linear` fits the thesis's linear model as it stands. The model file
/// records it (`kinematics`), and the estimator completes the model the same way.
pub use aerofit_model::Kinematics;

/// The linearisation point of the forcing: the structure's trim attitude and the trim of
/// every measured quantity the terms use.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct KinematicTrim {
    /// Trim pitch [rad].
    pub theta0_rad: f64,
    /// Trim bank [rad] (0 for the longitudinal structure).
    pub phi0_rad: f64,
    /// Trim body air velocity u, v, w [m/s].
    pub uvw0_mps: [f64; 3],
    /// Trim (mean) body rates p, q, r [rad/s]: the gyro readings taken as zero rate.
    pub pqr0_radps: [f64; 3],
}

/// Names of the forcing's pseudo-inputs, one per state row.
pub fn forcing_names(axis: Axis) -> Vec<String> {
    axis.states()
        .iter()
        .map(|s| format!("kinematics[{s}]"))
        .collect()
}

/// The forcing of each state row at every sample of the flight [state derivative units].
pub fn forcing(
    axis: Axis,
    log: &FlightLog,
    signals: &AxisSignals,
    trim: &KinematicTrim,
) -> Vec<[f64; 4]> {
    let n = signals.time_s.len();
    let has_beta = log.has(col::BETA);
    let (p, q, r) = (
        log.column(col::GYRO_X),
        log.column(col::GYRO_Y),
        log.column(col::GYRO_Z),
    );
    let (phi_meas, theta_meas) = (log.column(col::PHI), log.column(col::THETA));
    let [u0, v0, w0] = trim.uvw0_mps;
    let [p0, q0, r0] = trim.pqr0_radps;
    let (theta0, phi0) = (trim.theta0_rad, trim.phi0_rad);
    let at = |x: Option<&[f64]>, k: usize, trim: f64| x.map_or(trim, |x| x[k]);
    (0..n)
        .map(|k| {
            let uvw = AirData {
                airspeed_mps: signals.airspeed_mps[k],
                alpha_rad: signals.alpha_rad[k],
                beta_rad: signals.beta_rad[k],
            }
            .uvw();
            let (du, dw) = (uvw.x - u0, uvw.z - w0);
            // Without a sideslip column, v is taken at its trim.
            let dv = if has_beta { uvw.y - v0 } else { 0.0 };
            let (dp, dq, dr) = (at(p, k, p0) - p0, at(q, k, q0) - q0, at(r, k, r0) - r0);
            let theta = at(theta_meas, k, theta0);
            let phi = at(phi_meas, k, phi0);
            let (dtheta, dphi) = (theta - theta0, phi - phi0);
            match axis {
                Axis::Longitudinal => [
                    -G_MPS2 * (theta.sin() - theta0.sin() - theta0.cos() * dtheta) + dr * dv
                        - dq * dw,
                    G_MPS2
                        * (theta.cos() * phi.cos() - theta0.cos() * phi0.cos()
                            + theta0.sin() * phi0.cos() * dtheta)
                        + dq * du
                        - dp * dv,
                    0.0,
                    dq * phi.cos() - dr * phi.sin() - phi0.cos() * dq,
                ],
                Axis::Lateral => [
                    G_MPS2
                        * (theta.cos() * phi.sin()
                            - theta0.cos() * phi0.sin()
                            - theta0.cos() * phi0.cos() * dphi)
                        + dp * dw
                        - dr * du,
                    0.0,
                    0.0,
                    theta.tan() * (dq * phi.sin() + dr * phi.cos())
                        - theta0.tan() * phi0.cos() * dr,
                ],
            }
        })
        .collect()
}

/// Puts the forcing `fo` into maneuver `man` (rows from sample `start` of the flight): its
/// inputs get the four pseudo-inputs ([`with_forcing`]; at the sample instants, the samples
/// themselves), and each extra output that measures
/// a state-equation row (an accelerometer, which the model predicts through that row) has
/// the row's forcing added to its measurement, of `n` states: specific force excludes
/// gravity and the kinematic terms, a = x_dot_row - f_row + the linear offsets.
pub(crate) fn apply_forcing(
    man: &mut crate::Maneuver,
    extra_outputs: &[crate::ExtraOutput],
    n: usize,
    fo: &[[f64; 4]],
    start: usize,
) {
    man.u = with_forcing(&man.u, fo, start);
    let m = man.u_direct.ncols();
    man.u_direct = man.u_direct.clone().resize_horizontally(m + 4, 0.0);
    for k in 0..man.u_direct.nrows() {
        for (i, f) in fo[start + k].iter().enumerate() {
            man.u_direct[(k, m + i)] = *f;
        }
    }
    for (q, e) in extra_outputs.iter().enumerate() {
        if let Some(row) = e.row {
            for k in 0..man.z.nrows() {
                man.z[(k, n + q)] += fo[start + k][row];
            }
        }
    }
}

/// A maneuver's inputs `u` (rows from sample `start` of the flight) with the forcing `fo`
/// appended as four pseudo-inputs, each taken over its interval at the mean of its ends (it
/// is made of continuously sampled attitude, rates and air data).
pub(crate) fn with_forcing(u: &DMatrix<f64>, fo: &[[f64; 4]], start: usize) -> DMatrix<f64> {
    let m = u.ncols();
    let mut out = u.clone().resize_horizontally(m + 4, 0.0);
    let last = fo.len() - 1;
    for k in 0..u.nrows() {
        let (now, next) = (&fo[start + k], &fo[(start + k + 1).min(last)]);
        for (i, (a, b)) in now.iter().zip(next).enumerate() {
            out[(k, m + i)] = 0.5 * (a + b);
        }
    }
    out
}

/// `b` widened by the forcing's four pseudo-inputs, with unit gain on their own rows.
pub(crate) fn with_forcing_gains(b: &DMatrix<f64>) -> DMatrix<f64> {
    let m = b.ncols();
    let mut out = b.clone().resize_horizontally(m + 4, 0.0);
    for i in 0..4 {
        out[(i, m + i)] = 1.0;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn signals(n: usize, v_mps: f64, alpha: f64) -> AxisSignals {
        AxisSignals {
            time_s: (0..n).map(|k| k as f64 * 0.02).collect(),
            states: Axis::Longitudinal.states().to_vec(),
            inputs: Vec::new(),
            z: Vec::new(),
            u: Vec::new(),
            airspeed_mps: vec![v_mps; n],
            alpha_rad: vec![alpha; n],
            beta_rad: vec![0.0; n],
            unmeasured: Vec::new(),
        }
    }

    fn log(columns: &[(&str, f64)], n: usize) -> FlightLog {
        let mut log = FlightLog::new((0..n).map(|k| k as f64 * 0.02).collect()).expect("time");
        for (name, value) in columns {
            log.push_column(name, vec![*value; n]).expect("column");
        }
        log
    }

    /// A wings-level trim at 19 m/s with the body x axis along the air velocity's pitch.
    fn level_trim(theta0: f64) -> KinematicTrim {
        KinematicTrim {
            theta0_rad: theta0,
            phi0_rad: 0.0,
            uvw0_mps: [19.0 * theta0.cos(), 0.0, 19.0 * theta0.sin()],
            pqr0_radps: [0.0; 3],
        }
    }

    /// In a steady coordinated turn (bank phi, turn rate Omega) the body rates are
    /// q = Omega cos(theta) sin(phi), r = Omega cos(theta) cos(phi) and theta_dot is zero;
    /// the linear theta_dot = q is not, and the forcing must cancel it exactly. The vertical
    /// balance loses g cos(theta) (1 - cos(phi)) of gravity against wings level.
    #[test]
    fn a_steady_turn_has_no_pitch_rate_and_the_lost_vertical_gravity() {
        let (theta0, phi, omega) = (0.05f64, 30f64.to_radians(), 0.4);
        let (q, r) = (
            omega * theta0.cos() * phi.sin(),
            omega * theta0.cos() * phi.cos(),
        );
        let log = log(
            &[
                (col::GYRO_X, -omega * theta0.sin()),
                (col::GYRO_Y, q),
                (col::GYRO_Z, r),
                (col::PHI, phi),
                (col::THETA, theta0),
            ],
            3,
        );
        let s = signals(3, 19.0, theta0);
        let f = forcing(Axis::Longitudinal, &log, &s, &level_trim(theta0));
        // Linear theta_dot = dq; with the forcing, theta_dot = q cos(phi) - r sin(phi) = 0.
        assert!((q + f[0][3]).abs() < 1e-15, "theta_dot {}", q + f[0][3]);
        // Gravity along w: g cos(theta0) cos(phi) against the trim's g cos(theta0).
        let want = G_MPS2 * theta0.cos() * (phi.cos() - 1.0);
        assert!((f[0][1] - want).abs() < 1e-12, "{} vs {want}", f[0][1]);
    }

    /// At a wings-level trim every term vanishes, and a small perturbation of every
    /// quantity leaves only second-order terms: near its trim the forcing adds nothing to the
    /// linear model. (About a banked trim, pitch and pitch rate enter the lateral rows to
    /// first order, g sin(theta0) sin(phi0) dtheta and tan(theta0) sin(phi0) q, which the
    /// lateral model has no state for: the forcing carries them.)
    #[test]
    fn the_forcing_vanishes_at_a_level_trim_and_is_second_order_near_it() {
        let theta0 = 0.08f64;
        for axis in [Axis::Longitudinal, Axis::Lateral] {
            for eps in [0.0, 1e-3] {
                let log = log(
                    &[
                        (col::GYRO_X, eps),
                        (col::GYRO_Y, eps),
                        (col::GYRO_Z, eps),
                        (col::PHI, eps),
                        (col::THETA, theta0 + eps),
                    ],
                    2,
                );
                let s = signals(2, 19.0, theta0);
                let f = forcing(axis, &log, &s, &level_trim(theta0));
                let largest = f[0].iter().fold(0.0f64, |m, x| m.max(x.abs()));
                assert!(
                    largest <= 10.0 * eps * eps,
                    "{axis:?} eps {eps}: {:?}",
                    f[0]
                );
            }
        }
    }
}
