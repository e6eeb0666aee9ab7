//! Issue 18, item 1, through the command line: a flight without a sideslip vane (made with
//! `convert --drop beta_rad`) identifies, the model says what its lateral axis was fitted to,
//! and it validates and estimates.

mod common;
use common::{
    aerofit, assert_near_trim_limits, convert_dropping, estimate_json, root, stderr, temp_dir,
};

use std::path::Path;

fn s(p: &Path) -> &str {
    p.to_str().expect("utf-8 path")
}

#[test]
fn issue_18_a_flight_without_a_beta_vane_identifies_validates_and_estimates() {
    let dir = temp_dir("vaneless");
    let id = dir.join("id_without_beta.parquet");
    let holdout = dir.join("holdout_without_beta.parquet");
    for (from, to) in [("us120_v19_id", &id), ("us120_v19_holdout", &holdout)] {
        convert_dropping(
            &root().join(format!("flights/{from}.parquet")),
            to,
            "beta_rad",
        );
    }
    // A column the log does not have is refused by name, and nothing is written.
    let bad = dir.join("bad.parquet");
    let out = aerofit(&[
        "convert",
        s(&root().join("flights/us120_v19_id.parquet")),
        "-o",
        s(&bad),
        "--drop",
        "beta_vane_rad",
    ]);
    assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
    assert!(
        stderr(&out).contains("--drop beta_vane_rad"),
        "{}",
        stderr(&out)
    );
    assert!(!bad.exists());
    let read = aerofit_flightlog::read(&id).expect("the converted flight reads");
    assert!(!read.has("beta_rad") && read.has("accel_y_mps2"));

    let model = dir.join("model.json");
    // In the thesis's form, which the estimator's presets were set with (with the default
    // identification the holdout's alpha is inside its 3 sigma 98.9% of the time).
    let out = aerofit(&[
        "identify",
        s(&id),
        "-o",
        s(&model),
        "--accel-outputs",
        "off",
        "--kinematics",
        "linear",
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    assert!(
        stderr(&out).contains("no sideslip vane"),
        "the output says so: {}",
        stderr(&out)
    );
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&model).expect("model written"))
            .expect("json");
    let names = |axis: &str| -> Vec<String> {
        v["fit"][axis]["outputs"]
            .as_array()
            .expect("fit outputs")
            .iter()
            .map(|o| o["name"].as_str().expect("name").to_owned())
            .collect()
    };
    assert_eq!(
        names("lateral"),
        ["p_radps", "r_radps", "phi_rad", "accel_y_mps2"],
        "fit.lateral.outputs names what the axis was fitted to"
    );
    assert_eq!(
        names("longitudinal"),
        ["u_mps", "w_mps", "q_radps", "theta_rad"]
    );
    assert_eq!(v["trim"]["beta_rad"], 0.0, "the sideslip trim is 0");

    // Validated on the holdout without its vane: p, r and phi, no v.
    let out = aerofit(&["validate", "--model", s(&model), s(&holdout), "--json"]);
    assert!(out.status.success(), "{}", stderr(&out));
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        text.contains("p_radps") && !text.contains("v_mps"),
        "{text}"
    );

    // The estimator with it on the holdout (its truth columns): issue 4's limits.
    let (_, e) = estimate_json(&model, &holdout, &dir.join("est.csv"));
    assert_near_trim_limits(&e);
}
