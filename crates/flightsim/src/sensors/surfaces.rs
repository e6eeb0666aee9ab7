//! Control-surface position sensors (potentiometers) and the propeller rpm counter.

use super::{
    NormalStream, RateGate, Sensor, SensorConfigError, TruthSample, non_negative, positive, stream,
};

/// Control-surface position sensor (potentiometer) errors, the same for the three surfaces.
///
/// $$ \tilde\delta = \delta + b_\delta + n_\delta $$ [thesis (3.23)], with b drawn once per
/// surface.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SurfaceConfig {
    /// White noise per sample \[rad\]. Default 0.7 deg, the level of the thesis simulation
    /// [thesis §4.3].
    pub white_std_rad: f64,
    /// Constant bias, drawn once per surface \[rad\]. Default 0.1 deg.
    pub bias_std_rad: f64,
}

impl Default for SurfaceConfig {
    fn default() -> Self {
        Self {
            white_std_rad: 0.7f64.to_radians(),
            bias_std_rad: 0.1f64.to_radians(),
        }
    }
}

impl SurfaceConfig {
    /// Checks that both stds are finite and `>= 0`.
    ///
    /// # Errors
    /// [`SensorConfigError`] naming the first offending field.
    pub fn validate(&self) -> Result<(), SensorConfigError> {
        non_negative("white_std_rad", self.white_std_rad)?;
        non_negative("bias_std_rad", self.bias_std_rad)
    }
}

/// Elevator, aileron and rudder position sensors [thesis (3.23)]. Output order
/// `[elevator, aileron, rudder]` \[rad\].
#[derive(Debug, Clone)]
pub struct SurfaceSensors {
    cfg: SurfaceConfig,
    bias_rad: [f64; 3],
    white: [NormalStream; 3],
}

impl SurfaceSensors {
    /// Surface sensors with errors `cfg` and noise from `seed`; the biases are drawn here.
    pub fn new(cfg: SurfaceConfig, seed: u64) -> Self {
        let mut bias = NormalStream::axes(seed, stream::SURFACE_BIAS);
        let b = NormalStream::draw3(&mut bias, [cfg.bias_std_rad; 3]);
        Self {
            bias_rad: [b.x, b.y, b.z],
            white: NormalStream::axes(seed, stream::SURFACE_WHITE),
            cfg,
        }
    }

    /// The realised biases `[elevator, aileron, rudder]` \[rad\], for the log sidecar.
    pub fn bias_rad(&self) -> [f64; 3] {
        self.bias_rad
    }
}

impl Sensor for SurfaceSensors {
    type Output = [f64; 3];

    fn sample(&mut self, truth: &TruthSample) -> [f64; 3] {
        let n = NormalStream::draw3(&mut self.white, [self.cfg.white_std_rad; 3]);
        [
            truth.elevator_rad + self.bias_rad[0] + n.x, // (3.23)
            truth.aileron_rad + self.bias_rad[1] + n.y,
            truth.rudder_rad + self.bias_rad[2] + n.z,
        ]
    }
}

/// Propeller speed sensor settings.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct RpmConfig {
    /// Sample rate \[Hz\]. Default 5, as the thesis's speed controllers logged it [thesis §5.1].
    pub rate_hz: f64,
    /// White noise per sample [rev/min]. Default 10.
    pub white_std_rpm: f64,
}

impl Default for RpmConfig {
    fn default() -> Self {
        Self {
            rate_hz: 5.0,
            white_std_rpm: 10.0,
        }
    }
}

impl RpmConfig {
    /// Checks the rate `> 0` and the std `>= 0`, both finite.
    ///
    /// # Errors
    /// [`SensorConfigError`] naming the first offending field.
    pub fn validate(&self) -> Result<(), SensorConfigError> {
        positive("rate_hz", self.rate_hz)?;
        non_negative("white_std_rpm", self.white_std_rpm)
    }
}

/// Propeller speed from the electronic speed controller: truth plus white noise, at `rate_hz`
/// on the multiples of 1/rate (`None` in between).
#[derive(Debug, Clone)]
pub struct RpmSensor {
    cfg: RpmConfig,
    gate: RateGate,
    white: NormalStream,
}

impl RpmSensor {
    /// An rpm sensor with settings `cfg` and noise from `seed`.
    pub fn new(cfg: RpmConfig, seed: u64) -> Self {
        Self {
            gate: RateGate::new(cfg.rate_hz),
            white: NormalStream::new(seed, stream::RPM_WHITE),
            cfg,
        }
    }
}

impl Sensor for RpmSensor {
    type Output = Option<f64>;

    fn sample(&mut self, truth: &TruthSample) -> Option<f64> {
        self.gate
            .due(truth.time_s)
            .then(|| truth.rpm + self.cfg.white_std_rpm * self.white.draw())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sensors::test_support::{assert_white, truth_at};

    #[test]
    fn surface_noise_and_bias_statistics() {
        const N: usize = 20_000;
        const N_SEEDS: usize = 5_000;
        let cfg = SurfaceConfig::default();
        let mut s = SurfaceSensors::new(cfg.clone(), 4);
        let bias = s.bias_rad();
        let mut err = vec![Vec::new(); 3];
        for k in 0..N {
            let truth = truth_at(0.02 * k as f64);
            let m = s.sample(&truth);
            let t = [truth.elevator_rad, truth.aileron_rad, truth.rudder_rad];
            for i in 0..3 {
                err[i].push(m[i] - t[i] - bias[i]);
            }
        }
        for e in &err {
            assert_white(e, cfg.white_std_rad);
        }
        let biases: Vec<f64> = (0..N_SEEDS as u64)
            .map(|seed| SurfaceSensors::new(cfg.clone(), seed).bias_rad()[1])
            .collect();
        assert_white(&biases, cfg.bias_std_rad);
    }

    #[test]
    fn rpm_at_five_hz_with_white_noise() {
        const N_FIXES: usize = 10_000;
        let cfg = RpmConfig::default();
        let mut rpm = RpmSensor::new(cfg.clone(), 5);
        let mut err = Vec::with_capacity(N_FIXES);
        let mut n_calls = 0;
        while err.len() < N_FIXES {
            let truth = truth_at(0.02 * n_calls as f64);
            if let Some(m) = rpm.sample(&truth) {
                assert_eq!(n_calls % 10, 0);
                err.push(m - truth.rpm);
            }
            n_calls += 1;
        }
        assert_eq!(n_calls, 10 * (N_FIXES - 1) + 1);
        assert_white(&err, cfg.white_std_rpm);
    }
}
