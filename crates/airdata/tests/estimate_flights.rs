//! The estimator on flights it was never tuned on, against the simulators' truth: the
//! bundled Ultra Stick 120 flights with a model that the identifier made from the
//! identification flight (not the simulator's own linearisation), and the JSBSim Cessna 172.
//!
//! The tuning defaults were chosen on other simulated flights (other seeds and winds; see
//! `tuning.rs`). Tests marked `#[ignore]` state acceptance criteria of issue 4 that the
//! estimator does not meet yet; `cargo test -- --ignored` shows by how much.

use aerofit_airdata::{
    AirDataTuning, Architecture, DEFAULT_SETTLE_S, ErrorStats, EstimatorConfig, ModelDynamics,
    ModelSchedule, Reference, RunSummary, Turbulence, run_estimator,
};
use aerofit_flightlog::{FlightLog, columns as col};
use aerofit_model::{Axis, LinearModel, ModelSet};
use aerofit_sysid::{IdentifyConfig, identify_model};
use aerofit_testkit::{bundled_flights_dir, shared_flights_dir};
use std::path::Path;
use std::sync::OnceLock;

fn read(path: &Path) -> FlightLog {
    aerofit_flightlog::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

fn identify(path: &Path) -> LinearModel {
    let log = read(path);
    identify_model(
        &[log],
        &[Axis::Longitudinal, Axis::Lateral],
        &IdentifyConfig::default(),
    )
    .unwrap_or_else(|e| panic!("identifying {}: {e}", path.display()))
    .0
}

/// The model `aerofit identify` makes from the bundled 19 m/s identification flight.
fn us120_model() -> &'static LinearModel {
    static MODEL: OnceLock<LinearModel> = OnceLock::new();
    MODEL.get_or_init(|| identify(&bundled_flights_dir().join("us120_v19_id.parquet")))
}

/// The model identified from the JSBSim Cessna's 45 m/s identification flight.
fn jsbsim_c172_model() -> &'static LinearModel {
    static MODEL: OnceLock<LinearModel> = OnceLock::new();
    MODEL.get_or_init(|| identify(&shared_flights_dir().join("c172p_v45_all.csv")))
}

/// The model identified from the JSBSim Cessna's 60 m/s identification flight.
fn jsbsim_c172_v60_model() -> &'static LinearModel {
    static MODEL: OnceLock<LinearModel> = OnceLock::new();
    MODEL.get_or_init(|| identify(&shared_flights_dir().join("c172p_v60_all.csv")))
}

fn schedule(model: &LinearModel) -> ModelSchedule {
    let (dynamics, columns) =
        ModelDynamics::from_model(model, "identified").expect("an identified model has both axes");
    ModelSchedule::single(dynamics, columns)
}

fn estimate(
    log: &FlightLog,
    model: &LinearModel,
    cfg: &EstimatorConfig,
) -> (RunSummary, ErrorStats) {
    estimate_with(log, &schedule(model), cfg)
}

fn estimate_with(
    log: &FlightLog,
    schedule: &ModelSchedule,
    cfg: &EstimatorConfig,
) -> (RunSummary, ErrorStats) {
    let reference = Reference::from_log(log).expect("the flight has truth columns");
    let mut stats = ErrorStats::new(DEFAULT_SETTLE_S);
    let summary = run_estimator(log, schedule, cfg, |row| {
        stats.add(row, &reference);
        Ok(())
    })
    .expect("the estimator runs");
    (summary, stats)
}

fn bundled(name: &str) -> FlightLog {
    read(&bundled_flights_dir().join(name))
}

/// RMS limits of issue 4 near trim: V 0.5 m/s, alpha 0.5 deg, beta 1.0 deg.
fn assert_near_trim_accuracy(name: &str, s: &ErrorStats) {
    let (v, a, b) = (
        s.airspeed.rms(),
        s.alpha.rms().to_degrees(),
        s.beta.rms().to_degrees(),
    );
    assert!(v <= 0.5, "{name}: RMS airspeed error {v:.3} m/s > 0.5");
    assert!(a <= 0.5, "{name}: RMS alpha error {a:.3} deg > 0.5");
    assert!(b <= 1.0, "{name}: RMS beta error {b:.3} deg > 1.0");
}

fn assert_inside_3sigma(name: &str, s: &ErrorStats, fraction: f64) {
    for (q, stats) in [
        ("airspeed", s.airspeed),
        ("alpha", s.alpha),
        ("beta", s.beta),
    ] {
        let inside = stats.fraction_inside_3sigma();
        assert!(
            inside >= fraction,
            "{name}: {q} inside its 3-sigma {:.2}% of the time < {:.0}%",
            100.0 * inside,
            100.0 * fraction
        );
    }
}

fn assert_wind_converged(name: &str, s: &ErrorStats) {
    for (axis, w) in ["north", "east", "down"].iter().zip(&s.wind) {
        assert!(w.count() > 0, "{name}: no wind reference");
        assert!(
            w.rms() <= 0.5,
            "{name}: RMS {axis} wind error {:.3} m/s > 0.5",
            w.rms()
        );
    }
}

#[test]
fn sustained_banked_turns_stay_accurate_and_inside_their_bounds() {
    let (summary, s) = estimate(
        &bundled("us120_v19_turns.parquet"),
        us120_model(),
        &EstimatorConfig::default(),
    );
    assert_near_trim_accuracy("turns", &s);
    assert_inside_3sigma("turns", &s, 0.99);
    assert_wind_converged("turns", &s);
    assert_eq!(summary.rejected_updates, 0, "{summary:?}");
}

#[test]
fn still_air_holdout_is_accurate_and_the_wind_converges() {
    let (_, s) = estimate(
        &bundled("us120_v19_holdout.parquet"),
        us120_model(),
        &EstimatorConfig::default(),
    );
    assert_near_trim_accuracy("holdout", &s);
    assert_wind_converged("holdout", &s);
    assert_inside_3sigma("holdout", &s, 0.99);
}

/// Issue 4's light-turbulence case. It meets alpha (0.50 deg), beta (0.77 deg) and the
/// 3-sigma bounds (100%), not V (0.58 m/s) or the north wind (0.58 m/s). What was measured
/// (through the CLI, on this flight):
///
/// - Knowing the true wind averaged over the flight, V would be off by the along-track gust,
///   0.46 m/s RMS; averaged over 30 s, 0.59 m/s; over 10 s, 0.35 m/s. The filter does as
///   well as knowing the 30 s mean: meeting 0.5 m/s needs the along-track gust followed on
///   a 10-20 s scale (it follows 41% of it).
/// - That gust is seen only through the speed derivatives: X_u = -0.36 /s and Z_u = -0.63 /s
///   make a 0.5 m/s gust a force of 0.18 and 0.32 m/s^2, the size of the linear model's own
///   force error against the truth states in these manoeuvres (0.26 and 0.11 m/s^2 RMS
///   after a 5 s mean).
/// - The model's identification error is not the limit: with the simulator's own
///   linearisation V is 0.59 m/s.
/// - Gust, mean-wind, aero-bias and update-rate settings, the specific-force update and a
///   gust with its own along-track statistics all gave 0.62-0.75 m/s on the six turbulent
///   tuning flights (0.67 with the preset), the lower ones outside their 3 sigma.
/// - The error is mostly slow: its mean over the flight is -0.38 m/s (the along-track wind
///   off by +0.39), its standard deviation 0.44 m/s, and the filter's own sigma 0.95 m/s.
///   On the six tuning flights the flight means are -0.46 to +0.44 m/s; on one of them (seed
///   35) the estimated along-track gust (Dryden, 0.78 m/s over 16 s at this height) follows
///   the true one 20-30 s late.
/// - An optimal linear filter on an idealised version of this problem
///   (`tuning/turbulence_bound.py`: the exact linear model, the simulator's Dryden gusts,
///   the model's error as a stationary process with the spectrum measured against the calm
///   twin of this flight, white sensors) would reach 0.36 m/s: 0.5 m/s is not ruled out by
///   the information. Its limit is the x-force model error; with the error's spectrum from
///   calm 45 deg turns instead, it reads 0.71 m/s, and from doublets alone 0.33 m/s.
/// - Settings near the truth's statistics (gust 0.77 m/s over 16 s horizontal and vertical,
///   force bias 0.2 m/s^2 over 5 s, no parameter-error noise) give V 0.45 m/s here but lose
///   the bounds: beta 96.9% inside 3 sigma on this flight, and entries down to 89.7% on the
///   six tuning flights (mean RMS V 0.59 m/s). The gap to the idealised 0.36 m/s is the
///   price of consistency where the model error is not stationary (turns, large inputs).
#[test]
#[ignore = "issue 4 open: in light turbulence RMS V is 0.58 m/s and the north wind 0.58 m/s (limits 0.5)"]
fn light_turbulence_with_wind_meets_the_near_trim_limits() {
    let cfg = EstimatorConfig {
        tuning: AirDataTuning::for_turbulence(Turbulence::Light),
        ..EstimatorConfig::default()
    };
    let (_, s) = estimate(
        &bundled("us120_v19_mixed_wind5_turb.parquet"),
        us120_model(),
        &cfg,
    );
    assert_near_trim_accuracy("mixed, 5 m/s wind, light turbulence", &s);
    assert_inside_3sigma("mixed, 5 m/s wind, light turbulence", &s, 0.99);
    assert_wind_converged("mixed, 5 m/s wind, light turbulence", &s);
}

/// The JSBSim Ultra Stick 25e at 19 m/s in light Dryden turbulence with a 3 m/s wind, 30 deg
/// turns and airspeeds from 16 to 26 m/s, with the model identified from its 17 m/s flight:
/// an airframe (servo lag, delay and hysteresis) and a simulator no tuning saw. The filter
/// must know how wrong it is: V, alpha and beta inside its own 3 sigma 99% of the time, and
/// no more than a handful of updates rejected.
#[test]
fn jsbsim_ultrastick25e_in_light_turbulence_stays_inside_its_bounds() {
    let model = identify(&shared_flights_dir().join("us25e_v17_all.csv"));
    let cfg = EstimatorConfig {
        tuning: AirDataTuning::for_turbulence(Turbulence::Light),
        ..EstimatorConfig::default()
    };
    let (summary, s) = estimate(
        &read(&shared_flights_dir().join("us25e_v19_mixed_wind3N_turb.csv")),
        &model,
        &cfg,
    );
    eprintln!(
        "us25e in light turbulence: RMS V {:.2} m/s, alpha {:.2} deg, beta {:.2} deg, {} updates rejected",
        s.airspeed.rms(),
        s.alpha.rms().to_degrees(),
        s.beta.rms().to_degrees(),
        summary.rejected_updates
    );
    assert_inside_3sigma("us25e in light turbulence", &s, 0.99);
    assert!(summary.rejected_updates <= 5, "{summary:?}");
}

/// Thesis Figs. 4.4-4.6: with a consumer MEMS IMU the single filter cannot tell its
/// accelerometer biases from model error, so its errors outgrow the bounds it claims; the
/// cascade stays inside its own.
#[test]
fn single_filter_is_overconfident_with_a_consumer_imu_and_the_cascade_is_not() {
    let log = bundled("us120_v19_turns.parquet");
    let (_, cascaded) = estimate(&log, us120_model(), &EstimatorConfig::default());
    let single_cfg = EstimatorConfig {
        architecture: Architecture::Single,
        ..EstimatorConfig::default()
    };
    let (_, single) = estimate(&log, us120_model(), &single_cfg);
    let (c, s) = (
        cascaded.airspeed.fraction_inside_3sigma(),
        single.airspeed.fraction_inside_3sigma(),
    );
    assert!(c >= 0.99, "cascaded airspeed inside 3 sigma {c:.3}");
    assert!(
        s < 0.9,
        "single airspeed inside 3 sigma {s:.3}: not overconfident?"
    );
    assert!(
        single.airspeed.rms() > 2.0 * cascaded.airspeed.rms(),
        "single {:.3} vs cascaded {:.3} m/s",
        single.airspeed.rms(),
        cascaded.airspeed.rms()
    );
}

/// The estimator reads IMU, GPS, surfaces and rpm only: a copy of the flight without the air
/// data, attitude and truth columns gives the very same estimates.
#[test]
fn estimates_do_not_depend_on_air_data_or_truth_columns() {
    let full = bundled("us120_v19_holdout.parquet");
    let mut bare = FlightLog::new(full.time_s().to_vec()).unwrap();
    let keep: Vec<&str> = col::IMU
        .iter()
        .chain(col::GPS)
        .chain(&[col::ELEVATOR, col::AILERON, col::RUDDER, col::RPM])
        .copied()
        .collect();
    for name in &keep {
        bare.push_column(name, full.column(name).unwrap().to_vec())
            .unwrap();
    }
    let model = schedule(us120_model());
    let cfg = EstimatorConfig::default();
    let collect = |log: &FlightLog| {
        let mut rows = Vec::new();
        run_estimator(log, &model, &cfg, |r| {
            rows.push((
                r.time_s,
                r.air.airspeed_mps,
                r.air.alpha_rad,
                r.air.beta_rad,
            ));
            Ok(())
        })
        .unwrap();
        rows
    };
    let (a, b) = (collect(&full), collect(&bare));
    assert_eq!(a.len(), b.len());
    assert!(
        a == b,
        "the estimates changed when the air data columns were removed"
    );
}

/// The JSBSim Cessna with models identified from its own identification flights (45 and 60
/// m/s): each of those flights with its model, and the 50 m/s flights, which have no
/// identification flight of their own, with the set of the two (5 m/s off the 45 m/s trim a
/// single model's airspeed is 2.4 m/s RMS off: what scheduling is for, see the scheduling
/// tests).
#[test]
fn jsbsim_cessna_meets_its_limits() {
    let set = ModelSet::new(
        vec![
            ("c172p_v45".to_owned(), jsbsim_c172_model().clone()),
            ("c172p_v60".to_owned(), jsbsim_c172_v60_model().clone()),
        ],
        "airspeed_mps",
        "linear",
        true,
    )
    .expect("a consistent set");
    let set = ModelSchedule::from_set(&set, "c172p set").expect("the set has both axes");
    for (name, schedule) in [
        ("c172p_v45_all.csv", schedule(jsbsim_c172_model())),
        ("c172p_v60_all.csv", schedule(jsbsim_c172_v60_model())),
        ("c172p_v50_holdout.csv", set.clone()),
        ("c172p_v50_mixed_wind5N.csv", set.clone()),
    ] {
        let (_, s) = estimate_with(
            &read(&shared_flights_dir().join(name)),
            &schedule,
            &EstimatorConfig::default(),
        );
        let (v, a, b) = (
            s.airspeed.rms(),
            s.alpha.rms().to_degrees(),
            s.beta.rms().to_degrees(),
        );
        assert!(
            v <= 1.0 && a <= 0.7 && b <= 1.5,
            "{name}: V {v:.2} m/s, alpha {a:.2} deg, beta {b:.2} deg"
        );
        assert_inside_3sigma(name, &s, 0.99);
    }
}
