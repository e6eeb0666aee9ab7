//! Issue 18, item 4, through the command line: a flight whose air data come from a boom
//! ahead of the CG and whose accelerometer sits off it. With the positions (in the sidecar,
//! or given by `--sensor-positions`) `identify` brings the readings to the CG and finds the
//! model of the same flight read at the CG; without them it does not.

mod common;
use common::{aerofit, assert_near_trim_limits, estimate_json, root, stderr, temp_dir};

use aerofit_flightlog::{FlightLog, columns as col};
use std::path::Path;

fn s(p: &Path) -> &str {
    p.to_str().expect("utf-8 path")
}

/// A boom 1 m ahead of the CG and 0.1 m above it; the accelerometer 0.3 m behind, 0.1 m to
/// the right.
const BOOM_M: [f64; 3] = [1.0, 0.0, -0.1];
const ACCEL_M: [f64; 3] = [-0.3, 0.1, 0.0];

fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

/// The bundled flight as a boom at [`BOOM_M`] and an accelerometer at [`ACCEL_M`] would
/// have read it: its CG readings (noise and all) moved by the simulator's true rates.
fn from_offset_sensors(log: &FlightLog) -> FlightLog {
    let mut out = log.clone();
    let column = |name: &str| log.column(name).expect("column").to_vec();
    let omega = [
        column(col::TRUTH_P),
        column(col::TRUTH_Q),
        column(col::TRUTH_R),
    ];
    let t = log.time_s();
    let n = log.len();
    let w = |k: usize| [omega[0][k], omega[1][k], omega[2][k]];
    let w_dot = |k: usize| {
        let (lo, hi) = (k.saturating_sub(1), (k + 1).min(n - 1));
        std::array::from_fn::<f64, 3, _>(|i| (omega[i][hi] - omega[i][lo]) / (t[hi] - t[lo]))
    };
    let (v, alpha, beta) = (column(col::AIRSPEED), column(col::ALPHA), column(col::BETA));
    let (mut v_s, mut a_s, mut b_s) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
    for k in 0..n {
        let lever = cross(w(k), BOOM_M);
        let u = [
            v[k] * alpha[k].cos() * beta[k].cos() + lever[0],
            v[k] * beta[k].sin() + lever[1],
            v[k] * alpha[k].sin() * beta[k].cos() + lever[2],
        ];
        v_s[k] = (u[0] * u[0] + u[1] * u[1] + u[2] * u[2]).sqrt();
        a_s[k] = u[2].atan2(u[0]);
        b_s[k] = (u[1] / v_s[k]).asin();
    }
    for (name, values) in [(col::AIRSPEED, v_s), (col::ALPHA, a_s), (col::BETA, b_s)] {
        out.replace_column(name, values).expect("replaced");
    }
    for (i, name) in [col::ACCEL_X, col::ACCEL_Y, col::ACCEL_Z]
        .iter()
        .enumerate()
    {
        let a = column(name);
        let moved = (0..n)
            .map(|k| a[k] + cross(w_dot(k), ACCEL_M)[i] + cross(w(k), cross(w(k), ACCEL_M))[i])
            .collect();
        out.replace_column(name, moved).expect("replaced");
    }
    out
}

fn with_sensor_positions(mut log: FlightLog, positions: Option<serde_json::Value>) -> FlightLog {
    let mut meta = log.meta().cloned().unwrap_or_default();
    meta.sensors = positions;
    log.set_meta(meta);
    log
}

/// The longitudinal entries (value, sigma) of a model file, by name.
fn entries(model: &Path) -> Vec<(String, f64, f64)> {
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(model).expect("model")).expect("json");
    let lon = &v["longitudinal"];
    let states: Vec<String> = serde_json::from_value(lon["states"].clone()).expect("states");
    let inputs: Vec<String> = serde_json::from_value(lon["inputs"].clone()).expect("inputs");
    let mut out = Vec::new();
    for (m, m_std, columns) in [("a", "a_std", &states), ("b", "b_std", &inputs)] {
        for (i, row) in states.iter().enumerate() {
            for (j, c) in columns.iter().enumerate() {
                let sd = lon[m_std][i][j].as_f64().expect("std");
                if sd > 0.0 {
                    out.push((
                        format!("{}[{row},{c}]", m.to_uppercase()),
                        lon[m][i][j].as_f64().expect("entry"),
                        sd,
                    ));
                }
            }
        }
    }
    out
}

#[test]
fn issue_18_sensors_away_from_the_cg_are_corrected_when_their_positions_are_given() {
    let dir = temp_dir("sensor-positions");
    let original = aerofit_flightlog::read(&root().join("flights/us120_v19_id.parquet"))
        .expect("bundled flight");
    let offset = from_offset_sensors(&original);
    let positions = serde_json::json!({
        "air_data_position_m": BOOM_M,
        "accel_position_m": ACCEL_M,
    });
    let files = [
        ("at_cg", with_sensor_positions(original.clone(), None)),
        (
            "placed",
            with_sensor_positions(offset.clone(), Some(positions.clone())),
        ),
        ("unplaced", with_sensor_positions(offset, None)),
    ];
    let mut models = Vec::new();
    for (name, log) in &files {
        let flight = dir.join(format!("{name}.parquet"));
        aerofit_flightlog::write(log, &flight).expect("written");
        let model = dir.join(format!("{name}.json"));
        let out = aerofit(&[
            "identify",
            s(&flight),
            "-o",
            s(&model),
            "--axes",
            "lon",
            "--accel-outputs",
        ]);
        assert!(out.status.success(), "{name}: {}", stderr(&out));
        let said = stderr(&out);
        if *name == "placed" {
            assert!(
                said.contains("(sidecar): air data at [1.000, 0.000, -0.100] m"),
                "{said}"
            );
        } else {
            assert!(said.contains("none given"), "{said}");
        }
        models.push(entries(&model));
    }
    // The same offset flight with the positions on the command line instead.
    let positions_file = dir.join("positions.json");
    std::fs::write(&positions_file, positions.to_string()).expect("written");
    let given = dir.join("given.json");
    let out = aerofit(&[
        "identify",
        s(&dir.join("unplaced.parquet")),
        "-o",
        s(&given),
        "--axes",
        "lon",
        "--accel-outputs",
        "--sensor-positions",
        s(&positions_file),
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    assert_eq!(entries(&given), models[1], "flag and sidecar alike");

    let (at_cg, placed, unplaced) = (&models[0], &models[1], &models[2]);
    let names = |m: &[(String, f64, f64)]| m.iter().map(|e| e.0.clone()).collect::<Vec<_>>();
    assert_eq!(names(at_cg), names(placed), "the same free entries");
    assert_eq!(names(at_cg), names(unplaced), "the same free entries");
    let mut off_without = 0;
    for ((name, x, sd), ((_, y, _), (_, z, _))) in at_cg.iter().zip(placed.iter().zip(unplaced)) {
        eprintln!("{name}: at the CG {x:+.4} +- {sd:.4}, placed {y:+.4}, unplaced {z:+.4}");
        assert!(
            (y - x).abs() <= 2.0 * sd,
            "{name}: {y:+.4} with the positions, {x:+.4} +- {sd:.4} read at the CG"
        );
        off_without += usize::from((z - x).abs() > 3.0 * sd);
    }
    assert!(
        off_without > 0,
        "without the positions some entry should leave 3 sigma of the CG fit"
    );
}

/// `estimate` brings the accelerometer to the CG too: on the holdout read by the offset
/// sensors, with the positions in the sidecar, the estimate meets issue 4's near-trim limits
/// against the simulator's truth, inside its bounds.
#[test]
fn issue_18_estimate_takes_the_accelerometer_to_the_cg() {
    let dir = temp_dir("sensor-positions-estimate");
    let original = aerofit_flightlog::read(&root().join("flights/us120_v19_holdout.parquet"))
        .expect("bundled flight");
    let positions = serde_json::json!({
        "air_data_position_m": BOOM_M,
        "accel_position_m": ACCEL_M,
    });
    let flight = dir.join("placed.parquet");
    aerofit_flightlog::write(
        &with_sensor_positions(from_offset_sensors(&original), Some(positions)),
        &flight,
    )
    .expect("written");
    let (out, e) = estimate_json(
        &root().join("models/ultrastick120_v19.json"),
        &flight,
        &dir.join("est.csv"),
    );
    assert!(
        stderr(&out).contains("sensor positions (sidecar)"),
        "{}",
        stderr(&out)
    );
    assert_near_trim_limits(&e);
}
