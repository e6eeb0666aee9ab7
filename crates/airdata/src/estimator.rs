//! The synthetic air data estimator over a flight log: Filter 1 then Filter 2, row by row
//! (thesis Fig. 4.2), streaming each estimate to a sink so that memory does not grow with the
//! flight.
//!
//! Reads only the IMU, GPS and the model's input columns (surfaces, rpm or thrust): never the
//! air data or truth columns.

use crate::air_mass::{AirMass, AirMassModes, N_MODES, RoughestMode};
use crate::airdata_filter::{AirDataEstimate, NavMeasurement};
use crate::dynamics::{InputColumns, Inputs, ModelDynamics, N_INPUTS};
use crate::run::{
    ALIGN_MIN_SPEED_MPS, CleanRow, InsStep, InsStream, Lookahead, NedFrame, SensorColumns,
    SensorRow,
};
use crate::schedule::{ActiveModels, ModelSchedule, ScheduleCursor};
use crate::single::SingleFilter;
use crate::{AirDataError, AirDataTuning, GpsFix, Innovation, Ins, InsConfig};
use aerofit_flightlog::{FlightLog, FlightLogError, IN_MEMORY};
use nalgebra::Vector3;
use std::path::PathBuf;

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
    /// How the air data filter takes the air: found from the data (the default), or one
    /// tuning ([`AirMass`]).
    pub air_mass: AirMass,
    /// Filter structure.
    pub architecture: Architecture,
    /// The windowed chi-square test of the innovations behind the `consistent` flag.
    pub consistency: crate::ConsistencyConfig,
    /// Longest covariance step of the cascade's Filter 2 \[s\] (whole rows, one at
    /// least; 0 steps every row). `None`, the default, takes it from the models:
    /// [`COVARIANCE_STEP_MODE_FRACTION`] over the fastest mode of any of them.
    pub covariance_step_s: Option<f64>,
}

/// The default covariance step as a fraction of the time constant of the models' fastest
/// mode: `|lambda|max T <= 1/2`. The transition's fourth-order series then omits a term of
/// order (1/2)^5 / 120 = 2.6e-4 of the identity, and with the Jacobian and the model's
/// parameter error averaged over the step's rows, the step follows the covariance's
/// equation as closely as a step of one 20 ms row does (the filter's tests). The test
/// `the_default_covariance_step_keeps_the_sigma_at_the_updates` measures the 1-sigma it
/// leaves at the updates against stepping every row.
pub const COVARIANCE_STEP_MODE_FRACTION: f64 = 0.5;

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
    /// A state or input lies beyond how far the identification maneuvers took it, so the
    /// model is extrapolated (the cascade's Filter 2 takes its error as growing with the
    /// excess: see [`crate::ModelErrorVariance::beyond_excursions`]; the single filter flags it
    /// only). Judged at the estimate after the row's update; each mode's noise is taken at
    /// its own state at the row's start, so the two can differ on a row.
    pub extrapolated: bool,
    /// The model(s) of the set in use.
    pub active: ActiveModels,
    /// Whether the recent innovations are consistent with the filter's covariance (the
    /// windowed chi-square test of [`crate::ConsistencyMonitor`]); `None` until the window
    /// holds enough updates. Where it is false the bounds should not be trusted.
    pub consistent: Option<bool>,
    /// Where the air is estimated, each of its modes' probability now
    /// ([`crate::AIR_MASS_MODES`] order: calm, light, moderate).
    pub air_mass_probability: Option<[f64; N_MODES]>,
    /// Where the air is estimated, what its roughest mode has concluded beyond its preset:
    /// its gust and vertical-wind intensities (1 to [`crate::ROUGHEST_INTENSITY_MAX`]) and
    /// its rotational disturbance (see [`crate::AirMassModes::update`]).
    pub roughest: Option<RoughestMode>,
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
    /// Of which without velocity: Filter 1 updated on their position alone.
    pub gps_position_only_fixes: u64,
    /// IMU samples replaced as single-sample spikes.
    pub imu_spikes: u64,
    /// Rows with the airspeed outside the envelope.
    pub out_of_envelope_rows: u64,
    /// Rows with the model extrapolated beyond the identification maneuvers' excursions.
    pub extrapolated_rows: u64,
    /// Rows the consistency test gave a verdict on.
    pub consistency_checked_rows: u64,
    /// Of `consistency_checked_rows`, those flagged inconsistent.
    pub inconsistent_rows: u64,
    /// Where the air is estimated: per mode ([`crate::AIR_MASS_MODES`] order), the sum
    /// over the rows of its probability, and the rows it was the most likely in.
    pub air_mass: Option<AirMassSummary>,
    /// The largest eigenvalue magnitude of any model's `[V_B; omega]` dynamics \[rad/s\].
    pub fastest_mode_radps: f64,
    /// Longest covariance step of Filter 2 in use \[s\] (see
    /// [`EstimatorConfig::covariance_step_s`]; capped at the update period).
    pub covariance_step_limit_s: f64,
    /// Covariance steps Filter 2 took (in its calm mode, where the air is estimated).
    pub covariance_steps: u64,
}

/// A quantity over a run's rows: its sum and its largest.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct RowTally {
    /// The sum over the rows (over the rows' count: the mean).
    pub sum: f64,
    /// The largest.
    pub max: f64,
}

impl RowTally {
    fn add(&mut self, x: f64) {
        self.sum += x;
        self.max = self.max.max(x);
    }

    /// The mean over `rows` rows.
    pub fn mean(&self, rows: u64) -> f64 {
        self.sum / rows.max(1) as f64
    }
}

/// What the estimator concluded about the air over a run.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct AirMassSummary {
    /// Per mode, its probability summed over the rows (over `rows`: the mean).
    pub probability_sum: [f64; N_MODES],
    /// Per mode, the rows in which it was the most likely.
    pub most_likely_rows: [u64; N_MODES],
    /// The roughest mode's gust intensity over its preset's.
    pub roughest_intensity: RowTally,
    /// The roughest mode's vertical-wind intensity over its preset's.
    pub roughest_vertical_intensity: RowTally,
    /// The roughest mode's rotational disturbance per body axis (roll, pitch, yaw)
    /// \[rad^2/s^3\].
    pub rate_disturbance_psd: [RowTally; 3],
    /// Its unit, the roughest preset's roll-moment bias's driving noise \[rad^2/s^3\]: a
    /// disturbance as large is as much again as the preset carries.
    pub rate_disturbance_unit_psd: f64,
}

impl AirMassSummary {
    fn add(&mut self, probability: &[f64; N_MODES], roughest: &RoughestMode) {
        self.rate_disturbance_unit_psd = roughest.rate_disturbance_unit_psd;
        for (tally, q) in self
            .rate_disturbance_psd
            .iter_mut()
            .zip(roughest.rate_disturbance_psd)
        {
            tally.add(q);
        }
        for (sum, p) in self.probability_sum.iter_mut().zip(probability) {
            *sum += p;
        }
        self.most_likely_rows[crate::air_mass::argmax(probability)] += 1;
        self.roughest_intensity.add(roughest.intensity);
        self.roughest_vertical_intensity
            .add(roughest.vertical_intensity);
    }

    /// Per mode, its mean probability over `rows` rows and the share of them it led.
    pub fn per_mode(&self, rows: u64) -> [(f64, f64); N_MODES] {
        let rows = rows.max(1) as f64;
        std::array::from_fn(|k| {
            (
                self.probability_sum[k] / rows,
                self.most_likely_rows[k] as f64 / rows,
            )
        })
    }
}

/// The model's inputs row by row: sparse ones (rpm) held between samples, and how long each
/// surface has read exactly the same value.
#[derive(Clone, Debug)]
struct InputTracker {
    /// Which slots the model has.
    present: [bool; N_INPUTS],
    /// Whether each slot has had a sample.
    seen: [bool; N_INPUTS],
    /// The last sample of each slot (zero before the first).
    held: Inputs,
    /// The previous row's raw values (bit-compared for a frozen reading).
    previous: Option<Inputs>,
    /// Per slot, the time the current run of identical values started \[s\].
    same_since_s: [f64; N_INPUTS],
    /// Time of the last propulsion-input (rpm or thrust) sample \[s\].
    last_propulsion_s: Option<f64>,
    /// Time of the flight's first row \[s\].
    first_time_s: Option<f64>,
    /// The inputs in force at recent rows, (time \[s\], inputs), oldest first, reaching
    /// back the longest input delay of the models (empty when no model has a delay).
    history: std::collections::VecDeque<(f64, Inputs)>,
    /// The longest input delay of the models \[s\].
    max_delay_s: f64,
}

/// Most rows the input history keeps, whatever the row rate: the estimator's memory stays
/// fixed (at 1 kHz this still spans the largest delay a model file may carry).
const MAX_HISTORY_ROWS: usize = 1024;

impl InputTracker {
    fn new(columns: &InputColumns, max_delay_s: f64) -> Self {
        Self {
            history: std::collections::VecDeque::new(),
            max_delay_s,
            present: std::array::from_fn(|i| columns.0[i].is_some()),
            seen: [false; N_INPUTS],
            held: Inputs::zeros(),
            previous: None,
            same_since_s: [0.0; N_INPUTS],
            last_propulsion_s: None,
            first_time_s: None,
        }
    }

    /// Takes row `raw`'s inputs at `time_s` and returns the inputs in force.
    fn update(&mut self, time_s: f64, raw: &Inputs) -> Inputs {
        if self.first_time_s.is_none() {
            self.first_time_s = Some(time_s);
            self.same_since_s = [time_s; N_INPUTS];
        }
        for i in 0..N_INPUTS {
            let v = raw[i];
            if !(self.present[i] && v.is_finite()) {
                continue;
            }
            let same = self.previous.is_some_and(|p| p[i].to_bits() == v.to_bits());
            if !same {
                self.same_since_s[i] = time_s;
            }
            self.held[i] = v;
            self.seen[i] = true;
            if i == 3 {
                self.last_propulsion_s = Some(time_s);
            }
        }
        self.previous = Some(*raw);
        if self.max_delay_s > 0.0 {
            // Keep one row at or before the longest delay back, so that every delayed time
            // has a row on each side (or the oldest row, at the start).
            self.history.push_back((time_s, self.held));
            while self.history.len() > MAX_HISTORY_ROWS
                || (self.history.len() > 1 && self.history[1].0 <= time_s - self.max_delay_s)
            {
                self.history.pop_front();
            }
        }
        self.held
    }

    /// The inputs in force `delay_s` (per slot) before `time_s`, linear between rows (the
    /// same interpolation the model time update makes between rows); the oldest row's
    /// before the history begins. Without delays, the inputs in force now.
    fn delayed(&self, time_s: f64, delay_s: &Inputs) -> Inputs {
        let Some(&(_, newest)) = self.history.back() else {
            return self.held;
        };
        Inputs::from_fn(|i, _| {
            let t = time_s - delay_s[i];
            let Some(k) = self.history.iter().rposition(|(tk, _)| *tk <= t) else {
                return self.history[0].1[i];
            };
            match self.history.get(k + 1) {
                Some(&(t1, u1)) => {
                    let (t0, u0) = self.history[k];
                    let w = if t1 > t0 { (t - t0) / (t1 - t0) } else { 1.0 };
                    u0[i] + w * (u1[i] - u0[i])
                }
                None => newest[i],
            }
        })
    }

    /// Whether every input the model has has had a sample.
    fn all_seen(&self) -> bool {
        (0..N_INPUTS).all(|i| self.seen[i] || !self.present[i])
    }

    /// How long each surface (the dense inputs) has read exactly the same value \[s\]. A live
    /// potentiometer's noise never repeats itself for long; a frozen reading does.
    fn frozen_s(&self, time_s: f64) -> [f64; N_INPUTS] {
        std::array::from_fn(|i| {
            if i == 3 {
                0.0
            } else {
                time_s - self.same_since_s[i]
            }
        })
    }

    /// Time since the last propulsion-input sample \[s\] (since the first row before any).
    fn propulsion_age_s(&self, time_s: f64) -> f64 {
        time_s
            - self
                .last_propulsion_s
                .or(self.first_time_s)
                .unwrap_or(time_s)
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
    mut sink: impl FnMut(&EstimateRow) -> Result<(), AirDataError>,
) -> Result<RunSummary, AirDataError> {
    run_estimator_on_chunks(
        std::iter::once(Ok::<_, AirDataError>(log)),
        schedule,
        cfg,
        |chunk| vec![(); chunk.len()],
        |row, ()| sink(row),
    )
}

/// Runs the estimator over a flight that comes in chunks of rows (as
/// [`aerofit_flightlog::LogChunks`] reads a file), holding one chunk at a time: memory does
/// not grow with the flight. `tags(chunk)` picks what the caller wants of each row of a
/// chunk (its reference values, say), one per row; `sink` gets a row's back with its
/// estimate (which comes one row later, see [`Lookahead`]).
///
/// # Errors
/// A chunk's error; missing columns (a sparse one, GPS or rpm, is refused as missing when it
/// has no sample in the whole flight); no alignment; a numerical failure; the sink's error.
pub fn run_estimator_on_chunks<L, T, E>(
    chunks: impl IntoIterator<Item = Result<L, E>>,
    schedule: &ModelSchedule,
    cfg: &EstimatorConfig,
    mut tags: impl FnMut(&FlightLog) -> Vec<T>,
    mut sink: impl FnMut(&EstimateRow, T) -> Result<(), AirDataError>,
) -> Result<RunSummary, AirDataError>
where
    L: std::borrow::Borrow<FlightLog>,
    AirDataError: From<E>,
{
    let mut estimator = Estimator::new(schedule, cfg)?;
    let mut file: Option<String> = None;
    for chunk in chunks {
        let chunk = chunk?;
        let log: &FlightLog = chunk.borrow();
        file.get_or_insert_with(|| file_label(log));
        let columns = SensorColumns::new(log, schedule.input_columns())?;
        let tags = tags(log);
        assert_eq!(tags.len(), columns.len(), "one tag per row of a chunk");
        for (i, tag) in tags.into_iter().enumerate() {
            estimator.push(columns.row(i), tag, &mut sink)?;
        }
    }
    estimator.finish(file.as_deref().unwrap_or(IN_MEMORY), &mut sink)
}

fn file_label(log: &FlightLog) -> String {
    log.source()
        .map_or_else(|| IN_MEMORY.to_owned(), |p| p.display().to_string())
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

/// The estimator fed one row at a time: rows go in with [`Estimator::push`], estimates come
/// out (one row later) through the sink, and [`Estimator::finish`] takes the last row and
/// says what the run did. Its memory is fixed: nothing is kept per row.
///
/// The air data filter starts once the aircraft is airborne (thesis Sec. 4.3) and every
/// model input has had a sample.
pub struct Estimator<'s, T> {
    run: Run<'s>,
    lookahead: Lookahead<T>,
    inputs: InputTracker,
    /// Inputs in force at the previous row.
    u_prev: Inputs,
    /// Per GPS column, whether any row had a value.
    gps_seen: [bool; 6],
    /// When Filter 2's covariance broke down \[s\]: from then on only Filter 1 runs (no
    /// rows reach the sink), so that the end of the run can say whether inconsistent input
    /// broke it, from the whole flight's GPS evidence.
    filter2_failed_at_s: Option<f64>,
    driver: Driver,
}

/// What the filter steps share of the run, whichever the filter structure.
struct Run<'s> {
    schedule: &'s ModelSchedule,
    cfg: EstimatorConfig,
    scheduler: ScheduleCursor<'s>,
    summary: RunSummary,
    /// The model's propulsion input is thrust, not rpm.
    uses_thrust: bool,
    /// The propulsion input's noise where it is N1 or throttle (the largest any model of
    /// the set records), in its unit.
    propulsion_noise_std: Option<f64>,
    /// The previous estimate's airspeed (the scheduling variable) \[m/s\].
    airspeed_mps: f64,
    /// The windowed test of the updates' innovations.
    consistency: crate::ConsistencyMonitor,
}

/// A row's inputs as the filter steps take them.
#[derive(Clone, Copy)]
struct RowInputs {
    /// Every model input has had a sample.
    ready: bool,
    /// In force at this row.
    now: Inputs,
    /// Mean over the interval to this row.
    mean: Inputs,
}

/// The filter structure's state (boxed: one allocation per run, none per row).
enum Driver {
    Cascaded(Box<Cascade>),
    Single(Box<Single>),
}

/// The cascade's state (thesis Sec. 4.2).
struct Cascade {
    ins: InsStream,
    filter: Option<AirMassModes>,
    last_update_s: f64,
    last_gps_s: f64,
}

/// The single filter's state (thesis Sec. 4.1).
struct Single {
    frame: NedFrame,
    /// Whether a fix fast enough to align on has been seen (rows before it are skipped).
    reached_alignment: bool,
    filter: Option<SingleFilter>,
    last_fix_s: f64,
}

impl<'s, T> Estimator<'s, T> {
    /// An estimator with `schedule`'s model(s) and `cfg`.
    ///
    /// # Errors
    /// [`AirDataError::Tuning`] for a tuning value out of range.
    pub fn new(schedule: &'s ModelSchedule, cfg: &EstimatorConfig) -> Result<Self, AirDataError> {
        cfg.air_mass
            .check()
            .map_err(|message| AirDataError::Tuning { message })?;
        let driver = match cfg.architecture {
            Architecture::Cascaded => Driver::Cascaded(Box::new(Cascade {
                ins: InsStream::new(&cfg.ins),
                filter: None,
                last_update_s: f64::NEG_INFINITY,
                last_gps_s: f64::NEG_INFINITY,
            })),
            Architecture::Single => Driver::Single(Box::new(Single {
                frame: NedFrame::default(),
                reached_alignment: false,
                filter: None,
                last_fix_s: f64::NEG_INFINITY,
            })),
        };
        let fastest_mode_radps = schedule.fastest_mode_radps();
        Ok(Self {
            run: Run {
                schedule,
                cfg: cfg.clone(),
                scheduler: schedule.cursor(),
                summary: RunSummary {
                    fastest_mode_radps,
                    covariance_step_limit_s: cfg
                        .covariance_step_s
                        .unwrap_or(COVARIANCE_STEP_MODE_FRACTION / fastest_mode_radps)
                        .min(cfg.air_mass.run_tuning().update_period_s),
                    ..RunSummary::default()
                },
                uses_thrust: schedule.input_columns().0[3].as_deref() == Some("thrust_n"),
                propulsion_noise_std: schedule
                    .models()
                    .iter()
                    .filter_map(|m| m.propulsion_noise_std)
                    .reduce(f64::max),
                airspeed_mps: 0.0,
                consistency: crate::ConsistencyMonitor::new(cfg.consistency.clone()),
            },
            lookahead: Lookahead::default(),
            inputs: InputTracker::new(schedule.input_columns(), schedule.max_input_delay_s()),
            u_prev: Inputs::zeros(),
            gps_seen: [false; 6],
            filter2_failed_at_s: None,
            driver,
        })
    }

    /// Takes one row (rows in time order; `tag` comes back with its estimate) and hands the
    /// previous row's estimate, once the air data filter runs, to `sink`.
    ///
    /// # Errors
    /// A numerical failure, or the sink's error.
    pub fn push(
        &mut self,
        row: SensorRow,
        tag: T,
        sink: &mut impl FnMut(&EstimateRow, T) -> Result<(), AirDataError>,
    ) -> Result<(), AirDataError> {
        for (seen, v) in self.gps_seen.iter_mut().zip(&row.gps) {
            *seen = *seen || !v.is_nan();
        }
        match self.lookahead.push(row, tag) {
            Some((r, tag)) => self.take(&r, tag, sink),
            None => Ok(()),
        }
    }

    /// Takes the flight's last row and ends the run.
    ///
    /// # Errors
    /// A GPS position or input column with no sample in the whole flight, or a GPS velocity
    /// component where the others have samples (`file` names the flight);
    /// no alignment; an INS that rejected most GPS fixes (the IMU and GPS columns disagree);
    /// a numerical failure (Filter 2's breaks down are told here, after Filter 1 has run to
    /// the end, so that inconsistent input is named as the cause when it is one; no row
    /// after the breakdown reached the sink), or the sink's error.
    pub fn finish(
        mut self,
        file: &str,
        sink: &mut impl FnMut(&EstimateRow, T) -> Result<(), AirDataError>,
    ) -> Result<RunSummary, AirDataError> {
        if let Some((r, tag)) = self.lookahead.finish() {
            self.take(&r, tag, sink)?;
        }
        let columns = self.run.schedule.input_columns();
        // GPS velocity may be absent altogether (position-only receivers), not in part.
        let no_velocity = self.gps_seen[3..].iter().all(|seen| !seen);
        let never: Vec<String> = (0..if no_velocity { 3 } else { 6 })
            .filter(|&i| !self.gps_seen[i])
            .map(|i| aerofit_flightlog::columns::GPS[i].to_owned())
            .chain(
                (0..N_INPUTS)
                    .filter(|&i| !self.inputs.seen[i])
                    .filter_map(|i| columns.0[i].clone()),
            )
            .collect();
        if !never.is_empty() {
            return Err(AirDataError::FlightLog(FlightLogError::MissingColumns {
                file: PathBuf::from(file),
                names: never,
            }));
        }
        let aligned = match &self.driver {
            Driver::Cascaded(c) => c.ins.ins().is_some(),
            Driver::Single(s) => s.reached_alignment,
        };
        if !aligned {
            return Err(AirDataError::NoAlignment {
                file: file.to_owned(),
                min_speed_mps: ALIGN_MIN_SPEED_MPS,
            });
        }
        if let Some(e) = self.inconsistent_input(file) {
            return Err(e);
        }
        match self.filter2_failed_at_s {
            Some(time_s) => Err(AirDataError::CovarianceNotPositiveDefinite { time_s }),
            None => Ok(self.run.summary),
        }
    }

    /// An INS that rejects a large share of the GPS fixes is not being fed what the log's
    /// column names promise (a gyro in deg/s, an accelerometer in g): the error that says
    /// so, rather than hand over estimates built on it (`file` names the flight).
    fn inconsistent_input(&self, file: &str) -> Option<AirDataError> {
        let s = self.run.summary;
        (s.gps_fixes >= 20
            && s.gps_rejected as f64 > MAX_GPS_REJECTED_FRACTION * s.gps_fixes as f64)
            .then(|| AirDataError::ImuGpsInconsistent {
                file: file.to_owned(),
                rejected: s.gps_rejected,
                fixes: s.gps_fixes,
            })
    }

    /// One cleaned row through the filters.
    fn take(
        &mut self,
        r: &CleanRow,
        tag: T,
        sink: &mut impl FnMut(&EstimateRow, T) -> Result<(), AirDataError>,
    ) -> Result<(), AirDataError> {
        let t = r.imu.time_s;
        self.inputs.update(t, &r.raw.inputs);
        // The inputs that act now: each one's logged value its delay ago.
        let delays = self.run.schedule.input_delays_at(self.run.airspeed_mps);
        let u_now = self.inputs.delayed(t, &delays);
        let u_prev = std::mem::replace(&mut self.u_prev, u_now);
        let row = RowInputs {
            ready: self.inputs.all_seen(),
            now: u_now,
            mean: (u_prev + u_now) * 0.5,
        };
        let run = &mut self.run;
        let (ctx, stepped) = match &mut self.driver {
            Driver::Cascaded(c) => {
                let gps = match c.ins.step(r)? {
                    InsStep::Waiting => return Ok(()),
                    InsStep::Aligned => {
                        // Aligned again in motion: Filter 2 started on the first attitude
                        // starts again on this one.
                        c.filter = None;
                        return Ok(());
                    }
                    InsStep::Navigated(gps) => gps,
                };
                let accepted = gps.is_some_and(|g| g.accepted);
                let s = &mut run.summary;
                s.gps_fixes += u64::from(gps.is_some());
                s.imu_spikes += u64::from(r.spike);
                s.gps_rejected += u64::from(gps.is_some() && !accepted);
                s.gps_position_only_fixes = c.ins.position_only_fixes();
                if accepted {
                    c.last_gps_s = t;
                }
                if self.filter2_failed_at_s.is_some() {
                    return Ok(());
                }
                let ctx = RowContext::new(r, t - c.last_gps_s, &self.inputs);
                let stepped = match step_cascade(c, accepted, run, &ctx, &row) {
                    Err(AirDataError::CovarianceNotPositiveDefinite { time_s }) => {
                        self.filter2_failed_at_s = Some(time_s);
                        return Ok(());
                    }
                    other => other?,
                };
                (ctx, stepped)
            }
            Driver::Single(sf) => {
                let fix = sf.frame.fix(&r.raw);
                if fix.is_some_and(|f| !f.has_velocity) {
                    return Err(AirDataError::SingleNeedsGpsVelocity { time_s: t });
                }
                if !sf.reached_alignment {
                    if !fix.is_some_and(|f| f.v_ned_mps.xy().norm() >= ALIGN_MIN_SPEED_MPS) {
                        return Ok(());
                    }
                    sf.reached_alignment = true;
                }
                run.summary.imu_spikes += u64::from(r.spike);
                if fix.is_some() {
                    sf.last_fix_s = t;
                }
                let ctx = RowContext::new(r, t - sf.last_fix_s, &self.inputs);
                let stepped = step_single(sf, r, fix, run, &ctx, &row)?;
                (ctx, stepped)
            }
        };
        let Some(Stepped {
            air,
            update,
            extrapolated,
        }) = stepped
        else {
            return Ok(());
        };
        run.airspeed_mps = air.airspeed_mps;
        let (air_mass_probability, roughest) = match &self.driver {
            Driver::Cascaded(c) => c
                .filter
                .as_ref()
                .map_or((None, None), |f| (f.probabilities(), f.roughest())),
            Driver::Single(_) => (None, None),
        };
        let out_of_envelope = !run.schedule.inside_envelope(air.airspeed_mps);
        match &update {
            Some(innovation) => run.consistency.add(ctx.time_s, innovation),
            None => run.consistency.advance(ctx.time_s),
        }
        let consistent = run.consistency.consistent();
        let s = &mut run.summary;
        s.rows += 1;
        s.out_of_envelope_rows += u64::from(out_of_envelope);
        s.extrapolated_rows += u64::from(extrapolated);
        s.consistency_checked_rows += u64::from(consistent.is_some());
        s.inconsistent_rows += u64::from(consistent == Some(false));
        if let (Some(p), Some(roughest)) = (&air_mass_probability, &roughest) {
            s.air_mass
                .get_or_insert_with(AirMassSummary::default)
                .add(p, roughest);
        }
        sink(
            &EstimateRow {
                row: ctx.row,
                time_s: ctx.time_s,
                air,
                update,
                rejected_updates: s.rejected_updates,
                gps_rejected: s.gps_rejected,
                imu_spikes: s.imu_spikes,
                gps_age_s: ctx.gps_age_s,
                rpm_age_s: ctx.rpm_age_s,
                stuck_input_s: ctx.frozen_s.iter().copied().fold(0.0, f64::max),
                out_of_envelope,
                extrapolated,
                active: run.scheduler.active(),
                consistent,
                air_mass_probability,
                roughest,
            },
            tag,
        )
    }
}

/// One row of the cascade after Filter 1 has taken it: Filter 2 starts (once airborne) or
/// propagates its model over the interval with the mean of the two end samples of the
/// surfaces (held rpm), and, when Filter 1 has just accepted a GPS fix and at least
/// `update_period_s` has passed since its last update, updates on Filter 1's solution.
/// Returns the estimate, with this row's update if there was one.
fn step_cascade(
    c: &mut Cascade,
    fix_accepted: bool,
    run: &mut Run<'_>,
    ctx: &RowContext,
    row: &RowInputs,
) -> Result<Option<Stepped>, AirDataError> {
    let t = ctx.time_s;
    let Cascade {
        ins,
        filter,
        last_update_s,
        last_gps_s,
    } = c;
    let Some(ins) = ins.ins() else {
        return Ok(None); // unreachable: Filter 2 runs on a navigating Filter 1
    };
    let Some(f2) = filter.as_mut() else {
        let v = ins.v_ned_mps();
        if !(row.ready && airborne(&v, run.schedule, run.cfg.air_mass.run_tuning())) {
            return Ok(None);
        }
        let nav = NavMeasurement::from_ins(ins);
        let model = run.scheduler.model_at(v.norm(), 0.0);
        let mut f2 = AirMassModes::new(&run.cfg.air_mass, &model, &nav, &ins.omega_body_radps(), t);
        f2.for_each(|f| {
            f.set_covariance_step_s(run.summary.covariance_step_limit_s);
            if run.uses_thrust {
                f.use_thrust_input();
            }
            if let Some(std) = run.propulsion_noise_std {
                f.use_propulsion_noise_std(std);
            }
        });
        run.summary.start_time_s = Some(t);
        *last_update_s = t;
        let air = f2.estimate();
        *filter = Some(f2);
        return Ok(Some(Stepped::started(air)));
    };
    let dt = ctx.dt_s;
    let model = run.scheduler.model_at(run.airspeed_mps, dt);
    f2.for_each(|f| {
        for (slot, seconds) in ctx.frozen_s.iter().enumerate() {
            f.set_input_frozen(slot, *seconds > FROZEN_INPUT_S);
        }
    });
    let steps_before = f2.covariance_steps();
    f2.predict(&model, &row.mean, dt);
    let mut update = None;
    // Updates follow Filter 1's accepted GPS fixes; when the fixes stop (an outage, or a
    // run of rejected ones), Filter 1 coasts on its IMU and its covariance grows, and the
    // updates go on at the same period on that coasting solution, with that covariance.
    let period_passed = t - *last_update_s >= run.cfg.air_mass.run_tuning().update_period_s - 1e-9;
    let coasting = t - *last_gps_s > GPS_GAP_S;
    if period_passed && (fix_accepted || coasting) {
        let nav = NavMeasurement::from_ins(ins);
        let modes = f2.update(&model, &nav, &row.now, t);
        run.summary.force_rejected += u64::from(modes.force.is_some_and(|f| !f.accepted));
        let innovation = modes.nav;
        run.summary.inflated_updates += u64::from(innovation.inflated);
        run.summary.updates += 1;
        run.summary.rejected_updates += u64::from(!innovation.accepted);
        *last_update_s = t;
        update = Some(innovation);
    }
    if !f2.restart_broken_modes() {
        return Err(AirDataError::CovarianceNotPositiveDefinite { time_s: t });
    }
    run.summary.covariance_steps += f2.covariance_steps() - steps_before;
    Ok(Some(Stepped::new(f2.estimate(), update, &model, row)))
}

/// One row of the single filter (from the first fix fast enough to align on): it starts on
/// a fix once airborne, levelled and headed as Filter 1 aligns; then the model time update,
/// the gyro and accelerometer update, and GPS velocity at each fix.
fn step_single(
    sf: &mut Single,
    r: &CleanRow,
    fix: Option<GpsFix>,
    run: &mut Run<'_>,
    ctx: &RowContext,
    row: &RowInputs,
) -> Result<Option<Stepped>, AirDataError> {
    let (gyro, accel) = (r.imu.gyro_radps, r.imu.accel_mps2);
    let Some(f) = sf.filter.as_mut() else {
        let Some(fix) = fix.filter(|f| {
            row.ready && airborne(&f.v_ned_mps, run.schedule, run.cfg.air_mass.run_tuning())
        }) else {
            return Ok(None);
        };
        let attitude = Ins::align(run.cfg.ins.clone(), &fix, &accel).quat_ned_body();
        let model = run.scheduler.model_at(fix.v_ned_mps.norm(), 0.0);
        let mut f = SingleFilter::new(
            run.cfg.air_mass.run_tuning().clone(),
            run.cfg.ins.clone(),
            &model,
            attitude,
            &fix.v_ned_mps,
            &gyro,
        );
        if run.uses_thrust {
            f.use_thrust_input();
        }
        if let Some(std) = run.propulsion_noise_std {
            f.use_propulsion_noise_std(std);
        }
        run.summary.start_time_s = Some(ctx.time_s);
        let air = f.estimate();
        sf.filter = Some(f);
        return Ok(Some(Stepped::started(air)));
    };
    let dt = ctx.dt_s;
    let model = run.scheduler.model_at(run.airspeed_mps, dt);
    for (slot, seconds) in ctx.frozen_s.iter().enumerate() {
        f.set_input_frozen(slot, *seconds > FROZEN_INPUT_S);
    }
    f.predict(&model, &row.mean, dt);
    let imu = f.update_imu(&model, &gyro, &accel, &row.now);
    run.summary.force_rejected += u64::from(!imu.accepted);
    let update = fix.map(|fix| {
        let innovation = f.update_gps_velocity(&fix.v_ned_mps);
        run.summary.updates += 1;
        run.summary.rejected_updates += u64::from(!innovation.accepted);
        innovation
    });
    if !f.is_healthy() {
        return Err(AirDataError::CovarianceNotPositiveDefinite { time_s: ctx.time_s });
    }
    Ok(Some(Stepped::new(f.estimate(), update, &model, row)))
}

/// What Filter 2 made of a row.
struct Stepped {
    air: AirDataEstimate,
    /// This row's update, if one was made.
    update: Option<Innovation>,
    /// Whether the model is extrapolated at the estimate (see
    /// [`ModelDynamics::beyond_excursions`]).
    extrapolated: bool,
}

impl Stepped {
    /// The row Filter 2 starts on: no update, nothing extrapolated yet.
    fn started(air: AirDataEstimate) -> Self {
        Self {
            air,
            update: None,
            extrapolated: false,
        }
    }

    fn new(
        air: AirDataEstimate,
        update: Option<Innovation>,
        model: &ModelDynamics,
        row: &RowInputs,
    ) -> Self {
        let extrapolated =
            model.beyond_excursions(&air.v_body_mps, &air.omega_body_radps, &row.mean);
        Self {
            air,
            update,
            extrapolated,
        }
    }
}

/// What is known of a row before the filter runs on it: where it is, and the health of its
/// inputs.
struct RowContext {
    row: usize,
    time_s: f64,
    /// Time since the previous row \[s\] (0 on the first).
    dt_s: f64,
    gps_age_s: f64,
    rpm_age_s: f64,
    /// How long each surface has read the same value [s].
    frozen_s: [f64; N_INPUTS],
}

impl RowContext {
    fn new(r: &CleanRow, gps_age_s: f64, inputs: &InputTracker) -> Self {
        let t = r.imu.time_s;
        Self {
            row: r.raw.row,
            time_s: t,
            dt_s: r.dt_s().unwrap_or(0.0),
            gps_age_s,
            rpm_age_s: inputs.propulsion_age_s(t),
            frozen_s: inputs.frozen_s(t),
        }
    }
}
