//! `--sensor-positions FILE` and the sidecar's `sensors` block: flights brought to the
//! centre of gravity before `identify`, `validate` and `estimate` use them
//! ([`aerofit_flightlog::SensorPositions`]).

use crate::exit::{Failure, bad_input};
use aerofit_flightlog::{FlightLog, Meta, SensorPositions};
use anyhow::anyhow;
use serde_json::{Value, json};
use std::path::Path;

/// The flag's help, shared by the commands that take it.
pub const HELP: &str = "JSON with the sensors' positions from the CG (body axes, m): {\"air_data_position_m\": [x, y, z], \"accel_position_m\": [x, y, z]}, or a sidecar holding them under \"sensors\"; default: each flight's sidecar, else the CG";

/// Reads `--sensor-positions FILE`.
pub fn read_file(path: &Path) -> Result<SensorPositions, Failure> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| bad_input(anyhow!("{}: cannot read: {e}", path.display())))?;
    let value: Value = serde_json::from_str(&text)
        .map_err(|e| bad_input(anyhow!("{}: not JSON: {e}", path.display())))?;
    SensorPositions::from_json(&value).map_err(|e| bad_input(anyhow!("{}: {e}", path.display())))
}

/// Where `log`'s sensors are, and what said so: `given` (the flag) over the sidecar's
/// `sensors` block; `None` where neither places any sensor away from the CG.
pub fn positions_of(
    log: &FlightLog,
    given: Option<&SensorPositions>,
) -> Result<Option<(SensorPositions, &'static str)>, Failure> {
    positions_in(
        log.meta(),
        given,
        log.source().unwrap_or(Path::new("<log>")),
    )
}

/// [`positions_of`] from a flight's sidecar `meta` (of the file `file`).
pub fn positions_in(
    meta: Option<&Meta>,
    given: Option<&SensorPositions>,
    file: &Path,
) -> Result<Option<(SensorPositions, &'static str)>, Failure> {
    let found = match given {
        Some(p) => Some((*p, "--sensor-positions")),
        None => match meta.and_then(|m| m.sensors.as_ref()) {
            Some(block) => Some((
                SensorPositions::from_json(block)
                    .map_err(|e| bad_input(anyhow!("{}: sidecar: {e}", file.display())))?,
                "sidecar",
            )),
            None => None,
        },
    };
    Ok(found.filter(|(p, _)| !p.all_at_cg()))
}

/// `flights` as their CG would have read them, saying on stderr what was applied (once,
/// where nothing was), and the record of it for a model's provenance.
pub fn to_cg(
    flights: Vec<FlightLog>,
    given: Option<&SensorPositions>,
) -> Result<(Vec<FlightLog>, Value), Failure> {
    let mut out = Vec::with_capacity(flights.len());
    let mut record = Vec::new();
    for log in flights {
        let name = log
            .source()
            .map_or_else(|| "<log>".to_owned(), |p| p.display().to_string());
        match positions_of(&log, given)? {
            Some((p, source)) => {
                announce(Some(&name), Some(&(p, source)));
                record.push(json!({
                    "file": name,
                    "source": source,
                    "air_data_position_m": p.air_data_position_m,
                    "accel_position_m": p.accel_position_m,
                }));
                out.push(p.corrected_to_cg(&log).map_err(bad_input)?);
            }
            None => out.push(log),
        }
    }
    if record.is_empty() {
        announce(None, None);
    }
    Ok((out, Value::Array(record)))
}

/// Says on stderr where the sensors (of flight `name`, where there are several) were found
/// and what is done with them, or that none was placed off the CG.
pub fn announce(name: Option<&str>, found: Option<&(SensorPositions, &str)>) {
    match (found, name) {
        (Some((p, source)), Some(name)) => {
            eprintln!("sensor positions of {name} ({source}): {}", describe(p));
        }
        (Some((p, source)), None) => eprintln!("sensor positions ({source}): {}", describe(p)),
        (None, _) => {
            eprintln!(
                "sensor positions: none given; every sensor is taken at the centre of gravity"
            );
        }
    }
}

/// One line on what the correction does.
fn describe(p: &SensorPositions) -> String {
    let at = |r: Option<[f64; 3]>| {
        r.map_or_else(
            || "at the CG".to_owned(),
            |r| format!("at [{:.3}, {:.3}, {:.3}] m", r[0], r[1], r[2]),
        )
    };
    format!(
        "air data {}, accelerometer {}; corrected to the CG (omega x r, omega_dot x r, omega x (omega x r))",
        at(p.air_data_position_m),
        at(p.accel_position_m)
    )
}
