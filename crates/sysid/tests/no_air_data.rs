//! Issue 18, item 3: identification without any air data (airspeed, alpha and beta
//! deleted), from GPS velocity and attitude less a steady wind, against the same flight's
//! identification with its air data, on the holdouts' Theil U.

mod common;
use common::{bundled, identify_defaults as fits, jsbsim};

use aerofit_sysid::{AxisFit, IdentifyConfig, validate_axis};

fn without_air_data(log: &aerofit_flightlog::FlightLog) -> aerofit_flightlog::FlightLog {
    use aerofit_flightlog::columns::{AIRSPEED, ALPHA, BETA};
    let mut log = log.clone();
    for c in [AIRSPEED, ALPHA, BETA] {
        log.remove_column(c).expect("the flight has air data");
    }
    log
}

/// Every output's holdout Theil U (against the holdout's own air data) of the model made
/// without air data is at most 1.2x the model made with them; returns the wind note.
fn check(id: &aerofit_flightlog::FlightLog, holdout: &aerofit_flightlog::FlightLog) -> String {
    let label = id
        .source()
        .map(|p| p.display().to_string())
        .unwrap_or_default();
    let (with, without) = (fits(id), fits(&without_air_data(id)));
    let note = without[0]
        .warnings
        .iter()
        .find(|w| w.contains("no air data"))
        .cloned()
        .unwrap_or_else(|| panic!("{label}: the output says how the air data were made"));
    eprintln!("{label}: {note}");
    for (w, wo) in with.iter().zip(&without) {
        // Each model validated with the kinematics it was identified with.
        let theil = |fit: &AxisFit| {
            let model = fit.axis_model();
            let trim_of = |name: &str| fit.trim_value(name);
            let cfg = IdentifyConfig {
                kinematics: fit.kinematics,
                ..IdentifyConfig::default()
            };
            validate_axis(fit.axis, &model, &trim_of, holdout, &cfg)
                .unwrap_or_else(|e| panic!("{label}: {e}"))
        };
        for (a, b) in theil(w).iter().zip(theil(wo)) {
            eprintln!(
                "{label} {:?} holdout {}: Theil U {:.3} with air data, {:.3} without",
                w.axis, a.name, a.theil_u, b.theil_u
            );
            assert!(
                b.theil_u <= 1.2 * a.theil_u,
                "{label} {:?} holdout {}: Theil U {:.3} without air data, {:.3} with them",
                w.axis,
                a.name,
                b.theil_u,
                a.theil_u
            );
        }
    }
    note
}

#[test]
fn our_ultra_stick_identifies_without_air_data_in_calm_air() {
    check(
        &bundled("us120_v19_id.parquet"),
        &bundled("us120_v19_holdout.parquet"),
    );
}

#[test]
fn jsbsim_cessna_identifies_without_air_data_in_calm_air_and_in_a_steady_wind() {
    let flight = jsbsim;
    let holdout = flight("c172p_v50_holdout");
    check(&flight("c172p_v45_all"), &holdout);
    let note = check(&flight("c172p_v50_mixed_wind5N"), &holdout);
    assert!(note.contains("steady wind"), "{note}");
}

/// The JSBSim Ultra Sticks in calm air, against their turbulent holdouts (where the models
/// made with air data predict the longitudinal outputs with Theil U 0.25-0.50 already).
#[test]
fn jsbsim_ultra_sticks_identify_without_air_data() {
    let flight = jsbsim;
    check(
        &flight("us120_v18_all"),
        &flight("us120_v18_mixed_wind3S_turb"),
    );
    check(
        &flight("us25e_v17_all"),
        &flight("us25e_v19_mixed_wind3N_turb"),
    );
}
