//! The simulator is physics: trims hold, the accelerometer and turn kinematics obey the
//! rigid-body relations, energy is conserved where it must be, and seeds reproduce flights.

use aerofit_core::{Euler, G0_MPS2, c_body_ned};
use aerofit_flightlog::columns as col;
use aerofit_flightsim::wind::TurbulenceLevel;
use aerofit_flightsim::{
    AeroCoefficients, AeroModel, AeroState, Controls, Geometry, ManeuverKind, Scenario, TrimSpec,
    airframes, rk4_step, simulate, trim,
};
use nalgebra::Vector3;

const DT_S: f64 = 1.0 / 200.0;

fn level(v: f64, h: f64) -> TrimSpec {
    TrimSpec {
        airspeed_mps: v,
        bank_rad: 0.0,
        gamma_rad: 0.0,
        altitude_m: h,
    }
}

/// Bounds on the drift of a trimmed aircraft flown hands-off for 60 s in still air: the trim
/// residual is below 1e-10 m/s^2, so anything visible would be an integration or model error
/// (the slowest stable modes would take far longer than 60 s to show a 1e-10 start).
const TRIM_HOLD_V_MPS: f64 = 0.01;
const TRIM_HOLD_ANGLE_RAD: f64 = 1e-3;
const TRIM_HOLD_ALT_M: f64 = 0.1;

#[test]
fn trim_holds_for_60_s_without_inputs() {
    for (airframe, v) in [
        (airframes::ultrastick120(), 19.0),
        (airframes::c172(), 50.0),
    ] {
        let h = airframe.default_altitude_m;
        let point = trim(&airframe, &level(v, h)).expect("trims");
        let mut state = point.state(Vector3::new(0.0, 0.0, -h), 0.3, &Vector3::zeros());
        let start = state;
        for _ in 0..(60.0 / DT_S) as usize {
            state = rk4_step(&airframe, &state, &point.controls, &Vector3::zeros(), DT_S).0;
        }
        let (e0, e1) = (start.euler(), state.euler());
        assert!(
            (state.v_body_mps - start.v_body_mps).amax() < TRIM_HOLD_V_MPS,
            "{}: velocity drifted",
            airframe.name
        );
        assert!(
            state.omega_body_radps.amax() < TRIM_HOLD_ANGLE_RAD,
            "{}: rates grew",
            airframe.name
        );
        for (a, b) in [
            (e0.phi_rad, e1.phi_rad),
            (e0.theta_rad, e1.theta_rad),
            (e0.psi_rad, e1.psi_rad),
        ] {
            assert!(
                (a - b).abs() < TRIM_HOLD_ANGLE_RAD,
                "{}: attitude drifted {a} -> {b}",
                airframe.name
            );
        }
        assert!(
            (state.pos_ned_m.z - start.pos_ned_m.z).abs() < TRIM_HOLD_ALT_M,
            "{}: height drifted",
            airframe.name
        );
        // It flew 60 s along its heading: distance = V t.
        let travelled = (state.pos_ned_m - start.pos_ned_m).norm();
        assert!(
            (travelled - 60.0 * v).abs() < 0.5,
            "{}: travelled {travelled} m",
            airframe.name
        );
    }
}

/// The accelerometer reads specific force: -g in the body z axis (times cos theta) in level flight.
#[test]
fn accelerometer_reads_minus_g_in_level_flight() {
    let airframe = airframes::ultrastick120();
    let point = trim(&airframe, &level(19.0, 300.0)).expect("trims");
    let state = point.state(Vector3::new(0.0, 0.0, -300.0), 0.0, &Vector3::zeros());
    let (_, f_body) = rk4_step(&airframe, &state, &point.controls, &Vector3::zeros(), DT_S);
    let g_body = c_body_ned(&point.euler) * Vector3::new(0.0, 0.0, G0_MPS2);
    assert!(
        (f_body + g_body).amax() < 1e-8,
        "f {f_body:?} vs -g {g_body:?}"
    );
    assert!((f_body.z + G0_MPS2 * point.euler.theta_rad.cos()).abs() < 1e-8);
}

/// In a steady coordinated turn the specific force is the load factor 1/cos(phi) times g, in
/// the body x-z plane, and the turn rate is g tan(phi) / V.
#[test]
fn steady_turn_obeys_load_factor_and_turn_rate() {
    for (airframe, v) in [
        (airframes::ultrastick120(), 19.0),
        (airframes::c172(), 50.0),
    ] {
        for bank_deg in [30.0f64, 45.0, -45.0] {
            let phi = bank_deg.to_radians();
            let spec = TrimSpec {
                bank_rad: phi,
                ..level(v, airframe.default_altitude_m)
            };
            let point = trim(&airframe, &spec).expect("turn trims");
            let state = point.state(
                Vector3::new(0.0, 0.0, -spec.altitude_m),
                1.0,
                &Vector3::zeros(),
            );
            let (next, f_body) =
                rk4_step(&airframe, &state, &point.controls, &Vector3::zeros(), DT_S);
            let n = f_body.norm() / G0_MPS2;
            // Exact kinematics of a steady level turn: f = omega x v - g, with omega vertical and
            // v horizontal, so n = sqrt(1 + (psi_dot V / g)^2) ...
            let psi_dot_trim = point.turn_rate_radps;
            let n_kinematic = (1.0 + (psi_dot_trim * v / G0_MPS2).powi(2)).sqrt();
            assert!(
                (n - n_kinematic).abs() < 1e-6,
                "{} bank {bank_deg}: load factor {n} vs {n_kinematic}",
                airframe.name
            );
            // ... and a coordinated turn (no side force) has n = 1/cos(phi) up to the small
            // sideslip and pitch of the trim (0.5%).
            assert!(
                (n * phi.cos() - 1.0).abs() < 5e-3,
                "{} bank {bank_deg}: n cos(phi) = {}",
                airframe.name,
                n * phi.cos()
            );
            assert!(
                f_body.y.abs() < 1e-8,
                "coordinated: no side force, got {}",
                f_body.y
            );
            // psi_dot = g tan(phi) / V_horizontal; the air velocity is horizontal here.
            let psi_dot = G0_MPS2 * phi.tan() / v;
            // Exact for alpha = beta = 0 (Stevens & Lewis eq. 3.6-5); the trim's alpha and
            // beta move it by under 1%.
            assert!(
                (point.turn_rate_radps - psi_dot).abs() < 1e-2 * psi_dot.abs(),
                "turn rate {} vs {psi_dot}",
                point.turn_rate_radps
            );
            // r = psi_dot cos(phi) cos(theta) (3.16), and the rates stay put over a step.
            let r = psi_dot_trim * phi.cos() * point.euler.theta_rad.cos();
            assert!((point.omega_body_radps.z - r).abs() < 1e-9 * r.abs().max(1.0));
            assert!((next.omega_body_radps - state.omega_body_radps).amax() < 1e-9);
        }
    }
}

/// Lift without drag, side force or thrust does no work on the translational motion; moments
/// (here: weathercock, roll and yaw damping, pitch stiffness) keep the glider pointed into the
/// wind but only exchange rotational energy with the air.
#[derive(Debug)]
struct LiftOnly;
impl AeroModel for LiftOnly {
    fn coefficients(&self, s: &AeroState, geometry: &Geometry) -> AeroCoefficients {
        let two_v = 2.0 * s.airspeed_mps;
        let w = s.omega_body_radps;
        let (ph, qh, rh) = (
            w.x * geometry.span_m / two_v,
            w.y * geometry.chord_m / two_v,
            w.z * geometry.span_m / two_v,
        );
        AeroCoefficients {
            cl: 0.3 + 4.5 * s.alpha_rad,
            c_roll: -0.05 * s.beta_rad - 0.4 * ph,
            c_pitch: 0.02 - 0.6 * s.alpha_rad - 12.0 * qh,
            c_yaw: 0.1 * s.beta_rad - 0.2 * rh,
            ..AeroCoefficients::default()
        }
    }
    fn alpha_stall_rad(&self) -> f64 {
        0.3
    }
}

/// RK4 at 200 Hz over 60 s: the energy error is O(dt^4) per unit time, far below 1e-7 of the
/// total (a first-order integrator would miss by 1e-3).
const ENERGY_REL_TOL: f64 = 1e-7;

#[test]
fn energy_is_conserved_in_a_glide_without_drag() {
    let mut airframe = airframes::ultrastick120();
    airframe.aero = Box::new(LiftOnly);
    let controls = Controls {
        elevator_rad: 0.0,
        aileron_rad: 0.0,
        rudder_rad: 0.0,
        rpm: 0.0,
    };
    let euler = Euler {
        phi_rad: 0.3,
        theta_rad: 0.05,
        psi_rad: 0.0,
    };
    let start = aerofit_flightsim::RigidBodyState {
        pos_ned_m: Vector3::new(0.0, 0.0, -500.0),
        // 25 m/s, nose 0.3 rad up and banked: far from the glider's own trim, so it zooms,
        // turns and flies a phugoid.
        v_body_mps: Vector3::new(25.0, 0.0, 0.5),
        quat_ned_body: aerofit_core::quat_ned_body_from_euler(&Euler {
            theta_rad: 0.3,
            ..euler
        }),
        omega_body_radps: Vector3::new(0.1, 0.05, -0.05),
    };
    let m = airframe.mass.mass_kg;
    let energy = |s: &aerofit_flightsim::RigidBodyState| {
        0.5 * m * s.v_body_mps.norm_squared() + m * G0_MPS2 * (-s.pos_ned_m.z)
    };
    let mut state = start;
    let mut max_rel_error = 0.0f64;
    let mut height_swing_m = 0.0f64;
    for _ in 0..(60.0 / DT_S) as usize {
        state = rk4_step(&airframe, &state, &controls, &Vector3::zeros(), DT_S).0;
        max_rel_error = max_rel_error.max((energy(&state) - energy(&start)).abs() / energy(&start));
        height_swing_m = height_swing_m.max((state.pos_ned_m.z - start.pos_ned_m.z).abs());
    }
    assert!(
        max_rel_error < ENERGY_REL_TOL,
        "energy error {max_rel_error:e}"
    );
    // It did glide: height traded for speed and back (a phugoid), not a frozen state.
    assert!(height_swing_m > 5.0, "height swing {height_swing_m} m");
}

#[test]
fn ground_velocity_is_air_velocity_plus_wind_in_the_log() {
    let scenario = Scenario {
        maneuver: ManeuverKind::Mixed,
        duration_s: 40.0,
        wind_ned_mps: Vector3::new(5.0, -2.0, 0.0),
        turbulence: TurbulenceLevel::Light,
        seed: 11,
        ..Scenario::default()
    };
    let log = simulate(&scenario).expect("flies").log;
    let c = |n: &str| log.column(n).expect(n);
    let (u, v, w) = (c(col::TRUTH_U), c(col::TRUTH_V), c(col::TRUTH_W));
    let (phi, theta, psi) = (c(col::TRUTH_PHI), c(col::TRUTH_THETA), c(col::TRUTH_PSI));
    let wind = [
        c(col::TRUTH_WIND_N),
        c(col::TRUTH_WIND_E),
        c(col::TRUTH_WIND_D),
    ];
    let ground = [c(col::TRUTH_VN), c(col::TRUTH_VE), c(col::TRUTH_VD)];
    let mut turbulence_seen = 0.0f64;
    for k in 0..log.len() {
        let c_ned_body = c_body_ned(&Euler {
            phi_rad: phi[k],
            theta_rad: theta[k],
            psi_rad: psi[k],
        })
        .transpose();
        let air_ned = c_ned_body * Vector3::new(u[k], v[k], w[k]);
        for axis in 0..3 {
            let residual = air_ned[axis] + wind[axis][k] - ground[axis][k];
            assert!(residual.abs() < 1e-9, "row {k} axis {axis}: {residual}");
        }
        turbulence_seen = turbulence_seen.max((wind[0][k] - 5.0).abs());
    }
    assert!(turbulence_seen > 0.1, "light turbulence must move the air");
}

#[test]
fn same_seed_gives_the_same_flight_and_another_seed_another() {
    let scenario = Scenario {
        duration_s: 20.0,
        turbulence: TurbulenceLevel::Light,
        seed: 3,
        ..Scenario::default()
    };
    let dir = std::env::temp_dir().join(format!("aerofit-seed-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let write = |s: &Scenario, name: &str| {
        let path = dir.join(name);
        aerofit_flightlog::write(&simulate(s).expect("flies").log, &path).expect("writes");
        std::fs::read(&path).expect("reads")
    };
    let a = write(&scenario, "a.csv");
    let b = write(&scenario, "b.csv");
    let c = write(
        &Scenario {
            seed: 4,
            ..scenario.clone()
        },
        "c.csv",
    );
    std::fs::remove_dir_all(&dir).ok();
    assert!(a == b, "same seed, same bytes");
    assert!(a != c, "another seed, another flight");
}

#[test]
fn too_slow_an_airspeed_fails_naming_the_lowest_that_trims() {
    let airframe = airframes::c172();
    let err = trim(&airframe, &level(15.0, 1500.0)).expect_err("below the stall");
    let msg = err.to_string();
    assert!(msg.contains("below what the c172 can hold"), "{msg}");
    let lowest = aerofit_flightsim::stall_speed_mps(&airframe, 1500.0).expect("has a stall speed");
    assert!(
        lowest > 20.0 && lowest < 32.0,
        "C172 clean stall about 25 m/s TAS at 1500 m, got {lowest}"
    );
}

/// The zoom climbs fly as planned (`ManeuverKind::ZoomClimb`) on both airframes: the pitch
/// reaches most of the 50 deg asked (the Cessna's slower pitch loop gets to about 41), the
/// speed falls to 60% of the trim or below, and the dive and the autopilot bring it back
/// within 5% of the trim by the end of the flight.
#[test]
fn zoom_climbs_trade_the_speed_and_recover_it() {
    for (aircraft, v) in [("ultrastick120", 19.0), ("c172", 55.0)] {
        let log = simulate(&Scenario {
            aircraft: aircraft.to_owned(),
            maneuver: ManeuverKind::ZoomClimb,
            airspeed_mps: v,
            duration_s: 100.0,
            ..Scenario::default()
        })
        .expect("the zoom climbs fly")
        .log;
        let airspeed = log.column(col::TRUTH_AIRSPEED).expect("truth airspeed");
        let theta = log.column(col::TRUTH_THETA).expect("truth pitch");
        let max_pitch_deg = theta.iter().fold(f64::MIN, |m, t| m.max(t.to_degrees()));
        let min_airspeed = airspeed.iter().fold(f64::MAX, |m, a| m.min(*a));
        let tail = &airspeed[airspeed.len() - 500..];
        let end_airspeed = tail.iter().sum::<f64>() / tail.len() as f64;
        assert!(
            max_pitch_deg > 40.0,
            "{aircraft}: pitch {max_pitch_deg:.1} deg"
        );
        assert!(
            min_airspeed < 0.6 * v,
            "{aircraft}: down to {min_airspeed:.1} m/s"
        );
        assert!(
            (end_airspeed - v).abs() < 0.05 * v,
            "{aircraft}: {end_airspeed:.1} m/s at the end"
        );
    }
}
