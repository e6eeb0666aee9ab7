//! Every kind of bad input through the CLI (issue 7): exit status 2, a message naming the
//! file (and the row and column where there is one), no panic, and no output file left
//! behind; an existing output file is left untouched.

mod common;
use common::{aerofit, root, temp_dir};

use std::path::{Path, PathBuf};

/// The first 60 s of the bundled turns flight as CSV text.
fn good_csv(dir: &Path) -> String {
    let log = aerofit_flightlog::read(&root().join("flights/us120_v19_turns.parquet"))
        .expect("bundled")
        .slice_time(0.0, 60.0)
        .expect("60 s");
    let path = dir.join("good.csv");
    aerofit_flightlog::write(&log, &path).expect("writes");
    std::fs::read_to_string(&path).expect("reads")
}

/// Replaces the cell of `column` on data row `row` (0-based; messages count from 1) of CSV
/// text.
fn set_cell(csv: &str, row: usize, column: &str, value: &str) -> String {
    let mut lines: Vec<String> = csv.lines().map(str::to_owned).collect();
    let col = lines[0]
        .split(',')
        .position(|c| c == column)
        .unwrap_or_else(|| panic!("no column {column}"));
    let mut cells: Vec<String> = lines[row + 1].split(',').map(str::to_owned).collect();
    cells[col] = value.to_owned();
    lines[row + 1] = cells.join(",");
    lines.join("\n") + "\n"
}

/// Removes columns from CSV text.
fn drop_columns(csv: &str, names: &[&str]) -> String {
    let header: Vec<&str> = csv.lines().next().expect("header").split(',').collect();
    let keep: Vec<usize> = (0..header.len())
        .filter(|&i| !names.contains(&header[i]))
        .collect();
    csv.lines()
        .map(|l| {
            let cells: Vec<&str> = l.split(',').collect();
            keep.iter().map(|&i| cells[i]).collect::<Vec<_>>().join(",")
        })
        .collect::<Vec<_>>()
        .join("\n")
        + "\n"
}

/// Multiplies a column of CSV text by `factor` (radians written as degrees).
fn scale_column(csv: &str, column: &str, factor: f64) -> String {
    let header: Vec<&str> = csv.lines().next().expect("header").split(',').collect();
    let col = header.iter().position(|c| *c == column).expect("column");
    csv.lines()
        .enumerate()
        .map(|(k, l)| {
            if k == 0 {
                return l.to_owned();
            }
            let mut cells: Vec<String> = l.split(',').map(str::to_owned).collect();
            if let Ok(v) = cells[col].parse::<f64>() {
                cells[col] = format!("{}", v * factor);
            }
            cells.join(",")
        })
        .collect::<Vec<_>>()
        .join("\n")
        + "\n"
}

/// Runs `estimate` on `flight` with `model`, into an output that already exists: exit 2,
/// every `needles` in the message, no panic, and the old output untouched.
fn refused(dir: &Path, flight: &Path, model: &Path, needles: &[&str]) {
    let out_path = dir.join("existing.csv");
    let model = model.to_str().expect("utf-8");
    let args = [
        "estimate",
        "--model",
        model,
        flight.to_str().expect("utf-8"),
        "-o",
    ];
    refused_by(dir, flight, &args, &out_path, needles);
}

/// The same through `identify`, which reads the attitude and air data columns too.
fn refused_by_identify(dir: &Path, flight: &Path, needles: &[&str]) {
    let out_path = dir.join("existing.json");
    let args = ["identify", flight.to_str().expect("utf-8"), "-o"];
    refused_by(dir, flight, &args, &out_path, needles);
}

fn refused_by(dir: &Path, flight: &Path, args: &[&str], out_path: &Path, needles: &[&str]) {
    std::fs::write(out_path, "old contents\n").expect("write");
    let mut all: Vec<&str> = args.to_vec();
    all.push(out_path.to_str().expect("utf-8"));
    let out = aerofit(&all);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{}: {err}", flight.display());
    assert!(!err.contains("panicked"), "{err}");
    for needle in needles {
        assert!(
            err.contains(needle),
            "{}: {needle:?} not in: {err}",
            flight.display()
        );
    }
    assert_eq!(
        std::fs::read_to_string(out_path).expect("still there"),
        "old contents\n",
        "a refused run must not touch the output"
    );
    let leftovers: Vec<_> = std::fs::read_dir(dir)
        .expect("dir")
        .filter_map(|e| e.ok())
        .filter(|e| e.file_name().to_string_lossy().contains(".tmp."))
        .collect();
    assert!(leftovers.is_empty(), "temporary files left: {leftovers:?}");
}

fn model() -> PathBuf {
    root().join("models/ultrastick120_v19.json")
}

#[test]
fn bad_flight_logs_are_refused_naming_file_row_and_column() {
    let dir = temp_dir("flights");
    let good = good_csv(&dir);
    let write = |name: &str, text: &[u8]| {
        let p = dir.join(name);
        std::fs::write(&p, text).expect("write");
        p
    };
    // Every needed column that is missing, named at once.
    let p = write(
        "missing.csv",
        drop_columns(&good, &["gyro_x_radps", "rpm"]).as_bytes(),
    );
    refused(&dir, &p, &model(), &["missing.csv", "gyro_x_radps", "rpm"]);
    // A cell that is not a number: row and column named.
    let p = write(
        "text.csv",
        set_cell(&good, 10, "accel_x_mps2", "abc").as_bytes(),
    );
    refused(
        &dir,
        &p,
        &model(),
        &["text.csv", "row 11 (line 12)", "accel_x_mps2", "abc"],
    );
    // NaN and infinity in a dense column.
    for (name, v) in [("nan.csv", "NaN"), ("inf.csv", "inf")] {
        let p = write(name, set_cell(&good, 20, "gyro_y_radps", v).as_bytes());
        refused(&dir, &p, &model(), &[name, "row 21", "gyro_y_radps"]);
    }
    // Time that goes back, and a duplicate time.
    let t = |row: usize| {
        good.lines()
            .nth(row + 1)
            .expect("row")
            .split(',')
            .next()
            .expect("t")
            .to_owned()
    };
    let p = write(
        "backwards.csv",
        set_cell(&good, 30, "time_s", &t(28)).as_bytes(),
    );
    refused(&dir, &p, &model(), &["backwards.csv", "row 31", "time_s"]);
    let p = write(
        "duplicate.csv",
        set_cell(&good, 30, "time_s", &t(29)).as_bytes(),
    );
    refused(&dir, &p, &model(), &["duplicate.csv", "row 31", "time_s"]);
    // An empty file, a header alone, random bytes, a truncated last row.
    let p = write("empty.csv", b"");
    refused(&dir, &p, &model(), &["empty.csv", "empty"]);
    let header = good.lines().next().expect("header").to_owned() + "\n";
    let p = write("header.csv", header.as_bytes());
    refused(&dir, &p, &model(), &["header.csv", "no data rows"]);
    let noise: Vec<u8> = (0..4096u32)
        .map(|k| (k.wrapping_mul(2_654_435_761) >> 13) as u8)
        .collect();
    let p = write("noise.csv", &noise);
    refused(&dir, &p, &model(), &["noise.csv"]);
    let p = write("noise.parquet", &noise);
    refused(&dir, &p, &model(), &["noise.parquet"]);
    // A Parquet file the fuzzer found to make polars panic.
    let corrupt = root().join("crates/flightlog/tests/fixtures/fuzz_corrupt_page.parquet");
    let p = write("corrupt.parquet", &std::fs::read(corrupt).expect("fixture"));
    // (The size check refuses it before polars decodes: its page header is not what the
    // Parquet schema says.)
    refused(
        &dir,
        &p,
        &model(),
        &["corrupt.parquet", "checking the Parquet declared sizes"],
    );
    let cut = &good[..good.len() - 40];
    let p = write("truncated.csv", cut.as_bytes());
    refused(&dir, &p, &model(), &["truncated.csv", "fields"]);
    // Degrees where radians belong: surfaces, rates, angles beyond their physical range.
    // Surfaces through estimate and identify; attitude and vane angles through identify
    // (estimate does not read them).
    for column in [
        "elevator_rad",
        "aileron_rad",
        "phi_rad",
        "theta_rad",
        "alpha_rad",
    ] {
        let name = format!("degrees_{column}.csv");
        let p = write(
            &name,
            scale_column(&good, column, 180.0 / std::f64::consts::PI).as_bytes(),
        );
        if matches!(column, "elevator_rad" | "aileron_rad") {
            refused(&dir, &p, &model(), &[&name, column, "physical limit"]);
        }
        refused_by_identify(&dir, &p, &[&name, column, "physical limit"]);
    }
    // A gyro in deg/s stays inside any range a rate can have; the INS finds it instead, as
    // it finds an accelerometer in g.
    let p = write(
        "degps.csv",
        scale_column(&good, "gyro_z_radps", 180.0 / std::f64::consts::PI).as_bytes(),
    );
    refused(&dir, &p, &model(), &["degps.csv", "deg/s", "GPS fixes"]);
    let p = write(
        "in_g.csv",
        scale_column(&good, "accel_z_mps2", 1.0 / 9.80665).as_bytes(),
    );
    refused(&dir, &p, &model(), &["in_g.csv", "in g", "GPS fixes"]);
    // Too short for the command.
    let short: String = good.lines().take(200).collect::<Vec<_>>().join("\n") + "\n";
    let p = write("short.csv", short.as_bytes());
    refused(&dir, &p, &model(), &["short.csv", "estimate"]);
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn a_parquet_file_with_wrong_column_types_is_refused() {
    use polars::prelude::*;
    let dir = temp_dir("parquet-types");
    let mut df = df!(
        "time_s" => &[0.0f64, 0.02, 0.04],
        "gyro_x_radps" => &["a", "b", "c"],
    )
    .expect("frame");
    let path = dir.join("types.parquet");
    let file = std::fs::File::create(&path).expect("create");
    ParquetWriter::new(file)
        .finish(&mut df)
        .expect("write parquet");
    refused(&dir, &path, &model(), &["types.parquet", "gyro_x_radps"]);
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn bad_model_files_and_sets_are_refused() {
    let dir = temp_dir("models");
    let flight = root().join("flights/us120_v19_turns.parquet");
    let text = std::fs::read_to_string(model()).expect("bundled model");
    let value: serde_json::Value = serde_json::from_str(&text).expect("json");
    let write = |name: &str, v: &serde_json::Value| {
        let p = dir.join(name);
        std::fs::write(&p, v.to_string()).expect("write");
        p
    };
    let mut newer = value.clone();
    newer["schema_version"] = serde_json::json!(2);
    let p = write("newer.json", &newer);
    refused(&dir, &flight, &p, &["newer.json", "2", "1"]);
    let mut shape = value.clone();
    shape["longitudinal"]["a"]
        .as_array_mut()
        .expect("rows")
        .pop();
    let p = write("shape.json", &shape);
    refused(&dir, &flight, &p, &["shape.json", "longitudinal"]);
    let mut nan = value.clone();
    nan["lateral"]["b"][1][0] = serde_json::Value::Null;
    let p = write("nan.json", &nan);
    refused(&dir, &flight, &p, &["nan.json"]);
    let truncated = dir.join("truncated.json");
    std::fs::write(&truncated, &text[..text.len() / 2]).expect("write");
    refused(&dir, &flight, &truncated, &["truncated.json", "line"]);
    // Sets: mixed aircraft, duplicate trims (through `schedule`, which writes nothing).
    let mut other = value.clone();
    other["aircraft"] = serde_json::json!("c172");
    other["trim"]["airspeed_mps"] = serde_json::json!(25.0);
    let a = write("a.json", &value);
    let b = write("b.json", &other);
    let c = write("c.json", &value);
    for (models, needle) in [([&a, &b], "one aircraft"), ([&a, &c], "distinct")] {
        let set = dir.join("set.json");
        let out = aerofit(&[
            "schedule",
            models[0].to_str().expect("utf-8"),
            models[1].to_str().expect("utf-8"),
            "-o",
            set.to_str().expect("utf-8"),
        ]);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{err}");
        assert!(err.contains(needle), "{needle:?} not in {err}");
        assert!(!set.exists());
    }
    // A model of another aircraft than the one that flew.
    let c172 = root().join("models/c172_v45.json");
    refused(
        &dir,
        &flight,
        &c172,
        &["c172_v45.json", "c172", "ultrastick120"],
    );
    // A set file with mixed aircraft, written by hand, refused by estimate.
    let set = serde_json::json!({
        "format": "aerofit-model-set", "schema_version": 1, "aircraft": "ultrastick120",
        "schedule": {"variable": "airspeed_mps", "interpolation": "linear"},
        "models": [value, other],
    });
    let p = write("mixed_set.json", &set);
    refused(&dir, &flight, &p, &["mixed_set.json", "aircraft"]);
    std::fs::remove_dir_all(&dir).ok();
}

/// `estimate` streams the flight from its file a chunk of rows at a time: a bad row far past
/// the first chunk is still refused by row and column with nothing written, and a sparse
/// column empty in every row of the file is still missing.
#[test]
fn a_streamed_flight_is_refused_at_a_bad_row_past_the_first_chunk() {
    let dir = temp_dir("streamed");
    let log = aerofit_flightlog::read(&root().join("flights/us120_v19_holdout.parquet"))
        .expect("bundled");
    let path = dir.join("full.csv");
    aerofit_flightlog::write(&log, &path).expect("writes");
    let full = std::fs::read_to_string(&path).expect("reads");
    let rows = full.lines().count() - 1;
    assert!(rows > 4096, "{rows} rows span two chunks of 4096");
    let write = |name: &str, text: &str| {
        let p = dir.join(name);
        std::fs::write(&p, text).expect("write");
        p
    };
    let p = write(
        "late_nan.csv",
        &set_cell(&full, 7_000, "gyro_y_radps", "NaN"),
    );
    refused(
        &dir,
        &p,
        &model(),
        &["late_nan.csv", "row 7001", "gyro_y_radps"],
    );
    let p = write("late_text.csv", &set_cell(&full, 5_000, "rudder_rad", "x"));
    refused(
        &dir,
        &p,
        &model(),
        &["late_text.csv", "row 5001", "rudder_rad"],
    );
    // GPS velocity north empty in every row.
    let header: Vec<&str> = full.lines().next().expect("header").split(',').collect();
    let vn = header
        .iter()
        .position(|c| *c == "gps_vn_mps")
        .expect("gps_vn_mps");
    let no_vn: String = full
        .lines()
        .enumerate()
        .map(|(k, l)| {
            if k == 0 {
                return l.to_owned();
            }
            let mut cells: Vec<&str> = l.split(',').collect();
            cells[vn] = "";
            cells.join(",")
        })
        .collect::<Vec<_>>()
        .join("\n")
        + "\n";
    let p = write("no_vn.csv", &no_vn);
    refused(&dir, &p, &model(), &["no_vn.csv", "gps_vn_mps"]);
    // The same flight whole is estimated, into the file asked for.
    let out = dir.join("estimate.csv");
    let run = aerofit(&[
        "estimate",
        "--model",
        model().to_str().expect("utf-8"),
        path.to_str().expect("utf-8"),
        "-o",
        out.to_str().expect("utf-8"),
    ]);
    assert_eq!(run.status.code(), Some(0), "{}", common::stderr(&run));
    assert!(
        std::fs::read_to_string(&out)
            .expect("written")
            .lines()
            .count()
            > rows / 2
    );
    std::fs::remove_dir_all(&dir).ok();
}
