//! `aerofit simulate`.

use crate::exit::{Failure, bad_input, other, sim_failure};
use aerofit_flightsim::sensors::ImuGrade;
use aerofit_flightsim::wind::TurbulenceLevel;
use aerofit_flightsim::{InputSet, ManeuverKind, Scenario, SimOutput, simulate};
use anyhow::anyhow;
use nalgebra::Vector3;
use std::path::PathBuf;

/// `aerofit simulate` flags (cli-v1, plus compatible extensions).
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Airframe: ultrastick120 or c172.
    #[arg(long)]
    aircraft: String,
    /// Maneuvers: doublets, turns, speed-sweep, mixed or zoom-climb.
    #[arg(long)]
    maneuver: String,
    /// Trim true airspeed [m/s].
    #[arg(long = "airspeed-mps")]
    airspeed_mps: f64,
    /// Flight length [s].
    #[arg(long = "duration-s")]
    duration_s: f64,
    /// Steady wind N,E,D [m/s]: the velocity of the air mass (where it moves to).
    #[arg(
        long = "wind-ned",
        value_delimiter = ',',
        num_args = 1,
        allow_hyphen_values = true
    )]
    wind_ned: Option<Vec<f64>>,
    /// Dryden turbulence: none, light or moderate (MIL-F-8785C).
    #[arg(long, default_value = "none")]
    turbulence: String,
    /// Seed of all random streams.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Input shapes: standard (identification) or holdout (other shapes, for validation).
    #[arg(long = "input-set", default_value = "standard")]
    input_set: String,
    /// IMU grade: consumer (ADIS16405 class) or tactical.
    #[arg(long, default_value = "consumer")]
    imu: String,
    /// Height above sea level [m] (default: the airframe's).
    #[arg(long = "altitude-m")]
    altitude_m: Option<f64>,
    /// Slowest airspeed of a speed sweep [m/s] (default: the airframe's).
    #[arg(long = "sweep-min-mps")]
    sweep_min_mps: Option<f64>,
    /// Output flight log (.csv or .parquet); a sidecar .meta.json is written beside it.
    #[arg(short = 'o', long = "output")]
    output: PathBuf,
}

/// The scenario the flags describe.
pub fn scenario(args: &Args) -> Result<Scenario, Failure> {
    let maneuver = ManeuverKind::from_name(&args.maneuver).ok_or_else(|| {
        bad_input(anyhow!(
            "--maneuver `{}`: expected doublets, turns, speed-sweep, mixed or zoom-climb",
            args.maneuver
        ))
    })?;
    let turbulence = TurbulenceLevel::from_name(&args.turbulence).ok_or_else(|| {
        bad_input(anyhow!(
            "--turbulence `{}`: expected none, light or moderate",
            args.turbulence
        ))
    })?;
    let input_set = match args.input_set.as_str() {
        "standard" => InputSet::Standard,
        "holdout" => InputSet::Holdout,
        other => {
            return Err(bad_input(anyhow!(
                "--input-set `{other}`: expected standard or holdout"
            )));
        }
    };
    let imu = ImuGrade::from_name(&args.imu).ok_or_else(|| {
        bad_input(anyhow!(
            "--imu `{}`: expected consumer or tactical",
            args.imu
        ))
    })?;
    let wind = args.wind_ned.as_deref().unwrap_or(&[0.0, 0.0, 0.0]);
    if wind.len() != 3 {
        return Err(bad_input(anyhow!(
            "--wind-ned takes three numbers N,E,D in m/s, got {}",
            wind.len()
        )));
    }
    Ok(Scenario {
        aircraft: args.aircraft.clone(),
        maneuver,
        input_set,
        airspeed_mps: args.airspeed_mps,
        duration_s: args.duration_s,
        wind_ned_mps: Vector3::new(wind[0], wind[1], wind[2]),
        turbulence,
        seed: args.seed,
        imu,
        altitude_m: args.altitude_m,
        sweep_min_airspeed_mps: args.sweep_min_mps,
        ..Scenario::default()
    })
}

/// Runs `aerofit simulate`.
pub fn run(args: &Args) -> Result<(), Failure> {
    let scenario = scenario(args)?;
    let ext = args
        .output
        .extension()
        .and_then(|e| e.to_str())
        .unwrap_or("");
    if ext != "csv" && ext != "parquet" {
        return Err(bad_input(anyhow!(
            "{}: the output must end in .csv or .parquet",
            args.output.display()
        )));
    }
    let out = simulate(&scenario).map_err(sim_failure)?;
    aerofit_flightlog::write(&out.log, &args.output).map_err(other)?;
    eprintln!("{}", summary(&scenario, &out, &args.output));
    Ok(())
}

/// One paragraph about a simulated flight.
pub fn summary(scenario: &Scenario, out: &SimOutput, path: &std::path::Path) -> String {
    let t = &out.trim;
    let windows = out.plan.phases.iter().filter(|p| p.segment_id > 0).count();
    format!(
        "wrote {} ({} rows, {:.0} s at {} Hz): {} at {:.1} m/s, trim alpha {:.2} deg, elevator {:.2} deg, {:.0} rpm; {} open-loop windows",
        path.display(),
        out.log.len(),
        scenario.duration_s,
        scenario.log_rate_hz,
        scenario.aircraft,
        t.spec.airspeed_mps,
        t.alpha_rad.to_degrees(),
        t.controls.elevator_rad.to_degrees(),
        t.controls.rpm,
        windows
    )
}
