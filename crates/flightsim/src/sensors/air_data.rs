//! Air data (pitot-static airspeed with a lag, alpha and beta vanes) and the INS attitude
//! output.

use aerofit_core::{Euler, wrap_pi};

use super::{NormalStream, Sensor, SensorConfigError, TruthSample, non_negative, stream};

/// Pitot-static and vane errors.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct AirDataConfig {
    /// First-order lag of the pitot-static airspeed, tau \[s\] (0: no lag). Default 0.05.
    pub pitot_lag_tau_s: f64,
    /// White airspeed noise per sample [m/s]. Default 0.3.
    pub airspeed_white_std_mps: f64,
    /// White noise of the alpha and beta vanes per sample \[rad\]. Default 0.3 deg.
    pub vane_white_std_rad: f64,
}

impl Default for AirDataConfig {
    fn default() -> Self {
        Self {
            pitot_lag_tau_s: 0.05,
            airspeed_white_std_mps: 0.3,
            vane_white_std_rad: 0.3f64.to_radians(),
        }
    }
}

impl AirDataConfig {
    /// Checks that the lag and the stds are finite and `>= 0`.
    ///
    /// # Errors
    /// [`SensorConfigError`] naming the first offending field.
    pub fn validate(&self) -> Result<(), SensorConfigError> {
        non_negative("pitot_lag_tau_s", self.pitot_lag_tau_s)?;
        non_negative("airspeed_white_std_mps", self.airspeed_white_std_mps)?;
        non_negative("vane_white_std_rad", self.vane_white_std_rad)
    }
}

/// One air-data sample.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AirDataSample {
    /// Indicated (lagged, noisy) true airspeed [m/s].
    pub airspeed_mps: f64,
    /// Vane angle of attack \[rad\].
    pub alpha_rad: f64,
    /// Vane sideslip \[rad\].
    pub beta_rad: f64,
}

/// Pitot-static airspeed through a first-order lag, plus alpha and beta vanes.
///
/// The lag tau dV_m/dt = V - V_m is discretised exactly for truth that varies linearly between
/// samples (first-order hold), over the interval h between successive samples:
///
/// $$ V_{m,k} = a V_{m,k-1} + (1 - a) V_{k-1} + \left(1 - \frac{\tau (1-a)}{h}\right)
///    (V_k - V_{k-1}),\qquad a = e^{-h/\tau} $$
///
/// so that a ramp is tracked with exactly the continuous lag tau, and a constant airspeed is
/// reproduced exactly. The lag state starts at the first truth value. The vanes add white noise
/// only.
#[derive(Debug, Clone)]
pub struct AirDataSensors {
    cfg: AirDataConfig,
    /// Lag state V_m and the previous truth (time, V), `None` before the first sample.
    lag: Option<(f64, f64, f64)>,
    airspeed_white: NormalStream,
    vane_white: [NormalStream; 2],
}

impl AirDataSensors {
    /// Air-data sensors with errors `cfg` and noise from `seed`.
    pub fn new(cfg: AirDataConfig, seed: u64) -> Self {
        Self {
            lag: None,
            airspeed_white: NormalStream::new(seed, stream::AIRSPEED_WHITE),
            vane_white: [0, 1].map(|axis| NormalStream::new(seed, stream::VANE_WHITE + axis)),
            cfg,
        }
    }

    /// Advances the pitot lag to `truth` and returns the lagged airspeed (before noise).
    fn lagged_airspeed_mps(&mut self, time_s: f64, v_mps: f64) -> f64 {
        let tau_s = self.cfg.pitot_lag_tau_s;
        let v_lag_mps = match self.lag {
            None => v_mps, // initialised at the first truth value
            Some((v_m, t_prev, v_prev)) => {
                let h = time_s - t_prev;
                if h > 0.0 {
                    let one_minus_a = -(-h / tau_s).exp_m1(); // 1 - a, exact for tau = 0 too
                    let a = 1.0 - one_minus_a;
                    let ramp_gain = 1.0 - tau_s * one_minus_a / h;
                    a * v_m + one_minus_a * v_prev + ramp_gain * (v_mps - v_prev)
                } else {
                    v_m // repeated time: no lag progress
                }
            }
        };
        self.lag = Some((v_lag_mps, time_s, v_mps));
        v_lag_mps
    }
}

impl Sensor for AirDataSensors {
    type Output = AirDataSample;

    fn sample(&mut self, truth: &TruthSample) -> AirDataSample {
        let v_lag_mps = self.lagged_airspeed_mps(truth.time_s, truth.airspeed_mps);
        let vane = self.cfg.vane_white_std_rad;
        AirDataSample {
            airspeed_mps: v_lag_mps + self.cfg.airspeed_white_std_mps * self.airspeed_white.draw(),
            alpha_rad: truth.alpha_rad + vane * self.vane_white[0].draw(),
            beta_rad: truth.beta_rad + vane * self.vane_white[1].draw(),
        }
    }
}

/// INS attitude output errors (white, per sample).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct InsAttitudeConfig {
    /// Roll error \[rad\]. Default 0.2 deg.
    pub phi_std_rad: f64,
    /// Pitch error \[rad\]. Default 0.2 deg.
    pub theta_std_rad: f64,
    /// Yaw error \[rad\]. Default 0.5 deg.
    pub psi_std_rad: f64,
}

impl Default for InsAttitudeConfig {
    fn default() -> Self {
        Self {
            phi_std_rad: 0.2f64.to_radians(),
            theta_std_rad: 0.2f64.to_radians(),
            psi_std_rad: 0.5f64.to_radians(),
        }
    }
}

impl InsAttitudeConfig {
    /// Checks that the three stds are finite and `>= 0`.
    ///
    /// # Errors
    /// [`SensorConfigError`] naming the first offending field.
    pub fn validate(&self) -> Result<(), SensorConfigError> {
        non_negative("phi_std_rad", self.phi_std_rad)?;
        non_negative("theta_std_rad", self.theta_std_rad)?;
        non_negative("psi_std_rad", self.psi_std_rad)
    }
}

/// Attitude from an INS: truth Euler angles plus white noise, psi wrapped to [-pi, pi).
#[derive(Debug, Clone)]
pub struct InsAttitude {
    cfg: InsAttitudeConfig,
    white: [NormalStream; 3],
}

impl InsAttitude {
    /// An INS attitude output with errors `cfg` and noise from `seed`.
    pub fn new(cfg: InsAttitudeConfig, seed: u64) -> Self {
        Self {
            white: NormalStream::axes(seed, stream::INS_ATTITUDE_WHITE),
            cfg,
        }
    }
}

impl Sensor for InsAttitude {
    type Output = Euler;

    fn sample(&mut self, truth: &TruthSample) -> Euler {
        let c = &self.cfg;
        let n = NormalStream::draw3(
            &mut self.white,
            [c.phi_std_rad, c.theta_std_rad, c.psi_std_rad],
        );
        Euler {
            phi_rad: truth.euler.phi_rad + n.x,
            theta_rad: truth.euler.theta_rad + n.y,
            psi_rad: wrap_pi(truth.euler.psi_rad + n.z),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sensors::test_support::{ARITH_TOL, K_SIGMA, assert_white, correlation, truth_at};
    use approx::assert_abs_diff_eq;

    #[test]
    fn pitot_lag_step_reaches_63_percent_after_tau() {
        // Noise off. A step of the truth between two samples h apart is, for the first-order
        // hold, a ramp over [t0 - h, t0]; the exact response at t0 + s is
        // 1 - (tau/h) (1 - e^{-h/tau}) e^{-s/tau}, which differs from 1 - e^{-1} at s = tau by
        // e^{-1} h / (2 tau) to first order.
        let cfg = AirDataConfig {
            airspeed_white_std_mps: 0.0,
            vane_white_std_rad: 0.0,
            ..AirDataConfig::default()
        };
        let tau = cfg.pitot_lag_tau_s;
        for h in [0.01, 0.005, 0.001] {
            let mut air = AirDataSensors::new(cfg.clone(), 6);
            let (v0, v1) = (20.0, 30.0);
            let k_step = 10;
            let mut out = Vec::new();
            for k in 0..k_step + 200 {
                let truth = TruthSample {
                    time_s: k as f64 * h,
                    airspeed_mps: if k < k_step { v0 } else { v1 },
                    ..TruthSample::default()
                };
                out.push(air.sample(&truth).airspeed_mps);
            }
            // Initialised at the first truth value, so a constant airspeed is exact.
            assert_abs_diff_eq!(out[k_step - 1], v0, epsilon = ARITH_TOL);
            for (j, &v) in out[k_step..].iter().enumerate() {
                let s = j as f64 * h;
                let frac = 1.0 - tau / h * (1.0 - (-h / tau).exp()) * (-s / tau).exp();
                assert_abs_diff_eq!((v - v0) / (v1 - v0), frac, epsilon = ARITH_TOL);
            }
            // One tau after the step the sampled output is at 1 - e^{-1} = 63 %, within the
            // ramp effect: |(tau/h)(1 - e^{-h/tau}) - 1| <= h / (2 tau) for every h > 0.
            let m = (tau / h).round() as usize;
            let reached = (out[k_step + m] - v0) / (v1 - v0);
            let ramp_bound = (-1.0f64).exp() * h / (2.0 * tau);
            assert_abs_diff_eq!(reached, 1.0 - (-1.0f64).exp(), epsilon = ramp_bound);
        }
    }

    #[test]
    fn air_data_white_noise_statistics() {
        const N: usize = 20_000;
        let cfg = AirDataConfig::default();
        let mut air = AirDataSensors::new(cfg.clone(), 7);
        let mut e = vec![Vec::new(); 3];
        for k in 0..N {
            let truth = TruthSample {
                airspeed_mps: 20.0, // constant: the lag is exact and only the noise remains
                ..truth_at(0.02 * k as f64)
            };
            let m = air.sample(&truth);
            e[0].push(m.airspeed_mps - truth.airspeed_mps);
            e[1].push(m.alpha_rad - truth.alpha_rad);
            e[2].push(m.beta_rad - truth.beta_rad);
        }
        assert_white(&e[0], cfg.airspeed_white_std_mps);
        assert_white(&e[1], cfg.vane_white_std_rad);
        assert_white(&e[2], cfg.vane_white_std_rad);
        assert!(correlation(&e[1], &e[2]).abs() < K_SIGMA / (N as f64).sqrt());
    }

    #[test]
    fn ins_attitude_noise_and_wrapping() {
        const N: usize = 20_000;
        let cfg = InsAttitudeConfig::default();
        let mut ins = InsAttitude::new(cfg.clone(), 8);
        let psi_truth = std::f64::consts::PI - 0.002; // noise often crosses +pi
        let mut e = vec![Vec::new(); 3];
        for k in 0..N {
            let mut truth = truth_at(0.02 * k as f64);
            truth.euler.psi_rad = psi_truth;
            let m = ins.sample(&truth);
            assert!((-std::f64::consts::PI..std::f64::consts::PI).contains(&m.psi_rad));
            e[0].push(m.phi_rad - truth.euler.phi_rad);
            e[1].push(m.theta_rad - truth.euler.theta_rad);
            e[2].push(wrap_pi(m.psi_rad - psi_truth));
        }
        assert_white(&e[0], cfg.phi_std_rad);
        assert_white(&e[1], cfg.theta_std_rad);
        assert_white(&e[2], cfg.psi_std_rad);
    }
}
