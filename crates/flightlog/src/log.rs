//! The in-memory flight log: named `f64` columns over a strictly increasing time base.

use std::path::{Path, PathBuf};

use crate::columns::{self, TIME_S};
use crate::error::{FlightLogError, IN_MEMORY};
use crate::meta::Meta;

/// A flight log in memory: ordered columns of `f64`, `time_s` first.
///
/// A missing value (an empty CSV cell, a Parquet null) is `NaN`. The log optionally remembers
/// the file it was read from (used in error messages) and its sidecar [`Meta`].
///
/// Invariants, kept by every constructor: `time_s` is non-empty, finite and strictly increasing,
/// every column has the same length, and names are unique and non-empty.
///
/// A log can also be one chunk of a longer file, as [`crate::LogChunks`] reads it: then its
/// errors number rows in the file ([`FlightLog::first_row`]), and a sparse column empty in
/// every row of the chunk is still present (the file may have samples elsewhere).
#[derive(Clone, Debug)]
pub struct FlightLog {
    names: Vec<String>,
    columns: Vec<Vec<f64>>,
    source: Option<PathBuf>,
    meta: Option<Meta>,
    /// 0-based row of the file this log's first row is.
    first_row: usize,
    /// Whether this is a chunk of a longer file.
    chunk: bool,
}

/// The samples of one column at the rows where it is not empty (a sparse column's real samples).
#[derive(Clone, Debug, PartialEq)]
pub struct SparseSeries {
    /// Sample times, s (the log's `time_s` at those rows).
    pub time_s: Vec<f64>,
    /// The values, in the column's unit.
    pub values: Vec<f64>,
    /// The 0-based row index of each sample in the log.
    pub row: Vec<usize>,
}

/// How [`FlightLog::resample`] fills the rows between a sparse column's samples.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Resample {
    /// Zero-order hold of the last sample; before the first sample, hold the first.
    Hold,
    /// Linear interpolation between samples; constant extrapolation before the first and after
    /// the last sample.
    Linear,
}

/// Checks a time base: non-empty, finite, strictly increasing, and after `previous_s` (the
/// last time of the file's rows before these). `file` labels the errors; the rows are the
/// file's from 0-based `first_row` on.
pub(crate) fn check_time(
    file: &Path,
    time_s: &[f64],
    first_row: usize,
    previous_s: Option<f64>,
) -> Result<(), FlightLogError> {
    if time_s.is_empty() {
        return Err(FlightLogError::NoRows {
            file: file.to_path_buf(),
        });
    }
    let mut previous = previous_s;
    for (i, &t) in time_s.iter().enumerate() {
        if !t.is_finite() {
            return Err(FlightLogError::NonFinite {
                file: file.to_path_buf(),
                row: first_row + i + 1,
                column: TIME_S.to_string(),
            });
        }
        if let Some(before) = previous
            && t <= before
        {
            return Err(FlightLogError::TimeNotIncreasing {
                file: file.to_path_buf(),
                row: first_row + i + 1,
                previous_s: before,
                time_s: t,
            });
        }
        previous = Some(t);
    }
    Ok(())
}

impl FlightLog {
    /// A log with only its time base.
    ///
    /// # Errors
    /// [`FlightLogError::NoRows`] if `time_s` is empty, [`FlightLogError::NonFinite`] for a NaN
    /// or infinite time, [`FlightLogError::TimeNotIncreasing`] where time does not increase.
    pub fn new(time_s: Vec<f64>) -> Result<Self, FlightLogError> {
        check_time(Path::new(IN_MEMORY), &time_s, 0, None)?;
        Ok(Self {
            names: vec![TIME_S.to_string()],
            columns: vec![time_s],
            source: None,
            meta: None,
            first_row: 0,
            chunk: false,
        })
    }

    /// Builds a log from named columns read from `file`; `time_s` is moved first.
    pub(crate) fn from_columns(
        file: &Path,
        names: Vec<String>,
        columns: Vec<Vec<f64>>,
    ) -> Result<Self, FlightLogError> {
        Self::from_chunk(file, names, columns, None)
    }

    /// As [`FlightLog::from_columns`], for rows of `file` that are one chunk of it: `chunk`
    /// gives the file's 0-based row of the first one and the time of the row before it.
    pub(crate) fn from_chunk(
        file: &Path,
        names: Vec<String>,
        columns: Vec<Vec<f64>>,
        chunk: Option<(usize, Option<f64>)>,
    ) -> Result<Self, FlightLogError> {
        let (first_row, previous_s) = chunk.unwrap_or((0, None));
        let Some(i_time) = names.iter().position(|n| n == TIME_S) else {
            return Err(FlightLogError::MissingColumns {
                file: file.to_path_buf(),
                names: vec![TIME_S.to_string()],
            });
        };
        let mut names = names;
        let mut columns = columns;
        let time_name = names.remove(i_time);
        let time = columns.remove(i_time);
        check_time(file, &time, first_row, previous_s)?;
        let mut log = Self {
            names: vec![time_name],
            columns: vec![time],
            source: Some(file.to_path_buf()),
            meta: None,
            first_row,
            chunk: chunk.is_some(),
        };
        for (name, values) in names.into_iter().zip(columns) {
            log.push_column(&name, values)?;
        }
        Ok(log)
    }

    /// The file's 0-based row of this log's first row: 0 for a whole log, where the chunk
    /// starts for one chunk of a file ([`crate::LogChunks`]).
    pub fn first_row(&self) -> usize {
        self.first_row
    }

    /// The 1-based row of the file that row `i` of this log is, as errors number rows.
    pub(crate) fn file_row(&self, i: usize) -> usize {
        self.first_row + i + 1
    }

    /// The path used to label errors: the source file, or [`IN_MEMORY`].
    pub(crate) fn file_label(&self) -> PathBuf {
        self.source
            .clone()
            .unwrap_or_else(|| PathBuf::from(IN_MEMORY))
    }

    /// Number of rows.
    pub fn len(&self) -> usize {
        self.columns[0].len()
    }

    /// Always `false`: a log has at least one row. Provided for API symmetry with `len`.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The time base, s.
    pub fn time_s(&self) -> &[f64] {
        &self.columns[0]
    }

    /// Appends a column (`NaN` = empty cell).
    ///
    /// # Errors
    /// [`FlightLogError::LengthMismatch`] if `values` is not as long as the time base,
    /// [`FlightLogError::DuplicateColumn`] if the name exists (including `time_s`),
    /// [`FlightLogError::InvalidColumnName`] for an empty name.
    pub fn push_column(&mut self, name: &str, values: Vec<f64>) -> Result<(), FlightLogError> {
        if name.is_empty() {
            return Err(FlightLogError::InvalidColumnName {
                file: self.file_label(),
                column: name.to_string(),
                reason: "column names must not be empty",
            });
        }
        if self.names.iter().any(|n| n == name) {
            return Err(FlightLogError::DuplicateColumn {
                file: self.file_label(),
                column: name.to_string(),
            });
        }
        self.check_length(name, &values)?;
        self.names.push(name.to_string());
        self.columns.push(values);
        Ok(())
    }

    /// Replaces a column's values (a corrected reading of the same quantity).
    ///
    /// # Errors
    /// [`FlightLogError::MissingColumns`] if the column is absent (or `time_s`),
    /// [`FlightLogError::LengthMismatch`] if `values` is not as long as the time base.
    pub fn replace_column(&mut self, name: &str, values: Vec<f64>) -> Result<(), FlightLogError> {
        let Some(i) = self.index(name).filter(|&i| i > 0) else {
            return Err(FlightLogError::MissingColumns {
                file: self.file_label(),
                names: vec![name.to_owned()],
            });
        };
        self.check_length(name, &values)?;
        self.columns[i] = values;
        Ok(())
    }

    /// Removes a column and returns its values (`None` if it is absent, or for `time_s`,
    /// which a log cannot be without). What a flight with a sensor removed looks like: a
    /// beta vane that was never fitted, or a reading the user does not trust.
    pub fn remove_column(&mut self, name: &str) -> Option<Vec<f64>> {
        let i = self.index(name).filter(|&i| i > 0)?;
        self.names.remove(i);
        Some(self.columns.remove(i))
    }

    /// [`FlightLogError::LengthMismatch`] unless `values` is as long as the time base.
    fn check_length(&self, name: &str, values: &[f64]) -> Result<(), FlightLogError> {
        if values.len() == self.len() {
            return Ok(());
        }
        Err(FlightLogError::LengthMismatch {
            file: self.file_label(),
            column: name.to_string(),
            expected: self.len(),
            found: values.len(),
        })
    }

    fn index(&self, name: &str) -> Option<usize> {
        self.names.iter().position(|n| n == name)
    }

    /// The column's values, or `None` if it is absent, or if it is a sparse column
    /// ([`columns::is_sparse`]) that is empty in every row (the spec counts that as absent;
    /// not in a chunk of a longer file, whose other rows may have samples: there the reader of
    /// the chunks tells an all-empty column at the end of the file).
    pub fn column(&self, name: &str) -> Option<&[f64]> {
        let values = &self.columns[self.index(name)?];
        if !self.chunk && columns::is_sparse(name) && values.iter().all(|v| v.is_nan()) {
            return None;
        }
        Some(values)
    }

    /// Whether [`column`](Self::column) would return `Some`.
    pub fn has(&self, name: &str) -> bool {
        self.column(name).is_some()
    }

    /// All stored column names in order, `time_s` first (including sparse columns that are
    /// empty in every row, which [`has`](Self::has) reports as absent).
    pub fn column_names(&self) -> Vec<&str> {
        self.names.iter().map(String::as_str).collect()
    }

    /// The stored values of a column even when it is an all-empty sparse column.
    pub(crate) fn raw_columns(&self) -> impl Iterator<Item = (&str, &[f64])> {
        self.names
            .iter()
            .map(String::as_str)
            .zip(self.columns.iter().map(Vec::as_slice))
    }

    /// The file the log was read from, if any.
    pub fn source(&self) -> Option<&Path> {
        self.source.as_deref()
    }

    /// Sets the file the log is attributed to (used to label errors).
    pub fn set_source(&mut self, p: PathBuf) {
        self.source = Some(p);
    }

    /// The sidecar metadata, if any.
    pub fn meta(&self) -> Option<&Meta> {
        self.meta.as_ref()
    }

    /// Sets the sidecar metadata ([`crate::write`] writes it beside the log).
    pub fn set_meta(&mut self, m: Meta) {
        self.meta = Some(m);
    }

    /// Times, values and row indices of the non-empty cells of a column.
    ///
    /// `None` if the column is absent or has no non-empty cell. Meant for the sparse columns,
    /// but works for any.
    pub fn sparse(&self, name: &str) -> Option<SparseSeries> {
        let values = self.column(name)?;
        let time = self.time_s();
        let mut out = SparseSeries {
            time_s: Vec::new(),
            values: Vec::new(),
            row: Vec::new(),
        };
        for (i, v) in values.iter().enumerate() {
            if !v.is_nan() {
                out.time_s.push(time[i]);
                out.values.push(*v);
                out.row.push(i);
            }
        }
        if out.row.is_empty() { None } else { Some(out) }
    }

    /// A column on the full time base.
    ///
    /// Dense columns (every column not in [`columns::SPARSE`]) are returned as stored. A sparse
    /// column's samples are filled in by `how`: [`Resample::Hold`] holds the last sample (and
    /// the first one before it), [`Resample::Linear`] interpolates linearly between samples
    ///
    /// $$ y(t) = y_j + \frac{t - t_j}{t_{j+1} - t_j} (y_{j+1} - y_j), \quad t_j \le t < t_{j+1} $$
    ///
    /// and holds the end samples outside them.
    ///
    /// # Errors
    /// [`FlightLogError::MissingColumns`] if the column is absent (or an all-empty sparse
    /// column), [`FlightLogError::NonFinite`] if a sparse sample is infinite.
    pub fn resample(&self, name: &str, how: Resample) -> Result<Vec<f64>, FlightLogError> {
        let missing = || FlightLogError::MissingColumns {
            file: self.file_label(),
            names: vec![name.to_string()],
        };
        let values = self.column(name).ok_or_else(missing)?;
        if !columns::is_sparse(name) {
            return Ok(values.to_vec());
        }
        let s = self.sparse(name).ok_or_else(missing)?;
        if let Some(k) = s.values.iter().position(|v| v.is_infinite()) {
            return Err(FlightLogError::NonFinite {
                file: self.file_label(),
                row: self.file_row(s.row[k]),
                column: name.to_string(),
            });
        }
        let n = s.time_s.len();
        let mut out = Vec::with_capacity(self.len());
        // j: index of the last sample with time <= t (0 before the first sample).
        let mut j = 0usize;
        for &t in self.time_s() {
            while j + 1 < n && s.time_s[j + 1] <= t {
                j += 1;
            }
            let y = match how {
                Resample::Hold => s.values[j],
                Resample::Linear => {
                    if t <= s.time_s[0] || j + 1 >= n {
                        s.values[j]
                    } else {
                        let (t0, t1) = (s.time_s[j], s.time_s[j + 1]);
                        let (y0, y1) = (s.values[j], s.values[j + 1]);
                        y0 + (t - t0) / (t1 - t0) * (y1 - y0)
                    }
                }
            };
            out.push(y);
        }
        Ok(out)
    }

    /// The rows with `t0_s <= time_s <= t1_s`, all columns, same source and metadata.
    ///
    /// # Errors
    /// [`FlightLogError::EmptySlice`] if no row is in the interval (including `t0_s > t1_s`
    /// or a NaN bound).
    pub fn slice_time(&self, t0_s: f64, t1_s: f64) -> Result<FlightLog, FlightLogError> {
        let time = self.time_s();
        let start = time.partition_point(|t| *t < t0_s);
        let end = time.partition_point(|t| *t <= t1_s);
        if t0_s.is_nan() || t1_s.is_nan() || start >= end {
            return Err(FlightLogError::EmptySlice {
                file: self.file_label(),
                t0_s,
                t1_s,
            });
        }
        Ok(FlightLog {
            names: self.names.clone(),
            columns: self
                .columns
                .iter()
                .map(|c| c[start..end].to_vec())
                .collect(),
            source: self.source.clone(),
            meta: self.meta.clone(),
            first_row: self.first_row + start,
            chunk: self.chunk,
        })
    }

    /// Median sample interval, s; `NaN` for a one-row log.
    pub fn median_dt_s(&self) -> f64 {
        let mut dt: Vec<f64> = self.time_s().windows(2).map(|w| w[1] - w[0]).collect();
        if dt.is_empty() {
            return f64::NAN;
        }
        dt.sort_unstable_by(f64::total_cmp);
        let m = dt.len() / 2;
        if dt.len() % 2 == 1 {
            dt[m]
        } else {
            0.5 * (dt[m - 1] + dt[m])
        }
    }

    /// Duration from first to last sample, s.
    pub fn duration_s(&self) -> f64 {
        let t = self.time_s();
        t[t.len() - 1] - t[0]
    }
}

#[cfg(test)]
mod tests {
    use approx::assert_abs_diff_eq;

    use super::*;

    /// Interpolation of exactly representable inputs; a few ulps of 1.
    const TOL: f64 = 1e-12;

    fn nan() -> f64 {
        f64::NAN
    }

    #[test]
    fn new_refuses_bad_time() {
        assert!(matches!(
            FlightLog::new(vec![]),
            Err(FlightLogError::NoRows { .. })
        ));
        assert!(matches!(
            FlightLog::new(vec![0.0, f64::NAN]),
            Err(FlightLogError::NonFinite { row: 2, .. })
        ));
        assert!(matches!(
            FlightLog::new(vec![0.0, 1.0, 1.0]),
            Err(FlightLogError::TimeNotIncreasing { row: 3, .. })
        ));
        assert!(matches!(
            FlightLog::new(vec![0.0, 2.0, 1.0]),
            Err(FlightLogError::TimeNotIncreasing { row: 3, .. })
        ));
    }

    #[test]
    fn push_column_checks() {
        let mut log = FlightLog::new(vec![0.0, 1.0]).expect("valid time");
        log.push_column("a", vec![1.0, 2.0]).expect("fits");
        assert!(matches!(
            log.push_column("a", vec![1.0, 2.0]),
            Err(FlightLogError::DuplicateColumn { ref column, .. }) if column == "a"
        ));
        assert!(matches!(
            log.push_column("time_s", vec![1.0, 2.0]),
            Err(FlightLogError::DuplicateColumn { .. })
        ));
        assert!(matches!(
            log.push_column("b", vec![1.0]),
            Err(FlightLogError::LengthMismatch {
                expected: 2,
                found: 1,
                ..
            })
        ));
        assert!(matches!(
            log.push_column("", vec![1.0, 2.0]),
            Err(FlightLogError::InvalidColumnName { .. })
        ));
        assert_eq!(log.column_names(), vec!["time_s", "a"]);
        assert_eq!(log.len(), 2);
        assert!(!log.is_empty());
    }

    #[test]
    fn remove_column_returns_the_values_and_keeps_the_time_base() {
        let mut log = FlightLog::new(vec![0.0, 1.0]).expect("valid time");
        log.push_column("a", vec![1.0, 2.0]).expect("fits");
        log.push_column("b", vec![3.0, 4.0]).expect("fits");
        assert_eq!(log.remove_column("a"), Some(vec![1.0, 2.0]));
        assert_eq!(log.remove_column("a"), None);
        assert_eq!(log.remove_column("time_s"), None);
        assert_eq!(log.column_names(), vec!["time_s", "b"]);
        assert_eq!(log.column("b"), Some(&[3.0, 4.0][..]));
    }

    #[test]
    fn all_empty_sparse_column_is_absent_but_dense_is_not() {
        let mut log = FlightLog::new(vec![0.0, 1.0]).expect("valid time");
        log.push_column(columns::RPM, vec![nan(), nan()])
            .expect("fits");
        log.push_column(columns::THRUST_N, vec![nan(), nan()])
            .expect("fits");
        assert!(!log.has(columns::RPM));
        assert!(log.column(columns::RPM).is_none());
        assert!(log.has(columns::THRUST_N));
        assert!(!log.has("nope"));
        assert_eq!(log.column_names(), vec!["time_s", "rpm", "thrust_n"]);
    }

    fn sparse_log() -> FlightLog {
        // samples at t = 1 (10) and t = 3 (30), rows 1 and 3
        let mut log = FlightLog::new(vec![0.0, 1.0, 2.0, 3.0, 4.0]).expect("valid time");
        log.push_column(columns::RPM, vec![nan(), 10.0, nan(), 30.0, nan()])
            .expect("fits");
        log.push_column(columns::THROTTLE, vec![0.1, 0.2, nan(), 0.4, 0.5])
            .expect("fits");
        log
    }

    #[test]
    fn sparse_series() {
        let s = sparse_log().sparse(columns::RPM).expect("has samples");
        assert_eq!(s.row, vec![1, 3]);
        assert_eq!(s.time_s.len(), 2);
        assert_abs_diff_eq!(s.time_s[1], 3.0);
        assert_abs_diff_eq!(s.values[0], 10.0);
    }

    #[test]
    fn resample_hold_by_hand() {
        let y = sparse_log()
            .resample(columns::RPM, Resample::Hold)
            .expect("present");
        let want = [10.0, 10.0, 10.0, 30.0, 30.0];
        assert_eq!(y.len(), want.len());
        for (a, b) in y.iter().zip(want) {
            assert_abs_diff_eq!(*a, b, epsilon = TOL);
        }
    }

    #[test]
    fn resample_linear_by_hand() {
        let log = sparse_log();
        let y = log
            .resample(columns::RPM, Resample::Linear)
            .expect("present");
        let want = [10.0, 10.0, 20.0, 30.0, 30.0];
        for (a, b) in y.iter().zip(want) {
            assert_abs_diff_eq!(*a, b, epsilon = TOL);
        }
        // non-uniform: samples at 0.5 and 2.5 on a 0..4 base of 0.5 steps
        let t: Vec<f64> = (0..9).map(|i| 0.5 * f64::from(i)).collect();
        let mut log = FlightLog::new(t).expect("valid time");
        let mut gps = vec![nan(); 9];
        gps[1] = 100.0;
        gps[5] = 104.0;
        log.push_column(columns::GPS_ALT_M, gps).expect("fits");
        let y = log
            .resample(columns::GPS_ALT_M, Resample::Linear)
            .expect("present");
        let want = [
            100.0, 100.0, 101.0, 102.0, 103.0, 104.0, 104.0, 104.0, 104.0,
        ];
        for (a, b) in y.iter().zip(want) {
            assert_abs_diff_eq!(*a, b, epsilon = TOL);
        }
    }

    #[test]
    fn resample_dense_is_as_is_and_missing_is_error() {
        let log = sparse_log();
        let y = log
            .resample(columns::THROTTLE, Resample::Linear)
            .expect("present");
        assert!(y[2].is_nan());
        assert_abs_diff_eq!(y[3], 0.4);
        assert!(matches!(
            log.resample(columns::GPS_LAT_DEG, Resample::Hold),
            Err(FlightLogError::MissingColumns { ref names, .. }) if names == &["gps_lat_deg"]
        ));
    }

    #[test]
    fn resample_refuses_infinite_sample() {
        let mut log = FlightLog::new(vec![0.0, 1.0, 2.0]).expect("valid time");
        log.push_column(columns::RPM, vec![1.0, nan(), f64::INFINITY])
            .expect("fits");
        assert!(matches!(
            log.resample(columns::RPM, Resample::Hold),
            Err(FlightLogError::NonFinite { row: 3, ref column, .. }) if column == "rpm"
        ));
    }

    #[test]
    fn slice_time_inclusive() {
        let log = sparse_log();
        let s = log.slice_time(1.0, 3.0).expect("rows");
        assert_eq!(s.len(), 3);
        assert_abs_diff_eq!(s.time_s()[0], 1.0);
        assert_abs_diff_eq!(s.time_s()[2], 3.0);
        let rpm = s.column(columns::RPM).expect("has samples");
        assert_abs_diff_eq!(rpm[0], 10.0);
        assert_abs_diff_eq!(rpm[2], 30.0);
        let s = log.slice_time(0.5, 1.5).expect("one row");
        assert_eq!(s.len(), 1);
        assert!(matches!(
            log.slice_time(1.2, 1.8),
            Err(FlightLogError::EmptySlice { .. })
        ));
        assert!(matches!(
            log.slice_time(3.0, 1.0),
            Err(FlightLogError::EmptySlice { .. })
        ));
        assert!(matches!(
            log.slice_time(f64::NAN, 10.0),
            Err(FlightLogError::EmptySlice { .. })
        ));
        // a slice whose sparse column is empty in every row: absent there
        let s = log.slice_time(1.5, 2.5).expect("one row");
        assert!(!s.has(columns::RPM));
    }

    #[test]
    fn median_dt() {
        let log = FlightLog::new(vec![0.0, 0.1, 0.2, 0.5]).expect("valid time");
        assert_abs_diff_eq!(log.median_dt_s(), 0.1, epsilon = TOL);
        let log = FlightLog::new(vec![0.0, 1.0, 3.0]).expect("valid time");
        assert_abs_diff_eq!(log.median_dt_s(), 1.5, epsilon = TOL);
        assert!(
            FlightLog::new(vec![5.0])
                .expect("valid time")
                .median_dt_s()
                .is_nan()
        );
    }
}
