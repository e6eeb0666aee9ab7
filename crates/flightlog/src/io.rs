//! `read`, `read_mapped`, `write`: dispatch on the file extension, sidecar handling.

use std::path::Path;

use crate::csv::{self, RawTable};
use crate::error::FlightLogError;
use crate::log::FlightLog;
use crate::mapping::ColumnMapping;
use crate::meta::{read_sidecar, write_sidecar};
use crate::parquet;

/// The two storage formats of flight-log-v1.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Format {
    Csv,
    Parquet,
}

fn format_of(path: &Path) -> Result<Format, FlightLogError> {
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    match ext.as_deref() {
        Some("csv") => Ok(Format::Csv),
        Some("parquet") => Ok(Format::Parquet),
        _ => Err(FlightLogError::UnsupportedExtension {
            file: path.to_path_buf(),
        }),
    }
}

fn read_raw(path: &Path) -> Result<RawTable, FlightLogError> {
    match format_of(path)? {
        Format::Csv => csv::read_raw(path),
        Format::Parquet => parquet::read_raw(path),
    }
}

fn finish(path: &Path, raw: RawTable) -> Result<FlightLog, FlightLogError> {
    let mut log = FlightLog::from_columns(path, raw.names, raw.columns)?;
    if let Some(meta) = read_sidecar(path)? {
        log.set_meta(meta);
    }
    Ok(log)
}

/// Reads a flight log, `.csv` or `.parquet` by extension, and its sidecar `NAME.meta.json`
/// if there is one.
///
/// Refuses, naming file, row and column where there is one: an empty file, a header without
/// rows, a file that is not UTF-8 text or not comma separated, a row with more or fewer fields
/// than the header, duplicate column names, a cell that is not a number, a missing `time_s`,
/// a `time_s` that is empty, not finite or not strictly increasing, a Parquet column that is
/// not numeric, and a malformed sidecar. Empty cells (and Parquet nulls) become `NaN`;
/// `NaN` / `inf` literals are read as such and refused later by [`FlightLog::require`].
///
/// # Errors
/// See [`FlightLogError`].
pub fn read(path: &Path) -> Result<FlightLog, FlightLogError> {
    let raw = read_raw(path)?;
    finish(path, raw)
}

/// Reads a log in other column names or units through an explicit [`ColumnMapping`]
/// (`target = source * scale + offset`), with the same checks as [`read`] on the result.
///
/// # Errors
/// As [`read`], plus [`FlightLogError::MappingInvalid`] and
/// [`FlightLogError::MappingSourceMissing`] (all absent source columns named at once).
pub fn read_mapped(path: &Path, mapping: &ColumnMapping) -> Result<FlightLog, FlightLogError> {
    let raw = read_raw(path)?;
    let mapped = mapping.apply(path, raw)?;
    finish(path, mapped)
}

/// Writes a log, `.csv` or `.parquet` by extension, atomically (see
/// [`crate::write_file_atomic`]), then its sidecar if [`FlightLog::meta`] is set (also
/// atomically; an existing sidecar is left alone when the log has no metadata).
///
/// Column order is kept. `NaN` is written as an empty cell (CSV) or null (Parquet). CSV numbers
/// are written with the shortest text that reads back to the identical `f64`, so writing is
/// deterministic and lossless.
///
/// # Errors
/// [`FlightLogError::UnsupportedExtension`], [`FlightLogError::Io`],
/// [`FlightLogError::Polars`].
pub fn write(log: &FlightLog, path: &Path) -> Result<(), FlightLogError> {
    match format_of(path)? {
        Format::Csv => csv::write(log, path)?,
        Format::Parquet => parquet::write(log, path)?,
    }
    if let Some(meta) = log.meta() {
        write_sidecar(path, meta)?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn extensions() {
        assert_eq!(format_of(Path::new("a.csv")).ok(), Some(Format::Csv));
        assert_eq!(format_of(Path::new("a.CSV")).ok(), Some(Format::Csv));
        assert_eq!(
            format_of(Path::new("dir.x/a.parquet")).ok(),
            Some(Format::Parquet)
        );
        assert!(matches!(
            format_of(Path::new("a.txt")),
            Err(FlightLogError::UnsupportedExtension { .. })
        ));
        assert!(format_of(Path::new("csv")).is_err());
    }
}
