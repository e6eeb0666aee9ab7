//! The estimator on flights it was never tuned on, against the simulators' truth: the
//! bundled Ultra Stick 120 flights with a model that the identifier made from the
//! identification flight (not the simulator's own linearisation), and the JSBSim Cessna 172.
//! The models come from `identify`'s defaults and the estimator runs with its own (the air
//! found from the data), except where a test names another setting. The one exception on
//! the model side is the bundled turbulent flight's, fitted in the thesis's form
//! ([`IdentifyConfig::thesis_form`]); see its test.
//!
//! The tuning defaults were chosen on other simulated flights (other seeds and winds; see
//! the crate README).

use aerofit_airdata::{
    AirDataTuning, AirMass, AirMassConfig, Architecture, DEFAULT_SETTLE_S, ErrorStats,
    EstimatorConfig, ModelDynamics, ModelSchedule, Reference, RunSummary, Turbulence,
    run_estimator,
};
use aerofit_flightlog::{FlightLog, columns as col};
use aerofit_model::{Axis, LinearModel, ModelSet};
use aerofit_sysid::{IdentifyConfig, identify_model};
use aerofit_testkit::{bundled_flights_dir, jsbsim_flight};
use std::path::Path;
use std::sync::OnceLock;

fn read(path: &Path) -> FlightLog {
    aerofit_flightlog::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

fn identify(path: &Path) -> LinearModel {
    identify_with(path, &IdentifyConfig::default())
}

fn identify_with(path: &Path, cfg: &IdentifyConfig) -> LinearModel {
    let log = read(path);
    identify_model(&[log], &[Axis::Longitudinal, Axis::Lateral], cfg)
        .unwrap_or_else(|e| panic!("identifying {}: {e}", path.display()))
        .0
}

/// The model identified from `path` with `vanes` removed (issue 18): without beta the
/// lateral axis is fitted to p, r, phi and a_y (v unmeasured), without alpha the
/// longitudinal one to q, theta, a_x, a_z and V (u, w unmeasured).
fn identify_without(path: &Path, vanes: &[&str]) -> LinearModel {
    identify_without_with(path, vanes, &IdentifyConfig::default())
}

fn identify_without_with(path: &Path, vanes: &[&str], cfg: &IdentifyConfig) -> LinearModel {
    let mut log = read(path);
    for vane in vanes {
        log.remove_column(vane).expect("the flight has the vane");
    }
    identify_model(&[log], &[Axis::Longitudinal, Axis::Lateral], cfg)
        .unwrap_or_else(|e| panic!("identifying {} without {vanes:?}: {e}", path.display()))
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
    MODEL.get_or_init(|| identify(&jsbsim_flight("c172p_v45_all")))
}

/// The model identified from the JSBSim Cessna's 60 m/s identification flight.
fn jsbsim_c172_v60_model() -> &'static LinearModel {
    static MODEL: OnceLock<LinearModel> = OnceLock::new();
    MODEL.get_or_init(|| identify(&jsbsim_flight("c172p_v60_all")))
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

/// The RMS errors of V, alpha and beta, for the tests' reports.
fn rms_figures(s: &ErrorStats) -> String {
    format!(
        "RMS V {:.3} m/s, alpha {:.3} deg, beta {:.3} deg",
        s.airspeed.rms(),
        s.alpha.rms().to_degrees(),
        s.beta.rms().to_degrees()
    )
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

/// Issue 18: models identified without a sideslip vane, and without both vanes, drive the
/// estimator to issue 4's limits near trim on the calm holdout and in sustained turns,
/// inside its bounds. The models are identified without input delays: with the aileron's
/// estimated (9.5 +- 2.5 ms) the holdout with the model of neither vane has alpha inside its
/// 3 sigma 98.9% of the time, against 99.2% without; the excursions come in the same four
/// maneuvers either way (at 14, 68, 112-123 and 139 s), so that case sits at the line.
#[test]
fn models_identified_without_vanes_meet_the_near_trim_limits() {
    use aerofit_flightlog::columns::{ALPHA, BETA};
    let no_delays = IdentifyConfig {
        input_delay: aerofit_sysid::delay::DelayChoice::Off,
        ..IdentifyConfig::default()
    };
    for vanes in [&[BETA][..], &[BETA, ALPHA][..]] {
        let model = identify_without_with(
            &bundled_flights_dir().join("us120_v19_id.parquet"),
            vanes,
            &no_delays,
        );
        for name in ["us120_v19_holdout.parquet", "us120_v19_turns.parquet"] {
            let (_, s) = estimate(&bundled(name), &model, &EstimatorConfig::default());
            let label = format!("{name} (model without {vanes:?})");
            eprintln!("{label}: {}", rms_figures(&s));
            assert_near_trim_accuracy(&label, &s);
            assert_inside_3sigma(&label, &s, 0.99);
        }
    }
}

/// Issue 19, item 3: a log of GPS position alone (no `gps_v*` columns). Filter 1 updates on
/// the positions, aligns its heading on their change over 2 s, and says how many fixes it
/// took so; the air data stay inside their 3-sigma bounds. They are less accurate than with
/// the GPS velocity, the more so in straight flight, where the heading is seen only through
/// the positions' slow change: on the still-air holdout alpha 0.47 deg and beta 1.03 deg
/// against 0.29 and 0.70, in the 45 deg turns 0.32 and 0.46 against 0.25 and 0.25.
#[test]
fn gps_position_alone_keeps_the_air_data_inside_their_bounds() {
    for name in ["us120_v19_holdout.parquet", "us120_v19_turns.parquet"] {
        let mut log = bundled(name);
        let (_, with) = estimate(&log, us120_model(), &EstimatorConfig::default());
        eprintln!("{name} (GPS velocity): {}", rms_figures(&with));
        for c in aerofit_airdata::GPS_VELOCITY {
            log.remove_column(c).expect("the flight has GPS velocity");
        }
        let (summary, s) = estimate(&log, us120_model(), &EstimatorConfig::default());
        let label = format!("{name} (GPS position alone)");
        eprintln!(
            "{label}: {}, wind N {:.3} E {:.3} m/s",
            rms_figures(&s),
            s.wind[0].rms(),
            s.wind[1].rms()
        );
        eprintln!(
            "{label}: inside 3 sigma {:.4} / {:.4} / {:.4}",
            s.airspeed.fraction_inside_3sigma(),
            s.alpha.fraction_inside_3sigma(),
            s.beta.fraction_inside_3sigma()
        );
        assert!(summary.gps_fixes > 100, "{summary:?}");
        assert_eq!(summary.gps_position_only_fixes, summary.gps_fixes);
        assert_inside_3sigma(&label, &s, 0.99);
    }
}

/// `log` at every `n`-th row, the columns of `averaged` as the mean over the rows each kept
/// row stands for (the `n` rows centred on it, fewer at the ends) and the others as point
/// samples: a record from a data system that filters its IMU and surface readings before it
/// samples them at the lower rate, or (with `averaged` empty) one that only samples.
fn every_nth_row(log: &FlightLog, n: usize, averaged: &[&str]) -> FlightLog {
    let kept: Vec<usize> = (0..log.len()).step_by(n).collect();
    let mut cut = FlightLog::new(kept.iter().map(|&i| log.time_s()[i]).collect())
        .expect("a subset of increasing times");
    for name in log.column_names() {
        if name == col::TIME_S {
            continue;
        }
        let values = log.column(name).expect("a listed column");
        let row = |i: usize| {
            if !averaged.contains(&name) {
                return values[i];
            }
            let window = &values[i.saturating_sub(n / 2)..(i + n / 2 + 1).min(values.len())];
            window.iter().sum::<f64>() / window.len() as f64
        };
        cut.push_column(name, kept.iter().map(|&i| row(i)).collect())
            .expect("a column of the cut");
    }
    if let Some(meta) = log.meta() {
        cut.set_meta(meta.clone());
    }
    cut
}

/// Issue 19: 10 Hz rows. The bundled calm holdout cut from 50 Hz to 10 Hz, as a data system
/// that averages its IMU and surface readings over each 0.1 s writes it, meets the calm-air
/// limits inside its bounds, with the model from the 50 Hz identification flight. Taking
/// every fifth reading alone keeps the bounds honest too; its alpha is the least precise
/// (five times fewer readings, each as noisy), and it is held to the same limits.
#[test]
fn ten_hertz_rows_meet_the_calm_air_limits_inside_their_bounds() {
    let log = bundled("us120_v19_holdout.parquet");
    let mut averaged: Vec<&str> = col::IMU.to_vec();
    averaged.extend([col::ELEVATOR, col::AILERON, col::RUDDER, col::THROTTLE]);
    for (label, cut) in [
        ("10 Hz, interval means", every_nth_row(&log, 5, &averaged)),
        ("10 Hz, point samples", every_nth_row(&log, 5, &[])),
    ] {
        assert!((cut.median_dt_s() - 0.1).abs() < 1e-9, "{label}");
        let (summary, s) = estimate(&cut, us120_model(), &EstimatorConfig::default());
        eprintln!(
            "{label}: {}, inside 3 sigma {:.4} / {:.4} / {:.4}, {} rejected updates",
            rms_figures(&s),
            s.airspeed.fraction_inside_3sigma(),
            s.alpha.fraction_inside_3sigma(),
            s.beta.fraction_inside_3sigma(),
            summary.rejected_updates
        );
        assert_near_trim_accuracy(label, &s);
        assert_inside_3sigma(label, &s, 0.99);
    }
}

/// Counts of the rows the consistency test judged.
#[derive(Debug, Default)]
struct Consistency {
    checked: u64,
    flagged: u64,
    /// Rows with some error (V, alpha or beta) outside its 3 sigma ...
    outside: u64,
    /// ... of them those flagged inconsistent ...
    outside_flagged: u64,
    /// ... or beyond the model's envelope ...
    outside_either: u64,
    /// ... and those inside the envelope, with the ones of them flagged inconsistent.
    outside_in_envelope: u64,
    outside_in_envelope_flagged: u64,
}

fn consistency_against_truth(
    log: &FlightLog,
    schedule: &ModelSchedule,
    cfg: &EstimatorConfig,
) -> Consistency {
    let reference = Reference::from_log(log).expect("the flight has truth columns");
    let mut c = Consistency::default();
    run_estimator(log, schedule, cfg, |row| {
        let Some(consistent) = row.consistent else {
            return Ok(());
        };
        let r = reference.at_file_row(row.row);
        let a = &row.air;
        let out = (a.airspeed_mps - r.airspeed_mps).abs() > 3.0 * a.airspeed_sigma_mps
            || (a.alpha_rad - r.alpha_rad).abs() > 3.0 * a.alpha_sigma_rad
            || (a.beta_rad - r.beta_rad).abs() > 3.0 * a.beta_sigma_rad;
        c.checked += 1;
        c.flagged += u64::from(!consistent);
        if out {
            c.outside += 1;
            c.outside_flagged += u64::from(!consistent);
            c.outside_either += u64::from(!consistent || row.out_of_envelope);
            if !row.out_of_envelope {
                c.outside_in_envelope += 1;
                c.outside_in_envelope_flagged += u64::from(!consistent);
            }
        }
        Ok(())
    })
    .expect("the estimator runs");
    c
}

/// Issue 19, item 2: the `consistent` flag. Where the bounds hold (the calm flights and the
/// turbulent one, with the air found from the data) it flags at most 1% of the rows. On the
/// turbulent flight with the air fixed as calm, whose errors leave their 3 sigma on most
/// rows, the flags a user acts on mark most of those rows. There the gusts the calm filter
/// takes for wind put its airspeed 2 m/s low, below the model's envelope on half the rows:
/// the `out_of_envelope` flag marks those, and the model's error beyond the envelope
/// (`model_extrapolation_error_scale`) widens the filter's own covariance there, so that
/// its innovations pass the chi-square test. Measured: of the rows outside 3 sigma, 46% are
/// flagged inconsistent (92% without that model error), 78% of those inside the envelope,
/// and 91% inconsistent or beyond the envelope. The report shades both.
#[test]
fn the_consistency_flag_marks_the_rows_whose_bounds_fail() {
    let default = EstimatorConfig::default();
    for name in [
        "us120_v19_holdout.parquet",
        "us120_v19_turns.parquet",
        "us120_v19_mixed_wind5_turb.parquet",
    ] {
        let c = consistency_against_truth(&bundled(name), &schedule(us120_model()), &default);
        eprintln!("{name}: {} of {} rows flagged", c.flagged, c.checked);
        assert!(c.checked > 5000, "{name}: {} rows judged", c.checked);
        assert!(
            c.flagged as f64 <= 0.01 * c.checked as f64,
            "{name}: {} of {} rows flagged where the bounds hold",
            c.flagged,
            c.checked
        );
    }
    let name = "us120_v19_mixed_wind5_turb.parquet";
    let calm = EstimatorConfig {
        air_mass: AirMass::Fixed(AirDataTuning::for_turbulence(Turbulence::None)),
        ..EstimatorConfig::default()
    };
    let c = consistency_against_truth(&bundled(name), &schedule(us120_model()), &calm);
    eprintln!("{name} (calm tuning): {c:?}");
    assert!(
        c.outside as f64 > 0.5 * c.checked as f64,
        "the bounds fail here"
    );
    assert!(
        c.outside_either as f64 > 0.5 * c.outside as f64,
        "{} of the {} rows outside 3 sigma flagged",
        c.outside_either,
        c.outside
    );
    // Inside the envelope the chi-square test alone marks them.
    assert!(
        c.outside_in_envelope_flagged as f64 > 0.5 * c.outside_in_envelope as f64,
        "{} of the {} rows outside 3 sigma inside the envelope flagged inconsistent",
        c.outside_in_envelope_flagged,
        c.outside_in_envelope
    );
}

/// The moderate-turbulence flight of `flights/jsbsim/moderate_turbulence.py`: the JSBSim
/// c172p at 50 m/s and 1500 m in a 5 m/s wind and JSBSim's moderate Dryden turbulence (3.2
/// m/s gusts with 533 m scale lengths, and the rotational gusts of their gradients).
fn moderate_turbulence_flight() -> FlightLog {
    read(&jsbsim_flight("c172p_v50_mixed_moderate_turb"))
}

/// The set of the JSBSim c172p's 45 and 60 m/s models.
fn jsbsim_c172_set() -> ModelSchedule {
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
    ModelSchedule::from_set(&set, "c172p set").expect("the set has both axes")
}

/// RMS figures and the shares inside 3 sigma, for the test output.
fn moderate_figures(summary: &RunSummary, s: &ErrorStats) -> String {
    format!(
        "{}, inside {:.1} / {:.1} / {:.1}%, {} of {} updates rejected, {} of {} rows inconsistent",
        rms_figures(s),
        100.0 * s.airspeed.fraction_inside_3sigma(),
        100.0 * s.alpha.fraction_inside_3sigma(),
        100.0 * s.beta.fraction_inside_3sigma(),
        summary.rejected_updates,
        summary.updates,
        summary.inconsistent_rows,
        summary.consistency_checked_rows
    )
}

/// Issue 19 item 1 in moderate turbulence, on that flight with the 45 m/s model alone and
/// with the 45/60 m/s set, told nothing of the air: at least 95% inside 3 sigma, alpha and
/// beta within the moderate-turbulence limits (1.5 and 2.0 deg), and, with the 45 m/s model,
/// the innovations consistent with the filter's covariance on at least 90% of the rows.
/// Measured: the 45 m/s model V 2.42 m/s, alpha 0.83 deg, beta 1.74 deg, 99.3 / 97.2 /
/// 99.8% inside, 5 of 749 updates rejected, 3% of the rows inconsistent; the set 2.11 /
/// 0.76 / 1.24, 98.0 / 95.7 / 99.7%, 2 rejected, 10%. The roughest mode's rotational
/// disturbance makes the
/// innovations consistent: the gusts' gradients turn the aircraft (on this flight the
/// model's roll-moment residual against the truth states is 0.49 rad/s^2 RMS, against 0.12
/// in the calm twin), which the model, driven by the inertial rates, does not see. Held at
/// none (`rate_disturbance_max_over_unit` 1), the roll innovations are taken for gusts and
/// the set's schedule follows the airspeed they put too high: its innovations are
/// inconsistent on 97% of the rows, 126 updates rejected, V 4.31 m/s with 86.6% inside.
/// RMS V stays above the 1.5 m/s line (see the crate README).
#[test]
fn in_moderate_turbulence_the_roughest_mode_takes_the_air_the_innovations_show() {
    let log = moderate_turbulence_flight();
    for (name, schedule) in [
        ("the 45 m/s model", schedule(jsbsim_c172_model())),
        ("the 45/60 m/s set", jsbsim_c172_set()),
    ] {
        let (summary, s) = estimate_with(&log, &schedule, &EstimatorConfig::default());
        let a = summary.air_mass.expect("the air is estimated");
        eprintln!(
            "c172p in moderate turbulence, {name}: {}, intensity mean {:.2} (vertical {:.2}), roll psd mean {:.3} rad^2/s^3",
            moderate_figures(&summary, &s),
            a.roughest_intensity.mean(summary.rows),
            a.roughest_vertical_intensity.mean(summary.rows),
            a.rate_disturbance_psd[0].mean(summary.rows),
        );
        assert_inside_3sigma(name, &s, 0.95);
        if name == "the 45 m/s model" {
            assert_consistent_on_most_rows(name, &summary);
        }
        let (alpha_deg, beta_deg) = (s.alpha.rms().to_degrees(), s.beta.rms().to_degrees());
        assert!(
            alpha_deg <= 1.5 && beta_deg <= 2.0,
            "{name}: alpha {alpha_deg}, beta {beta_deg}"
        );
        assert!(
            a.rate_disturbance_psd[0].mean(summary.rows) > 0.0,
            "{name}: the roll disturbance is taken up"
        );
    }
    let held = EstimatorConfig {
        air_mass: AirMass::Estimated(AirMassConfig {
            rate_disturbance_max_over_unit: 1.0,
            ..AirMassConfig::default()
        }),
        ..EstimatorConfig::default()
    };
    let (summary_held, s_held) = estimate_with(&log, &jsbsim_c172_set(), &held);
    eprintln!(
        "the set, the rotational disturbance held at none: {}",
        moderate_figures(&summary_held, &s_held)
    );
    assert!(
        summary_held.inconsistent_rows as f64 > 0.5 * summary_held.consistency_checked_rows as f64,
        "{} of {} rows inconsistent without the rotational disturbance",
        summary_held.inconsistent_rows,
        summary_held.consistency_checked_rows
    );
}

/// The innovations consistent with the covariance on at least 90% of the rows.
fn assert_consistent_on_most_rows(name: &str, summary: &RunSummary) {
    assert!(
        summary.inconsistent_rows as f64 <= 0.1 * summary.consistency_checked_rows as f64,
        "{name}: {} of {} rows inconsistent",
        summary.inconsistent_rows,
        summary.consistency_checked_rows
    );
}

/// The same air on an aircraft no setting was measured on: JSBSim's Piper J-3 Cub (439 kg,
/// 10.7 m span) at 28 m/s, half the Cessna's weight and speed, with the model `identify`
/// makes from its calm identification flight (`flights/jsbsim/identification.py 28 --aircraft
/// J3Cub`). The bounds hold, at least 95% inside, and the innovations are consistent on at
/// least 90% of the rows (measured: 98.1 / 97.7 / 99.3% inside, 6% of the rows
/// inconsistent). They hold because the gust's intensity is never taken below the vertical
/// wind's (MIL-F-8785C's isotropy): from its own north and east innovations alone it reads
/// 1.04 of the preset where this air's 3.2 m/s gusts are 1.6 times it (the vertical wind
/// reads 1.56), and V falls to 89.7% inside. The errors do not meet the moderate limits:
/// V 2.71 m/s, alpha 1.33 deg, beta 3.72 deg, where the air moves the truth itself by 2.7
/// m/s, 1.5 deg and 5.6 deg RMS (the crate README).
#[test]
fn in_moderate_turbulence_on_a_j3_cub_the_bounds_hold() {
    let model = identify(&jsbsim_flight("j3cub_v28_all"));
    let log = read(&jsbsim_flight("j3cub_v28_mixed_moderate_turb"));
    let (summary, s) = estimate(&log, &model, &EstimatorConfig::default());
    let a = summary.air_mass.expect("the air is estimated");
    let (gust, vertical) = (
        a.roughest_intensity.mean(summary.rows),
        a.roughest_vertical_intensity.mean(summary.rows),
    );
    eprintln!(
        "J3Cub in moderate turbulence: {}, intensity {gust:.2} (vertical {vertical:.2})",
        moderate_figures(&summary, &s)
    );
    assert_inside_3sigma("J3Cub", &s, 0.95);
    assert_consistent_on_most_rows("J3Cub", &summary);
    assert!(gust >= vertical, "gust {gust}, vertical wind {vertical}");
}

/// In calm air the roughest mode's rotational disturbance stays near none (the attitude
/// innovations about every axis average their variance or less, and it grows only above
/// that; measured: at most 3e-5 rad^2/s^3, where the moderate-turbulence flight averages
/// 0.02-0.05), and the estimate is the one without it to 1 mm/s.
#[test]
fn in_calm_air_the_rotational_disturbance_stays_at_none() {
    let log = bundled("us120_v19_holdout.parquet");
    let held = EstimatorConfig {
        air_mass: AirMass::Estimated(AirMassConfig {
            rate_disturbance_max_over_unit: 1.0,
            ..AirMassConfig::default()
        }),
        ..EstimatorConfig::default()
    };
    let (summary, s) = estimate(&log, us120_model(), &EstimatorConfig::default());
    let (_, s_held) = estimate(&log, us120_model(), &held);
    let a = summary.air_mass.expect("the air is estimated");
    let max = a.rate_disturbance_psd.map(|t| t.max);
    eprintln!("calm holdout: rate disturbance max {max:?} rad^2/s^3");
    assert!(max.iter().all(|q| *q < 1e-3));
    assert!((s.airspeed.rms() - s_held.airspeed.rms()).abs() < 1e-3);
}

/// Issue 4's light-turbulence case, with the air found from the data (told nothing): V
/// (0.43 m/s), alpha (0.39 deg), beta (0.62 deg), the wind and the 3-sigma bounds (99.9%
/// and more), as the light preset gives them. The model is fitted in the thesis's form (the
/// states alone, linear kinematics): with the default identification's model this flight
/// reads V 0.51 m/s, just over the line, with the light preset as with the air estimated,
/// where the JSBSim Ultra Sticks in turbulence improve with it (see the crate README). What
/// the light preset took (`AirDataTuning::for_turbulence`, measured on six other turbulent
/// flights):
///
/// - This flight's elevator reading is off from the identification flight's by 0.2 deg (the
///   simulator draws the surface sensors' 0.1 deg bias anew for every flight), a pitch
///   moment of 0.12 rad/s^2 the model does not have. With reverting aero biases alone it
///   became an angle-of-attack offset, which the lift balance (`Z_w / Z_u` = 6.7 m/s of `u`
///   per m/s of `w`) turned into V low by 0.47 m/s on average: RMS V 0.59 m/s, alpha 0.52
///   deg, north wind 0.55 m/s. The pitch moment's constant mean (thesis (3.46), one held
///   state beside the reverting one, prior 0.1 rad/s^2 from the sensor's bias) takes it
///   up: the estimated pitch bias averages -0.11 rad/s^2 here, where the model's pitch
///   residual against the truth states has a mean of -0.13, and V is low by 0.25 m/s on
///   average.
/// - Before the aero biases reverted, the vertical gust made most of the error, through the
///   same trade; the six tuning flights then read RMS V 0.67 m/s, alpha 0.67 deg, and now
///   0.45 m/s and 0.44 deg.
/// - An optimal linear filter on an idealised version of this problem
///   (`tuning/turbulence_bound.py`: the exact linear model, the simulator's Dryden gusts,
///   the model's error as a stationary process with the spectrum measured against the calm
///   twin of this flight, white sensors, no sensor offsets) would reach 0.36 m/s, and 0.39
///   m/s with the elevator reading's offset as a state (`--surface-offset`).
#[test]
fn light_turbulence_with_wind_meets_the_near_trim_limits() {
    let model = identify_with(
        &bundled_flights_dir().join("us120_v19_id.parquet"),
        &IdentifyConfig::thesis_form(),
    );
    let (_, s) = estimate(
        &bundled("us120_v19_mixed_wind5_turb.parquet"),
        &model,
        &EstimatorConfig::default(),
    );
    assert_near_trim_accuracy("mixed, 5 m/s wind, light turbulence", &s);
    assert_inside_3sigma("mixed, 5 m/s wind, light turbulence", &s, 0.99);
    assert_wind_converged("mixed, 5 m/s wind, light turbulence", &s);
}

/// The zoom climb flight of our simulator (`ManeuverKind::ZoomClimb`): the Ultra Stick at
/// 19 m/s pulled up to 30 and then 50 deg of pitch, down to 8 m/s and 17 deg of alpha, and
/// recovered in a dive; flown with the single 19 m/s model, whose envelope is 17-21 m/s.
/// Issue 19 item 4 asks that a manoeuvre that leaves the linear model be flagged, its
/// bounds widened and the estimate recovered afterwards.
fn zoom_climb_flight() -> FlightLog {
    aerofit_flightsim::simulate(&aerofit_flightsim::Scenario {
        maneuver: aerofit_flightsim::ManeuverKind::ZoomClimb,
        duration_s: 100.0,
        ..aerofit_flightsim::Scenario::default()
    })
    .expect("the zoom climbs fly")
    .log
}

/// The estimator on the zoom climbs: statistics over the flight and from 10 s after the
/// last zoom (its last row below 90% of the trim airspeed), and the share of the rows below
/// the model's envelope that the estimator flags.
fn zoom_climb_run(
    log: &FlightLog,
    cfg: &EstimatorConfig,
) -> (RunSummary, ErrorStats, ErrorStats, f64) {
    let model = us120_model();
    let [low_mps, _] = model
        .envelope_airspeed_mps()
        .expect("an identified envelope");
    let truth_v = log.column(col::TRUTH_AIRSPEED).expect("truth airspeed");
    let time = log.time_s();
    let last_zoom_s = truth_v
        .iter()
        .zip(time)
        .filter(|(v, _)| **v < 0.9 * 19.0)
        .map(|(_, t)| *t)
        .fold(f64::NAN, f64::max);
    assert!(
        last_zoom_s > 40.0,
        "the second zoom ends at {last_zoom_s} s"
    );
    let reference = Reference::from_log(log).expect("truth columns");
    let mut whole = ErrorStats::new(DEFAULT_SETTLE_S);
    let mut after = ErrorStats::new(0.0);
    let (mut below, mut flagged) = (0usize, 0usize);
    let summary = run_estimator(log, &schedule(model), cfg, |row| {
        whole.add(row, &reference);
        if row.time_s > last_zoom_s + 10.0 {
            after.add(row, &reference);
        }
        if truth_v[row.row] < low_mps {
            below += 1;
            flagged += usize::from(row.out_of_envelope);
        }
        Ok(())
    })
    .expect("the estimator runs");
    (summary, whole, after, flagged as f64 / below.max(1) as f64)
}

/// With the defaults the zoom climbs are flagged where the airspeed has left the model's
/// envelope, the bounds hold through them (V, alpha and beta inside 3 sigma 99% of the time,
/// no update rejected) and 10 s after the second zoom the errors are back within issue 4's
/// near-trim limits. The mechanism is the model's error beyond its envelope, the change of
/// the dynamic pressure times its entries (`model_extrapolation_error_scale`). Without it
/// the filter's covariance does not cover the model's failure in the second zoom: updates
/// fail the gate, and the aero-bias states take the failure for a lasting bias, the wind
/// with them (measured: RMS V 2.69 m/s, beta 8.0 deg, 13 updates rejected). How far the
/// estimate then goes wrong depends on where the filter happens to start: with the
/// alignment 0.4 s later (tried while changing it) 0.49 m/s and beta 3.7 deg; 12 rejected
/// updates all the same, which is what this test asks of it.
#[test]
fn zoom_climbs_out_of_the_envelope_are_flagged_bounded_and_recovered_from() {
    let log = zoom_climb_flight();
    let (summary, whole, after, flagged) = zoom_climb_run(&log, &EstimatorConfig::default());
    println!(
        "zoom climbs: {}; after: {}; {:.0}% of the rows below the envelope flagged",
        rms_figures(&whole),
        rms_figures(&after),
        100.0 * flagged
    );
    assert!(flagged >= 0.8, "{:.0}% flagged", 100.0 * flagged);
    assert_inside_3sigma("zoom climbs", &whole, 0.99);
    assert_eq!(summary.rejected_updates, 0, "rejected updates");
    assert!(
        after.airspeed.count() > 500,
        "{} rows after",
        after.airspeed.count()
    );
    assert_near_trim_accuracy("after the zoom climbs", &after);
    let (summary_without, whole_without, ..) = zoom_climb_run(&log, &without_extrapolation_error());
    println!(
        "without the model error beyond the envelope: {}, {} updates rejected",
        rms_figures(&whole_without),
        summary_without.rejected_updates
    );
    assert!(
        summary_without.rejected_updates > 0,
        "no update rejected without it"
    );
}

/// The estimator's defaults with the model's error beyond its envelope left out.
fn without_extrapolation_error() -> EstimatorConfig {
    let mut without = AirMassConfig::default();
    for t in &mut without.tunings {
        t.model_extrapolation_error_scale = 0.0;
    }
    EstimatorConfig {
        air_mass: AirMass::Estimated(without),
        ..EstimatorConfig::default()
    }
}

/// The JSBSim Cessna's zoom climbs (`flights/jsbsim/c172p_v50_zoom`, flown in JSBSim by the
/// project's script there): from 50 m/s down to 24 m/s at 39 deg of pitch, twice, estimated
/// with the model identified at 45 m/s alone (envelope about 43-47 m/s). The model's error
/// beyond its envelope, checked in a simulator it was not written against: with it, issue
/// 4's near-trim limits hold over the whole flight, every error stays inside its 3 sigma and
/// no update is rejected (measured: V 0.14 m/s, alpha 0.28 deg, beta 0.78 deg); without it
/// updates fail the gate in the zooms (8 rejected; V 0.81 m/s and alpha 0.84 deg, and with
/// the alignment 0.4 s later, tried while changing it, 3 rejected and V 0.18 m/s).
#[test]
fn jsbsim_cessna_zoom_climbs_beyond_the_envelope_meet_the_limits() {
    let log = read(&jsbsim_flight("c172p_v50_zoom"));
    let (summary, s) = estimate(&log, jsbsim_c172_model(), &EstimatorConfig::default());
    println!(
        "JSBSim Cessna zoom climbs, 45 m/s model: {}",
        rms_figures(&s)
    );
    assert_near_trim_accuracy("JSBSim Cessna zoom climbs", &s);
    assert_inside_3sigma("JSBSim Cessna zoom climbs", &s, 0.99);
    assert_eq!(summary.rejected_updates, 0, "rejected updates");
    let (summary_without, s_without) =
        estimate(&log, jsbsim_c172_model(), &without_extrapolation_error());
    println!(
        "without the model error beyond the envelope: {}, {} updates rejected",
        rms_figures(&s_without),
        summary_without.rejected_updates
    );
    assert!(
        summary_without.rejected_updates > 0,
        "no update rejected without it"
    );
}

/// Issue 19 item 4: a record may start in a turn. The bundled 45 deg turns flight, cut 2 s
/// after the bank first passes 40 deg: the accelerometer there points 45 deg away from
/// gravity, and levelling on it alone (the alignment before) read the bank as zero and left
/// the sideslip 6.7 deg RMS off, 67% inside 3 sigma, with 12 updates rejected. Levelled
/// against the acceleration the GPS velocities show (`Leveling`), the estimate meets issue
/// 4's near-trim limits and stays inside its bounds from the start.
#[test]
fn a_record_that_starts_in_a_45_deg_turn_is_levelled_on_the_turn() {
    let full = bundled("us120_v19_turns.parquet");
    let phi = full.column(col::TRUTH_PHI).expect("truth bank");
    let banked_s = phi
        .iter()
        .zip(full.time_s())
        .find(|(p, _)| p.abs() > 40f64.to_radians())
        .map(|(_, t)| *t)
        .expect("the flight banks to 45 deg");
    let end_s = *full.time_s().last().expect("rows");
    let log = full
        .slice_time(banked_s + 2.0, end_s)
        .expect("a record from inside the turn");
    let bank_at_start = log.column(col::TRUTH_PHI).expect("truth bank")[0];
    assert!(bank_at_start.abs() > 40f64.to_radians(), "{bank_at_start}");
    let (_, s) = estimate(&log, us120_model(), &EstimatorConfig::default());
    println!("starting in the turn: {}", rms_figures(&s));
    assert_near_trim_accuracy("starting in a 45 deg turn", &s);
    assert_inside_3sigma("starting in a 45 deg turn", &s, 0.99);
}

/// The JSBSim Ultra Stick 25e at 19 m/s in light Dryden turbulence with a 3 m/s wind, 30 deg
/// turns and airspeeds from 16 to 26 m/s, with the model identified from its 17 m/s flight:
/// an airframe (servo lag, delay and hysteresis) and a simulator no tuning saw, the air found
/// from the data. The filter must know how wrong it is: V, alpha and beta inside its own 3
/// sigma 99% of the time. With the default identification's model issue 19's
/// light-turbulence limits hold (V 0.44 m/s, alpha 0.41 deg, beta 0.51 deg), though 9 updates
/// are rejected, in two bursts of 4 and 5 during maneuvers (NIS 40-50 against the gate's
/// 27.9); with the thesis-form model (V 0.63 m/s) no more than a handful are.
#[test]
fn jsbsim_ultrastick25e_in_light_turbulence_stays_inside_its_bounds() {
    let flight = read(&jsbsim_flight("us25e_v19_mixed_wind3N_turb"));
    let path = jsbsim_flight("us25e_v17_all");
    for (form, cfg) in [
        ("default", IdentifyConfig::default()),
        ("thesis form", IdentifyConfig::thesis_form()),
    ] {
        let model = identify_with(&path, &cfg);
        let (summary, s) = estimate(&flight, &model, &EstimatorConfig::default());
        let label = format!("us25e in light turbulence ({form} model)");
        eprintln!(
            "{label}: {}, {} updates rejected",
            rms_figures(&s),
            summary.rejected_updates
        );
        assert_inside_3sigma(&label, &s, 0.99);
        if form == "default" {
            assert_near_trim_accuracy(&label, &s);
        } else {
            assert!(summary.rejected_updates <= 5, "{label}: {summary:?}");
        }
    }
}

/// Issue 19 item 4, large maneuvers: the same JSBSim Ultra Stick 25e flight with the set
/// of its 17 and 22 m/s models. Its dives reach 26 m/s and the pull-ups after them cut the
/// throttle to 3400 rpm, where the 22 m/s model was identified within 814 rpm of its 7080:
/// extrapolated that far, its rpm column overstates the lost thrust by half (3 m/s^2). The
/// model's terms beyond the identification maneuvers' excursions are taken as uncertain by
/// their own size, and the run meets issue 19's light-turbulence limits with every error
/// inside its 3 sigma at least 97% of the time (measured: V 0.36 m/s, 99.9%; alpha 0.40 deg,
/// 98.0%; beta 0.57 deg, 99.9%). With the models' excursions removed (as a model file
/// without them reads), the turbulent modes, which have no accelerometer update, put the
/// missing drag into the wind, 2-4 m/s of airspeed error in every pull-up, and V misses the
/// 0.5 m/s line (measured: 0.61 m/s, 97.5% inside, the moderate mode's intensities widening
/// the bounds there; before they were two, 0.67 m/s with 96.4%).
#[test]
fn throttle_cuts_beyond_the_identified_range_widen_the_bounds() {
    let flight = read(&jsbsim_flight("us25e_v19_mixed_wind3N_turb"));
    let models = [
        ("us25e_v17", identify(&jsbsim_flight("us25e_v17_all"))),
        ("us25e_v22", identify(&jsbsim_flight("us25e_v22_all"))),
    ];
    let set_of = |models: &[(&str, LinearModel)]| {
        let set = ModelSet::new(
            models
                .iter()
                .map(|(name, m)| ((*name).to_owned(), m.clone()))
                .collect(),
            "airspeed_mps",
            "linear",
            true,
        )
        .expect("a consistent set");
        ModelSchedule::from_set(&set, "us25e set").expect("the set has both axes")
    };
    let (summary, s) = estimate_with(&flight, &set_of(&models), &EstimatorConfig::default());
    eprintln!(
        "us25e set: {}, {} of {} rows extrapolated",
        rms_figures(&s),
        summary.extrapolated_rows,
        summary.rows
    );
    assert_near_trim_accuracy("us25e set in light turbulence", &s);
    assert_inside_3sigma("us25e set in light turbulence", &s, 0.97);
    assert!(summary.extrapolated_rows > 0);
    let without: Vec<(&str, LinearModel)> = models
        .iter()
        .map(|(name, m)| {
            let mut m = m.clone();
            for axis in m
                .fit
                .iter_mut()
                .flat_map(|f| f.as_object_mut())
                .flat_map(|f| f.values_mut())
            {
                if let Some(axis) = axis.as_object_mut() {
                    axis.remove("excursions");
                    axis.remove("input_excursions");
                }
            }
            (*name, m)
        })
        .collect();
    let (summary_without, s_without) =
        estimate_with(&flight, &set_of(&without), &EstimatorConfig::default());
    let inside = s_without.airspeed.fraction_inside_3sigma();
    eprintln!(
        "without the excursions: {}, V inside 3 sigma {:.1}%",
        rms_figures(&s_without),
        100.0 * inside
    );
    assert_eq!(summary_without.extrapolated_rows, 0);
    let v_without = s_without.airspeed.rms();
    assert!(
        v_without > 0.5,
        "RMS V {v_without} m/s without the excursions"
    );
}

/// Issue 19, item 1 (in part): the air found from the data (`AirMass::Estimated`, the
/// default), told nothing of the turbulence. On the JSBSim Ultra Stick 120 at 18 m/s in light Dryden
/// turbulence with a 3 m/s wind (a simulator no tuning saw; the model from its calm 18 m/s
/// flight), issue 19's light-turbulence limits hold and the light mode is the most likely in
/// most rows; on the calm turns flight the calm mode is, and the near-trim limits hold.
/// (The calm preset on the turbulent flight: RMS alpha 2.6 deg, 64% inside 3 sigma.)
#[test]
fn the_air_found_from_the_data_meets_the_limits_in_calm_and_light_turbulence() {
    let cfg = EstimatorConfig {
        air_mass: AirMass::Estimated(AirMassConfig::default()),
        ..EstimatorConfig::default()
    };
    let most_likely_share = |summary: &RunSummary, mode: usize| {
        let air = summary.air_mass.expect("the air is estimated");
        air.most_likely_rows[mode] as f64 / summary.rows as f64
    };
    let model = identify(&jsbsim_flight("us120_v18_all"));
    let (summary, s) = estimate(
        &read(&jsbsim_flight("us120_v18_mixed_wind3S_turb")),
        &model,
        &cfg,
    );
    let label = "us120 in light turbulence, air estimated";
    eprintln!(
        "{label}: {}; light most likely in {:.1}% of rows",
        rms_figures(&s),
        100.0 * most_likely_share(&summary, 1)
    );
    assert_near_trim_accuracy(label, &s);
    assert_inside_3sigma(label, &s, 0.97);
    assert!(most_likely_share(&summary, 1) > 0.5, "{summary:?}");
    let (summary, s) = estimate(&bundled("us120_v19_turns.parquet"), us120_model(), &cfg);
    assert_near_trim_accuracy("turns, air estimated", &s);
    assert_inside_3sigma("turns, air estimated", &s, 0.99);
    assert!(most_likely_share(&summary, 0) > 0.95, "{summary:?}");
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
    check_jsbsim_cessna(jsbsim_c172_model(), jsbsim_c172_v60_model(), "with vanes");
}

/// The same with both models identified without their vanes (issue 18).
#[test]
fn jsbsim_cessna_meets_its_limits_with_models_identified_without_vanes() {
    use aerofit_flightlog::columns::{ALPHA, BETA};
    check_jsbsim_cessna(
        &identify_without(&jsbsim_flight("c172p_v45_all"), &[BETA, ALPHA]),
        &identify_without(&jsbsim_flight("c172p_v60_all"), &[BETA, ALPHA]),
        "without vanes",
    );
}

fn check_jsbsim_cessna(v45: &LinearModel, v60: &LinearModel, label: &str) {
    let set = ModelSet::new(
        vec![
            ("c172p_v45".to_owned(), v45.clone()),
            ("c172p_v60".to_owned(), v60.clone()),
        ],
        "airspeed_mps",
        "linear",
        true,
    )
    .expect("a consistent set");
    let set = ModelSchedule::from_set(&set, "c172p set").expect("the set has both axes");
    for (name, schedule) in [
        ("c172p_v45_all", schedule(v45)),
        ("c172p_v60_all", schedule(v60)),
        ("c172p_v50_holdout", set.clone()),
        ("c172p_v50_mixed_wind5N", set.clone()),
    ] {
        let (_, s) = estimate_with(
            &read(&jsbsim_flight(name)),
            &schedule,
            &EstimatorConfig::default(),
        );
        let (v, a, b) = (
            s.airspeed.rms(),
            s.alpha.rms().to_degrees(),
            s.beta.rms().to_degrees(),
        );
        eprintln!("{name} ({label}): V {v:.2} m/s, alpha {a:.2} deg, beta {b:.2} deg");
        assert!(
            v <= 1.0 && a <= 0.7 && b <= 1.5,
            "{name} ({label}): V {v:.2} m/s, alpha {a:.2} deg, beta {b:.2} deg"
        );
        assert_inside_3sigma(name, &s, 0.99);
    }
}

/// The 1-sigma of V, alpha and beta after each update, by row.
fn sigma_after_updates(
    log: &FlightLog,
    schedule: &ModelSchedule,
    cfg: &EstimatorConfig,
) -> (RunSummary, Vec<(usize, [f64; 3])>) {
    let mut sigma = Vec::new();
    let summary = run_estimator(log, schedule, cfg, |row| {
        if row.update.is_some() {
            let a = &row.air;
            sigma.push((
                row.row,
                [a.airspeed_sigma_mps, a.alpha_sigma_rad, a.beta_sigma_rad],
            ));
        }
        Ok(())
    })
    .expect("the estimator runs");
    (summary, sigma)
}

/// The default covariance step, several rows from the models' fastest mode, leaves the
/// 1-sigma of V, alpha and beta at the updates, where the gains are made, within 1% of
/// stepping every row at 95% of the updates: on the bundled Ultra Stick holdout (fastest
/// mode 7.9 rad/s, steps of three 20 ms rows) and on the JSBSim Cessna's 50 m/s holdout with
/// its 45 m/s model (5.8 rad/s, four rows). The air is fixed (calm) so that one filter's
/// covariance is compared: with the air estimated, the modes' probabilities take a slightly
/// different path, and the mixture's 1-sigma, which adds the modes' spread, moves by up to
/// 6% over 10 s of the Cessna's flight.
#[test]
fn the_default_covariance_step_keeps_the_sigma_at_the_updates() {
    for (name, log, model, rows_per_step) in [
        (
            "us120_v19_holdout",
            bundled("us120_v19_holdout.parquet"),
            us120_model(),
            3,
        ),
        (
            "c172p_v50_holdout",
            read(&jsbsim_flight("c172p_v50_holdout")),
            jsbsim_c172_model(),
            4,
        ),
    ] {
        let schedule = schedule(model);
        let fixed = EstimatorConfig {
            air_mass: AirMass::Fixed(AirDataTuning::for_turbulence(Turbulence::None)),
            ..EstimatorConfig::default()
        };
        let every_row = EstimatorConfig {
            covariance_step_s: Some(0.0),
            ..fixed.clone()
        };
        let (per_row_summary, per_row) = sigma_after_updates(&log, &schedule, &every_row);
        let (summary, stepped) = sigma_after_updates(&log, &schedule, &fixed);
        let step_s = summary.covariance_step_limit_s;
        assert_eq!(
            (step_s / log.median_dt_s()).floor() as usize,
            rows_per_step,
            "{name}: up to {step_s:.4} s (fastest mode {:.2} rad/s)",
            summary.fastest_mode_radps
        );
        assert!(per_row_summary.covariance_steps > summary.covariance_steps);
        assert_eq!(
            per_row.iter().map(|r| r.0).collect::<Vec<_>>(),
            stepped.iter().map(|r| r.0).collect::<Vec<_>>(),
            "{name}: the same updates"
        );
        for (k, quantity) in ["V", "alpha", "beta"].iter().enumerate() {
            let mut error: Vec<f64> = per_row
                .iter()
                .zip(&stepped)
                .map(|(a, b)| (b.1[k] / a.1[k] - 1.0).abs())
                .collect();
            error.sort_by(f64::total_cmp);
            let (median, p95) = (error[error.len() / 2], error[error.len() * 19 / 20]);
            eprintln!(
                "{name} {quantity}: 1-sigma at {} updates within {:.2}% (median), {:.2}% (95%)",
                error.len(),
                100.0 * median,
                100.0 * p95
            );
            assert!(p95 < 0.01, "{name} {quantity}: {median:.4} / {p95:.4}");
        }
    }
}
