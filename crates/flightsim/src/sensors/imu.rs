//! The strapdown IMU: turn-on bias, Gauss-Markov drift and white noise on the gyros and
//! accelerometers [thesis (4.2)], [thesis (4.3)].

use nalgebra::Vector3;

use super::{
    GaussMarkov, NormalStream, Sensor, SensorConfigError, TruthSample, advance3, interval_s,
    non_negative, positive, stream,
};

/// Error parameters of an IMU (1-sigma, per axis, identical on the three axes).
///
/// Measured rate and specific force [thesis (4.2)], [thesis (4.3)]:
///
/// $$ \tilde\omega = \omega + b_{g,0} + b_g(t) + n_g,\qquad
///    \tilde f = f + b_{a,0} + b_a(t) + n_a $$
///
/// with b_0 a turn-on bias drawn once, b(t) a first-order Gauss-Markov drift that starts at
/// zero, and n white noise per sample.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct ImuGrade {
    /// Grade name (`"consumer"`, `"tactical"` or a user's own).
    pub name: &'static str,
    /// Gyro white noise per sample [rad/s].
    pub gyro_white_std_radps: f64,
    /// Gyro turn-on bias b_{g,0} [rad/s].
    pub gyro_turn_on_bias_std_radps: f64,
    /// Gyro Gauss-Markov drift, stationary std [rad/s].
    pub gyro_drift_std_radps: f64,
    /// Gyro drift correlation time \[s\].
    pub gyro_drift_tau_s: f64,
    /// Accelerometer white noise per sample [m/s^2].
    pub accel_white_std_mps2: f64,
    /// Accelerometer turn-on bias b_{a,0} [m/s^2].
    pub accel_turn_on_bias_std_mps2: f64,
    /// Accelerometer Gauss-Markov drift, stationary std [m/s^2].
    pub accel_drift_std_mps2: f64,
    /// Accelerometer drift correlation time \[s\].
    pub accel_drift_tau_s: f64,
}

impl ImuGrade {
    /// A consumer-grade MEMS IMU of the Analog Devices ADIS16405 class, the IMU of the thesis's
    /// flight tests [thesis §5.1, Fig. 4.7]: gyro white 0.1 deg/s, turn-on bias 0.3 deg/s,
    /// drift 0.02 deg/s (tau 300 s); accelerometer white 0.05 m/s^2, turn-on bias 0.05 m/s^2, no
    /// drift.
    ///
    /// The thesis names the unit but tabulates no error figures; these are the values of the
    /// project's JSBSim test flights (flights/README.md, sensor table).
    pub fn consumer() -> Self {
        Self {
            name: "consumer",
            gyro_white_std_radps: 0.1f64.to_radians(),
            gyro_turn_on_bias_std_radps: 0.3f64.to_radians(),
            gyro_drift_std_radps: 0.02f64.to_radians(),
            gyro_drift_tau_s: 300.0,
            accel_white_std_mps2: 0.05,
            accel_turn_on_bias_std_mps2: 0.05,
            accel_drift_std_mps2: 0.0,
            accel_drift_tau_s: 300.0,
        }
    }

    /// A tactical-grade IMU: gyro white 0.02 deg/s, turn-on bias 0.003 deg/s, drift
    /// 0.0005 deg/s (tau 300 s); accelerometer white 0.01 m/s^2, turn-on bias 0.005 m/s^2, no
    /// drift (flights/README.md, sensor table).
    pub fn tactical() -> Self {
        Self {
            name: "tactical",
            gyro_white_std_radps: 0.02f64.to_radians(),
            gyro_turn_on_bias_std_radps: 0.003f64.to_radians(),
            gyro_drift_std_radps: 0.0005f64.to_radians(),
            gyro_drift_tau_s: 300.0,
            accel_white_std_mps2: 0.01,
            accel_turn_on_bias_std_mps2: 0.005,
            accel_drift_std_mps2: 0.0,
            accel_drift_tau_s: 300.0,
        }
    }

    /// `"consumer"` or `"tactical"`.
    pub fn from_name(name: &str) -> Option<Self> {
        match name {
            "consumer" => Some(Self::consumer()),
            "tactical" => Some(Self::tactical()),
            _ => None,
        }
    }

    /// Checks that every std is finite and `>= 0` and every tau finite and `> 0`.
    ///
    /// # Errors
    /// [`SensorConfigError`] naming the first offending field.
    pub fn validate(&self) -> Result<(), SensorConfigError> {
        non_negative("gyro_white_std_radps", self.gyro_white_std_radps)?;
        non_negative(
            "gyro_turn_on_bias_std_radps",
            self.gyro_turn_on_bias_std_radps,
        )?;
        non_negative("gyro_drift_std_radps", self.gyro_drift_std_radps)?;
        positive("gyro_drift_tau_s", self.gyro_drift_tau_s)?;
        non_negative("accel_white_std_mps2", self.accel_white_std_mps2)?;
        non_negative(
            "accel_turn_on_bias_std_mps2",
            self.accel_turn_on_bias_std_mps2,
        )?;
        non_negative("accel_drift_std_mps2", self.accel_drift_std_mps2)?;
        positive("accel_drift_tau_s", self.accel_drift_tau_s)
    }
}

impl Default for ImuGrade {
    /// [`ImuGrade::consumer`].
    fn default() -> Self {
        Self::consumer()
    }
}

/// One IMU sample.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ImuSample {
    /// Measured inertial angular rate, body axes [rad/s].
    pub gyro_radps: Vector3<f64>,
    /// Measured specific force, body axes [m/s^2].
    pub accel_mps2: Vector3<f64>,
}

/// A strapdown IMU at the CG, aligned with the body axes [thesis (4.2)], [thesis (4.3)].
///
/// The drift is propagated over the interval between successive `time_s` values; the first
/// sample has zero drift. Call [`ImuGrade::validate`] on user-supplied grades first: `new` is
/// infallible, and a negative std only flips the sign of a symmetric noise.
#[derive(Debug, Clone)]
pub struct Imu {
    grade: ImuGrade,
    gyro_bias_radps: Vector3<f64>,
    accel_bias_mps2: Vector3<f64>,
    gyro_drift: [GaussMarkov; 3],
    accel_drift: [GaussMarkov; 3],
    gyro_white: [NormalStream; 3],
    accel_white: [NormalStream; 3],
    last_time_s: Option<f64>,
}

impl Imu {
    /// An IMU of `grade` with noise from `seed`; the turn-on biases are drawn here.
    pub fn new(grade: ImuGrade, seed: u64) -> Self {
        let mut gyro_bias = NormalStream::axes(seed, stream::GYRO_BIAS);
        let mut accel_bias = NormalStream::axes(seed, stream::ACCEL_BIAS);
        let gyro_bias_radps =
            NormalStream::draw3(&mut gyro_bias, [grade.gyro_turn_on_bias_std_radps; 3]);
        let accel_bias_mps2 =
            NormalStream::draw3(&mut accel_bias, [grade.accel_turn_on_bias_std_mps2; 3]);
        let drift = |std: f64, tau_s: f64, id: u64| {
            NormalStream::axes(seed, id).map(|s| GaussMarkov::at_zero(std, tau_s, s))
        };
        Self {
            gyro_drift: drift(
                grade.gyro_drift_std_radps,
                grade.gyro_drift_tau_s,
                stream::GYRO_DRIFT,
            ),
            accel_drift: drift(
                grade.accel_drift_std_mps2,
                grade.accel_drift_tau_s,
                stream::ACCEL_DRIFT,
            ),
            gyro_white: NormalStream::axes(seed, stream::GYRO_WHITE),
            accel_white: NormalStream::axes(seed, stream::ACCEL_WHITE),
            gyro_bias_radps,
            accel_bias_mps2,
            grade,
            last_time_s: None,
        }
    }

    /// The realised gyro turn-on bias b_{g,0} [rad/s] (drift excluded), for the log sidecar.
    pub fn gyro_bias_radps(&self) -> Vector3<f64> {
        self.gyro_bias_radps
    }

    /// The realised accelerometer turn-on bias b_{a,0} [m/s^2] (drift excluded).
    pub fn accel_bias_mps2(&self) -> Vector3<f64> {
        self.accel_bias_mps2
    }

    /// The grade this IMU was built with.
    pub fn grade(&self) -> &ImuGrade {
        &self.grade
    }
}

impl Sensor for Imu {
    type Output = ImuSample;

    fn sample(&mut self, truth: &TruthSample) -> ImuSample {
        let dt_s = interval_s(&mut self.last_time_s, truth.time_s);
        let gyro_drift = advance3(&mut self.gyro_drift, dt_s);
        let accel_drift = advance3(&mut self.accel_drift, dt_s);
        let g = &self.grade;
        let gyro_white = NormalStream::draw3(&mut self.gyro_white, [g.gyro_white_std_radps; 3]);
        let accel_white = NormalStream::draw3(&mut self.accel_white, [g.accel_white_std_mps2; 3]);
        ImuSample {
            // (4.2)
            gyro_radps: truth.omega_body_radps + self.gyro_bias_radps + gyro_drift + gyro_white,
            // (4.3)
            accel_mps2: truth.f_body_mps2 + self.accel_bias_mps2 + accel_drift + accel_white,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sensors::test_support::{
        K_SIGMA, assert_white, correlation, mean_std, truth_at, zero_grade,
    };
    use approx::assert_abs_diff_eq;

    #[test]
    fn imu_white_noise_has_configured_std_and_zero_mean() {
        const N: usize = 20_000;
        let grade = ImuGrade {
            gyro_white_std_radps: 0.002,
            accel_white_std_mps2: 0.05,
            ..zero_grade()
        };
        let mut imu = Imu::new(grade.clone(), 5);
        let mut gyro_err = vec![Vec::new(); 3];
        let mut accel_err = vec![Vec::new(); 3];
        for k in 0..N {
            let truth = truth_at(0.02 * k as f64);
            let s = imu.sample(&truth);
            for i in 0..3 {
                gyro_err[i].push(s.gyro_radps[i] - truth.omega_body_radps[i]);
                accel_err[i].push(s.accel_mps2[i] - truth.f_body_mps2[i]);
            }
        }
        for i in 0..3 {
            assert_white(&gyro_err[i], grade.gyro_white_std_radps);
            assert_white(&accel_err[i], grade.accel_white_std_mps2);
        }
        // Axes and instruments are independent streams.
        let r_max = K_SIGMA / (N as f64).sqrt(); // sd of r for independent series: 1/sqrt(N)
        assert!(correlation(&gyro_err[0], &gyro_err[1]).abs() < r_max);
        assert!(correlation(&gyro_err[2], &accel_err[2]).abs() < r_max);
    }

    #[test]
    fn imu_turn_on_bias_spread_across_seeds() {
        const N_SEEDS: usize = 5_000;
        let grade = ImuGrade::consumer();
        let mut gyro_x = Vec::with_capacity(N_SEEDS);
        let mut accel_z = Vec::with_capacity(N_SEEDS);
        for seed in 0..N_SEEDS as u64 {
            let imu = Imu::new(grade.clone(), seed);
            gyro_x.push(imu.gyro_bias_radps().x);
            accel_z.push(imu.accel_bias_mps2().z);
        }
        assert_white(&gyro_x, grade.gyro_turn_on_bias_std_radps);
        assert_white(&accel_z, grade.accel_turn_on_bias_std_mps2);
    }

    #[test]
    fn imu_reported_bias_is_the_one_in_the_measurements() {
        // Bias and white noise only: measured - truth - reported bias is the white noise.
        const N: usize = 10_000;
        let grade = ImuGrade {
            gyro_drift_std_radps: 0.0,
            ..ImuGrade::consumer()
        };
        let mut imu = Imu::new(grade.clone(), 21);
        let (b_g, b_a) = (imu.gyro_bias_radps(), imu.accel_bias_mps2());
        let mut gyro_err = vec![Vec::new(); 3];
        let mut accel_err = vec![Vec::new(); 3];
        for k in 0..N {
            let truth = truth_at(0.02 * k as f64);
            let s = imu.sample(&truth);
            for i in 0..3 {
                gyro_err[i].push(s.gyro_radps[i] - truth.omega_body_radps[i] - b_g[i]);
                accel_err[i].push(s.accel_mps2[i] - truth.f_body_mps2[i] - b_a[i]);
            }
        }
        for i in 0..3 {
            assert_white(&gyro_err[i], grade.gyro_white_std_radps);
            assert_white(&accel_err[i], grade.accel_white_std_mps2);
        }
    }

    #[test]
    fn imu_drift_starts_at_zero_grows_and_decorrelates_with_tau() {
        // Drift only, so measured - truth is the drift. Across seeds, Var b(t) =
        // sigma^2 (1 - e^{-2t/tau}) from b(0) = 0, and b(2 tau) regressed on b(tau) has slope
        // e^{-1}; the slope estimate has sd sqrt(Var(innovation) / (N Var b(tau))) = 1/sqrt(N).
        const N_SEEDS: usize = 10_000;
        const STEPS_PER_TAU: usize = 30;
        let grade = ImuGrade {
            gyro_drift_std_radps: 0.02f64.to_radians(),
            ..zero_grade()
        };
        let (sigma, tau) = (grade.gyro_drift_std_radps, grade.gyro_drift_tau_s);
        let dt = tau / STEPS_PER_TAU as f64;
        let mut b_tau = Vec::with_capacity(N_SEEDS);
        let mut b_2tau = Vec::with_capacity(N_SEEDS);
        for seed in 0..N_SEEDS as u64 {
            let mut imu = Imu::new(grade.clone(), seed);
            let first = imu.sample(&TruthSample::default());
            assert_eq!(first.gyro_radps, Vector3::zeros());
            let mut drift_at = |k: usize| {
                let truth = TruthSample {
                    time_s: k as f64 * dt,
                    ..TruthSample::default()
                };
                imu.sample(&truth).gyro_radps.y
            };
            for k in 1..STEPS_PER_TAU {
                drift_at(k);
            }
            b_tau.push(drift_at(STEPS_PER_TAU));
            for k in STEPS_PER_TAU + 1..2 * STEPS_PER_TAU {
                drift_at(k);
            }
            b_2tau.push(drift_at(2 * STEPS_PER_TAU));
        }
        let n = N_SEEDS as f64;
        let var_tau_expected = sigma * sigma * (1.0 - (-2.0f64).exp());
        let (_, std_tau) = mean_std(&b_tau);
        assert_abs_diff_eq!(
            std_tau,
            var_tau_expected.sqrt(),
            epsilon = K_SIGMA * var_tau_expected.sqrt() / (2.0 * n).sqrt()
        );
        let slope = b_tau.iter().zip(&b_2tau).map(|(a, b)| a * b).sum::<f64>()
            / b_tau.iter().map(|a| a * a).sum::<f64>();
        assert_abs_diff_eq!(slope, (-1.0f64).exp(), epsilon = K_SIGMA / n.sqrt());
    }
}
