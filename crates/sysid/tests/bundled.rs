//! Identification on the bundled simulator flights against the simulator's own
//! linearisation, and validation on the holdouts.

mod common;
use common::{bundled as flight, identify_defaults, level_flight_linearisation};

use aerofit_flightsim::{TrimSpec, airframes, linear_model, trim};
use aerofit_model::Axis;
use aerofit_sysid::{IdentifyConfig, Silent, identify_axis, validate_axis};

fn check(aircraft: &str, v: f64, id: &str, holdout: &str) {
    let truth = level_flight_linearisation(aircraft, v);
    let id_log = flight(id);
    let hold_log = flight(holdout);
    // The default identification: accelerometers as outputs, the kinematics of higher
    // likelihood (for every axis at once).
    for fit in &identify_defaults(&id_log) {
        let axis = fit.axis;
        let cfg = IdentifyConfig {
            kinematics: fit.kinematics,
            ..IdentifyConfig::default()
        };
        let t = truth.axis(axis).expect("truth axis");
        let (a_true, b_true) = (t.a_matrix(), t.b_matrix());
        eprintln!(
            "{aircraft} {axis:?}: {} maneuvers, {} iterations, metrics {:?}",
            fit.windows.len(),
            fit.oe.iterations,
            fit.metrics
                .iter()
                .map(|m| (m.name.clone(), m.theil_u))
                .collect::<Vec<_>>()
        );
        let mut checked = 0;
        for (i, j) in fit.structure.free_a.iter().copied() {
            let (est, sd, tr) = (fit.a[(i, j)], fit.a_std[(i, j)], a_true[(i, j)]);
            eprintln!("  A[{i},{j}] {est:+.4} +- {sd:.4}  truth {tr:+.4}");
            if sd < 0.03 * est.abs() {
                checked += 1;
                assert!(
                    (est - tr).abs() <= 0.10 * tr.abs(),
                    "{aircraft} {axis:?} A[{i},{j}] = {est} +- {sd}, linearisation {tr}"
                );
            }
        }
        for (i, j) in fit.structure.free_b.iter().copied() {
            let (est, sd, tr) = (fit.b[(i, j)], fit.b_std[(i, j)], b_true[(i, j)]);
            eprintln!("  B[{i},{j}] {est:+.4e} +- {sd:.4e}  truth {tr:+.4e}");
            if sd < 0.03 * est.abs() {
                checked += 1;
                assert!(
                    (est - tr).abs() <= 0.10 * tr.abs(),
                    "{aircraft} {axis:?} B[{i},{j}] = {est} +- {sd}, linearisation {tr}"
                );
            }
        }
        // The criterion must test something: with the coloured-residual standard errors at
        // least the dominant derivatives (M_w, M_de; L_p, L_da, N_dr, ...) are under 3%.
        assert!(
            checked >= 2,
            "{aircraft} {axis:?}: only {checked} well-determined derivatives"
        );
        assert!(
            fit.oe.iterations <= 15,
            "{aircraft} {axis:?}: {} iterations",
            fit.oe.iterations
        );
        // Holdout: Theil U <= 0.25 per output, with the identified model written as a file axis.
        let model_axis = fit.axis_model();
        let trim_of = |name: &str| fit.trim_value(name);
        let metrics = validate_axis(axis, &model_axis, &trim_of, &hold_log, &cfg)
            .unwrap_or_else(|e| panic!("{e}"));
        for m in &metrics {
            eprintln!("  holdout {}: U {:.3} R2 {:.3}", m.name, m.theil_u, m.r2);
            assert!(
                m.theil_u <= 0.25,
                "{aircraft} {axis:?} holdout {}: Theil U {}",
                m.name,
                m.theil_u
            );
        }
    }
}

#[test]
fn ultrastick_19_matches_linearisation_and_predicts_holdout() {
    check(
        "ultrastick120",
        19.0,
        "us120_v19_id.parquet",
        "us120_v19_holdout.parquet",
    );
}

#[test]
fn c172_45_matches_linearisation_and_predicts_holdout() {
    check(
        "c172",
        45.0,
        "c172_v45_id.parquet",
        "c172_v45_holdout.parquet",
    );
}

/// With the accelerometers as extra outputs the force-row derivatives sharpen: the X-row
/// standard errors fall and the estimates stay within 3 sigma (corrected) of the
/// simulator's linearisation.
#[test]
fn accelerometer_outputs_sharpen_force_derivatives() {
    let airframe = airframes::ultrastick120();
    let point = trim(
        &airframe,
        &TrimSpec {
            airspeed_mps: 19.0,
            bank_rad: 0.0,
            gamma_rad: 0.0,
            altitude_m: 300.0,
        },
    )
    .expect("trims");
    let truth = linear_model(&airframe, &point);
    let t = truth.longitudinal.expect("lon");
    let log = flight("us120_v19_id.parquet");
    let plain = identify_axis(
        Axis::Longitudinal,
        std::slice::from_ref(&log),
        &IdentifyConfig {
            accel_outputs: aerofit_sysid::AccelOutputs::Off,
            ..IdentifyConfig::default()
        },
        &mut Silent,
    )
    .expect("plain");
    let cfg = IdentifyConfig {
        accel_outputs: aerofit_sysid::AccelOutputs::On,
        ..IdentifyConfig::default()
    };
    let with_acc = identify_axis(
        Axis::Longitudinal,
        std::slice::from_ref(&log),
        &cfg,
        &mut Silent,
    )
    .expect("with accelerometers");
    assert_eq!(with_acc.metrics.len(), 6, "u, w, q, theta, a_x, a_z");
    for (i, j, label) in [(0, 0, "X_u"), (0, 1, "X_w"), (1, 0, "Z_u")] {
        let (s_plain, s_acc) = (plain.a_std[(i, j)], with_acc.a_std[(i, j)]);
        eprintln!(
            "{label}: plain {:.4} +- {s_plain:.4}, with accel {:.4} +- {s_acc:.4}, truth {:.4}",
            plain.a[(i, j)],
            with_acc.a[(i, j)],
            t.a[i][j]
        );
        assert!(
            s_acc < s_plain,
            "{label}: standard error {s_acc} not below {s_plain}"
        );
        assert!(
            (with_acc.a[(i, j)] - t.a[i][j]).abs() <= 3.0 * s_acc,
            "{label} = {} +- {s_acc}, linearisation {}",
            with_acc.a[(i, j)],
            t.a[i][j]
        );
    }
    let (s_plain, s_acc) = (plain.b_std[(1, 0)], with_acc.b_std[(1, 0)]);
    eprintln!(
        "Z_de: plain {:.3} +- {s_plain:.3}, with accel {:.3} +- {s_acc:.3}, truth {:.3}",
        plain.b[(1, 0)],
        with_acc.b[(1, 0)],
        t.b[1][0]
    );
    assert!(s_acc < s_plain);
}

/// Several flights near one trim are fitted together, each maneuver with its own initial
/// state and bias: two Ultra Stick 19 m/s flights with different inputs give more
/// maneuvers and smaller standard errors than either alone.
#[test]
fn two_flights_at_one_trim_fit_together() {
    let a = flight("us120_v19_id.parquet");
    let b = flight("us120_v19_holdout.parquet");
    let cfg = IdentifyConfig::default();
    let one = identify_axis(Axis::Lateral, std::slice::from_ref(&a), &cfg, &mut Silent)
        .expect("one flight");
    let both = identify_axis(Axis::Lateral, &[a, b], &cfg, &mut Silent).expect("two flights");
    assert!(both.windows.len() > one.windows.len());
    assert!(
        both.windows.iter().any(|w| w.0 == 1),
        "maneuvers come from the second flight too"
    );
    // L_da (p row, aileron) is sharper with twice the data.
    assert!(
        both.b_std[(1, 0)] < one.b_std[(1, 0)],
        "{} vs {}",
        both.b_std[(1, 0)],
        one.b_std[(1, 0)]
    );
}
