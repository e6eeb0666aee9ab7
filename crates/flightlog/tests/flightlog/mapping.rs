//! Logs in other names and units come in through an explicit column mapping.

use std::f64::consts::PI;

use aerofit_flightlog::{ColumnMapping, FlightLogError, columns as c, read_mapped};
use approx::assert_relative_eq;

use crate::common::{fixture, scratch};

/// deg -> rad and ms -> s are one multiplication each: within an ulp or two.
const TOL: f64 = 4.0 * f64::EPSILON;

const FOREIGN: &str = "\
t_ms,gx_dps,gy_dps,elev_deg,prop_rpm,baro_alt_ft,note
0,1.0,-2.0,3.0,2000,1000,7
20,10.0,,-4.5,,1001,8
40,-30.0,5.0,0.0,2010,1002,9
";

const MAPPING: &str = r#"{
  "columns": [
    {"source": "t_ms", "target": "time_s", "scale": 0.001},
    {"source": "gx_dps", "target": "gyro_x_radps", "scale": 0.017453292519943295, "offset": 0.0},
    {"source": "gy_dps", "target": "gyro_y_radps", "scale": 0.017453292519943295},
    {"source": "elev_deg", "target": "elevator_rad", "scale": 0.017453292519943295},
    {"source": "prop_rpm", "target": "rpm"},
    {"source": "baro_alt_ft", "target": "x_baro_alt_m", "scale": 0.3048, "offset": -300.0}
  ],
  "keep_unmapped": false
}"#;

#[test]
fn degrees_to_radians_and_renames() {
    let dir = scratch("map_basic");
    let log_path = fixture(&dir, "foreign.csv", FOREIGN);
    let map_path = fixture(&dir, "mapping.json", MAPPING);
    let mapping = ColumnMapping::from_json_file(&map_path).expect("valid mapping");
    let log = read_mapped(&log_path, &mapping).expect("maps");
    assert_eq!(
        log.column_names(),
        vec![
            "time_s",
            "gyro_x_radps",
            "gyro_y_radps",
            "elevator_rad",
            "rpm",
            "x_baro_alt_m"
        ]
    );
    assert_relative_eq!(log.time_s()[1], 0.02, max_relative = TOL);
    let gx = log.column(c::GYRO_X).expect("mapped");
    assert_relative_eq!(gx[0], PI / 180.0, max_relative = TOL);
    assert_relative_eq!(gx[2], -PI / 6.0, max_relative = TOL);
    assert!(
        log.column(c::GYRO_Y).expect("mapped")[1].is_nan(),
        "empty stays empty"
    );
    let alt = log.column("x_baro_alt_m").expect("mapped");
    assert_relative_eq!(alt[0], 1000.0 * 0.3048 - 300.0, max_relative = TOL);
    let rpm = log.sparse(c::RPM).expect("samples");
    assert_eq!(rpm.row, vec![0, 2]);
    assert!(!log.has("note"), "keep_unmapped is false");
    log.require(&[c::GYRO_X, c::ELEVATOR, c::RPM])
        .expect("radians now");
}

#[test]
fn keep_unmapped_keeps_the_rest() {
    let dir = scratch("map_keep");
    let log_path = fixture(&dir, "foreign.csv", FOREIGN);
    let mut mapping: ColumnMapping = serde_json::from_str(MAPPING).expect("valid");
    mapping.columns.truncate(2);
    mapping.keep_unmapped = true;
    let log = read_mapped(&log_path, &mapping).expect("maps");
    assert_eq!(
        log.column_names(),
        vec![
            "time_s",
            "gyro_x_radps",
            "gy_dps",
            "elev_deg",
            "prop_rpm",
            "baro_alt_ft",
            "note"
        ]
    );
}

#[test]
fn source_not_in_file_is_an_error() {
    let dir = scratch("map_missing_source");
    let log_path = fixture(&dir, "foreign.csv", FOREIGN);
    let mut mapping: ColumnMapping = serde_json::from_str(MAPPING).expect("valid");
    mapping.columns[1].source = "gx_degps".into();
    mapping.columns[2].source = "gyy".into();
    match read_mapped(&log_path, &mapping) {
        Err(FlightLogError::MappingSourceMissing { file, names }) => {
            assert!(file.ends_with("foreign.csv"));
            assert_eq!(names, vec!["gx_degps", "gyy"]);
        }
        other => panic!("unexpected {other:?}"),
    }
}

#[test]
fn target_typo_is_an_error() {
    let dir = scratch("map_typo");
    let map_path = fixture(
        &dir,
        "mapping.json",
        r#"{"columns": [{"source": "gx", "target": "gyro_x_rad"}]}"#,
    );
    match ColumnMapping::from_json_file(&map_path) {
        Err(FlightLogError::MappingInvalid { file, target, .. }) => {
            assert!(file.ends_with("mapping.json"));
            assert_eq!(target, "gyro_x_rad");
        }
        other => panic!("unexpected {other:?}"),
    }
    let map_path = fixture(&dir, "bad.json", r#"{"columns": [{"source": "gx"}]}"#);
    assert!(matches!(
        ColumnMapping::from_json_file(&map_path),
        Err(FlightLogError::MappingParse { .. })
    ));
}

#[test]
fn mapped_time_must_still_increase() {
    let dir = scratch("map_time");
    let log_path = fixture(&dir, "foreign.csv", "t_ms,a\n0,1\n20,1\n20,1\n");
    let mapping: ColumnMapping =
        serde_json::from_str(r#"{"columns":[{"source":"t_ms","target":"time_s","scale":0.001}]}"#)
            .expect("valid");
    let e = read_mapped(&log_path, &mapping).expect_err("repeated time");
    assert!(
        matches!(e, FlightLogError::TimeNotIncreasing { row: 3, .. }),
        "{e:?}"
    );
}
