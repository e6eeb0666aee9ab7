//! `estimate` finds the air from the data by default (`--turbulence auto`, issue 19, item 1),
//! through the CLI. On the bundled holdout in light turbulence with a 5 m/s wind, told
//! nothing of it, the light mode leads, the near-trim limits hold (the calm preset there:
//! RMS alpha 2.4 deg, 31% inside 3 sigma), and each row's mode probabilities are in the CSV
//! and sum to 1; with the air fixed the columns are empty and `air_mass` is null. The model
//! is the thesis-form one (`identify --accel-outputs off --kinematics linear`): with the
//! default identification's model the same run gives 0.51 m/s of airspeed error, just over
//! the line (the crate README of `aerofit-airdata`).

mod common;

use common::{aerofit, assert_near_trim_limits, estimate_json_with, root, stderr, temp_dir};
use std::path::PathBuf;
use std::sync::OnceLock;

const PROBABILITY_COLUMNS: [&str; 3] = [
    "air_calm_probability",
    "air_light_probability",
    "air_moderate_probability",
];

/// Runs `estimate --json` with `extra` options on the bundled turbulent holdout; the report
/// and the CSV's probability cells, row by row.
fn estimate(label: &str, extra: &[&str]) -> (serde_json::Value, Vec<[String; 3]>, String) {
    let dir = temp_dir(&format!("air_mass_{label}"));
    let csv = dir.join("estimate.csv");
    let model = thesis_form_model();
    let flight = root().join("flights/us120_v19_mixed_wind5_turb.parquet");
    let (out, report) = estimate_json_with(model, &flight, &csv, extra);
    let text = std::fs::read_to_string(&csv).expect("the CSV");
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().expect("a header").split(',').collect();
    let at = PROBABILITY_COLUMNS.map(|name| {
        header
            .iter()
            .position(|h| *h == name)
            .unwrap_or_else(|| panic!("no column {name}"))
    });
    let cells = lines
        .map(|line| {
            let cells: Vec<&str> = line.split(',').collect();
            at.map(|k| cells[k].to_owned())
        })
        .collect();
    (report, cells, stderr(&out))
}

/// The thesis-form model of the bundled 19 m/s identification flight, identified once.
fn thesis_form_model() -> &'static PathBuf {
    static MODEL: OnceLock<PathBuf> = OnceLock::new();
    MODEL.get_or_init(|| {
        let path = temp_dir("air_mass_model").join("us120_v19_thesis_form.json");
        let flight = root().join("flights/us120_v19_id.parquet");
        let text = |p: &std::path::Path| p.to_str().expect("utf-8 path").to_owned();
        let out = aerofit(&[
            "identify",
            &text(&flight),
            "-o",
            &text(&path),
            "--accel-outputs",
            "off",
            "--kinematics",
            "linear",
        ]);
        assert!(out.status.success(), "{}", stderr(&out));
        path
    })
}

#[test]
fn the_default_finds_light_turbulence_and_meets_the_limits() {
    let (report, cells, said) = estimate("default", &[]);
    assert_near_trim_limits(&report);
    let light = report["air_mass"]["modes"]["light"]["most_likely_share"]
        .as_f64()
        .expect("air_mass.modes.light");
    assert!(light > 0.5, "light most likely in {light} of rows");
    assert!(said.contains("air: most likely"), "{said}");
    assert!(cells.len() > 5000);
    for row in &cells {
        let sum: f64 = row
            .iter()
            .map(|c| c.parse::<f64>().expect("a probability"))
            .sum();
        assert!((sum - 1.0).abs() < 1e-9, "{row:?}");
    }
    let (report, cells, _) = estimate("light", &["--turbulence", "light"]);
    assert!(report["air_mass"].is_null(), "{}", report["air_mass"]);
    assert!(cells.iter().all(|row| row.iter().all(String::is_empty)));
}
