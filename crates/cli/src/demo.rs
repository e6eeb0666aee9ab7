//! `aerofit demo`: the main job on the bundled flights.
//!
//! Today's pipeline: identify the Ultra Stick 120 at 19 m/s and the Cessna 172 at 45 m/s
//! from their bundled identification flights, validate each model on its holdout flight,
//! compare the identified derivatives with the simulator's own linearisation, and write the
//! models under `--out`. Scheduling and estimation join it as their issues land.

use crate::exit::{Failure, bad_input, other};
use crate::identify::{build_model, read_flights};
use aerofit_flightsim::{TrimSpec, airframes, linear_model, trim};
use aerofit_model::{Axis, LinearModel};
use aerofit_sysid::{IdentifyConfig, validate_axis};
use anyhow::anyhow;
use std::path::{Path, PathBuf};

/// `aerofit demo` flags.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Folder for the demo's outputs.
    #[arg(long, default_value = "reports/demo")]
    out: PathBuf,
    /// Folder of the bundled flights.
    #[arg(long, default_value = "flights")]
    flights: PathBuf,
}

struct Case {
    aircraft: &'static str,
    airspeed_mps: f64,
    id: &'static str,
    holdout: &'static str,
}

const CASES: [Case; 2] = [
    Case {
        aircraft: "ultrastick120",
        airspeed_mps: 19.0,
        id: "us120_v19_id.parquet",
        holdout: "us120_v19_holdout.parquet",
    },
    Case {
        aircraft: "c172",
        airspeed_mps: 45.0,
        id: "c172_v45_id.parquet",
        holdout: "c172_v45_holdout.parquet",
    },
];

/// The worst holdout Theil U of an axis.
fn holdout_theil(model: &LinearModel, axis: Axis, holdout: &Path) -> Result<f64, Failure> {
    let log = read_flights(&[holdout.to_path_buf()])?.remove(0);
    let axis_model = model.require_axis(axis, "demo model").map_err(other)?;
    let trim_of = |name: &str| model.trim_value(name);
    let metrics = validate_axis(axis, axis_model, &trim_of, &log, &IdentifyConfig::default())
        .map_err(|e| other(anyhow!("{e}")))?;
    Ok(metrics.iter().map(|m| m.theil_u).fold(0.0, f64::max))
}

/// Runs `aerofit demo`.
pub fn run(args: &Args) -> Result<(), Failure> {
    if !args.flights.is_dir() {
        return Err(bad_input(anyhow!(
            "{}: no bundled flights here; run from the repository root or give --flights",
            args.flights.display()
        )));
    }
    std::fs::create_dir_all(&args.out)
        .map_err(|e| other(anyhow!("cannot create {}: {e}", args.out.display())))?;
    println!(
        "{:<14} {:>5} {:<12} {:>5} {:>9} {:>9}   {:<24} {:>10} {:>10}",
        "aircraft",
        "V m/s",
        "axis",
        "iter",
        "id U",
        "holdout U",
        "derivative",
        "identified",
        "simulator"
    );
    for case in &CASES {
        let id_path = args.flights.join(case.id);
        let flights = read_flights(std::slice::from_ref(&id_path))?;
        let (model, fits) = build_model(
            &flights,
            std::slice::from_ref(&id_path),
            &[Axis::Longitudinal, Axis::Lateral],
            &IdentifyConfig::default(),
            false,
        )?;
        let model_path = args
            .out
            .join(format!("{}_v{}.json", case.aircraft, case.airspeed_mps));
        let text = model.to_json_string().map_err(other)?;
        aerofit_flightlog::write_file_atomic(&model_path, |f| {
            std::io::Write::write_all(f, text.as_bytes())
        })
        .map_err(other)?;
        let airframe = airframes::by_name(case.aircraft).expect("invariant: demo airframes exist");
        let point = trim(
            &airframe,
            &TrimSpec {
                airspeed_mps: case.airspeed_mps,
                bank_rad: 0.0,
                gamma_rad: 0.0,
                altitude_m: airframe.default_altitude_m,
            },
        )
        .map_err(other)?;
        let truth = linear_model(&airframe, &point);
        for fit in &fits {
            let (name, i, j) = match fit.axis {
                Axis::Longitudinal => ("M_de (B[q,elevator])", 2, 0),
                Axis::Lateral => ("L_da (B[p,aileron])", 1, 0),
            };
            let simulator = truth.axis(fit.axis).expect("invariant: both axes").b[i][j];
            let id_u = fit.metrics.iter().map(|m| m.theil_u).fold(0.0, f64::max);
            let hold_u = holdout_theil(&model, fit.axis, &args.flights.join(case.holdout))?;
            println!(
                "{:<14} {:>5.1} {:<12} {:>5} {:>9.3} {:>9.3}   {:<24} {:>10.3} {:>10.3}",
                case.aircraft,
                case.airspeed_mps,
                fit.axis.key(),
                fit.oe.iterations,
                id_u,
                hold_u,
                name,
                fit.b[(i, j)],
                simulator
            );
        }
    }
    println!("models written under {}", args.out.display());
    Ok(())
}
