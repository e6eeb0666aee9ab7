//! Issue 18, item 3, through the command line: a flight with no air data at all (made with
//! `convert --drop airspeed_mps,alpha_rad,beta_rad` from the JSBSim Cessna's flight in a
//! 5 m/s north wind) identifies from GPS velocity and attitude less a steady wind, says which
//! wind, and its model predicts the holdout within 1.2x the Theil U of the model identified
//! with the air data.

mod common;
use common::{aerofit, convert_dropping, root, stderr, temp_dir, validate_theil_u};

use std::path::Path;

fn s(p: &Path) -> &str {
    p.to_str().expect("utf-8 path")
}

/// Each output's Theil U of `model` on `holdout` (`validate --json`), by name.
fn theil(model: &Path, holdout: &Path) -> Vec<(String, f64)> {
    validate_theil_u(model, holdout, &[])
}

#[test]
fn issue_18_a_flight_without_air_data_identifies_in_a_steady_wind() {
    let dir = temp_dir("no-air-data");
    let jsbsim = root().join("flights/jsbsim");
    let flight = jsbsim.join("c172p_v50_mixed_wind5N.parquet");
    let holdout = jsbsim.join("c172p_v50_holdout.parquet");
    let without = dir.join("no_air_data.parquet");
    convert_dropping(&flight, &without, "airspeed_mps,alpha_rad,beta_rad");
    let (with_model, without_model) = (dir.join("with.json"), dir.join("without.json"));
    let out = aerofit(&["identify", s(&flight), "-o", s(&with_model)]);
    assert!(out.status.success(), "{}", stderr(&out));
    let out = aerofit(&["identify", s(&without), "-o", s(&without_model)]);
    assert!(out.status.success(), "{}", stderr(&out));
    // The wind is 5 m/s from the north: the air mass moves south, w_n = -5.
    let said = stderr(&out);
    let wind_n = said
        .split("steady wind of ")
        .nth(1)
        .and_then(|t| t.split(" m/s north").next())
        .and_then(|t| t.trim().parse::<f64>().ok())
        .unwrap_or_else(|| panic!("the output names the wind: {said}"));
    assert!((wind_n + 5.0).abs() < 0.25, "north wind {wind_n} m/s");
    let (with, without) = (
        theil(&with_model, &holdout),
        theil(&without_model, &holdout),
    );
    assert_eq!(
        with.len(),
        11,
        "both axes' states and accelerometers, the outputs they were fitted to"
    );
    for ((name, a), (_, b)) in with.iter().zip(&without) {
        assert!(
            *b <= 1.2 * a,
            "{name}: Theil U {b:.3} without air data, {a:.3} with them"
        );
    }
    std::fs::remove_dir_all(&dir).ok();
}
