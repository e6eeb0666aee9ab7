//! Independent data: the JSBSim flights in flights/jsbsim, made with a simulator nobody
//! on the team wrote.

mod common;
use common::{identify_defaults, jsbsim as flight};

use aerofit_model::Axis;
use aerofit_sysid::kinematics::Kinematics;
use aerofit_sysid::{IdentifyConfig, Silent, identify_axis, validate_axis};

fn holdout_theil(id: &[&str], holdout: &str, kinematics: Kinematics) -> Vec<(String, f64)> {
    let cfg = IdentifyConfig {
        kinematics,
        ..IdentifyConfig::default()
    };
    let logs: Vec<_> = id.iter().map(|n| flight(n)).collect();
    let hold = flight(holdout);
    let mut out = Vec::new();
    for axis in [Axis::Longitudinal, Axis::Lateral] {
        let fit = identify_axis(axis, &logs, &cfg, &mut Silent)
            .unwrap_or_else(|e| panic!("{axis:?}: {e}"));
        assert!(
            fit.oe.iterations <= 15,
            "{axis:?}: {} iterations",
            fit.oe.iterations
        );
        let model_axis = fit.axis_model();
        let trim_of = |name: &str| fit.trim_value(name);
        for m in validate_axis(axis, &model_axis, &trim_of, &hold, &cfg)
            .unwrap_or_else(|e| panic!("{e}"))
        {
            out.push((m.name, m.theil_u));
        }
    }
    out
}

/// The JSBSim Ultra Stick identification flights, 15 to 22 m/s.
const ULTRA_STICK_ID_FLIGHTS: [&str; 5] = [
    "us120_v15_all",
    "us120_v18_all",
    "us120_v21_all",
    "us25e_v17_all",
    "us25e_v22_all",
];

/// Theil U at or below 0.3 is the acceptance line the field uses (Jategaonkar 2015, §11.3).
const THEIL_ACCEPT: f64 = 0.3;

#[test]
fn jsbsim_c172_model_from_45_mps_predicts_the_50_mps_holdout() {
    for (output, u) in holdout_theil(&["c172p_v45_all"], "c172p_v50_holdout", Kinematics::Linear) {
        assert!(u <= THEIL_ACCEPT, "holdout {output}: Theil U {u:.3}");
    }
}

/// The Ultra Stick 120 model from the 18 m/s flight predicts the 18 m/s mixed flight (turns
/// and doublets in a 3 m/s wind with light Dryden turbulence) on the rates, within issue
/// 17's line of 0.3. Both flights bank to 20-40 deg between the doublets; with the linear
/// kinematics the pitch rate's Theil U is 0.48, with the gravity, Euler and rate-velocity
/// terms beyond the linear ones in the fit and the prediction (`Kinematics::Nonlinear`) 0.17.
#[test]
fn jsbsim_us120_model_from_18_mps_predicts_the_turbulent_18_mps_flight_on_the_rates() {
    for (output, u) in holdout_theil(
        &["us120_v18_all"],
        "us120_v18_mixed_wind3S_turb",
        Kinematics::Nonlinear,
    ) {
        if output.ends_with("_radps") {
            assert!(u <= THEIL_ACCEPT, "holdout {output}: Theil U {u:.3}");
        }
    }
}

/// Issue 17: no identification flight may end in "no convergence", and each converges
/// within 15 iterations. The 15 m/s Ultra Stick 120 and the 22 m/s Ultra Stick 25e
/// longitudinal fits used to creep for 30 iterations with the linear kinematics and the air
/// data alone (the maneuvers bank to 40 deg; the 22 m/s fit wandered to M_q > 0). With the
/// defaults, the accelerometers as outputs and the kinematics of higher likelihood (here
/// the nonlinear ones, by thousands of log-likelihood units on the Ultra Sticks), every
/// JSBSim identification flight converges within 15 iterations and fits the rates under the
/// acceptance line.
#[test]
fn jsbsim_identification_flights_converge_within_15_iterations_with_the_defaults() {
    for name in ULTRA_STICK_ID_FLIGHTS.into_iter().chain([
        "c172p_v45_all",
        "c172p_v50_all",
        "c172p_v60_all",
    ]) {
        for fit in &identify_defaults(&flight(name)) {
            let axis = fit.axis.key();
            assert!(
                fit.oe.iterations <= 15,
                "{name} {axis}: {} iterations",
                fit.oe.iterations
            );
            if name.starts_with("us") {
                assert_eq!(fit.kinematics, Kinematics::Nonlinear, "{name}");
                let reason = fit.kinematics_reason.as_deref().unwrap_or_default();
                assert!(reason.contains("fit the data better"), "{name}: {reason}");
            }
            for m in fit.metrics.iter().filter(|m| m.name.ends_with("_radps")) {
                assert!(
                    m.theil_u <= THEIL_ACCEPT,
                    "{name} {}: Theil U {:.3}",
                    m.name,
                    m.theil_u
                );
            }
        }
    }
}

/// Issue 17: each Ultra Stick identification flight, identified with the defaults from its
/// first 178 s (the first round of maneuvers and its trim lead-in), predicts the rest of its
/// record (the second round, signs reversed) with `validate --reestimate-initial`: worst
/// Theil U on q, p and r at most 0.3.
#[test]
fn jsbsim_ultra_stick_models_predict_a_holdout_at_their_speed_on_the_rates() {
    const SPLIT_S: f64 = 178.0;
    for name in ULTRA_STICK_ID_FLIGHTS {
        let log = flight(name);
        let end = log.time_s().last().copied().unwrap_or_default();
        let (first, rest) = (
            log.slice_time(0.0, SPLIT_S - 0.01).expect("first round"),
            log.slice_time(SPLIT_S, end).expect("second round"),
        );
        for fit in &identify_defaults(&first) {
            let cfg = IdentifyConfig {
                kinematics: fit.kinematics,
                ..IdentifyConfig::default()
            };
            let model = fit.axis_model();
            let trim_of = |n: &str| fit.trim_value(n);
            for m in validate_axis(fit.axis, &model, &trim_of, &rest, &cfg)
                .unwrap_or_else(|e| panic!("{name}: {e}"))
                .iter()
                .filter(|m| m.name.ends_with("_radps"))
            {
                eprintln!("{name} holdout {}: Theil U {:.3}", m.name, m.theil_u);
                assert!(
                    m.theil_u <= THEIL_ACCEPT,
                    "{name} holdout {}: Theil U {:.3}",
                    m.name,
                    m.theil_u
                );
            }
        }
    }
}

/// The flight with its rpm column replaced by `name` = `values`.
fn with_propulsion(
    log: &aerofit_flightlog::FlightLog,
    name: &str,
    values: Vec<f64>,
) -> aerofit_flightlog::FlightLog {
    let mut out = aerofit_flightlog::FlightLog::new(log.time_s().to_vec()).expect("time");
    for column in log.column_names() {
        if !matches!(column, "time_s" | "rpm" | "throttle" | "engine_n1_pct") {
            out.push_column(column, log.column(column).expect("column").to_vec())
                .expect("column");
        }
    }
    out.push_column(name, values).expect("propulsion column");
    out
}

/// Issue 18, item 5: a jet logs its fan speed N1 and many logs only the throttle command;
/// either is the propulsion input where no rpm or thrust is logged, entering the X row only,
/// and X comes out with the sign of thrust. N1 here is the JSBSim Ultra Stick 120's logged
/// propeller speed (held between its 5 Hz samples) in percent of 10,000 rpm: a shaft speed
/// in percent of a reference, which is what N1 is.
#[test]
fn n1_or_throttle_is_the_propulsion_input_where_no_rpm_is_logged() {
    let log = flight("us120_v18_all");
    let rpm = log.column("rpm").expect("rpm");
    let mut held = f64::NAN;
    let first = rpm
        .iter()
        .copied()
        .find(|v| v.is_finite())
        .expect("an rpm sample");
    let n1: Vec<f64> = rpm
        .iter()
        .map(|v| {
            if v.is_finite() {
                held = *v;
            }
            100.0 * if held.is_finite() { held } else { first } / 10_000.0
        })
        .collect();
    let throttle = log.column("throttle").expect("throttle").to_vec();
    for (name, values) in [("engine_n1_pct", n1), ("throttle", throttle)] {
        let flight = with_propulsion(&log, name, values);
        let fit = identify_axis(
            Axis::Longitudinal,
            std::slice::from_ref(&flight),
            &IdentifyConfig::default(),
            &mut Silent,
        )
        .unwrap_or_else(|e| panic!("{name}: {e}"));
        assert_eq!(fit.structure.inputs[1], name);
        let (x, std) = (fit.b[(0, 1)], fit.b_std[(0, 1)]);
        assert!(x > 3.0 * std, "{name}: X = {x:.4e} +- {std:.2e}");
        assert!(
            !fit.structure.free_b.contains(&(1, 1)) && !fit.structure.free_b.contains(&(2, 1)),
            "{name} enters X only"
        );
        eprintln!("{name}: X = {x:.4e} +- {std:.2e}");
    }
}
