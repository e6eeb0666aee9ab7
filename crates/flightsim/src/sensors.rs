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

use std::collections::VecDeque;

use aerofit_core::{Euler, GeodeticOrigin, wrap_pi};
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

// ---------------------------------------------------------------------------------------------
// IMU
// ---------------------------------------------------------------------------------------------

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

// ---------------------------------------------------------------------------------------------
// GPS
// ---------------------------------------------------------------------------------------------

/// GPS receiver error model.
///
/// Position error per axis: a first-order Gauss-Markov term (started in its stationary
/// distribution: the receiver has been on long before the flight) plus white noise; velocity
/// error: white noise.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct GpsConfig {
    /// Fix rate \[Hz\]. Default 5.
    pub rate_hz: f64,
    /// Gauss-Markov position error, north and east, stationary std \[m\]. Default 1.5.
    pub pos_gm_std_ne_m: f64,
    /// Gauss-Markov position error, down, stationary std \[m\]. Default 3.
    pub pos_gm_std_d_m: f64,
    /// Position error correlation time \[s\]. Default 100.
    pub pos_gm_tau_s: f64,
    /// White position noise per axis \[m\]. Default 0.5.
    pub pos_white_std_m: f64,
    /// White velocity noise, north and east [m/s]. Default 0.1.
    pub vel_white_std_ne_mps: f64,
    /// White velocity noise, down [m/s]. Default 0.2.
    pub vel_white_std_d_mps: f64,
    /// Latency L \[s\]: the fix reported at t is of the truth at t - L. Default 0.
    pub latency_s: f64,
}

impl Default for GpsConfig {
    fn default() -> Self {
        Self {
            rate_hz: 5.0,
            pos_gm_std_ne_m: 1.5,
            pos_gm_std_d_m: 3.0,
            pos_gm_tau_s: 100.0,
            pos_white_std_m: 0.5,
            vel_white_std_ne_mps: 0.1,
            vel_white_std_d_mps: 0.2,
            latency_s: 0.0,
        }
    }
}

impl GpsConfig {
    /// Checks rates and taus `> 0`, stds and latency `>= 0`, all finite.
    ///
    /// # Errors
    /// [`SensorConfigError`] naming the first offending field.
    pub fn validate(&self) -> Result<(), SensorConfigError> {
        positive("rate_hz", self.rate_hz)?;
        non_negative("pos_gm_std_ne_m", self.pos_gm_std_ne_m)?;
        non_negative("pos_gm_std_d_m", self.pos_gm_std_d_m)?;
        positive("pos_gm_tau_s", self.pos_gm_tau_s)?;
        non_negative("pos_white_std_m", self.pos_white_std_m)?;
        non_negative("vel_white_std_ne_mps", self.vel_white_std_ne_mps)?;
        non_negative("vel_white_std_d_mps", self.vel_white_std_d_mps)?;
        non_negative("latency_s", self.latency_s)
    }
}

/// One GPS fix.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GpsSample {
    /// Latitude \[deg\].
    pub lat_deg: f64,
    /// Longitude \[deg\].
    pub lon_deg: f64,
    /// Height above the WGS-84 ellipsoid \[m\].
    pub alt_m: f64,
    /// Velocity relative to the Earth in NED [m/s].
    pub v_ned_mps: Vector3<f64>,
}

/// Truth position and velocity at one instant, kept for the latency.
#[derive(Clone, Copy, Debug)]
struct TruthRecord {
    time_s: f64,
    pos_ned_m: Vector3<f64>,
    v_ned_mps: Vector3<f64>,
}

/// A GPS receiver: fixes at `rate_hz` on the multiples of 1/rate, delayed by the latency.
///
/// With latency L the fix reported at t is of the truth at t - L, linearly interpolated between
/// the two truth samples around it; fixes due before t_0 + L (no truth that old yet) are not
/// reported. Call [`GpsConfig::validate`] first: `new` is infallible, and a receiver with a
/// non-positive rate never reports a fix.
#[derive(Debug, Clone)]
pub struct Gps {
    cfg: GpsConfig,
    origin: GeodeticOrigin,
    gate: RateGate,
    history: VecDeque<TruthRecord>,
    pos_gm: [GaussMarkov; 3],
    pos_white: [NormalStream; 3],
    vel_white: [NormalStream; 3],
    /// Time of validity of the last fix (t - L) \[s\].
    last_fix_time_s: Option<f64>,
}

impl Gps {
    /// A receiver with error model `cfg`, reporting positions relative to `origin`, with noise
    /// from `seed`.
    pub fn new(cfg: GpsConfig, origin: GeodeticOrigin, seed: u64) -> Self {
        let gm_std = [cfg.pos_gm_std_ne_m, cfg.pos_gm_std_ne_m, cfg.pos_gm_std_d_m];
        let mut axis = 0;
        let pos_gm = NormalStream::axes(seed, stream::GPS_POS_GM).map(|s| {
            let gm = GaussMarkov::stationary(gm_std[axis], cfg.pos_gm_tau_s, s);
            axis += 1;
            gm
        });
        Self {
            gate: RateGate::new(cfg.rate_hz),
            history: VecDeque::new(),
            pos_gm,
            pos_white: NormalStream::axes(seed, stream::GPS_POS_WHITE),
            vel_white: NormalStream::axes(seed, stream::GPS_VEL_WHITE),
            last_fix_time_s: None,
            cfg,
            origin,
        }
    }

    /// Truth at `time_s`, interpolated in the history; `None` if it is older than the history.
    fn truth_at(&self, time_s: f64) -> Option<TruthRecord> {
        // Float tolerance on "at or after the oldest sample": a part in 1e9 of a second.
        const TIME_TOL_S: f64 = 1e-9;
        let first = self.history.front()?;
        if time_s < first.time_s - TIME_TOL_S {
            return None;
        }
        let i = self.history.partition_point(|r| r.time_s <= time_s);
        if i == 0 || i == self.history.len() {
            // At (within tolerance) the oldest sample, or at/after the newest one.
            let r = if i == 0 { first } else { self.history.back()? };
            return Some(*r);
        }
        let (r0, r1) = (&self.history[i - 1], &self.history[i]);
        let w = (time_s - r0.time_s) / (r1.time_s - r0.time_s);
        Some(TruthRecord {
            time_s,
            pos_ned_m: r0.pos_ned_m + (r1.pos_ned_m - r0.pos_ned_m) * w,
            v_ned_mps: r0.v_ned_mps + (r1.v_ned_mps - r0.v_ned_mps) * w,
        })
    }
}

impl Sensor for Gps {
    type Output = Option<GpsSample>;

    fn sample(&mut self, truth: &TruthSample) -> Option<GpsSample> {
        let latency_s = self.cfg.latency_s;
        self.history.push_back(TruthRecord {
            time_s: truth.time_s,
            pos_ned_m: truth.pos_ned_m,
            v_ned_mps: truth.v_ned_mps,
        });
        // Later fixes need truth at or after t - L only: keep one sample before that.
        let horizon_s = truth.time_s - latency_s;
        while self.history.len() >= 2 && self.history[1].time_s <= horizon_s {
            self.history.pop_front();
        }
        if !self.gate.due(truth.time_s) {
            return None;
        }
        let valid = self.truth_at(horizon_s)?;
        let dt_s = interval_s(&mut self.last_fix_time_s, valid.time_s);
        let c = &self.cfg;
        let pos_err_m = advance3(&mut self.pos_gm, dt_s)
            + NormalStream::draw3(&mut self.pos_white, [c.pos_white_std_m; 3]);
        let vel_err_mps = NormalStream::draw3(
            &mut self.vel_white,
            [
                c.vel_white_std_ne_mps,
                c.vel_white_std_ne_mps,
                c.vel_white_std_d_mps,
            ],
        );
        let (lat_deg, lon_deg, alt_m) = self
            .origin
            .geodetic_from_ned(&(valid.pos_ned_m + pos_err_m));
        Some(GpsSample {
            lat_deg,
            lon_deg,
            alt_m,
            v_ned_mps: valid.v_ned_mps + vel_err_mps,
        })
    }
}

// ---------------------------------------------------------------------------------------------
// Control surfaces and rpm
// ---------------------------------------------------------------------------------------------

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

// ---------------------------------------------------------------------------------------------
// Air data and INS attitude
// ---------------------------------------------------------------------------------------------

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
    use aerofit_core::ned_from_geodetic;
    use approx::assert_abs_diff_eq;

    /// Sampling standard deviations allowed in the statistical tests (a 4-sigma excursion of a
    /// Gaussian estimate has probability 6e-5; the seeds are fixed).
    const K_SIGMA: f64 = 4.0;
    /// Round trip NED -> geodetic -> NED of the flat-earth conversion: rounding of degrees near
    /// 45 deg (ulp 7e-15 deg = 8e-10 m) times a few operations.
    const GEODETIC_ROUND_TRIP_M: f64 = 1e-8;
    /// Slack \[s\] on sample times built as k * dt in floating point.
    const TIME_TOL_S: f64 = 1e-9;
    /// Arithmetic of adding and removing an error of at most ~1e3: a few ulps.
    const ARITH_TOL: f64 = 1e-12;

    fn origin() -> GeodeticOrigin {
        GeodeticOrigin {
            lat_deg: 44.7258,
            lon_deg: -93.0759,
            alt_m: 400.0,
        }
    }

    /// A smoothly varying truth at time `t`.
    fn truth_at(t: f64) -> TruthSample {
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
    fn mean_std(xs: &[f64]) -> (f64, f64) {
        let n = xs.len() as f64;
        let mean = xs.iter().sum::<f64>() / n;
        let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0);
        (mean, var.sqrt())
    }

    /// Checks mean 0 and std `sigma` of iid Gaussian errors: sd of the mean sigma/sqrt(N), of
    /// the sample std sigma/sqrt(2N).
    fn assert_white(errors: &[f64], sigma: f64) {
        let n = errors.len() as f64;
        let (mean, std) = mean_std(errors);
        assert_abs_diff_eq!(mean, 0.0, epsilon = K_SIGMA * sigma / n.sqrt());
        assert_abs_diff_eq!(std, sigma, epsilon = K_SIGMA * sigma / (2.0 * n).sqrt());
    }

    /// Sample correlation coefficient.
    fn correlation(a: &[f64], b: &[f64]) -> f64 {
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

    fn zero_grade() -> ImuGrade {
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

    /// Zero-noise GPS.
    fn exact_gps_config() -> GpsConfig {
        GpsConfig {
            pos_gm_std_ne_m: 0.0,
            pos_gm_std_d_m: 0.0,
            pos_white_std_m: 0.0,
            vel_white_std_ne_mps: 0.0,
            vel_white_std_d_mps: 0.0,
            ..GpsConfig::default()
        }
    }

    /// NED position error of a fix against the truth position.
    fn gps_pos_error(fix: &GpsSample, truth_pos: &Vector3<f64>) -> Vector3<f64> {
        ned_from_geodetic(&origin(), fix.lat_deg, fix.lon_deg, fix.alt_m) - truth_pos
    }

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

    #[test]
    fn gps_fixes_at_rate_on_the_period_grid() {
        // 50 Hz truth for 10 s: exactly 5 fixes per second, on t = 0, 0.2, 0.4, ...
        let mut gps = Gps::new(GpsConfig::default(), origin(), 1);
        let fix_steps: Vec<usize> = (0..500)
            .filter(|&k| gps.sample(&truth_at(k as f64 * 0.02)).is_some())
            .collect();
        assert_eq!(fix_steps.len(), 50);
        assert!(fix_steps.iter().enumerate().all(|(i, &k)| k == 10 * i));
        // Truth at 100 Hz with accumulated float time, 3 Hz GPS (not commensurate): exactly
        // 3 fixes per second, each on the first sample at or after k/3 s.
        let cfg = GpsConfig {
            rate_hz: 3.0,
            ..GpsConfig::default()
        };
        let mut gps = Gps::new(cfg, origin(), 1);
        let mut t = 0.0;
        let mut fix_times = Vec::new();
        for _ in 0..1000 {
            if gps.sample(&truth_at(t)).is_some() {
                fix_times.push(t);
            }
            t += 0.01;
        }
        assert_eq!(fix_times.len(), 30);
        for (i, &t_fix) in fix_times.iter().enumerate() {
            let grid = i as f64 / 3.0;
            assert!(
                t_fix >= grid - TIME_TOL_S && t_fix < grid + 0.01,
                "fix {i} at {t_fix}"
            );
        }
        // A stream that starts off the grid waits for the next grid point.
        let mut gps = Gps::new(GpsConfig::default(), origin(), 1);
        assert!(gps.sample(&truth_at(0.05)).is_none());
        assert!(gps.sample(&truth_at(0.1)).is_none());
        assert!(gps.sample(&truth_at(0.2)).is_some());
    }

    #[test]
    fn gps_latency_delays_the_truth() {
        for latency_s in [0.4, 0.3, 0.01] {
            let cfg = GpsConfig {
                latency_s,
                ..exact_gps_config()
            };
            let mut gps = Gps::new(cfg, origin(), 2);
            let mut n_fixes = 0;
            for k in 0..300 {
                let t = k as f64 * 0.02;
                let Some(fix) = gps.sample(&truth_at(t)) else {
                    continue;
                };
                n_fixes += 1;
                // The first fix is the first grid point at or after t0 + L.
                assert!(t >= latency_s - TIME_TOL_S);
                // Truth is linear in time, so interpolation reproduces t - L exactly.
                let delayed = truth_at(t - latency_s);
                let err = gps_pos_error(&fix, &delayed.pos_ned_m);
                assert_abs_diff_eq!(err.norm(), 0.0, epsilon = GEODETIC_ROUND_TRIP_M);
                assert_abs_diff_eq!(fix.v_ned_mps, delayed.v_ned_mps, epsilon = ARITH_TOL);
            }
            // Fixes at 0.2 s spacing from the first grid point >= L up to t = 5.98 s.
            let first = (latency_s * 5.0 - TIME_TOL_S).ceil() as usize;
            assert_eq!(n_fixes, 30 - first, "latency {latency_s}");
        }
    }

    #[test]
    fn gps_white_noise_has_configured_std() {
        const N: usize = 10_000;
        let cfg = GpsConfig {
            pos_gm_std_ne_m: 0.0,
            pos_gm_std_d_m: 0.0,
            ..GpsConfig::default()
        };
        let mut gps = Gps::new(cfg.clone(), origin(), 3);
        let mut pos_err = vec![Vec::new(); 3];
        let mut vel_err = vec![Vec::new(); 3];
        for k in 0..N {
            let truth = truth_at(k as f64 / cfg.rate_hz);
            let fix = gps
                .sample(&truth)
                .expect("invariant: every call is on the 5 Hz grid");
            let e = gps_pos_error(&fix, &truth.pos_ned_m);
            for i in 0..3 {
                pos_err[i].push(e[i]);
                vel_err[i].push(fix.v_ned_mps[i] - truth.v_ned_mps[i]);
            }
        }
        let vel_std = [
            cfg.vel_white_std_ne_mps,
            cfg.vel_white_std_ne_mps,
            cfg.vel_white_std_d_mps,
        ];
        for i in 0..3 {
            assert_white(&pos_err[i], cfg.pos_white_std_m);
            assert_white(&vel_err[i], vel_std[i]);
        }
    }

    #[test]
    fn gps_gauss_markov_is_stationary_with_tau() {
        // GM only. Across seeds: the first fix has the stationary std; the error one tau later
        // regressed on the first has slope e^{-1}, with sd sqrt((1 - e^{-2}) / N).
        const N_SEEDS: usize = 5_000;
        let cfg = GpsConfig {
            pos_white_std_m: 0.0,
            ..exact_gps_config()
        };
        let cfg = GpsConfig {
            pos_gm_std_ne_m: 1.5,
            pos_gm_std_d_m: 3.0,
            ..cfg
        };
        let tau = cfg.pos_gm_tau_s;
        let sigmas = [cfg.pos_gm_std_ne_m, cfg.pos_gm_std_ne_m, cfg.pos_gm_std_d_m];
        let mut e0 = vec![Vec::new(); 3];
        let mut e1 = vec![Vec::new(); 3];
        for seed in 0..N_SEEDS as u64 {
            let mut gps = Gps::new(cfg.clone(), origin(), seed);
            for (t, out) in [(0.0, &mut e0), (tau, &mut e1)] {
                let truth = truth_at(t);
                let fix = gps
                    .sample(&truth)
                    .expect("invariant: 0 and tau are on the grid");
                let e = gps_pos_error(&fix, &truth.pos_ned_m);
                for i in 0..3 {
                    out[i].push(e[i]);
                }
            }
        }
        let n = N_SEEDS as f64;
        for i in 0..3 {
            assert_white(&e0[i], sigmas[i]);
            assert_white(&e1[i], sigmas[i]);
            let slope = e0[i].iter().zip(&e1[i]).map(|(a, b)| a * b).sum::<f64>()
                / e0[i].iter().map(|a| a * a).sum::<f64>();
            let tol = K_SIGMA * ((1.0 - (-2.0f64).exp()) / n).sqrt();
            assert_abs_diff_eq!(slope, (-1.0f64).exp(), epsilon = tol);
        }
    }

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
