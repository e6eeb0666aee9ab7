//! Identification failure modes (issue 7): each a specific message and exit 1, or a usable
//! model whose warnings say what is weak; never NaN in a written model.

mod common;
use common::{aerofit, root};

use std::path::{Path, PathBuf};
use std::process::Output;

/// The bundled 19 m/s identification flight with `edit` applied to its columns, written to
/// `dir/name`.
fn edited(dir: &Path, name: &str, edit: impl Fn(&str, &mut Vec<f64>)) -> PathBuf {
    let log =
        aerofit_flightlog::read(&root().join("flights/us120_v19_id.parquet")).expect("bundled");
    let mut out = aerofit_flightlog::FlightLog::new(log.time_s().to_vec()).expect("time");
    for column in log.column_names() {
        if column == "time_s" {
            continue;
        }
        let mut values = log.column(column).expect("column").to_vec();
        edit(column, &mut values);
        out.push_column(column, values).expect("fits");
    }
    let path = dir.join(name);
    aerofit_flightlog::write(&out, &path).expect("writes");
    path
}

fn identify(flight: &Path, model: &Path) -> Output {
    aerofit(&[
        "identify",
        flight.to_str().expect("utf-8"),
        "-o",
        model.to_str().expect("utf-8"),
        "--axes",
        "lat",
    ])
}

#[test]
fn inputs_moved_together_and_inputs_not_moved_are_named() {
    let dir = std::env::temp_dir().join(format!("aerofit-idfail-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("dir");
    let model = dir.join("m.json");
    // Rudder slaved to the aileron (an interconnect left on).
    let log =
        aerofit_flightlog::read(&root().join("flights/us120_v19_id.parquet")).expect("bundled");
    let aileron = log.column("aileron_rad").expect("aileron").to_vec();
    let (a0, r0) = (aileron[0], log.column("rudder_rad").expect("rudder")[0]);
    let slaved = edited(&dir, "slaved.parquet", |name, v| {
        if name == "rudder_rad" {
            for (x, a) in v.iter_mut().zip(&aileron) {
                *x = r0 + 0.6 * (a - a0);
            }
        }
    });
    let out = identify(&slaved, &model);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(
        err.contains("aileron_rad and rudder_rad moved together"),
        "{err}"
    );
    assert!(!model.exists());
    // The rudder never moved (held at trim, with its sensor noise).
    let held = edited(&dir, "held.parquet", |name, v| {
        if name == "rudder_rad" {
            for (k, x) in v.iter_mut().enumerate() {
                *x = r0 + 1e-4 * ((k * 7919) % 13) as f64 / 13.0;
            }
        }
    });
    let out = identify(&held, &model);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(
        err.contains("rudder_rad has") && err.contains("a doublet"),
        "{err}"
    );
    assert!(!model.exists());
    std::fs::remove_dir_all(&dir).ok();
}

/// Outputs buried in noise: either refused with the reason, or a model that loads, holds no
/// NaN, and whose standard errors say how little it knows.
#[test]
fn data_too_noisy_to_identify_never_give_a_silent_model() {
    let dir = std::env::temp_dir().join(format!("aerofit-idnoise-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("dir");
    let model = dir.join("m.json");
    let noisy = edited(&dir, "noisy.parquet", |name, v| {
        let scale = match name {
            "beta_rad" => 0.2,
            "gyro_x_radps" | "gyro_z_radps" => 1.0,
            "phi_rad" => 0.3,
            _ => return,
        };
        for (k, x) in v.iter_mut().enumerate() {
            // A deterministic pseudo-random sequence in [-1, 1].
            let r = (((k as u64)
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1_442_695_040_888_963_407)
                >> 33) as f64
                / (1u64 << 31) as f64)
                - 1.0;
            *x += scale * r;
        }
    });
    let out = identify(&noisy, &model);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!err.contains("panicked"), "{err}");
    match out.status.code() {
        Some(1) => {
            assert!(!model.exists());
            assert!(
                err.contains("cannot identify")
                    || err.contains("no convergence")
                    || err.contains("diverges"),
                "{err}"
            );
        }
        Some(0) => {
            let text = std::fs::read_to_string(&model).expect("written");
            assert!(!text.contains("NaN") && !text.contains("inf"), "{text}");
            let m = aerofit_model::LinearModel::from_json_str(&text, "noisy").expect("valid");
            let lat = m.lateral.expect("lateral");
            // What it claims is honest: L_da (B[p, aileron]) within 3 of its standard errors
            // of the value the clean flight gives, and less certain than there.
            let clean_text = std::fs::read_to_string(root().join("models/ultrastick120_v19.json"))
                .expect("bundled");
            let clean =
                aerofit_model::LinearModel::from_json_str(&clean_text, "clean").expect("valid");
            let clean_lat = clean.lateral.expect("lateral");
            let (l_da, std) = (lat.b[1][0], lat.b_std.expect("std")[1][0]);
            let (l_clean, std_clean) = (clean_lat.b[1][0], clean_lat.b_std.expect("std")[1][0]);
            assert!(
                (l_da - l_clean).abs() < 3.0 * std,
                "L_da {l_da} +- {std} vs {l_clean}"
            );
            assert!(
                std > std_clean,
                "noisier data, smaller standard error: {std} vs {std_clean}"
            );
        }
        other => panic!("exit {other:?}: {err}"),
    }
    std::fs::remove_dir_all(&dir).ok();
}
