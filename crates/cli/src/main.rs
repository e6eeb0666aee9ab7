//! `aerofit`: build aircraft models from test flights and estimate air data without a pitot.
//!
//! A thin layer over the library crates: clap parses, each subcommand validates its inputs,
//! calls the libraries, and writes its outputs atomically. Exit status: 0 success, 2 bad usage
//! or bad input, 1 any other failure (cli-v1).

mod convert;
mod demo;
mod estimate;
mod exit;
mod identify;
mod progress;
mod provenance;
mod reports;
mod schedule;
mod sensors;
mod simulate;
mod validate;

use clap::{Parser, Subcommand};

/// `aerofit --version`: the crate version and the commit it was built from (`build.rs`).
const VERSION: &str = concat!(env!("CARGO_PKG_VERSION"), " (", env!("AEROFIT_COMMIT"), ")");

/// Aircraft system identification and synthetic air data from test flights.
#[derive(Parser, Debug)]
#[command(name = "aerofit", version = VERSION, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Simulate a flight with the 6-DoF simulator and write it as a flight-log-v1 file.
    Simulate(simulate::Args),
    /// Identify the longitudinal and lateral linear models from flights near one trim.
    Identify(identify::Args),
    /// Compare a model's prediction with flights it was not fitted to.
    Validate(validate::Args),
    /// Combine models of one aircraft at several trims into a set scheduled by airspeed.
    Schedule(schedule::Args),
    /// Estimate airspeed, angle of attack, sideslip and wind from IMU, GPS, surfaces and rpm.
    Estimate(estimate::Args),
    /// Run the whole job on the flights bundled in `flights/` and print a summary.
    Demo(demo::Args),
    /// Bring a log into flight-log-v1: other column names and units through a mapping, or
    /// CSV (also .csv.gz, .csv.zst) to Parquet and back.
    Convert(convert::Args),
}

fn main() {
    let cli = Cli::parse();
    let outcome = match cli.command {
        Command::Simulate(args) => simulate::run(&args),
        Command::Identify(args) => identify::run(&args),
        Command::Validate(args) => validate::run(&args),
        Command::Schedule(args) => schedule::run(&args),
        Command::Estimate(args) => estimate::run(&args),
        Command::Demo(args) => demo::run(&args),
        Command::Convert(args) => convert::run(&args),
    };
    if let Err(failure) = outcome {
        eprintln!("aerofit: {failure}");
        std::process::exit(failure.exit_code());
    }
}
