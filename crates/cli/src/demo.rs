//! `aerofit demo`: the whole job on the bundled flights.
//!
//! For each aircraft: identify a model at each trim from its identification flight,
//! validate on the holdout flights, schedule the models into a set, then estimate air data
//! on the turn, sweep and holdout flights with the single mid-range model and with the set.
//! Prints two tables (models, estimates) and writes the models, the sets, every estimate
//! CSV and `summary.json` under `--out`.

use crate::estimate::{Evaluation, error_stats, estimate_to_file};
use crate::exit::{Failure, bad_input, other};
use crate::identify::{build_model, read_flights};
use aerofit_airdata::{EstimatorConfig, ModelDynamics, ModelSchedule, QuantityStats};
use aerofit_model::{Axis, ModelSet};
use aerofit_sysid::IdentifyConfig;
use anyhow::anyhow;
use serde_json::{Value, json};
use std::path::{Path, PathBuf};

/// `aerofit demo` flags.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Folder for the demo's outputs.
    #[arg(long, default_value = "reports/demo")]
    out: PathBuf,
    /// Folder for the identified models and sets (default: `<out>/models`). The bundled
    /// `models/` were written with `--models models`.
    #[arg(long)]
    models: Option<PathBuf>,
    /// Folder of the bundled flights.
    #[arg(long, default_value = "flights")]
    flights: PathBuf,
}

/// One aircraft's part of the demo.
struct Aircraft {
    name: &'static str,
    /// Identification flights, one per trim.
    id_flights: &'static [&'static str],
    /// Holdout flights and the trim (index into `id_flights`) each validates.
    holdouts: &'static [(&'static str, usize)],
    /// The single model the set is compared with (index into `id_flights`).
    single: usize,
    /// Whether the set may have gaps between envelopes.
    allow_gaps: bool,
    /// Flights to estimate on (the estimator finds how rough the air is from the data).
    estimate: &'static [&'static str],
    /// Airspeed band reported separately on the sweep [m/s].
    slow_band_mps: [f64; 2],
}

const AIRCRAFT: [Aircraft; 2] = [
    Aircraft {
        name: "ultrastick120",
        id_flights: &[
            "us120_v13_id.parquet",
            "us120_v16_id.parquet",
            "us120_v19_id.parquet",
            "us120_v22_id.parquet",
        ],
        holdouts: &[("us120_v19_holdout.parquet", 2)],
        single: 2,
        allow_gaps: false,
        estimate: &[
            "us120_sweep_21_13.parquet",
            "us120_v19_turns.parquet",
            "us120_v19_holdout.parquet",
            "us120_v19_mixed_wind5_turb.parquet",
        ],
        slow_band_mps: [0.0, 15.0],
    },
    Aircraft {
        name: "c172",
        id_flights: &[
            "c172_v45_id.parquet",
            "c172_v50_id.parquet",
            "c172_v55_id.parquet",
            "c172_v60_id.parquet",
        ],
        holdouts: &[
            ("c172_v45_holdout.parquet", 0),
            ("c172_v60_holdout.parquet", 3),
        ],
        single: 0,
        allow_gaps: true,
        estimate: &[
            "c172_sweep_60_45.parquet",
            "c172_v45_holdout.parquet",
            "c172_v60_holdout.parquet",
        ],
        slow_band_mps: [0.0, 48.0],
    },
];

fn write_text(path: &Path, text: &str) -> Result<(), Failure> {
    aerofit_flightlog::write_file_atomic(path, |f| std::io::Write::write_all(f, text.as_bytes()))
        .map_err(other)
}

fn quantity(q: &QuantityStats, scale: f64) -> Value {
    json!({"rms": q.rms() * scale, "inside_3sigma": q.fraction_inside_3sigma()})
}

/// The estimate table's row and its JSON.
fn estimate_row(flight: &str, model: &str, e: &Evaluation) -> (String, Value) {
    let s = &e.stats;
    let deg = 180.0 / std::f64::consts::PI;
    let inside = s
        .airspeed
        .fraction_inside_3sigma()
        .min(s.alpha.fraction_inside_3sigma())
        .min(s.beta.fraction_inside_3sigma());
    let band = s.bands.first();
    let slow_beta = band.map_or(f64::NAN, |b| b.beta.rms() * deg);
    let line = format!(
        "{:<34} {:<10} {:>7.2} {:>8.2} {:>7.2} {:>8.1}% {:>11}",
        flight,
        model,
        s.airspeed.rms(),
        s.alpha.rms() * deg,
        s.beta.rms() * deg,
        100.0 * inside,
        if band.is_some_and(|b| b.beta.count() > 0) {
            format!("{slow_beta:.2}")
        } else {
            "-".to_owned()
        }
    );
    let value = json!({
        "flight": flight,
        "model": model,
        "airspeed_mps": quantity(&s.airspeed, 1.0),
        "alpha_deg": quantity(&s.alpha, deg),
        "beta_deg": quantity(&s.beta, deg),
        "slow_band": band.map(|b| json!({
            "airspeed_band_mps": b.airspeed_band_mps,
            "samples": b.beta.count(),
            "alpha_deg": quantity(&b.alpha, deg),
            "beta_deg": quantity(&b.beta, deg),
        })),
    });
    (line, value)
}

/// Runs `aerofit demo`.
pub fn run(args: &Args) -> Result<(), Failure> {
    if !args.flights.is_dir() {
        return Err(bad_input(anyhow!(
            "{}: no bundled flights here; run from the repository root or give --flights",
            args.flights.display()
        )));
    }
    let models_dir = args
        .models
        .clone()
        .unwrap_or_else(|| args.out.join("models"));
    for dir in [&args.out, &models_dir] {
        std::fs::create_dir_all(dir)
            .map_err(|e| other(anyhow!("cannot create {}: {e}", dir.display())))?;
    }
    let mut summary = json!({"models": [], "estimates": []});
    // The tables are printed at the end, after the progress line has gone, and the paths
    // written after the tables.
    let mut model_lines = Vec::new();
    let mut estimate_lines = Vec::new();
    let mut reports_written = 0usize;
    let steps: usize = AIRCRAFT
        .iter()
        .map(|a| a.id_flights.len() + a.holdouts.len() + 2 * a.estimate.len())
        .sum();
    let mut progress = crate::progress::Progress::new("demo", Some(steps as u64));
    let mut step = 0u64;
    for aircraft in &AIRCRAFT {
        // Identify at each trim.
        let mut models = Vec::new();
        for (k, id) in aircraft.id_flights.iter().enumerate() {
            progress.set(step, &format!("identify {id}"));
            step += 1;
            let path = args.flights.join(id);
            let flights = read_flights(std::slice::from_ref(&path))?;
            let (model, fits) = build_model(
                &flights,
                std::slice::from_ref(&path),
                &[Axis::Longitudinal, Axis::Lateral],
                &IdentifyConfig::default(),
                false,
            )?;
            let trim = model.trim.get("airspeed_mps").unwrap_or(f64::NAN);
            let file = format!("{}_v{trim:.0}.json", aircraft.name);
            write_text(
                &models_dir.join(&file),
                &model.to_json_string().map_err(other)?,
            )?;
            crate::identify::write_identification_report(
                &model,
                &fits,
                &flights,
                std::slice::from_ref(&path),
                &args
                    .out
                    .join(format!("identify_{}_v{trim:.0}.html", aircraft.name)),
                &IdentifyConfig::default(),
            )?;
            reports_written += 1;
            let id_u = fits
                .iter()
                .flat_map(|f| f.metrics.iter().map(|m| m.theil_u))
                .fold(0.0, f64::max);
            let iterations = fits.iter().map(|f| f.oe.iterations).max().unwrap_or(0);
            let mut holdout_u = None;
            for (holdout, _) in aircraft.holdouts.iter().filter(|(_, i)| *i == k) {
                progress.set(step, &format!("validate on {holdout}"));
                step += 1;
                let path = args.flights.join(holdout);
                let log = crate::identify::with_ins_attitude(
                    read_flights(std::slice::from_ref(&path))?.remove(0),
                )?;
                let results = crate::validate::validate_flight(
                    &model,
                    &log,
                    aerofit_sysid::InitialState::Reestimated,
                    &IdentifyConfig::default(),
                )?;
                let u = results
                    .iter()
                    .flat_map(|(_, v)| v.metrics.iter().map(|m| m.theil_u))
                    .fold(0.0, f64::max);
                holdout_u = Some(u);
                let named: Vec<_> = results
                    .into_iter()
                    .map(|(axis, v)| (holdout.to_string(), axis, v))
                    .collect();
                crate::reports::write(
                    crate::reports::validation(&model, &named),
                    &args
                        .out
                        .join(format!("validate_{}", holdout.replace(".parquet", ".html"))),
                )?;
                reports_written += 1;
            }
            model_lines.push(format!(
                "{:<14} {:>7.1} {:>5} {:>9.3} {:>10}  {}",
                aircraft.name,
                trim,
                iterations,
                id_u,
                holdout_u.map_or("-".to_owned(), |u| format!("{u:.3}")),
                file
            ));
            summary["models"]
                .as_array_mut()
                .expect("invariant: models is an array")
                .push(json!({
                    "aircraft": aircraft.name, "trim_airspeed_mps": trim, "file": file,
                    "iterations": iterations, "worst_theil_u": id_u, "holdout_worst_theil_u": holdout_u,
                }));
            models.push((file, model));
        }
        // Schedule.
        let single_name = models[aircraft.single].0.clone();
        let single = models[aircraft.single].1.clone();
        let set =
            ModelSet::new(models, "airspeed_mps", "linear", aircraft.allow_gaps).map_err(other)?;
        let set_file = format!("{}_set.json", aircraft.name);
        write_text(
            &models_dir.join(&set_file),
            &set.to_json_string().map_err(other)?,
        )?;
        let (dynamics, columns) =
            ModelDynamics::from_model(&single, &single_name).map_err(other)?;
        let schedules = [
            (
                single_name
                    .trim_end_matches(".json")
                    .rsplit('_')
                    .next()
                    .unwrap_or("single")
                    .to_owned(),
                ModelSchedule::single(dynamics, columns),
            ),
            (
                "set".to_owned(),
                ModelSchedule::from_set(&set, &set_file).map_err(other)?,
            ),
        ];
        // Estimate.
        for flight in aircraft.estimate {
            let log = read_flights(&[args.flights.join(flight)])?.remove(0);
            let cfg = EstimatorConfig::default();
            for (label, schedule) in &schedules {
                progress.set(step, &format!("estimate on {flight} ({label})"));
                step += 1;
                let csv = args.out.join(format!(
                    "{}_{}.csv",
                    flight.trim_end_matches(".parquet"),
                    if label == "set" { "set" } else { "single" }
                ));
                let mut trace = crate::reports::EstimateTrace::for_rows(log.len());
                let (_, evaluation) = estimate_to_file(
                    std::iter::once(Ok(&log)),
                    schedule,
                    &cfg,
                    &csv,
                    error_stats(
                        aerofit_airdata::DEFAULT_SETTLE_S,
                        if flight.contains("sweep") {
                            std::slice::from_ref(&aircraft.slow_band_mps)
                        } else {
                            &[]
                        },
                    ),
                    Some(&mut trace),
                    None,
                )?;
                let evaluation = evaluation
                    .ok_or_else(|| other(anyhow!("{flight}: no truth columns to compare with")))?;
                let names: Vec<String> = schedule
                    .models()
                    .iter()
                    .map(|m| format!("{:.1} m/s", m.airspeed_trim_mps))
                    .collect();
                let report = args.out.join(csv.file_name().map_or_else(
                    || "estimate.html".into(),
                    |n| n.to_string_lossy().replace(".csv", ".html"),
                ));
                crate::reports::write(
                    crate::reports::estimation(
                        &args.flights.join(flight),
                        &log,
                        &trace,
                        &names,
                        &crate::estimate::summary_rows(&evaluation),
                        aerofit_airdata::DEFAULT_SETTLE_S,
                    ),
                    &report,
                )?;
                reports_written += 1;
                let (line, value) = estimate_row(flight, label, &evaluation);
                estimate_lines.push(line);
                summary["estimates"]
                    .as_array_mut()
                    .expect("invariant: estimates is an array")
                    .push(value);
            }
        }
    }
    let summary_path = args.out.join("summary.json");
    write_text(
        &summary_path,
        &serde_json::to_string_pretty(&summary).map_err(other)?,
    )?;
    progress.finish();
    println!(
        "{:<14} {:>7} {:>5} {:>9} {:>10}  model file",
        "aircraft", "trim", "iter", "id U", "holdout U"
    );
    for line in &model_lines {
        println!("{line}");
    }
    println!("(worst Theil U over the outputs on the identification flight and on the holdout)");
    println!();
    println!(
        "{:<34} {:<10} {:>7} {:>8} {:>7} {:>9} {:>11}",
        "estimate on", "model", "V m/s", "a deg", "b deg", "in 3 sig", "slow b deg"
    );
    for line in &estimate_lines {
        println!("{line}");
    }
    println!(
        "(RMS errors against the simulator's truth after the first {} s; \"in 3 sig\" is the worst of V, alpha, beta; \"slow\" is the sweep below 15 m/s (Ultra Stick) or 48 m/s (Cessna))",
        aerofit_airdata::DEFAULT_SETTLE_S
    );
    println!();
    println!(
        "wrote {} models and {} sets to {}",
        model_lines.len(),
        AIRCRAFT.len(),
        models_dir.display()
    );
    println!(
        "wrote {} estimate CSVs, {reports_written} HTML reports and summary.json to {}",
        estimate_lines.len(),
        args.out.display()
    );
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::AIRCRAFT;

    #[test]
    fn every_demo_flight_is_bundled() {
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../flights");
        for a in &AIRCRAFT {
            let names = a
                .id_flights
                .iter()
                .chain(a.holdouts.iter().map(|(f, _)| f))
                .chain(a.estimate.iter());
            for name in names {
                assert!(dir.join(name).is_file(), "{name} is not in flights/");
            }
        }
    }
}
