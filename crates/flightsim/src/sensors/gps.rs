//! The GPS receiver: fixes at its own rate with Gauss-Markov plus white position error, white
//! velocity error and latency.

use std::collections::VecDeque;

use aerofit_core::GeodeticOrigin;
use nalgebra::Vector3;

use super::{
    GaussMarkov, NormalStream, RateGate, Sensor, SensorConfigError, TruthSample, advance3,
    interval_s, non_negative, positive, stream,
};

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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sensors::test_support::{ARITH_TOL, K_SIGMA, assert_white, origin, truth_at};
    use aerofit_core::ned_from_geodetic;
    use approx::assert_abs_diff_eq;

    /// Round trip NED -> geodetic -> NED of the flat-earth conversion: rounding of degrees near
    /// 45 deg (ulp 7e-15 deg = 8e-10 m) times a few operations.
    const GEODETIC_ROUND_TRIP_M: f64 = 1e-8;
    /// Slack \[s\] on sample times built as k * dt in floating point.
    const TIME_TOL_S: f64 = 1e-9;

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
}
