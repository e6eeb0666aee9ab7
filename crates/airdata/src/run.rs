//! Running the INS over a flight log, row by row.

use crate::{AirDataError, GpsFix, Innovation, Ins, InsConfig, InsEstimate};
use aerofit_core::{GeodeticOrigin, ned_from_geodetic};
use aerofit_flightlog::{FlightLog, columns as col};
use nalgebra::Vector3;

/// The INS solution over a flight, from the alignment on.
#[derive(Clone, Debug)]
pub struct InsTrack {
    /// Sample times \[s\] of the estimates.
    pub time_s: Vec<f64>,
    /// Index in the flight log of each estimate.
    pub row: Vec<usize>,
    /// The solution at each sample (after that sample's GPS update, if any).
    pub estimates: Vec<InsEstimate>,
    /// Each GPS update: (time \[s\], innovation record).
    pub gps_updates: Vec<(f64, Innovation)>,
    /// Geodetic origin of the NED frame (the first GPS fix).
    pub origin: GeodeticOrigin,
}

/// A gyro sample further than this from both its neighbours (which agree) is a spike
/// \[rad/s\]: 2 rad/s in 20 ms is 100 rad/s^2, several times what a small aircraft's controls
/// can command.
pub const GYRO_SPIKE_RADPS: f64 = 2.0;

/// An accelerometer sample further than this from both its neighbours is a spike \[m/s^2\]
/// (3 g in one sample and back).
pub const ACCEL_SPIKE_MPS2: f64 = 30.0;

/// Speed the alignment waits for, so that the GPS course gives the heading \[m/s\].
const ALIGN_MIN_SPEED_MPS: f64 = 5.0;

/// A flight log's IMU and GPS columns, read row by row, with the NED origin (the first fix)
/// and the row to align on (the first fix faster than 5 m/s, so that the course gives the
/// heading).
#[derive(Clone, Debug)]
pub struct ImuGpsRows<'a> {
    time_s: &'a [f64],
    gyro: [&'a [f64]; 3],
    accel: [&'a [f64]; 3],
    gps: [&'a [f64]; 6],
    origin: GeodeticOrigin,
    align_row: usize,
}

impl<'a> ImuGpsRows<'a> {
    /// Checks the columns and finds the origin and the alignment row.
    ///
    /// # Errors
    /// Missing or bad IMU/GPS columns; no fix to align on.
    pub fn new(log: &'a FlightLog) -> Result<Self, AirDataError> {
        let needed: Vec<&str> = col::IMU.iter().chain(col::GPS).copied().collect();
        log.require(&needed)?;
        let column = |n: &str| log.column(n).unwrap_or(&[]);
        let gps: [&[f64]; 6] = std::array::from_fn(|i| column(col::GPS[i]));
        let file = log
            .source()
            .map_or_else(|| "<in-memory log>".to_owned(), |p| p.display().to_string());
        let no_alignment = || AirDataError::NoAlignment {
            file: file.clone(),
            min_speed_mps: ALIGN_MIN_SPEED_MPS,
        };
        let fix_at = |k: usize| -> Option<[f64; 6]> {
            let v: [f64; 6] = std::array::from_fn(|i| gps[i][k]);
            v.iter().all(|x| x.is_finite()).then_some(v)
        };
        let f0 = (0..log.len()).find_map(fix_at).ok_or_else(no_alignment)?;
        let align_row = (0..log.len())
            .find(|&k| fix_at(k).is_some_and(|f| f[3].hypot(f[4]) >= ALIGN_MIN_SPEED_MPS))
            .ok_or_else(no_alignment)?;
        Ok(Self {
            time_s: log.time_s(),
            gyro: [col::GYRO_X, col::GYRO_Y, col::GYRO_Z].map(column),
            accel: [col::ACCEL_X, col::ACCEL_Y, col::ACCEL_Z].map(column),
            gps,
            origin: GeodeticOrigin {
                lat_deg: f0[0],
                lon_deg: f0[1],
                alt_m: f0[2],
            },
            align_row,
        })
    }

    /// The first row with a fix fast enough to align on.
    pub fn align_row(&self) -> usize {
        self.align_row
    }

    /// Geodetic origin of the NED frame.
    pub fn origin(&self) -> GeodeticOrigin {
        self.origin
    }

    /// Time of row `k` \[s\].
    pub fn time_s(&self, k: usize) -> f64 {
        self.time_s[k]
    }

    /// Gyro and accelerometer samples of row `k`, with a spike (see [`ImuGpsRows::is_spike`])
    /// replaced by the mean of its two neighbours.
    pub fn imu(&self, k: usize) -> (Vector3<f64>, Vector3<f64>) {
        let raw = |c: &[&[f64]; 3], k: usize| Vector3::new(c[0][k], c[1][k], c[2][k]);
        let clean = |c: &[&[f64]; 3], limit: f64| {
            if self.spike_in(c, k, limit) {
                (raw(c, k - 1) + raw(c, k + 1)) * 0.5
            } else {
                raw(c, k)
            }
        };
        (
            clean(&self.gyro, GYRO_SPIKE_RADPS),
            clean(&self.accel, ACCEL_SPIKE_MPS2),
        )
    }

    /// Whether row `k` of the gyros or accelerometers is a single-sample spike: it differs
    /// from both neighbours by more than an aircraft can change in one sample
    /// ([`GYRO_SPIKE_RADPS`], [`ACCEL_SPIKE_MPS2`]) while the neighbours agree with each other.
    pub fn is_spike(&self, k: usize) -> bool {
        self.spike_in(&self.gyro, k, GYRO_SPIKE_RADPS)
            || self.spike_in(&self.accel, k, ACCEL_SPIKE_MPS2)
    }

    fn spike_in(&self, c: &[&[f64]; 3], k: usize, limit: f64) -> bool {
        if k == 0 || k + 1 >= self.time_s.len() {
            return false;
        }
        c.iter().any(|axis| {
            let (before, x, after) = (axis[k - 1], axis[k], axis[k + 1]);
            (x - before).abs() > limit
                && (x - after).abs() > limit
                && (after - before).abs() < 0.5 * limit
        })
    }

    /// Gyro and accelerometer means over `[t_{k-1}, t_k]`: the logged values are samples,
    /// not interval averages, so the mean of the two end samples integrates the interval to
    /// second order (holding the first would lag the attitude by half a sample, 0.3 deg in a
    /// 0.5 rad/s roll at 50 Hz).
    pub fn imu_mean(&self, k: usize) -> (Vector3<f64>, Vector3<f64>) {
        let (g0, a0) = self.imu(k - 1);
        let (g1, a1) = self.imu(k);
        ((g0 + g1) * 0.5, (a0 + a1) * 0.5)
    }

    /// Row `k`'s GPS fix in the NED frame, if the row has one.
    pub fn fix(&self, k: usize) -> Option<GpsFix> {
        let f: [f64; 6] = std::array::from_fn(|i| self.gps[i][k]);
        f.iter().all(|x| x.is_finite()).then(|| GpsFix {
            pos_ned_m: ned_from_geodetic(&self.origin, f[0], f[1], f[2]),
            v_ned_mps: Vector3::new(f[3], f[4], f[5]),
        })
    }
}

/// Filter 1 driven by a flight log's IMU and GPS columns, one row at a time (no storage that
/// grows with the flight).
#[derive(Clone, Debug)]
pub struct InsStream<'a> {
    rows: ImuGpsRows<'a>,
    ins: Ins,
}

impl<'a> InsStream<'a> {
    /// Aligns the INS on the first GPS fix faster than 5 m/s (GPS course for heading,
    /// accelerometer leveling for roll and pitch); the NED origin is the first fix.
    ///
    /// # Errors
    /// Missing or bad IMU/GPS columns; no fix to align on.
    pub fn new(log: &'a FlightLog, cfg: &InsConfig) -> Result<Self, AirDataError> {
        let rows = ImuGpsRows::new(log)?;
        let k0 = rows.align_row();
        let fix = rows
            .fix(k0)
            .expect("invariant: the alignment row has a fix");
        let ins = Ins::align(cfg.clone(), &fix, &rows.imu(k0).1);
        Ok(Self { rows, ins })
    }

    /// The row the INS was aligned on; [`InsStream::step`] takes the rows after it.
    pub fn first_row(&self) -> usize {
        self.rows.align_row()
    }

    /// Geodetic origin of the NED frame.
    pub fn origin(&self) -> GeodeticOrigin {
        self.rows.origin()
    }

    /// The log's IMU and GPS rows.
    pub fn rows(&self) -> &ImuGpsRows<'a> {
        &self.rows
    }

    /// The filter.
    pub fn ins(&self) -> &Ins {
        &self.ins
    }

    /// Mechanises the IMU over `[t_{k-1}, t_k]` and applies row `k`'s GPS fix, if any.
    /// Returns the GPS update's record.
    ///
    /// # Errors
    /// The covariance lost positive definiteness.
    pub fn step(&mut self, k: usize) -> Result<Option<Innovation>, AirDataError> {
        let dt = self.rows.time_s(k) - self.rows.time_s(k - 1);
        let (gyro, accel) = self.rows.imu_mean(k);
        self.ins.predict(&gyro, &accel, dt);
        let innovation = self.rows.fix(k).map(|fix| self.ins.update_gps(&fix));
        if self
            .ins
            .covariance()
            .diagonal()
            .iter()
            .any(|v| !(v.is_finite() && *v >= 0.0))
        {
            return Err(AirDataError::CovarianceNotPositiveDefinite {
                time_s: self.rows.time_s(k),
            });
        }
        Ok(innovation)
    }
}

/// Runs the INS/GPS filter over a flight: IMU at every row, GPS on the rows that have a fix.
///
/// # Errors
/// Missing or bad IMU/GPS columns; no fix to align on.
pub fn run_ins(log: &FlightLog, cfg: &InsConfig) -> Result<InsTrack, AirDataError> {
    let mut stream = InsStream::new(log, cfg)?;
    let k0 = stream.first_row();
    let t = log.time_s();
    let mut track = InsTrack {
        time_s: Vec::with_capacity(log.len() - k0),
        row: Vec::with_capacity(log.len() - k0),
        estimates: Vec::with_capacity(log.len() - k0),
        gps_updates: Vec::new(),
        origin: stream.origin(),
    };
    track.time_s.push(t[k0]);
    track.row.push(k0);
    track.estimates.push(stream.ins().estimate());
    for (k, &t_k) in t.iter().enumerate().skip(k0 + 1) {
        if let Some(innovation) = stream.step(k)? {
            track.gps_updates.push((t_k, innovation));
        }
        track.time_s.push(t_k);
        track.row.push(k);
        track.estimates.push(stream.ins().estimate());
    }
    Ok(track)
}
