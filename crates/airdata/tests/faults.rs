//! Faults injected into bundled flights (issue 7): the estimator keeps going, honestly, and
//! says what happened in its health columns.

use aerofit_airdata::{EstimateRow, EstimatorConfig, ModelSchedule, RunSummary, run_estimator};
use aerofit_flightlog::{FlightLog, columns as col};
use aerofit_testkit::{bundled_flights_dir, workspace_root};

fn bundled(name: &str) -> FlightLog {
    aerofit_flightlog::read(&bundled_flights_dir().join(name)).expect("bundled flight")
}

mod common;
use common::v19_schedule as schedule;

/// The bundled Ultra Stick set (trims 13-22 m/s), for flights that leave the 19 m/s model's
/// envelope.
fn set_schedule() -> ModelSchedule {
    let path = workspace_root().join("models/ultrastick120_set.json");
    let text = std::fs::read_to_string(&path).expect("bundled set");
    let set = aerofit_model::ModelSet::from_json_str(&text, "set").expect("valid");
    ModelSchedule::from_set(&set, "set").expect("a schedule")
}

/// A copy of `log` with `edit` applied to every column (name, values) and the rows where
/// `keep` is false left out.
fn edited(
    log: &FlightLog,
    mut edit: impl FnMut(&str, &[f64], &mut Vec<f64>),
    keep: impl Fn(f64) -> bool,
) -> FlightLog {
    let t = log.time_s();
    let rows: Vec<usize> = (0..log.len()).filter(|&k| keep(t[k])).collect();
    let mut out = FlightLog::new(rows.iter().map(|&k| t[k]).collect()).expect("time");
    for name in log.column_names() {
        if name == col::TIME_S {
            continue;
        }
        let mut values = log.column(name).expect("column").to_vec();
        edit(name, t, &mut values);
        out.push_column(name, rows.iter().map(|&k| values[k]).collect())
            .expect("fits");
    }
    out
}

/// Each row's errors and 1-sigma of V, alpha, beta against truth, with the row.
struct Run {
    rows: Vec<(EstimateRow, [f64; 3], [f64; 3])>,
    summary: RunSummary,
}

fn run(log: &FlightLog) -> Run {
    run_on(log, &schedule())
}

fn run_on(log: &FlightLog, schedule: &ModelSchedule) -> Run {
    let truth = [col::TRUTH_AIRSPEED, col::TRUTH_ALPHA, col::TRUTH_BETA]
        .map(|n| log.column(n).expect("truth").to_vec());
    let mut rows = Vec::new();
    let summary = run_estimator(log, schedule, &EstimatorConfig::default(), |r| {
        let a = &r.air;
        let err = [
            a.airspeed_mps - truth[0][r.row],
            a.alpha_rad - truth[1][r.row],
            a.beta_rad - truth[2][r.row],
        ];
        rows.push((
            *r,
            err,
            [a.airspeed_sigma_mps, a.alpha_sigma_rad, a.beta_sigma_rad],
        ));
        Ok(())
    })
    .expect("the estimator keeps going");
    Run { rows, summary }
}

impl Run {
    fn window(&self, t0: f64, t1: f64) -> impl Iterator<Item = &(EstimateRow, [f64; 3], [f64; 3])> {
        self.rows
            .iter()
            .filter(move |(r, _, _)| (t0..t1).contains(&r.time_s))
    }

    /// RMS error of V [m/s], alpha and beta [deg] over `[t0, t1)`.
    fn rms(&self, t0: f64, t1: f64) -> [f64; 3] {
        let mut sum = [0.0; 3];
        let mut n = 0.0;
        for (_, e, _) in self.window(t0, t1) {
            for i in 0..3 {
                sum[i] += e[i] * e[i];
            }
            n += 1.0;
        }
        let scale = [
            1.0,
            180.0 / std::f64::consts::PI,
            180.0 / std::f64::consts::PI,
        ];
        std::array::from_fn(|i| (sum[i] / n).sqrt() * scale[i])
    }

    /// Fraction of samples inside 3 sigma, worst of V, alpha, beta, over `[t0, t1)`.
    fn inside(&self, t0: f64, t1: f64) -> f64 {
        let rows: Vec<_> = self.window(t0, t1).collect();
        (0..3)
            .map(|i| {
                rows.iter()
                    .filter(|(_, e, s)| e[i].abs() <= 3.0 * s[i])
                    .count() as f64
                    / rows.len() as f64
            })
            .fold(1.0, f64::min)
    }

    /// Mean 1-sigma of V [m/s] over `[t0, t1)`.
    fn sigma_v(&self, t0: f64, t1: f64) -> f64 {
        let rows: Vec<_> = self.window(t0, t1).collect();
        rows.iter().map(|(_, _, s)| s[0]).sum::<f64>() / rows.len() as f64
    }
}

fn assert_near_trim(name: &str, rms: [f64; 3]) {
    assert!(
        rms[0] <= 0.5 && rms[1] <= 0.5 && rms[2] <= 1.0,
        "{name}: RMS V {:.3} m/s, alpha {:.3} deg, beta {:.3} deg",
        rms[0],
        rms[1],
        rms[2]
    );
}

const GPS: [&str; 6] = [
    col::GPS_LAT_DEG,
    col::GPS_LON_DEG,
    col::GPS_ALT_M,
    col::GPS_VN,
    col::GPS_VE,
    col::GPS_VD,
];

/// 30 s without GPS in sustained turns: the cascade coasts, its sigmas grow, its errors stay
/// bounded and mostly inside its bounds, and it re-converges after the outage.
#[test]
fn a_30_s_gps_outage_is_coasted_through_and_recovered_from() {
    let clean = bundled("us120_v19_turns.parquet");
    let (t0, t1) = (40.0, 70.0);
    let log = edited(
        &clean,
        |name, t, v| {
            if GPS.contains(&name) {
                for (k, x) in v.iter_mut().enumerate() {
                    if (t0..t1).contains(&t[k]) {
                        *x = f64::NAN;
                    }
                }
            }
        },
        |_| true,
    );
    let r = run(&log);
    let longest_age = r
        .rows
        .iter()
        .map(|(row, _, _)| row.gps_age_s)
        .fold(0.0, f64::max);
    assert!(
        longest_age > 29.0,
        "gps_age_s reports the outage: {longest_age}"
    );
    assert!(
        r.sigma_v(t1 - 5.0, t1) > 1.5 * r.sigma_v(t0 - 10.0, t0),
        "the airspeed sigma grows through the outage"
    );
    let during = r.rms(t0, t1);
    assert!(
        during[0] <= 0.5 && during[1] <= 1.0 && during[2] <= 1.5,
        "errors bounded in the outage: {during:?}"
    );
    assert!(
        r.inside(t0, t1) >= 0.9,
        "inside 3 sigma in the outage {:.3}",
        r.inside(t0, t1)
    );
    assert_near_trim("after the outage", r.rms(t1 + 10.0, 120.0));
    assert!(
        r.inside(t1 + 10.0, 120.0) >= 0.99,
        "re-converged: {:.3}",
        r.inside(t1 + 10.0, 120.0)
    );
}

/// The same outage judged with models valid where the aircraft flies: the turns take it from
/// 21 down to 14.7 m/s, outside the 19 m/s model's envelope, and the scheduled set (trims
/// 13-22 m/s) covers that. Through the 30 s without GPS the truth stays inside 3 sigma at
/// least 99% of the time for V, alpha and beta alike. (The same with the 19 m/s model
/// alone is printed: its bounds widen with its parameter error 4 m/s off its trim, and it
/// holds too.)
#[test]
fn a_30_s_gps_outage_stays_inside_3_sigma_with_models_valid_for_the_flight() {
    let clean = bundled("us120_v19_turns.parquet");
    let log = edited(
        &clean,
        |name, t, v| {
            if GPS.contains(&name) {
                for (k, x) in v.iter_mut().enumerate() {
                    if (40.0..70.0).contains(&t[k]) {
                        *x = f64::NAN;
                    }
                }
            }
        },
        |_| true,
    );
    let with_set = run_on(&log, &set_schedule());
    let longest_age = with_set
        .rows
        .iter()
        .map(|(row, _, _)| row.gps_age_s)
        .fold(0.0, f64::max);
    assert!(longest_age > 29.0, "the outage is coasted: {longest_age}");
    let inside = with_set.inside(40.0, 70.0);
    eprintln!(
        "in the outage, inside 3 sigma: {inside:.4} with the set, {:.4} with the 19 m/s model alone",
        run(&log).inside(40.0, 70.0)
    );
    assert!(inside >= 0.99, "inside 3 sigma in the outage: {inside:.4}");
}

/// A 50 m position jump on one fix and a 10 m/s velocity spike on another: both rejected by
/// Filter 1's gate, counted, and the estimates as good as without them.
#[test]
fn gps_glitches_are_rejected_and_counted() {
    let clean = bundled("us120_v19_turns.parquet");
    let fix_rows: Vec<usize> = (0..clean.len())
        .filter(|&k| clean.column(col::GPS_LAT_DEG).expect("lat")[k].is_finite())
        .collect();
    let (jump, spike) = (fix_rows[250], fix_rows[400]);
    let log = edited(
        &clean,
        |name, _, v| match name {
            n if n == col::GPS_LAT_DEG => v[jump] += 50.0 / 111_320.0,
            n if n == col::GPS_VN => v[spike] += 10.0,
            _ => {}
        },
        |_| true,
    );
    let (clean_run, glitched) = (run(&clean), run(&log));
    assert_eq!(
        glitched.summary.gps_rejected,
        clean_run.summary.gps_rejected + 2
    );
    let (a, b) = (clean_run.rms(30.0, 120.0), glitched.rms(30.0, 120.0));
    for i in 0..3 {
        assert!((b[i] - a[i]).abs() <= 0.1 * a[i] + 1e-3, "{a:?} vs {b:?}");
    }
}

/// Single-sample IMU spikes and a few dropped IMU rows: the spikes are replaced and counted,
/// the gaps integrated across, the estimates within their near-trim limits.
#[test]
fn imu_spikes_and_dropped_samples_do_not_upset_the_estimate() {
    let clean = bundled("us120_v19_turns.parquet");
    let t = clean.time_s();
    let spikes: Vec<usize> = [30.0, 60.0, 90.0]
        .iter()
        .map(|s| t.partition_point(|x| x < s))
        .collect();
    let log = edited(
        &clean,
        |name, _, v| {
            for &k in &spikes {
                if name == col::GYRO_X {
                    v[k] = 4.0;
                }
                if name == col::ACCEL_Z {
                    v[k] = -60.0;
                }
            }
        },
        |t| !((55.0..55.1).contains(&t) || (85.0..85.06).contains(&t)),
    );
    let r = run(&log);
    assert_eq!(r.summary.imu_spikes, 3);
    assert_eq!(r.summary.gps_rejected, 0);
    assert_near_trim("spikes and gaps", r.rms(30.0, 120.0));
    let inside = r.inside(30.0, 120.0);
    assert!(
        inside >= 0.99,
        "spikes and gaps: inside 3 sigma {inside:.4}"
    );
}

/// The elevator potentiometer frozen for 10 s through an elevator input: reported in
/// `stuck_input_s`, the input treated as unknown meanwhile, the errors bounded.
#[test]
fn a_stuck_surface_sensor_is_flagged_and_its_effect_bounded() {
    let clean = bundled("us120_v19_holdout.parquet");
    let (t0, t1) = (19.3, 29.3);
    let log = edited(
        &clean,
        |name, t, v| {
            if name == col::ELEVATOR {
                let first = t.partition_point(|x| *x < t0);
                let held = v[first];
                for (k, x) in v.iter_mut().enumerate() {
                    if (t0..t1).contains(&t[k]) {
                        *x = held;
                    }
                }
            }
        },
        |_| true,
    );
    let r = run(&log);
    let flagged: Vec<f64> = r
        .rows
        .iter()
        .filter(|(row, _, _)| row.stuck_input_s > aerofit_airdata::FROZEN_INPUT_S)
        .map(|(row, _, _)| row.time_s)
        .collect();
    assert!(!flagged.is_empty(), "the frozen elevator is reported");
    assert!(
        flagged.iter().all(|t| (t0..t1 + 0.1).contains(t)),
        "and only while frozen"
    );
    assert!(
        flagged.len() >= 450,
        "for most of the 10 s: {} rows",
        flagged.len()
    );
    assert_near_trim("stuck elevator", r.rms(30.0, 150.0));
    let clean_run = run(&clean);
    assert!(r.rms(t0, t1 + 5.0)[1] <= clean_run.rms(t0, t1 + 5.0)[1] + 0.2);
}

/// 20 s without rpm samples: the last one is held, `rpm_age_s` says so, the errors stay
/// bounded.
#[test]
fn an_rpm_dropout_is_reported_and_bounded() {
    let clean = bundled("us120_v19_turns.parquet");
    let log = edited(
        &clean,
        |name, t, v| {
            if name == col::RPM {
                for (k, x) in v.iter_mut().enumerate() {
                    if (40.0..60.0).contains(&t[k]) {
                        *x = f64::NAN;
                    }
                }
            }
        },
        |_| true,
    );
    let r = run(&log);
    let longest = r
        .rows
        .iter()
        .map(|(row, _, _)| row.rpm_age_s)
        .fold(0.0, f64::max);
    assert!((19.5..21.0).contains(&longest), "rpm_age_s {longest}");
    assert_near_trim("rpm dropout", r.rms(30.0, 120.0));
    let inside = r.inside(30.0, 120.0);
    assert!(inside >= 0.99, "rpm dropout: inside 3 sigma {inside:.4}");
}
