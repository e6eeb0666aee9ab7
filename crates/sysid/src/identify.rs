//! Identifying one axis from flights: trim, maneuvers, equation-error start, output error.

use crate::delay::{DelayChoice, DelayData, DelayEstimate, DelayStatus, delay_std_s, fit_delays};
use crate::inputs::{HoldChoice, InputTreatment, SmoothingChoice, interval_value, treat_inputs};
use crate::kinematics::{
    KinematicTrim, Kinematics, apply_forcing, forcing, forcing_names, with_forcing_gains,
};
use crate::oe::{Deferred, fit_deferred};
use crate::prepare::{
    AxisSignals, MIN_QUIET_S, SegmentConfig, Window, auto_trim_window, axis_signals, median_dt,
    split_maneuvers, window_of_times,
};
use crate::stats::{OutputMetrics, output_metrics};
use crate::{
    IdentifyError, Maneuver, Observer, OeConfig, OeResult, Parameters, Structure, equation_error,
};
use aerofit_core::AirData;
use aerofit_flightlog::FlightLog;
use aerofit_model::{Axis, AxisModel};
use nalgebra::{DMatrix, DVector};

/// Standard gravity [m/s^2] in the fixed gravity entries of A.
const G_MPS2: f64 = 9.80665;

/// Settings of an axis identification.
#[derive(Clone, Debug, PartialEq)]
pub struct IdentifyConfig {
    /// Automatic maneuver splitting.
    pub segment: SegmentConfig,
    /// Output-error iteration.
    pub oe: OeConfig,
    /// Trim window [s] (same for every flight); `None` finds the quiet segment before the
    /// first input.
    pub trim_window_s: Option<(f64, f64)>,
    /// Maneuver windows [s] chosen by hand (applied to every flight); empty splits
    /// automatically by input activity.
    pub windows_s: Vec<(f64, f64)>,
    /// Smallest ratio of an input's RMS perturbation (in its most active maneuver) to the
    /// noise of its reading as fitted. Output error takes the inputs as exact; noise of
    /// standard deviation n on an input moved by s RMS attenuates its derivatives by
    /// n^2 / (s^2 + n^2) (errors in variables), so 3 keeps that below 10%. Logged commands
    /// held between samples have no noise, and any motion identifies.
    pub min_input_snr: f64,
    /// Largest correlation two inputs of an axis may have over the maneuvers before they
    /// are refused as moved together.
    pub max_input_correlation: f64,
    /// How each input is taken between samples ([`crate::inputs`]): detected per input by
    /// default.
    pub input_hold: HoldChoice,
    /// Whether each input is smoothed before the fit ([`crate::inputs`]): chosen per input
    /// by default (none for held commands and noise-free readings).
    pub input_smoothing: SmoothingChoice,
    /// Whether the accelerometers are fitted too: a_x, a_z (longitudinal) and a_y (lateral)
    /// as extra outputs that share the force rows' parameters.
    pub accel_outputs: AccelOutputs,
    /// Entries held fixed at a value instead of estimated (overrides the default structure).
    pub fixed: Vec<EntryValue>,
    /// Entries estimated although the default structure fixes them (at zero start).
    pub freed: Vec<Entry>,
    /// Whether the gravity and Euler-kinematic terms beyond the linear ones enter as a known
    /// forcing from the measured attitude and rates ([`crate::kinematics`]).
    pub kinematics: Kinematics,
    /// With `kinematics` linear: whether the axes are identified with the nonlinear
    /// kinematics too, and the fit of higher likelihood kept ([`crate::identify_axes`];
    /// `--kinematics auto`).
    pub kinematics_auto: bool,
    /// Whether the inputs' pure time delays are estimated ([`crate::delay`]): by default,
    /// where the data identify them.
    pub input_delay: DelayChoice,
    /// Delays held at the user's values [s], by input name (they are not estimated).
    pub given_delays_s: Vec<(String, f64)>,
}

/// `--accel-outputs`: whether the accelerometers are outputs of the fit.
///
/// The specific force a_x, a_z (a_y) is a row of the state equation plus known kinematic
/// terms ([`accel_offset`]), so it measures the force rows' derivatives directly, and with
/// far less noise than the pitot and vanes do through u and w (v). Without it a record of
/// short maneuvers leaves the X and Z rows to the air data alone, whose noise can outweigh
/// the response; the fit then wanders to an unphysical optimum (Klein & Morelli Ch. 6 and
/// Jategaonkar Ch. 4 fit accelerometers wherever they are logged).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum AccelOutputs {
    /// Fitted where every flight logs the axis's accelerometers.
    Auto,
    /// Always fitted (a flight without them is refused).
    On,
    /// Not fitted, except where a vane is missing and they stand in for it.
    Off,
}

impl AccelOutputs {
    /// Whether `axis` of `flights` is fitted to its accelerometers.
    pub fn fitted(self, axis: Axis, flights: &[FlightLog]) -> bool {
        match self {
            Self::On => true,
            Self::Off => false,
            Self::Auto => accel_columns(axis)
                .iter()
                .all(|(name, _)| flights.iter().all(|log| log.has(name))),
        }
    }
}

/// A model entry by name: `A[row_state, column_state]` or `B[row_state, input]`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Entry {
    /// `A` or `B`.
    pub matrix: char,
    /// Row (a state name).
    pub row: String,
    /// Column (a state name for A, an input name for B).
    pub column: String,
}

/// An entry and the value to hold it at.
#[derive(Clone, Debug, PartialEq)]
pub struct EntryValue {
    /// The entry.
    pub entry: Entry,
    /// Its value (units of the entry).
    pub value: f64,
}

impl Entry {
    /// Parses `A[u_mps,q_radps]` or `B[q_radps,elevator_rad]`.
    pub fn parse(text: &str) -> Option<Self> {
        let text = text.trim();
        let matrix = text.chars().next()?;
        if !matches!(matrix, 'A' | 'B') {
            return None;
        }
        let inner = text[1..].strip_prefix('[')?.strip_suffix(']')?;
        let (row, column) = inner.split_once(',')?;
        Some(Self {
            matrix,
            row: row.trim().to_owned(),
            column: column.trim().to_owned(),
        })
    }

    /// (row, column) indices in an axis, if the entry belongs to it.
    fn indices(&self, states: &[String], inputs: &[String]) -> Option<(usize, usize)> {
        let row = states.iter().position(|s| *s == self.row)?;
        let columns = if self.matrix == 'A' { states } else { inputs };
        let column = columns.iter().position(|s| *s == self.column)?;
        Some((row, column))
    }
}

impl std::fmt::Display for Entry {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}[{},{}]", self.matrix, self.row, self.column)
    }
}

impl Default for IdentifyConfig {
    fn default() -> Self {
        Self {
            segment: SegmentConfig::default(),
            oe: OeConfig::default(),
            trim_window_s: None,
            windows_s: Vec::new(),
            min_input_snr: 3.0,
            max_input_correlation: 0.95,
            input_hold: HoldChoice::Auto,
            input_smoothing: SmoothingChoice::Auto,
            accel_outputs: AccelOutputs::Auto,
            fixed: Vec::new(),
            freed: Vec::new(),
            kinematics: Kinematics::Linear,
            kinematics_auto: true,
            input_delay: DelayChoice::Auto,
            given_delays_s: Vec::new(),
        }
    }
}

impl IdentifyConfig {
    /// The thesis's own fit (Sec. 3.2.2): the App. C model fitted to the states alone (the
    /// accelerometers only where a vane is missing) with the linear kinematics and no input
    /// delays. The estimator's turbulence presets were set with such models.
    pub fn thesis_form() -> Self {
        Self {
            accel_outputs: AccelOutputs::Off,
            kinematics_auto: false,
            input_delay: DelayChoice::Off,
            ..Self::default()
        }
    }
}

/// The model structure of thesis Appendix C for an axis, with the fixed entries (gravity,
/// kinematics) of a trim at pitch `theta0` and bank `phi0`.
///
/// Longitudinal (C.3)-(C.6), (C.9): u, w, q rows free against u, w, q; elevator free on u,
/// w, q; thrust (rpm) only on u (it acts through the CG: Z_rpm = M_rpm = 0);
/// X_theta = -g cos(theta0), Z_theta = -g sin(theta0) cos(phi0), theta_dot = cos(phi0) q.
/// Lateral: v, p, r rows free against v, p, r; aileron and rudder free on all three;
/// Y_phi = g cos(theta0) cos(phi0), phi_dot = p + tan(theta0) cos(phi0) r.
pub fn axis_structure(
    axis: Axis,
    inputs: &[&str],
    theta0: f64,
    phi0: f64,
) -> (Structure, DMatrix<f64>, DMatrix<f64>) {
    let states: Vec<String> = axis.states().iter().map(|s| (*s).to_owned()).collect();
    let m = inputs.len();
    let mut a = DMatrix::zeros(4, 4);
    let mut free_a = Vec::new();
    for i in 0..3 {
        for j in 0..3 {
            free_a.push((i, j));
        }
    }
    let mut free_b = Vec::new();
    match axis {
        Axis::Longitudinal => {
            // States u, w, q, theta: the free block is rows/cols 0..3.
            a[(0, 3)] = -G_MPS2 * theta0.cos();
            a[(1, 3)] = -G_MPS2 * theta0.sin() * phi0.cos();
            a[(3, 2)] = phi0.cos();
            free_b.extend([(0, 0), (1, 0), (2, 0)]);
            if m > 1 {
                free_b.push((0, 1));
            }
        }
        Axis::Lateral => {
            a[(0, 3)] = G_MPS2 * theta0.cos() * phi0.cos();
            a[(3, 1)] = 1.0;
            a[(3, 2)] = theta0.tan() * phi0.cos();
            for i in 0..3 {
                for j in 0..m {
                    free_b.push((i, j));
                }
            }
        }
    }
    let structure = Structure {
        states,
        inputs: inputs.iter().map(|s| (*s).to_owned()).collect(),
        free_a,
        free_b,
        free_bias: vec![0, 1, 2],
        estimate_x0: true,
        extra_outputs: Vec::new(),
        unmeasured: Vec::new(),
    };
    (structure, a, DMatrix::zeros(4, m))
}

/// How well the fitted model follows one maneuver: a maneuver that leaves the range where
/// the linear model holds (a spiral that dives, the airspeed far from the trim) stands out
/// by its residuals, and `--window` can leave it out.
#[derive(Clone, Debug, PartialEq)]
pub struct ManeuverFit {
    /// The flight (index into the flights given).
    pub flight: usize,
    /// Its window \[s\].
    pub window_s: (f64, f64),
    /// Its residual power per sample (each measured output over its noise variance `R`)
    /// over that of all the axis's maneuvers together: 1 for a maneuver fitted as well as
    /// the average.
    pub residual_ratio: f64,
    /// Its airspeed range \[m/s\].
    pub airspeed_mps: [f64; 2],
}

/// The identified axis with its statistics.
#[derive(Clone, Debug)]
pub struct AxisFit {
    /// The axis.
    pub axis: Axis,
    /// The structure fitted.
    pub structure: Structure,
    /// Trim values (air data, states, inputs) averaged over the flights' trim windows.
    pub trim: Vec<(String, f64)>,
    /// Identified A.
    pub a: DMatrix<f64>,
    /// Identified B.
    pub b: DMatrix<f64>,
    /// Bias: mean of the per-maneuver biases.
    pub bias: DVector<f64>,
    /// Standard errors of A (0 for fixed entries).
    pub a_std: DMatrix<f64>,
    /// Standard errors of B.
    pub b_std: DMatrix<f64>,
    /// Standard error of the mean bias.
    pub bias_std: DVector<f64>,
    /// The equation-error start (also a cross-check).
    pub equation_error: Parameters,
    /// The output-error result.
    pub oe: OeResult,
    /// Fit metrics per output over the maneuvers (perturbations from trim).
    pub metrics: Vec<OutputMetrics>,
    /// Maneuvers fitted: (flight index, start [s], end [s]).
    pub windows: Vec<(usize, f64, f64)>,
    /// Where each flight's trim came from, in flight order.
    pub trim_sources: Vec<TrimSource>,
    /// The kinematics the fit was made with.
    pub kinematics: Kinematics,
    /// Why they were chosen, where `--kinematics auto` chose them.
    pub kinematics_reason: Option<String>,
    /// How each flight's inputs were taken between samples and smoothed, in flight order.
    pub input_treatments: Vec<Vec<InputTreatment>>,
    /// Each input's delay, in input order.
    pub delays: Vec<DelayEstimate>,
    /// Airspeed range over the maneuvers [m/s].
    pub airspeed_range_mps: [f64; 2],
    /// The largest deviation from the trim of each measured state over the maneuvers, in the
    /// state's unit: how far they took the aircraft from the point the linear model is
    /// about (a maneuver that banks far from it can bend a fit the linear model cannot
    /// follow there).
    pub excursions: Vec<(String, f64)>,
    /// The largest deviation from the trim of each input over the maneuvers, in the input's
    /// unit (input order).
    pub input_excursions: Vec<(String, f64)>,
    /// How well the model follows each maneuver (the order of `windows`).
    pub maneuver_fits: Vec<ManeuverFit>,
    /// Things a user should know (correlated parameters, weak excitation).
    pub warnings: Vec<String>,
    /// The model's error in its force and moment rows on these flights
    /// ([`crate::model_error`]), for the estimator's bias states.
    pub model_error: Vec<crate::model_error::RowError>,
    /// Correlation matrix of the shared (A, B) parameters, in theta order.
    pub correlation: DMatrix<f64>,
}

/// The factor by which [`smooth_twice`] of `width` scales white noise: the norm of its
/// triangular kernel, the box of `width` convolved with itself over `width^2`.
fn smoothing_noise_gain(width: usize) -> f64 {
    if width <= 1 {
        return 1.0;
    }
    let w = width as f64;
    let sum_sq: f64 = (1..=width)
        .map(|k| (k as f64 / (w * w)).powi(2))
        .sum::<f64>()
        * 2.0
        - (1.0 / w).powi(2);
    sum_sq.sqrt()
}

/// Centred moving average of odd width `width`, twice: zero phase, triangular weights.
pub(crate) fn smooth_twice(x: &[f64], width: usize) -> Vec<f64> {
    if width <= 1 || x.len() < width {
        return x.to_vec();
    }
    let half = width / 2;
    let pass = |v: &[f64]| -> Vec<f64> {
        let n = v.len();
        (0..n)
            .map(|k| {
                let lo = k.saturating_sub(half);
                let hi = (k + half).min(n - 1);
                v[lo..=hi].iter().sum::<f64>() / (hi - lo + 1) as f64
            })
            .collect()
    };
    pass(&pass(x))
}

/// `[V, alpha, beta]` [m/s, rad] as air data.
pub(crate) fn air_data(v_alpha_beta: &[f64; 3]) -> AirData {
    let [airspeed_mps, alpha_rad, beta_rad] = *v_alpha_beta;
    AirData {
        airspeed_mps,
        alpha_rad,
        beta_rad,
    }
}

pub(crate) fn mean_over(x: &[f64], w: Window) -> f64 {
    x[w.start..w.end].iter().sum::<f64>() / (w.end - w.start) as f64
}

pub(crate) fn file_name(log: &FlightLog) -> String {
    log.source()
        .map_or_else(|| "<in-memory log>".to_owned(), |p| p.display().to_string())
}

struct FlightPrep {
    signals: AxisSignals,
    /// Noise standard deviation of each input as fitted (the raw reading's, times the
    /// smoothing's white-noise gain), in the input's unit.
    input_noise: Vec<f64>,
    /// How each input is taken between samples and smoothed.
    treatments: Vec<InputTreatment>,
    trim_window: Window,
    trim_source: TrimSource,
    windows: Vec<Window>,
    /// The extra outputs' columns ([`extra_output_columns`]): the accelerometers, and the
    /// airspeed of a longitudinal axis without an alpha vane.
    accel: Vec<Vec<f64>>,
}

/// The accelerometer axes that measure an axis's force rows, with the row they measure.
pub(crate) fn accel_columns(axis: Axis) -> &'static [(&'static str, usize)] {
    use aerofit_flightlog::columns as col;
    match axis {
        Axis::Longitudinal => &[(col::ACCEL_X, 0), (col::ACCEL_Z, 1)],
        Axis::Lateral => &[(col::ACCEL_Y, 0)],
    }
}

/// The flight-log columns an axis is fitted to beyond its states: the accelerometers where
/// `accel` says so ([`AccelOutputs`]) or where a state is not measured; and, for a
/// longitudinal axis without an alpha vane (u, w unmeasured), the airspeed.
pub(crate) fn extra_output_columns(axis: Axis, vaneless: bool, accel: bool) -> Vec<&'static str> {
    let mut names: Vec<&'static str> = if vaneless || accel {
        accel_columns(axis).iter().map(|(n, _)| *n).collect()
    } else {
        Vec::new()
    };
    if vaneless && axis == Axis::Longitudinal {
        names.push(aerofit_flightlog::columns::AIRSPEED);
    }
    names
}

/// The extra outputs of `names` ([`extra_output_columns`]) about a trim of body air
/// velocity `uvw0` [m/s], pitch `theta0` and bank `phi0` [rad]: each accelerometer through its
/// force row ([`accel_offset`]); the airspeed, linearised, dV = (u0 du + v0 dv + w0 dw) / V0
/// with no row of its own.
pub(crate) fn extra_outputs(
    axis: Axis,
    names: &[&str],
    uvw0: [f64; 3],
    theta0: f64,
    phi0: f64,
) -> Vec<crate::ExtraOutput> {
    let [u0, v0, w0] = uvw0;
    names
        .iter()
        .map(|&name| {
            if name == aerofit_flightlog::columns::AIRSPEED {
                let v_mps = (u0 * u0 + v0 * v0 + w0 * w0).sqrt().max(f64::MIN_POSITIVE);
                let c = match axis {
                    Axis::Longitudinal => [u0 / v_mps, w0 / v_mps, 0.0, 0.0],
                    Axis::Lateral => [v0 / v_mps, 0.0, 0.0, 0.0],
                };
                crate::ExtraOutput {
                    name: name.to_owned(),
                    row: None,
                    c_offset: DVector::from_column_slice(&c),
                }
            } else {
                let row = accel_columns(axis)
                    .iter()
                    .find(|(n, _)| *n == name)
                    .map(|(_, row)| *row);
                crate::ExtraOutput {
                    name: name.to_owned(),
                    row,
                    c_offset: accel_offset(axis, name, u0, w0, theta0, phi0),
                }
            }
        })
        .collect()
}

/// The states an axis cannot measure on some of `flights`: the lateral v without a beta
/// vane, the longitudinal u and w without an alpha vane (issue 18).
pub(crate) fn unmeasured_states(axis: Axis, flights: &[FlightLog]) -> Vec<usize> {
    use aerofit_flightlog::columns as col;
    let lacks = |name: &str| flights.iter().any(|log| !log.has(name));
    match axis {
        Axis::Lateral if lacks(col::BETA) => vec![0],
        Axis::Longitudinal if lacks(col::ALPHA) => vec![0, 1],
        _ => Vec::new(),
    }
}

/// The bias row held at 0 where states are unmeasured: a constant offset of the unmeasured
/// states that leaves the measured outputs unchanged (any v offset; a (u, w) offset along
/// the constant airspeed), with the row biases shifted by A times it, leaves every output as
/// it was. Holding the side-force (v) or the normal-force (w) row's bias settles it: the
/// offset is then the one at which that force balances.
pub(crate) fn held_bias_row(axis: Axis) -> usize {
    match axis {
        Axis::Lateral => 0,
        Axis::Longitudinal => 1,
    }
}

/// The kinematic and gravity terms that turn a state-derivative row into specific force,
/// linearised about the trim (flight-log-v1 body axes):
/// a_x = u_dot + w q + g cos(theta) theta, a_z = w_dot - u q + g sin(theta) cos(phi) theta,
/// a_y = v_dot - w p + u r - g cos(theta) cos(phi) phi.
pub(crate) fn accel_offset(
    axis: Axis,
    name: &str,
    u0: f64,
    w0: f64,
    theta0: f64,
    phi0: f64,
) -> DVector<f64> {
    use aerofit_flightlog::columns as col;
    let v = match (axis, name) {
        (Axis::Longitudinal, col::ACCEL_X) => [0.0, 0.0, w0, G_MPS2 * theta0.cos()],
        (Axis::Longitudinal, _) => [0.0, 0.0, -u0, G_MPS2 * theta0.sin() * phi0.cos()],
        (Axis::Lateral, _) => [0.0, -w0, u0, -G_MPS2 * theta0.cos() * phi0.cos()],
    };
    DVector::from_column_slice(&v)
}

/// The maneuvers of a flight: split by input activity on the raw inputs, or the windows the
/// user chose (those with at least 10 samples).
pub(crate) fn maneuver_windows(raw: &AxisSignals, cfg: &IdentifyConfig) -> Vec<Window> {
    if cfg.windows_s.is_empty() {
        split_maneuvers(raw, &cfg.segment)
    } else {
        cfg.windows_s
            .iter()
            .map(|&(t0, t1)| window_of_times(&raw.time_s, t0, t1))
            .filter(|w| w.end > w.start + 10)
            .collect()
    }
}

/// The axis's signals raw and with each input smoothed as its treatment says, and the
/// treatments.
pub(crate) fn smoothed_signals(
    axis: Axis,
    log: &FlightLog,
    cfg: &IdentifyConfig,
) -> Result<(AxisSignals, AxisSignals, Vec<InputTreatment>), IdentifyError> {
    let raw = axis_signals(axis, log)?;
    let treatments = treat_inputs(&raw, cfg.input_hold, cfg.input_smoothing);
    let mut smoothed = raw.clone();
    for (u, tr) in smoothed.u.iter_mut().zip(&treatments) {
        *u = smooth_twice(u, tr.smoothing_samples);
    }
    Ok((raw, smoothed, treatments))
}

fn prepare_flight(
    axis: Axis,
    log: &FlightLog,
    cfg: &IdentifyConfig,
    extra_columns: &[&str],
) -> Result<FlightPrep, IdentifyError> {
    // Trim and maneuver edges come from the raw inputs (smoothing would blur the edges the
    // splitter looks for); the fit uses the smoothed ones.
    let (raw, signals, treatments) = smoothed_signals(axis, log, cfg)?;
    let n_samples = signals.time_s.len();
    let span_of = |w: Window| (signals.time_s[w.start], signals.time_s[w.end.max(1) - 1]);
    let (trim_window, trim_source) = match cfg.trim_window_s {
        Some((t0, t1)) => {
            let w = window_of_times(&signals.time_s, t0, t1);
            if w.end <= w.start + 10 {
                return Err(IdentifyError::NoTrim {
                    file: file_name(log),
                });
            }
            let (t0_s, t1_s) = span_of(w);
            (w, TrimSource::Given { t0_s, t1_s })
        }
        None => match auto_trim_window(&raw).filter(|w| w.end > w.start + 10) {
            Some(w) => {
                let (t0_s, t1_s) = span_of(w);
                (w, TrimSource::QuietSegment { t0_s, t1_s })
            }
            None => (
                Window {
                    start: 0,
                    end: n_samples,
                },
                TrimSource::RecordMean,
            ),
        },
    };
    let windows = maneuver_windows(&raw, cfg);
    log.require(extra_columns)?;
    let accel = extra_columns
        .iter()
        .map(|n| log.column(n).map(<[f64]>::to_vec).unwrap_or_default())
        .collect();
    let input_noise = treatments
        .iter()
        .map(|tr| tr.noise * smoothing_noise_gain(tr.smoothing_samples))
        .collect();
    Ok(FlightPrep {
        signals,
        input_noise,
        treatments,
        trim_window,
        trim_source,
        windows,
        accel,
    })
}

/// Where a flight's trim came from.
#[derive(Clone, Debug, PartialEq)]
pub enum TrimSource {
    /// The quiet segment before the first input [s].
    QuietSegment {
        /// Start [s].
        t0_s: f64,
        /// End [s].
        t1_s: f64,
    },
    /// The window the user gave (`trim_window_s`) [s].
    Given {
        /// Start [s].
        t0_s: f64,
        /// End [s].
        t1_s: f64,
    },
    /// The mean over the whole record: it has no quiet segment of [`MIN_QUIET_S`] before its
    /// first input (a record that begins at the input). Each maneuver's initial state and
    /// bias take up the offset of this trim from the true one.
    RecordMean,
}

impl std::fmt::Display for TrimSource {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::QuietSegment { t0_s, t1_s } => {
                write!(
                    f,
                    "the quiet segment {t0_s:.2}-{t1_s:.2} s before the first input"
                )
            }
            Self::Given { t0_s, t1_s } => write!(f, "the given window {t0_s:.2}-{t1_s:.2} s"),
            Self::RecordMean => write!(
                f,
                "the record's mean (no quiet segment of {MIN_QUIET_S} s before the first input; each maneuver's initial state and bias take up the offset)"
            ),
        }
    }
}

fn check_uniform(time_s: &[f64], w: Window, dt: f64, file: &str) -> Result<(), IdentifyError> {
    let (mut lo, mut hi) = (f64::INFINITY, 0.0f64);
    for pair in time_s[w.start..w.end].windows(2) {
        let d = pair[1] - pair[0];
        lo = lo.min(d);
        hi = hi.max(d);
    }
    if hi - lo > 0.01 * dt {
        return Err(IdentifyError::NonUniformTime {
            file: file.to_owned(),
            min_s: lo,
            max_s: hi,
        });
    }
    Ok(())
}

/// Identifies one axis from one or more flights near one trim.
///
/// Each flight's trim is the mean over its trim window; its maneuvers (split by input
/// activity, or chosen by hand) become perturbations from that trim, each with its own
/// initial state and bias. The equation-error estimate starts the output-error fit.
///
/// # Errors
/// Bad flight data ([`IdentifyError::FlightLog`]), no trim segment, no maneuvers, an
/// input without excitation, a non-uniform time base, or an output-error failure.
pub fn identify_axis(
    axis: Axis,
    flights: &[FlightLog],
    cfg: &IdentifyConfig,
    observer: &mut dyn Observer,
) -> Result<AxisFit, IdentifyError> {
    // A flight without air data gets them from GPS and attitude ([`crate::gps_air_data`]).
    let reconstructed = with_air_data(flights)?;
    let (flights, air_data_notes) = match &reconstructed {
        Some((logs, notes)) => (logs.as_slice(), notes.as_slice()),
        None => (flights, &[][..]),
    };
    // Without a vane on some flight, its states are not measured on any: the lateral axis
    // is fitted to p, r, phi and a_y, the longitudinal to V, q, theta, a_x, a_z (issue 18).
    let unmeasured = unmeasured_states(axis, flights);
    let vaneless = !unmeasured.is_empty();
    let extra_columns =
        extra_output_columns(axis, vaneless, cfg.accel_outputs.fitted(axis, flights));
    let preps = flights
        .iter()
        .map(|log| prepare_flight(axis, log, cfg, &extra_columns))
        .collect::<Result<Vec<_>, _>>()?;
    let axis_key = axis.key();
    let Some(first) = preps.first() else {
        return Err(IdentifyError::NoManeuvers {
            axis: axis_key,
            files: Vec::new(),
        });
    };
    let inputs = first.signals.inputs.clone();
    let n = 4;
    let m = inputs.len();
    let mut maneuvers = Vec::new();
    let mut windows = Vec::new();
    let mut trim_sum: Vec<f64> = Vec::new();
    // Largest RMS of each input over one maneuver: an input moved in one window of ten is
    // excited, even though its RMS over all of them is small.
    let mut input_rms = vec![0.0f64; m];
    let mut v_range = [f64::INFINITY, f64::NEG_INFINITY];
    let mut maneuver_airspeed: Vec<[f64; 2]> = Vec::new();
    // Per flight: the air data [V, alpha, beta] and gyro means over its trim window; per
    // maneuver: its flight and window (for the kinematic forcing, once the trim is known).
    let mut flight_trims: Vec<([f64; 3], [f64; 3])> = Vec::new();
    let mut maneuver_spans: Vec<(usize, Window)> = Vec::new();
    // Per flight and input: the interval values over the whole record, about the flight's
    // trim, from which a delayed maneuver takes its inputs.
    let mut histories: Vec<Vec<Vec<f64>>> = Vec::new();
    let mut sample_histories: Vec<Vec<Vec<f64>>> = Vec::new();
    for (f, prep) in preps.iter().enumerate() {
        let s = &prep.signals;
        if s.inputs != inputs {
            return Err(IdentifyError::FlightLog(
                aerofit_flightlog::FlightLogError::MissingColumns {
                    file: flights[f]
                        .source()
                        .map(std::path::Path::to_path_buf)
                        .unwrap_or_default(),
                    names: inputs
                        .iter()
                        .filter(|i| !s.inputs.contains(i))
                        .map(|i| (*i).to_owned())
                        .collect(),
                },
            ));
        }
        let tw = prep.trim_window;
        let z_trim: Vec<f64> = s.z.iter().map(|z| mean_over(z, tw)).collect();
        let u_trim: Vec<f64> = s.u.iter().map(|u| mean_over(u, tw)).collect();
        let air_trim = [
            mean_over(&s.airspeed_mps, tw),
            mean_over(&s.alpha_rad, tw),
            mean_over(&s.beta_rad, tw),
        ];
        let gyro_mean = |name: &str| flights[f].column(name).map_or(0.0, |x| mean_over(x, tw));
        flight_trims.push((
            air_trim,
            [
                gyro_mean(aerofit_flightlog::columns::GYRO_X),
                gyro_mean(aerofit_flightlog::columns::GYRO_Y),
                gyro_mean(aerofit_flightlog::columns::GYRO_Z),
            ],
        ));
        let flight_trim: Vec<f64> = air_trim
            .iter()
            .chain(&z_trim)
            .chain(&u_trim)
            .copied()
            .collect();
        if trim_sum.is_empty() {
            trim_sum = vec![0.0; flight_trim.len()];
        }
        for (acc, v) in trim_sum.iter_mut().zip(&flight_trim) {
            *acc += v / preps.len() as f64;
        }
        histories.push(
            (0..m)
                .map(|j| {
                    (0..s.u[j].len())
                        .map(|k| interval_value(&s.u[j], k, prep.treatments[j].hold) - u_trim[j])
                        .collect()
                })
                .collect(),
        );
        sample_histories.push(
            (0..m)
                .map(|j| s.u[j].iter().map(|v| v - u_trim[j]).collect())
                .collect(),
        );
        let dt = median_dt(&s.time_s);
        for w in &prep.windows {
            check_uniform(&s.time_s, *w, dt, &file_name(&flights[f]))?;
            let len = w.end - w.start;
            let n_acc = prep.accel.len();
            let acc_trim: Vec<f64> = prep.accel.iter().map(|a| mean_over(a, tw)).collect();
            let z = DMatrix::from_fn(len, n + n_acc, |k, j| {
                if j < n {
                    s.z[j][w.start + k] - z_trim[j]
                } else {
                    prep.accel[j - n][w.start + k] - acc_trim[j - n]
                }
            });
            // Each maneuver's inputs are its span of the flight's histories.
            let (intervals, samples) = (&histories[f], &sample_histories[f]);
            let u = DMatrix::from_fn(len, m, |k, j| intervals[j][w.start + k]);
            for (rms, column) in input_rms.iter_mut().zip(u.column_iter()) {
                *rms = rms.max((column.norm_squared() / len as f64).sqrt());
            }
            let mut range = [f64::INFINITY, f64::NEG_INFINITY];
            for v in &s.airspeed_mps[w.start..w.end] {
                range = [range[0].min(*v), range[1].max(*v)];
            }
            v_range = [v_range[0].min(range[0]), v_range[1].max(range[1])];
            maneuver_airspeed.push(range);
            windows.push((f, s.time_s[w.start], s.time_s[w.end - 1]));
            maneuver_spans.push((f, *w));
            let u_direct = DMatrix::from_fn(len, m, |k, j| samples[j][w.start + k]);
            maneuvers.push(Maneuver {
                dt_s: dt,
                u,
                z,
                u_direct,
            });
        }
    }
    if maneuvers.is_empty() {
        return Err(IdentifyError::NoManeuvers {
            axis: axis_key,
            files: flights.iter().map(file_name).collect(),
        });
    }
    // The largest noise any flight's reading of each input has.
    let input_noise: Vec<f64> = (0..m)
        .map(|j| preps.iter().map(|p| p.input_noise[j]).fold(0.0, f64::max))
        .collect();
    for (j, name) in inputs.iter().enumerate() {
        let (rms, noise) = (input_rms[j], input_noise[j]);
        if rms <= cfg.min_input_snr * noise || rms == 0.0 {
            let surface = !aerofit_model::PROPULSION_INPUTS.contains(name);
            let (scale, unit, advice) = if surface {
                (
                    180.0 / std::f64::consts::PI,
                    "deg",
                    "a doublet or 3-2-1-1 well above the noise is needed",
                )
            } else {
                (
                    1.0,
                    match *name {
                        "rpm" => "rpm",
                        "thrust_n" => "N",
                        "engine_n1_pct" => "% N1",
                        _ => "(throttle fraction)",
                    },
                    "a throttle step well above the noise is needed",
                )
            };
            return Err(IdentifyError::NoExcitation {
                axis: axis_key,
                input: (*name).to_owned(),
                rms: rms * scale,
                noise: noise * scale,
                snr: cfg.min_input_snr,
                unit,
                advice,
            });
        }
    }
    // Two inputs moved together cannot be told apart: refuse before the fit finds a singular
    // information matrix (rank-deficient B columns), naming the pair.
    for i in 0..inputs.len() {
        for j in (i + 1)..inputs.len() {
            let (mut sij, mut sii, mut sjj) = (0.0, 0.0, 0.0);
            for man in &maneuvers {
                let (ui, uj) = (man.u.column(i), man.u.column(j));
                let (mi, mj) = (ui.mean(), uj.mean());
                for (a, b) in ui.iter().zip(uj.iter()) {
                    sij += (a - mi) * (b - mj);
                    sii += (a - mi) * (a - mi);
                    sjj += (b - mj) * (b - mj);
                }
            }
            let correlation = sij / (sii * sjj).sqrt().max(f64::MIN_POSITIVE);
            if correlation.abs() > cfg.max_input_correlation {
                return Err(IdentifyError::CollinearInputs {
                    axis: axis_key,
                    first: inputs[i].to_owned(),
                    second: inputs[j].to_owned(),
                    correlation,
                });
            }
        }
    }
    // Trim names: air data, the axis states, its inputs.
    let mut trim_names: Vec<String> = ["airspeed_mps", "alpha_rad", "beta_rad"]
        .iter()
        .map(|s| (*s).to_owned())
        .collect();
    trim_names.extend(axis.states().iter().map(|s| (*s).to_owned()));
    trim_names.extend(inputs.iter().map(|s| (*s).to_owned()));
    let mut trim: Vec<(String, f64)> = trim_names.into_iter().zip(trim_sum).collect();
    let trim_of = |trim: &[(String, f64)], name: &str| {
        trim.iter()
            .find(|(n, _)| n == name)
            .map_or(0.0, |(_, v)| *v)
    };
    let (theta0, phi0) = match axis {
        Axis::Longitudinal => (trim_of(&trim, "theta_rad"), 0.0),
        Axis::Lateral => (
            flights_theta_hint(flights).unwrap_or(0.0),
            trim_of(&trim, "phi_rad"),
        ),
    };
    // The lateral model's fixed gravity and kinematic entries hold this pitch: the trim keeps
    // it, so that validation and estimation take the same (a model file of both axes keeps
    // the longitudinal axis's, from its trim window).
    if axis == Axis::Lateral {
        trim.push(("theta_rad".to_owned(), theta0));
    }
    let trim_of = |name: &str| trim_of(&trim, name);
    let (mut structure, mut a_fixed, mut b_fixed) = axis_structure(axis, &inputs, theta0, phi0);
    // Body air velocity at trim from the air data (the lateral trim has no u, w).
    let uvw0 = air_data(&[
        trim_of("airspeed_mps"),
        trim_of("alpha_rad"),
        trim_of("beta_rad"),
    ])
    .uvw();
    let (u0, w0) = (uvw0.x, uvw0.z);
    structure.extra_outputs = extra_outputs(axis, &extra_columns, uvw0.into(), theta0, phi0);
    let mut vaneless_note = None;
    if vaneless {
        use aerofit_flightlog::columns as col;
        structure.unmeasured = unmeasured;
        let held = held_bias_row(axis);
        structure.free_bias.retain(|&i| i != held);
        // The equation-error start needs the unmeasured states. u and w come from the
        // airspeed and the flight-path alpha (prepare); where the flight has no beta vane,
        // v is the lateral specific force's v_dot integrated over the maneuver.
        if axis == Axis::Lateral {
            let c_offset = structure.extra_outputs[0].c_offset.clone();
            for (man, &(f, _)) in maneuvers.iter_mut().zip(&maneuver_spans) {
                if !preps[f].signals.unmeasured.is_empty() {
                    let v = reconstructed_state(man, n, &c_offset);
                    man.z.column_mut(0).copy_from_slice(&v);
                }
            }
        }
        let vane = match axis {
            Axis::Lateral => col::BETA,
            Axis::Longitudinal => col::ALPHA,
        };
        let without: Vec<String> = flights
            .iter()
            .filter(|log| !log.has(vane))
            .map(file_name)
            .collect();
        let measured: Vec<&str> = structure
            .states
            .iter()
            .enumerate()
            .filter(|(i, _)| structure.is_measured(*i))
            .map(|(_, s)| s.as_str())
            .chain(structure.extra_outputs.iter().map(|e| e.name.as_str()))
            .collect();
        vaneless_note = Some(match axis {
            Axis::Lateral => format!(
                "no sideslip vane ({} has no {vane}): v is not measured; the lateral axis is fitted to {}, and the sideslip trim is 0",
                without.join(", "),
                measured.join(", "),
            ),
            Axis::Longitudinal => format!(
                "no alpha vane ({} has no {vane}): u and w are not measured; the longitudinal axis is fitted to {}, and the trim alpha is the still-air one from {}",
                without.join(", "),
                measured.join(", "),
                if flights
                    .iter()
                    .all(|log| { crate::gps_air_data::NEEDED.iter().all(|c| log.has(c)) })
                {
                    "the GPS velocity in body axes"
                } else {
                    "theta - gamma, or theta where a flight has no GPS velocity (level flight assumed)"
                },
            ),
        });
    }
    // The user's fixed and freed entries override the default structure.
    for ev in &cfg.fixed {
        if let Some((i, j)) = ev.entry.indices(&structure.states, &structure.inputs) {
            if ev.entry.matrix == 'A' {
                structure.free_a.retain(|&e| e != (i, j));
                a_fixed[(i, j)] = ev.value;
            } else {
                structure.free_b.retain(|&e| e != (i, j));
                b_fixed[(i, j)] = ev.value;
            }
        }
    }
    for entry in &cfg.freed {
        if let Some((i, j)) = entry.indices(&structure.states, &structure.inputs) {
            let list = if entry.matrix == 'A' {
                &mut structure.free_a
            } else {
                &mut structure.free_b
            };
            if !list.contains(&(i, j)) {
                list.push((i, j));
            }
        }
    }
    // The kinematic forcing as pseudo-inputs with fixed unit gains, one per state row; the
    // accelerometer outputs, which the model predicts through the force rows, have the
    // forcing's share added to their measurement (specific force excludes gravity and the
    // kinematic terms, a = x_dot_row - f_row + the linear offsets).
    let mut fit_structure = structure.clone();
    if cfg.kinematics == Kinematics::Nonlinear {
        let forcings: Vec<Vec<[f64; 4]>> = preps
            .iter()
            .zip(&flight_trims)
            .enumerate()
            .map(|(f, (prep, (air, pqr0)))| {
                let trim = KinematicTrim {
                    theta0_rad: theta0,
                    phi0_rad: phi0,
                    uvw0_mps: air_data(air).uvw().into(),
                    pqr0_radps: *pqr0,
                };
                forcing(axis, &flights[f], &prep.signals, &trim)
            })
            .collect();
        for (man, &(f, w)) in maneuvers.iter_mut().zip(&maneuver_spans) {
            apply_forcing(man, &structure.extra_outputs, n, &forcings[f], w.start);
        }
        fit_structure.inputs.extend(forcing_names(axis));
        b_fixed = with_forcing_gains(&b_fixed);
    }
    let template = Parameters {
        a: a_fixed,
        b: b_fixed,
        bias: vec![DVector::zeros(n); maneuvers.len()],
        x0: vec![DVector::zeros(n); maneuvers.len()],
    };
    let delay_data = DelayData {
        structure: &fit_structure,
        histories: &histories,
        sample_histories: &sample_histories,
        starts: &maneuver_spans
            .iter()
            .map(|&(f, w)| (f, w.start))
            .collect::<Vec<_>>(),
        n_inputs: m,
    };
    let mut delays_s = vec![0.0; m];
    let mut given = vec![false; m];
    for (name, value) in &cfg.given_delays_s {
        if let Some(j) = inputs.iter().position(|i| i == name) {
            delays_s[j] = *value;
            given[j] = true;
        }
    }
    if delays_s.iter().any(|d| *d != 0.0) {
        delay_data.apply(&mut maneuvers, &delays_s);
    }
    let ee = equation_error(&fit_structure, &template, &maneuvers);
    let oe_err = |source| IdentifyError::Oe {
        axis: axis_key,
        source,
    };
    let fit =
        fit_deferred(&fit_structure, &ee, &maneuvers, &cfg.oe, observer, None).map_err(oe_err)?;
    let (oe, delays) = fit_input_delays(
        &delay_data,
        &mut maneuvers,
        fit,
        delays_s,
        &given,
        &inputs,
        cfg,
    )
    .map_err(oe_err)?;
    let p = &oe.params;
    let mut a_std = DMatrix::zeros(n, n);
    let mut b_std = DMatrix::zeros(n, m);
    for (k, &(i, j)) in structure.free_a.iter().enumerate() {
        a_std[(i, j)] = oe.theta_std[k];
    }
    for (k, &(i, j)) in structure.free_b.iter().enumerate() {
        b_std[(i, j)] = oe.theta_std[structure.free_a.len() + k];
    }
    let n_man = maneuvers.len();
    let mut bias = DVector::zeros(n);
    let mut bias_var = DVector::zeros(n);
    for k in 0..n_man {
        let off = structure.maneuver_offset(k);
        for (c, &row) in structure.free_bias.iter().enumerate() {
            bias[row] += p.bias[k][row] / n_man as f64;
            bias_var[row] += oe.theta_std[off + c].powi(2) / (n_man * n_man) as f64;
        }
    }
    // Fit metrics over all maneuvers, every output.
    let n_out = structure.n_out();
    let mut z_all: Vec<Vec<f64>> = vec![Vec::new(); n_out];
    let mut y_all: Vec<Vec<f64>> = vec![Vec::new(); n_out];
    // Each maneuver's residual power per sample, each output over its noise variance.
    let mut residual_power = Vec::with_capacity(maneuvers.len());
    for (k, man) in maneuvers.iter().enumerate() {
        let y = crate::simulate_outputs(&fit_structure, p, k, man);
        let mut power = 0.0;
        for j in 0..n_out {
            z_all[j].extend(man.z.column(j).iter());
            y_all[j].extend(y.column(j).iter());
            if structure.is_measured(j) {
                power += (man.z.column(j) - y.column(j)).norm_squared() / oe.r_hat[j];
            }
        }
        residual_power.push((power, man.z.nrows()));
    }
    let mean_power = residual_power.iter().map(|(p, _)| p).sum::<f64>()
        / residual_power.iter().map(|(_, n)| *n as f64).sum::<f64>();
    let maneuver_fits = residual_power
        .iter()
        .zip(&windows)
        .zip(&maneuver_airspeed)
        .map(
            |((&(power, rows), &(flight, t0, t1)), &airspeed_mps)| ManeuverFit {
                flight,
                window_s: (t0, t1),
                residual_ratio: power / rows as f64 / mean_power,
                airspeed_mps,
            },
        )
        .collect();
    let output_names: Vec<&str> = structure
        .states
        .iter()
        .map(String::as_str)
        .chain(structure.extra_outputs.iter().map(|e| e.name.as_str()))
        .collect();
    let metrics: Vec<OutputMetrics> = (0..n_out)
        .filter(|&j| structure.is_measured(j))
        .map(|j| output_metrics(output_names[j], &z_all[j], &y_all[j]))
        .collect();
    // The gyros measure the rates far more precisely than any maneuver moves them: a model
    // that predicts a rate worse than its mean cannot be used (an air-data output dominated
    // by its noise can have R^2 near 0 under a good model).
    if let Some(worst) = metrics
        .iter()
        .filter(|m| m.name.ends_with("_radps") && m.r2 < 0.0)
        .min_by(|a, b| a.r2.total_cmp(&b.r2))
    {
        return Err(IdentifyError::Unusable {
            axis: axis.key(),
            output: worst.name.clone(),
            r2: worst.r2,
        });
    }
    let (correlation, mut warnings) = correlations(&oe, structure.n_shared());
    warnings.extend(vaneless_note);
    warnings.extend(air_data_notes.iter().cloned());
    if let crate::StopReason::Stalled { step_over_std } = oe.stop_reason {
        warnings.push(format!(
            "converged because the cost stopped improving ({} steps in a row under {} in log-likelihood), though a Gauss-Newton step would still move a parameter by {step_over_std:.2} standard errors: the cost is flat along the correlated directions named here",
            cfg.oe.stall_iterations, cfg.oe.stall_cost
        ));
    }
    warnings.extend(crate::plausibility::plausibility_warnings(
        axis,
        &structure.states,
        &structure.inputs,
        &p.a,
        &a_std,
        &p.b.columns(0, m).into_owned(),
        &b_std,
        u0,
        w0,
    ));
    let model_error = crate::model_error::row_errors(&fit_structure, p, &maneuvers);
    // The maneuvers' measured states are their deviations from the trim.
    let excursions = (0..n)
        .filter(|&j| structure.is_measured(j))
        .map(|j| {
            let largest = maneuvers
                .iter()
                .map(|man| man.z.column(j).amax())
                .fold(0.0, f64::max);
            (structure.states[j].clone(), largest)
        })
        .collect();
    // Likewise each input's, from its logged samples: beyond it the model's input
    // derivatives are extrapolated (a throttle cut far below the rpm the maneuvers held).
    let input_excursions = structure
        .inputs
        .iter()
        .enumerate()
        .map(|(k, name)| {
            let largest = maneuvers
                .iter()
                .map(|man| man.u_direct.column(k).amax())
                .fold(0.0, f64::max);
            (name.clone(), largest)
        })
        .collect();
    Ok(AxisFit {
        axis,
        trim,
        a: p.a.clone(),
        b: p.b.columns(0, m).into_owned(),
        bias,
        a_std,
        b_std,
        bias_std: bias_var.map(f64::sqrt),
        equation_error: ee,
        metrics,
        windows,
        trim_sources: preps.iter().map(|p| p.trim_source.clone()).collect(),
        kinematics: cfg.kinematics,
        kinematics_reason: None,
        input_treatments: preps.iter().map(|p| p.treatments.clone()).collect(),
        delays,
        airspeed_range_mps: v_range,
        excursions,
        input_excursions,
        maneuver_fits,
        warnings,
        model_error,
        correlation,
        structure,
        oe,
    })
}

/// Flights with their air data reconstructed, and a note for each flight that needed it.
pub(crate) type Reconstructed = (Vec<FlightLog>, Vec<String>);

/// `flights` with air data reconstructed from GPS and attitude where a flight has no
/// airspeed ([`crate::gps_air_data`]), and a note for each such flight; `None` (and no copy)
/// where every flight has its air data.
pub(crate) fn with_air_data(flights: &[FlightLog]) -> Result<Option<Reconstructed>, IdentifyError> {
    if flights
        .iter()
        .all(|log| log.has(aerofit_flightlog::columns::AIRSPEED))
    {
        return Ok(None);
    }
    let mut notes = Vec::new();
    let out = flights
        .iter()
        .map(|log| {
            if log.has(aerofit_flightlog::columns::AIRSPEED) {
                return Ok(log.clone());
            }
            let (with, found) = crate::gps_air_data::with_air_data_from_gps(log)?;
            notes.push(format!("{}: no air data: {found}", file_name(log)));
            Ok(with)
        })
        .collect::<Result<Vec<_>, IdentifyError>>()?;
    Ok(Some((out, notes)))
}

/// A state the flight does not measure, reconstructed from the specific force that carries
/// it, for the equation-error start: x_dot_0 = a - c_offset . x (the output's own
/// linearised kinematics, [`accel_offset`]), integrated over the maneuver from 0 with the
/// trapezoidal rule, less its least-squares line (an accelerometer bias integrates to a
/// ramp, and the perturbation's mean and slope are the initial state's and bias's to take).
fn reconstructed_state(man: &Maneuver, n: usize, c_offset: &DVector<f64>) -> Vec<f64> {
    let len = man.z.nrows();
    let rate = |k: usize| man.z[(k, n)] - (1..n).map(|j| c_offset[j] * man.z[(k, j)]).sum::<f64>();
    let mut x = vec![0.0; len];
    for k in 1..len {
        x[k] = x[k - 1] + 0.5 * man.dt_s * (rate(k - 1) + rate(k));
    }
    // Least-squares line through (k, x_k), removed.
    let kbar = (len as f64 - 1.0) / 2.0;
    let xbar = x.iter().sum::<f64>() / len as f64;
    let (mut sxy, mut sxx) = (0.0, 0.0);
    for (k, xk) in x.iter().enumerate() {
        let dk = k as f64 - kbar;
        sxy += dk * (xk - xbar);
        sxx += dk * dk;
    }
    let slope = if sxx > 0.0 { sxy / sxx } else { 0.0 };
    x.iter()
        .enumerate()
        .map(|(k, xk)| xk - xbar - slope * (k as f64 - kbar))
        .collect()
}

/// The inputs' delays by [`crate::delay`]: with `DelayChoice::Auto`, every input not given
/// is a candidate. One the data place to no better than half a sample (its standard error at
/// the fit without delays) is held at 0 from the start; the others are estimated, and one
/// whose estimate lies within two standard errors of 0 is held at 0 and the rest estimated
/// again. Where every delay ends held, the fit is the one without delays, as it came in.
/// The coloured-residual standard errors are formed only for the fit kept.
fn fit_input_delays(
    data: &DelayData<'_>,
    maneuvers: &mut [Maneuver],
    start: Deferred<'_>,
    mut delays_s: Vec<f64>,
    given: &[bool],
    inputs: &[&str],
    cfg: &IdentifyConfig,
) -> Result<(OeResult, Vec<DelayEstimate>), crate::OeError> {
    let m = inputs.len();
    let dt = maneuvers.first().map_or(0.0, |man| man.dt_s);
    let mut status: Vec<(DelayStatus, f64)> = (0..m)
        .map(|j| match (&cfg.input_delay, given[j]) {
            (_, true) => (DelayStatus::Given, 0.0),
            (DelayChoice::Off, false) => (DelayStatus::Off, 0.0),
            (DelayChoice::Auto, false) => (DelayStatus::Estimated, 0.0),
        })
        .collect();
    let mut which: Vec<usize> = (0..m)
        .filter(|&j| status[j].0 == DelayStatus::Estimated)
        .collect();
    let start_delays = delays_s.clone();
    let unplaced = |std_s: f64| std_s.is_nan() || std_s > 0.5 * dt;
    if !which.is_empty() {
        let std_s = delay_std_s(
            data,
            &start.evaluation,
            &start.result,
            maneuvers,
            &delays_s,
            &which,
            &cfg.oe,
        );
        for (&j, sd) in which.iter().zip(std_s) {
            status[j].1 = sd;
            if unplaced(sd) {
                status[j].0 = DelayStatus::NotIdentifiable;
            }
        }
        which.retain(|&j| status[j].0 == DelayStatus::Estimated);
    }
    if which.is_empty() {
        // Nothing to estimate: the fit that came in, at the delays it came in with.
        return Ok((
            start.with_standard_errors(),
            estimates(inputs, &delays_s, &status),
        ));
    }
    let mut fitted = start.result.clone();
    // The first delay fit starts from the evaluation the fit ended on.
    let mut converged = Some(&start.evaluation);
    let mut kept = None;
    while !which.is_empty() {
        let fit = fit_delays(
            data,
            maneuvers,
            fitted,
            converged.take(),
            delays_s.clone(),
            &which,
            &cfg.oe,
        )?;
        let mut held = Vec::new();
        for (e, &j) in which.iter().enumerate() {
            let (tau, sd) = (fit.delays_s[j], fit.std_s[e]);
            status[j].1 = sd;
            if unplaced(sd) {
                held.push((j, DelayStatus::NotIdentifiable));
            } else if tau < 2.0 * sd {
                held.push((j, DelayStatus::NotSignificant { estimate_s: tau }));
            }
        }
        delays_s.clone_from(&fit.delays_s);
        if held.is_empty() {
            kept = Some(fit);
            break;
        }
        fitted = fit.oe;
        // Hold those at 0 and estimate the others again, from this fit's parameters (the
        // joint steps move them with the delays).
        for (j, st) in held {
            delays_s[j] = 0.0;
            status[j].0 = st;
            which.retain(|&i| i != j);
        }
        data.apply(maneuvers, &delays_s);
    }
    let st = data.structure;
    let oe = match kept {
        // Standard errors of everything from the joint information.
        Some(fit) => fit.with_standard_errors(st.n_out(), st.n_shared(), Some(&start.evaluation)),
        None => {
            // Every delay held where it started: the fit that came in is the one at them,
            // with its standard errors from the evaluation there.
            delays_s.clone_from(&start_delays);
            data.apply(maneuvers, &delays_s);
            start.with_standard_errors()
        }
    };
    Ok((oe, estimates(inputs, &delays_s, &status)))
}

/// Each input's delay as the fit ended on it.
fn estimates(
    inputs: &[&str],
    delays_s: &[f64],
    status: &[(DelayStatus, f64)],
) -> Vec<DelayEstimate> {
    inputs
        .iter()
        .zip(delays_s)
        .zip(status)
        .map(|((input, &delay_s), (status, std_s))| DelayEstimate {
            input: (*input).to_owned(),
            delay_s,
            std_s: *std_s,
            status: status.clone(),
        })
        .collect()
}

/// Pitch trim for the lateral kinematics, from the flights' attitude when they have it.
pub(crate) fn flights_theta_hint(flights: &[FlightLog]) -> Option<f64> {
    let theta = flights.first()?.column(aerofit_flightlog::columns::THETA)?;
    let n = theta.len().min(250);
    Some(theta[..n].iter().sum::<f64>() / n as f64)
}

/// Correlation above this between two shared parameters is reported.
const CORRELATION_WARN: f64 = 0.9;

/// Correlation matrix of the shared (A, B) parameters, from M^-1, and a warning for each
/// pair above [`CORRELATION_WARN`].
fn correlations(oe: &OeResult, n_shared: usize) -> (DMatrix<f64>, Vec<String>) {
    let cov = crate::crb::covariance(&oe.information);
    let corr = DMatrix::from_fn(n_shared, n_shared, |i, j| {
        cov[(i, j)] / (cov[(i, i)] * cov[(j, j)]).sqrt().max(f64::MIN_POSITIVE)
    });
    let mut out = Vec::new();
    for i in 0..n_shared {
        for j in (i + 1)..n_shared {
            let r = corr[(i, j)];
            if r.abs() > CORRELATION_WARN {
                out.push(format!(
                    "{} and {} are correlated ({r:+.3})",
                    oe.theta_names[i], oe.theta_names[j]
                ));
            }
        }
    }
    (corr, out)
}

impl AxisFit {
    /// The fit as a model-file axis, with its standard errors.
    pub fn axis_model(&self) -> AxisModel {
        let inputs: Vec<&str> = self.structure.inputs.iter().map(String::as_str).collect();
        let mut m =
            AxisModel::from_matrices(&self.axis.states(), &inputs, &self.a, &self.b, &self.bias);
        let rows = |x: &DMatrix<f64>| {
            (0..x.nrows())
                .map(|i| x.row(i).iter().copied().collect())
                .collect()
        };
        m.a_std = Some(rows(&self.a_std));
        m.b_std = Some(rows(&self.b_std));
        m.bias_std = Some(self.bias_std.iter().copied().collect());
        if self.delays.iter().all(|d| d.status == DelayStatus::Off) {
            return m;
        }
        m.input_delay_s = Some(self.delays.iter().map(|d| d.delay_s).collect());
        m.input_delay_std_s = Some(
            self.delays
                .iter()
                .map(|d| {
                    if d.status == DelayStatus::Estimated {
                        d.std_s
                    } else {
                        0.0
                    }
                })
                .collect(),
        );
        m
    }

    /// A trim value of the fit by name.
    pub fn trim_value(&self, name: &str) -> Option<f64> {
        self.trim.iter().find(|(n, _)| n == name).map(|(_, v)| *v)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The smoothing's white-noise gain is the norm of its impulse response: smoothing a
    /// unit impulse gives the kernel itself (5 samples: 0.369, the 2.7-fold noise cut).
    #[test]
    fn the_smoothing_noise_gain_is_the_norm_of_its_kernel() {
        for width in [1usize, 3, 5, 9] {
            let mut impulse = vec![0.0; 64];
            impulse[32] = 1.0;
            let kernel = smooth_twice(&impulse, width);
            let norm = kernel.iter().map(|h| h * h).sum::<f64>().sqrt();
            let gain = smoothing_noise_gain(width);
            assert!(
                (norm - gain).abs() < 1e-12,
                "width {width}: {norm} vs {gain}"
            );
        }
        assert!((smoothing_noise_gain(5) - 0.3688).abs() < 1e-4);
    }
}
