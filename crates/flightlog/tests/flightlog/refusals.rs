//! Every refusal of the reader and of `require`, each naming the row and column it expects.

use std::io::Cursor;

use aerofit_flightlog::{FlightLog, FlightLogError, columns as c, read};
use polars::prelude::{Column, DataFrame, ParquetWriter, PlSmallStr};
use proptest::prelude::*;

use crate::common::{fixture, scratch};

fn read_str(test: &str, name: &str, text: &str) -> Result<FlightLog, FlightLogError> {
    let dir = scratch(test);
    read(&fixture(&dir, name, text))
}

#[test]
fn missing_time_column() {
    let e = read_str("no_time", "f.csv", "t,gyro_x_radps\n0,1\n").expect_err("no time_s");
    match &e {
        FlightLogError::MissingColumns { file, names } => {
            assert!(file.ends_with("f.csv"));
            assert_eq!(names, &["time_s"]);
        }
        other => panic!("unexpected {other:?}"),
    }
    assert!(e.to_string().contains("time_s"), "{e}");
}

#[test]
fn time_going_backwards_names_the_row() {
    let e = read_str(
        "time_back",
        "f.csv",
        "time_s,a\n0.00,1\n0.02,1\n0.01,1\n0.03,1\n",
    )
    .expect_err("decreasing time");
    assert!(
        matches!(e, FlightLogError::TimeNotIncreasing { row: 3, .. }),
        "{e:?}"
    );
    let s = e.to_string();
    assert!(
        s.contains("row 3 (line 4)") && s.contains("time_s") && s.contains("f.csv"),
        "{s}"
    );
}

#[test]
fn duplicated_time_names_the_row() {
    let e = read_str(
        "time_dup",
        "f.csv",
        "time_s,a\n0.00,1\n0.02,1\n0.04,1\n0.04,2\n",
    )
    .expect_err("repeated time");
    match e {
        FlightLogError::TimeNotIncreasing {
            row,
            previous_s,
            time_s,
            ..
        } => {
            assert_eq!(row, 4);
            assert_eq!(previous_s.to_bits(), 0.04f64.to_bits());
            assert_eq!(time_s.to_bits(), 0.04f64.to_bits());
        }
        other => panic!("unexpected {other:?}"),
    }
}

#[test]
fn empty_or_nan_time_is_refused_at_read() {
    let e = read_str("time_empty", "f.csv", "a,time_s\n1,0\n2,\n").expect_err("empty time");
    assert!(
        matches!(e, FlightLogError::NonFinite { row: 2, ref column, .. } if column == "time_s"),
        "{e:?}"
    );
    let e = read_str("time_inf", "f.csv", "time_s\n0\n1\ninf\n").expect_err("inf time");
    assert!(
        matches!(e, FlightLogError::NonFinite { row: 3, .. }),
        "{e:?}"
    );
}

#[test]
fn empty_file() {
    let e = read_str("empty", "f.csv", "").expect_err("empty");
    assert!(matches!(e, FlightLogError::EmptyFile { .. }), "{e:?}");
    let e = read_str("blank", "f.csv", "\n\n").expect_err("blank");
    assert!(matches!(e, FlightLogError::EmptyFile { .. }), "{e:?}");
}

#[test]
fn header_only() {
    for text in [
        "time_s,gyro_x_radps\n",
        "time_s,gyro_x_radps",
        "time_s,a\n\n",
    ] {
        let e = read_str("header_only", "f.csv", text).expect_err("no rows");
        assert!(
            matches!(e, FlightLogError::NoRows { .. }),
            "{text:?}: {e:?}"
        );
    }
}

#[test]
fn binary_file_is_not_text() {
    let mut bytes = b"time_s,a\n0,1\n".to_vec();
    bytes.extend([0xff, 0xfe, 0x00, 0x9c, 0x80]);
    let dir = scratch("binary");
    let e = read(&fixture(&dir, "f.csv", bytes)).expect_err("binary");
    assert!(
        matches!(e, FlightLogError::NotText { line: 3, .. }),
        "{e:?}"
    );
}

#[test]
fn wrong_delimiter() {
    let e = read_str(
        "semicolon",
        "f.csv",
        "time_s;gyro_x_radps\n0;0,01\n0,02;0,02\n",
    )
    .expect_err("semicolons");
    assert!(
        matches!(e, FlightLogError::WrongDelimiter { found: ';', .. }),
        "{e:?}"
    );
    let e = read_str("tab", "f.csv", "time_s\tgyro_x_radps\n0\t1\n").expect_err("tabs");
    assert!(
        matches!(e, FlightLogError::WrongDelimiter { found: '\t', .. }),
        "{e:?}"
    );
}

#[test]
fn truncated_last_row_names_the_row() {
    let e = read_str(
        "truncated",
        "f.csv",
        "time_s,gyro_x_radps,gyro_y_radps\n0,1,2\n0.02,1,2\n0.04,1",
    )
    .expect_err("truncated");
    match &e {
        FlightLogError::RaggedRow {
            row,
            expected,
            found,
            ..
        } => assert_eq!((*row, *expected, *found), (3, 3, 2)),
        other => panic!("unexpected {other:?}"),
    }
    let s = e.to_string();
    assert!(
        s.contains("row 3 (line 4)") && s.contains("truncated"),
        "{s}"
    );
}

#[test]
fn row_with_too_many_fields_names_the_row() {
    let e = read_str("long_row", "f.csv", "time_s,a\n0,1\n0.02,1,5\n").expect_err("long");
    assert!(
        matches!(
            e,
            FlightLogError::RaggedRow {
                row: 2,
                expected: 2,
                found: 3,
                ..
            }
        ),
        "{e:?}"
    );
}

#[test]
fn blank_line_inside_the_data_is_refused() {
    let e = read_str("blank_mid", "f.csv", "time_s,a\n0,1\n\n0.02,1\n").expect_err("blank");
    assert!(
        matches!(
            e,
            FlightLogError::RaggedRow {
                row: 2,
                found: 0,
                ..
            }
        ),
        "{e:?}"
    );
    // trailing blank lines are fine
    let log = read_str("blank_end", "f.csv", "time_s,a\n0,1\n0.02,1\n\n\n").expect("reads");
    assert_eq!(log.len(), 2);
}

#[test]
fn duplicate_column_names() {
    let e = read_str("dup", "f.csv", "time_s,rpm,gyro_x_radps,rpm\n0,1,2,3\n").expect_err("dup");
    assert!(
        matches!(e, FlightLogError::DuplicateColumn { ref column, .. } if column == "rpm"),
        "{e:?}"
    );
}

#[test]
fn non_numeric_cell_names_row_column_and_text() {
    let e = read_str(
        "non_numeric",
        "f.csv",
        "time_s,gyro_x_radps,gyro_y_radps\n0,1,2\n0.02,1,abc\n0.04,x,2\n",
    )
    .expect_err("text cell");
    match &e {
        FlightLogError::NonNumeric {
            row, column, text, ..
        } => {
            assert_eq!(*row, 2);
            assert_eq!(column, "gyro_y_radps");
            assert_eq!(text, "abc");
        }
        other => panic!("unexpected {other:?}"),
    }
    let s = e.to_string();
    assert!(
        s.contains("row 2 (line 3)") && s.contains("gyro_y_radps") && s.contains("abc"),
        "{s}"
    );
    // a decimal comma inside quotes is one field, but not a number
    let e = read_str("decimal_comma", "f.csv", "time_s,a\n0,\"1,5\"\n").expect_err("1,5");
    assert!(
        matches!(e, FlightLogError::NonNumeric { row: 1, ref text, .. } if text == "1,5"),
        "{e:?}"
    );
}

#[test]
fn nan_and_inf_literals_read_but_require_refuses() {
    let log = read_str(
        "literals",
        "f.csv",
        "time_s,gyro_x_radps,alpha_rad,rpm,gps_alt_m\n0,0.1,0.05,,100\n0.02,NaN,0.05,2000,\n0.04,0.1,inf,,-inf\n",
    )
    .expect("literals are numbers");
    assert!(log.column(c::GYRO_X).expect("present")[1].is_nan());
    let e = log.require(&[c::GYRO_X]).expect_err("NaN");
    assert!(
        matches!(e, FlightLogError::NonFinite { row: 2, ref column, .. } if column == c::GYRO_X),
        "{e:?}"
    );
    assert!(e.to_string().contains("row 2 (line 3)"), "{e}");
    let e = log.require(&[c::ALPHA]).expect_err("inf");
    assert!(
        matches!(e, FlightLogError::NonFinite { row: 3, .. }),
        "{e:?}"
    );
    // empty cells are fine in a sparse column, infinities are not
    log.require(&[c::RPM]).expect("sparse rpm with empty cells");
    let e = log.require(&[c::GPS_ALT_M]).expect_err("-inf");
    assert!(
        matches!(e, FlightLogError::NonFinite { row: 3, ref column, .. } if column == c::GPS_ALT_M),
        "{e:?}"
    );
}

#[test]
fn empty_cell_in_dense_column_is_refused_by_require() {
    let log = read_str(
        "dense_empty",
        "f.csv",
        "time_s,elevator_rad\n0,0.01\n0.02,\n",
    )
    .expect("reads");
    let e = log.require(&[c::ELEVATOR]).expect_err("empty");
    assert!(
        matches!(e, FlightLogError::NonFinite { row: 2, ref column, .. } if column == c::ELEVATOR),
        "{e:?}"
    );
}

#[test]
fn degrees_written_where_radians_belong() {
    let log = read_str(
        "degrees",
        "f.csv",
        "time_s,elevator_rad,gyro_y_radps\n0,2.0,0.1\n0.02,3.5,0.2\n0.04,-12.0,28.6\n",
    )
    .expect("reads");
    match log.require(&[c::GYRO_Y, c::ELEVATOR]) {
        Err(FlightLogError::PhysicalRange {
            row,
            column,
            value,
            limit,
            hint,
            ..
        }) => {
            assert_eq!((row, column.as_str()), (3, c::GYRO_Y));
            assert_eq!(value.to_bits(), 28.6f64.to_bits());
            assert_eq!(limit.to_bits(), 20.0f64.to_bits());
            assert!(hint.contains("rad/s"), "{hint}");
        }
        other => panic!("unexpected {other:?}"),
    }
    let e = log.require(&[c::ELEVATOR]).expect_err("degrees");
    assert!(
        matches!(e, FlightLogError::PhysicalRange { row: 1, .. }),
        "{e:?}"
    );
    let s = e.to_string();
    assert!(
        s.contains("degrees written where radians belong?") && s.contains("row 1 (line 2)"),
        "{s}"
    );
}

#[test]
fn missing_needed_columns_all_named() {
    let log = read_str(
        "missing",
        "f.csv",
        "time_s,gyro_y_radps,rpm\n0,0.1,\n0.02,0.1,\n",
    )
    .expect("reads");
    match log.require(&[c::ELEVATOR, c::GYRO_Y, c::RPM, c::AIRSPEED, c::ALPHA]) {
        Err(FlightLogError::MissingColumns { names, file }) => {
            assert_eq!(
                names,
                vec!["elevator_rad", "rpm", "airspeed_mps", "alpha_rad"]
            );
            assert!(file.ends_with("f.csv"));
        }
        other => panic!("unexpected {other:?}"),
    }
}

#[test]
fn too_short_for_the_command() {
    let log = read_str("short", "f.csv", "time_s\n0\n0.5\n1.0\n").expect("reads");
    log.require_min_duration(1.0, "identify")
        .expect("exactly 1 s");
    let e = log
        .require_min_duration(30.0, "identify")
        .expect_err("too short");
    assert!(matches!(e, FlightLogError::TooShort { .. }), "{e:?}");
    let s = e.to_string();
    assert!(
        s.contains("identify") && s.contains("30") && s.contains("f.csv"),
        "{s}"
    );
}

#[test]
fn unsupported_extension() {
    let e = read_str("ext", "f.txt", "time_s\n0\n").expect_err("txt");
    assert!(
        matches!(e, FlightLogError::UnsupportedExtension { .. }),
        "{e:?}"
    );
}

#[test]
fn missing_file_is_an_io_error_naming_it() {
    let dir = scratch("missing_file");
    let p = dir.join("nope.csv");
    let e = read(&p).expect_err("absent");
    assert!(matches!(e, FlightLogError::Io { .. }), "{e:?}");
    assert!(e.to_string().contains("nope.csv"));
}

#[test]
fn malformed_sidecar_is_named() {
    let dir = scratch("bad_sidecar");
    let p = fixture(&dir, "f.csv", "time_s\n0\n1\n");
    fixture(&dir, "f.meta.json", "{\"aircraft\": \"c172p\",");
    match read(&p) {
        Err(FlightLogError::Sidecar { file, .. }) => assert!(file.ends_with("f.meta.json")),
        other => panic!("unexpected {other:?}"),
    }
    fixture(&dir, "f.meta.json", "{\"aircraft\": 172}");
    assert!(matches!(read(&p), Err(FlightLogError::Sidecar { .. })));
    fixture(
        &dir,
        "f.meta.json",
        "{\"aircraft\": \"c172p\", \"whatever\": [1, 2]}",
    );
    let log = read(&p).expect("unknown keys are fine");
    assert_eq!(
        log.meta().and_then(|m| m.aircraft.as_deref()),
        Some("c172p")
    );
}

fn parquet_bytes(mut df: DataFrame) -> Vec<u8> {
    let mut buf = Cursor::new(Vec::new());
    ParquetWriter::new(&mut buf)
        .finish(&mut df)
        .expect("write parquet");
    buf.into_inner()
}

#[test]
fn parquet_string_column_is_wrong_type() {
    let df = DataFrame::new(
        2,
        vec![
            Column::new(PlSmallStr::from_str("time_s"), vec![0.0f64, 1.0]),
            Column::new(PlSmallStr::from_str("gyro_x_radps"), vec!["a", "b"]),
        ],
    )
    .expect("frame");
    let dir = scratch("pq_string");
    let e = read(&fixture(&dir, "f.parquet", parquet_bytes(df))).expect_err("strings");
    match e {
        FlightLogError::WrongType { column, found, .. } => {
            assert_eq!(column, "gyro_x_radps");
            assert!(found.contains("str"), "{found}");
        }
        other => panic!("unexpected {other:?}"),
    }
}

#[test]
fn parquet_int_and_null_columns_become_f64() {
    let df = DataFrame::new(
        3,
        vec![
            Column::new(PlSmallStr::from_str("time_s"), vec![0i64, 1, 2]),
            Column::new(
                PlSmallStr::from_str("rpm"),
                vec![Some(2000.0f32), None, Some(2010.5)],
            ),
        ],
    )
    .expect("frame");
    let dir = scratch("pq_int");
    let log = read(&fixture(&dir, "f.parquet", parquet_bytes(df))).expect("numeric");
    assert_eq!(log.time_s().len(), 3);
    assert_eq!(log.time_s()[2].to_bits(), 2.0f64.to_bits());
    let rpm = log.column(c::RPM).expect("present");
    assert!(rpm[1].is_nan());
    assert_eq!(rpm[2].to_bits(), 2010.5f64.to_bits());
}

#[test]
fn parquet_non_increasing_time_names_the_row() {
    let df = DataFrame::new(
        3,
        vec![Column::new(
            PlSmallStr::from_str("time_s"),
            vec![0.0f64, 2.0, 1.0],
        )],
    )
    .expect("frame");
    let dir = scratch("pq_time");
    let e = read(&fixture(&dir, "f.parquet", parquet_bytes(df))).expect_err("backwards");
    assert!(
        matches!(e, FlightLogError::TimeNotIncreasing { row: 3, .. }),
        "{e:?}"
    );
}

#[test]
fn garbage_parquet_is_an_error() {
    let dir = scratch("pq_garbage");
    let e = read(&fixture(
        &dir,
        "f.parquet",
        b"PAR1 this is not parquet PAR1",
    ))
    .expect_err("junk");
    // Its footer length (the four bytes before the closing magic) runs past the file.
    assert!(
        matches!(
            e,
            FlightLogError::Corrupt {
                action: "checking the Parquet declared sizes",
                ..
            }
        ),
        "{e:?}"
    );
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, ..ProptestConfig::default() })]

    /// Whatever the bytes, the reader answers with a value, never a panic.
    #[test]
    fn random_bytes_never_panic(bytes in proptest::collection::vec(any::<u8>(), 0..400)) {
        let dir = scratch("random_bytes");
        let csv = fixture(&dir, "f.csv", &bytes);
        let _ = read(&csv);
        let pq = fixture(&dir, "f.parquet", &bytes);
        prop_assert!(read(&pq).is_err());
    }

    /// Printable junk shaped like CSV: errors, not panics, and an Ok log keeps its invariants.
    #[test]
    fn csv_like_junk_never_panics(text in "[time_s,0-9.\n\r\"a-z;-]{0,200}") {
        let dir = scratch("csv_junk");
        if let Ok(log) = read(&fixture(&dir, "f.csv", &text)) {
            prop_assert!(!log.is_empty());
            prop_assert!(log.time_s().windows(2).all(|w| w[0] < w[1]));
        }
    }
}
