//! `aerofit demo`: the main job on the bundled flights.
//!
//! At this stage of the project the pipeline is: simulate an identification flight of each
//! airframe, summarise it (trim, linearised modes, sensor errors against truth), and write the
//! flights under `--out`. Identification, validation, scheduling and estimation join it as
//! their issues land.

use crate::exit::{Failure, other, sim_failure};
use aerofit_flightlog::columns as col;
use aerofit_flightsim::{InputSet, ManeuverKind, Scenario, airframes, linearise, simulate};
use aerofit_model::Axis;
use std::path::PathBuf;

/// `aerofit demo` flags.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Folder for the demo's outputs.
    #[arg(long, default_value = "reports/demo")]
    out: PathBuf,
}

fn rms_error(log: &aerofit_flightlog::FlightLog, measured: &str, truth: &str) -> f64 {
    match (log.column(measured), log.column(truth)) {
        (Some(m), Some(t)) => {
            let sum: f64 = m.iter().zip(t).map(|(a, b)| (a - b) * (a - b)).sum();
            (sum / m.len() as f64).sqrt()
        }
        _ => f64::NAN,
    }
}

/// Runs `aerofit demo`.
pub fn run(args: &Args) -> Result<(), Failure> {
    std::fs::create_dir_all(&args.out)
        .map_err(|e| other(anyhow::anyhow!("cannot create {}: {e}", args.out.display())))?;
    println!(
        "{:<14} {:>6} {:>8} {:>9} {:>6} {:>12} {:>12} {:>10} {:>10}",
        "aircraft",
        "V m/s",
        "alpha°",
        "elev°",
        "rpm",
        "short-per.",
        "dutch roll",
        "V err m/s",
        "alpha err°"
    );
    for (aircraft, v) in [("ultrastick120", 19.0), ("c172", 50.0)] {
        let scenario = Scenario {
            aircraft: aircraft.to_owned(),
            maneuver: ManeuverKind::Doublets,
            input_set: InputSet::Standard,
            airspeed_mps: v,
            duration_s: 60.0,
            seed: 7,
            ..Scenario::default()
        };
        let out = simulate(&scenario).map_err(sim_failure)?;
        let path = args.out.join(format!("{aircraft}_demo.csv"));
        aerofit_flightlog::write(&out.log, &path).map_err(other)?;
        let airframe = airframes::by_name(aircraft).expect("invariant: demo airframes exist");
        let lin = linearise(&airframe, &out.trim);
        let mode = |axis: Axis| {
            let (a, _, _) = lin.axis_block(axis);
            a.complex_eigenvalues()
                .iter()
                .filter(|l| l.im > 0.0)
                .max_by(|x, y| x.norm().total_cmp(&y.norm()))
                .map_or("-".to_owned(), |l| format!("{:.2}{:+.2}i", l.re, l.im))
        };
        let t = &out.trim;
        println!(
            "{:<14} {:>6.1} {:>8.2} {:>9.2} {:>6.0} {:>12} {:>12} {:>10.3} {:>10.3}",
            aircraft,
            v,
            t.alpha_rad.to_degrees(),
            t.controls.elevator_rad.to_degrees(),
            t.controls.rpm,
            mode(Axis::Longitudinal),
            mode(Axis::Lateral),
            rms_error(&out.log, col::AIRSPEED, col::TRUTH_AIRSPEED),
            rms_error(&out.log, col::ALPHA, col::TRUTH_ALPHA).to_degrees(),
        );
    }
    println!("flights written under {}", args.out.display());
    Ok(())
}
