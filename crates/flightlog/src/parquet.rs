//! Parquet: float64 columns, null = empty cell.

use std::fs::File;
use std::io::BufReader;
use std::path::{Path, PathBuf};

use polars::prelude::{
    Column, DataFrame, DataType, ParquetCompression, ParquetReader, ParquetWriter, PlSmallStr,
    PolarsError, SerReader,
};

use crate::atomic::write_file_atomic;
use crate::csv::RawTable;
use crate::error::{FlightLogError, io_err};
use crate::log::FlightLog;
use crate::parquet_sizes::FileSource;

/// Rows per Parquet row group that [`write`] makes: reading a chunk of rows decodes the row
/// groups it overlaps, so this bounds what a streaming read holds (16384 rows of 45 float64
/// columns are 6 MB).
pub(crate) const ROW_GROUP_ROWS: usize = 16_384;

/// A Parquet file read a number of rows at a time (polars decodes the row groups a chunk
/// overlaps, from the file, not from a copy of it in memory). Float64 columns are taken as
/// they are, other float and integer columns are cast to float64, nulls become `NaN`; any
/// other type is a [`FlightLogError::WrongType`].
pub(crate) struct ParquetRows {
    file: PathBuf,
    names: Vec<String>,
    rows: usize,
    next: usize,
}

fn polars_err(file: &Path, action: &'static str) -> impl Fn(PolarsError) -> FlightLogError {
    move |source: PolarsError| FlightLogError::Polars {
        file: file.to_path_buf(),
        action,
        source,
    }
}

impl ParquetRows {
    /// Opens `file`: checks its declared sizes (see `parquet_sizes`) and reads its schema.
    pub(crate) fn open(file: &Path) -> Result<Self, FlightLogError> {
        let open = || File::open(file).map_err(|e| io_err(file, "reading", e));
        let handle = open()?;
        let len = handle
            .metadata()
            .map_err(|e| io_err(file, "reading", e))?
            .len();
        if len == 0 {
            return Err(FlightLogError::EmptyFile {
                file: file.to_path_buf(),
            });
        }
        // The sizes the footer and the page headers declare are checked against the file
        // before polars reserves memory for them (bad ones aborted the process; see
        // `parquet_sizes`).
        crate::parquet_sizes::check_source(&mut FileSource::new(BufReader::new(handle), len))
            .map_err(|detail| FlightLogError::Corrupt {
                file: file.to_path_buf(),
                action: "checking the Parquet declared sizes",
                detail,
            })?;
        let handle = open()?;
        let (names, rows) = crate::panic_guard::guarded(file, "reading Parquet", || {
            let mut reader = ParquetReader::new(handle);
            let schema = reader
                .schema()
                .map_err(polars_err(file, "reading the Parquet schema"))?;
            let rows = reader
                .num_rows()
                .map_err(polars_err(file, "reading the Parquet row count"))?;
            let names: Vec<String> = schema.iter_names().map(ToString::to_string).collect();
            Ok((names, rows))
        })?;
        if names.is_empty() {
            return Err(FlightLogError::EmptyFile {
                file: file.to_path_buf(),
            });
        }
        Ok(Self {
            file: file.to_path_buf(),
            names,
            rows,
            next: 0,
        })
    }

    /// The file's column names.
    pub(crate) fn names(&self) -> &[String] {
        &self.names
    }

    /// Up to `max_rows` more rows, or `None` at the end of the file.
    pub(crate) fn next_rows(
        &mut self,
        max_rows: usize,
    ) -> Result<Option<RawTable>, FlightLogError> {
        if self.next >= self.rows {
            return Ok(None);
        }
        let file = self.file.as_path();
        let n = max_rows.min(self.rows - self.next);
        let handle = File::open(file).map_err(|e| io_err(file, "reading", e))?;
        let offset = self.next;
        let df = crate::panic_guard::guarded(file, "reading Parquet", || {
            ParquetReader::new(handle)
                .with_slice(Some((offset, n)))
                .finish()
                .map_err(polars_err(file, "reading Parquet"))
        })?;
        if df.height() == 0 {
            self.next = self.rows;
            return Ok(None);
        }
        self.next += df.height();
        frame_to_raw(file, df).map(Some)
    }
}

/// A frame's columns as float64 vectors, each polars column dropped once copied, so that the
/// frame and the copy are not both held whole.
fn frame_to_raw(file: &Path, df: DataFrame) -> Result<RawTable, FlightLogError> {
    let mut names = Vec::with_capacity(df.width());
    let mut columns = Vec::with_capacity(df.width());
    for col in df.into_columns() {
        let col = &col;
        let name = col.name().to_string();
        let dtype = col.dtype();
        let values = if dtype.is_null() {
            vec![f64::NAN; col.len()]
        } else if dtype.is_float() || dtype.is_integer() {
            let cast;
            let col = if *dtype == DataType::Float64 {
                col
            } else {
                cast = col
                    .cast(&DataType::Float64)
                    .map_err(polars_err(file, "casting Parquet column to float64"))?;
                &cast
            };
            col.f64()
                .map_err(polars_err(file, "reading Parquet column as float64"))?
                .iter()
                .map(|v| v.unwrap_or(f64::NAN))
                .collect()
        } else {
            return Err(FlightLogError::WrongType {
                file: file.to_path_buf(),
                column: name,
                found: dtype.to_string(),
            });
        };
        names.push(name);
        columns.push(values);
    }
    Ok(RawTable { names, columns })
}

/// The log as a polars frame: one float64 column per log column, `NaN` as null.
fn to_frame(log: &FlightLog, file: &Path) -> Result<DataFrame, FlightLogError> {
    let cols: Vec<Column> = log
        .raw_columns()
        .map(|(name, values)| {
            let opt: Vec<Option<f64>> = values
                .iter()
                .map(|v| if v.is_nan() { None } else { Some(*v) })
                .collect();
            Column::new(PlSmallStr::from_str(name), opt)
        })
        .collect();
    DataFrame::new(log.len(), cols).map_err(|source| FlightLogError::Polars {
        file: file.to_path_buf(),
        action: "building the frame to write",
        source,
    })
}

/// Writes a log as Parquet (zstd), atomically.
pub(crate) fn write(log: &FlightLog, file: &Path) -> Result<(), FlightLogError> {
    let mut df = to_frame(log, file)?;
    write_file_atomic(file, |f| {
        ParquetWriter::new(f)
            .with_compression(ParquetCompression::Zstd(None))
            .with_row_group_size(Some(ROW_GROUP_ROWS))
            .finish(&mut df)
            .map(|_| ())
            .map_err(std::io::Error::other)
    })
}
