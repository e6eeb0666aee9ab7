//! Scheduled model sets on the bundled speed sweeps (thesis Sec. 5.3, Fig. 5.5 and the fix of
//! Sec. 6.2): models identified at each trim from the bundled identification flights with
//! `identify`'s defaults, blended by airspeed, against one mid-range model, with the
//! estimator's defaults (the air found from the data).

use aerofit_airdata::{
    DEFAULT_SETTLE_S, ErrorStats, EstimatorConfig, Interpolation, ModelDynamics, ModelSchedule,
    Reference, ScheduleVariable, run_estimator,
};
use aerofit_flightlog::FlightLog;
use aerofit_model::{Axis, LinearModel, ModelSet};
use aerofit_sysid::{IdentifyConfig, identify_model};
use aerofit_testkit::{bundled_flights_dir, jsbsim_flight};

/// The bundled Ultra Stick identification flights, one per trim (13-22 m/s).
const ULTRA_STICK_TRIMS: [&str; 4] = [
    "us120_v13_id.parquet",
    "us120_v16_id.parquet",
    "us120_v19_id.parquet",
    "us120_v22_id.parquet",
];

/// The bundled Cessna identification flights, one per trim (45-60 m/s).
const CESSNA_TRIMS: [&str; 4] = [
    "c172_v45_id.parquet",
    "c172_v50_id.parquet",
    "c172_v55_id.parquet",
    "c172_v60_id.parquet",
];

fn read(name: &str) -> FlightLog {
    let path = bundled_flights_dir().join(name);
    aerofit_flightlog::read(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

fn identify(name: &str, cfg: &IdentifyConfig) -> LinearModel {
    identify_model(&[read(name)], &[Axis::Longitudinal, Axis::Lateral], cfg)
        .unwrap_or_else(|e| panic!("identifying {name}: {e}"))
        .0
}

fn set_of(names: &[&str], allow_gaps: bool, cfg: &IdentifyConfig) -> ModelSet {
    let models = names
        .iter()
        .map(|n| (n.to_string(), identify(n, cfg)))
        .collect();
    ModelSet::new(models, "airspeed_mps", "linear", allow_gaps).expect("a consistent set")
}

/// The Ultra Stick set, identified once for all the tests.
fn ultra_stick_set() -> &'static ModelSet {
    static SET: std::sync::OnceLock<ModelSet> = std::sync::OnceLock::new();
    SET.get_or_init(|| set_of(&ULTRA_STICK_TRIMS, false, &IdentifyConfig::default()))
}

/// The Ultra Stick set fitted in the thesis's form ([`IdentifyConfig::thesis_form`]).
fn ultra_stick_thesis_form_set() -> &'static ModelSet {
    static SET: std::sync::OnceLock<ModelSet> = std::sync::OnceLock::new();
    SET.get_or_init(|| set_of(&ULTRA_STICK_TRIMS, false, &IdentifyConfig::thesis_form()))
}

/// The Cessna set (its envelopes leave gaps, so it allows them), identified once.
fn cessna_set() -> &'static ModelSet {
    static SET: std::sync::OnceLock<ModelSet> = std::sync::OnceLock::new();
    SET.get_or_init(|| set_of(&CESSNA_TRIMS, true, &IdentifyConfig::default()))
}

fn single(model: &LinearModel) -> ModelSchedule {
    let (d, c) = ModelDynamics::from_model(model, "single").expect("both axes");
    ModelSchedule::single(d, c)
}

/// Runs the cascade; statistics over the whole flight and the band `slow_mps`, and the
/// airspeed estimate row by row with the index of the lower active model.
fn run(
    log: &FlightLog,
    schedule: &ModelSchedule,
    slow_mps: [f64; 2],
) -> (ErrorStats, Vec<(f64, usize)>) {
    let reference = Reference::from_log(log).expect("truth columns");
    let mut stats = ErrorStats::new(DEFAULT_SETTLE_S).with_band(slow_mps);
    let mut trace = Vec::new();
    run_estimator(log, schedule, &EstimatorConfig::default(), |row| {
        stats.add(row, &reference);
        trace.push((row.air.airspeed_mps, row.active.lower));
        Ok(())
    })
    .expect("the estimator runs");
    (stats, trace)
}

fn deg(rad: f64) -> f64 {
    rad.to_degrees()
}

/// Issue 5 on the Ultra Stick sweep (21 -> 13 m/s with 45 deg turns, thesis Flight 26),
/// with the models fitted in the thesis's form, whose single 19 m/s model degrades off its
/// trim as the thesis's does (beta below 15 m/s 0.85 deg, the set 0.30). Below 17 m/s the
/// single model is beyond its envelope, where the estimator widens its error with the
/// dynamic pressure (`model_extrapolation_error_scale`) and leans less on it: without that,
/// 0.64 deg. The default identification's models read 0.99 and 0.28 deg; their single
/// model read 0.50 deg without the widening, a 0.55x advantage against the 0.5x, so
/// that this comparison keeps the thesis's form. The other tests here use the default set.
#[test]
fn ultra_stick_sweep_set_fixes_the_single_model_degradation() {
    let set = ultra_stick_thesis_form_set();
    let log = read("us120_sweep_21_13.parquet");
    let slow = [0.0, 15.0];
    let (one, _) = run(&log, &single(&set.models[2]), slow);
    let (blend, _) = run(
        &log,
        &ModelSchedule::from_set(set, "set").expect("set"),
        slow,
    );
    let (one_slow, blend_slow) = (&one.bands[0], &blend.bands[0]);
    println!(
        "beta below 15 m/s: one model {:.2} deg (whole flight {:.2}), the set {:.2} deg",
        deg(one_slow.beta.rms()),
        deg(one.beta.rms()),
        deg(blend_slow.beta.rms())
    );
    assert!(
        blend_slow.beta.count() > 1000,
        "the sweep spends time below 15 m/s"
    );
    // The thesis's degradation with one 19 m/s model: beta error grows below 15 m/s. The
    // filter takes the model's parameter error at the perturbation from its trim as process
    // noise, so its bounds widen with it and still hold the error.
    assert!(
        deg(one_slow.beta.rms()) > deg(one.beta.rms()),
        "beta below 15 m/s {:.2} deg, whole flight {:.2} deg",
        deg(one_slow.beta.rms()),
        deg(one.beta.rms())
    );
    assert!(
        one.beta.fraction_inside_3sigma() >= 0.99,
        "one model: beta inside 3 sigma {:.4}",
        one.beta.fraction_inside_3sigma()
    );
    // The set: the limits over the whole flight, transitions included.
    assert!(
        deg(blend.alpha.rms()) <= 0.7,
        "alpha {}",
        deg(blend.alpha.rms())
    );
    assert!(
        deg(blend.beta.rms()) <= 1.5,
        "beta {}",
        deg(blend.beta.rms())
    );
    assert!(
        blend_slow.beta.rms() <= 0.5 * one_slow.beta.rms(),
        "beta below 15 m/s: set {:.2} deg vs single {:.2} deg",
        deg(blend_slow.beta.rms()),
        deg(one_slow.beta.rms())
    );
    for (q, s) in [
        ("V", blend.airspeed),
        ("alpha", blend.alpha),
        ("beta", blend.beta),
    ] {
        assert!(
            s.fraction_inside_3sigma() >= 0.99,
            "{q} inside 3 sigma {:.2}%",
            100.0 * s.fraction_inside_3sigma()
        );
    }
}

/// Dynamic pressure as the blending variable, and nearest-model switching: measured against
/// the linear blend in airspeed on the same sweep. Switching changes only the model, so the
/// airspeed estimate shows no step where the nearest model changes.
#[test]
fn blending_variable_and_switching_on_the_sweep() {
    let set = ultra_stick_set();
    let log = read("us120_sweep_21_13.parquet");
    let slow = [0.0, 15.0];
    let base = ModelSchedule::from_set(set, "set").expect("set");
    let (by_v, _) = run(&log, &base, slow);
    let (by_q, _) = run(
        &log,
        &base
            .clone()
            .with_variable(ScheduleVariable::DynamicPressure),
        slow,
    );
    let (nearest, trace) = run(&log, &base.with_interpolation(Interpolation::Nearest), slow);
    // Both blends meet the limits; they differ by little (see the issue 5 notes for values).
    for s in [&by_v, &by_q] {
        assert!(deg(s.alpha.rms()) <= 0.7 && deg(s.beta.rms()) <= 1.5);
    }
    assert!((by_q.beta.rms() - by_v.beta.rms()).abs() < 0.2 * by_v.beta.rms());
    // Nearest switching is coarser than blending but still inside the limits.
    assert!(deg(nearest.beta.rms()) <= 1.5);
    // No jump at a switch: the sample-to-sample change of the estimate where the model
    // changes is no larger than the largest elsewhere.
    let steps: Vec<(f64, bool)> = trace
        .windows(2)
        .map(|w| ((w[1].0 - w[0].0).abs(), w[1].1 != w[0].1))
        .collect();
    let switches: Vec<f64> = steps.iter().filter(|s| s.1).map(|s| s.0).collect();
    let elsewhere = steps
        .iter()
        .filter(|s| !s.1)
        .map(|s| s.0)
        .fold(0.0, f64::max);
    assert!(!switches.is_empty(), "the sweep crosses trims");
    let worst_switch = switches.iter().copied().fold(0.0, f64::max);
    assert!(
        worst_switch <= elsewhere,
        "step at a switch {worst_switch:.3} m/s > largest elsewhere {elsewhere:.3} m/s"
    );
}

/// The same on the Cessna 172 sweep (60 -> 45 m/s with 45 deg turns) with its four trims.
/// Their envelopes (about +-2 m/s around each trim) leave gaps, so the set allows them.
#[test]
fn cessna_sweep_set_meets_the_limits() {
    let set = cessna_set();
    let log = read("c172_sweep_60_45.parquet");
    let slow = [0.0, 48.0];
    let (one, _) = run(&log, &single(&set.models[0]), slow);
    let (blend, _) = run(
        &log,
        &ModelSchedule::from_set(set, "set").expect("set"),
        slow,
    );
    eprintln!(
        "c172 sweep: set V {:.3} m/s, alpha {:.3} deg, beta {:.3} deg; the 45 m/s model alone V {:.3} m/s",
        blend.airspeed.rms(),
        deg(blend.alpha.rms()),
        deg(blend.beta.rms()),
        one.airspeed.rms()
    );
    assert!(deg(blend.alpha.rms()) <= 0.7 && deg(blend.beta.rms()) <= 1.5);
    assert!(
        blend.airspeed.rms() < 0.5 * one.airspeed.rms(),
        "the 45 m/s model alone is worse"
    );
    for (q, s) in [
        ("V", blend.airspeed),
        ("alpha", blend.alpha),
        ("beta", blend.beta),
    ] {
        assert!(
            s.fraction_inside_3sigma() >= 0.99,
            "{q} inside 3 sigma {:.2}%",
            100.0 * s.fraction_inside_3sigma()
        );
    }
}

/// Issue 17 on independent data: the JSBSim Ultra Stick 120 set, identified with the default
/// options from the calm flights at 15, 18 and 21 m/s (each with the nonlinear kinematics,
/// which fit these banked maneuvers better), on JSBSim's 20 -> 13 m/s sweep with 45 deg
/// turns: issue 5's sweep limits, below 15 m/s as over the whole flight.
#[test]
fn jsbsim_ultra_stick_set_from_the_default_identification_meets_the_sweep_limits() {
    let models: Vec<(String, LinearModel)> = ["us120_v15_all", "us120_v18_all", "us120_v21_all"]
        .iter()
        .map(|name| {
            let log = aerofit_flightlog::read(&jsbsim_flight(name)).expect("bundled flight");
            let (model, fits) = identify_model(
                &[log],
                &[Axis::Longitudinal, Axis::Lateral],
                &IdentifyConfig::default(),
            )
            .unwrap_or_else(|e| panic!("identifying {name}: {e}"));
            assert!(
                fits[0]
                    .kinematics_reason
                    .as_deref()
                    .is_some_and(|r| r.contains("nonlinear kinematics fit the data better")),
                "{name}: {:?}",
                fits[0].kinematics_reason
            );
            ((*name).to_owned(), model)
        })
        .collect();
    let set = ModelSet::new(models, "airspeed_mps", "linear", false).expect("a consistent set");
    let log = aerofit_flightlog::read(&jsbsim_flight("us120_sweep_v20_13_turns45"))
        .expect("bundled flight");
    let (s, _) = run(
        &log,
        &ModelSchedule::from_set(&set, "set").expect("set"),
        [0.0, 15.0],
    );
    let slow = &s.bands[0];
    assert!(
        slow.beta.count() > 1000,
        "the sweep spends time below 15 m/s"
    );
    for (band, [v, alpha, beta]) in [
        ("whole flight", [s.airspeed, s.alpha, s.beta]),
        ("below 15 m/s", [slow.airspeed, slow.alpha, slow.beta]),
    ] {
        assert!(
            deg(alpha.rms()) <= 0.7 && deg(beta.rms()) <= 1.5,
            "{band}: alpha {:.2} deg, beta {:.2} deg",
            deg(alpha.rms()),
            deg(beta.rms())
        );
        for (q, e) in [("V", v), ("alpha", alpha), ("beta", beta)] {
            assert!(
                e.fraction_inside_3sigma() >= 0.99,
                "{band}: {q} inside 3 sigma {:.2}%",
                100.0 * e.fraction_inside_3sigma()
            );
        }
    }
}

#[test]
fn cessna_holdouts_with_the_set_are_inside_3sigma() {
    let set = cessna_set();
    let schedule = ModelSchedule::from_set(set, "set").expect("set");
    for flight in ["c172_v45_holdout.parquet", "c172_v60_holdout.parquet"] {
        let (s, _) = run(&read(flight), &schedule, [0.0, 0.0]);
        for (q, stats) in [("V", s.airspeed), ("alpha", s.alpha), ("beta", s.beta)] {
            let inside = stats.fraction_inside_3sigma();
            assert!(inside >= 0.99, "{flight}: {q} inside 3 sigma {inside:.4}");
        }
    }
}

/// Every bundled model file loads under the current schema and drives the estimator.
#[test]
fn bundled_models_load() {
    let dir = aerofit_testkit::workspace_root().join("models");
    let mut n = 0;
    for entry in std::fs::read_dir(&dir).expect("models/") {
        let path = entry.expect("entry").path();
        if path.extension().is_none_or(|e| e != "json") {
            continue;
        }
        let text = std::fs::read_to_string(&path).expect("reads");
        let name = path.display().to_string();
        if text.contains("\"aerofit-model-set\"") {
            let set = ModelSet::from_json_str(&text, &name).unwrap_or_else(|e| panic!("{e}"));
            ModelSchedule::from_set(&set, &name).unwrap_or_else(|e| panic!("{e}"));
        } else {
            let m = LinearModel::from_json_str(&text, &name).unwrap_or_else(|e| panic!("{e}"));
            ModelDynamics::from_model(&m, &name).unwrap_or_else(|e| panic!("{e}"));
        }
        n += 1;
    }
    assert!(
        n >= 10,
        "models/ holds the identified models and both sets ({n} files)"
    );
}
