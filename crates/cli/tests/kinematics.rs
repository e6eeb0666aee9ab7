//! `--kinematics nonlinear` end to end (issue 17): the identifier fits the gravity,
//! Euler-kinematic and rate-velocity terms beyond the linear ones as a known forcing, the
//! model file says so, and the estimator completes the model the same way.

mod common;
use common::{aerofit, assert_near_trim_limits, estimate_json, root, stderr, temp_dir};

use std::path::Path;

fn s(p: &Path) -> &str {
    p.to_str().expect("utf-8 path")
}

#[test]
fn issue_17_a_nonlinear_kinematics_model_is_marked_estimates_and_schedules_beside_linear_ones() {
    let dir = temp_dir("kinematics");
    let model = dir.join("v19_nonlinear.json");
    let out = aerofit(&[
        "identify",
        s(&root().join("flights/us120_v19_id.parquet")),
        "-o",
        s(&model),
        "--kinematics",
        "nonlinear",
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    assert!(
        stderr(&out).contains("kinematics: nonlinear"),
        "{}",
        stderr(&out)
    );
    let text = std::fs::read_to_string(&model).expect("model written");
    let v: serde_json::Value = serde_json::from_str(&text).expect("json");
    assert_eq!(v["kinematics"], "nonlinear");
    assert_eq!(v["provenance"]["settings"]["kinematics"], "nonlinear");

    // On the holdout (other input shapes), against the simulator's truth: issue 4's limits
    // near trim, and the filter's own 3 sigma.
    let est = dir.join("est.csv");
    let holdout = root().join("flights/us120_v19_holdout.parquet");
    let (_, e) = estimate_json(&model, &holdout, &est);
    assert_near_trim_limits(&e);

    // A set may mix the two kinds (`--kinematics auto` can choose either, flight by
    // flight): between a thesis-form model and a nonlinear one the estimator blends the
    // rate-velocity product with the models, and the holdout still meets the same limits.
    let linear = dir.join("v16_linear.json");
    let out = aerofit(&[
        "identify",
        s(&root().join("flights/us120_v16_id.parquet")),
        "-o",
        s(&linear),
        "--kinematics",
        "linear",
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    let set = dir.join("set.json");
    let out = aerofit(&["schedule", s(&linear), s(&model), "-o", s(&set)]);
    assert!(out.status.success(), "{}", stderr(&out));
    let (_, e) = estimate_json(&set, &holdout, &est);
    for (key, limit) in [
        ("airspeed_mps", 0.5),
        ("alpha_rad", 0.5f64.to_radians()),
        ("beta_rad", 1.0f64.to_radians()),
    ] {
        let rms = e[key]["rms"].as_f64().expect("rms");
        assert!(rms <= limit, "mixed set, {key}: RMS {rms} > {limit}");
    }
    std::fs::remove_dir_all(&dir).ok();
}
