//! The estimator over a flight streamed in chunks of rows gives, bit for bit, what it gives
//! over the whole log, whatever the chunk size (a row's IMU spike test looks one row ahead,
//! across a chunk boundary too); and its one-row lookahead tells a spike as the whole-log
//! test does.

use aerofit_airdata::{
    Architecture, EstimateRow, EstimatorConfig, Lookahead, RunSummary, SensorRow, run_estimator,
    run_estimator_on_chunks,
};
use aerofit_flightlog::LogChunks;
use aerofit_testkit::bundled_flights_dir;
use nalgebra::Vector3;

mod common;
use common::v19_schedule as schedule;

fn whole(
    log: &aerofit_flightlog::FlightLog,
    cfg: &EstimatorConfig,
) -> (Vec<EstimateRow>, RunSummary) {
    let mut rows = Vec::new();
    let summary = run_estimator(log, &schedule(), cfg, |r| {
        rows.push(*r);
        Ok(())
    })
    .expect("runs");
    (rows, summary)
}

#[test]
fn chunks_of_any_size_give_the_whole_logs_estimate_bit_for_bit() {
    let source = bundled_flights_dir().join("us120_v19_turns.parquet");
    let bundled = aerofit_flightlog::read(&source).expect("bundled");
    // Gyro spikes on the last row of a 1000-row chunk and on the first of the next 4096-row
    // one: their test looks across the chunk boundary.
    let mut log = aerofit_flightlog::FlightLog::new(bundled.time_s().to_vec()).expect("time");
    for name in bundled.column_names().into_iter().skip(1) {
        let mut values = bundled.column(name).expect("column").to_vec();
        if name == aerofit_flightlog::columns::GYRO_X {
            values[999] += 5.0;
            values[4096] -= 5.0;
        }
        log.push_column(name, values).expect("fits");
    }
    let dir = std::env::temp_dir().join(format!("aerofit-streaming-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let path = dir.join("turns.csv");
    aerofit_flightlog::write(&log, &path).expect("writes");
    let log = aerofit_flightlog::read(&path).expect("reads back");
    for architecture in [Architecture::Cascaded, Architecture::Single] {
        let cfg = EstimatorConfig {
            architecture,
            ..EstimatorConfig::default()
        };
        let (expected, expected_summary) = whole(&log, &cfg);
        assert!(expected.len() > 5000, "{} rows", expected.len());
        assert_eq!(expected_summary.imu_spikes, 2, "both spikes told");
        for rows_per_chunk in [1, 999, 1000, 4096] {
            let mut rows = Vec::new();
            let mut tags_ok = true;
            let chunks = LogChunks::open(&path, rows_per_chunk).expect("opens");
            let summary = run_estimator_on_chunks(
                chunks,
                &schedule(),
                &cfg,
                |chunk| (0..chunk.len()).map(|i| chunk.first_row() + i).collect(),
                |r, row| {
                    tags_ok &= r.row == row;
                    rows.push(*r);
                    Ok(())
                },
            )
            .expect("runs");
            assert!(tags_ok, "each row's tag comes back with its estimate");
            assert_eq!(summary, expected_summary, "{rows_per_chunk} rows per chunk");
            assert_eq!(rows.len(), expected.len());
            let same = rows.iter().zip(&expected).all(|(a, b)| {
                a.row == b.row
                    && a.air.airspeed_mps.to_bits() == b.air.airspeed_mps.to_bits()
                    && a.air.alpha_sigma_rad.to_bits() == b.air.alpha_sigma_rad.to_bits()
                    && a.air.beta_rad.to_bits() == b.air.beta_rad.to_bits()
                    && a.air.wind_ned_mps == b.air.wind_ned_mps
            });
            assert!(same, "{architecture:?}, {rows_per_chunk} rows per chunk");
        }
    }
    std::fs::remove_dir_all(&dir).ok();
}

fn row(k: usize, gyro_x: f64) -> SensorRow {
    SensorRow {
        row: k,
        time_s: 0.02 * k as f64,
        gyro_radps: Vector3::new(gyro_x, 0.0, 0.0),
        accel_mps2: Vector3::new(0.0, 0.0, -9.81),
        gps: [f64::NAN; 6],
        gps_velocity_logged: true,
        inputs: aerofit_airdata::Inputs::from_element(f64::NAN),
    }
}

#[test]
fn the_lookahead_replaces_a_single_sample_spike_by_its_neighbours_mean() {
    let gyro = [0.1, 0.2, 5.0, 0.3, 0.3, 6.0];
    let mut lookahead = Lookahead::default();
    let mut out = Vec::new();
    for (k, g) in gyro.iter().enumerate() {
        out.extend(lookahead.push(row(k, *g), k));
    }
    out.extend(lookahead.finish());
    assert_eq!(out.len(), gyro.len());
    let (spike, tag) = out[2];
    assert_eq!(tag, 2);
    assert!(spike.spike);
    assert!((spike.imu.gyro_radps.x - 0.25).abs() < 1e-15);
    // The next row's interval mean uses the cleaned sample.
    let (gyro_mean, _) = out[3].0.imu_mean().expect("has a previous row");
    assert!((gyro_mean.x - 0.275).abs() < 1e-15);
    // The last row has no successor to tell a spike by: taken as it is.
    assert!(!out[5].0.spike);
    assert!((out[5].0.imu.gyro_radps.x - 6.0).abs() < 1e-15);
    assert!(out[..2].iter().all(|(r, _)| !r.spike));
}
