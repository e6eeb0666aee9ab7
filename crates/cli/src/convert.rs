//! `aerofit convert`: a log in, flight-log-v1 out, through an explicit column mapping when its
//! names or units differ (units are never guessed), or from CSV to Parquet and back.

use crate::exit::{Failure, bad_input};
use aerofit_flightlog::{ColumnMapping, Meta};
use anyhow::anyhow;
use std::path::PathBuf;

/// `aerofit convert` flags.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// The log to read (.csv, .csv.gz, .csv.zst or .parquet).
    input: PathBuf,
    /// The flight-log-v1 file to write (.csv or .parquet); its sidecar goes beside it.
    #[arg(short = 'o', long = "output")]
    output: PathBuf,
    /// Column mapping (JSON): per output column its `source` column, and `scale` and `offset`
    /// from the source unit (`target = source * scale + offset`).
    #[arg(long)]
    mapping: Option<PathBuf>,
    /// Aircraft name to record in the sidecar (which model files the flight goes with).
    #[arg(long)]
    aircraft: Option<String>,
    /// Columns to leave out (repeatable, or comma-separated): a log as it would be without
    /// a sensor, e.g. `--drop beta_rad` for an aircraft with no sideslip vane.
    #[arg(long, value_delimiter = ',')]
    drop: Vec<String>,
}

/// Runs `aerofit convert`.
pub fn run(args: &Args) -> Result<(), Failure> {
    let same = match (args.input.canonicalize(), args.output.canonicalize()) {
        (Ok(a), Ok(b)) => a == b,
        _ => false,
    };
    if same {
        return Err(bad_input(anyhow!(
            "{}: the output is the input; write the converted log to another file",
            args.output.display()
        )));
    }
    let mut log = match &args.mapping {
        Some(path) => {
            let mapping = ColumnMapping::from_json_file(path).map_err(bad_input)?;
            aerofit_flightlog::read_mapped(&args.input, &mapping).map_err(bad_input)?
        }
        None => aerofit_flightlog::read(&args.input).map_err(bad_input)?,
    };
    for name in &args.drop {
        if name == aerofit_flightlog::columns::TIME_S {
            return Err(bad_input(anyhow!(
                "--drop {name}: a flight log cannot be without its time base"
            )));
        }
        if log.remove_column(name).is_none() {
            return Err(bad_input(anyhow!(
                "--drop {name}: {} has no such column (it has {})",
                args.input.display(),
                log.column_names().join(", ")
            )));
        }
    }
    if let Some(aircraft) = &args.aircraft {
        let mut meta = log.meta().cloned().unwrap_or_else(Meta::default);
        meta.aircraft = Some(aircraft.clone());
        log.set_meta(meta);
    }
    aerofit_flightlog::write(&log, &args.output).map_err(bad_input)?;
    let names = log.column_names();
    eprintln!(
        "wrote {} ({} rows, {} columns: {})",
        args.output.display(),
        log.len(),
        names.len(),
        names.join(", ")
    );
    Ok(())
}
