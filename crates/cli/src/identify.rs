//! `aerofit identify`: flights in, an `aerofit-linear-model` out.

use crate::exit::{Failure, bad_input, other};
use crate::provenance::{created_utc, sha256_hex};
use aerofit_flightlog::FlightLog;
use aerofit_model::{Axis, LinearModel};
use aerofit_sysid::{
    AccelOutputs, AxisFit, Entry, EntryValue, IdentifyConfig, IdentifyError, IterationReport,
    Observer, assemble_model,
    delay::DelayChoice,
    identify_axes,
    inputs::{HoldChoice, SmoothingChoice},
    kinematics::Kinematics,
};
use anyhow::anyhow;
use serde_json::json;
use std::path::PathBuf;

/// `aerofit identify` flags (cli-v1, plus `--trim-window`).
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Flights near one trim (flight-log-v1, .csv or .parquet).
    #[arg(required = true)]
    flights: Vec<PathBuf>,
    /// Output model file (aerofit-linear-model JSON).
    #[arg(short = 'o', long = "output")]
    output: PathBuf,
    /// Axes to identify: lon, lat or lon,lat.
    #[arg(long, default_value = "lon,lat", value_delimiter = ',')]
    axes: Vec<String>,
    #[arg(long = "sensor-positions", help = crate::sensors::HELP)]
    sensor_positions: Option<PathBuf>,
    /// Maneuver window T0:T1 [s], repeatable; default: split by input activity.
    #[arg(long = "window")]
    windows: Vec<String>,
    /// Trim window T0:T1 [s]; default: the quiet segment before the first input.
    #[arg(long = "trim-window")]
    trim_window: Option<String>,
    #[command(flatten)]
    accel_outputs: AccelOutputsFlag,
    /// Hold an entry at a value instead of estimating it, e.g. `A[u_mps,q_radps]=0`
    /// (repeatable).
    #[arg(long = "fix")]
    fix: Vec<String>,
    /// Write an HTML report: parameters with standard errors, correlation heat map, cost
    /// history, measured against model on each flight.
    #[arg(long)]
    report: Option<PathBuf>,
    /// Estimate an entry the default structure (thesis App. C) holds fixed, e.g.
    /// `B[q_radps,rpm]` (repeatable).
    #[arg(long = "free")]
    free: Vec<String>,
    /// Gravity and kinematics: `nonlinear` adds the terms the linear model's fixed entries
    /// leave out (bank, pitch excursions, rate-velocity products) as a known forcing from
    /// the measured attitude, rates and air data, so that A and B hold the aerodynamics, and
    /// marks the model file so that validate and estimate complete it the same way; `linear`
    /// fits the thesis's linear model as it stands; `auto` fits both and keeps the one of
    /// higher likelihood (they have the same parameters), and says which and why.
    #[arg(long, value_enum, default_value_t = KinematicsChoiceArg::Auto)]
    kinematics: KinematicsChoiceArg,
    /// How the inputs are taken between samples: `auto` holds an input whose steps are
    /// mostly exact repeats (a logged command) and interval-averages one sampled
    /// continuously (a surface position); `zoh` or `linear` for all.
    #[arg(long = "input-hold", value_enum, default_value_t = HoldArg::Auto)]
    input_hold: HoldArg,
    /// Input smoothing: `auto` (none for held commands and noise-free readings, else a
    /// 5-sample zero-phase smoothing), `none`, or a cut-off in Hz.
    #[arg(long = "input-smoothing", default_value = "auto")]
    input_smoothing: String,
    /// Input time delays: `auto` (the default) estimates each input's pure delay where the
    /// data identify it (else holds it at 0 and says so), `none` holds every delay at 0, and
    /// `INPUT=SECONDS` holds one input's delay at a value (repeatable, beside either; alone,
    /// the others are estimated).
    #[arg(long = "input-delay", default_value = "auto")]
    input_delay: Vec<String>,
}

/// Parses `--input-delay`: `auto`, `none`, or `INPUT=SECONDS` entries.
fn parse_delays(items: &[String]) -> Result<(DelayChoice, Vec<(String, f64)>), Failure> {
    let mut choice = DelayChoice::Auto;
    let mut given = Vec::new();
    for item in items {
        match item.trim() {
            "auto" => choice = DelayChoice::Auto,
            "none" => choice = DelayChoice::Off,
            entry => {
                let parsed = entry.split_once('=').and_then(|(name, v)| {
                    let v: f64 = v.trim().parse().ok()?;
                    (v.is_finite() && (0.0..=aerofit_model::MAX_INPUT_DELAY_S).contains(&v))
                        .then(|| (name.trim().to_owned(), v))
                });
                let Some((name, v)) = parsed.filter(|(name, _)| {
                    [Axis::Longitudinal, Axis::Lateral]
                        .iter()
                        .any(|axis| axis.input_names().contains(&name.as_str()))
                }) else {
                    return Err(bad_input(anyhow!(
                        "--input-delay `{entry}`: expected auto, none or INPUT=SECONDS with an input column and a delay from 0 to {} s, e.g. elevator_rad=0.04",
                        aerofit_model::MAX_INPUT_DELAY_S
                    )));
                };
                given.push((name, v));
            }
        }
    }
    Ok((choice, given))
}

/// `--input-hold`.
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum HoldArg {
    /// Detected per input.
    Auto,
    /// Every input held between samples.
    Zoh,
    /// Every input interval-averaged.
    Linear,
}

/// Parses `--input-smoothing`: `auto`, `none` or a cut-off frequency in Hz.
fn parse_smoothing(text: &str) -> Result<SmoothingChoice, Failure> {
    match text.trim() {
        "auto" => Ok(SmoothingChoice::Auto),
        "none" => Ok(SmoothingChoice::None),
        hz => match hz.parse::<f64>() {
            Ok(v) if v.is_finite() && v > 0.0 => Ok(SmoothingChoice::CutoffHz(v)),
            _ => Err(bad_input(anyhow!(
                "--input-smoothing {text:?}: expected auto, none or a cut-off frequency in Hz"
            ))),
        },
    }
}

/// `--accel-outputs`, as `identify` and `validate` take it.
#[derive(clap::Args, Debug)]
pub struct AccelOutputsFlag {
    /// Fit the accelerometers as extra outputs (a_x, a_z longitudinal; a_y lateral), which
    /// share the force rows' parameters: `auto` where every flight logs them, `on` (also the
    /// bare flag), or `off`, the thesis's form (they still stand in for a missing vane).
    #[arg(
        long = "accel-outputs",
        value_enum,
        default_value_t = AccelOutputsArg::Auto,
        num_args = 0..=1,
        default_missing_value = "on"
    )]
    accel_outputs: AccelOutputsArg,
}

impl From<&AccelOutputsFlag> for AccelOutputs {
    fn from(flag: &AccelOutputsFlag) -> Self {
        flag.accel_outputs.into()
    }
}

/// `--accel-outputs` values.
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum AccelOutputsArg {
    /// Where every flight logs the axis's accelerometers.
    Auto,
    /// Always.
    On,
    /// Only where they stand in for a missing vane.
    Off,
}

impl From<AccelOutputsArg> for AccelOutputs {
    fn from(a: AccelOutputsArg) -> Self {
        match a {
            AccelOutputsArg::Auto => Self::Auto,
            AccelOutputsArg::On => Self::On,
            AccelOutputsArg::Off => Self::Off,
        }
    }
}

/// `--kinematics` of `identify`.
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum KinematicsChoiceArg {
    /// Both, keeping the fit of higher likelihood.
    Auto,
    /// The nonlinear gravity and kinematic terms as a known forcing.
    Nonlinear,
    /// The linear model's fixed entries only.
    Linear,
}

/// `--kinematics` of `validate`.
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum KinematicsArg {
    /// The nonlinear gravity and kinematic terms as a known forcing.
    Nonlinear,
    /// The linear model's fixed entries only.
    Linear,
}

impl From<KinematicsArg> for Kinematics {
    fn from(k: KinematicsArg) -> Self {
        match k {
            KinematicsArg::Nonlinear => Self::Nonlinear,
            KinematicsArg::Linear => Self::Linear,
        }
    }
}

/// Names every axis knows, for checking `--fix` / `--free` entries.
fn entry_exists(entry: &Entry) -> bool {
    [Axis::Longitudinal, Axis::Lateral].iter().any(|axis| {
        let states = axis.states();
        let inputs = axis.input_names();
        let columns: &[&str] = if entry.matrix == 'A' {
            &states
        } else {
            &inputs
        };
        states.contains(&entry.row.as_str()) && columns.contains(&entry.column.as_str())
    })
}

fn parse_entry(text: &str, flag: &str) -> Result<Entry, Failure> {
    Entry::parse(text).filter(entry_exists).ok_or_else(|| {
        bad_input(anyhow!(
            "{flag} `{text}`: expected A[state,state] or B[state,input] with the model-file names of one axis, e.g. A[u_mps,q_radps] or B[p_radps,aileron_rad]"
        ))
    })
}

fn parse_fixed(text: &str) -> Result<EntryValue, Failure> {
    let (entry, value) = text.split_once('=').ok_or_else(|| {
        bad_input(anyhow!(
            "--fix `{text}`: expected ENTRY=VALUE, e.g. A[u_mps,q_radps]=0"
        ))
    })?;
    let value: f64 = value
        .trim()
        .parse()
        .ok()
        .filter(|v: &f64| v.is_finite())
        .ok_or_else(|| bad_input(anyhow!("--fix `{text}`: the value must be a finite number")))?;
    Ok(EntryValue {
        entry: parse_entry(entry, "--fix")?,
        value,
    })
}

/// Parses `T0:T1` seconds.
pub fn parse_window(text: &str, flag: &str) -> Result<(f64, f64), Failure> {
    let parsed = text
        .split_once(':')
        .and_then(|(a, b)| Some((a.trim().parse::<f64>().ok()?, b.trim().parse::<f64>().ok()?)));
    match parsed {
        Some((t0, t1)) if t0.is_finite() && t1.is_finite() && t1 > t0 => Ok((t0, t1)),
        _ => Err(bad_input(anyhow!(
            "{flag} `{text}`: expected T0:T1 in seconds with T1 > T0"
        ))),
    }
}

/// Prints one progress line per iteration on stderr.
struct Progress {
    /// The axis, and the kinematics where `--kinematics auto` fits both.
    label: String,
}

impl Observer for Progress {
    fn iteration(&mut self, r: &IterationReport) {
        eprintln!(
            "{:>12} iteration {:>2}: cost {:.6e}, rel. change {:.2e}, max |step|/std {:.3e}, |gradient| std {:.2e}, R change {:.2e}, mu {:.0e}",
            self.label,
            r.iteration,
            r.cost,
            r.relative_cost_change,
            r.max_step_over_std,
            r.gradient_scaled,
            r.r_change,
            r.lm_mu
        );
    }
}

/// Reads flights, naming the file in every error; each must span at least
/// [`MIN_FLIGHT_S`] (one maneuver).
pub fn read_flights(paths: &[PathBuf]) -> Result<Vec<FlightLog>, Failure> {
    paths
        .iter()
        .map(|p| {
            let log = aerofit_flightlog::read(p).map_err(bad_input)?;
            log.require_min_duration(MIN_FLIGHT_S, "this command")
                .map_err(bad_input)?;
            Ok(log)
        })
        .collect()
}

/// The shortest flight that identification or validation takes [s]: one maneuver of a
/// few seconds with its response (a record need not begin with a quiet trim segment).
pub const MIN_FLIGHT_S: f64 = 5.0;

/// Gives a flight without `phi_rad` / `theta_rad` the attitude of the INS/GPS filter
/// (cli-v1: identify needs attitude "either the phi_rad/theta_rad columns or GPS, from which
/// the INS/GPS filter makes them"). Rows before the INS aligns stay empty, so maneuvers
/// there are refused by the column checks rather than fitted to a guess.
pub fn with_ins_attitude(mut log: FlightLog) -> Result<FlightLog, Failure> {
    use aerofit_flightlog::columns as col;
    if log.has(col::PHI) && log.has(col::THETA) {
        return Ok(log);
    }
    let track =
        aerofit_airdata::run_ins(&log, &aerofit_airdata::InsConfig::default()).map_err(|e| {
            bad_input(anyhow!(
                "no attitude columns, and the INS/GPS filter cannot make them: {e}"
            ))
        })?;
    let mut phi = vec![f64::NAN; log.len()];
    let mut theta = vec![f64::NAN; log.len()];
    for (&row, est) in track.row.iter().zip(&track.estimates) {
        phi[row] = est.euler.phi_rad;
        theta[row] = est.euler.theta_rad;
    }
    // The first rows (before alignment) take the first aligned attitude, so that the
    // column is dense as flight-log-v1 requires of attitude; identification's trim
    // window starts later than the alignment in any usable flight.
    let first = track.row.first().copied().unwrap_or(0);
    for k in 0..first {
        phi[k] = phi[first];
        theta[k] = theta[first];
    }
    for (name, values) in [(col::PHI, phi), (col::THETA, theta)] {
        if !log.has(name) {
            log.push_column(name, values).map_err(bad_input)?;
        }
    }
    Ok(log)
}

fn classify(e: IdentifyError) -> Failure {
    match e {
        IdentifyError::FlightLog(_) | IdentifyError::NonUniformTime { .. } => bad_input(e),
        _ => other(e),
    }
}

/// The parameter table: name, estimate, standard error, percent.
fn summary_table(fit: &AxisFit) -> String {
    let mut out = format!(
        "{} ({} maneuvers, {} iterations)\n",
        fit.axis.key(),
        fit.windows.len(),
        fit.oe.iterations
    );
    for (f, source) in fit.trim_sources.iter().enumerate() {
        out.push_str(&format!("  trim of flight {f}: {source}\n"));
    }
    if !fit.excursions.is_empty() {
        let listed: Vec<String> = fit
            .excursions
            .iter()
            .chain(fit.input_excursions.iter())
            .map(|(name, x)| format!("{name} {x:.3}"))
            .collect();
        out.push_str(&format!(
            "  largest excursion from the trim over the maneuvers (beyond it the estimator takes the model as extrapolated): {}\n",
            listed.join(", ")
        ));
    }
    if fit.maneuver_fits.len() > 1 {
        let mut ranked: Vec<&aerofit_sysid::ManeuverFit> = fit.maneuver_fits.iter().collect();
        ranked.sort_by(|a, b| b.residual_ratio.total_cmp(&a.residual_ratio));
        let listed: Vec<String> = ranked
            .iter()
            .take(3)
            .map(|m| {
                format!(
                    "flight {} {:.1}-{:.1} s {:.1}x (airspeed {:.1}-{:.1} m/s)",
                    m.flight,
                    m.window_s.0,
                    m.window_s.1,
                    m.residual_ratio,
                    m.airspeed_mps[0],
                    m.airspeed_mps[1]
                )
            })
            .collect();
        out.push_str(&format!(
            "  maneuvers the model follows least (residual power per sample over the axis's mean; --window leaves one out): {}\n",
            listed.join(", ")
        ));
    }
    for (f, treatments) in fit.input_treatments.iter().enumerate() {
        for tr in treatments {
            out.push_str(&format!("  input of flight {f}: {tr}\n"));
        }
    }
    for delay in &fit.delays {
        out.push_str(&format!("  {delay}\n"));
    }
    out.push_str(&format!(
        "  {:<28} {:>14} {:>12} {:>8}\n",
        "parameter", "estimate", "std error", "std %"
    ));
    for (k, name) in fit
        .oe
        .theta_names
        .iter()
        .enumerate()
        .take(fit.structure.n_shared())
    {
        let (v, s) = (fit.oe.theta[k], fit.oe.theta_std[k]);
        out.push_str(&format!(
            "  {name:<28} {v:>14.5e} {s:>12.3e} {:>7.1}%\n",
            100.0 * s / v.abs().max(f64::MIN_POSITIVE)
        ));
    }
    for m in &fit.metrics {
        out.push_str(&format!(
            "  fit {:<12} RMS {:.3e}  Theil U {:.3}  R^2 {:.3}\n",
            m.name, m.rms, m.theil_u, m.r2
        ));
    }
    for e in &fit.model_error {
        let unit = if e.row.ends_with("_radps") {
            "rad/s^2"
        } else {
            "m/s^2"
        };
        out.push_str(&format!(
            "  model error {:<8} {:.3} {unit} over {:.1} s, {:.0} s mean (from {}; the readings' noise alone {:.3})\n",
            e.row,
            e.std,
            e.tau_s,
            aerofit_sysid::model_error::WINDOW_S,
            e.source,
            e.resolution
        ));
    }
    for w in &fit.warnings {
        out.push_str(&format!("  warning: {w}\n"));
    }
    out
}

/// Identifies the requested axes and assembles the model file.
pub fn build_model(
    flights: &[FlightLog],
    paths: &[PathBuf],
    axes: &[Axis],
    cfg: &IdentifyConfig,
    verbose: bool,
) -> Result<(LinearModel, Vec<AxisFit>), Failure> {
    // Every axis's columns checked before anything is fitted: bad input is reported as such
    // (exit 2) even when an earlier axis would fail for another reason.
    for log in flights {
        let needed: Vec<&str> = axes
            .iter()
            .flat_map(|&axis| aerofit_sysid::prepare::required_columns(axis, log))
            .collect();
        log.require(&needed).map_err(bad_input)?;
    }
    let both_kinematics = cfg.kinematics_auto && cfg.kinematics == Kinematics::Linear;
    let fits = identify_axes(flights, axes, cfg, &mut |axis, kinematics| -> Box<dyn Observer> {
        if verbose {
            Box::new(Progress {
                label: if both_kinematics {
                    format!("{} ({kinematics})", axis.key())
                } else {
                    axis.key().to_owned()
                },
            })
        } else {
            Box::new(aerofit_sysid::Silent)
        }
    })
    .map_err(|e| {
        // A linear-kinematics fit that creeps is most often one whose maneuvers bank or
        // pitch far from the trim: name the setting that models that.
        let creeps = matches!(
            e,
            IdentifyError::Oe {
                source: aerofit_sysid::OeError::NotConverged { .. },
                ..
            }
        );
        if creeps && cfg.kinematics == Kinematics::Linear && !cfg.kinematics_auto {
            eprintln!(
                "hint: if the maneuvers bank or pitch far from the trim, --kinematics nonlinear fits the gravity and kinematic terms the linear model lacks"
            );
        }
        classify(e)
    })?;
    if verbose && let Some(reason) = fits.iter().find_map(|f| f.kinematics_reason.as_ref()) {
        eprintln!("note: {reason}");
    }
    let aircraft = flights
        .first()
        .and_then(|f| f.meta())
        .and_then(|m| m.aircraft.clone())
        .unwrap_or_else(|| "unknown".to_owned());
    let mut model = assemble_model(&fits, &aircraft);
    model.provenance.tool = format!("aerofit {}", env!("CARGO_PKG_VERSION"));
    model.provenance.flights = paths.iter().map(|p| p.display().to_string()).collect();
    model.provenance.created_utc = created_utc();
    let hashes = paths
        .iter()
        .map(|p| sha256_hex(p).map(|h| json!({"file": p.display().to_string(), "sha256": h})))
        .collect::<Result<Vec<_>, _>>()
        .map_err(|e| other(anyhow!("hashing the flights: {e}")))?;
    model
        .provenance
        .extra
        .insert("inputs".to_owned(), json!(hashes));
    model.provenance.extra.insert(
        "settings".to_owned(),
        json!({
            "axes": axes.iter().map(|a| a.key()).collect::<Vec<_>>(),
            "trim_window_s": cfg.trim_window_s,
            "windows_s": cfg.windows_s,
            "input_hold": format!("{:?}", cfg.input_hold).to_lowercase(),
            "input_smoothing": match cfg.input_smoothing {
                SmoothingChoice::Auto => json!("auto"),
                SmoothingChoice::None => json!("none"),
                SmoothingChoice::CutoffHz(hz) => json!({"cutoff_hz": hz}),
                SmoothingChoice::Samples(w) => json!({"samples": w}),
            },
            "accel_outputs": format!("{:?}", cfg.accel_outputs).to_lowercase(),
            "kinematics": if cfg.kinematics_auto && cfg.kinematics == Kinematics::Linear {
                "auto".to_owned()
            } else {
                cfg.kinematics.to_string()
            },
            "input_delay": match cfg.input_delay {
                DelayChoice::Auto => "auto",
                DelayChoice::Off => "none",
            },
            "given_delays_s": cfg.given_delays_s.iter().map(|(n, v)| json!({"input": n, "delay_s": v})).collect::<Vec<_>>(),
            "fixed": cfg.fixed.iter().map(|f| json!({"entry": f.entry.to_string(), "value": f.value})).collect::<Vec<_>>(),
            "freed": cfg.freed.iter().map(ToString::to_string).collect::<Vec<_>>(),
            "max_iterations": cfg.oe.max_iterations,
        }),
    );
    Ok((model, fits))
}

/// The identification report of `model` fitted to `flights`: the overlays are the model
/// simulated on each flight with each maneuver's initial state and bias re-estimated, as the
/// fit treated them.
pub fn write_identification_report(
    model: &LinearModel,
    fits: &[AxisFit],
    flights: &[FlightLog],
    paths: &[PathBuf],
    path: &std::path::Path,
    cfg: &IdentifyConfig,
) -> Result<(), Failure> {
    let mut validations = Vec::new();
    for (log, p) in flights.iter().zip(paths) {
        let name = p.file_name().map_or_else(
            || p.display().to_string(),
            |n| n.to_string_lossy().into_owned(),
        );
        for (axis, v) in crate::validate::validate_flight(
            model,
            log,
            aerofit_sysid::InitialState::Reestimated,
            cfg,
        )? {
            validations.push((name.clone(), axis, v));
        }
    }
    crate::reports::write(
        crate::reports::identification(model, fits, &validations),
        path,
    )
}

/// Parses `--axes`.
pub fn parse_axes(axes: &[String]) -> Result<Vec<Axis>, Failure> {
    let mut out = Vec::new();
    for a in axes {
        let axis = match a.trim() {
            "lon" | "longitudinal" => Axis::Longitudinal,
            "lat" | "lateral" => Axis::Lateral,
            other => {
                return Err(bad_input(anyhow!(
                    "--axes `{other}`: expected lon, lat or lon,lat"
                )));
            }
        };
        if !out.contains(&axis) {
            out.push(axis);
        }
    }
    Ok(out)
}

/// Runs `aerofit identify`.
pub fn run(args: &Args) -> Result<(), Failure> {
    let axes = parse_axes(&args.axes)?;
    let (input_delay, given_delays_s) = parse_delays(&args.input_delay)?;
    let cfg = IdentifyConfig {
        windows_s: args
            .windows
            .iter()
            .map(|w| parse_window(w, "--window"))
            .collect::<Result<_, _>>()?,
        trim_window_s: args
            .trim_window
            .as_deref()
            .map(|w| parse_window(w, "--trim-window"))
            .transpose()?,
        accel_outputs: (&args.accel_outputs).into(),
        fixed: args
            .fix
            .iter()
            .map(|f| parse_fixed(f))
            .collect::<Result<_, _>>()?,
        freed: args
            .free
            .iter()
            .map(|f| parse_entry(f, "--free"))
            .collect::<Result<_, _>>()?,
        kinematics: match args.kinematics {
            KinematicsChoiceArg::Nonlinear => Kinematics::Nonlinear,
            KinematicsChoiceArg::Auto | KinematicsChoiceArg::Linear => Kinematics::Linear,
        },
        kinematics_auto: args.kinematics == KinematicsChoiceArg::Auto,
        input_hold: match args.input_hold {
            HoldArg::Auto => HoldChoice::Auto,
            HoldArg::Zoh => HoldChoice::Zoh,
            HoldArg::Linear => HoldChoice::Linear,
        },
        input_smoothing: parse_smoothing(&args.input_smoothing)?,
        input_delay,
        given_delays_s,
        ..IdentifyConfig::default()
    };
    eprintln!(
        "kinematics: {}",
        match args.kinematics {
            KinematicsChoiceArg::Nonlinear =>
                "nonlinear (gravity and Euler kinematics beyond the linear terms, from the measured attitude and rates, as a known forcing)",
            KinematicsChoiceArg::Linear =>
                "linear (the linear model's fixed gravity and kinematic entries only)",
            KinematicsChoiceArg::Auto =>
                "auto (linear and nonlinear, every axis; the fit of higher likelihood is kept)",
        }
    );
    let given = args
        .sensor_positions
        .as_deref()
        .map(crate::sensors::read_file)
        .transpose()?;
    let (flights, sensor_record) =
        crate::sensors::to_cg(read_flights(&args.flights)?, given.as_ref())?;
    let flights = flights
        .into_iter()
        .map(with_ins_attitude)
        .collect::<Result<Vec<_>, _>>()?;
    let (mut model, fits) = build_model(&flights, &args.flights, &axes, &cfg, true)?;
    model
        .provenance
        .extra
        .insert("sensor_positions".to_owned(), sensor_record);
    let text = model
        .to_json_string()
        .map_err(|e| other(anyhow!("the identified model is not valid: {e}")))?;
    aerofit_flightlog::write_file_atomic(&args.output, |f| {
        std::io::Write::write_all(f, text.as_bytes())
    })
    .map_err(other)?;
    for fit in &fits {
        eprint!("{}", summary_table(fit));
    }
    eprintln!("wrote {}", args.output.display());
    if let Some(path) = &args.report {
        write_identification_report(&model, &fits, &flights, &args.flights, path, &cfg)?;
        eprintln!("wrote {}", path.display());
    }
    Ok(())
}
