//! Parquet: float64 columns, null = empty cell.

use std::io::Cursor;
use std::path::Path;

use polars::prelude::{
    Column, DataFrame, DataType, ParquetCompression, ParquetReader, ParquetWriter, PlSmallStr,
    PolarsError, SerReader,
};

use crate::atomic::write_file_atomic;
use crate::csv::RawTable;
use crate::error::{FlightLogError, io_err};
use crate::log::FlightLog;

/// Reads a Parquet file into a [`RawTable`]. Float64 columns are taken as they are, other
/// float and integer columns are cast to float64, nulls become `NaN`; any other type is a
/// [`FlightLogError::WrongType`].
pub(crate) fn read_raw(file: &Path) -> Result<RawTable, FlightLogError> {
    let bytes = std::fs::read(file).map_err(|e| io_err(file, "reading", e))?;
    if bytes.is_empty() {
        return Err(FlightLogError::EmptyFile {
            file: file.to_path_buf(),
        });
    }
    let polars_err = |action: &'static str| {
        move |source: PolarsError| FlightLogError::Polars {
            file: file.to_path_buf(),
            action,
            source,
        }
    };
    // The sizes the footer and the page headers declare are checked against the file
    // before polars reserves memory for them (bad ones aborted the process; see
    // `parquet_sizes`).
    crate::parquet_sizes::check(&bytes).map_err(|detail| FlightLogError::Corrupt {
        file: file.to_path_buf(),
        action: "checking the Parquet declared sizes",
        detail,
    })?;
    let df = crate::panic_guard::guarded(file, "reading Parquet", || {
        ParquetReader::new(Cursor::new(bytes))
            .finish()
            .map_err(polars_err("reading Parquet"))
    })?;
    if df.width() == 0 {
        return Err(FlightLogError::EmptyFile {
            file: file.to_path_buf(),
        });
    }
    if df.height() == 0 {
        return Err(FlightLogError::NoRows {
            file: file.to_path_buf(),
        });
    }
    let mut names = Vec::with_capacity(df.width());
    let mut columns = Vec::with_capacity(df.width());
    // Column by column, each polars column dropped once copied, so that the frame and the
    // copy are not both held whole.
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
                    .map_err(polars_err("casting Parquet column to float64"))?;
                &cast
            };
            col.f64()
                .map_err(polars_err("reading Parquet column as float64"))?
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
            .finish(&mut df)
            .map(|_| ())
            .map_err(std::io::Error::other)
    })
}
