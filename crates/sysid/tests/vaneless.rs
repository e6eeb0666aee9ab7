//! Issue 18, items 1 and 2: the lateral axis identified without a sideslip vane (v
//! unmeasured, a_y carrying it) and the longitudinal one without an alpha vane (u, w
//! unmeasured; V, a_x, a_z carrying them) against the same flights' fits with the vanes, on
//! our own flights and on the JSBSim ones.

mod common;
use common::{bundled, jsbsim, level_flight_linearisation};

use aerofit_model::Axis;
use aerofit_sysid::{AxisFit, IdentifyConfig, Silent, identify_axes, validate_axis};

/// The flight without its vanes: beta, and alpha too.
fn without_vanes(log: &aerofit_flightlog::FlightLog) -> aerofit_flightlog::FlightLog {
    let mut log = log.clone();
    for vane in [
        aerofit_flightlog::columns::BETA,
        aerofit_flightlog::columns::ALPHA,
    ] {
        log.remove_column(vane).expect("the flight has both vanes");
    }
    log
}

fn fit(axis: Axis, log: &aerofit_flightlog::FlightLog, cfg: &IdentifyConfig) -> AxisFit {
    identify_axes(std::slice::from_ref(log), &[axis], cfg, &mut |_, _| {
        Box::new(Silent)
    })
    .unwrap_or_else(|e| panic!("{axis:?}: {e:?}"))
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

/// At least `at_least` entries the with-vane fit determines to 10% or better, each within 2
/// of its sigma without the vane.
fn assert_entries_agree(label: &str, with: &AxisFit, without: &AxisFit, at_least: usize) {
    let entries = compared(with, without);
    assert!(
        entries.len() >= at_least,
        "{label}: only {} well-determined entries",
        entries.len()
    );
    for (name, x, sd, y, sd_y) in &entries {
        eprintln!("{label} {name}: with vane {x:+.4} +- {sd:.4}, without {y:+.4} +- {sd_y:.4}");
    }
    for (name, x, sd, y, _) in &entries {
        assert!(
            (y - x).abs() <= 2.0 * sd,
            "{label} {name}: without the vane {y:+.4}, with it {x:+.4} +- {sd:.4}"
        );
    }
}

/// The vaneless fits of `id` against the with-vane ones, both with the linear kinematics
/// and the accelerometers (the default where they are logged), so that the two differ by
/// the vanes alone (a with-vane fit without a_y determines the side-force row's A[v, r],
/// Y_r - u0, to 0.85 m/s where a_y sets it to 0.07, and would be the coarser reference).
///
/// Every entry the reference determines to 10% or better lies within 2 of its sigma; on the
/// holdout (with its vanes) the vaneless model predicts the outputs it was not fitted
/// without (p, r, phi; q, theta) with a Theil U at most 1.2x the reference model's; and
/// validated on the holdout without its vanes too, inside the field's 0.3.
fn check(
    axis: Axis,
    id: &aerofit_flightlog::FlightLog,
    holdout: &aerofit_flightlog::FlightLog,
) -> AxisFit {
    // Both with the linear kinematics, which the vaneless fit keeps (`identify_axes`).
    let cfg = IdentifyConfig {
        kinematics_auto: false,
        ..IdentifyConfig::default()
    };
    let with = fit(axis, id, &cfg);
    let without = fit(axis, &without_vanes(id), &cfg);
    let label = format!(
        "{} {axis:?}",
        id.source()
            .map(|p| p.display().to_string())
            .unwrap_or_default()
    );
    let (fitted, compared_outputs): (&[&str], &[&str]) = match axis {
        Axis::Lateral => (
            &["p_radps", "r_radps", "phi_rad", "accel_y_mps2"],
            &["p_radps", "r_radps", "phi_rad"],
        ),
        Axis::Longitudinal => (
            &[
                "q_radps",
                "theta_rad",
                "accel_x_mps2",
                "accel_z_mps2",
                "airspeed_mps",
            ],
            &["q_radps", "theta_rad"],
        ),
    };
    let names: Vec<&str> = without.metrics.iter().map(|m| m.name.as_str()).collect();
    assert_eq!(names, fitted, "{label}: what the vaneless fit is fitted to");
    assert!(
        without.trim_value("theta_rad").is_some(),
        "{label}: the trim keeps the pitch the fixed entries hold"
    );
    assert!(
        without.warnings.iter().any(|w| w.contains("vane (")),
        "{label}: the output says there is no vane: {:?}",
        without.warnings
    );
    assert_entries_agree(&label, &with, &without, 6);
    let theil = |fit: &AxisFit, log: &aerofit_flightlog::FlightLog| -> Vec<f64> {
        let model = fit.axis_model();
        let trim_of = |name: &str| fit.trim_value(name);
        let metrics = validate_axis(axis, &model, &trim_of, log, &cfg)
            .unwrap_or_else(|e| panic!("{label}: {e}"));
        compared_outputs
            .iter()
            .map(|name| {
                metrics
                    .iter()
                    .find(|m| m.name == *name)
                    .map(|m| m.theil_u)
                    .expect("a measured output")
            })
            .collect()
    };
    let with_u = theil(&with, holdout);
    let without_u = theil(&without, holdout);
    let blind_u = theil(&without, &without_vanes(holdout));
    for (k, name) in compared_outputs.iter().enumerate() {
        eprintln!(
            "{label} holdout {name}: Theil U {:.3} with the vane, {:.3} without ({:.3} on the holdout without its vanes)",
            with_u[k], without_u[k], blind_u[k]
        );
        assert!(
            without_u[k] <= 1.2 * with_u[k] && blind_u[k] <= 0.3,
            "{label} holdout {name}: Theil U {:.3} without the vane ({:.3} on the holdout without its vanes), {:.3} with it",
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
    let axis = fit.axis;
    let truth = level_flight_linearisation(aircraft, v_mps);
    let t = truth.axis(axis).expect("truth axis");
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
                "{aircraft} {axis:?}: {est} +- {sd} without the vane, linearisation {tr}"
            );
        }
    }
    assert!(
        checked >= 2,
        "{aircraft} {axis:?}: only {checked} well-determined"
    );
}

#[test]
fn our_ultra_stick_models_without_vanes_match_the_ones_with_them() {
    let (id, holdout) = (
        bundled("us120_v19_id.parquet"),
        bundled("us120_v19_holdout.parquet"),
    );
    for axis in [Axis::Lateral, Axis::Longitudinal] {
        check_truth(&check(axis, &id, &holdout), "ultrastick120", 19.0);
    }
}

#[test]
fn our_cessna_models_without_vanes_match_the_ones_with_them() {
    let (id, holdout) = (
        bundled("c172_v60_id.parquet"),
        bundled("c172_v60_holdout.parquet"),
    );
    for axis in [Axis::Lateral, Axis::Longitudinal] {
        check_truth(&check(axis, &id, &holdout), "c172", 60.0);
    }
}

#[test]
fn jsbsim_cessna_models_without_vanes_match_the_ones_with_them() {
    let (id, holdout) = (jsbsim("c172p_v45_all"), jsbsim("c172p_v50_holdout"));
    for axis in [Axis::Lateral, Axis::Longitudinal] {
        check(axis, &id, &holdout);
    }
}

/// The JSBSim Ultra Sticks, lateral axis. Their longitudinal axes without the alpha vane do
/// not hold yet, and are left out:
/// - The 18 m/s Ultra Stick 120's throttle step is flown in a 39 deg bank (155-175 s), where
///   the linear kinematics' gravity term is off by g (1 - cos 39 deg) = 2.2 m/s^2; with the
///   vane the measured w holds the fit to the data anyway, without it the fit bends the
///   derivatives (X_u -0.87 +- 0.22 against -0.44 +- 0.02). Without that maneuver the
///   vaneless X_u is -0.50 +- 0.05.
/// - The 17 m/s Ultra Stick 25e's w row is not determined without the vane: Z_w -1.9 +- 0.5
///   against -7.4 +- 0.6, and A[w, q] -11.7 where the kinematic value is u0 = +17 (flagged
///   as unphysical); holding A[w, q] at u0 leaves X_u at -0.77 +- 0.15 against -0.47 +- 0.03.
///   The mechanism is not found (the pitot's 50 ms lag, which only the airspeed carries to
///   u without the vane, is a candidate).
#[test]
fn jsbsim_ultra_sticks_lateral_models_without_a_beta_vane_match_the_ones_with_it() {
    for (id, holdout) in [
        ("us120_v18_all", "us120_v18_mixed_wind3S_turb"),
        ("us25e_v17_all", "us25e_v19_mixed_wind3N_turb"),
    ] {
        check(Axis::Lateral, &jsbsim(id), &jsbsim(holdout));
    }
}

/// The Dutch roll's natural frequency \[rad/s\]: the complex pair of the lateral A.
fn dutch_roll_radps(f: &AxisFit) -> f64 {
    f.a.complex_eigenvalues()
        .iter()
        .filter(|e| e.im > 0.5)
        .map(|e| e.norm())
        .fold(0.0, f64::max)
}

/// The JSBSim Ultra Stick 120's 15 m/s identification flight, with and without its beta
/// vane, and the settings both tests of it fit with.
fn us120_v15() -> (
    IdentifyConfig,
    aerofit_flightlog::FlightLog,
    aerofit_flightlog::FlightLog,
) {
    let cfg = IdentifyConfig {
        kinematics_auto: false,
        ..IdentifyConfig::default()
    };
    let id = jsbsim("us120_v15_all");
    let mut no_beta = id.clone();
    no_beta
        .remove_column(aerofit_flightlog::columns::BETA)
        .expect("the flight has a beta vane");
    (cfg, id, no_beta)
}

/// Each of `fit`'s maneuver windows ended where the bank first leaves `max_bank_rad` of its
/// value at the window's start (windows shorter than 3 s left out): maneuvers cut to the
/// range where a linear model holds, as a user would with `--window`.
fn within_bank(
    fit: &AxisFit,
    log: &aerofit_flightlog::FlightLog,
    max_bank_rad: f64,
) -> Vec<(f64, f64)> {
    let (t, phi) = (
        log.time_s(),
        log.column(aerofit_flightlog::columns::PHI).expect("phi"),
    );
    fit.windows
        .iter()
        .filter_map(|&(_, t0, t1)| {
            let rows: Vec<usize> = (0..t.len()).filter(|&k| t[k] >= t0 && t[k] <= t1).collect();
            let start = phi[*rows.first()?];
            let end = rows
                .iter()
                .find(|&&k| (phi[k] - start).abs() > max_bank_rad)
                .map_or(t1, |&k| t[k]);
            (end - t0 >= 3.0).then_some((t0, end))
        })
        .collect()
}

/// The JSBSim Ultra Stick 120 at 15 m/s: its lateral maneuvers bank to 21-25 deg as the
/// unstable spiral diverges within each free response (twice into a dive, see the next
/// test), and fitted whole without the beta vane the fit trades r for phi and takes a 0.87
/// rad/s Dutch roll (2.52 with the vane; N_v 0.10 against 0.41 +- 0.005). Cut where the bank leaves 10 deg of its start, the
/// vaneless fit meets the vaneless criterion (every entry the with-vane fit determines to
/// 10% within 2 of its sigma) and both Dutch rolls agree. By default `identify` fits the
/// whole maneuvers, so this is what `--window` makes of such a record.
#[test]
fn jsbsim_ultra_stick_at_15_mps_without_a_beta_vane_matches_within_the_linear_range() {
    let (cfg, id, no_beta) = us120_v15();
    let whole = fit(Axis::Lateral, &id, &cfg);
    // The fit reports how far its maneuvers banked from the trim: the logged bank's largest
    // deviation over its windows.
    let phi_excursion = |f: &AxisFit| {
        f.excursions
            .iter()
            .find(|(state, _)| state == "phi_rad")
            .map(|(_, x)| *x)
            .expect("phi is measured")
    };
    let phi0 = whole.trim_value("phi_rad").expect("a bank trim");
    let (t, phi) = (
        id.time_s(),
        id.column(aerofit_flightlog::columns::PHI).expect("phi"),
    );
    let logged = whole
        .windows
        .iter()
        .flat_map(|&(_, t0, t1)| (0..t.len()).filter(move |&k| t[k] >= t0 && t[k] <= t1))
        .map(|k| (phi[k] - phi0).abs())
        .fold(0.0, f64::max);
    assert!(
        (phi_excursion(&whole) - logged).abs() < 1e-9 && logged > 20f64.to_radians(),
        "reported {} rad, logged {logged} rad",
        phi_excursion(&whole)
    );
    let cfg = IdentifyConfig {
        windows_s: within_bank(&whole, &id, 10f64.to_radians()),
        ..cfg
    };
    assert!(cfg.windows_s.len() >= 5, "{:?}", cfg.windows_s);
    let (with, without) = (
        fit(Axis::Lateral, &id, &cfg),
        fit(Axis::Lateral, &no_beta, &cfg),
    );
    // (The windows start where the last recovery left the bank, up to 6 deg from the trim.)
    assert!(
        phi_excursion(&without) < 0.5 * phi_excursion(&whole),
        "{:?}",
        without.excursions
    );
    assert_entries_agree("15 m/s", &with, &without, 8);
    let (w_with, w_without) = (dutch_roll_radps(&with), dutch_roll_radps(&without));
    eprintln!("15 m/s Dutch roll: {w_with:.3} rad/s with the vane, {w_without:.3} without");
    assert!(w_with > 2.0 && (w_without - w_with).abs() <= 0.05 * w_with);
}

/// The JSBSim Ultra Stick 120 at 15 m/s: twice in the record the spiral diverges into a dive
/// (bank to 41 deg, the airspeed from 15 to above 19 m/s) before the recovery's inputs. The
/// fit ranks its maneuvers by how well the model follows them (`AxisFit::maneuver_fits`):
/// without the beta vane the two that begin in those dives stand out, the only ones above
/// 19 m/s, each with more than twice the residual power of any other (4.5x the mean,
/// against 1.5x for the next). Left out, the vaneless fit's Dutch roll comes within 5% of
/// the vane's on the whole record (2.55 against 2.52 rad/s; 0.87 with them in).
#[test]
fn the_maneuvers_the_model_follows_least_are_the_spiral_dives() {
    let (cfg, id, no_beta) = us120_v15();
    let (with, without) = (
        fit(Axis::Lateral, &id, &cfg),
        fit(Axis::Lateral, &no_beta, &cfg),
    );
    let mut ranked = without.maneuver_fits.clone();
    ranked.sort_by(|a, b| b.residual_ratio.total_cmp(&a.residual_ratio));
    for m in &ranked[..4] {
        eprintln!(
            "{:.1}-{:.1} s: {:.2}x, airspeed {:.1}-{:.1} m/s",
            m.window_s.0, m.window_s.1, m.residual_ratio, m.airspeed_mps[0], m.airspeed_mps[1]
        );
    }
    assert!(ranked[..2].iter().all(|m| m.airspeed_mps[1] > 19.0));
    assert!(ranked[2..].iter().all(|m| m.airspeed_mps[1] < 19.0));
    assert!(ranked[1].residual_ratio > 2.0 * ranked[2].residual_ratio);
    let cut = IdentifyConfig {
        windows_s: ranked[2..].iter().map(|m| m.window_s).collect(),
        ..cfg
    };
    let cut_without = fit(Axis::Lateral, &no_beta, &cut);
    let (w_with, w_whole, w_cut) = (
        dutch_roll_radps(&with),
        dutch_roll_radps(&without),
        dutch_roll_radps(&cut_without),
    );
    eprintln!(
        "Dutch roll: {w_with:.3} rad/s with the vane, without {w_whole:.3} whole, {w_cut:.3} with the two left out"
    );
    assert!((w_cut - w_with).abs() <= 0.05 * w_with);
}
