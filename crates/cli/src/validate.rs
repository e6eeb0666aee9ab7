//! `aerofit validate`: does the model predict flights it was not fitted to?

use crate::exit::{Failure, bad_input, other};
use crate::identify::{
    AccelOutputsFlag, KinematicsArg, parse_window, read_flights, with_ins_attitude,
};
use crate::reports;
use aerofit_flightlog::{FlightLog, columns as col};
use aerofit_model::{Axis, LinearModel};
use aerofit_sysid::{
    IdentifyConfig, IdentifyError, InitialState, OutputMetrics, Validation, validate_axis_traces,
};
use anyhow::anyhow;
use serde_json::{Map, Value, json};
use std::path::{Path, PathBuf};

/// `aerofit validate` flags (cli-v1, plus `--reestimate-initial`).
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Model file (aerofit-linear-model).
    #[arg(long)]
    model: PathBuf,
    /// Flights to predict (flight-log-v1).
    #[arg(required = true)]
    flights: Vec<PathBuf>,
    /// Print the metrics on stdout as JSON (cli-v1 shape).
    #[arg(long)]
    json: bool,
    /// Write an HTML report with the overlays and metrics.
    #[arg(long)]
    report: Option<PathBuf>,
    /// Re-estimate each maneuver's initial state and bias (A and B stay the model's) instead
    /// of starting from the first measured sample.
    #[arg(long = "reestimate-initial")]
    reestimate_initial: bool,
    /// Maneuver window T0:T1 [s], repeatable (applied to every flight), as `identify` takes
    /// it; default: split by input activity.
    #[arg(long = "window")]
    windows: Vec<String>,
    #[arg(long = "sensor-positions", help = crate::sensors::HELP)]
    sensor_positions: Option<PathBuf>,
    /// Gravity and Euler kinematics, as `identify` takes them; default: the model file's
    /// own (`kinematics`, absent meaning linear), the way it was identified.
    #[arg(long, value_enum)]
    kinematics: Option<KinematicsArg>,
    #[command(flatten)]
    accel_outputs: AccelOutputsFlag,
}

/// Reads a linear model, naming the file in errors.
pub fn read_model(path: &Path) -> Result<LinearModel, Failure> {
    let name = path.display().to_string();
    let text = std::fs::read_to_string(path)
        .map_err(|e| bad_input(anyhow!("{name}: cannot read the model file: {e}")))?;
    LinearModel::from_json_str(&text, &name).map_err(bad_input)
}

/// Median of the flight's airspeed column [m/s], if it has one.
pub fn median_airspeed_mps(log: &FlightLog) -> Option<f64> {
    let mut v: Vec<f64> = log
        .column(col::AIRSPEED)?
        .iter()
        .copied()
        .filter(|x| x.is_finite())
        .collect();
    v.sort_by(f64::total_cmp);
    v.get(v.len() / 2).copied()
}

/// The metrics of one output as cli-v1's `--json` gives them.
pub fn metrics_json(m: &OutputMetrics) -> Value {
    json!({
        "rms": m.rms,
        "max_abs": m.max_abs,
        "theil_u": m.theil_u,
        "theil_bias": m.theil_bias,
        "theil_variance": m.theil_variance,
        "theil_covariance": m.theil_covariance,
        "r2": m.r2,
        "residual_autocorrelation": {"lag_1": m.residual_autocorrelation[0], "lag_5": m.residual_autocorrelation[1], "lag_25": m.residual_autocorrelation[2]},
    })
}

fn classify(e: IdentifyError) -> Failure {
    match e {
        IdentifyError::FlightLog(_)
        | IdentifyError::NonUniformTime { .. }
        | IdentifyError::NoManeuvers { .. } => bad_input(e),
        _ => other(e),
    }
}

/// Validates every axis of `model` on `log`.
/// `cfg` gives the maneuver windows (empty: split by input activity) and the kinematics.
pub fn validate_flight(
    model: &LinearModel,
    log: &FlightLog,
    initial: InitialState,
    cfg: &IdentifyConfig,
) -> Result<Vec<(Axis, Validation)>, Failure> {
    let trim_of = |name: &str| model.trim_value(name);
    [Axis::Longitudinal, Axis::Lateral]
        .into_iter()
        .filter_map(|axis| model.axis(axis).map(|m| (axis, m)))
        .map(|(axis, m)| {
            validate_axis_traces(axis, m, &trim_of, log, cfg, initial)
                .map(|v| (axis, v))
                .map_err(classify)
        })
        .collect()
}

/// Runs `aerofit validate`.
pub fn run(args: &Args) -> Result<(), Failure> {
    let model = read_model(&args.model)?;
    let initial = if args.reestimate_initial {
        InitialState::Reestimated
    } else {
        InitialState::FromData
    };
    let cfg = IdentifyConfig {
        windows_s: args
            .windows
            .iter()
            .map(|w| parse_window(w, "--window"))
            .collect::<Result<Vec<_>, _>>()?,
        kinematics: args
            .kinematics
            .map_or_else(|| model.kinematics(), Into::into),
        accel_outputs: (&args.accel_outputs).into(),
        ..IdentifyConfig::default()
    };
    let given = args
        .sensor_positions
        .as_deref()
        .map(crate::sensors::read_file)
        .transpose()?;
    let (flights, _) = crate::sensors::to_cg(read_flights(&args.flights)?, given.as_ref())?;
    let flights = flights
        .into_iter()
        .map(with_ins_attitude)
        .collect::<Result<Vec<_>, _>>()?;
    let mut out = Vec::new();
    let mut report_results = Vec::new();
    let mut worst = 0.0f64;
    let envelope = model.envelope_airspeed_mps();
    if envelope.is_none() {
        eprintln!(
            "note: {} has no envelope: the envelope is unknown, so no flight is flagged as outside it",
            args.model.display()
        );
    }
    if let Some(delays) = model.delay_phrase() {
        eprintln!("{delays} (the model's input_delay_s, applied)");
    }
    for log in &flights {
        crate::estimate::check_aircraft(log, &model.aircraft, &args.model)?;
    }
    for (path, log) in args.flights.iter().zip(&flights) {
        let results = validate_flight(&model, log, initial, &cfg)?;
        let trim_mps = median_airspeed_mps(log);
        let outside = match (trim_mps, envelope) {
            (Some(v), Some([low, high])) => !(low..=high).contains(&v),
            _ => false,
        };
        if outside {
            eprintln!(
                "warning: {} flies at {:.2} m/s, outside the model's {}",
                path.display(),
                trim_mps.unwrap_or(f64::NAN),
                model.envelope_phrase()
            );
        }
        let mut outputs = Map::new();
        for (_, v) in &results {
            for m in &v.metrics {
                worst = worst.max(m.theil_u);
                outputs.insert(m.name.clone(), metrics_json(m));
                eprintln!(
                    "{}: {:<10} RMS {:.3e}  Theil U {:.3}  R^2 {:.3}",
                    path.display(),
                    m.name,
                    m.rms,
                    m.theil_u,
                    m.r2
                );
            }
        }
        out.push(json!({
            "file": path.display().to_string(),
            "outputs": outputs,
            "initial_state": match initial { InitialState::FromData => "first_sample", InitialState::Reestimated => "reestimated_with_bias" },
            "airspeed_mps": trim_mps,
            "outside_envelope": outside,
        }));
        let name = path.file_name().map_or_else(
            || path.display().to_string(),
            |n| n.to_string_lossy().into_owned(),
        );
        for (axis, v) in results {
            report_results.push((name.clone(), axis, v));
        }
    }
    if let Some(report) = &args.report {
        reports::write(reports::validation(&model, &report_results), report)?;
        eprintln!("wrote {}", report.display());
    }
    if args.json {
        let v =
            json!({"flights": out, "worst_theil_u": worst, "envelope_known": envelope.is_some()});
        println!("{}", serde_json::to_string_pretty(&v).map_err(other)?);
    }
    Ok(())
}
