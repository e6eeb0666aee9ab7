//! Issue 19, item 3, through the command line: a log of GPS position alone estimates with
//! the cascaded filter and says so; the single filter, whose only aiding is GPS velocity,
//! refuses it with a bad-input exit.

mod common;
use common::{aerofit, convert_dropping, estimate_json, root, stderr, temp_dir};

use std::path::Path;

fn s(p: &Path) -> &str {
    p.to_str().expect("utf-8 path")
}

#[test]
fn issue_19_gps_position_alone_estimates_and_says_so() {
    let dir = temp_dir("gps-position");
    let flight = dir.join("position_only.parquet");
    convert_dropping(
        &root().join("flights/us120_v19_turns.parquet"),
        &flight,
        "gps_vn_mps,gps_ve_mps,gps_vd_mps",
    );
    let model = root().join("models/ultrastick120_v19.json");
    let (out, e) = estimate_json(&model, &flight, &dir.join("est.csv"));
    assert!(
        stderr(&out).contains("GPS without velocity"),
        "{}",
        stderr(&out)
    );
    let fixes = e["gps_fixes"].as_u64().expect("fixes");
    assert!(fixes > 100 && e["gps_position_only_fixes"].as_u64() == Some(fixes));
    // Against the simulator's truth, inside the filter's own bounds.
    for key in ["airspeed_mps", "alpha_rad", "beta_rad"] {
        let inside = e[key]["inside_3sigma"].as_f64().expect("inside");
        assert!(inside >= 0.99, "{key}: {inside} inside 3 sigma");
    }

    let out = aerofit(&[
        "estimate",
        "--model",
        s(&model),
        s(&flight),
        "-o",
        s(&dir.join("single.csv")),
        "--architecture",
        "single",
    ]);
    assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
    assert!(
        stderr(&out).contains("single filter needs GPS velocity"),
        "{}",
        stderr(&out)
    );
    assert!(!dir.join("single.csv").exists(), "no partial output");
}

/// Issue 19: `--json` compares against whichever air-data columns a flight has. A record from
/// an air-data computer without a sideslip vane (and no simulator truth) gets airspeed and
/// alpha statistics against it, and no beta ones.
#[test]
fn issue_19_json_compares_against_the_air_data_columns_there_are() {
    let dir = temp_dir("adc-reference");
    let flight = dir.join("adc.parquet");
    convert_dropping(
        &root().join("flights/us120_v19_holdout.parquet"),
        &flight,
        "truth_airspeed_mps,truth_alpha_rad,truth_beta_rad,beta_rad",
    );
    let (_, e) = estimate_json(
        &root().join("models/ultrastick120_v19.json"),
        &flight,
        &dir.join("est.csv"),
    );
    assert_eq!(e["reference"], "air data");
    assert!(e.get("beta_rad").is_none(), "no beta reference: {e}");
    for key in ["airspeed_mps", "alpha_rad"] {
        let n = e[key]["samples"].as_u64().expect("samples");
        let rms = e[key]["rms"].as_f64().expect("rms");
        assert!(n > 1000 && rms.is_finite(), "{key}: {n} samples, RMS {rms}");
    }
}
