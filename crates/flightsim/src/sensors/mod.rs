//! Sensor models: truth sample in, measured sample out.
//!
//! Each sensor implements [`Sensor`]: it receives the simulator's [`TruthSample`] at every
//! simulation output step and returns what the instrument would report: an IMU with turn-on
//! bias, Gauss-Markov drift and white noise; a GPS receiver at its own rate with correlated
//! position error and latency; control-surface potentiometers; an rpm counter; a pitot-static
//! airspeed with a lag and alpha/beta vanes; and an INS attitude output.
//!
//! # Noise streams
//!
//! Every noise term of every axis draws from its own ChaCha8 stream, keyed by the sensor seed
//! and a fixed stream id (`ChaCha8Rng::seed_from_u64(seed)` then `set_stream(id)`). Adding a
//! sensor, changing another sensor's settings, or switching a term off (a zero std still draws)
//! therefore never changes the noise of any other term. The ids are `0x5345_4e53 << 32`
//! ("SENS") plus `sensor << 8` plus `term << 4` plus the axis, disjoint from the turbulence
//! streams of the wind model.
//!
//! White-noise stds are per sample at the rate the sensor is sampled (50 Hz in the project's
//! flights), not spectral densities. Gauss-Markov terms are propagated with the exact discrete
//! recursion over the actual interval between samples,
//!
//! $$ b_{k+1} = e^{-\Delta t/\tau} b_k + \sigma\sqrt{1 - e^{-2\Delta t/\tau}}\; n_k $$
//!
//! which is the thesis's first-order Gauss-Markov process [thesis (3.47)] with
//! `Q = 2 sigma^2 / tau` [thesis (3.49)] integrated over Delta t.
//!
//! # Not modelled
//! Scale-factor, misalignment, quantisation and saturation errors; lever arms (the IMU is at the
//! centre of gravity); vane upwash and position errors; GPS outages.
//!
//! # References
//! - F. A. P. Lie, *Synthetic Air Data Estimation*, PhD thesis, University of Minnesota, 2014:
//!   gyro and accelerometer models (4.2), (4.3); control-input noise (3.23) and its 0.7 deg level
//!   in the simulation of §4.3; the ADIS16405 consumer-grade IMU of Fig. 4.7 and §5.1; rpm at
//!   5 Hz, §5.1.
//! - R. G. Brown & P. Y. C. Hwang, *Introduction to Random Signals and Applied Kalman
//!   Filtering*, 4th ed., 2012, ch. 2 (Gauss-Markov processes) and ch. 3 (discrete models of
//!   continuous processes).

mod air_data;
mod gps;
mod imu;
mod surfaces;

pub use air_data::{AirDataConfig, AirDataSample, AirDataSensors, InsAttitude, InsAttitudeConfig};
pub use gps::{Gps, GpsConfig, GpsSample};
pub use imu::{Imu, ImuGrade, ImuSample};
pub use surfaces::{RpmConfig, RpmSensor, SurfaceConfig, SurfaceSensors};

use aerofit_core::Euler;
use nalgebra::Vector3;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

/// Fraction of a sample period by which a sample time may miss a multiple of the period and
/// still count as on it (float time: `k * 0.02` is not exactly a multiple of 0.2).
const TICK_TOL: f64 = 1e-6;

/// Stream ids (see the module docs). `sensor << 8 | term << 4`; the axis is added.
mod stream {
    const BASE: u64 = 0x5345_4e53_0000_0000; // "SENS"
    const fn id(sensor: u64, term: u64) -> u64 {
        BASE | (sensor << 8) | (term << 4)
    }
    pub const GYRO_BIAS: u64 = id(1, 0);
    pub const GYRO_DRIFT: u64 = id(1, 1);
    pub const GYRO_WHITE: u64 = id(1, 2);
    pub const ACCEL_BIAS: u64 = id(1, 3);
    pub const ACCEL_DRIFT: u64 = id(1, 4);
    pub const ACCEL_WHITE: u64 = id(1, 5);
    pub const GPS_POS_GM: u64 = id(2, 0);
    pub const GPS_POS_WHITE: u64 = id(2, 1);
    pub const GPS_VEL_WHITE: u64 = id(2, 2);
    pub const SURFACE_BIAS: u64 = id(3, 0);
    pub const SURFACE_WHITE: u64 = id(3, 1);
    pub const RPM_WHITE: u64 = id(4, 0);
    pub const AIRSPEED_WHITE: u64 = id(5, 0);
    pub const VANE_WHITE: u64 = id(5, 1);
    pub const INS_ATTITUDE_WHITE: u64 = id(6, 0);
}

/// A sensor: turns the truth at one instant into a measurement.
///
/// Samples must be fed in time order, one call per simulation output step; sensors that run
/// slower than that (GPS, rpm) return `None` between their own samples.
pub trait Sensor {
    /// What the sensor reports for one truth sample.
    type Output;
    /// The measurement for `truth`; advances the sensor's internal noise state.
    fn sample(&mut self, truth: &TruthSample) -> Self::Output;
}

/// The simulator's true state at one instant, as the sensors see it.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct TruthSample {
    /// Simulation time t \[s\].
    pub time_s: f64,
    /// Inertial angular rate of the body [p, q, r] in body axes [rad/s].
    pub omega_body_radps: Vector3<f64>,
    /// Specific force (non-gravitational force per unit mass) at the CG, body axes [m/s^2].
    pub f_body_mps2: Vector3<f64>,
    /// Position relative to the NED origin \[m\].
    pub pos_ned_m: Vector3<f64>,
    /// Velocity relative to the Earth in NED [m/s].
    pub v_ned_mps: Vector3<f64>,
    /// Attitude, 3-2-1 Euler angles \[rad\].
    pub euler: Euler,
    /// True airspeed V [m/s].
    pub airspeed_mps: f64,
    /// Angle of attack alpha \[rad\].
    pub alpha_rad: f64,
    /// Sideslip beta \[rad\].
    pub beta_rad: f64,
    /// Elevator deflection, positive trailing edge down \[rad\].
    pub elevator_rad: f64,
    /// Aileron deflection, positive for a right-wing-down rolling moment \[rad\].
    pub aileron_rad: f64,
    /// Rudder deflection, positive trailing edge left \[rad\].
    pub rudder_rad: f64,
    /// Propeller speed [rev/min].
    pub rpm: f64,
}

/// An invalid sensor configuration value.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum SensorConfigError {
    /// A standard deviation, latency or lag that must be finite and `>= 0`.
    #[error("{field} = {value} must be finite and non-negative")]
    Negative {
        /// The config field.
        field: &'static str,
        /// The offending value.
        value: f64,
    },
    /// A rate or correlation time that must be finite and `> 0`.
    #[error("{field} = {value} must be finite and positive")]
    NotPositive {
        /// The config field.
        field: &'static str,
        /// The offending value.
        value: f64,
    },
}

fn non_negative(field: &'static str, value: f64) -> Result<(), SensorConfigError> {
    if value.is_finite() && value >= 0.0 {
        Ok(())
    } else {
        Err(SensorConfigError::Negative { field, value })
    }
}

fn positive(field: &'static str, value: f64) -> Result<(), SensorConfigError> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(SensorConfigError::NotPositive { field, value })
    }
}

/// A standard-normal white-noise stream on its own ChaCha8 stream id.
#[derive(Debug, Clone)]
struct NormalStream(ChaCha8Rng);

impl NormalStream {
    fn new(seed: u64, stream: u64) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        rng.set_stream(stream);
        Self(rng)
    }

    /// Three streams, one per axis: `stream`, `stream + 1`, `stream + 2`.
    fn axes(seed: u64, stream: u64) -> [Self; 3] {
        [0, 1, 2].map(|axis| Self::new(seed, stream + axis))
    }

    fn draw(&mut self) -> f64 {
        StandardNormal.sample(&mut self.0)
    }

    /// `std * n` per axis.
    fn draw3(streams: &mut [Self; 3], std: [f64; 3]) -> Vector3<f64> {
        Vector3::new(
            std[0] * streams[0].draw(),
            std[1] * streams[1].draw(),
            std[2] * streams[2].draw(),
        )
    }
}

/// A scalar first-order Gauss-Markov process with exact discrete propagation [thesis (3.47)].
#[derive(Debug, Clone)]
struct GaussMarkov {
    std: f64,
    tau_s: f64,
    x: f64,
    noise: NormalStream,
}

impl GaussMarkov {
    /// Starts at zero (a drift that has not had time to build up).
    fn at_zero(std: f64, tau_s: f64, noise: NormalStream) -> Self {
        Self {
            std,
            tau_s,
            x: 0.0,
            noise,
        }
    }

    /// Starts from the stationary distribution N(0, std^2).
    fn stationary(std: f64, tau_s: f64, mut noise: NormalStream) -> Self {
        let x = std * noise.draw();
        Self {
            std,
            tau_s,
            x,
            noise,
        }
    }

    /// Advances by `dt_s` (nothing happens for `dt_s <= 0`) and returns the new value.
    fn advance(&mut self, dt_s: f64) -> f64 {
        if dt_s > 0.0 {
            let ratio = dt_s / self.tau_s;
            let a = (-ratio).exp();
            // sqrt(1 - a^2) through expm1 keeps precision for dt << tau.
            let b = (-(-2.0 * ratio).exp_m1()).sqrt();
            self.x = a * self.x + self.std * b * self.noise.draw();
        }
        self.x
    }
}

/// Advances three Gauss-Markov processes and returns them as a vector.
fn advance3(gm: &mut [GaussMarkov; 3], dt_s: f64) -> Vector3<f64> {
    Vector3::new(
        gm[0].advance(dt_s),
        gm[1].advance(dt_s),
        gm[2].advance(dt_s),
    )
}

/// Time between this and the previous sample (zero on the first), remembering this one.
fn interval_s(last_time_s: &mut Option<f64>, time_s: f64) -> f64 {
    let dt_s = last_time_s.map_or(0.0, |last| time_s - last);
    *last_time_s = Some(time_s);
    dt_s
}

/// Decides which samples of a fast stream carry a sample of a slower sensor.
///
/// A sample is taken on the first call at or after each multiple of the period 1/rate
/// (`k / rate` for integer k, counted from t = 0): with the sample times on that grid this is
/// exactly the grid, and with incommensurate rates it is still exactly `rate` samples per second.
/// The first call takes a sample only if its time is on the grid.
#[derive(Debug, Clone)]
struct RateGate {
    rate_hz: f64,
    last_tick: Option<i64>,
}

impl RateGate {
    fn new(rate_hz: f64) -> Self {
        Self {
            rate_hz,
            last_tick: None,
        }
    }

    /// Whether the sample at `time_s` is due. A non-positive or non-finite rate is never due.
    fn due(&mut self, time_s: f64) -> bool {
        if !(self.rate_hz.is_finite() && self.rate_hz > 0.0) {
            return false;
        }
        let ticks = time_s * self.rate_hz;
        let tick = (ticks + TICK_TOL).floor() as i64;
        let last = *self
            .last_tick
            .get_or_insert_with(|| (ticks - TICK_TOL).ceil() as i64 - 1);
        if tick > last {
            self.last_tick = Some(tick);
            true
        } else {
            false
        }
    }
}

/// Test helpers shared by the sensor families' tests.
#[cfg(test)]
mod test_support {
    use super::{Euler, ImuGrade, TruthSample, Vector3};
    use aerofit_core::GeodeticOrigin;
    use approx::assert_abs_diff_eq;

    /// Sampling standard deviations allowed in the statistical tests (a 4-sigma excursion of a
    /// Gaussian estimate has probability 6e-5; the seeds are fixed).
    pub(super) const K_SIGMA: f64 = 4.0;

    /// Arithmetic of adding and removing an error of at most ~1e3: a few ulps.
    pub(super) const ARITH_TOL: f64 = 1e-12;

    pub(super) fn origin() -> GeodeticOrigin {
        GeodeticOrigin {
            lat_deg: 44.7258,
            lon_deg: -93.0759,
            alt_m: 400.0,
        }
    }

    /// A smoothly varying truth at time `t`.
    pub(super) fn truth_at(t: f64) -> TruthSample {
        TruthSample {
            time_s: t,
            omega_body_radps: Vector3::new(0.1 * t.sin(), -0.05, 0.02 * t.cos()),
            f_body_mps2: Vector3::new(0.3, -0.1, -9.8 + 0.2 * t.sin()),
            pos_ned_m: Vector3::new(20.0 * t, 3.0 * t, -100.0 - 0.5 * t),
            v_ned_mps: Vector3::new(20.0, 3.0, -0.5),
            euler: Euler {
                phi_rad: 0.1 * t.sin(),
                theta_rad: 0.05,
                psi_rad: 0.3 * t,
            },
            airspeed_mps: 20.0 + t.sin(),
            alpha_rad: 0.05,
            beta_rad: -0.01,
            elevator_rad: -0.02,
            aileron_rad: 0.01 * t.cos(),
            rudder_rad: 0.003,
            rpm: 6000.0 + 100.0 * t.sin(),
        }
    }

    /// Sample mean and (known-mean-free) standard deviation.
    pub(super) fn mean_std(xs: &[f64]) -> (f64, f64) {
        let n = xs.len() as f64;
        let mean = xs.iter().sum::<f64>() / n;
        let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0);
        (mean, var.sqrt())
    }

    /// Checks mean 0 and std `sigma` of iid Gaussian errors: sd of the mean sigma/sqrt(N), of
    /// the sample std sigma/sqrt(2N).
    pub(super) fn assert_white(errors: &[f64], sigma: f64) {
        let n = errors.len() as f64;
        let (mean, std) = mean_std(errors);
        assert_abs_diff_eq!(mean, 0.0, epsilon = K_SIGMA * sigma / n.sqrt());
        assert_abs_diff_eq!(std, sigma, epsilon = K_SIGMA * sigma / (2.0 * n).sqrt());
    }

    /// Sample correlation coefficient.
    pub(super) fn correlation(a: &[f64], b: &[f64]) -> f64 {
        let (ma, sa) = mean_std(a);
        let (mb, sb) = mean_std(b);
        let cov: f64 = a
            .iter()
            .zip(b)
            .map(|(x, y)| (x - ma) * (y - mb))
            .sum::<f64>()
            / (a.len() as f64 - 1.0);
        cov / (sa * sb)
    }

    pub(super) fn zero_grade() -> ImuGrade {
        ImuGrade {
            name: "test",
            gyro_white_std_radps: 0.0,
            gyro_turn_on_bias_std_radps: 0.0,
            gyro_drift_std_radps: 0.0,
            gyro_drift_tau_s: 300.0,
            accel_white_std_mps2: 0.0,
            accel_turn_on_bias_std_mps2: 0.0,
            accel_drift_std_mps2: 0.0,
            accel_drift_tau_s: 300.0,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::test_support::{ARITH_TOL, K_SIGMA, correlation, origin, truth_at, zero_grade};
    use super::*;
    use approx::assert_abs_diff_eq;

    #[test]
    fn presets_and_defaults_have_the_documented_values() {
        let c = ImuGrade::consumer();
        assert_abs_diff_eq!(
            c.gyro_white_std_radps,
            0.1 * std::f64::consts::PI / 180.0,
            epsilon = ARITH_TOL
        );
        assert_abs_diff_eq!(
            c.gyro_turn_on_bias_std_radps,
            0.3f64.to_radians(),
            epsilon = ARITH_TOL
        );
        assert_abs_diff_eq!(
            c.gyro_drift_std_radps,
            0.02f64.to_radians(),
            epsilon = ARITH_TOL
        );
        assert_abs_diff_eq!(c.accel_white_std_mps2, 0.05, epsilon = ARITH_TOL);
        assert_abs_diff_eq!(c.accel_drift_std_mps2, 0.0, epsilon = ARITH_TOL);
        let t = ImuGrade::tactical();
        assert_abs_diff_eq!(
            t.gyro_white_std_radps,
            0.02f64.to_radians(),
            epsilon = ARITH_TOL
        );
        assert_abs_diff_eq!(
            t.gyro_drift_std_radps,
            0.0005f64.to_radians(),
            epsilon = ARITH_TOL
        );
        assert_abs_diff_eq!(t.accel_turn_on_bias_std_mps2, 0.005, epsilon = ARITH_TOL);
        assert_eq!(ImuGrade::from_name("consumer"), Some(c.clone()));
        assert_eq!(ImuGrade::from_name("tactical"), Some(t));
        assert_eq!(ImuGrade::from_name("navigation"), None);
        assert_eq!(ImuGrade::default(), c);
        let g = GpsConfig::default();
        assert_abs_diff_eq!(g.rate_hz, 5.0, epsilon = ARITH_TOL);
        assert_abs_diff_eq!(g.pos_gm_std_d_m, 3.0, epsilon = ARITH_TOL);
        assert_abs_diff_eq!(g.latency_s, 0.0, epsilon = ARITH_TOL);
        assert_abs_diff_eq!(
            SurfaceConfig::default().white_std_rad,
            0.7f64.to_radians(),
            epsilon = ARITH_TOL
        );
        assert_abs_diff_eq!(
            AirDataConfig::default().pitot_lag_tau_s,
            0.05,
            epsilon = ARITH_TOL
        );
        assert_abs_diff_eq!(
            InsAttitudeConfig::default().psi_std_rad,
            0.5f64.to_radians(),
            epsilon = ARITH_TOL
        );
        assert_abs_diff_eq!(
            RpmConfig::default().white_std_rpm,
            10.0,
            epsilon = ARITH_TOL
        );
    }

    #[test]
    fn validate_accepts_defaults_and_rejects_bad_values() {
        assert!(ImuGrade::consumer().validate().is_ok());
        assert!(ImuGrade::tactical().validate().is_ok());
        assert!(GpsConfig::default().validate().is_ok());
        assert!(SurfaceConfig::default().validate().is_ok());
        assert!(RpmConfig::default().validate().is_ok());
        assert!(AirDataConfig::default().validate().is_ok());
        assert!(InsAttitudeConfig::default().validate().is_ok());
        let bad = GpsConfig {
            rate_hz: 0.0,
            ..GpsConfig::default()
        };
        assert!(matches!(
            bad.validate(),
            Err(SensorConfigError::NotPositive {
                field: "rate_hz",
                ..
            })
        ));
        let bad = ImuGrade {
            gyro_white_std_radps: -1e-3,
            ..ImuGrade::consumer()
        };
        assert!(matches!(
            bad.validate(),
            Err(SensorConfigError::Negative {
                field: "gyro_white_std_radps",
                ..
            })
        ));
        let bad = AirDataConfig {
            vane_white_std_rad: f64::NAN,
            ..AirDataConfig::default()
        };
        assert!(bad.validate().is_err());
        let bad = GpsConfig {
            latency_s: -0.1,
            ..GpsConfig::default()
        };
        assert!(bad.validate().is_err());
    }

    /// Runs every sensor for 2 s and collects the bits of every output.
    fn all_bits(seed: u64, grade: ImuGrade) -> (Vec<u64>, Vec<u64>) {
        let mut imu = Imu::new(grade, seed);
        let mut gps = Gps::new(GpsConfig::default(), origin(), seed);
        let mut surf = SurfaceSensors::new(SurfaceConfig::default(), seed);
        let mut rpm = RpmSensor::new(RpmConfig::default(), seed);
        let mut air = AirDataSensors::new(AirDataConfig::default(), seed);
        let mut ins = InsAttitude::new(InsAttitudeConfig::default(), seed);
        let (mut gyro_bits, mut other_bits) = (Vec::new(), Vec::new());
        for k in 0..100 {
            let truth = truth_at(0.02 * k as f64);
            let s = imu.sample(&truth);
            gyro_bits.extend(s.gyro_radps.iter().map(|x| x.to_bits()));
            other_bits.extend(s.accel_mps2.iter().map(|x| x.to_bits()));
            if let Some(f) = gps.sample(&truth) {
                other_bits.extend([f.lat_deg, f.lon_deg, f.alt_m].map(f64::to_bits));
                other_bits.extend(f.v_ned_mps.iter().map(|x| x.to_bits()));
            }
            other_bits.extend(surf.sample(&truth).map(f64::to_bits));
            other_bits.extend(rpm.sample(&truth).map(f64::to_bits));
            let a = air.sample(&truth);
            other_bits.extend([a.airspeed_mps, a.alpha_rad, a.beta_rad].map(f64::to_bits));
            let e = ins.sample(&truth);
            other_bits.extend([e.phi_rad, e.theta_rad, e.psi_rad].map(f64::to_bits));
        }
        (gyro_bits, other_bits)
    }

    #[test]
    fn same_seed_same_samples_different_seed_different_samples() {
        let a = all_bits(42, ImuGrade::consumer());
        assert_eq!(a, all_bits(42, ImuGrade::consumer()));
        let b = all_bits(43, ImuGrade::consumer());
        assert_ne!(a.0, b.0);
        assert_ne!(a.1, b.1);
    }

    #[test]
    fn changing_one_term_leaves_the_other_streams_alone() {
        // Switching the accelerometer drift on and its white noise off must not change a single
        // gyro bit.
        let other = ImuGrade {
            accel_drift_std_mps2: 0.01,
            accel_white_std_mps2: 0.0,
            ..ImuGrade::consumer()
        };
        assert_eq!(all_bits(42, ImuGrade::consumer()).0, all_bits(42, other).0);
    }

    #[test]
    fn streams_of_different_sensors_are_uncorrelated() {
        // Same seed, unit noise on every sensor: pairwise correlations of the error series are
        // within the 1/sqrt(N) sampling error of zero.
        const N: usize = 20_000;
        let seed = 9;
        let grade = ImuGrade {
            gyro_white_std_radps: 1.0,
            accel_white_std_mps2: 1.0,
            ..zero_grade()
        };
        let mut imu = Imu::new(grade, seed);
        let mut surf = SurfaceSensors::new(
            SurfaceConfig {
                white_std_rad: 1.0,
                bias_std_rad: 0.0,
            },
            seed,
        );
        let mut air = AirDataSensors::new(
            AirDataConfig {
                pitot_lag_tau_s: 0.0,
                airspeed_white_std_mps: 1.0,
                vane_white_std_rad: 1.0,
            },
            seed,
        );
        let mut ins = InsAttitude::new(
            InsAttitudeConfig {
                phi_std_rad: 1e-3,
                theta_std_rad: 1e-3,
                psi_std_rad: 1e-3,
            },
            seed,
        );
        let mut series = vec![Vec::new(); 7];
        let truth = TruthSample::default();
        for k in 0..N {
            let truth = TruthSample {
                time_s: 0.02 * k as f64,
                ..truth
            };
            let s = imu.sample(&truth);
            series[0].push(s.gyro_radps.x);
            series[1].push(s.accel_mps2.x);
            series[2].push(surf.sample(&truth)[0]);
            let a = air.sample(&truth);
            series[3].push(a.airspeed_mps);
            series[4].push(a.alpha_rad);
            let e = ins.sample(&truth);
            series[5].push(e.phi_rad);
            series[6].push(e.psi_rad);
        }
        let r_max = K_SIGMA / (N as f64).sqrt();
        for i in 0..series.len() {
            for j in i + 1..series.len() {
                let r = correlation(&series[i], &series[j]);
                assert!(r.abs() < r_max, "series {i} vs {j}: r = {r}");
            }
        }
    }
}
