//! Known-truth recovery: data simulated from a known linear model with white measurement
//! noise; the output-error fit must recover every free entry within its own standard errors
//! and the standard errors must match the seed-to-seed scatter (honest uncertainty).

use aerofit_sysid::{Maneuver, OeConfig, Parameters, Structure, fit, output_metrics, simulate};
use nalgebra::{DMatrix, DVector};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

/// Table D.2's longitudinal model (u, w, q, theta; elevator, rpm) of the Ultra Stick 120 as
/// the truth, with a thrust derivative of 2e-3 (m/s^2)/rpm.
fn truth() -> (DMatrix<f64>, DMatrix<f64>) {
    let a = DMatrix::from_row_slice(
        4,
        4,
        &[
            -0.437, -0.621, 6.777, -9.765, //
            -0.605, -4.236, 18.149, -0.940, //
            -0.112, -2.008, -3.535, 0.0, //
            0.0, 0.0, 1.0, 0.0,
        ],
    );
    let b = DMatrix::from_row_slice(4, 2, &[13.444, 2e-3, -1.077, 0.0, -37.329, 0.0, 0.0, 0.0]);
    (a, b)
}

fn structure() -> Structure {
    let names = |v: &[&str]| v.iter().map(|s| (*s).to_owned()).collect::<Vec<_>>();
    // Free: the aerodynamic rows (u, w, q) against u, w, q and both inputs, except the zero
    // that physics gives (M_rpm: thrust through the CG). Gravity (theta column) and the
    // kinematic row theta_dot = q are fixed.
    let mut free_a = Vec::new();
    for i in 0..3 {
        for j in 0..3 {
            free_a.push((i, j));
        }
    }
    Structure {
        states: names(&["u_mps", "w_mps", "q_radps", "theta_rad"]),
        inputs: names(&["elevator_rad", "rpm"]),
        free_a,
        free_b: vec![(0, 0), (1, 0), (2, 0), (0, 1)],
        free_bias: vec![0, 1, 2],
        estimate_x0: true,
        extra_outputs: Vec::new(),
        unmeasured: Vec::new(),
    }
}

const DT_S: f64 = 0.02;
/// Output noise 1-sigma: u, w [m/s], q [rad/s], theta [rad] (pitot/vane-derived u, w; gyro; INS).
const NOISE_STD: [f64; 4] = [0.3, 0.3, 0.005, 0.004];

fn maneuvers(seed: u64) -> Vec<Maneuver> {
    maneuvers_with(seed, &[(0.35, 1.0), (0.5, -1.0), (0.25, 1.0)])
}

/// Maneuvers of (doublet pulse width [s], sign) each, with an rpm step, and output noise.
fn maneuvers_with(seed: u64, inputs: &[(f64, f64)]) -> Vec<Maneuver> {
    let (a, b) = truth();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let n_samples = 500; // 10 s each
    let mut out = Vec::new();
    for (k, &(pulse_s, sign)) in inputs.iter().enumerate() {
        let u = DMatrix::from_fn(n_samples, 2, |i, j| {
            let t = i as f64 * DT_S - 1.0;
            let doublet = if t >= 0.0 && t < pulse_s {
                1.0
            } else if t >= pulse_s && t < 2.0 * pulse_s {
                -1.0
            } else {
                0.0
            };
            let step = if (4.0..7.0).contains(&t) { 1.0 } else { 0.0 };
            if j == 0 {
                sign * 0.035 * doublet
            } else {
                sign * 300.0 * step * ((k + 1) as f64 / 3.0)
            }
        });
        let p = Parameters {
            a: a.clone(),
            b: b.clone(),
            bias: vec![DVector::zeros(4)],
            x0: vec![DVector::zeros(4)],
        };
        let y = simulate(
            &p,
            0,
            &Maneuver::held(DT_S, u.clone(), DMatrix::zeros(n_samples, 4)),
        );
        let z = DMatrix::from_fn(n_samples, 4, |i, j| {
            let n: f64 = StandardNormal.sample(&mut rng);
            y[(i, j)] + NOISE_STD[j] * n
        });
        out.push(Maneuver::held(DT_S, u, z));
    }
    out
}

fn start() -> Parameters {
    // 30% off on every free entry: what an equation-error start typically misses by.
    let (mut a, mut b) = truth();
    for (i, j) in structure().free_a {
        a[(i, j)] *= 1.3;
    }
    for (i, j) in structure().free_b {
        b[(i, j)] *= 0.7;
    }
    Parameters {
        a,
        b,
        bias: vec![DVector::zeros(4); 3],
        x0: vec![DVector::zeros(4); 3],
    }
}

#[test]
fn recovers_known_model_with_honest_standard_errors() {
    let s = structure();
    let (a_true, b_true) = truth();
    let truth_theta = s.pack(&Parameters {
        a: a_true,
        b: b_true,
        bias: vec![DVector::zeros(4); 3],
        x0: vec![DVector::zeros(4); 3],
    });
    let n_shared = s.n_shared();
    let seeds = 20u64;
    let mut inside = 0usize;
    let mut total = 0usize;
    let mut estimates = Vec::new();
    let mut stds = Vec::new();
    let mut max_iterations = 0;
    for seed in 0..seeds {
        let result = fit(&s, &start(), &maneuvers(seed), &OeConfig::default())
            .unwrap_or_else(|e| panic!("seed {seed}: {e}"));
        max_iterations = max_iterations.max(result.iterations);
        for j in 0..n_shared {
            total += 1;
            if (result.theta[j] - truth_theta[j]).abs() <= 3.0 * result.theta_std[j] {
                inside += 1;
            }
        }
        estimates.push(result.theta.rows(0, n_shared).into_owned());
        stds.push(result.theta_std.rows(0, n_shared).into_owned());
    }
    let fraction = inside as f64 / total as f64;
    eprintln!(
        "{inside} of {total} entries ({:.1}%) within 3 sigma of the truth; at most {max_iterations} iterations",
        100.0 * fraction
    );
    assert!(
        fraction >= 0.95,
        "only {:.1}% of entries within 3 sigma of the truth",
        100.0 * fraction
    );
    // Scatter across seeds vs the mean reported standard error, per entry: white noise, so
    // the plain Cramer-Rao bound is the right one and the ratio must be within 1.5 either way.
    let names = s.names(1);
    for j in 0..n_shared {
        let mean = estimates.iter().map(|e| e[j]).sum::<f64>() / seeds as f64;
        let scatter = (estimates.iter().map(|e| (e[j] - mean).powi(2)).sum::<f64>()
            / (seeds as f64 - 1.0))
            .sqrt();
        let reported = stds.iter().map(|s| s[j]).sum::<f64>() / seeds as f64;
        let ratio = scatter / reported;
        eprintln!(
            "{}: seed-to-seed scatter / reported std = {ratio:.2}",
            names[j]
        );
        assert!(
            (1.0 / 1.5..=1.5).contains(&ratio),
            "{}: scatter {scatter:.3e} vs reported {reported:.3e} (ratio {ratio:.2})",
            names[j]
        );
    }
    assert!(max_iterations <= 15, "took {max_iterations} iterations");
}

/// The identified model predicts a holdout (other input shapes, other noise) as well as the
/// true model does: Theil U within 5% of the true model's on every output.
#[test]
fn identified_model_predicts_holdout_like_the_true_model() {
    let s = structure();
    let (a_true, b_true) = truth();
    let result = fit(&s, &start(), &maneuvers(7), &OeConfig::default()).expect("fits");
    let holdout = maneuvers_with(1001, &[(0.7, -1.0), (0.2, 1.0)]);
    let zero = || vec![DVector::zeros(4); holdout.len()];
    let true_p = Parameters {
        a: a_true,
        b: b_true,
        bias: zero(),
        x0: zero(),
    };
    let id_p = Parameters {
        a: result.params.a.clone(),
        b: result.params.b.clone(),
        bias: zero(),
        x0: zero(),
    };
    for j in 0..4 {
        let (mut z, mut y_true, mut y_id) = (Vec::new(), Vec::new(), Vec::new());
        for (k, man) in holdout.iter().enumerate() {
            z.extend(man.z.column(j).iter());
            y_true.extend(simulate(&true_p, k, man).column(j).iter());
            y_id.extend(simulate(&id_p, k, man).column(j).iter());
        }
        let u_true = output_metrics("truth", &z, &y_true).theil_u;
        let u_id = output_metrics("identified", &z, &y_id).theil_u;
        assert!(
            (u_id - u_true).abs() <= 0.05 * u_true,
            "output {j}: identified U {u_id:.4} vs true model {u_true:.4}"
        );
    }
}
