//! Every bundled flight loads through `aerofit-flightlog` with the columns the later stages
//! need, and its truth is consistent with the simulator that made it.

use aerofit_flightlog::{FlightLog, columns as col};
use std::path::{Path, PathBuf};

fn bundled() -> Vec<PathBuf> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../flights");
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "parquet"))
        .collect();
    files.sort();
    files
}

const IDENTIFY_COLUMNS: &[&str] = &[
    col::ELEVATOR,
    col::AILERON,
    col::RUDDER,
    col::RPM,
    col::AIRSPEED,
    col::ALPHA,
    col::BETA,
    col::GYRO_X,
    col::GYRO_Y,
    col::GYRO_Z,
    col::PHI,
    col::THETA,
];
/// What `estimate` reads besides the IMU and GPS (flight-log-v1).
const ESTIMATE_EXTRA_COLUMNS: &[&str] = &[col::ELEVATOR, col::AILERON, col::RUDDER, col::RPM];

fn rms(a: &[f64], b: &[f64]) -> f64 {
    (a.iter().zip(b).map(|(x, y)| (x - y) * (x - y)).sum::<f64>() / a.len() as f64).sqrt()
}

#[test]
fn every_bundled_flight_loads_with_identify_and_estimate_columns() {
    let files = bundled();
    assert!(
        files.len() >= 12,
        "flights/ holds the bundled flights: {files:?}"
    );
    for path in files {
        let log: FlightLog = aerofit_flightlog::read(&path).unwrap_or_else(|e| panic!("{e}"));
        log.require(IDENTIFY_COLUMNS)
            .unwrap_or_else(|e| panic!("{e}"));
        let estimate: Vec<&str> = col::IMU
            .iter()
            .chain(col::GPS)
            .chain(ESTIMATE_EXTRA_COLUMNS)
            .copied()
            .collect();
        log.require(&estimate).unwrap_or_else(|e| panic!("{e}"));
        assert!(
            (log.median_dt_s() - 0.02).abs() < 1e-9,
            "{}: 50 Hz",
            path.display()
        );
        // GPS at 5 Hz: one fix per ten rows.
        let fixes = log.sparse(col::GPS_VN).expect("gps").time_s.len();
        assert!(
            (fixes as f64 - log.len() as f64 / 10.0).abs() <= 1.0,
            "{}: {fixes} GPS fixes",
            path.display()
        );
        // The sensors match their truth to their documented noise: pitot 0.3 m/s white plus a
        // 0.05 s lag, vanes 0.3 deg.
        let c = |n: &str| log.column(n).expect(n);
        let v_err = rms(c(col::AIRSPEED), c(col::TRUTH_AIRSPEED));
        assert!(
            v_err > 0.2 && v_err < 0.45,
            "{}: airspeed error rms {v_err}",
            path.display()
        );
        // GPS height is the true height plus its error (Gauss-Markov 3 m plus 0.5 m white).
        let gps_alt = log.sparse(col::GPS_ALT_M).expect("gps alt");
        let truth_alt = c(col::TRUTH_ALT_M);
        let alt_err: Vec<f64> = gps_alt
            .row
            .iter()
            .zip(&gps_alt.values)
            .map(|(&k, h)| h - truth_alt[k])
            .collect();
        let alt_rms = rms(&alt_err, &vec![0.0; alt_err.len()]);
        assert!(
            alt_rms < 12.0,
            "{}: GPS height error rms {alt_rms} m",
            path.display()
        );
        let a_err = rms(c(col::ALPHA), c(col::TRUTH_ALPHA)).to_degrees();
        assert!(
            a_err > 0.25 && a_err < 0.35,
            "{}: alpha error rms {a_err} deg",
            path.display()
        );
    }
}
