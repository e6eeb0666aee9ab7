//! The crate's one error type.

use std::path::{Path, PathBuf};

use polars::prelude::PolarsError;

/// The label used as `file` in errors about a log that has no source path (built in memory).
pub const IN_MEMORY: &str = "<in-memory log>";

/// Everything that can go wrong reading, checking or writing a flight log.
///
/// Every variant about a file carries its path in `file` (for a log built in memory it is
/// [`IN_MEMORY`]). Errors about one cell carry the 1-based data `row` (the header is line 1,
/// so data row `R` is line `R + 1` of a CSV file) and the `column` name.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum FlightLogError {
    /// An I/O operation failed; `action` says what was being done.
    #[error("{}: {action}: {source}", .file.display())]
    Io {
        /// The file being read or written.
        file: PathBuf,
        /// What was being done, e.g. "reading" or "renaming temporary file over target".
        action: &'static str,
        /// The underlying I/O error.
        #[source]
        source: std::io::Error,
    },

    /// Polars failed to tokenise or decode the file (malformed CSV quoting, not a Parquet file, ...).
    #[error("{}: {action}: {source}", .file.display())]
    Polars {
        /// The file being read or written.
        file: PathBuf,
        /// What was being done.
        action: &'static str,
        /// The polars error.
        #[source]
        source: PolarsError,
    },

    /// The file is corrupt in a way the decoder could not report as an error (it panicked),
    /// or its Parquet footer declares lengths that do not fit in the file.
    #[error("{}: {action}: the file is corrupt ({detail})", .file.display())]
    Corrupt {
        /// The file being read.
        file: PathBuf,
        /// What was being done.
        action: &'static str,
        /// What the decoder said.
        detail: String,
    },

    /// The file name does not end in `.csv`, `.csv.gz`, `.csv.zst` or `.parquet`.
    #[error(
        "{}: unsupported file type (expected a .csv, .csv.gz, .csv.zst or .parquet extension)",
        .file.display()
    )]
    UnsupportedExtension {
        /// The offending path.
        file: PathBuf,
    },

    /// An output named `.csv.gz` or `.csv.zst`: compressed CSV is read, not written.
    #[error(
        "{}: compressed CSV is read but not written; write .csv or .parquet (Parquet is compressed)",
        .file.display()
    )]
    CompressedOutput {
        /// The offending path.
        file: PathBuf,
    },

    /// The file is empty: not even a header row.
    #[error("{}: the file is empty (no header row)", .file.display())]
    EmptyFile {
        /// The file.
        file: PathBuf,
    },

    /// The file (or log) has a header but no data rows.
    #[error("{}: no data rows (header only)", .file.display())]
    NoRows {
        /// The file.
        file: PathBuf,
    },

    /// The file is not UTF-8 text (a binary file, or another text encoding).
    #[error(
        "{}: line {line} is not UTF-8 text (binary file, or not a CSV flight log?)",
        .file.display()
    )]
    NotText {
        /// The file.
        file: PathBuf,
        /// 1-based line of the first invalid byte.
        line: usize,
    },

    /// The header is one field containing another separator: the file is not comma separated.
    #[error(
        "{}: the header is a single field containing {found:?}; flight-log-v1 CSV is comma \
         separated with '.' as decimal point",
        .file.display()
    )]
    WrongDelimiter {
        /// The file.
        file: PathBuf,
        /// The separator found instead of ','.
        found: char,
    },

    /// A data row has a different number of fields than the header (a truncated row, say).
    #[error(
        "{}: row {row} (line {}) has {found} fields but the header has {expected}{}",
        .file.display(),
        .row + 1,
        if .found < .expected { " (truncated row?)" } else { "" }
    )]
    RaggedRow {
        /// The file.
        file: PathBuf,
        /// 1-based data row.
        row: usize,
        /// Number of header fields.
        expected: usize,
        /// Number of fields in this row.
        found: usize,
    },

    /// Two columns have the same name.
    #[error("{}: duplicate column {column:?}", .file.display())]
    DuplicateColumn {
        /// The file (or [`IN_MEMORY`]).
        file: PathBuf,
        /// The repeated name.
        column: String,
    },

    /// A column name that cannot be stored (empty).
    #[error("{}: invalid column name {column:?}: {reason}", .file.display())]
    InvalidColumnName {
        /// The file (or [`IN_MEMORY`]).
        file: PathBuf,
        /// The name.
        column: String,
        /// Why it is invalid.
        reason: &'static str,
    },

    /// Columns a command needs are absent (all of them listed at once). A sparse column that is
    /// empty in every row counts as absent.
    #[error("{}: missing column(s): {}", .file.display(), .names.join(", "))]
    MissingColumns {
        /// The file (or [`IN_MEMORY`]).
        file: PathBuf,
        /// The missing column names, in the order they were asked for.
        names: Vec<String>,
    },

    /// A cell that is neither empty nor a number.
    #[error(
        "{}: row {row} (line {}), column {column}: {text:?} is not a number",
        .file.display(),
        .row + 1
    )]
    NonNumeric {
        /// The file.
        file: PathBuf,
        /// 1-based data row.
        row: usize,
        /// Column name.
        column: String,
        /// The cell text.
        text: String,
    },

    /// An empty, NaN or infinite value where a finite one is needed (`time_s`, or a dense
    /// column a command needs; sparse columns may be empty but not infinite).
    #[error(
        "{}: row {row} (line {}), column {column}: empty, NaN or infinite value where a finite \
         number is needed",
        .file.display(),
        .row + 1
    )]
    NonFinite {
        /// The file (or [`IN_MEMORY`]).
        file: PathBuf,
        /// 1-based data row.
        row: usize,
        /// Column name.
        column: String,
    },

    /// `time_s` is not strictly increasing (or repeats) at `row`.
    #[error(
        "{}: row {row} (line {}), column time_s: time {time_s} s does not increase on the \
         previous row's {previous_s} s (time must be strictly increasing)",
        .file.display(),
        .row + 1
    )]
    TimeNotIncreasing {
        /// The file (or [`IN_MEMORY`]).
        file: PathBuf,
        /// 1-based data row of the offending sample.
        row: usize,
        /// Time on the previous row, s.
        previous_s: f64,
        /// Time on this row, s.
        time_s: f64,
    },

    /// A value that cannot be physical in the column's stated unit.
    #[error(
        "{}: row {row} (line {}), column {column}: value {value} is beyond the physical limit \
         {limit}: {hint}",
        .file.display(),
        .row + 1
    )]
    PhysicalRange {
        /// The file (or [`IN_MEMORY`]).
        file: PathBuf,
        /// 1-based data row.
        row: usize,
        /// Column name.
        column: String,
        /// The offending value, in the column's unit.
        value: f64,
        /// The limit it crosses, in the column's unit.
        limit: f64,
        /// A guess at the cause, e.g. "degrees written where radians belong?".
        hint: &'static str,
    },

    /// The log is shorter than a command needs.
    #[error(
        "{}: {command} needs at least {needed_s} s of data, the log spans {duration_s} s",
        .file.display()
    )]
    TooShort {
        /// The file (or [`IN_MEMORY`]).
        file: PathBuf,
        /// The command that asked.
        command: String,
        /// The duration it needs, s.
        needed_s: f64,
        /// The log's duration (last minus first time), s.
        duration_s: f64,
    },

    /// A column pushed into a log has a different length than its time base.
    #[error(
        "{}: column {column} has {found} values, the time base has {expected}",
        .file.display()
    )]
    LengthMismatch {
        /// The file (or [`IN_MEMORY`]).
        file: PathBuf,
        /// Column name.
        column: String,
        /// Length of `time_s`.
        expected: usize,
        /// Length of the column.
        found: usize,
    },

    /// A Parquet column has a type that is not a number.
    #[error(
        "{}: column {column} has type {found}; flight-log-v1 columns are float64",
        .file.display()
    )]
    WrongType {
        /// The file.
        file: PathBuf,
        /// Column name.
        column: String,
        /// The type found, as polars names it.
        found: String,
    },

    /// The sidecar `NAME.meta.json` exists but is not valid JSON of the expected shape.
    #[error("{}: malformed sidecar: {source}", .file.display())]
    Sidecar {
        /// The sidecar's path.
        file: PathBuf,
        /// The JSON error.
        #[source]
        source: serde_json::Error,
    },

    /// A column-mapping file is not valid JSON of the expected shape.
    #[error("{}: malformed column mapping: {source}", .file.display())]
    MappingParse {
        /// The mapping file.
        file: PathBuf,
        /// The JSON error.
        #[source]
        source: serde_json::Error,
    },

    /// A column mapping is inconsistent (unknown target, repeated target, bad scale).
    #[error("{}: column mapping, target {target:?}: {reason}", .file.display())]
    MappingInvalid {
        /// The mapping file (or the log being read with it).
        file: PathBuf,
        /// The offending target column.
        target: String,
        /// What is wrong.
        reason: String,
    },

    /// A column mapping names source columns that the file does not have (all listed at once).
    #[error(
        "{}: the column mapping names source column(s) not in the file: {}",
        .file.display(),
        .names.join(", ")
    )]
    MappingSourceMissing {
        /// The log file.
        file: PathBuf,
        /// The missing source column names.
        names: Vec<String>,
    },

    /// [`crate::FlightLog::slice_time`] found no row in the interval.
    #[error("{}: no rows with {t0_s} s <= time_s <= {t1_s} s", .file.display())]
    EmptySlice {
        /// The file (or [`IN_MEMORY`]).
        file: PathBuf,
        /// Start of the interval, s.
        t0_s: f64,
        /// End of the interval, s.
        t1_s: f64,
    },
}

impl FlightLogError {
    /// The file the error is about.
    pub fn file(&self) -> &Path {
        use FlightLogError as E;
        match self {
            E::Io { file, .. }
            | E::Polars { file, .. }
            | E::Corrupt { file, .. }
            | E::UnsupportedExtension { file }
            | E::CompressedOutput { file }
            | E::EmptyFile { file }
            | E::NoRows { file }
            | E::NotText { file, .. }
            | E::WrongDelimiter { file, .. }
            | E::RaggedRow { file, .. }
            | E::DuplicateColumn { file, .. }
            | E::InvalidColumnName { file, .. }
            | E::MissingColumns { file, .. }
            | E::NonNumeric { file, .. }
            | E::NonFinite { file, .. }
            | E::TimeNotIncreasing { file, .. }
            | E::PhysicalRange { file, .. }
            | E::TooShort { file, .. }
            | E::LengthMismatch { file, .. }
            | E::WrongType { file, .. }
            | E::Sidecar { file, .. }
            | E::MappingParse { file, .. }
            | E::MappingInvalid { file, .. }
            | E::MappingSourceMissing { file, .. }
            | E::EmptySlice { file, .. } => file,
        }
    }

    /// The 1-based data row the error is about, for cell errors.
    pub fn row(&self) -> Option<usize> {
        use FlightLogError as E;
        match self {
            E::RaggedRow { row, .. }
            | E::NonNumeric { row, .. }
            | E::NonFinite { row, .. }
            | E::TimeNotIncreasing { row, .. }
            | E::PhysicalRange { row, .. } => Some(*row),
            _ => None,
        }
    }

    /// The column the error is about, for errors about one column.
    pub fn column(&self) -> Option<&str> {
        use FlightLogError as E;
        match self {
            E::DuplicateColumn { column, .. }
            | E::InvalidColumnName { column, .. }
            | E::NonNumeric { column, .. }
            | E::NonFinite { column, .. }
            | E::PhysicalRange { column, .. }
            | E::LengthMismatch { column, .. }
            | E::WrongType { column, .. } => Some(column),
            E::TimeNotIncreasing { .. } => Some(crate::columns::TIME_S),
            _ => None,
        }
    }
}

/// Shorthand for an [`FlightLogError::Io`].
pub(crate) fn io_err(file: &Path, action: &'static str, source: std::io::Error) -> FlightLogError {
    FlightLogError::Io {
        file: file.to_path_buf(),
        action,
        source,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cell_errors_say_row_and_line() {
        let e = FlightLogError::NonNumeric {
            file: PathBuf::from("f.csv"),
            row: 7,
            column: "gyro_x_radps".into(),
            text: "abc".into(),
        };
        let s = e.to_string();
        assert!(s.contains("f.csv"), "{s}");
        assert!(s.contains("row 7 (line 8)"), "{s}");
        assert!(s.contains("gyro_x_radps"), "{s}");
        assert_eq!(e.row(), Some(7));
        assert_eq!(e.column(), Some("gyro_x_radps"));
        assert_eq!(e.file(), Path::new("f.csv"));
    }

    #[test]
    fn ragged_row_mentions_truncation_only_when_short() {
        let short = FlightLogError::RaggedRow {
            file: PathBuf::from("f.csv"),
            row: 3,
            expected: 4,
            found: 2,
        };
        assert!(short.to_string().contains("truncated"));
        let long = FlightLogError::RaggedRow {
            file: PathBuf::from("f.csv"),
            row: 3,
            expected: 4,
            found: 5,
        };
        assert!(!long.to_string().contains("truncated"));
    }
}
