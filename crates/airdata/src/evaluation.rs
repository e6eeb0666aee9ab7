//! Error statistics of an estimate against a reference: the `truth_*` columns of a simulated
//! flight, or else the conventional air data columns.
//!
//! This is evaluation, not estimation: [`run_estimator`](crate::run_estimator) never reads these
//! columns; only this module does, after the fact, row by row, so it streams like the filter.
//!
//! The convergence transient is excluded by time: statistics start `settle_s` after Filter 2
//! starts (default [`DEFAULT_SETTLE_S`]). A fixed time, not a test on the filter's own sigmas,
//! so that a filter that never converges cannot hide its errors by excluding itself.

use crate::EstimateRow;
use aerofit_flightlog::{FlightLog, columns as col};
use serde::Serialize;

/// Seconds after Filter 2 starts that the statistics leave out: the initial uncertainty (5 m/s
/// of wind) is resolved by the first heading change and the aero-bias states settle in about
/// a third of their 50 s correlation time.
pub const DEFAULT_SETTLE_S: f64 = 30.0;

/// Which columns the reference came from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ReferenceKind {
    /// `truth_airspeed_mps`, `truth_alpha_rad`, `truth_beta_rad`, `truth_wind_*`.
    Truth,
    /// Whichever of `airspeed_mps`, `alpha_rad`, `beta_rad` the flight has (no wind
    /// reference): an aircraft's own air-data computer, often without a sideslip vane.
    AirData,
}

/// Reference columns of a flight.
#[derive(Clone, Copy, Debug)]
pub struct Reference<'a> {
    kind: ReferenceKind,
    /// The file's row of the log's first row ([`FlightLog::first_row`]): a log sliced or
    /// read in chunks numbers its rows from there, as [`crate::EstimateRow::row`] does.
    first_row: usize,
    airspeed: Option<&'a [f64]>,
    alpha: Option<&'a [f64]>,
    beta: Option<&'a [f64]>,
    wind: Option<[&'a [f64]; 3]>,
}

impl<'a> Reference<'a> {
    /// The truth columns if the flight has them, else whichever air data columns it has (a
    /// quantity without one is not compared), else `None`.
    pub fn from_log(log: &'a FlightLog) -> Option<Self> {
        let get = |n: &str| log.column(n);
        if let (Some(v), Some(a), Some(b)) = (
            get(col::TRUTH_AIRSPEED),
            get(col::TRUTH_ALPHA),
            get(col::TRUTH_BETA),
        ) {
            let wind = match (
                get(col::TRUTH_WIND_N),
                get(col::TRUTH_WIND_E),
                get(col::TRUTH_WIND_D),
            ) {
                (Some(n), Some(e), Some(d)) => Some([n, e, d]),
                _ => None,
            };
            return Some(Self {
                kind: ReferenceKind::Truth,
                first_row: log.first_row(),
                airspeed: Some(v),
                alpha: Some(a),
                beta: Some(b),
                wind,
            });
        }
        let (airspeed, alpha, beta) = (get(col::AIRSPEED), get(col::ALPHA), get(col::BETA));
        (airspeed.is_some() || alpha.is_some() || beta.is_some()).then_some(Self {
            kind: ReferenceKind::AirData,
            first_row: log.first_row(),
            airspeed,
            alpha,
            beta,
            wind: None,
        })
    }

    /// Which columns these are.
    pub fn kind(&self) -> ReferenceKind {
        self.kind
    }

    /// The reference values of the file's row `file_row` (an estimate row's
    /// [`crate::EstimateRow::row`]).
    ///
    /// # Panics
    /// A row outside the log.
    pub fn at_file_row(&self, file_row: usize) -> ReferenceRow {
        self.at(file_row - self.first_row)
    }

    /// The reference values of row `i` of the log.
    pub fn at(&self, i: usize) -> ReferenceRow {
        ReferenceRow {
            kind: self.kind,
            airspeed_mps: self.airspeed.map_or(f64::NAN, |c| c[i]),
            alpha_rad: self.alpha.map_or(f64::NAN, |c| c[i]),
            beta_rad: self.beta.map_or(f64::NAN, |c| c[i]),
            wind_ned_mps: self.wind.map(|w| w.map(|c| c[i])),
        }
    }
}

/// The reference values of one row (to carry with a row as the flight streams).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ReferenceRow {
    /// Which columns they are from.
    pub kind: ReferenceKind,
    /// Airspeed \[m/s\] (`NaN` where the flight has no reference for it, as for the
    /// angles).
    pub airspeed_mps: f64,
    /// Angle of attack \[rad\].
    pub alpha_rad: f64,
    /// Sideslip \[rad\].
    pub beta_rad: f64,
    /// Wind, NED \[m/s\] (truth reference only).
    pub wind_ned_mps: Option<[f64; 3]>,
}

/// Running error statistics of one quantity.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct QuantityStats {
    n: u64,
    sum_sq: f64,
    sum: f64,
    max_abs: f64,
    inside_3sigma: u64,
}

impl QuantityStats {
    fn add(&mut self, error: f64, sigma: f64) {
        if !error.is_finite() {
            return;
        }
        self.n += 1;
        self.sum += error;
        self.sum_sq += error * error;
        self.max_abs = self.max_abs.max(error.abs());
        self.inside_3sigma += u64::from(error.abs() <= 3.0 * sigma);
    }

    /// Samples counted.
    pub fn count(&self) -> u64 {
        self.n
    }

    /// Root mean square error.
    pub fn rms(&self) -> f64 {
        (self.sum_sq / self.n.max(1) as f64).sqrt()
    }

    /// Mean error (bias).
    pub fn mean(&self) -> f64 {
        self.sum / self.n.max(1) as f64
    }

    /// Largest absolute error.
    pub fn max_abs(&self) -> f64 {
        self.max_abs
    }

    /// Fraction of samples with |error| <= 3 sigma (the filter's own sigma).
    pub fn fraction_inside_3sigma(&self) -> f64 {
        self.inside_3sigma as f64 / self.n.max(1) as f64
    }
}

/// Error statistics of V, alpha and beta over the samples whose reference airspeed lies in
/// `[low, high)`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BandStats {
    /// The airspeed band \[m/s\].
    pub airspeed_band_mps: [f64; 2],
    /// Airspeed error \[m/s\].
    pub airspeed: QuantityStats,
    /// Angle-of-attack error \[rad\].
    pub alpha: QuantityStats,
    /// Sideslip error \[rad\].
    pub beta: QuantityStats,
}

/// Error statistics of V, alpha, beta and the wind over a run.
#[derive(Clone, Debug, PartialEq)]
pub struct ErrorStats {
    /// Transient left out after Filter 2 starts \[s\].
    pub settle_s: f64,
    /// First time counted \[s\] (None until the first row).
    pub from_time_s: Option<f64>,
    /// Airspeed error \[m/s\].
    pub airspeed: QuantityStats,
    /// Angle-of-attack error \[rad\].
    pub alpha: QuantityStats,
    /// Sideslip error \[rad\].
    pub beta: QuantityStats,
    /// Wind error N, E, D \[m/s\] (truth reference only).
    pub wind: [QuantityStats; 3],
    /// The same statistics restricted to airspeed bands.
    pub bands: Vec<BandStats>,
    start_s: Option<f64>,
}

impl ErrorStats {
    /// Empty statistics that leave out `settle_s` after the first row.
    pub fn new(settle_s: f64) -> Self {
        Self {
            settle_s,
            from_time_s: None,
            airspeed: QuantityStats::default(),
            alpha: QuantityStats::default(),
            beta: QuantityStats::default(),
            wind: [QuantityStats::default(); 3],
            bands: Vec::new(),
            start_s: None,
        }
    }

    /// Also keeps statistics of the samples whose reference airspeed is in `[low, high)`.
    pub fn with_band(mut self, airspeed_band_mps: [f64; 2]) -> Self {
        self.bands.push(BandStats {
            airspeed_band_mps,
            airspeed: QuantityStats::default(),
            alpha: QuantityStats::default(),
            beta: QuantityStats::default(),
        });
        self
    }

    /// Adds one estimator row, compared with the reference at the same row of the whole
    /// flight log.
    pub fn add(&mut self, row: &EstimateRow, reference: &Reference<'_>) {
        self.add_row(row, &reference.at_file_row(row.row));
    }

    /// Adds one estimator row, compared with its row's reference values.
    pub fn add_row(&mut self, row: &EstimateRow, reference: &ReferenceRow) {
        let start = *self.start_s.get_or_insert(row.time_s);
        if row.time_s < start + self.settle_s {
            return;
        }
        self.from_time_s.get_or_insert(row.time_s);
        let a = &row.air;
        let v_ref = reference.airspeed_mps;
        let (alpha_ref, beta_ref) = (reference.alpha_rad, reference.beta_rad);
        self.airspeed
            .add(a.airspeed_mps - v_ref, a.airspeed_sigma_mps);
        self.alpha.add(a.alpha_rad - alpha_ref, a.alpha_sigma_rad);
        self.beta.add(a.beta_rad - beta_ref, a.beta_sigma_rad);
        for band in &mut self.bands {
            let [low, high] = band.airspeed_band_mps;
            if (low..high).contains(&v_ref) {
                band.airspeed
                    .add(a.airspeed_mps - v_ref, a.airspeed_sigma_mps);
                band.alpha.add(a.alpha_rad - alpha_ref, a.alpha_sigma_rad);
                band.beta.add(a.beta_rad - beta_ref, a.beta_sigma_rad);
            }
        }
        if let Some(w) = reference.wind_ned_mps {
            for (i, stats) in self.wind.iter_mut().enumerate() {
                stats.add(a.wind_ned_mps[i] - w[i], a.wind_sigma_mps[i]);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A reference taken from a slice of a log answers for the file's rows, as the estimate
    /// rows number them.
    #[test]
    fn a_sliced_logs_reference_is_indexed_by_the_files_row() {
        let n = 10;
        let mut log = FlightLog::new((0..n).map(f64::from).collect()).expect("time");
        for name in [col::TRUTH_AIRSPEED, col::TRUTH_ALPHA, col::TRUTH_BETA] {
            log.push_column(name, (0..n).map(|i| 100.0 + f64::from(i)).collect())
                .expect("column");
        }
        let slice = log.slice_time(4.0, 9.0).expect("rows 4-9");
        let reference = Reference::from_log(&slice).expect("truth");
        // The stored values, copied: exact.
        let exact = |got: f64, want: f64| assert!((got - want).abs() < 1e-12, "{got} vs {want}");
        exact(reference.at_file_row(4).airspeed_mps, 104.0);
        exact(reference.at_file_row(9).alpha_rad, 109.0);
        exact(reference.at(0).beta_rad, 104.0);
    }
}
