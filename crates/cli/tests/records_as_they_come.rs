//! Records as users hand them over (issue 17): a record that begins at the input, with no
//! quiet lead-in to take the trim from, and validation on windows chosen by hand.

mod common;
use common::{aerofit, root, stderr, temp_dir};

use std::path::Path;

fn s(p: &Path) -> &str {
    p.to_str().expect("utf-8 path")
}

fn model(path: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).expect("model written")).expect("json")
}

/// The bundled 19 m/s identification flight cut to begin 0.1 s before its first elevator
/// edge identifies with the longitudinal trim from the record's mean, says so on stderr and
/// in the model's `fit`, and gives the derivatives of the whole flight: the same maneuvers, less
/// the quiet lead-in, move no free entry by as much as one of the whole flight's standard
/// errors (each maneuver's initial state and bias take up the trim's offset).
#[test]
fn issue_17_a_record_that_begins_at_the_input_identifies_from_the_record_mean() {
    let dir = temp_dir("records-nolead");
    let full_path = root().join("flights/us120_v19_id.parquet");
    let log = aerofit_flightlog::read(&full_path).expect("bundled flight");
    let elevator = log.column("elevator_rad").expect("elevator");
    let first_edge = aerofit_sysid::prepare::input_edges(elevator, "elevator_rad")[0];
    let t_cut = log.time_s()[first_edge] - 0.1;
    let cut = log
        .slice_time(t_cut, f64::INFINITY)
        .expect("rows after the cut");
    let cut_path = dir.join("nolead.parquet");
    aerofit_flightlog::write(&cut, &cut_path).expect("written");

    let full_model = dir.join("full.json");
    let out = aerofit(&["identify", s(&full_path), "-o", s(&full_model)]);
    assert!(out.status.success(), "{}", stderr(&out));
    assert!(stderr(&out).contains("quiet segment"), "{}", stderr(&out));

    let cut_model = dir.join("nolead.json");
    let out = aerofit(&["identify", s(&cut_path), "-o", s(&cut_model)]);
    assert!(out.status.success(), "{}", stderr(&out));
    assert!(
        stderr(&out).contains("the record's mean"),
        "{}",
        stderr(&out)
    );

    let (full, cut) = (model(&full_model), model(&cut_model));
    // The cut begins at the elevator's input; the lateral inputs start later and keep a
    // quiet segment of their own.
    let sources = &cut["fit"]["longitudinal"]["trim_sources"];
    assert!(
        sources[0]
            .as_str()
            .is_some_and(|t| t.contains("record's mean")),
        "{sources:?}"
    );
    for axis in ["longitudinal", "lateral"] {
        for key in ["a", "b"] {
            let std_key = format!("{key}_std");
            let (want, sigma, got) = (
                &full[axis][key],
                &full[axis][std_key.as_str()],
                &cut[axis][key],
            );
            let rows = want.as_array().expect("rows");
            for (i, row) in rows.iter().enumerate() {
                for (j, w) in row.as_array().expect("row").iter().enumerate() {
                    let (w, sd, g) = (
                        w.as_f64().expect("number"),
                        sigma[i][j].as_f64().expect("number"),
                        got[i][j].as_f64().expect("number"),
                    );
                    if sd > 0.0 {
                        assert!(
                            (g - w).abs() < sd,
                            "{axis} {key}[{i}][{j}]: {g} from the cut record, {w} +- {sd} from the whole flight"
                        );
                    }
                }
            }
        }
    }
    std::fs::remove_dir_all(&dir).ok();
}

/// `validate --window` fits exactly the windows it is given: validating the identification
/// flight on the longitudinal maneuvers `identify` used, with each maneuver's initial state
/// and bias re-estimated, reproduces identify's own fit metrics (same maneuvers, same A and
/// B, so the re-estimated initial states and biases are the fit's) on the air-data outputs.
#[test]
fn issue_17_validate_window_reproduces_the_fit_on_the_identification_maneuvers() {
    let dir = temp_dir("records-validate-window");
    let flight = root().join("flights/us120_v19_id.parquet");
    let model_path = dir.join("m.json");
    // Linear kinematics on both sides: the nonlinear forcing is computed about each flight's
    // gyro means in identify but about the model's zero rate trim in validate (the gyro bias
    // is not in the model file), which would blur what this test is about.
    let out = aerofit(&[
        "identify",
        s(&flight),
        "-o",
        s(&model_path),
        "--axes",
        "lon",
        "--kinematics",
        "linear",
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    let m = model(&model_path);
    let fit = &m["fit"]["longitudinal"];
    let windows: Vec<String> = fit["maneuvers"]
        .as_array()
        .expect("maneuvers")
        .iter()
        .map(|w| format!("{}:{}", w["t0_s"], w["t1_s"]))
        .collect();
    let mut args = vec![
        "validate",
        "--model",
        s(&model_path),
        s(&flight),
        "--json",
        "--reestimate-initial",
        "--kinematics",
        "linear",
    ];
    for w in &windows {
        args.extend(["--window", w.as_str()]);
    }
    let out = aerofit(&args);
    assert!(out.status.success(), "{}", stderr(&out));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("json");
    // u and w only: identify takes q about the flight's mean gyro over its trim window (the
    // gyro bias), which the model file does not carry, so validate's q and theta differ by it.
    for output in fit["outputs"].as_array().expect("outputs") {
        let name = output["name"].as_str().expect("name");
        if !matches!(name, "u_mps" | "w_mps") {
            continue;
        }
        let want = output["theil_u"].as_f64().expect("theil_u");
        let got = v["flights"][0]["outputs"][name]["theil_u"]
            .as_f64()
            .expect("validated");
        assert!(
            (got - want).abs() <= 1e-3 * want,
            "{name}: Theil U {got} validated on the fit's windows, {want} in the fit"
        );
    }
    std::fs::remove_dir_all(&dir).ok();
}
