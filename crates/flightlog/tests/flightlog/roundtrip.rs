//! Write then read gives back the identical log, in CSV and in Parquet.

use std::path::Path;

use aerofit_flightlog::{FlightLog, Meta, columns as c, read, write};
use proptest::prelude::*;

use crate::common::{scratch, temp_leftovers};

/// Same names in the same order, same bits in every cell (any NaN matches any NaN).
fn assert_same(a: &FlightLog, b: &FlightLog) {
    assert_eq!(a.column_names(), b.column_names());
    for name in a.column_names() {
        let (x, y) = match (a.column(name), b.column(name)) {
            (Some(x), Some(y)) => (x, y),
            (None, None) => continue, // all-empty sparse column, absent in both
            _ => panic!("{name}: present in one log only"),
        };
        assert_eq!(x.len(), y.len(), "{name}");
        for (i, (u, v)) in x.iter().zip(y).enumerate() {
            assert!(
                (u.is_nan() && v.is_nan()) || u.to_bits() == v.to_bits(),
                "{name} row {}: {u:e} != {v:e}",
                i + 1
            );
        }
    }
}

fn sample_log() -> FlightLog {
    let t: Vec<f64> = (0..25).map(|i| 0.02 * f64::from(i)).collect();
    let mut log = FlightLog::new(t).expect("valid time");
    let n = log.len();
    let dense: Vec<f64> = (0..n)
        .map(|i| (f64::from(i as u32) * 0.37).sin() / 3.0)
        .collect();
    log.push_column(c::GYRO_X, dense.clone()).expect("fits");
    log.push_column(c::ELEVATOR, dense.iter().map(|v| v * 1e-9).collect())
        .expect("fits");
    let gps: Vec<f64> = (0..n)
        .map(|i| {
            if i % 10 == 0 {
                44.725_809_26 + 1e-7 * i as f64
            } else {
                f64::NAN
            }
        })
        .collect();
    log.push_column(c::GPS_LAT_DEG, gps).expect("fits");
    log.push_column(c::RPM, vec![f64::NAN; n]).expect("fits"); // empty everywhere
    log.push_column("segment_id", (0..n).map(|i| (i / 10) as f64).collect())
        .expect("fits");
    log.push_column("x_odd,name", vec![1e300; n]).expect("fits");
    log
}

#[test]
fn csv_round_trip_and_deterministic_bytes() {
    let dir = scratch("rt_csv");
    let log = sample_log();
    let p = dir.join("a.csv");
    write(&log, &p).expect("writes");
    let back = read(&p).expect("reads back");
    assert_same(&log, &back);
    assert!(
        !back.has(c::RPM),
        "all-empty sparse column counts as absent"
    );
    assert_eq!(back.source(), Some(p.as_path()));
    let q = dir.join("b.csv");
    write(&back, &q).expect("writes");
    assert_eq!(
        std::fs::read(&p).expect("a"),
        std::fs::read(&q).expect("b"),
        "same log, same bytes"
    );
    let text = std::fs::read_to_string(&p).expect("text");
    let header = text.lines().next().expect("header");
    assert_eq!(
        header,
        "time_s,gyro_x_radps,elevator_rad,gps_lat_deg,rpm,segment_id,\"x_odd,name\""
    );
    let row2 = text.lines().nth(2).expect("row 2");
    assert!(row2.starts_with("0.02,"), "{row2}");
    assert!(row2.contains(",,,"), "empty gps and rpm cells: {row2}");
    assert!(temp_leftovers(&dir).is_empty());
}

#[test]
fn parquet_round_trip_and_deterministic_bytes() {
    let dir = scratch("rt_parquet");
    let log = sample_log();
    let p = dir.join("a.parquet");
    write(&log, &p).expect("writes");
    let back = read(&p).expect("reads back");
    assert_same(&log, &back);
    let q = dir.join("b.parquet");
    write(&back, &q).expect("writes");
    assert_eq!(std::fs::read(&p).expect("a"), std::fs::read(&q).expect("b"));
    assert!(temp_leftovers(&dir).is_empty());
}

#[test]
fn csv_to_parquet_to_csv() {
    let dir = scratch("rt_cross");
    let log = sample_log();
    write(&log, &dir.join("a.parquet")).expect("parquet");
    let mid = read(&dir.join("a.parquet")).expect("reads");
    write(&mid, &dir.join("b.csv")).expect("csv");
    assert_same(&log, &read(&dir.join("b.csv")).expect("reads"));
}

#[test]
fn sidecar_round_trip() {
    let dir = scratch("rt_meta");
    let mut log = sample_log();
    let mut meta = Meta {
        aircraft: Some("c172p".into()),
        source: Some("simulation".into()),
        notes: None,
        sensors: Some(serde_json::json!({"gps": {"rate_hz": 5.0}})),
        extra: serde_json::Map::new(),
    };
    meta.extra
        .insert("generator".into(), serde_json::json!("JSBSim 1.3.3"));
    log.set_meta(meta.clone());
    for name in ["a.csv", "a.parquet"] {
        let p = dir.join(name);
        write(&log, &p).expect("writes");
        assert!(Path::new(&dir.join("a.meta.json")).is_file());
        let back = read(&p).expect("reads");
        assert_eq!(back.meta(), Some(&meta));
    }
    // without a sidecar there is no metadata
    write(&sample_log(), &dir.join("plain.csv")).expect("writes");
    assert!(
        read(&dir.join("plain.csv"))
            .expect("reads")
            .meta()
            .is_none()
    );
}

/// A value for a dense column: any finite number or an infinity (NaN is tested in sparse ones).
fn dense_value() -> impl Strategy<Value = f64> {
    prop_oneof![
        8 => proptest::num::f64::NORMAL | proptest::num::f64::SUBNORMAL | proptest::num::f64::ZERO,
        1 => Just(f64::INFINITY),
        1 => Just(f64::NEG_INFINITY),
        2 => -1.0e3..1.0e3f64,
    ]
}

/// A value for a sparse column: often empty.
fn sparse_value() -> impl Strategy<Value = f64> {
    prop_oneof![
        3 => Just(f64::NAN),
        1 => proptest::num::f64::NORMAL | proptest::num::f64::ZERO,
    ]
}

/// Random logs: 1..30 rows, strictly increasing time of any magnitude, dense and sparse columns.
fn arb_log() -> impl Strategy<Value = FlightLog> {
    (1usize..30)
        .prop_flat_map(|n| {
            (
                proptest::collection::vec(proptest::num::f64::NORMAL | proptest::num::f64::ZERO, n),
                proptest::collection::vec(dense_value(), n),
                proptest::collection::vec(dense_value(), n),
                proptest::collection::vec(sparse_value(), n),
                proptest::collection::vec(sparse_value(), n),
            )
        })
        .prop_filter_map("time needs distinct values", |(mut t, a, b, rpm, gps)| {
            for v in &mut t {
                *v += 0.0; // -0 + 0 = +0, so that equal values have equal bits
            }
            t.sort_by(f64::total_cmp);
            t.dedup_by(|x, y| x.to_bits() == y.to_bits());
            let n = t.len();
            let mut log = FlightLog::new(t).ok()?;
            log.push_column(c::ACCEL_Z, a[..n].to_vec()).ok()?;
            log.push_column("x_custom", b[..n].to_vec()).ok()?;
            log.push_column(c::RPM, rpm[..n].to_vec()).ok()?;
            log.push_column(c::GPS_VD, gps[..n].to_vec()).ok()?;
            Some(log)
        })
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 96, ..ProptestConfig::default() })]

    #[test]
    fn random_logs_round_trip(log in arb_log()) {
        let dir = scratch("rt_prop");
        for name in ["r.csv", "r.parquet"] {
            let p = dir.join(name);
            write(&log, &p).expect("writes");
            let back = read(&p).expect("reads back");
            assert_same(&log, &back);
        }
    }
}
