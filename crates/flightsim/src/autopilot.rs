//! The "pilot": holds speed, height and bank between open-loop maneuvers, and flies turns and
//! speed sweeps. It reads the truth (it stands for a pilot or a tuned autopilot, not for
//! anything under test), with feed-forward from a table of trims and gains placed from the
//! linearisation at the flight's trim.

use crate::SimError;
use crate::airframe::{Airframe, Controls};
use crate::eom::RigidBodyState;
use crate::linearise::{idx, linearise};
use crate::trim::{TrimPoint, TrimSpec, trim};
use aerofit_core::{AirData, G0_MPS2};
use nalgebra::Vector3;

/// Loop gains, placed from the linearisation at the reference trim.
#[derive(Clone, Debug, PartialEq)]
pub struct Gains {
    /// Elevator per pitch-attitude error [rad/rad].
    pub k_theta: f64,
    /// Elevator per pitch rate [rad/(rad/s)].
    pub k_q: f64,
    /// Pitch command per height error [rad/m].
    pub k_h: f64,
    /// Pitch command per climb rate [rad/(m/s)].
    pub k_hdot: f64,
    /// Pitch command per integrated height error [rad/(m s)].
    pub k_h_int: f64,
    /// rpm per airspeed error [rpm/(m/s)].
    pub k_v: f64,
    /// rpm per integrated airspeed error [rpm/m].
    pub k_v_int: f64,
    /// Aileron per bank error [rad/rad].
    pub k_phi: f64,
    /// Aileron per roll rate [rad/(rad/s)].
    pub k_p: f64,
    /// Rudder per yaw-rate error [rad/(rad/s)].
    pub k_r: f64,
    /// Rudder per sideslip [rad/rad].
    pub k_beta: f64,
}

/// Pole placement on single loops.
///
/// Pitch: q_dot = Mq q + Mde de with de = k_theta (theta - theta_c) + k_q q gives
/// s^2 - (Mq + Mde k_q) s - Mde k_theta, so k_theta = w^2/|Mde|, k_q = (2 zeta w + Mq)/|Mde|.
/// Roll likewise with Lp, Lda. Yaw: a damper adding 2/s and a sideslip loop doubling Nbeta.
fn place_gains(airframe: &Airframe, trim: &TrimPoint) -> Gains {
    let lin = linearise(airframe, trim);
    let (zeta, w_pitch, w_roll, w_speed) = if airframe.mass.mass_kg > 100.0 {
        (0.8, 2.0, 1.5, 0.25)
    } else {
        (0.8, 4.0, 3.0, 0.5)
    };
    let m_de = lin.b[(idx::Q, 0)].abs();
    let m_q = lin.a[(idx::Q, idx::Q)];
    let l_da = lin.b[(idx::P, 1)].abs();
    let l_p = lin.a[(idx::P, idx::P)];
    let n_dr = lin.b[(idx::R, 2)].abs();
    let n_v = lin.a[(idx::R, idx::V)];
    let x_rpm = lin.b[(idx::U, 3)].abs().max(1e-9);
    let v = trim.spec.airspeed_mps;
    Gains {
        k_theta: w_pitch * w_pitch / m_de,
        k_q: ((2.0 * zeta * w_pitch + m_q) / m_de).max(0.0),
        k_h: 0.3 / v,
        k_hdot: 1.0 / v,
        k_h_int: 0.02 / v,
        k_v: w_speed / x_rpm,
        k_v_int: 0.1 * w_speed / x_rpm,
        k_phi: w_roll * w_roll / l_da,
        k_p: ((2.0 * zeta * w_roll + l_p) / l_da).max(0.0),
        k_r: 2.0 / n_dr,
        k_beta: (n_v * v).abs() / n_dr,
    }
}

/// Trims over an airspeed range, for feed-forward.
#[derive(Clone, Debug)]
pub struct TrimTable {
    points: Vec<TrimPoint>,
}

impl TrimTable {
    /// Trims every 0.5 m/s from `v_low` to `v_high` (straight flight).
    ///
    /// # Errors
    /// A speed in the range that does not trim.
    pub fn new(
        airframe: &Airframe,
        v_low: f64,
        v_high: f64,
        altitude_m: f64,
    ) -> Result<Self, SimError> {
        let n = (((v_high - v_low) / 0.5).ceil() as usize).max(1);
        let points = (0..=n)
            .map(|k| {
                let v = v_low + (v_high - v_low) * k as f64 / n as f64;
                trim(
                    airframe,
                    &TrimSpec {
                        airspeed_mps: v,
                        bank_rad: 0.0,
                        gamma_rad: 0.0,
                        altitude_m,
                    },
                )
            })
            .collect::<Result<Vec<_>, _>>()?;
        Ok(Self { points })
    }

    /// Interpolated (theta, controls) at airspeed `v`, clamped to the table's range.
    pub fn at(&self, v: f64) -> (f64, Controls) {
        let pts = &self.points;
        let k = pts
            .partition_point(|p| p.spec.airspeed_mps < v)
            .clamp(1, pts.len().max(2) - 1);
        if pts.len() == 1 {
            return (pts[0].euler.theta_rad, pts[0].controls);
        }
        let (a, b) = (&pts[k - 1], &pts[k]);
        let s = ((v - a.spec.airspeed_mps) / (b.spec.airspeed_mps - a.spec.airspeed_mps))
            .clamp(0.0, 1.0);
        let lerp = |x: f64, y: f64| x + s * (y - x);
        (
            lerp(a.euler.theta_rad, b.euler.theta_rad),
            Controls {
                elevator_rad: lerp(a.controls.elevator_rad, b.controls.elevator_rad),
                aileron_rad: lerp(a.controls.aileron_rad, b.controls.aileron_rad),
                rudder_rad: lerp(a.controls.rudder_rad, b.controls.rudder_rad),
                rpm: lerp(a.controls.rpm, b.controls.rpm),
            },
        )
    }
}

/// What the autopilot is asked to hold.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Command {
    /// Airspeed [m/s].
    pub airspeed_mps: f64,
    /// Height above sea level [m].
    pub altitude_m: f64,
    /// Bank angle [rad].
    pub bank_rad: f64,
}

/// Autopilot with integrator states.
#[derive(Clone, Debug)]
pub struct Autopilot {
    gains: Gains,
    table: TrimTable,
    h_int: f64,
    v_int: f64,
}

/// Pitch command authority about the feed-forward [rad].
const THETA_AUTHORITY_RAD: f64 = 0.15;

impl Autopilot {
    /// An autopilot for the airframe, gains placed at `reference`, feed-forward over the range.
    ///
    /// # Errors
    /// A speed in the range that does not trim.
    pub fn new(
        airframe: &Airframe,
        reference: &TrimPoint,
        v_low: f64,
        v_high: f64,
    ) -> Result<Self, SimError> {
        Ok(Self {
            gains: place_gains(airframe, reference),
            table: TrimTable::new(airframe, v_low, v_high, reference.spec.altitude_m)?,
            h_int: 0.0,
            v_int: 0.0,
        })
    }

    /// The trim table the autopilot feeds forward from.
    pub fn table(&self) -> &TrimTable {
        &self.table
    }

    /// Control commands for one step of `dt_s`.
    pub fn step(
        &mut self,
        cmd: &Command,
        state: &RigidBodyState,
        wind_ned_mps: &Vector3<f64>,
        dt_s: f64,
    ) -> Controls {
        let g = &self.gains;
        let air = AirData::from_uvw(&state.v_air_body_mps(wind_ned_mps));
        let (theta_ff, ff) = self.table.at(cmd.airspeed_mps);
        let h = -state.pos_ned_m.z;
        let h_dot = -state.v_ned_mps().z;
        let h_err = cmd.altitude_m - h;
        self.h_int = (self.h_int + h_err * dt_s).clamp(-200.0, 200.0);
        let theta_cmd = theta_ff
            + (g.k_h * h_err + g.k_h_int * self.h_int - g.k_hdot * h_dot)
                .clamp(-THETA_AUTHORITY_RAD, THETA_AUTHORITY_RAD);
        // In a bank the lift must grow by 1/cos(phi): the pitch loop holds height, its
        // integrator takes out the steady part.
        let elevator_rad = self.pitch_loop(ff.elevator_rad, theta_cmd, state);
        let lateral = self.lateral(cmd.bank_rad, state, &air, ff);
        let v_err = cmd.airspeed_mps - air.airspeed_mps;
        self.v_int = (self.v_int + v_err * dt_s).clamp(-50.0, 50.0);
        let rpm = ff.rpm + g.k_v * v_err + g.k_v_int * self.v_int;
        Controls {
            elevator_rad,
            rpm,
            ..lateral
        }
    }

    /// Control commands for one step of `dt_s` with the pitch attitude commanded directly
    /// (`theta_cmd_rad`, no height or speed loop), wings level and the rpm held at `rpm`: a
    /// zoom climb or a push-over, flown at constant power. The integrators hold.
    pub fn step_pitch(
        &self,
        theta_cmd_rad: f64,
        rpm: f64,
        state: &RigidBodyState,
        wind_ned_mps: &Vector3<f64>,
    ) -> Controls {
        let air = AirData::from_uvw(&state.v_air_body_mps(wind_ned_mps));
        let (_, ff) = self.table.at(air.airspeed_mps);
        Controls {
            elevator_rad: self.pitch_loop(ff.elevator_rad, theta_cmd_rad, state),
            rpm,
            ..self.lateral(0.0, state, &air, ff)
        }
    }

    /// Elevator holding the pitch attitude `theta_cmd_rad` about the feed-forward's
    /// `elevator_ff_rad`, damped by the pitch rate.
    fn pitch_loop(&self, elevator_ff_rad: f64, theta_cmd_rad: f64, state: &RigidBodyState) -> f64 {
        let g = &self.gains;
        elevator_ff_rad
            + g.k_theta * (state.euler().theta_rad - theta_cmd_rad)
            + g.k_q * state.omega_body_radps.y
    }

    /// Aileron and rudder for the bank `bank_rad` (a coordinated turn: the yaw rate of the
    /// bank, sideslip held at zero); elevator and rpm at the feed-forward's.
    fn lateral(
        &self,
        bank_rad: f64,
        state: &RigidBodyState,
        air: &AirData,
        ff: Controls,
    ) -> Controls {
        let g = &self.gains;
        let e = state.euler();
        let w = state.omega_body_radps;
        let aileron_rad = ff.aileron_rad + g.k_phi * (bank_rad - e.phi_rad) - g.k_p * w.x;
        let r_cmd = G0_MPS2 * e.phi_rad.sin() * e.theta_rad.cos() / air.airspeed_mps.max(1.0);
        let rudder_rad = ff.rudder_rad + g.k_r * (w.z - r_cmd) - g.k_beta * air.beta_rad;
        Controls {
            aileron_rad,
            rudder_rad,
            ..ff
        }
    }
}
