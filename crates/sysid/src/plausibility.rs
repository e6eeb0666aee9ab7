//! Physical checks of an identified axis, said as warnings a flight test engineer can act
//! on: an unstable mode by name with its time to double, and every entry whose sign or size
//! physics fixes (damping, static and weathercock stability, control power in flight-log-v1's
//! sign conventions, the kinematic parts of X_q, Z_q, Y_p, Y_r), each with its estimate,
//! standard error and what would settle it.
//!
//! The sign rules are those of a conventional, statically stable aircraft (Klein & Morelli
//! 2006, Ch. 3; thesis Tables A.2, D.2); an aircraft that is not (a relaxed-stability
//! design) will be warned about, which is the point: a wrong sign is either the aircraft's
//! or the data's, and the engineer should know which.

use aerofit_model::Axis;
use nalgebra::DMatrix;

/// An entry whose sign physics fixes: (matrix, row, column, expected sign, what it is).
type SignRule = (char, &'static str, &'static str, f64, &'static str);

const LONGITUDINAL_SIGNS: &[SignRule] = &[
    ('A', "u_mps", "u_mps", -1.0, "speed damping X_u"),
    ('A', "w_mps", "w_mps", -1.0, "lift-curve term Z_w"),
    ('A', "q_radps", "q_radps", -1.0, "pitch damping M_q"),
    ('A', "q_radps", "w_mps", -1.0, "static stability M_w"),
    (
        'B',
        "q_radps",
        "elevator_rad",
        -1.0,
        "elevator power M_de (trailing edge down pitches the nose down)",
    ),
    (
        'B',
        "u_mps",
        "rpm",
        1.0,
        "thrust derivative X_rpm (more rpm, more thrust)",
    ),
    ('B', "u_mps", "thrust_n", 1.0, "thrust derivative X_thrust"),
    (
        'B',
        "u_mps",
        "engine_n1_pct",
        1.0,
        "thrust derivative X_N1 (more fan speed, more thrust)",
    ),
    (
        'B',
        "u_mps",
        "throttle",
        1.0,
        "thrust derivative X_throttle (more throttle, more thrust)",
    ),
];

const LATERAL_SIGNS: &[SignRule] = &[
    ('A', "v_mps", "v_mps", -1.0, "side-force term Y_v"),
    ('A', "p_radps", "p_radps", -1.0, "roll damping L_p"),
    ('A', "r_radps", "r_radps", -1.0, "yaw damping N_r"),
    ('A', "r_radps", "v_mps", 1.0, "weathercock stability N_v"),
    (
        'B',
        "p_radps",
        "aileron_rad",
        1.0,
        "aileron power L_da (positive aileron rolls right wing down)",
    ),
    (
        'B',
        "r_radps",
        "rudder_rad",
        -1.0,
        "rudder power N_dr (positive rudder yaws the nose left)",
    ),
];

/// The warnings of one identified axis. `u0`, `w0` are the trim body air velocities [m/s]
/// whose kinematic terms A[u,q] = -w0, A[w,q] = u0, A[v,p] = w0, A[v,r] = -u0 the free
/// entries hold besides their (small) aerodynamic parts.
#[allow(clippy::too_many_arguments)]
pub fn plausibility_warnings(
    axis: Axis,
    states: &[String],
    inputs: &[String],
    a: &DMatrix<f64>,
    a_std: &DMatrix<f64>,
    b: &DMatrix<f64>,
    b_std: &DMatrix<f64>,
    u0_mps: f64,
    w0_mps: f64,
) -> Vec<String> {
    let index = |names: &[String], name: &str| names.iter().position(|n| n == name);
    let entry = |m: char, row: &str, col: &str| -> Option<(f64, f64)> {
        let i = index(states, row)?;
        match m {
            'A' => index(states, col).map(|j| (a[(i, j)], a_std[(i, j)])),
            _ => index(inputs, col).map(|j| (b[(i, j)], b_std[(i, j)])),
        }
    };
    let mut warnings = mode_warnings(axis, a);
    let rules = match axis {
        Axis::Longitudinal => LONGITUDINAL_SIGNS,
        Axis::Lateral => LATERAL_SIGNS,
    };
    for &(m, row, col, sign, what) in rules {
        let Some((value, std)) = entry(m, row, col) else {
            continue;
        };
        // A fixed entry (std 0) is the user's choice, not the data's.
        if std > 0.0 && value * sign < 0.0 {
            let determined = if value.abs() < 2.0 * std {
                "within 2 sigma of zero: the data do not determine it; more excitation of its input or a longer free response would"
            } else {
                "significant: either the aircraft is unconventional here or the data mislead the fit (an input lag, a sensor away from the CG); --fix it from a reference to compare"
            };
            warnings.push(format!(
                "{m}[{row},{col}] = {value:+.4e} +- {std:.2e}, the {what}, has the wrong sign ({determined})"
            ));
        }
    }
    // The kinematic parts: the aerodynamic remainder of X_q and Y_p is small against the
    // trim speed, that of Z_q and Y_r small against u0 itself.
    let kinematic: &[(&str, &str, f64, f64, &str)] = match axis {
        Axis::Longitudinal => &[
            ("u_mps", "q_radps", -w0_mps, 0.1, "-w0"),
            ("w_mps", "q_radps", u0_mps, 0.5, "u0"),
        ],
        Axis::Lateral => &[
            ("v_mps", "p_radps", w0_mps, 0.1, "w0"),
            ("v_mps", "r_radps", -u0_mps, 0.5, "-u0"),
        ],
    };
    for &(row, col, kin, share, name) in kinematic {
        let Some((value, std)) = entry('A', row, col) else {
            continue;
        };
        if std > 0.0 && (value - kin).abs() > share * u0_mps.abs() {
            warnings.push(format!(
                "A[{row},{col}] = {value:+.4e} +- {std:.2e} is far from its kinematic value {name} = {kin:+.3e} (an aerodynamic part of more than {:.0}% of u0 is unphysical): --fix 'A[{row},{col}]={kin:.6}' holds it there",
                share * 100.0
            ));
        }
    }
    warnings
}

/// An unstable mode of A, named (phugoid and short period, Dutch roll, roll subsidence
/// and spiral), with its eigenvalue and time to double.
fn mode_warnings(axis: Axis, a: &DMatrix<f64>) -> Vec<String> {
    let eig = a.clone().complex_eigenvalues();
    let mut modes: Vec<nalgebra::Complex<f64>> = eig.iter().copied().collect();
    // Only the modes of the dynamics: theta and phi add a root at or near zero that is the
    // attitude's integrator, not a motion of the aircraft.
    modes.sort_by(|x, y| x.norm().total_cmp(&y.norm()));
    let oscillatory: Vec<_> = modes.iter().filter(|l| l.im > 1e-9).copied().collect();
    let real: Vec<_> = modes
        .iter()
        .filter(|l| l.im.abs() <= 1e-9)
        .copied()
        .collect();
    let name = |l: &nalgebra::Complex<f64>| -> &'static str {
        match axis {
            Axis::Longitudinal if l.im > 1e-9 => {
                if oscillatory.len() > 1 && oscillatory.first() == Some(l) {
                    "phugoid"
                } else if oscillatory.len() > 1 {
                    "short period"
                } else {
                    "oscillatory mode"
                }
            }
            Axis::Longitudinal => "real mode",
            Axis::Lateral if l.im > 1e-9 => "Dutch roll",
            Axis::Lateral => {
                if real.first() == Some(l) {
                    "spiral (a slowly divergent spiral is common)"
                } else if real.last() == Some(l) {
                    "roll subsidence"
                } else {
                    "real mode"
                }
            }
        }
    };
    modes
        .iter()
        .filter(|l| l.im >= -1e-9 && l.re > 1e-6)
        .map(|l| {
            let period = if l.im > 1e-9 {
                format!(", period {:.1} s", std::f64::consts::TAU / l.im)
            } else {
                String::new()
            };
            format!(
                "the identified model's {} is unstable: eigenvalue {:+.4} {:+.4}j rad/s, time to double {:.1} s{period}; if the aircraft's is not, a longer free response of that mode (or --fix of the entries that set it) would settle it",
                name(l),
                l.re,
                l.im,
                std::f64::consts::LN_2 / l.re
            )
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn names(v: &[&str]) -> Vec<String> {
        v.iter().map(|s| (*s).to_owned()).collect()
    }

    /// A model with the magnitudes of thesis Table D.2's Ultra Stick 120 (19 m/s) draws no
    /// warning; the same with M_q and M_de of the wrong sign and X_q far from -w0 draws one
    /// for each, by name, and one for the short period the positive M_q makes unstable.
    #[test]
    fn a_physical_model_is_quiet_and_each_wrong_entry_is_named() {
        let states = names(&["u_mps", "w_mps", "q_radps", "theta_rad"]);
        let inputs = names(&["elevator_rad", "rpm"]);
        let (u0, w0) = (18.94, 1.52);
        let a = DMatrix::from_row_slice(
            4,
            4,
            &[
                -0.35, 0.2, -1.5, -9.78, //
                -0.63, -4.2, 18.5, -0.79, //
                0.0, -2.0, -3.4, 0.0, //
                0.0, 0.0, 1.0, 0.0,
            ],
        );
        let b = DMatrix::from_row_slice(4, 2, &[0.3, 0.001, -5.0, 0.0, -36.0, 0.0, 0.0, 0.0]);
        let std = |m: &DMatrix<f64>| m.map(|x| if x == 0.0 { 0.0 } else { 0.05 * x.abs() + 0.01 });
        let quiet = plausibility_warnings(
            Axis::Longitudinal,
            &states,
            &inputs,
            &a,
            &std(&a),
            &b,
            &std(&b),
            u0,
            w0,
        );
        assert!(quiet.is_empty(), "{quiet:?}");

        let mut bad_a = a.clone();
        bad_a[(2, 2)] = 3.4; // M_q
        bad_a[(0, 2)] = 79.0; // X_q
        let mut bad_b = b.clone();
        bad_b[(2, 0)] = 36.0; // M_de
        let w = plausibility_warnings(
            Axis::Longitudinal,
            &states,
            &inputs,
            &bad_a,
            &std(&bad_a),
            &bad_b,
            &std(&bad_b),
            u0,
            w0,
        );
        for needle in [
            "pitch damping M_q",
            "elevator power M_de",
            "A[u_mps,q_radps]",
            "unstable",
        ] {
            assert!(
                w.iter().any(|m| m.contains(needle)),
                "{needle} not in {w:?}"
            );
        }
        assert!(
            w.iter()
                .any(|m| m.contains("--fix 'A[u_mps,q_radps]=-1.52")),
            "{w:?}"
        );
    }

    /// A slowly divergent phugoid is named with its time to double and period.
    #[test]
    fn an_unstable_phugoid_is_named_with_its_time_to_double() {
        // theta and u coupled as a lightly unstable oscillator; w and q well damped.
        let a = DMatrix::from_row_slice(
            4,
            4,
            &[
                0.078, 0.0, 0.0, -9.8, //
                0.0, -4.0, 18.0, 0.0, //
                0.0, -2.0, -3.0, 0.0, //
                0.0025, 0.0, 0.0, 0.0,
            ],
        );
        let w = mode_warnings(Axis::Longitudinal, &a);
        assert_eq!(w.len(), 1, "{w:?}");
        assert!(w[0].contains("phugoid"), "{w:?}");
        assert!(w[0].contains("time to double"), "{w:?}");
    }
}
