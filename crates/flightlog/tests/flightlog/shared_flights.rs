//! The twelve JSBSim flights in `flights/jsbsim` load and look like what their README says.

use aerofit_flightlog::{FlightLog, Resample, columns as c, read};
use approx::assert_abs_diff_eq;

/// Times are written with 3 decimals: a 0.02 s step is exact to a few ulps of the time.
const DT_TOL_S: f64 = 1e-9;
const DT_S: f64 = 0.02;
const GPS_DT_S: f64 = 0.2;

const FLIGHTS: [&str; 12] = [
    "c172p_v45_all",
    "c172p_v50_holdout",
    "c172p_v50_mixed_wind5N",
    "c172p_v60_all",
    "us25e_v17_all",
    "us25e_v19_mixed_wind3N_turb",
    "us25e_v22_all",
    "us120_v15_all",
    "us120_v18_all",
    "us120_v21_all",
    "us120_v18_mixed_wind3S_turb",
    "us120_sweep_v20_13_turns45",
];

/// The columns `identify` / `validate` and `estimate` need, longitudinal and lateral.
const IDENTIFY: &[&str] = &[
    c::ELEVATOR,
    c::AILERON,
    c::RUDDER,
    c::RPM,
    c::THROTTLE,
    c::AIRSPEED,
    c::ALPHA,
    c::BETA,
    c::GYRO_X,
    c::GYRO_Y,
    c::GYRO_Z,
    c::ACCEL_X,
    c::ACCEL_Y,
    c::ACCEL_Z,
    c::PHI,
    c::THETA,
    c::PSI,
    c::GPS_LAT_DEG,
    c::GPS_LON_DEG,
    c::GPS_ALT_M,
    c::GPS_VN,
    c::GPS_VE,
    c::GPS_VD,
];

fn load(name: &str) -> FlightLog {
    read(&aerofit_testkit::jsbsim_flight(name)).unwrap_or_else(|e| panic!("{name}: {e}"))
}

#[test]
fn all_twelve_flights_load_and_pass_identify_checks() {
    for name in FLIGHTS {
        let log = load(name);
        let meta = log.meta().unwrap_or_else(|| panic!("{name}: no sidecar"));
        assert_eq!(meta.source.as_deref(), Some("simulation"), "{name}");
        assert!(meta.aircraft.is_some(), "{name}");
        let n_rows = meta
            .extra
            .get("n_rows")
            .and_then(serde_json::Value::as_u64)
            .unwrap_or_else(|| panic!("{name}: n_rows in sidecar"));
        assert_eq!(log.len() as u64, n_rows, "{name}");

        // 50 Hz time base
        assert_abs_diff_eq!(log.median_dt_s(), DT_S, epsilon = DT_TOL_S);
        for w in log.time_s().windows(2) {
            assert_abs_diff_eq!(w[1] - w[0], DT_S, epsilon = DT_TOL_S);
        }
        assert_abs_diff_eq!(log.time_s()[0], 0.0);

        // sparse GPS and rpm at 5 Hz, every tenth row, all together
        for col in c::SPARSE {
            let s = log
                .sparse(col)
                .unwrap_or_else(|| panic!("{name}: no {col}"));
            assert_eq!(s.row.len(), log.len().div_ceil(10), "{name} {col}");
            assert!(
                s.row.iter().enumerate().all(|(k, r)| *r == 10 * k),
                "{name} {col}: samples not on every tenth row"
            );
            for w in s.time_s.windows(2) {
                assert_abs_diff_eq!(w[1] - w[0], GPS_DT_S, epsilon = DT_TOL_S);
            }
        }
        // dense columns have no empty cell, sparse ones are empty between samples
        let lat = log.column(c::GPS_LAT_DEG).expect("present");
        assert!(lat[1].is_nan() && !lat[10].is_nan(), "{name}");

        log.require(IDENTIFY)
            .unwrap_or_else(|e| panic!("{name}: {e}"));
        log.require(c::TRUTH)
            .unwrap_or_else(|e| panic!("{name}: {e}"));
        log.require_min_duration(200.0, "identify")
            .unwrap_or_else(|e| panic!("{name}: {e}"));
        assert!(log.has("segment_id"), "{name}: extra columns are kept");

        let lat_hold = log
            .resample(c::GPS_LAT_DEG, Resample::Hold)
            .expect("resamples");
        assert_eq!(lat_hold.len(), log.len());
        assert!(lat_hold.iter().all(|v| v.is_finite()), "{name}");
        assert_eq!(lat_hold[15].to_bits(), lat[10].to_bits(), "{name}");
    }
}

#[test]
fn flights_start_where_the_readme_says() {
    for name in FLIGHTS {
        let log = load(name);
        let lat = log.sparse(c::GPS_LAT_DEG).expect("gps");
        let lon = log.sparse(c::GPS_LON_DEG).expect("gps");
        // 44.7258 N, 93.0759 W, within GPS error (a few m ~ 1e-4 deg)
        assert_abs_diff_eq!(lat.values[0], 44.7258, epsilon = 1e-3);
        assert_abs_diff_eq!(lon.values[0], -93.0759, epsilon = 1e-3);
    }
}
