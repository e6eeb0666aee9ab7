//! Flying a scenario: trim, flight plan, autopilot, wind, actuators, RK4 at the simulation
//! rate, sensors at the log rate, and the flight-log-v1 table of it all.

use crate::SimError;
use crate::airframe::{Airframe, Controls};
use crate::airframes;
use crate::autopilot::{Autopilot, Command};
use crate::eom::{RigidBodyState, aero_state, derivatives, rk4_step};
use crate::maneuvers::{FlightPlan, InputAxis, InputSet, ManeuverKind, PhaseMode, flight_plan};
use crate::sensors::{
    AirDataConfig, AirDataSensors, Gps, GpsConfig, Imu, ImuGrade, InsAttitude, InsAttitudeConfig,
    RpmConfig, RpmSensor, Sensor, SurfaceConfig, SurfaceSensors, TruthSample,
};
use crate::trim::{TrimPoint, TrimSpec, stall_speed_mps, trim};
use crate::wind::{TurbulenceLevel, WindModel};
use aerofit_core::{AirData, GeodeticOrigin, wrap_pi};
use aerofit_flightlog::{FlightLog, Meta, columns as col};
use nalgebra::Vector3;
use serde_json::json;

/// Everything that defines a simulated flight (`aerofit simulate` flags).
#[derive(Clone, Debug, PartialEq)]
pub struct Scenario {
    /// Airframe name (`ultrastick120`, `c172`).
    pub aircraft: String,
    /// Maneuvers to fly.
    pub maneuver: ManeuverKind,
    /// Input shapes of identification windows.
    pub input_set: InputSet,
    /// Trim true airspeed [m/s].
    pub airspeed_mps: f64,
    /// Flight length [s].
    pub duration_s: f64,
    /// Steady wind, the air-mass velocity in NED (where the air moves to) [m/s].
    pub wind_ned_mps: Vector3<f64>,
    /// Dryden turbulence level.
    pub turbulence: TurbulenceLevel,
    /// Seed of every random stream (turbulence and sensors).
    pub seed: u64,
    /// IMU grade.
    pub imu: ImuGrade,
    /// Height above sea level [m]; `None` for the airframe's default.
    pub altitude_m: Option<f64>,
    /// Slowest airspeed of a speed sweep [m/s]; `None` for the airframe's default.
    pub sweep_min_airspeed_mps: Option<f64>,
    /// Integration rate [Hz] (>= 200, a multiple of the log rate).
    pub sim_rate_hz: f64,
    /// Log rate [Hz].
    pub log_rate_hz: f64,
}

impl Default for Scenario {
    fn default() -> Self {
        Self {
            aircraft: "ultrastick120".to_owned(),
            maneuver: ManeuverKind::Doublets,
            input_set: InputSet::Standard,
            airspeed_mps: 19.0,
            duration_s: 120.0,
            wind_ned_mps: Vector3::zeros(),
            turbulence: TurbulenceLevel::None,
            seed: 1,
            imu: ImuGrade::consumer(),
            altitude_m: None,
            sweep_min_airspeed_mps: None,
            sim_rate_hz: 200.0,
            log_rate_hz: 50.0,
        }
    }
}

/// Longest flight the simulator makes [s] (memory grows with it: about 0.4 kB per row).
const MAX_DURATION_S: f64 = 4.0 * 3600.0;
/// Start point of every simulated flight (UMore Park, Rosemount MN, as in the thesis).
const ORIGIN_LAT_DEG: f64 = 44.7258;
const ORIGIN_LON_DEG: f64 = -93.0759;

impl Scenario {
    /// Checks the settings.
    ///
    /// # Errors
    /// [`SimError::Config`] naming the setting.
    pub fn validate(&self) -> Result<(), SimError> {
        let bad = |msg: String| Err(SimError::Config(msg));
        if airframes::by_name(&self.aircraft).is_none() {
            return bad(format!(
                "unknown aircraft `{}` (known: {})",
                self.aircraft,
                airframes::AIRFRAME_NAMES.join(", ")
            ));
        }
        if !(self.duration_s.is_finite()
            && self.duration_s > 0.0
            && self.duration_s <= MAX_DURATION_S)
        {
            return bad(format!(
                "duration {} s must be in (0, {MAX_DURATION_S}] s",
                self.duration_s
            ));
        }
        if !(self.airspeed_mps.is_finite() && self.airspeed_mps > 0.0) {
            return bad(format!(
                "airspeed {} m/s must be positive",
                self.airspeed_mps
            ));
        }
        if !self
            .wind_ned_mps
            .iter()
            .all(|w| w.is_finite() && w.abs() < 50.0)
        {
            return bad(format!(
                "wind {:?} m/s must be finite and below 50 m/s per axis",
                self.wind_ned_mps
            ));
        }
        if !(self.log_rate_hz > 0.0 && self.sim_rate_hz >= 200.0) {
            return bad(
                "the simulation rate must be >= 200 Hz and the log rate positive".to_owned(),
            );
        }
        let ratio = self.sim_rate_hz / self.log_rate_hz;
        if (ratio - ratio.round()).abs() > 1e-9 || ratio < 1.0 {
            return bad(format!(
                "the simulation rate {} Hz must be a whole multiple of the log rate {} Hz",
                self.sim_rate_hz, self.log_rate_hz
            ));
        }
        self.imu
            .validate()
            .map_err(|e| SimError::Config(format!("IMU grade: {e}")))
    }
}

/// A simulated flight.
#[derive(Debug)]
pub struct SimOutput {
    /// The flight log (sensor columns, truth columns, `segment_id`), with its sidecar metadata.
    pub log: FlightLog,
    /// The trim the flight started from.
    pub trim: TrimPoint,
    /// The phases flown.
    pub plan: FlightPlan,
}

fn servo(x: f64, cmd: f64, dt: f64, limits: &crate::ActuatorLimits) -> f64 {
    let lag = 1.0 - (-dt / limits.tau_s).exp(); // exact first-order step
    let max_step = limits.rate_max_radps * dt;
    let next = x + (lag * (cmd - x)).clamp(-max_step, max_step);
    next.clamp(-limits.deflection_max_rad, limits.deflection_max_rad)
}

/// Column buffers, one per log column, in output order.
struct Columns {
    names: Vec<&'static str>,
    values: Vec<Vec<f64>>,
}

impl Columns {
    fn new(names: Vec<&'static str>, rows: usize) -> Self {
        let values = names.iter().map(|_| Vec::with_capacity(rows)).collect();
        Self { names, values }
    }
    fn push_row(&mut self, row: &[f64]) {
        for (v, x) in self.values.iter_mut().zip(row) {
            v.push(*x);
        }
    }
}

const COLUMNS: [&str; 45] = [
    col::TIME_S,
    col::GYRO_X,
    col::GYRO_Y,
    col::GYRO_Z,
    col::ACCEL_X,
    col::ACCEL_Y,
    col::ACCEL_Z,
    col::ELEVATOR,
    col::AILERON,
    col::RUDDER,
    col::RPM,
    col::THROTTLE,
    col::GPS_LAT_DEG,
    col::GPS_LON_DEG,
    col::GPS_ALT_M,
    col::GPS_VN,
    col::GPS_VE,
    col::GPS_VD,
    col::PHI,
    col::THETA,
    col::PSI,
    col::AIRSPEED,
    col::ALPHA,
    col::BETA,
    col::TRUTH_AIRSPEED,
    col::TRUTH_ALPHA,
    col::TRUTH_BETA,
    col::TRUTH_U,
    col::TRUTH_V,
    col::TRUTH_W,
    col::TRUTH_P,
    col::TRUTH_Q,
    col::TRUTH_R,
    col::TRUTH_PHI,
    col::TRUTH_THETA,
    col::TRUTH_PSI,
    col::TRUTH_WIND_N,
    col::TRUTH_WIND_E,
    col::TRUTH_WIND_D,
    col::TRUTH_VN,
    col::TRUTH_VE,
    col::TRUTH_VD,
    col::TRUTH_ALT_M,
    "truth_elevator_rad",
    "segment_id",
];

struct Sensors {
    imu: Imu,
    gps: Gps,
    surfaces: SurfaceSensors,
    rpm: RpmSensor,
    air_data: AirDataSensors,
    ins: InsAttitude,
}

/// Flies a scenario.
///
/// # Errors
/// Invalid settings, no trim at the airspeed (the message says the lowest that trims), or a
/// flight that leaves the simulator's valid range.
pub fn simulate(scenario: &Scenario) -> Result<SimOutput, SimError> {
    scenario.validate()?;
    let airframe = airframes::by_name(&scenario.aircraft)
        .ok_or_else(|| SimError::Config(format!("unknown aircraft `{}`", scenario.aircraft)))?;
    let altitude_m = scenario.altitude_m.unwrap_or(airframe.default_altitude_m);
    let spec = TrimSpec {
        airspeed_mps: scenario.airspeed_mps,
        bank_rad: 0.0,
        gamma_rad: 0.0,
        altitude_m,
    };
    let trim_point = trim(&airframe, &spec)?;
    let v_stall = stall_speed_mps(&airframe, altitude_m).unwrap_or(0.5 * scenario.airspeed_mps);
    let v_min = scenario
        .sweep_min_airspeed_mps
        .unwrap_or(airframe.sweep_min_airspeed_mps)
        .max(1.1 * v_stall)
        .min(scenario.airspeed_mps);
    let mut autopilot = Autopilot::new(
        &airframe,
        &trim_point,
        v_min.min(scenario.airspeed_mps) - 0.5,
        scenario.airspeed_mps + 0.5,
    )?;
    let plan = flight_plan(
        &airframe,
        scenario.maneuver,
        scenario.input_set,
        scenario.airspeed_mps,
        v_min,
        v_stall,
        scenario.duration_s,
    );
    fly(
        &airframe,
        scenario,
        &trim_point,
        &mut autopilot,
        plan,
        v_stall,
        altitude_m,
    )
}

#[allow(clippy::too_many_lines)]
fn fly(
    airframe: &Airframe,
    scenario: &Scenario,
    trim_point: &TrimPoint,
    autopilot: &mut Autopilot,
    plan: FlightPlan,
    v_stall: f64,
    altitude_m: f64,
) -> Result<SimOutput, SimError> {
    let dt = 1.0 / scenario.sim_rate_hz;
    let decimation = (scenario.sim_rate_hz / scenario.log_rate_hz).round() as usize;
    let n_steps = (scenario.duration_s * scenario.sim_rate_hz).round() as usize;
    let n_rows = n_steps / decimation + 1;
    let seed = scenario.seed;
    // The local NED frame has its origin at sea level under the start point, so that
    // -pos_ned.z is the height; the simulator's sea level is the WGS-84 ellipsoid (no geoid),
    // which makes gps_alt_m the height above the ellipsoid as flight-log-v1 asks.
    let origin = GeodeticOrigin {
        lat_deg: ORIGIN_LAT_DEG,
        lon_deg: ORIGIN_LON_DEG,
        alt_m: 0.0,
    };
    let mut wind = WindModel::new(
        scenario.wind_ned_mps,
        scenario.turbulence,
        altitude_m,
        dt,
        seed,
    );
    let mut sensors = Sensors {
        imu: Imu::new(scenario.imu.clone(), seed),
        gps: Gps::new(GpsConfig::default(), origin, seed),
        surfaces: SurfaceSensors::new(SurfaceConfig::default(), seed),
        rpm: RpmSensor::new(RpmConfig::default(), seed),
        air_data: AirDataSensors::new(AirDataConfig::default(), seed),
        ins: InsAttitude::new(InsAttitudeConfig::default(), seed),
    };
    let mut wind_ned = wind.step(scenario.airspeed_mps, 0.0);
    let mut state: RigidBodyState =
        trim_point.state(Vector3::new(0.0, 0.0, -altitude_m), 0.0, &wind_ned);
    let mut actual: Controls = trim_point.controls;
    let mut columns = Columns::new(COLUMNS.to_vec(), n_rows);
    let mut bank_at_phase_start = 0.0;
    let mut bank_cmd = 0.0;
    let mut phase_index = 0;
    // Where a zoom phase is: 0 climbing, 1 diving, 2 recovered (see `PhaseMode::Zoom`).
    let mut zoom_stage = 0;
    let rpm_span = airframe.propeller.rpm_max - airframe.propeller.rpm_min;
    for step in 0..=n_steps {
        let t = step as f64 * dt;
        let k = plan.phase_index_at(t);
        if k != phase_index {
            phase_index = k;
            bank_at_phase_start = bank_cmd;
            zoom_stage = 0;
        }
        let phase = &plan.phases[k];
        let tau = t - phase.start_s;
        let command: Controls = match phase.mode {
            PhaseMode::Autopilot {
                airspeed_start_mps,
                airspeed_end_mps,
                bank_rad,
                roll_in_s,
            } => {
                let span = (phase.end_s - phase.start_s).max(dt);
                let s = (tau / span).clamp(0.0, 1.0);
                let ramp = (tau / roll_in_s).clamp(0.0, 1.0);
                bank_cmd = bank_at_phase_start + (bank_rad - bank_at_phase_start) * ramp;
                let cmd = Command {
                    airspeed_mps: airspeed_start_mps + (airspeed_end_mps - airspeed_start_mps) * s,
                    altitude_m,
                    bank_rad: bank_cmd,
                };
                autopilot.step(&cmd, &state, &wind_ned, dt)
            }
            PhaseMode::Zoom {
                pitch_rad,
                exit_airspeed_mps,
                dive_pitch_rad,
                airspeed_mps,
            } => {
                bank_cmd = 0.0;
                let v = AirData::from_uvw(&state.v_air_body_mps(&wind_ned)).airspeed_mps;
                if zoom_stage == 0 && v < exit_airspeed_mps {
                    zoom_stage = 1;
                } else if zoom_stage == 1 && v > 0.95 * airspeed_mps {
                    zoom_stage = 2;
                }
                let (theta_trim, trim_controls) = autopilot.table().at(airspeed_mps);
                // The pull-up is ramped over 1.5 s, as a pilot would fly it.
                let ramp = (tau / 1.5).clamp(0.0, 1.0);
                match zoom_stage {
                    0 => autopilot.step_pitch(
                        theta_trim + (pitch_rad - theta_trim) * ramp,
                        trim_controls.rpm,
                        &state,
                        &wind_ned,
                    ),
                    1 => autopilot.step_pitch(dive_pitch_rad, trim_controls.rpm, &state, &wind_ned),
                    _ => autopilot.step(
                        &Command {
                            airspeed_mps,
                            altitude_m,
                            bank_rad: 0.0,
                        },
                        &state,
                        &wind_ned,
                        dt,
                    ),
                }
            }
            PhaseMode::OpenLoop { input, lead_in_s } => {
                bank_cmd = 0.0;
                let mut c = trim_point.controls;
                let value = input.value(tau - lead_in_s);
                match input.axis {
                    InputAxis::Elevator => c.elevator_rad += value,
                    InputAxis::Aileron => c.aileron_rad += value,
                    InputAxis::Rudder => c.rudder_rad += value,
                    InputAxis::Rpm => c.rpm += value,
                }
                c
            }
        };
        let p = &airframe.propeller;
        let rpm_cmd = command.rpm.clamp(p.rpm_min, p.rpm_max);
        // Actuators move toward their commands; the positions they reach are what the next
        // step flies with, and so what the sensors read at this instant (logged before the
        // move they would lag the applied surface by one integration step).
        let lim = &airframe.actuators;
        actual.elevator_rad = servo(actual.elevator_rad, command.elevator_rad, dt, lim);
        actual.aileron_rad = servo(actual.aileron_rad, command.aileron_rad, dt, lim);
        actual.rudder_rad = servo(actual.rudder_rad, command.rudder_rad, dt, lim);
        actual.rpm += (1.0 - (-dt / p.rpm_tau_s).exp()) * (rpm_cmd - actual.rpm);
        if step % decimation == 0 {
            let air = aero_state(&state, &wind_ned, &actual);
            let v_air = state.v_air_body_mps(&wind_ned);
            let euler = state.euler();
            let f_body = derivatives(airframe, &state, &actual, &wind_ned).f_body_mps2;
            let v_ned = state.v_ned_mps();
            let truth = TruthSample {
                time_s: t,
                omega_body_radps: state.omega_body_radps,
                f_body_mps2: f_body,
                pos_ned_m: state.pos_ned_m,
                v_ned_mps: v_ned,
                euler,
                airspeed_mps: air.airspeed_mps,
                alpha_rad: air.alpha_rad,
                beta_rad: air.beta_rad,
                elevator_rad: actual.elevator_rad,
                aileron_rad: actual.aileron_rad,
                rudder_rad: actual.rudder_rad,
                rpm: actual.rpm,
            };
            let imu = sensors.imu.sample(&truth);
            let gps = sensors.gps.sample(&truth);
            let surf = sensors.surfaces.sample(&truth);
            let rpm = sensors.rpm.sample(&truth);
            let ad = sensors.air_data.sample(&truth);
            let ins = sensors.ins.sample(&truth);
            let (lat, lon, alt, gv) = match gps {
                Some(g) => (g.lat_deg, g.lon_deg, g.alt_m, g.v_ned_mps),
                None => (f64::NAN, f64::NAN, f64::NAN, Vector3::repeat(f64::NAN)),
            };
            columns.push_row(&[
                t,
                imu.gyro_radps.x,
                imu.gyro_radps.y,
                imu.gyro_radps.z,
                imu.accel_mps2.x,
                imu.accel_mps2.y,
                imu.accel_mps2.z,
                surf[0],
                surf[1],
                surf[2],
                rpm.unwrap_or(f64::NAN),
                (rpm_cmd - p.rpm_min) / rpm_span,
                lat,
                lon,
                alt,
                gv.x,
                gv.y,
                gv.z,
                ins.phi_rad,
                ins.theta_rad,
                ins.psi_rad,
                ad.airspeed_mps,
                ad.alpha_rad,
                ad.beta_rad,
                air.airspeed_mps,
                air.alpha_rad,
                air.beta_rad,
                v_air.x,
                v_air.y,
                v_air.z,
                state.omega_body_radps.x,
                state.omega_body_radps.y,
                state.omega_body_radps.z,
                euler.phi_rad,
                euler.theta_rad,
                wrap_pi(euler.psi_rad),
                wind_ned.x,
                wind_ned.y,
                wind_ned.z,
                v_ned.x,
                v_ned.y,
                v_ned.z,
                -state.pos_ned_m.z,
                actual.elevator_rad,
                f64::from(phase.segment_id),
            ]);
        }
        if step == n_steps {
            break;
        }
        // The airframe flies one step with the actuators where they now are.
        let (next, _) = rk4_step(airframe, &state, &actual, &wind_ned, dt);
        state = next;
        let air = aero_state(&state, &wind_ned, &actual);
        check_in_range(t + dt, &state, air.airspeed_mps, air.alpha_rad, v_stall)?;
        wind_ned = wind.step(air.airspeed_mps, state.euler().psi_rad);
    }
    let mut log = FlightLog::new(columns.values[0].clone())?;
    for (name, values) in columns.names.iter().zip(columns.values).skip(1) {
        log.push_column(name, values)?;
    }
    log.set_meta(sidecar(
        airframe, scenario, trim_point, &plan, &sensors, altitude_m,
    ));
    Ok(SimOutput {
        log,
        trim: *trim_point,
        plan,
    })
}

fn check_in_range(
    t: f64,
    state: &RigidBodyState,
    v: f64,
    alpha: f64,
    v_stall: f64,
) -> Result<(), SimError> {
    let finite = state
        .v_body_mps
        .iter()
        .chain(state.omega_body_radps.iter())
        .all(|x| x.is_finite());
    let why = if !finite {
        Some("the state is not finite".to_owned())
    } else if v < 0.7 * v_stall {
        Some(format!(
            "airspeed {v:.1} m/s, far below the stall speed {v_stall:.1} m/s"
        ))
    } else if alpha.abs() > 35f64.to_radians() {
        Some(format!("angle of attack {:.0} deg", alpha.to_degrees()))
    } else if -state.pos_ned_m.z < 5.0 {
        Some("the aircraft hit the ground".to_owned())
    } else {
        None
    };
    why.map_or(Ok(()), |why| Err(SimError::Diverged { time_s: t, why }))
}

fn sidecar(
    airframe: &Airframe,
    scenario: &Scenario,
    trim_point: &TrimPoint,
    plan: &FlightPlan,
    sensors: &Sensors,
    altitude_m: f64,
) -> Meta {
    let mut meta = Meta {
        aircraft: Some(airframe.name.to_owned()),
        source: Some("simulation".to_owned()),
        notes: Some(format!(
            "aerofit simulate --aircraft {} --maneuver {} --airspeed-mps {} --duration-s {} --seed {}",
            airframe.name,
            serde_json::to_value(scenario.maneuver)
                .map(|v| v.as_str().unwrap_or("").to_owned())
                .unwrap_or_default(),
            scenario.airspeed_mps,
            scenario.duration_s,
            scenario.seed
        )),
        sensors: Some(json!({
            "imu": scenario.imu,
            "gps": GpsConfig::default(),
            "surfaces": SurfaceConfig::default(),
            "rpm": RpmConfig::default(),
            "air_data": AirDataConfig::default(),
            "ins_attitude": InsAttitudeConfig::default(),
            "seed": scenario.seed,
        })),
        extra: serde_json::Map::new(),
    };
    let c = &trim_point.controls;
    meta.extra.insert(
        "generator".to_owned(),
        json!(format!("aerofit {}", env!("CARGO_PKG_VERSION"))),
    );
    meta.extra.insert(
        "trim".to_owned(),
        json!({
            "airspeed_mps": trim_point.spec.airspeed_mps, "alpha_rad": trim_point.alpha_rad,
            "beta_rad": trim_point.beta_rad, "theta_rad": trim_point.euler.theta_rad,
            "elevator_rad": c.elevator_rad, "aileron_rad": c.aileron_rad,
            "rudder_rad": c.rudder_rad, "rpm": c.rpm, "altitude_m": altitude_m,
        }),
    );
    meta.extra.insert(
        "condition".to_owned(),
        json!({
            "wind_ned_mps": [scenario.wind_ned_mps.x, scenario.wind_ned_mps.y, scenario.wind_ned_mps.z],
            "turbulence": scenario.turbulence,
            "start": {"lat_deg": ORIGIN_LAT_DEG, "lon_deg": ORIGIN_LON_DEG, "alt_m": altitude_m},
        }),
    );
    meta.extra
        .insert("maneuvers".to_owned(), json!(plan.phases));
    let g = sensors.imu.gyro_bias_radps();
    let a = sensors.imu.accel_bias_mps2();
    meta.extra.insert(
        "sensor_truth".to_owned(),
        json!({
            "gyro_turn_on_bias_radps": [g.x, g.y, g.z],
            "accel_turn_on_bias_mps2": [a.x, a.y, a.z],
            "surface_bias_rad": sensors.surfaces.bias_rad(),
        }),
    );
    meta
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn servo_obeys_rate_and_deflection_limits() {
        let lim = crate::ActuatorLimits {
            deflection_max_rad: 0.4,
            rate_max_radps: 1.0,
            tau_s: 0.001,
        };
        let x = servo(0.0, 1.0, 0.01, &lim);
        assert!((x - 0.01).abs() < 1e-12, "rate limited to 1 rad/s: {x}");
        let mut y = 0.0;
        for _ in 0..1000 {
            y = servo(y, 1.0, 0.01, &lim);
        }
        assert!((y - 0.4).abs() < 1e-12, "deflection limited: {y}");
    }
}
