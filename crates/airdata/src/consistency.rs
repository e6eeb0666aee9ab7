//! Whether the estimate can be trusted, row by row: a chi-square test of Filter 2's
//! normalised innovations over a sliding window (Bar-Shalom, Li & Kirubarajan 2001,
//! Sec. 5.4.2), so that a user sees the stretches where the filter's bounds do not hold.
//!
//! A consistent filter's NIS values are chi-square with their innovations' dimension m. The
//! window is exponential, weight w_i = exp(-(t - t_i) / tau), so the test needs no buffer:
//! the weighted sum S = sum w_i NIS_i has mean E = sum w_i m_i and variance
//! V = 2 sum w_i^2 m_i, and is taken as the scaled chi-square c chi2(nu) with those moments
//! (c = V / 2E, nu = 2 E^2 / V; Satterthwaite). Only the upper tail is tested: an NIS sum
//! too large says the errors exceed the bounds. (An NIS that stays small says nothing of the
//! estimate's truth: a filter can fit its measurements with a wrong wind and a wrong
//! airspeed together, which only a reference shows.)

use crate::Innovation;

/// Settings of the consistency test.
#[derive(Clone, Debug, PartialEq)]
pub struct ConsistencyConfig {
    /// The window's time constant tau [s]: long enough to hold tens of updates at GPS
    /// rates, short against a flight's stretches of trouble.
    pub window_s: f64,
    /// The test's upper-tail threshold as a standard-normal quantile: 3.09 is a false-alarm
    /// probability of 1e-3 per test.
    pub threshold_z: f64,
    /// The degrees of freedom the window must hold before it gives a verdict (5 updates of
    /// velocity and attitude).
    pub min_dof: f64,
}

impl Default for ConsistencyConfig {
    fn default() -> Self {
        Self {
            window_s: 10.0,
            threshold_z: 3.09,
            min_dof: 30.0,
        }
    }
}

/// The running test.
#[derive(Clone, Debug, PartialEq)]
pub struct ConsistencyMonitor {
    cfg: ConsistencyConfig,
    /// Time the sums are decayed to [s].
    time_s: Option<f64>,
    /// sum w NIS, sum w m, sum w^2 m.
    weighted_nis: f64,
    weighted_dof: f64,
    weighted_sq_dof: f64,
}

/// Largest NIS per degree of freedom taken into the sum: an infinite one (a singular
/// innovation covariance) would otherwise hold the verdict forever.
const MAX_NIS_PER_DOF: f64 = 1e3;

impl ConsistencyMonitor {
    /// An empty window.
    pub fn new(cfg: ConsistencyConfig) -> Self {
        Self {
            cfg,
            time_s: None,
            weighted_nis: 0.0,
            weighted_dof: 0.0,
            weighted_sq_dof: 0.0,
        }
    }

    /// Ages the window to `time_s` [s].
    pub fn advance(&mut self, time_s: f64) {
        if let Some(t0) = self.time_s {
            let decay = (-(time_s - t0).max(0.0) / self.cfg.window_s).exp();
            self.weighted_nis *= decay;
            self.weighted_dof *= decay;
            self.weighted_sq_dof *= decay * decay;
        }
        self.time_s = Some(time_s);
    }

    /// Takes an update's innovation at `time_s` [s] (rejected ones too: their NIS is the
    /// evidence).
    pub fn add(&mut self, time_s: f64, innovation: &Innovation) {
        self.advance(time_s);
        let m = innovation.dof as f64;
        let nis = if innovation.nis.is_nan() {
            MAX_NIS_PER_DOF * m
        } else {
            innovation.nis.min(MAX_NIS_PER_DOF * m)
        };
        self.weighted_nis += nis;
        self.weighted_dof += m;
        self.weighted_sq_dof += m;
    }

    /// The window's NIS sum and the threshold it is tested against, once the window holds
    /// [`ConsistencyConfig::min_dof`].
    pub fn statistic(&self) -> Option<(f64, f64)> {
        let (e, var) = (self.weighted_dof, 2.0 * self.weighted_sq_dof);
        let nu = 2.0 * e * e / var.max(f64::MIN_POSITIVE);
        if nu.is_nan() || nu < self.cfg.min_dof {
            return None;
        }
        let scale = var / (2.0 * e);
        Some((
            self.weighted_nis,
            scale * chi2_quantile(nu, self.cfg.threshold_z),
        ))
    }

    /// Whether the window's innovations are consistent with the filter's covariance
    /// (`None` before the window holds enough of them).
    pub fn consistent(&self) -> Option<bool> {
        self.statistic().map(|(sum, threshold)| sum <= threshold)
    }
}

/// The chi-square quantile with `nu` degrees of freedom at standard-normal quantile `z`
/// (Wilson & Hilferty 1931): nu (1 - 2/(9 nu) + z sqrt(2/(9 nu)))^3, within 0.5% for
/// nu >= 10 in the upper tail.
fn chi2_quantile(nu: f64, z: f64) -> f64 {
    let a = 2.0 / (9.0 * nu);
    nu * (1.0 - a + z * a.sqrt()).powi(3)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn innovation(nis: f64, dof: usize) -> Innovation {
        Innovation {
            nis,
            dof,
            accepted: true,
            inflated: false,
        }
    }

    /// Wilson-Hilferty against tabulated quantiles: chi2(30) at 0.999 is 59.70, chi2(100)
    /// at 0.999 is 149.45.
    #[test]
    fn the_chi_square_quantile_matches_the_tables() {
        assert!((chi2_quantile(30.0, 3.0902) - 59.70).abs() < 0.3);
        assert!((chi2_quantile(100.0, 3.0902) - 149.45).abs() < 0.5);
    }

    /// NIS values drawn as chi-square(6) (sums of six squared standard normals from a
    /// fixed-seed generator) pass the test at 5 Hz, nearly always; the same values three
    /// times as large (errors sqrt 3 beyond the bounds) fail it once the window fills.
    #[test]
    fn a_consistent_stream_passes_and_an_overconfident_one_fails() {
        // xorshift64* and Box-Muller: a reproducible normal stream without a dependency.
        let mut state = 0x9E37_79B9_7F4A_7C15_u64;
        let mut uniform = || {
            state ^= state >> 12;
            state ^= state << 25;
            state ^= state >> 27;
            (state.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11) as f64 / (1u64 << 53) as f64
        };
        let mut normal = || {
            let (u1, u2) = (uniform().max(1e-300), uniform());
            (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
        };
        let nis: Vec<f64> = (0..3000)
            .map(|_| (0..6).map(|_| normal().powi(2)).sum())
            .collect();
        for (factor, expect_consistent) in [(1.0, true), (3.0, false)] {
            let mut monitor = ConsistencyMonitor::new(ConsistencyConfig::default());
            let (mut checked, mut agree) = (0, 0);
            for (k, x) in nis.iter().enumerate() {
                monitor.add(0.2 * k as f64, &innovation(factor * x, 6));
                if let Some(c) = monitor.consistent() {
                    checked += 1;
                    agree += usize::from(c == expect_consistent);
                }
            }
            assert!(checked > 2900, "{checked} verdicts");
            let share = agree as f64 / checked as f64;
            assert!(
                share >= 0.99,
                "factor {factor}: {share:.4} of the verdicts as expected"
            );
        }
    }

    /// An infinite NIS counts as a large one and ages out of the window.
    #[test]
    fn an_infinite_nis_ages_out() {
        let mut monitor = ConsistencyMonitor::new(ConsistencyConfig::default());
        for k in 0..100 {
            monitor.add(0.2 * k as f64, &innovation(6.0, 6));
        }
        monitor.add(20.0, &innovation(f64::INFINITY, 6));
        assert_eq!(monitor.consistent(), Some(false));
        for k in 1..=1000 {
            monitor.add(20.0 + 0.2 * k as f64, &innovation(6.0, 6));
        }
        assert_eq!(monitor.consistent(), Some(true));
    }
}
