//! A user's own data through the binary (issue 20): a log in other names and units through
//! the README's mapping, compressed CSV, a model written by hand, and what the binary says of
//! itself.

mod common;
use common::{aerofit, root, stderr, temp_dir, validate_theil_u};

use std::path::{Path, PathBuf};

const FLIGHT: &str = "flights/us120_v19_id.parquet";

fn s(p: &Path) -> &str {
    p.to_str().expect("utf-8 path")
}

/// Writes `log` as CSV text in the foreign names and units of `mapping` (the inverse of each
/// `target = source * scale + offset`), as another tool would have logged it.
fn write_foreign_csv(log: &aerofit_flightlog::FlightLog, mapping: &Path, path: &Path) {
    let mapping = aerofit_flightlog::ColumnMapping::from_json_file(mapping).expect("mapping");
    let columns: Vec<(&str, Vec<f64>)> = mapping
        .columns
        .iter()
        .map(|m| {
            let values = log
                .column(&m.target)
                .unwrap_or_else(|| panic!("the flight has {}", m.target));
            let foreign = values.iter().map(|v| (v - m.offset) / m.scale).collect();
            (m.source.as_str(), foreign)
        })
        .collect();
    let mut text = columns.iter().map(|c| c.0).collect::<Vec<_>>().join(",");
    text.push('\n');
    for i in 0..log.len() {
        let row: Vec<String> = columns
            .iter()
            .map(|(_, v)| {
                if v[i].is_nan() {
                    String::new()
                } else {
                    format!("{}", v[i])
                }
            })
            .collect();
        text += &row.join(",");
        text.push('\n');
    }
    std::fs::write(path, text).expect("foreign csv written");
}

fn identify(flight: &Path, model: &Path, axes: &str) -> aerofit_model::LinearModel {
    let out = aerofit(&["identify", s(flight), "-o", s(model), "--axes", axes]);
    assert!(out.status.success(), "{}", stderr(&out));
    let text = std::fs::read_to_string(model).expect("model written");
    aerofit_model::LinearModel::from_json_str(&text, "m.json").expect("loads")
}

/// Every A and B entry of `got` equals `want`'s to a millionth of its standard error: the
/// same data gave the same fit.
fn assert_same_fit(got: &aerofit_model::LinearModel, want: &aerofit_model::LinearModel) {
    for axis in [
        aerofit_model::Axis::Longitudinal,
        aerofit_model::Axis::Lateral,
    ] {
        let (Some(g), Some(w)) = (got.axis(axis), want.axis(axis)) else {
            continue;
        };
        let a_std = w.a_std.as_ref().expect("a_std");
        let b_std = w.b_std.as_ref().expect("b_std");
        for (i, (gr, wr)) in g.a.iter().zip(&w.a).enumerate() {
            for (j, (x, y)) in gr.iter().zip(wr).enumerate() {
                assert!(
                    (x - y).abs() <= 1e-6 * a_std[i][j] + 1e-12,
                    "{axis:?} A[{i}][{j}] {x} vs {y}"
                );
            }
        }
        for (i, (gr, wr)) in g.b.iter().zip(&w.b).enumerate() {
            for (j, (x, y)) in gr.iter().zip(wr).enumerate() {
                assert!(
                    (x - y).abs() <= 1e-6 * b_std[i][j] + 1e-12,
                    "{axis:?} B[{i}][{j}] {x} vs {y}"
                );
            }
        }
    }
}

/// The README's worked example: a log in degrees, g, feet and knots under other names comes in
/// through `flights/examples/foreign_log_mapping.json` and identifies as the original does.
#[test]
fn issue_20_a_foreign_log_in_degrees_converts_and_identifies_as_the_original() {
    let dir = temp_dir("own-foreign");
    let original = root().join(FLIGHT);
    let log = aerofit_flightlog::read(&original).expect("bundled flight");
    let mapping = root().join("flights/examples/foreign_log_mapping.json");
    let foreign = dir.join("autopilot_log.csv");
    write_foreign_csv(&log, &mapping, &foreign);
    // Read as it is, the foreign log is refused: its names are not flight-log-v1's.
    let model_path = dir.join("m.json");
    let out = aerofit(&["identify", s(&foreign), "-o", s(&model_path)]);
    assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
    assert!(stderr(&out).contains("time_s"), "{}", stderr(&out));

    let converted = dir.join("flight.parquet");
    let out = aerofit(&[
        "convert",
        s(&foreign),
        "--mapping",
        s(&mapping),
        "--aircraft",
        "ultrastick120",
        "-o",
        s(&converted),
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    assert!(stderr(&out).contains("23 columns"), "{}", stderr(&out));
    let back = aerofit_flightlog::read(&converted).expect("converted flight");
    assert_eq!(
        back.meta().and_then(|m| m.aircraft.as_deref()),
        Some("ultrastick120")
    );
    let alpha = back.column("alpha_rad").expect("alpha");
    let want = log.column("alpha_rad").expect("alpha");
    // deg -> rad and back: a few ulps.
    assert!(alpha.iter().zip(want).all(|(a, b)| (a - b).abs() <= 1e-15));

    let got = identify(&converted, &dir.join("converted.json"), "lon,lat");
    let want = identify(&original, &dir.join("original.json"), "lon,lat");
    assert_same_fit(&got, &want);
    // The converted output stays where it was when the same conversion is asked to overwrite
    // its own input.
    let out = aerofit(&["convert", s(&converted), "-o", s(&converted)]);
    assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
    assert!(aerofit_flightlog::read(&converted).is_ok());
    std::fs::remove_dir_all(&dir).ok();
}

/// `identify flight.csv.gz` and `.csv.zst`: the same model as from the plain CSV.
#[test]
fn issue_20_identify_reads_compressed_csv() {
    use std::io::Write as _;
    let dir = temp_dir("own-gz");
    let log = aerofit_flightlog::read(&root().join(FLIGHT)).expect("bundled flight");
    let csv = dir.join("flight.csv");
    aerofit_flightlog::write(&log, &csv).expect("csv");
    let bytes = std::fs::read(&csv).expect("csv bytes");
    let gz = dir.join("flight.csv.gz");
    let mut enc = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::default());
    enc.write_all(&bytes).expect("gzip");
    std::fs::write(&gz, enc.finish().expect("gzip")).expect("gz written");
    let zst = dir.join("flight2.csv.zst");
    std::fs::write(&zst, zstd::encode_all(bytes.as_slice(), 3).expect("zstd")).expect("zst");
    let want = identify(&csv, &dir.join("plain.json"), "lat");
    for path in [&gz, &zst] {
        let got = identify(path, &dir.join("compressed.json"), "lat");
        assert_eq!(got.lateral, want.lateral, "{}", path.display());
    }
    std::fs::remove_dir_all(&dir).ok();
}

/// The bundled 19 m/s model cut down to the keys model-file-v1 requires, as one would write
/// it by hand from a table of derivatives.
fn hand_written_model(dir: &Path) -> PathBuf {
    let text =
        std::fs::read_to_string(root().join("models/ultrastick120_v19.json")).expect("model");
    let full: serde_json::Value = serde_json::from_str(&text).expect("json");
    let axis = |key: &str| {
        let a = &full[key];
        serde_json::json!({"states": a["states"], "inputs": a["inputs"], "a": a["a"], "b": a["b"]})
    };
    let hand = serde_json::json!({
        "format": "aerofit-linear-model",
        "schema_version": 1,
        "aircraft": full["aircraft"],
        "trim": full["trim"],
        "longitudinal": axis("longitudinal"),
        "lateral": axis("lateral"),
    });
    let path = dir.join("hand.json");
    std::fs::write(&path, serde_json::to_string_pretty(&hand).expect("json")).expect("written");
    path
}

#[test]
fn issue_20_a_hand_written_model_validates_estimates_and_schedules() {
    let dir = temp_dir("own-hand");
    let model = hand_written_model(&dir);
    let holdout = root().join("flights/us120_v19_holdout.parquet");
    let out = aerofit(&["validate", "--model", s(&model), s(&holdout), "--json"]);
    assert!(out.status.success(), "{}", stderr(&out));
    assert!(
        stderr(&out).contains("envelope is unknown"),
        "{}",
        stderr(&out)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("json");
    assert_eq!(v["envelope_known"], false);
    assert_eq!(v["flights"][0]["outside_envelope"], false);

    // With each maneuver's initial state and bias re-estimated, the missing bias no longer
    // matters: the hand-written A and B must predict the holdout as the full file does, to the
    // tolerance of the iterative re-estimation (which starts from each file's bias). Both
    // with the linear kinematics (the cut drops the full file's `kinematics` key) and the
    // full file without its input delays (the cut drops those too).
    let mut full: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(root().join("models/ultrastick120_v19.json")).expect("model"),
    )
    .expect("json");
    for axis in ["longitudinal", "lateral"] {
        let a = full[axis].as_object_mut().expect("an axis");
        a.remove("input_delay_s");
        a.remove("input_delay_std_s");
    }
    let full_path = dir.join("full_without_delays.json");
    std::fs::write(&full_path, serde_json::to_string(&full).expect("json")).expect("written");
    let theil = |model: &Path| {
        validate_theil_u(
            model,
            &holdout,
            &["--reestimate-initial", "--kinematics", "linear"],
        )
    };
    let hand = theil(&model);
    let full = theil(&full_path);
    assert_eq!(hand.len(), 11, "both axes' states and accelerometers");
    for ((name, got), (_, want)) in hand.iter().zip(&full) {
        assert!(
            (got - want).abs() <= 1e-5 * want,
            "{name}: Theil U {got} against the full file's {want}"
        );
    }

    let turns = root().join("flights/us120_v19_turns.parquet");
    let est = dir.join("est.csv");
    let out = aerofit(&[
        "estimate",
        "--model",
        s(&model),
        s(&turns),
        "-o",
        s(&est),
        "--json",
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    assert!(
        stderr(&out).contains("envelope is unknown"),
        "{}",
        stderr(&out)
    );
    let e: serde_json::Value = serde_json::from_slice(&out.stdout).expect("json");
    assert!(e["envelope_airspeed_mps"].is_null(), "{e}");
    assert_eq!(e["out_of_envelope_rows"], 0);
    // Against the simulator's truth: issue 4's near-trim limit on V.
    let rms_v = e["airspeed_mps"]["rms"].as_f64().expect("rms");
    assert!(rms_v < 0.5, "RMS V {rms_v}");

    let set = dir.join("set.json");
    let out = aerofit(&[
        "schedule",
        s(&root().join("models/ultrastick120_v16.json")),
        s(&model),
        s(&root().join("models/ultrastick120_v22.json")),
        "-o",
        s(&set),
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    let text = std::fs::read_to_string(&set).expect("set written");
    let set = aerofit_model::ModelSet::from_json_str(&text, "set.json").expect("loads");
    assert_eq!(set.models.len(), 3);
    assert!(set.models[1].envelope.is_none());
    std::fs::remove_dir_all(&dir).ok();
}

/// `aerofit --version` names the commit it was built from.
#[test]
fn issue_20_version_names_the_commit() {
    let out = aerofit(&["--version"]);
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout);
    let head = std::process::Command::new("git")
        .args(["rev-parse", "--short=12", "HEAD"])
        .current_dir(root())
        .output()
        .ok()
        .filter(|o| o.status.success())
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_owned());
    match head {
        Some(hash) => assert!(text.contains(&format!("commit {hash}")), "{text} vs {hash}"),
        None => assert!(text.contains("unknown commit"), "{text}"),
    }
    assert!(
        text.starts_with(&format!("aerofit {}", env!("CARGO_PKG_VERSION"))),
        "{text}"
    );
}
