//! What the estimator reads of a flight log, one row at a time, and Filter 1 driven by it.
//!
//! Rows arrive one by one ([`SensorRow`], from a whole log or from chunks of one read as the
//! file streams) and leave, cleaned of single-sample IMU spikes, one row later
//! ([`Lookahead`]): a spike is told by the sample after it. Nothing here grows with the
//! flight.

use crate::dynamics::{InputColumns, Inputs, N_INPUTS};
use crate::ins::{DERIVED_VELOCITY_BASELINE_S, Leveling};
use crate::{AirDataError, GpsFix, Innovation, Ins, InsConfig, InsEstimate};
use aerofit_core::{G0_MPS2, GeodeticOrigin, ned_from_geodetic};
use aerofit_flightlog::{FlightLog, columns as col};
use nalgebra::Vector3;

/// A gyro sample further than this from both its neighbours (which agree) is a spike
/// \[rad/s\]: 2 rad/s in 20 ms is 100 rad/s^2, several times what a small aircraft's controls
/// can command.
pub const GYRO_SPIKE_RADPS: f64 = 2.0;

/// An accelerometer sample further than this from both its neighbours is a spike \[m/s^2\]
/// (3 g in one sample and back).
pub const ACCEL_SPIKE_MPS2: f64 = 30.0;

/// Speed the alignment waits for, so that the GPS course gives the heading \[m/s\].
pub const ALIGN_MIN_SPEED_MPS: f64 = 5.0;

/// The estimator's columns of one flight-log row.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SensorRow {
    /// The file's 0-based row.
    pub row: usize,
    /// Time \[s\].
    pub time_s: f64,
    /// Gyro \[rad/s, body\].
    pub gyro_radps: Vector3<f64>,
    /// Accelerometer \[m/s^2, body\].
    pub accel_mps2: Vector3<f64>,
    /// GPS `[lat_deg, lon_deg, alt_m, v_n_mps, v_e_mps, v_d_mps]`; `NaN` on a row without a
    /// fix.
    pub gps: [f64; 6],
    /// Whether the log has GPS velocity columns: then a row's fix needs its velocity too (a
    /// row with position alone is not a fix), where a log of GPS position alone has none.
    pub gps_velocity_logged: bool,
    /// The model's inputs in [`InputColumns`] order; `NaN` on a row without a sample (or
    /// for an input the model does not have).
    pub inputs: Inputs,
}

impl SensorRow {
    /// Whether the row has a GPS fix: its position, and its velocity where the log has GPS
    /// velocity columns.
    pub fn has_fix(&self) -> bool {
        self.gps[..3].iter().all(|x| x.is_finite())
            && (!self.gps_velocity_logged || self.has_gps_velocity())
    }

    /// Whether the row's fix has a velocity.
    pub fn has_gps_velocity(&self) -> bool {
        self.gps[3..].iter().all(|x| x.is_finite())
    }
}

/// The columns of a flight log (or of a chunk of one) that the estimator reads, resolved
/// once.
#[derive(Clone, Debug)]
pub struct SensorColumns<'a> {
    first_row: usize,
    time_s: &'a [f64],
    gyro: [&'a [f64]; 3],
    accel: [&'a [f64]; 3],
    gps: [&'a [f64]; 6],
    inputs: [Option<&'a [f64]>; N_INPUTS],
}

impl<'a> SensorColumns<'a> {
    /// The IMU, GPS and `inputs` columns of `log`, checked by [`FlightLog::require`] (all
    /// missing ones named at once; dense ones finite, every value physically possible).
    ///
    /// # Errors
    /// [`AirDataError::FlightLog`].
    pub fn new(log: &'a FlightLog, inputs: &InputColumns) -> Result<Self, AirDataError> {
        log.require(&needed_columns(inputs))?;
        // GPS velocity is optional (position-only receivers), but all of it or none.
        if GPS_VELOCITY.iter().any(|c| log.has(c)) {
            log.require(GPS_VELOCITY)?;
        }
        let column = |n: &str| log.column(n).unwrap_or(&[]);
        Ok(Self {
            first_row: log.first_row(),
            time_s: log.time_s(),
            gyro: [col::GYRO_X, col::GYRO_Y, col::GYRO_Z].map(column),
            accel: [col::ACCEL_X, col::ACCEL_Y, col::ACCEL_Z].map(column),
            gps: std::array::from_fn(|i| column(col::GPS[i])),
            inputs: std::array::from_fn(|i| inputs.0[i].as_deref().and_then(|n| log.column(n))),
        })
    }

    /// Rows.
    pub fn len(&self) -> usize {
        self.time_s.len()
    }

    /// Whether there are no rows (never, for a log).
    pub fn is_empty(&self) -> bool {
        self.time_s.is_empty()
    }

    /// Row `i` (of this log or chunk).
    pub fn row(&self, i: usize) -> SensorRow {
        let v3 = |c: &[&[f64]; 3]| Vector3::new(c[0][i], c[1][i], c[2][i]);
        SensorRow {
            row: self.first_row + i,
            time_s: self.time_s[i],
            gyro_radps: v3(&self.gyro),
            accel_mps2: v3(&self.accel),
            gps: self.gps.map(|c| c.get(i).copied().unwrap_or(f64::NAN)),
            gps_velocity_logged: !self.gps[3].is_empty(),
            inputs: Inputs::from_fn(|j, _| self.inputs[j].map_or(f64::NAN, |c| c[i])),
        }
    }
}

/// The GPS velocity columns, which a log of GPS position alone does not have.
pub const GPS_VELOCITY: &[&str] = &[col::GPS_VN, col::GPS_VE, col::GPS_VD];

/// Every column the estimator needs with `inputs` for its model: IMU, GPS position, the
/// inputs. It reads the GPS velocity too where the log has it ([`GPS_VELOCITY`]).
pub fn needed_columns(inputs: &InputColumns) -> Vec<&str> {
    col::IMU
        .iter()
        .chain(&col::GPS[..3])
        .copied()
        .chain(inputs.0.iter().flatten().map(String::as_str))
        .collect()
}

/// Time and spike-cleaned IMU samples of a row.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ImuSample {
    /// Time \[s\].
    pub time_s: f64,
    /// Gyro \[rad/s, body\].
    pub gyro_radps: Vector3<f64>,
    /// Accelerometer \[m/s^2, body\].
    pub accel_mps2: Vector3<f64>,
}

/// A row ready for the filters: its IMU with a single-sample spike replaced by the mean of
/// its neighbours, and the previous row's (cleaned) IMU.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CleanRow {
    /// The row as read.
    pub raw: SensorRow,
    /// This row's cleaned IMU.
    pub imu: ImuSample,
    /// The previous row's cleaned IMU (`None` on the file's first row).
    pub previous: Option<ImuSample>,
    /// Whether this row's IMU was a spike (see [`Lookahead`]).
    pub spike: bool,
}

impl CleanRow {
    /// Time since the previous row \[s\].
    pub fn dt_s(&self) -> Option<f64> {
        self.previous.map(|p| self.imu.time_s - p.time_s)
    }

    /// Gyro and accelerometer means over `[t_{k-1}, t_k]`: the logged values are samples,
    /// not interval averages, so the mean of the two end samples integrates the interval to
    /// second order (holding the first would lag the attitude by half a sample, 0.3 deg in a
    /// 0.5 rad/s roll at 50 Hz).
    pub fn imu_mean(&self) -> Option<(Vector3<f64>, Vector3<f64>)> {
        self.previous.map(|p| {
            (
                (p.gyro_radps + self.imu.gyro_radps) * 0.5,
                (p.accel_mps2 + self.imu.accel_mps2) * 0.5,
            )
        })
    }
}

/// Holds each row until the next one arrives, to tell a single-sample IMU spike: a sample
/// further than [`GYRO_SPIKE_RADPS`] (gyro) or [`ACCEL_SPIKE_MPS2`] (accelerometer) from both
/// its neighbours while the neighbours agree (within half that) is replaced by their mean.
/// The first and last rows of a flight cannot be told and are taken as they are.
///
/// Each row carries a tag of the caller's (say, its reference values) that comes back with
/// it.
#[derive(Clone, Debug)]
pub struct Lookahead<T> {
    /// The raw row before the held one.
    before: Option<SensorRow>,
    /// The cleaned IMU of the row before the held one.
    before_clean: Option<ImuSample>,
    /// The row waiting for its successor.
    held: Option<(SensorRow, T)>,
}

impl<T> Default for Lookahead<T> {
    fn default() -> Self {
        Self {
            before: None,
            before_clean: None,
            held: None,
        }
    }
}

fn spike_in(before: &Vector3<f64>, x: &Vector3<f64>, after: &Vector3<f64>, limit: f64) -> bool {
    (0..3).any(|i| {
        (x[i] - before[i]).abs() > limit
            && (x[i] - after[i]).abs() > limit
            && (after[i] - before[i]).abs() < 0.5 * limit
    })
}

impl<T> Lookahead<T> {
    /// Takes `row` and gives back the previous row, cleaned, with its tag.
    pub fn push(&mut self, row: SensorRow, tag: T) -> Option<(CleanRow, T)> {
        let out = self.release(Some(&row));
        self.held = Some((row, tag));
        out
    }

    /// At the end of the flight: the last row, taken as it is.
    pub fn finish(&mut self) -> Option<(CleanRow, T)> {
        self.release(None)
    }

    fn release(&mut self, next: Option<&SensorRow>) -> Option<(CleanRow, T)> {
        let (row, tag) = self.held.take()?;
        let (mut gyro, mut accel) = (row.gyro_radps, row.accel_mps2);
        let mut spike = false;
        if let (Some(b), Some(a)) = (&self.before, next) {
            if spike_in(&b.gyro_radps, &gyro, &a.gyro_radps, GYRO_SPIKE_RADPS) {
                gyro = (b.gyro_radps + a.gyro_radps) * 0.5;
                spike = true;
            }
            if spike_in(&b.accel_mps2, &accel, &a.accel_mps2, ACCEL_SPIKE_MPS2) {
                accel = (b.accel_mps2 + a.accel_mps2) * 0.5;
                spike = true;
            }
        }
        let imu = ImuSample {
            time_s: row.time_s,
            gyro_radps: gyro,
            accel_mps2: accel,
        };
        let clean = CleanRow {
            raw: row,
            imu,
            previous: self.before_clean,
            spike,
        };
        self.before = Some(row);
        self.before_clean = Some(imu);
        Some((clean, tag))
    }
}

/// The local NED frame of a flight: its origin is the first GPS fix.
#[derive(Clone, Copy, Debug, Default)]
pub struct NedFrame {
    origin: Option<GeodeticOrigin>,
    /// For fixes without velocity: the recent ones (time [s], position NED [m]), from the
    /// latest one at least [`DERIVED_VELOCITY_BASELINE_S`] old.
    recent: FixRing,
}

/// The recent position-only fixes, in a fixed ring (no allocation per row).
#[derive(Clone, Copy, Debug)]
struct FixRing {
    fixes: [(f64, Vector3<f64>); FIX_RING],
    start: usize,
    len: usize,
}

/// Fixes the ring holds: the baseline's worth at 50 Hz, and more.
const FIX_RING: usize = 128;

impl Default for FixRing {
    fn default() -> Self {
        Self {
            fixes: [(0.0, Vector3::zeros()); FIX_RING],
            start: 0,
            len: 0,
        }
    }
}

impl FixRing {
    fn get(&self, i: usize) -> (f64, Vector3<f64>) {
        self.fixes[(self.start + i) % FIX_RING]
    }

    fn pop_oldest(&mut self) {
        self.start = (self.start + 1) % FIX_RING;
        self.len -= 1;
    }

    /// Takes a fix and gives the mean velocity since the latest earlier fix at least the
    /// baseline old, if there is one.
    fn push(&mut self, time_s: f64, pos_ned_m: Vector3<f64>) -> Option<Vector3<f64>> {
        if self.len == FIX_RING {
            self.pop_oldest();
        }
        self.fixes[(self.start + self.len) % FIX_RING] = (time_s, pos_ned_m);
        self.len += 1;
        while self.len > 2 && time_s - self.get(1).0 >= DERIVED_VELOCITY_BASELINE_S {
            self.pop_oldest();
        }
        let (t0, p0) = self.get(0);
        (time_s - t0 >= DERIVED_VELOCITY_BASELINE_S).then(|| (pos_ned_m - p0) / (time_s - t0))
    }
}

impl NedFrame {
    /// The row's fix in the frame (setting the origin on the flight's first fix), if the row
    /// has one.
    pub fn fix(&mut self, row: &SensorRow) -> Option<GpsFix> {
        if !row.has_fix() {
            return None;
        }
        let g = row.gps;
        let origin = *self.origin.get_or_insert(GeodeticOrigin {
            lat_deg: g[0],
            lon_deg: g[1],
            alt_m: g[2],
        });
        let pos_ned_m = ned_from_geodetic(&origin, g[0], g[1], g[2]);
        if row.has_gps_velocity() {
            return Some(GpsFix {
                pos_ned_m,
                v_ned_mps: Vector3::new(g[3], g[4], g[5]),
                has_velocity: true,
            });
        }
        // Position alone: the mean velocity over the last baseline, once there is one (zero
        // before, which no alignment takes).
        let derived = self.recent.push(row.time_s, pos_ned_m);
        Some(GpsFix {
            pos_ned_m,
            v_ned_mps: derived.unwrap_or_else(Vector3::zeros),
            has_velocity: false,
        })
    }

    /// The origin, once there has been a fix.
    pub fn origin(&self) -> Option<GeodeticOrigin> {
        self.origin
    }
}

/// What one row did to Filter 1.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum InsStep {
    /// Not aligned yet (no fix faster than [`ALIGN_MIN_SPEED_MPS`] so far).
    Waiting,
    /// Aligned on this row (or aligned again, levelled in motion: see [`InsStream`]).
    Aligned,
    /// Mechanised over the interval to this row and, if the row has a fix, updated with it.
    Navigated(Option<Innovation>),
}

/// Filter 1 driven row by row: aligned once the GPS is faster than [`ALIGN_MIN_SPEED_MPS`]
/// (GPS course for heading, accelerometer leveling for roll and pitch), then the IMU
/// mechanised at every row and the GPS fix applied on the rows that have one. The NED origin
/// is the flight's first fix.
///
/// A log may start in a turn or a pull-up, where the specific force does not point against
/// gravity. With GPS velocity the first fix starts a levelling interval; at the first fix
/// [`InsStream::leveling_baseline_s`] or more later, where the acceleration the two
/// velocities show is significant (above 3 sigma of their noise over the interval), the
/// filter is aligned again on that fix, levelled against it ([`Leveling`]), and the step
/// says [`InsStep::Aligned`] again. Otherwise, and without GPS velocity, the levelling on
/// the specific force alone stands.
#[derive(Clone, Debug)]
pub struct InsStream {
    cfg: InsConfig,
    frame: NedFrame,
    ins: Option<Ins>,
    /// The first fix of the levelling interval, while the alignment waits for its last.
    pending: Option<PendingAlignment>,
    /// Fixes without velocity since the alignment (updated on position alone).
    position_only_fixes: u64,
}

/// The start of the alignment's levelling interval: a fix with velocity, and the specific
/// force summed over the rows since (its own included).
#[derive(Clone, Copy, Debug)]
struct PendingAlignment {
    time_s: f64,
    v_ned_mps: Vector3<f64>,
    f_sum_mps2: Vector3<f64>,
    rows: u32,
}

impl InsStream {
    /// A stream waiting for its alignment.
    pub fn new(cfg: &InsConfig) -> Self {
        Self {
            cfg: cfg.clone(),
            frame: NedFrame::default(),
            ins: None,
            pending: None,
            position_only_fixes: 0,
        }
    }

    /// Length of the alignment's levelling interval \[s\]: the shortest over which the GPS
    /// velocities' noise (`sqrt(2) sigma_v / T` of acceleration) moves the levelled tilt by
    /// no more than the alignment's own tilt sigma (`init_tilt_std_rad`).
    pub fn leveling_baseline_s(&self) -> f64 {
        std::f64::consts::SQRT_2 * self.cfg.gps_vel_std_ne_mps
            / (self.cfg.init_tilt_std_rad.tan() * G0_MPS2)
    }

    /// The alignment's part of [`InsStream::step`]: aligned on the first fix fast enough,
    /// levelled on the specific force; with GPS velocity that fix starts the levelling
    /// interval.
    fn align(&mut self, r: &CleanRow, fix: Option<GpsFix>) -> InsStep {
        let Some(fix) = fix.filter(|f| f.v_ned_mps.xy().norm() >= ALIGN_MIN_SPEED_MPS) else {
            return InsStep::Waiting;
        };
        let f = r.imu.accel_mps2;
        self.ins = Some(Ins::align(self.cfg.clone(), &fix, &f));
        self.pending = fix.has_velocity.then_some(PendingAlignment {
            time_s: r.raw.time_s,
            v_ned_mps: fix.v_ned_mps,
            f_sum_mps2: f,
            rows: 1,
        });
        InsStep::Aligned
    }

    /// Takes a row of the levelling interval; at its end, where the acceleration the two
    /// fixes show is significant (horizontally or vertically above 3 sigma of their
    /// velocities' noise over the interval), aligns again on this fix, levelled against it.
    /// True if it did.
    fn relevel(&mut self, r: &CleanRow, fix: Option<&GpsFix>) -> bool {
        if self.pending.is_none() {
            return false;
        }
        let baseline_s = self.leveling_baseline_s();
        let Some(p) = self.pending.as_mut() else {
            return false;
        };
        p.f_sum_mps2 += r.imu.accel_mps2;
        p.rows += 1;
        let interval_s = r.raw.time_s - p.time_s;
        let Some(fix) = fix.filter(|f| f.has_velocity && interval_s >= baseline_s) else {
            return false;
        };
        let a_ned_mps2 = (fix.v_ned_mps - p.v_ned_mps) / interval_s;
        // The noise of a difference of two velocities over the interval, horizontal and
        // vertical.
        let noise = |std: f64| std::f64::consts::SQRT_2 * std / interval_s;
        let significant = a_ned_mps2.xy().norm() > 3.0 * noise(self.cfg.gps_vel_std_ne_mps)
            || a_ned_mps2.z.abs() > 3.0 * noise(self.cfg.gps_vel_std_d_mps);
        let v_mid = 0.5 * (fix.v_ned_mps + p.v_ned_mps);
        let level = Leveling {
            f_body_mps2: p.f_sum_mps2 / f64::from(p.rows),
            a_ned_mps2,
            psi_rad: v_mid.y.atan2(v_mid.x),
        };
        self.pending = None;
        if !significant {
            return false;
        }
        self.ins = Some(Ins::align_in_motion(self.cfg.clone(), fix, &level));
        true
    }

    /// How many fixes since the alignment had no velocity (Filter 1 updated on their
    /// position alone).
    pub fn position_only_fixes(&self) -> u64 {
        self.position_only_fixes
    }

    /// The filter, once aligned.
    pub fn ins(&self) -> Option<&Ins> {
        self.ins.as_ref()
    }

    /// Geodetic origin of the NED frame, once there has been a fix.
    pub fn origin(&self) -> Option<GeodeticOrigin> {
        self.frame.origin()
    }

    /// Takes one row.
    ///
    /// # Errors
    /// The covariance lost positive definiteness.
    pub fn step(&mut self, r: &CleanRow) -> Result<InsStep, AirDataError> {
        let fix = self.frame.fix(&r.raw);
        if self.ins.is_none() {
            return Ok(self.align(r, fix));
        }
        if self.relevel(r, fix.as_ref()) {
            return Ok(InsStep::Aligned);
        }
        let Some(ins) = self.ins.as_mut() else {
            return Ok(InsStep::Waiting); // unreachable: aligned above
        };
        let (Some(dt), Some((gyro, accel))) = (r.dt_s(), r.imu_mean()) else {
            return Ok(InsStep::Waiting); // unreachable: an aligned filter has a previous row
        };
        ins.predict(&gyro, &accel, dt);
        self.position_only_fixes += u64::from(fix.is_some_and(|f| !f.has_velocity));
        let innovation = fix.map(|fix| ins.update_gps(&fix));
        if ins
            .covariance()
            .diagonal()
            .iter()
            .any(|v| !(v.is_finite() && *v >= 0.0))
        {
            return Err(AirDataError::CovarianceNotPositiveDefinite {
                time_s: r.imu.time_s,
            });
        }
        Ok(InsStep::Navigated(innovation))
    }
}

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

/// Runs the INS/GPS filter over a flight: IMU at every row, GPS on the rows that have a fix.
///
/// # Errors
/// Missing or bad IMU/GPS columns; no fix to align on.
pub fn run_ins(log: &FlightLog, cfg: &InsConfig) -> Result<InsTrack, AirDataError> {
    let columns = SensorColumns::new(log, &InputColumns(Default::default()))?;
    let mut stream = InsStream::new(cfg);
    let mut lookahead = Lookahead::default();
    let (mut time_s, mut rows, mut estimates, mut gps_updates) =
        (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    let mut take = |r: CleanRow| -> Result<(), AirDataError> {
        match stream.step(&r)? {
            InsStep::Waiting => return Ok(()),
            InsStep::Aligned => {}
            InsStep::Navigated(innovation) => {
                if let Some(i) = innovation {
                    gps_updates.push((r.imu.time_s, i));
                }
            }
        }
        if let Some(ins) = stream.ins() {
            time_s.push(r.imu.time_s);
            rows.push(r.raw.row);
            estimates.push(ins.estimate());
        }
        Ok(())
    };
    for i in 0..columns.len() {
        if let Some((r, ())) = lookahead.push(columns.row(i), ()) {
            take(r)?;
        }
    }
    if let Some((r, ())) = lookahead.finish() {
        take(r)?;
    }
    let no_alignment = || AirDataError::NoAlignment {
        file: log
            .source()
            .map_or_else(|| "<in-memory log>".to_owned(), |p| p.display().to_string()),
        min_speed_mps: ALIGN_MIN_SPEED_MPS,
    };
    // Aligned means there was a fix, so an origin.
    let origin = stream
        .origin()
        .filter(|_| !estimates.is_empty())
        .ok_or_else(no_alignment)?;
    Ok(InsTrack {
        time_s,
        row: rows,
        estimates,
        gps_updates,
        origin,
    })
}

#[cfg(test)]
mod fix_ring_tests {
    use super::*;

    /// Fixes at 5 Hz of a steady 20 m/s north, 1 m/s down: no velocity until one fix is the
    /// baseline old, then exactly the motion's, over a fixed span as the ring turns over
    /// (more fixes than it holds).
    #[test]
    fn the_derived_velocity_is_the_mean_over_the_baseline() {
        let mut ring = FixRing::default();
        for k in 0..1000 {
            let t = 0.2 * k as f64;
            let v = ring.push(t, Vector3::new(20.0 * t, 0.0, 1.0 * t));
            if t < DERIVED_VELOCITY_BASELINE_S - 1e-9 {
                assert!(v.is_none(), "t = {t}");
            } else {
                let v = v.expect("a velocity");
                assert!(
                    (v - Vector3::new(20.0, 0.0, 1.0)).norm() < 1e-9,
                    "t = {t}: {v}"
                );
                assert!(ring.len <= 12, "the ring keeps the baseline only");
            }
        }
    }
}
