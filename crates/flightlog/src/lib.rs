//! Reads and writes flight-log-v1 (`flights/FORMAT.md`), the one input format of aerofit, as
//! CSV (plain, `.csv.gz` or `.csv.zst`) or Parquet, and checks a log against what a command needs.
//!
//! A [`FlightLog`] is a table of `f64` columns over a strictly increasing `time_s`; an empty
//! cell is `NaN`. Column names are the constants in [`columns`]. The reader refuses malformed
//! files with an error naming file, row and column ([`FlightLogError`]); a command then calls
//! [`FlightLog::require`] with the columns it needs, which names every missing column at once
//! and refuses non-finite or unphysical values (degrees where radians belong, say). Sparse
//! columns (rpm, GPS: filled only on rows with a new sample) are brought onto the full time
//! base by [`FlightLog::resample`]. A log in other names or units comes in through an explicit
//! [`ColumnMapping`]; units are never guessed.
//!
//! This crate is *not* for estimation or identification (no filtering, no differentiation, no
//! unit heuristics), and the estimators do not depend on it: it hands them plain `Vec<f64>`.
//!
//! # Example
//!
//! ```
//! use aerofit_flightlog::{columns, read, write, FlightLog, Resample};
//!
//! # fn main() -> Result<(), aerofit_flightlog::FlightLogError> {
//! // 0.1 s time base, elevator every row, rpm every second row.
//! let mut log = FlightLog::new(vec![0.0, 0.1, 0.2, 0.3, 0.4])?;
//! log.push_column(columns::ELEVATOR, vec![0.01, 0.02, 0.03, 0.02, 0.01])?;
//! log.push_column(columns::RPM, vec![2000.0, f64::NAN, 2100.0, f64::NAN, 2200.0])?;
//!
//! let dir = std::env::temp_dir().join(format!("aerofit-flightlog-doc-{}", std::process::id()));
//! std::fs::create_dir_all(&dir).expect("temp dir");
//! let path = dir.join("flight.csv");
//! write(&log, &path)?;
//!
//! let back = read(&path)?;
//! back.require(&[columns::ELEVATOR, columns::RPM])?;
//! assert_eq!(back.len(), 5);
//! let rpm = back.resample(columns::RPM, Resample::Linear)?;
//! assert!((rpm[1] - 2050.0).abs() < 1e-9);
//!
//! // A command that needs airspeed refuses, naming the column.
//! let err = back.require(&[columns::AIRSPEED, columns::ALPHA]).unwrap_err();
//! assert!(err.to_string().contains("airspeed_mps, alpha_rad"));
//! # std::fs::remove_dir_all(&dir).ok();
//! # Ok(())
//! # }
//! ```
//!
//! # Equation map
//!
//! This crate implements no thesis equations; the formulas it does implement:
//!
//! | formula | item |
//! |---|---|
//! | `target = source * scale + offset` | [`ColumnMap`], [`read_mapped`] |
//! | zero-order hold, linear interpolation of sparse samples | [`FlightLog::resample`] |
//! | physical limits per column and unit | [`FlightLog::require`] |

#![deny(missing_docs)]

mod atomic;
mod checks;
pub mod columns;
mod csv;
mod error;
mod io;
mod log;
mod mapping;
mod meta;
mod panic_guard;
mod parquet;
mod parquet_sizes;
mod sensors;

pub use atomic::write_file_atomic;
pub use checks::{
    MAX_ACCEL_MPS2, MAX_AIRSPEED_MPS, MAX_RATE_RADPS, MAX_RPM, MAX_SURFACE_RAD, MAX_THETA_RAD,
    THROTTLE_RANGE,
};
pub use error::{FlightLogError, IN_MEMORY};
pub use io::{LogChunks, read, read_mapped, write};
pub use log::{FlightLog, Resample, SparseSeries};
pub use mapping::{CUSTOM_PREFIX, ColumnMap, ColumnMapping};
pub use meta::{Meta, sidecar_path};
pub use sensors::SensorPositions;
