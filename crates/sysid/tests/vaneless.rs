//! Issue 18, item 1: the lateral axis identified without a sideslip vane (v unmeasured, a_y
//! carrying it) against the same flights' fit with the vane, on our own flights and on the
//! JSBSim ones.

use aerofit_model::Axis;
use aerofit_sysid::{AxisFit, IdentifyConfig, Silent, identify_axes, validate_axis};
use std::path::PathBuf;

fn bundled(name: &str) -> aerofit_flightlog::FlightLog {
    let path = aerofit_testkit::bundled_flights_dir().join(name);
    let mut log = aerofit_flightlog::read(&path).unwrap_or_else(|e| panic!("{e}"));
    log.set_source(PathBuf::from(name));
    log
}

fn jsbsim(name: &str) -> aerofit_flightlog::FlightLog {
    let mut log = aerofit_flightlog::read(&aerofit_testkit::jsbsim_flight(name))
        .unwrap_or_else(|e| panic!("{e}"));
    log.set_source(PathBuf::from(name));
    log
}

fn without_beta(log: &aerofit_flightlog::FlightLog) -> aerofit_flightlog::FlightLog {
    let mut log = log.clone();
    log.remove_column(aerofit_flightlog::columns::BETA)
        .expect("the flight has a beta vane");
    log
}

fn lateral(log: &aerofit_flightlog::FlightLog, cfg: &IdentifyConfig) -> AxisFit {
    identify_axes(
        std::slice::from_ref(log),
        &[Axis::Lateral],
        cfg,
        &mut |_| Box::new(Silent),
    )
    .unwrap_or_else(|e| panic!("{e:?}"))
    .remove(0)
}

/// Every free entry the with-vane fit determines to 10% or better, against the vaneless
/// fit: returns (entry, with-vane value, sigma, vaneless value, its sigma) of each.
fn compared(with: &AxisFit, without: &AxisFit) -> Vec<(String, f64, f64, f64, f64)> {
    let s = &with.structure;
    let mut out = Vec::new();
    let a = s.free_a.iter().map(|&(i, j)| {
        (
            format!("A[{},{}]", s.states[i], s.states[j]),
            (with.a[(i, j)], with.a_std[(i, j)]),
            (without.a[(i, j)], without.a_std[(i, j)]),
        )
    });
    let b = s.free_b.iter().map(|&(i, j)| {
        (
            format!("B[{},{}]", s.states[i], s.inputs[j]),
            (with.b[(i, j)], with.b_std[(i, j)]),
            (without.b[(i, j)], without.b_std[(i, j)]),
        )
    });
    for (name, (x, sd), (y, sd_y)) in a.chain(b) {
        if sd <= 0.1 * x.abs() {
            out.push((name, x, sd, y, sd_y));
        }
    }
    out
}

/// The vaneless lateral fit of `id` against the with-vane one. The reference fit uses the
/// lateral accelerometer too (`accel_outputs`), so the two differ by the vane alone; the
/// default with-vane fit, without a_y, determines the side-force row's A[v, r] (Y_r - u0) to
/// 0.85 m/s where a_y sets it to 0.07, and would be the coarser reference.
///
/// Every entry the reference determines to 10% or better lies within 2 of its sigma; on the
/// holdout (with its vane) the vaneless model predicts p, r, phi with a Theil U at most 1.2x
/// the reference model's; and validated on the holdout without its vane too, inside the
/// field's 0.3.
fn check(id: &aerofit_flightlog::FlightLog, holdout: &aerofit_flightlog::FlightLog) -> AxisFit {
    let cfg = IdentifyConfig::default();
    let with = lateral(
        id,
        &IdentifyConfig {
            accel_outputs: true,
            ..cfg.clone()
        },
    );
    let without = lateral(&without_beta(id), &cfg);
    let label = id
        .source()
        .map(|p| p.display().to_string())
        .unwrap_or_default();
    assert!(
        without.structure.unmeasured == vec![0]
            && without.metrics.iter().all(|m| m.name != "v_mps")
            && without.metrics.iter().any(|m| m.name == "accel_y_mps2"),
        "{label}: the vaneless fit is to p, r, phi and a_y"
    );
    assert!(
        without
            .warnings
            .iter()
            .any(|w| w.contains("no sideslip vane")),
        "{label}: the output says there is no vane"
    );
    let entries = compared(&with, &without);
    assert!(
        entries.len() >= 6,
        "{label}: only {} well-determined entries",
        entries.len()
    );
    for (name, x, sd, y, sd_y) in &entries {
        eprintln!("{label} {name}: with vane {x:+.4} +- {sd:.4}, without {y:+.4} +- {sd_y:.4}");
        assert!(
            (y - x).abs() <= 2.0 * sd,
            "{label} {name}: without the vane {y:+.4}, with it {x:+.4} +- {sd:.4}"
        );
    }
    let theil = |fit: &AxisFit, log: &aerofit_flightlog::FlightLog| {
        let model = fit.axis_model();
        let trim_of = |name: &str| fit.trim_value(name);
        let metrics = validate_axis(Axis::Lateral, &model, &trim_of, log, &cfg)
            .unwrap_or_else(|e| panic!("{label}: {e}"));
        ["p_radps", "r_radps", "phi_rad"].map(|name| {
            metrics
                .iter()
                .find(|m| m.name == name)
                .map(|m| m.theil_u)
                .expect("a measured output")
        })
    };
    let with_u = theil(&with, holdout);
    let without_u = theil(&without, holdout);
    let blind_u = theil(&without, &without_beta(holdout));
    for (k, name) in ["p", "r", "phi"].iter().enumerate() {
        eprintln!(
            "{label} holdout {name}: Theil U {:.3} with the vane, {:.3} without ({:.3} on the holdout without its vane)",
            with_u[k], without_u[k], blind_u[k]
        );
        assert!(
            without_u[k] <= 1.2 * with_u[k] && blind_u[k] <= 0.3,
            "{label} holdout {name}: Theil U {:.3} without the vane ({:.3} on the holdout without its vane), {:.3} with it",
            without_u[k],
            blind_u[k],
            with_u[k]
        );
    }
    without
}

/// The vaneless fit of one of our flights against the simulator's own linearisation: every
/// entry it determines to 3% or better lies within 10% of it (the bundled-flight test's
/// criterion for the fits with the vane).
fn check_truth(fit: &AxisFit, aircraft: &str, v_mps: f64) {
    use aerofit_flightsim::{TrimSpec, airframes, linear_model, trim};
    let airframe = airframes::by_name(aircraft).expect("airframe");
    let point = trim(
        &airframe,
        &TrimSpec {
            airspeed_mps: v_mps,
            bank_rad: 0.0,
            gamma_rad: 0.0,
            altitude_m: airframe.default_altitude_m,
        },
    )
    .expect("trims");
    let truth = linear_model(&airframe, &point);
    let t = truth.axis(Axis::Lateral).expect("lateral truth");
    let (a_true, b_true) = (t.a_matrix(), t.b_matrix());
    let s = &fit.structure;
    let a = s
        .free_a
        .iter()
        .map(|&(i, j)| (fit.a[(i, j)], fit.a_std[(i, j)], a_true[(i, j)]));
    let b = s
        .free_b
        .iter()
        .map(|&(i, j)| (fit.b[(i, j)], fit.b_std[(i, j)], b_true[(i, j)]));
    let mut checked = 0;
    for (est, sd, tr) in a.chain(b) {
        if sd < 0.03 * est.abs() {
            checked += 1;
            assert!(
                (est - tr).abs() <= 0.10 * tr.abs(),
                "{aircraft}: {est} +- {sd} without the vane, linearisation {tr}"
            );
        }
    }
    assert!(checked >= 4, "{aircraft}: only {checked} well-determined");
}

#[test]
fn our_ultra_stick_lateral_model_without_a_beta_vane_matches_the_one_with_it() {
    let fit = check(
        &bundled("us120_v19_id.parquet"),
        &bundled("us120_v19_holdout.parquet"),
    );
    check_truth(&fit, "ultrastick120", 19.0);
}

#[test]
fn our_cessna_lateral_model_without_a_beta_vane_matches_the_one_with_it() {
    let fit = check(
        &bundled("c172_v60_id.parquet"),
        &bundled("c172_v60_holdout.parquet"),
    );
    check_truth(&fit, "c172", 60.0);
}

#[test]
fn jsbsim_cessna_lateral_model_without_a_beta_vane_matches_the_one_with_it() {
    check(&jsbsim("c172p_v45_all"), &jsbsim("c172p_v50_holdout"));
}

#[test]
fn jsbsim_ultra_sticks_lateral_models_without_a_beta_vane_match_the_ones_with_it() {
    check(
        &jsbsim("us120_v18_all"),
        &jsbsim("us120_v18_mixed_wind3S_turb"),
    );
    check(
        &jsbsim("us25e_v17_all"),
        &jsbsim("us25e_v19_mixed_wind3N_turb"),
    );
}
