//! Fit metrics per output: RMS, Theil inequality coefficient with its proportions, R^2,
//! residual autocorrelation.

use serde::Serialize;

/// How well a model output matches its measurement (both as perturbations from trim).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct OutputMetrics {
    /// Output name.
    pub name: String,
    /// RMS of the residual z - y (output units).
    pub rms: f64,
    /// Largest |z - y|.
    pub max_abs: f64,
    /// Theil inequality coefficient U = rms(z - y) / (rms(z) + rms(y)), 0 perfect, 1 useless.
    pub theil_u: f64,
    /// Bias proportion of U^2 (mean error).
    pub theil_bias: f64,
    /// Variance proportion (unequal spreads).
    pub theil_variance: f64,
    /// Covariance proportion (unsystematic error); the three sum to 1.
    pub theil_covariance: f64,
    /// Coefficient of determination 1 - SS_res / SS_tot.
    pub r2: f64,
    /// Residual autocorrelation at lags 1, 5, 25 samples.
    pub residual_autocorrelation: [f64; 3],
}

fn mean(x: &[f64]) -> f64 {
    x.iter().sum::<f64>() / x.len() as f64
}

/// Metrics of measured `z` against model `y`.
///
/// # References
/// Theil, *Applied Economic Forecasting*, 1966; Jategaonkar, *Flight Vehicle System
/// Identification*, 2nd ed., §11.3 (U <= 0.25-0.3 as the acceptance line).
pub fn output_metrics(name: &str, z: &[f64], y: &[f64]) -> OutputMetrics {
    let n = z.len().min(y.len());
    let (z, y) = (&z[..n], &y[..n]);
    let e: Vec<f64> = z.iter().zip(y).map(|(a, b)| a - b).collect();
    let rms = |v: &[f64]| (v.iter().map(|x| x * x).sum::<f64>() / v.len() as f64).sqrt();
    let rms_e = rms(&e);
    let denom = rms(z) + rms(y);
    let theil_u = if denom > 0.0 { rms_e / denom } else { 0.0 };
    let (mz, my) = (mean(z), mean(y));
    let sd = |v: &[f64], m: f64| {
        (v.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / v.len() as f64).sqrt()
    };
    let (sz, sy) = (sd(z, mz), sd(y, my));
    let corr = if sz > 0.0 && sy > 0.0 {
        z.iter()
            .zip(y)
            .map(|(a, b)| (a - mz) * (b - my))
            .sum::<f64>()
            / (n as f64 * sz * sy)
    } else {
        0.0
    };
    let mse = rms_e * rms_e;
    let (theil_bias, theil_variance, theil_covariance) = if mse > 0.0 {
        (
            (mz - my).powi(2) / mse,
            (sz - sy).powi(2) / mse,
            2.0 * (1.0 - corr) * sz * sy / mse,
        )
    } else {
        (0.0, 0.0, 0.0)
    };
    let ss_tot: f64 = z.iter().map(|a| (a - mz) * (a - mz)).sum();
    let ss_res: f64 = e.iter().map(|x| x * x).sum();
    let me = mean(&e);
    let var_e: f64 = e.iter().map(|x| (x - me) * (x - me)).sum();
    let acf = |lag: usize| {
        if lag >= n || var_e <= 0.0 {
            return 0.0;
        }
        (0..n - lag)
            .map(|k| (e[k] - me) * (e[k + lag] - me))
            .sum::<f64>()
            / var_e
    };
    OutputMetrics {
        name: name.to_owned(),
        rms: rms_e,
        max_abs: e.iter().fold(0.0, |m, x| m.max(x.abs())),
        theil_u,
        theil_bias,
        theil_variance,
        theil_covariance,
        r2: if ss_tot > 0.0 {
            1.0 - ss_res / ss_tot
        } else {
            f64::NAN
        },
        residual_autocorrelation: [acf(1), acf(5), acf(25)],
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn perfect_fit_and_useless_fit() {
        let z: Vec<f64> = (0..100).map(|k| (k as f64 * 0.1).sin()).collect();
        let perfect = output_metrics("x", &z, &z);
        assert!(perfect.theil_u.abs() < 1e-15 && (perfect.r2 - 1.0).abs() < 1e-15);
        let zero = vec![0.0; 100];
        let useless = output_metrics("x", &z, &zero);
        assert!((useless.theil_u - 1.0).abs() < 1e-12, "U = 1 for y = 0");
        // Proportions sum to one.
        let off: Vec<f64> = z.iter().map(|v| 0.8 * v + 0.1).collect();
        let m = output_metrics("x", &z, &off);
        assert!((m.theil_bias + m.theil_variance + m.theil_covariance - 1.0).abs() < 1e-9);
    }
}
