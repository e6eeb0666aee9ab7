//! Helpers every CLI test file shares: the binary, the repository root, a temporary folder.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// Runs the `aerofit` binary with `args`.
pub fn aerofit(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_aerofit"))
        .args(args)
        .output()
        .expect("the aerofit binary runs")
}

/// The repository root.
pub fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// A fresh folder under the system's temporary folder for test `name`.
pub fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("aerofit-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    dir
}

/// A command's stderr as text.
pub fn stderr(out: &Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

/// `aerofit estimate --model MODEL FLIGHT -o CSV --json`, which must succeed: its output (for
/// the stderr) and the `--json` report.
pub fn estimate_json(model: &Path, flight: &Path, csv: &Path) -> (Output, serde_json::Value) {
    estimate_json_with(model, flight, csv, &[])
}

/// [`estimate_json`] with `extra` options.
pub fn estimate_json_with(
    model: &Path,
    flight: &Path,
    csv: &Path,
    extra: &[&str],
) -> (Output, serde_json::Value) {
    let text = |p: &Path| p.to_str().expect("utf-8 path").to_owned();
    let (model, flight, csv) = (text(model), text(flight), text(csv));
    let mut args = vec!["estimate", "--model", &model, &flight, "-o", &csv, "--json"];
    args.extend_from_slice(extra);
    let out = aerofit(&args);
    assert!(out.status.success(), "{}", stderr(&out));
    let report = serde_json::from_slice(&out.stdout).expect("the --json report");
    (out, report)
}

/// `aerofit validate --model MODEL FLIGHT --json` with `extra` options, which must succeed:
/// each output's Theil U on the flight, by name, in the report's order.
pub fn validate_theil_u(model: &Path, flight: &Path, extra: &[&str]) -> Vec<(String, f64)> {
    let text = |p: &Path| p.to_str().expect("utf-8 path").to_owned();
    let (model, flight) = (text(model), text(flight));
    let mut args = vec!["validate", "--model", &model, &flight, "--json"];
    args.extend_from_slice(extra);
    let out = aerofit(&args);
    assert!(out.status.success(), "{}", stderr(&out));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("the --json report");
    v["flights"][0]["outputs"]
        .as_object()
        .expect("outputs")
        .iter()
        .map(|(name, m)| (name.clone(), m["theil_u"].as_f64().expect("theil_u")))
        .collect()
}

/// Issue 4's limits near trim against an `estimate --json` report: RMS V 0.5 m/s, alpha
/// 0.5 deg, beta 1.0 deg, each inside the filter's 3 sigma 99% of the time or more.
pub fn assert_near_trim_limits(report: &serde_json::Value) {
    for (key, limit) in [
        ("airspeed_mps", 0.5),
        ("alpha_rad", 0.5f64.to_radians()),
        ("beta_rad", 1.0f64.to_radians()),
    ] {
        let rms = report[key]["rms"].as_f64().expect("rms");
        let inside = report[key]["inside_3sigma"].as_f64().expect("inside");
        assert!(rms <= limit, "{key}: RMS {rms} > {limit}");
        assert!(inside >= 0.99, "{key}: {inside} inside 3 sigma");
    }
}

/// `aerofit convert FROM -o TO --drop COLUMNS`, which must succeed: the flight as it would be
/// without those sensors.
pub fn convert_dropping(from: &Path, to: &Path, columns: &str) {
    let text = |p: &Path| p.to_str().expect("utf-8 path").to_owned();
    let out = aerofit(&["convert", &text(from), "-o", &text(to), "--drop", columns]);
    assert!(out.status.success(), "{}", stderr(&out));
}
