//! The synthetic air data estimator over a flight log: Filter 1 then Filter 2, row by row
//! (thesis Fig. 4.2), streaming each estimate to a sink so that memory does not grow with the
//! flight.
//!
//! Reads only the IMU, GPS and the model's input columns (surfaces, rpm or thrust): never the
//! air data or truth columns.

use crate::airdata_filter::{AirDataEstimate, AirDataFilter, NavMeasurement};
use crate::dynamics::{InputColumns, Inputs, N_INPUTS};
use crate::schedule::{ActiveModels, ModelSchedule};
use crate::single::SingleFilter;
use crate::{AirDataError, AirDataTuning, ImuGpsRows, Innovation, Ins, InsConfig, InsStream};
use aerofit_flightlog::FlightLog;
use nalgebra::Vector3;

/// Which filter structure estimates the air data.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Architecture {
    /// INS/GPS filter, then the model-aided air data filter (thesis Sec. 4.2).
    #[default]
    Cascaded,
    /// One filter with the model, GPS velocity, gyros and accelerometers (thesis Sec. 4.1).
    Single,
}

impl Architecture {
    /// Parses `cascaded` or `single`.
    pub fn from_name(name: &str) -> Option<Self> {
        match name {
            "cascaded" => Some(Self::Cascaded),
            "single" => Some(Self::Single),
            _ => None,
        }
    }

    /// The name `from_name` reads.
    pub fn name(self) -> &'static str {
        match self {
            Self::Cascaded => "cascaded",
            Self::Single => "single",
        }
    }
}

/// Settings of the whole estimator.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct EstimatorConfig {
    /// IMU and GPS noise settings (Filter 1; the single filter's sensor model).
    pub ins: InsConfig,
    /// Air data filter tuning.
    pub tuning: AirDataTuning,
    /// Filter structure.
    pub architecture: Architecture,
}

/// One output sample of the estimator (estimate-v1 row plus health).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EstimateRow {
    /// Flight-log row.
    pub row: usize,
    /// Time \[s\].
    pub time_s: f64,
    /// The air data solution after this row's update, if any.
    pub air: AirDataEstimate,
    /// This row's Filter 2 measurement update, if one was made.
    pub update: Option<Innovation>,
    /// Filter 2 updates rejected by the gate so far.
    pub rejected_updates: u64,
    /// Filter 1 GPS fixes rejected by its gate so far.
    pub gps_rejected: u64,
    /// IMU samples replaced as spikes so far.
    pub imu_spikes: u64,
    /// Time since Filter 1's last accepted GPS fix \[s\] (grows through an outage).
    pub gps_age_s: f64,
    /// Time since the last rpm (or thrust) sample \[s\] (grows through a dropout).
    pub rpm_age_s: f64,
    /// Longest time any surface reading has held exactly the same value \[s\]: a frozen
    /// sensor past [`FROZEN_INPUT_S`].
    pub stuck_input_s: f64,
    /// The airspeed estimate lies outside the model's (or model set's) envelope.
    pub out_of_envelope: bool,
    /// The model(s) of the set in use.
    pub active: ActiveModels,
}

/// What a run did, beyond the rows.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct RunSummary {
    /// Time Filter 2 started \[s\] (airborne detection), if it did.
    pub start_time_s: Option<f64>,
    /// Rows written.
    pub rows: u64,
    /// Filter 2 updates made and rejected.
    pub updates: u64,
    /// Of which rejected by the gate.
    pub rejected_updates: u64,
    /// Of the accepted ones, those applied after scaling up the covariance.
    pub inflated_updates: u64,
    /// Specific-force updates rejected by their gate.
    pub force_rejected: u64,
    /// GPS fixes Filter 1 rejected.
    pub gps_rejected: u64,
    /// GPS fixes Filter 1 saw.
    pub gps_fixes: u64,
    /// IMU samples replaced as single-sample spikes.
    pub imu_spikes: u64,
    /// Rows with the airspeed outside the envelope.
    pub out_of_envelope_rows: u64,
}

/// The model's input columns, with sparse ones (rpm) held between samples.
struct InputReader<'a> {
    columns: [Option<&'a [f64]>; N_INPUTS],
    held: Inputs,
    /// Row of the last sample of the propulsion input (rpm or thrust).
    last_propulsion_row: Option<usize>,
    /// Per input, the first row of the current run of identical values.
    same_since_row: [usize; N_INPUTS],
}

impl<'a> InputReader<'a> {
    fn new(log: &'a FlightLog, names: &InputColumns) -> Result<Self, AirDataError> {
        let needed: Vec<&str> = names.0.iter().flatten().map(String::as_str).collect();
        log.require(&needed)?;
        let mut held = Inputs::zeros();
        let columns = std::array::from_fn(|i| {
            let c = names.0[i].as_deref().and_then(|n| log.column(n));
            // Before a sparse column's first sample, hold that first sample.
            if let Some(first) = c.and_then(|c| c.iter().copied().find(|v| v.is_finite())) {
                held[i] = first;
            }
            c
        });
        Ok(Self {
            columns,
            held,
            last_propulsion_row: None,
            same_since_row: [0; N_INPUTS],
        })
    }

    /// How long each surface (the dense inputs) has read exactly the same value \[s\]. A live
    /// potentiometer's noise never repeats itself for long; a frozen reading does.
    fn frozen_s(&self, k: usize, time_s: &[f64]) -> [f64; N_INPUTS] {
        std::array::from_fn(|i| {
            if i == 3 {
                0.0
            } else {
                time_s[k] - time_s[self.same_since_row[i]]
            }
        })
    }

    /// Time of the last propulsion-input sample seen \[s\] (the first row's time before any).
    fn last_sparse_s(&self, time_s: &[f64]) -> f64 {
        time_s[self.last_propulsion_row.unwrap_or(0)]
    }

    /// Inputs at row `k`.
    fn at(&mut self, k: usize) -> Inputs {
        for (i, c) in self.columns.iter().enumerate() {
            if let Some(c) = c
                && c[k].is_finite()
            {
                let same = k > 0 && c[k - 1].to_bits() == c[k].to_bits();
                if !same {
                    self.same_since_row[i] = k;
                }
                self.held[i] = c[k];
                if i == 3 {
                    self.last_propulsion_row = Some(k);
                }
            }
        }
        self.held
    }
}

/// Runs the estimator over `log`, calling `sink` with every estimate from the moment the air
/// data filter starts (airborne detection, thesis Sec. 4.3).
///
/// # Errors
/// Missing columns, no alignment, a numerical failure, or the sink's error.
pub fn run_estimator(
    log: &FlightLog,
    schedule: &ModelSchedule,
    cfg: &EstimatorConfig,
    sink: impl FnMut(&EstimateRow) -> Result<(), AirDataError>,
) -> Result<RunSummary, AirDataError> {
    cfg.tuning
        .check()
        .map_err(|message| AirDataError::Tuning { message })?;
    // Every column the run needs, checked at once so that all the missing ones are named.
    let needed: Vec<&str> = aerofit_flightlog::columns::IMU
        .iter()
        .chain(aerofit_flightlog::columns::GPS)
        .copied()
        .chain(
            schedule
                .input_columns()
                .0
                .iter()
                .flatten()
                .map(String::as_str),
        )
        .collect();
    log.require(&needed)?;
    let summary = match cfg.architecture {
        Architecture::Cascaded => run_cascaded(log, schedule, cfg, sink)?,
        Architecture::Single => run_single(log, schedule, cfg, sink)?,
    };
    // An INS that rejects a large share of the GPS fixes is not being fed what the log's
    // column names promise (a gyro in deg/s, an accelerometer in g): say so rather than
    // hand over estimates built on it.
    if summary.gps_fixes >= 20
        && summary.gps_rejected as f64 > MAX_GPS_REJECTED_FRACTION * summary.gps_fixes as f64
    {
        return Err(AirDataError::ImuGpsInconsistent {
            file: log
                .source()
                .map_or_else(|| "<in-memory log>".to_owned(), |p| p.display().to_string()),
            rejected: summary.gps_rejected,
            fixes: summary.gps_fixes,
        });
    }
    Ok(summary)
}

/// A surface reading that has not changed by a single bit for this long is taken as a
/// frozen sensor \[s\] (25 samples at 50 Hz; the potentiometers' noise moves every sample):
/// the filter then treats that input as unknown within [`FROZEN_INPUT_STD_RAD`] and the
/// output's `stuck_input_s` says for how long.
pub const FROZEN_INPUT_S: f64 = 0.5;

/// 1-sigma per sample given to a frozen surface reading \[rad\].
pub const FROZEN_INPUT_STD_RAD: f64 = 0.05;

/// Time without an accepted GPS fix after which Filter 2 updates on Filter 1's coasting
/// solution by the clock \[s\] (a few GPS periods).
pub const GPS_GAP_S: f64 = 1.0;

/// Share of GPS fixes the INS may reject before the run is refused as inconsistent input.
/// Healthy flights, including ones with GPS glitches, stay below 2%.
pub const MAX_GPS_REJECTED_FRACTION: f64 = 0.2;

/// Whether the aircraft counts as airborne (thesis Sec. 4.3): ground speed above the start
/// fraction of the lowest trim airspeed, or climbing.
fn airborne(v_ned_mps: &Vector3<f64>, schedule: &ModelSchedule, tuning: &AirDataTuning) -> bool {
    v_ned_mps.xy().norm() >= tuning.start_speed_fraction_of_trim * schedule.lowest_trim_mps()
        || -v_ned_mps.z >= tuning.start_climb_rate_mps
}

/// The single filter over `log` (thesis Sec. 4.1): model time update at every IMU row with
/// the gyro and accelerometer update, GPS velocity at each fix.
fn run_single(
    log: &FlightLog,
    schedule: &ModelSchedule,
    cfg: &EstimatorConfig,
    mut sink: impl FnMut(&EstimateRow) -> Result<(), AirDataError>,
) -> Result<RunSummary, AirDataError> {
    let mut inputs = InputReader::new(log, schedule.input_columns())?;
    let rows = ImuGpsRows::new(log)?;
    let uses_thrust = schedule.input_columns().0[3].as_deref() == Some("thrust_n");
    let mut summary = RunSummary::default();
    let mut scheduler = schedule.cursor();
    let mut filter: Option<SingleFilter> = None;
    let mut airspeed_mps = 0.0;
    let mut u_prev = inputs.at(rows.align_row());
    let mut last_fix_s = f64::NEG_INFINITY;
    for k in rows.align_row()..log.len() {
        let u_now = inputs.at(k);
        let u_mean = (u_prev + u_now) * 0.5;
        u_prev = u_now;
        let (gyro, accel) = rows.imu(k);
        let fix = rows.fix(k);
        summary.imu_spikes += u64::from(rows.is_spike(k));
        if fix.is_some() {
            last_fix_s = rows.time_s(k);
        }
        let ctx = RowContext {
            row: k,
            time_s: rows.time_s(k),
            gps_age_s: rows.time_s(k) - last_fix_s,
            rpm_age_s: rows.time_s(k) - inputs.last_sparse_s(log.time_s()),
            frozen_s: inputs.frozen_s(k, log.time_s()),
        };
        let Some(f) = filter.as_mut() else {
            // Start on a fix once airborne, levelled and headed as Filter 1 aligns.
            if let Some(fix) = fix.filter(|f| airborne(&f.v_ned_mps, schedule, &cfg.tuning)) {
                let attitude = Ins::align(cfg.ins.clone(), &fix, &accel).quat_ned_body();
                let model = scheduler.model_at(fix.v_ned_mps.norm(), 0.0);
                let mut f = SingleFilter::new(
                    cfg.tuning.clone(),
                    cfg.ins.clone(),
                    &model,
                    attitude,
                    &fix.v_ned_mps,
                    &gyro,
                );
                if uses_thrust {
                    f.use_thrust_input();
                }
                summary.start_time_s = Some(rows.time_s(k));
                let air = f.estimate();
                airspeed_mps = air.airspeed_mps;
                filter = Some(f);
                emit(
                    &mut sink,
                    &mut summary,
                    schedule,
                    &ctx,
                    air,
                    None,
                    scheduler.active(),
                )?;
            }
            continue;
        };
        let dt = rows.time_s(k) - rows.time_s(k - 1);
        let model = scheduler.model_at(airspeed_mps, dt);
        for (slot, seconds) in ctx.frozen_s.iter().enumerate() {
            f.set_input_frozen(slot, *seconds > FROZEN_INPUT_S);
        }
        f.predict(&model, &u_mean, dt);
        let imu = f.update_imu(&model, &gyro, &accel, &u_now);
        summary.force_rejected += u64::from(!imu.accepted);
        let update = fix.map(|fix| {
            let innovation = f.update_gps_velocity(&fix.v_ned_mps);
            summary.updates += 1;
            summary.rejected_updates += u64::from(!innovation.accepted);
            innovation
        });
        if !f.is_healthy() {
            return Err(AirDataError::CovarianceNotPositiveDefinite {
                time_s: rows.time_s(k),
            });
        }
        let air = f.estimate();
        airspeed_mps = air.airspeed_mps;
        emit(
            &mut sink,
            &mut summary,
            schedule,
            &ctx,
            air,
            update,
            scheduler.active(),
        )?;
    }
    Ok(summary)
}

/// The cascade over `log`, calling `sink` with every estimate from the moment Filter 2
/// starts (airborne detection, thesis Sec. 4.3).
///
/// Per row k: Filter 1 mechanises the IMU over `[t_{k-1}, t_k]` and takes row k's GPS fix;
/// Filter 2 propagates its model over the same interval with the mean of the two end samples
/// of the surfaces (held rpm), and, when Filter 1 has just accepted a GPS fix and at least
/// `update_period_s` has passed since its last update, updates on Filter 1's solution.
///
/// # Errors
/// Missing columns, no INS alignment, a numerical failure, or the sink's error.
fn run_cascaded(
    log: &FlightLog,
    schedule: &ModelSchedule,
    cfg: &EstimatorConfig,
    mut sink: impl FnMut(&EstimateRow) -> Result<(), AirDataError>,
) -> Result<RunSummary, AirDataError> {
    let mut inputs = InputReader::new(log, schedule.input_columns())?;
    let mut ins = InsStream::new(log, &cfg.ins)?;
    let t = log.time_s();
    let uses_thrust = schedule.input_columns().0[3].as_deref() == Some("thrust_n");
    let mut summary = RunSummary::default();
    let mut filter: Option<AirDataFilter> = None;
    let mut last_update_s = f64::NEG_INFINITY;
    let mut u_prev = inputs.at(ins.first_row());
    let mut scheduler = schedule.cursor();
    let mut airspeed_mps = 0.0;
    let mut last_gps_s = f64::NEG_INFINITY;
    for k in (ins.first_row() + 1)..log.len() {
        let gps = ins.step(k)?;
        summary.gps_fixes += u64::from(gps.is_some());
        summary.imu_spikes += u64::from(ins.rows().is_spike(k));
        if gps.is_some_and(|g| !g.accepted) {
            summary.gps_rejected += 1;
        }
        let u_now = inputs.at(k);
        let u_mean = (u_prev + u_now) * 0.5;
        u_prev = u_now;
        if gps.is_some_and(|g| g.accepted) {
            last_gps_s = t[k];
        }
        let ctx = RowContext {
            row: k,
            time_s: t[k],
            gps_age_s: t[k] - last_gps_s,
            rpm_age_s: t[k] - inputs.last_sparse_s(t),
            frozen_s: inputs.frozen_s(k, t),
        };
        let Some(f2) = filter.as_mut() else {
            let v = ins.ins().v_ned_mps();
            if airborne(&v, schedule, &cfg.tuning) {
                let nav = NavMeasurement::from_ins(ins.ins());
                let model = scheduler.model_at(v.norm(), 0.0);
                let mut f2 = AirDataFilter::new(
                    cfg.tuning.clone(),
                    &model,
                    &nav,
                    &ins.ins().omega_body_radps(),
                );
                if uses_thrust {
                    f2.use_thrust_input();
                }
                summary.start_time_s = Some(t[k]);
                last_update_s = t[k];
                let air = f2.estimate();
                airspeed_mps = air.airspeed_mps;
                filter = Some(f2);
                emit(
                    &mut sink,
                    &mut summary,
                    schedule,
                    &ctx,
                    air,
                    None,
                    scheduler.active(),
                )?;
            }
            continue;
        };
        let dt = t[k] - t[k - 1];
        let model = scheduler.model_at(airspeed_mps, dt);
        for (slot, seconds) in ctx.frozen_s.iter().enumerate() {
            f2.set_input_frozen(slot, *seconds > FROZEN_INPUT_S);
        }
        f2.predict(&model, &u_mean, dt);
        let mut update = None;
        // Updates follow Filter 1's accepted GPS fixes; when the fixes stop (an outage, or a
        // run of rejected ones), Filter 1 coasts on its IMU and its covariance grows, and the
        // updates go on at the same period on that coasting solution, with that covariance.
        let period_passed = t[k] - last_update_s >= cfg.tuning.update_period_s - 1e-9;
        let coasting = t[k] - last_gps_s > GPS_GAP_S;
        let nav_due = period_passed && (gps.is_some_and(|g| g.accepted) || coasting);
        if nav_due {
            let nav = NavMeasurement::from_ins(ins.ins());
            if cfg.tuning.specific_force_measurement {
                let force = f2.update_specific_force(&model, &nav, &u_now);
                summary.force_rejected += u64::from(!force.accepted);
            }
            let innovation = f2.update_nav(&nav);
            summary.inflated_updates += u64::from(innovation.inflated);
            summary.updates += 1;
            if !innovation.accepted {
                summary.rejected_updates += 1;
            }
            last_update_s = t[k];
            update = Some(innovation);
        }
        if !f2.is_healthy() {
            return Err(AirDataError::CovarianceNotPositiveDefinite { time_s: t[k] });
        }
        let air = f2.estimate();
        airspeed_mps = air.airspeed_mps;
        emit(
            &mut sink,
            &mut summary,
            schedule,
            &ctx,
            air,
            update,
            scheduler.active(),
        )?;
    }
    Ok(summary)
}

/// What is known of a row before the filter runs on it: where it is, and the health of its
/// inputs.
struct RowContext {
    row: usize,
    time_s: f64,
    gps_age_s: f64,
    rpm_age_s: f64,
    /// How long each surface has read the same value [s].
    frozen_s: [f64; N_INPUTS],
}

fn emit(
    sink: &mut impl FnMut(&EstimateRow) -> Result<(), AirDataError>,
    summary: &mut RunSummary,
    schedule: &ModelSchedule,
    ctx: &RowContext,
    air: AirDataEstimate,
    update: Option<Innovation>,
    active: ActiveModels,
) -> Result<(), AirDataError> {
    let out_of_envelope = !schedule.inside_envelope(air.airspeed_mps);
    summary.rows += 1;
    summary.out_of_envelope_rows += u64::from(out_of_envelope);
    sink(&EstimateRow {
        row: ctx.row,
        time_s: ctx.time_s,
        air,
        update,
        rejected_updates: summary.rejected_updates,
        gps_rejected: summary.gps_rejected,
        imu_spikes: summary.imu_spikes,
        gps_age_s: ctx.gps_age_s,
        rpm_age_s: ctx.rpm_age_s,
        stuck_input_s: ctx.frozen_s.iter().copied().fold(0.0, f64::max),
        out_of_envelope,
        active,
    })
}
