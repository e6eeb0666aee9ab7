//! `read`, `read_mapped`, `write`: dispatch on the file extension, sidecar handling.

use std::path::{Path, PathBuf};

use crate::csv::{self, Compression, CsvRows, RawTable};
use crate::error::FlightLogError;
use crate::log::FlightLog;
use crate::mapping::ColumnMapping;
use crate::meta::{Meta, read_sidecar, write_sidecar};
use crate::parquet::{self, ParquetRows};

/// The storage formats of flight-log-v1: CSV (read also gzip- or zstd-compressed, as logs
/// are often kept) and Parquet.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Format {
    Csv(Compression),
    Parquet,
}

/// The file name's format, by its (case-insensitive) ending: `.csv`, `.csv.gz`, `.csv.zst`
/// (or `.csv.zstd`), `.parquet`.
fn format_of(path: &Path) -> Result<Format, FlightLogError> {
    let name = path
        .file_name()
        .and_then(|n| n.to_str())
        .map(str::to_ascii_lowercase)
        .unwrap_or_default();
    let stem_nonempty = |suffix: &str| name.len() > suffix.len() && name.ends_with(suffix);
    if stem_nonempty(".csv") {
        Ok(Format::Csv(Compression::None))
    } else if stem_nonempty(".csv.gz") {
        Ok(Format::Csv(Compression::Gzip))
    } else if stem_nonempty(".csv.zst") || stem_nonempty(".csv.zstd") {
        Ok(Format::Csv(Compression::Zstd))
    } else if stem_nonempty(".parquet") {
        Ok(Format::Parquet)
    } else {
        Err(FlightLogError::UnsupportedExtension {
            file: path.to_path_buf(),
        })
    }
}

/// The whole table of a file, CSV or Parquet by extension (all layout and cell checks, none
/// on time).
fn read_raw(path: &Path) -> Result<RawTable, FlightLogError> {
    Rows::open(path)?
        .next_rows(usize::MAX)?
        .ok_or_else(|| FlightLogError::NoRows {
            file: path.to_path_buf(),
        })
}

fn finish(path: &Path, raw: RawTable) -> Result<FlightLog, FlightLogError> {
    let mut log = FlightLog::from_columns(path, raw.names, raw.columns)?;
    if let Some(meta) = read_sidecar(path)? {
        log.set_meta(meta);
    }
    Ok(log)
}

/// Reads a flight log, `.csv` (or `.csv.gz`, `.csv.zst`) or `.parquet` by extension, and its
/// sidecar `NAME.meta.json` if there is one.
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

/// A flight log read a chunk of rows at a time, so that a command that streams (the
/// estimator) holds one chunk, not the flight.
///
/// Each chunk is a [`FlightLog`] with the file's checks on its rows (layout, cells, time
/// strictly increasing across chunks too) and errors that number rows in the file
/// ([`FlightLog::first_row`]); [`FlightLog::require`] on a chunk checks that chunk's values.
/// What only the whole file can tell is left to the end: the duration
/// ([`LogChunks::with_min_duration`]), and whether a sparse column is empty in every row (a
/// chunk keeps such a column; the estimator refuses a GPS or input column that never had a
/// sample when its run ends).
#[derive(Debug)]
pub struct LogChunks {
    file: PathBuf,
    rows: Rows,
    names: Vec<String>,
    meta: Option<Meta>,
    rows_per_chunk: usize,
    next_row: usize,
    first_time_s: Option<f64>,
    last_time_s: Option<f64>,
    failed: bool,
    /// Shortest duration accepted, checked at the end of the file, with the command.
    min_duration: Option<(f64, String)>,
}

enum Rows {
    Csv(CsvRows),
    Parquet(ParquetRows),
}

impl Rows {
    /// Opens `path`, CSV or Parquet by extension, and reads its header (or schema).
    fn open(path: &Path) -> Result<Self, FlightLogError> {
        Ok(match format_of(path)? {
            Format::Csv(compression) => Self::Csv(CsvRows::open(path, compression)?),
            Format::Parquet => Self::Parquet(ParquetRows::open(path)?),
        })
    }

    /// The column names, in file order.
    fn names(&self) -> &[String] {
        match self {
            Self::Csv(r) => r.names(),
            Self::Parquet(r) => r.names(),
        }
    }

    /// Up to `max_rows` more rows, or `None` at the end of the file.
    fn next_rows(&mut self, max_rows: usize) -> Result<Option<RawTable>, FlightLogError> {
        match self {
            Self::Csv(r) => r.next_rows(max_rows),
            Self::Parquet(r) => r.next_rows(max_rows),
        }
    }
}

impl std::fmt::Debug for Rows {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Self::Csv(_) => "Csv",
            Self::Parquet(_) => "Parquet",
        })
    }
}

impl LogChunks {
    /// Opens a flight log (`.csv` or `.parquet` by extension) and its sidecar, to be read
    /// `rows_per_chunk` rows at a time (at least one).
    ///
    /// # Errors
    /// As [`read`], for the header (or schema) and the sidecar; the rows' errors come with
    /// the chunks.
    pub fn open(path: &Path, rows_per_chunk: usize) -> Result<Self, FlightLogError> {
        let rows = Rows::open(path)?;
        let names = rows.names().to_vec();
        Ok(Self {
            file: path.to_path_buf(),
            rows,
            names,
            meta: read_sidecar(path)?,
            rows_per_chunk: rows_per_chunk.max(1),
            next_row: 0,
            first_time_s: None,
            last_time_s: None,
            failed: false,
            min_duration: None,
        })
    }

    /// Refuses, at the end of the file, a flight shorter than `seconds` (what
    /// [`FlightLog::require_min_duration`] says of a whole log) for `command`.
    #[must_use]
    pub fn with_min_duration(mut self, seconds: f64, command: &str) -> Self {
        self.min_duration = Some((seconds, command.to_owned()));
        self
    }

    /// The file.
    pub fn source(&self) -> &Path {
        &self.file
    }

    /// The sidecar metadata, if there is a sidecar.
    pub fn meta(&self) -> Option<&Meta> {
        self.meta.as_ref()
    }

    /// The column names, in file order.
    pub fn column_names(&self) -> &[String] {
        &self.names
    }

    /// Checks that every one of `names` is a column of the file, naming all missing ones at
    /// once (the header's answer).
    ///
    /// # Errors
    /// [`FlightLogError::MissingColumns`].
    pub fn require_names(&self, names: &[&str]) -> Result<(), FlightLogError> {
        let mut missing: Vec<String> = Vec::new();
        for name in names {
            if !self.names.iter().any(|n| n == name) && !missing.iter().any(|m| m == name) {
                missing.push((*name).to_owned());
            }
        }
        if missing.is_empty() {
            Ok(())
        } else {
            Err(FlightLogError::MissingColumns {
                file: self.file.clone(),
                names: missing,
            })
        }
    }

    /// The next chunk of rows, `None` at the end of the file (and after an error).
    ///
    /// # Errors
    /// As [`read`], naming the file's row.
    pub fn next_chunk(&mut self) -> Result<Option<FlightLog>, FlightLogError> {
        if self.failed {
            return Ok(None);
        }
        let chunk = self.read_chunk();
        self.failed = chunk.is_err();
        chunk
    }

    fn read_chunk(&mut self) -> Result<Option<FlightLog>, FlightLogError> {
        let raw = self.rows.next_rows(self.rows_per_chunk)?;
        let Some(raw) = raw else {
            if self.next_row == 0 {
                return Err(FlightLogError::NoRows {
                    file: self.file.clone(),
                });
            }
            if let Some((needed_s, command)) = self.min_duration.take() {
                let duration_s = self.duration_s();
                if duration_s < needed_s || needed_s.is_nan() {
                    return Err(FlightLogError::TooShort {
                        file: self.file.clone(),
                        command,
                        needed_s,
                        duration_s,
                    });
                }
            }
            return Ok(None);
        };
        let log = FlightLog::from_chunk(
            &self.file,
            raw.names,
            raw.columns,
            Some((self.next_row, self.last_time_s)),
        )?;
        let t = log.time_s();
        self.first_time_s.get_or_insert(t[0]);
        self.last_time_s = Some(t[t.len() - 1]);
        self.next_row += log.len();
        Ok(Some(log))
    }

    /// Rows read so far.
    pub fn rows_read(&self) -> usize {
        self.next_row
    }

    /// Last minus first time of the rows read so far \[s\] (0 before two rows).
    pub fn duration_s(&self) -> f64 {
        match (self.first_time_s, self.last_time_s) {
            (Some(a), Some(b)) => b - a,
            _ => 0.0,
        }
    }
}

impl Iterator for LogChunks {
    type Item = Result<FlightLog, FlightLogError>;

    fn next(&mut self) -> Option<Self::Item> {
        self.next_chunk().transpose()
    }
}

/// Writes a log, `.csv` or `.parquet` by extension (compressed CSV is read, not written),
/// atomically (see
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
        Format::Csv(Compression::None) => csv::write(log, path)?,
        Format::Csv(_) => {
            return Err(FlightLogError::CompressedOutput {
                file: path.to_path_buf(),
            });
        }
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
        let csv = Some(Format::Csv(Compression::None));
        assert_eq!(format_of(Path::new("a.csv")).ok(), csv);
        assert_eq!(format_of(Path::new("a.CSV")).ok(), csv);
        assert_eq!(
            format_of(Path::new("a.csv.GZ")).ok(),
            Some(Format::Csv(Compression::Gzip))
        );
        assert_eq!(
            format_of(Path::new("d/a.csv.zst")).ok(),
            Some(Format::Csv(Compression::Zstd))
        );
        assert!(format_of(Path::new("a.gz")).is_err());
        assert!(format_of(Path::new(".csv.gz")).is_err());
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

    /// A gzip and a zstd copy of a CSV read to the same log, sidecar included, whole and in
    /// chunks; a corrupt stream is an error naming the file, not a panic or a short log.
    #[test]
    fn compressed_csv_reads_as_the_plain_file() {
        use std::io::Write as _;
        let dir = std::env::temp_dir().join(format!("aerofit-flightlog-gz-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("temp dir");
        let mut text = String::from("time_s,elevator_rad,rpm\n");
        for k in 0..500 {
            let rpm = if k % 10 == 0 {
                format!("{}", 2000 + k)
            } else {
                String::new()
            };
            text += &format!(
                "{},{},{rpm}\n",
                f64::from(k) * 0.02,
                0.001 * f64::from(k % 7)
            );
        }
        let plain = dir.join("f.csv");
        std::fs::write(&plain, &text).expect("write");
        std::fs::write(dir.join("f.meta.json"), r#"{"aircraft": "x"}"#).expect("write");
        let gz = dir.join("f.csv.gz");
        let mut enc = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::default());
        enc.write_all(text.as_bytes()).expect("gzip");
        std::fs::write(&gz, enc.finish().expect("gzip")).expect("write");
        let zst = dir.join("f.csv.zst");
        std::fs::write(&zst, zstd::encode_all(text.as_bytes(), 3).expect("zstd")).expect("write");

        let want = read(&plain).expect("plain");
        for path in [&gz, &zst] {
            let got = read(path).expect("compressed");
            assert_eq!(got.len(), 500);
            assert_eq!(got.column_names(), want.column_names());
            for name in want.column_names() {
                let (a, b) = (
                    want.column(name).expect("col"),
                    got.column(name).expect("col"),
                );
                assert!(
                    a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits()),
                    "{name}"
                );
            }
            assert_eq!(got.meta().and_then(|m| m.aircraft.as_deref()), Some("x"));
            let rows: usize = LogChunks::open(path, 64)
                .expect("opens")
                .map(|c| c.expect("chunk").len())
                .sum();
            assert_eq!(rows, 500);
        }
        // Cut the gzip stream short: an error naming the file.
        let bytes = std::fs::read(&gz).expect("read");
        let cut = dir.join("cut.csv.gz");
        std::fs::write(&cut, &bytes[..bytes.len() / 2]).expect("write");
        let err = read(&cut).expect_err("a truncated stream is refused");
        assert!(err.to_string().contains("cut.csv.gz"), "{err}");
        // And compressed CSV is not an output.
        assert!(matches!(
            write(&want, &dir.join("out.csv.gz")),
            Err(FlightLogError::CompressedOutput { .. })
        ));
        std::fs::remove_dir_all(&dir).ok();
    }
}
