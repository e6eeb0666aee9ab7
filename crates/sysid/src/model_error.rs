//! The identified model's own error in each force and moment row, measured on the flights it
//! was fitted to: what the estimator's aerodynamic bias states `b_Aero` must follow (thesis
//! (3.46)-(3.49), a Gauss-Markov process per row).
//!
//! A row's error is the measured derivative less the model's, at the measured states and
//! inputs: for a force row with an accelerometer, the specific force less the row's
//! prediction (`a - C x - D u - bias`); otherwise the row's state differenced over the window
//! less the model's derivative integrated over it. Its slow part, the mean over a window
//! ([`WINDOW_S`]), is what a bias state follows; the white noise of the readings that enters
//! that mean is measured from the same records (robust second differences) and taken out of
//! its variance, and what is left over is stated as the data's resolution. The correlation
//! time is the lag at which the window means' autocorrelation falls to 1/e.

use crate::prepare::median_of;
use crate::{Maneuver, Parameters, Structure, simulate};
use nalgebra::DMatrix;

/// Window of the slow part [s]: the model error a bias state follows between the
/// estimator's updates (a few per second), with the faster rest left to the state noise.
pub const WINDOW_S: f64 = 1.0;

/// The model's error in one state row, measured on its identification flights.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct RowError {
    /// The state whose derivative the row gives (`u_mps`, `q_radps`, ...).
    pub row: String,
    /// What measured it: an accelerometer column, or `derivative` of the row's own state.
    pub source: String,
    /// 1-sigma of the error's slow part (its [`WINDOW_S`] mean), the readings' noise taken out
    /// \[m/s^2 for a velocity row, rad/s^2 for a rate row\].
    pub std: f64,
    /// The 1-sigma that the readings' noise alone gives that mean: an error below it is not
    /// resolved by these data (same unit).
    pub resolution: f64,
    /// 1/e correlation time of the slow part \[s\].
    pub tau_s: f64,
}

/// The error of rows 0-2 (the force and moment rows; row 3 is the attitude kinematics) of the
/// fitted model `p` on `maneuvers`, in `structure`'s form (the one fitted, with any forcing
/// pseudo-inputs). A row whose own state is unmeasured and that no accelerometer measures is
/// left out, as is every row when no maneuver is longer than the window.
pub fn row_errors(structure: &Structure, p: &Parameters, maneuvers: &[Maneuver]) -> Vec<RowError> {
    let n = structure.n();
    let Some(dt) = maneuvers.first().map(|m| m.dt_s) else {
        return Vec::new();
    };
    let len_w = ((WINDOW_S / dt).round() as usize).max(2);
    // Per maneuver: the states at the measured values where measured, else as the model
    // predicts them.
    let states: Vec<DMatrix<f64>> = maneuvers
        .iter()
        .enumerate()
        .map(|(k, man)| {
            if structure.unmeasured.is_empty() {
                return man.z.columns(0, n).into_owned();
            }
            let x = simulate(p, k, man);
            DMatrix::from_fn(man.z.nrows(), n, |t, j| {
                if structure.is_measured(j) {
                    man.z[(t, j)]
                } else {
                    x[(t, j)]
                }
            })
        })
        .collect();
    let noise: Vec<f64> = (0..n)
        .map(|j| {
            if !structure.is_measured(j) {
                return 0.0;
            }
            let mut d2: Vec<f64> = maneuvers
                .iter()
                .flat_map(|man| {
                    let c = man.z.column(j);
                    (2..c.len()).map(move |t| (c[t] - 2.0 * c[t - 1] + c[t - 2]).abs())
                })
                .collect();
            second_difference_std(&mut d2)
        })
        .collect();
    let mut out = Vec::new();
    for i in 0..n.min(3) {
        let accel = structure
            .extra_outputs
            .iter()
            .position(|e| e.measures_row(i));
        if accel.is_none() && !structure.is_measured(i) {
            continue;
        }
        // The window means of every maneuver, and the noise variance each carries.
        let mut means: Vec<Vec<f64>> = Vec::new();
        let mut noise_var_sum = 0.0;
        let mut count = 0usize;
        for (k, (man, x)) in maneuvers.iter().zip(&states).enumerate() {
            let len = man.z.nrows();
            if len <= len_w {
                continue;
            }
            let (slow, noise_var) = match accel {
                Some(q) => {
                    let e = &structure.extra_outputs[q];
                    let (c, d, b) = e.output_rows(&p.a, &p.b, &p.bias[k]);
                    let resid: Vec<f64> = (0..len)
                        .map(|t| {
                            man.z[(t, n + q)] - x.row(t).dot(&c) - man.u_direct.row(t).dot(&d) - b
                        })
                        .collect();
                    let mut d2: Vec<f64> = (2..len)
                        .map(|t| (resid[t] - 2.0 * resid[t - 1] + resid[t - 2]).abs())
                        .collect();
                    let white = second_difference_std(&mut d2);
                    let slow: Vec<f64> = resid
                        .windows(len_w)
                        .map(|w| w.iter().sum::<f64>() / len_w as f64)
                        .collect();
                    (slow, white * white / len_w as f64)
                }
                None => {
                    let (a, bm, bias) = (p.a.row(i), p.b.row(i), p.bias[k][i]);
                    let rate: Vec<f64> = (0..len - 1)
                        .map(|t| {
                            0.5 * (a.dot(&x.row(t)) + a.dot(&x.row(t + 1)))
                                + bm.dot(&man.u.row(t))
                                + bias
                        })
                        .collect();
                    let span = len_w as f64 * dt;
                    let slow: Vec<f64> = (0..len - len_w)
                        .map(|t| {
                            (x[(t + len_w, i)] - x[(t, i)]) / span
                                - rate[t..t + len_w].iter().sum::<f64>() / len_w as f64
                        })
                        .collect();
                    let through_row: f64 = (0..n).map(|j| (a[j] * noise[j]).powi(2)).sum();
                    (
                        slow,
                        2.0 * (noise[i] / span).powi(2) + through_row / len_w as f64,
                    )
                }
            };
            noise_var_sum += noise_var * slow.len() as f64;
            count += slow.len();
            means.push(slow);
        }
        if count == 0 {
            continue;
        }
        let var = means.iter().flatten().map(|s| s * s).sum::<f64>() / count as f64;
        let noise_var = noise_var_sum / count as f64;
        out.push(RowError {
            row: structure.states[i].clone(),
            source: accel.map_or_else(
                || "derivative".to_owned(),
                |q| structure.extra_outputs[q].name.clone(),
            ),
            std: (var - noise_var).max(0.0).sqrt(),
            resolution: noise_var.sqrt(),
            tau_s: correlation_time(&means) * dt,
        });
    }
    out
}

/// Noise 1-sigma from absolute second differences of white noise (variance 6 sigma^2), by
/// their median (1.4826 MAD), which the smooth motion of a maneuver hardly moves.
fn second_difference_std(abs_d2: &mut [f64]) -> f64 {
    median_of(abs_d2).map_or(0.0, |m| 1.4826 * m / 6f64.sqrt())
}

/// The first lag [samples] at which the pooled autocorrelation of the series (each about
/// zero, within its own maneuver) falls to 1/e, or the longest lag measured if it never does.
fn correlation_time(series: &[Vec<f64>]) -> f64 {
    let energy: f64 = series.iter().flatten().map(|s| s * s).sum();
    let longest = series.iter().map(Vec::len).max().unwrap_or(0);
    if energy <= 0.0 || longest < 2 {
        return 0.0;
    }
    for lag in 1..longest {
        let c: f64 = series
            .iter()
            .filter(|s| s.len() > lag)
            .map(|s| s.iter().zip(&s[lag..]).map(|(a, b)| a * b).sum::<f64>())
            .sum();
        if c / energy <= (-1.0f64).exp() {
            return lag as f64;
        }
    }
    (longest - 1) as f64
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ExtraOutput;
    use nalgebra::DVector;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;
    use rand_distr::{Distribution, StandardNormal};

    /// Variance of the T-window mean of a Gauss-Markov process of variance 1 and correlation
    /// time tau: `2 (tau/T)^2 (T/tau - 1 + exp(-T/tau))`.
    fn window_mean_variance(tau_s: f64, window_s: f64) -> f64 {
        let r = window_s / tau_s;
        2.0 / (r * r) * (r - 1.0 + (-r).exp())
    }

    /// A linear aircraft (Table D.2's longitudinal entries) flown with elevator pulses, its
    /// pitch row driven by a Gauss-Markov moment error of 0.05 rad/s^2 over 2 s and its w row
    /// by 0.1 m/s^2 over 1 s that an accelerometer measures; the states and the accelerometer
    /// read with white noise. With the true parameters, the measured error of each driven row
    /// is its process's window mean (analytic), and the undriven u row's lies within the
    /// noise's resolution.
    #[test]
    fn the_error_of_a_driven_row_is_found_and_an_exact_row_has_none() {
        let dt = 0.02;
        let a = DMatrix::from_row_slice(
            4,
            4,
            &[
                -0.437, -0.621, 6.777, -9.76, //
                -0.605, -4.236, 18.149, -0.93, //
                -0.112, -2.008, -3.535, 0.0, //
                0.0, 0.0, 1.0, 0.0,
            ],
        );
        let b = DMatrix::from_row_slice(4, 1, &[13.444, -1.077, -37.329, 0.0]);
        let (sigma_q, tau_q, sigma_w, tau_w) = (0.05, 2.0, 0.1, 1.0);
        let noise = [0.1, 0.1, 0.002, 0.002];
        let accel_noise = 0.05;
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let mut gauss = move || -> f64 { StandardNormal.sample(&mut rng) };
        let substeps = 10;
        let h = dt / substeps as f64;
        let (mut x, mut e_q, mut e_w) = (DVector::<f64>::zeros(4), 0.0f64, 0.0f64);
        let mut maneuvers = Vec::new();
        for _ in 0..8 {
            let len = 2500;
            let u = DMatrix::from_fn(len, 1, |k, _| {
                let t = k as f64 * dt;
                let phase = (t / 0.5) as usize % 8;
                [0.02, -0.02, 0.0, 0.0, 0.01, -0.01, 0.0, 0.0][phase]
            });
            let mut z = DMatrix::zeros(len, 5);
            for k in 0..len {
                let x_dot_w = (a.row(1) * &x)[0] + b[(1, 0)] * u[(k, 0)] + e_w;
                for j in 0..4 {
                    z[(k, j)] = x[j] + noise[j] * gauss();
                }
                z[(k, 4)] = x_dot_w + accel_noise * gauss();
                for _ in 0..substeps {
                    let mut x_dot = &a * &x + &b * u[(k, 0)];
                    x_dot[1] += e_w;
                    x_dot[2] += e_q;
                    x += x_dot * h;
                    e_q += -e_q / tau_q * h + sigma_q * (2.0 * h / tau_q).sqrt() * gauss();
                    e_w += -e_w / tau_w * h + sigma_w * (2.0 * h / tau_w).sqrt() * gauss();
                }
            }
            maneuvers.push(Maneuver::held(dt, u, z));
        }
        let structure = Structure {
            states: ["u_mps", "w_mps", "q_radps", "theta_rad"]
                .map(str::to_owned)
                .to_vec(),
            inputs: vec!["elevator_rad".to_owned()],
            free_a: Vec::new(),
            free_b: Vec::new(),
            free_bias: Vec::new(),
            estimate_x0: false,
            extra_outputs: vec![ExtraOutput {
                name: "accel_z_mps2".to_owned(),
                row: Some(1),
                c_offset: DVector::zeros(4),
            }],
            unmeasured: Vec::new(),
        };
        let p = Parameters {
            a,
            b,
            bias: vec![DVector::zeros(4); maneuvers.len()],
            x0: vec![DVector::zeros(4); maneuvers.len()],
        };
        let errors = row_errors(&structure, &p, &maneuvers);
        let row = |name: &str| errors.iter().find(|e| e.row == name).expect("row measured");
        let (q, w, u) = (row("q_radps"), row("w_mps"), row("u_mps"));
        assert_eq!(q.source, "derivative");
        assert_eq!(w.source, "accel_z_mps2");
        let want_q = sigma_q * window_mean_variance(tau_q, WINDOW_S).sqrt();
        let want_w = sigma_w * window_mean_variance(tau_w, WINDOW_S).sqrt();
        assert!(
            (q.std / want_q - 1.0).abs() < 0.15,
            "{q:?} against {want_q}"
        );
        assert!(
            (w.std / want_w - 1.0).abs() < 0.15,
            "{w:?} against {want_w}"
        );
        // The window mean's correlation time is longer than the process's, by under a window.
        assert!(q.tau_s > 0.8 * tau_q && q.tau_s < tau_q + WINDOW_S, "{q:?}");
        assert!(w.tau_s > 0.8 * tau_w && w.tau_s < tau_w + WINDOW_S, "{w:?}");
        // The u row has no error: what is measured is within the noise's resolution.
        assert!(u.std < 0.5 * u.resolution, "{u:?}");
    }

    #[test]
    fn an_exponential_correlation_is_found_at_its_time_constant() {
        // AR(1) with phi = exp(-1/20): correlation time 20 samples.
        let phi = (-1.0f64 / 20.0).exp();
        let mut x = 0.0;
        let mut state = 12345u64;
        let series: Vec<f64> = (0..200_000)
            .map(|_| {
                state = state
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                let u = (state >> 11) as f64 / (1u64 << 53) as f64 - 0.5;
                x = phi * x + u;
                x
            })
            .collect();
        let tau = correlation_time(&[series]);
        assert!((tau - 20.0).abs() <= 2.0, "{tau}");
    }
}
