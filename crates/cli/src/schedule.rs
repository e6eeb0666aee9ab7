//! `aerofit schedule`: models of one aircraft at several trims in, an `aerofit-model-set` out;
//! or, with `--from-flights`, flights in (grouped by trim, identified per group).

use crate::exit::{Failure, bad_input, other};
use crate::identify::{build_model, read_flights, with_ins_attitude};
use aerofit_flightlog::{FlightLog, columns as col};
use aerofit_model::{Axis, LinearModel, ModelSet, SCHEDULE_INTERPOLATIONS, SCHEDULE_VARIABLES};
use aerofit_sysid::IdentifyConfig;
use anyhow::anyhow;
use std::path::{Path, PathBuf};

/// `aerofit schedule` flags (cli-v1, plus `--from-flights`, `--interpolation`, `--variable`).
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Model files (aerofit-linear-model) of one aircraft at different trims; with
    /// `--from-flights`, flight logs instead.
    #[arg(required = true)]
    inputs: Vec<PathBuf>,
    /// Output model set (aerofit-model-set JSON).
    #[arg(short = 'o', long = "output")]
    output: PathBuf,
    /// The inputs are flights: group them by trim airspeed, identify each group, schedule.
    #[arg(long = "from-flights")]
    from_flights: bool,
    /// With --from-flights: also write each group's model into this folder.
    #[arg(long = "models-dir")]
    models_dir: Option<PathBuf>,
    /// Blend between neighbouring trims: linear or nearest.
    #[arg(long, default_value = "linear")]
    interpolation: String,
    /// Accept neighbouring envelopes that leave a gap (the estimator flags airspeeds in it).
    #[arg(long = "allow-gaps")]
    allow_gaps: bool,
    /// What the blend is linear in: airspeed_mps or dynamic_pressure_pa.
    #[arg(long, default_value = "airspeed_mps")]
    variable: String,
}

/// Flights whose median airspeeds lie within this of their neighbour's fly one trim [m/s].
const SAME_TRIM_MPS: f64 = 1.5;

/// The flights grouped by trim: sorted by median airspeed, a new group wherever the gap to
/// the previous flight exceeds [`SAME_TRIM_MPS`].
pub fn group_by_trim(
    flights: Vec<(PathBuf, FlightLog)>,
) -> Result<Vec<Vec<(PathBuf, FlightLog)>>, Failure> {
    let mut keyed = Vec::with_capacity(flights.len());
    for (path, log) in flights {
        let v = log.column(col::AIRSPEED).ok_or_else(|| {
            bad_input(anyhow!(
                "{}: no `{}` column to find the trim airspeed by",
                path.display(),
                col::AIRSPEED
            ))
        })?;
        let mut sorted: Vec<f64> = v.iter().copied().filter(|x| x.is_finite()).collect();
        sorted.sort_by(f64::total_cmp);
        let median = sorted.get(sorted.len() / 2).copied().unwrap_or(f64::NAN);
        keyed.push((median, path, log));
    }
    keyed.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut groups: Vec<Vec<(PathBuf, FlightLog)>> = Vec::new();
    let mut last = f64::NEG_INFINITY;
    for (median, path, log) in keyed {
        if median - last > SAME_TRIM_MPS || groups.is_empty() {
            groups.push(Vec::new());
        }
        last = median;
        groups
            .last_mut()
            .expect("invariant: a group was pushed")
            .push((path, log));
    }
    Ok(groups)
}

fn read_model(path: &Path) -> Result<LinearModel, Failure> {
    let name = path.display().to_string();
    let text = std::fs::read_to_string(path)
        .map_err(|e| bad_input(anyhow!("{name}: cannot read the model file: {e}")))?;
    LinearModel::from_json_str(&text, &name).map_err(bad_input)
}

fn write_json(path: &Path, text: &str) -> Result<(), Failure> {
    aerofit_flightlog::write_file_atomic(path, |f| std::io::Write::write_all(f, text.as_bytes()))
        .map_err(other)
}

/// Identifies one model per trim group of `paths` (both axes), writing each into
/// `models_dir` as `<aircraft>_v<trim>.json` when given.
pub fn identify_per_trim(
    paths: &[PathBuf],
    models_dir: Option<&Path>,
) -> Result<Vec<(String, LinearModel)>, Failure> {
    let flights = read_flights(paths)?
        .into_iter()
        .map(with_ins_attitude)
        .collect::<Result<Vec<_>, _>>()?;
    let groups = group_by_trim(paths.iter().cloned().zip(flights).collect())?;
    let mut models = Vec::new();
    for group in groups {
        let (group_paths, logs): (Vec<PathBuf>, Vec<FlightLog>) = group.into_iter().unzip();
        let (model, _) = build_model(
            &logs,
            &group_paths,
            &[Axis::Longitudinal, Axis::Lateral],
            &IdentifyConfig::default(),
            false,
        )?;
        let trim = model.trim.get("airspeed_mps").unwrap_or(f64::NAN);
        let name = format!("{}_v{trim:.0}.json", model.aircraft);
        eprintln!(
            "identified {name} from {}",
            group_paths
                .iter()
                .map(|p| p.display().to_string())
                .collect::<Vec<_>>()
                .join(", ")
        );
        if let Some(dir) = models_dir {
            std::fs::create_dir_all(dir)
                .map_err(|e| other(anyhow!("{}: cannot create: {e}", dir.display())))?;
            let text = model
                .to_json_string()
                .map_err(|e| other(anyhow!("the identified model is not valid: {e}")))?;
            write_json(&dir.join(&name), &text)?;
        }
        models.push((name, model));
    }
    Ok(models)
}

/// Runs `aerofit schedule`.
pub fn run(args: &Args) -> Result<(), Failure> {
    if !SCHEDULE_INTERPOLATIONS.contains(&args.interpolation.as_str()) {
        return Err(bad_input(anyhow!(
            "--interpolation `{}`: expected one of {SCHEDULE_INTERPOLATIONS:?}",
            args.interpolation
        )));
    }
    if !SCHEDULE_VARIABLES.contains(&args.variable.as_str()) {
        return Err(bad_input(anyhow!(
            "--variable `{}`: expected one of {SCHEDULE_VARIABLES:?}",
            args.variable
        )));
    }
    let models = if args.from_flights {
        identify_per_trim(&args.inputs, args.models_dir.as_deref())?
    } else {
        args.inputs
            .iter()
            .map(|p| Ok((p.display().to_string(), read_model(p)?)))
            .collect::<Result<Vec<_>, Failure>>()?
    };
    let set = ModelSet::new(models, &args.variable, &args.interpolation, args.allow_gaps)
        .map_err(bad_input)?;
    let text = set.to_json_string().map_err(other)?;
    write_json(&args.output, &text)?;
    let trims: Vec<String> = set
        .models
        .iter()
        .map(|m| format!("{:.1}", m.trim.get("airspeed_mps").unwrap_or(f64::NAN)))
        .collect();
    eprintln!(
        "wrote {} ({} models of {}, trims {} m/s, {} in {})",
        args.output.display(),
        set.models.len(),
        set.aircraft,
        trims.join(", "),
        set.schedule.interpolation,
        set.schedule.variable
    );
    Ok(())
}
