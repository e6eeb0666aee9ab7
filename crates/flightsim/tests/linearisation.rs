//! The Ultra Stick 120 linearises to Table D.2 at the D.3 trim, and its modes match.

use aerofit_flightsim::airframes::{
    self, TableD2, d3_trim_spec, table_d2_entries_of, table_d2_targets,
};
use aerofit_flightsim::{linearise, trim};
use nalgebra::{Complex, DMatrix};

/// The calibration solves a linear system exactly; what is left is the central-difference
/// error of the linearisation (~1e-8 relative) and the trim tolerance.
const ENTRY_REL_TOL: f64 = 1e-4;

#[test]
fn ultrastick_linearisation_reproduces_table_d2() {
    let airframe = airframes::ultrastick120();
    let point = trim(&airframe, &d3_trim_spec()).expect("D.3 trims");
    let got = table_d2_entries_of(&airframe, &point);
    let want = table_d2_targets();
    for (k, (g, w)) in got.iter().zip(&want).enumerate() {
        assert!(
            (g - w).abs() <= ENTRY_REL_TOL * w.abs().max(1.0),
            "entry {k}: linearisation {g}, Table D.2 {w}"
        );
    }
    // The trim is D.3's: alpha 4.47 deg, elevator -4.37 deg, theta 5.47 deg.
    assert!((point.alpha_rad.to_degrees() - 4.47).abs() < 1e-6);
    assert!((point.controls.elevator_rad.to_degrees() + 4.37).abs() < 1e-6);
    assert!((point.euler.theta_rad.to_degrees() - 5.47).abs() < 1e-3);
    eprintln!(
        "trim: {point:?}\ncoefficients: {:?}",
        airframes::calibrated()
    );
}

fn sorted_eigenvalues(a: &DMatrix<f64>) -> Vec<Complex<f64>> {
    let mut ev: Vec<Complex<f64>> = a.complex_eigenvalues().iter().copied().collect();
    ev.sort_by(|x, y| x.re.total_cmp(&y.re).then(x.im.total_cmp(&y.im)));
    ev
}

/// "Within 10%": the distance in the complex plane relative to the mode's magnitude.
const MODE_REL_TOL: f64 = 0.10;

#[test]
fn ultrastick_modes_match_table_d2_model() {
    let airframe = airframes::ultrastick120();
    let point = trim(&airframe, &d3_trim_spec()).expect("D.3 trims");
    let lin = linearise(&airframe, &point);
    let table = TableD2::thesis();
    for axis in [
        aerofit_model::Axis::Longitudinal,
        aerofit_model::Axis::Lateral,
    ] {
        let (a_sim, _, _) = lin.axis_block(axis);
        let a_ref = match axis {
            aerofit_model::Axis::Longitudinal => table.a_longitudinal(point.euler.theta_rad),
            aerofit_model::Axis::Lateral => table.a_lateral(point.euler.theta_rad),
        };
        let (sim, reference) = (sorted_eigenvalues(&a_sim), sorted_eigenvalues(&a_ref));
        eprintln!("{axis:?}: sim {sim:?}\n   table {reference:?}");
        for (s, r) in sim.iter().zip(&reference) {
            assert!(
                (s - r).norm() <= MODE_REL_TOL * r.norm(),
                "{axis:?}: mode {s} vs Table D.2 {r}"
            );
        }
    }
}
