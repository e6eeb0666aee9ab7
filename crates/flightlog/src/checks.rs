//! What a command checks before it uses a log: presence, finiteness, physical range, duration.

use std::f64::consts::{FRAC_PI_2, PI, TAU};

use crate::columns as c;
use crate::error::FlightLogError;
use crate::log::FlightLog;

/// Largest |body rate| a flight log can hold, rad/s (≈ 1150 deg/s: beyond any aircraft, while a
/// rate written in deg/s exceeds it after ~20 deg/s).
pub const MAX_RATE_RADPS: f64 = 20.0;
/// Largest |surface deflection|, rad (≈ 57 deg).
pub const MAX_SURFACE_RAD: f64 = 1.0;
/// Largest |pitch attitude|, rad: π/2 plus a margin of 0.01 rad for sensor noise at ±90°.
pub const MAX_THETA_RAD: f64 = FRAC_PI_2 + 0.01;
/// Largest |airspeed| a flight log can hold, m/s.
pub const MAX_AIRSPEED_MPS: f64 = 400.0;
/// Largest propeller speed, rev/min.
pub const MAX_RPM: f64 = 100_000.0;
/// Throttle range with a margin of 0.01 for rounding.
pub const THROTTLE_RANGE: (f64, f64) = (-0.01, 1.01);
/// Largest |specific force|, m/s² (≈ 30 g).
pub const MAX_ACCEL_MPS2: f64 = 300.0;

const HINT_DEG: &str = "degrees written where radians belong?";
const HINT_DEGPS: &str = "deg/s written where rad/s belong?";
const HINT_SPEED_HIGH: &str = "km/h or ft/s written where m/s belong?";
const HINT_SPEED_NEG: &str = "airspeed cannot be negative: sign error or bad offset?";
const HINT_RPM_HIGH: &str = "not rev/min: check the unit or scaling of the column";
const HINT_RPM_NEG: &str = "rpm cannot be negative: sign error?";
const HINT_THROTTLE: &str = "percent written where a 0..1 fraction belongs?";
const HINT_LATLON: &str =
    "integer 1e-7 degree units (as in MAVLink/PX4 logs) written where degrees belong?";
const HINT_ACCEL: &str = "milli-g or raw counts written where m/s² belong?";

/// The physically possible interval of a column: `[lo, hi]` with a hint for each side.
struct Limits {
    lo: f64,
    hi: f64,
    hint_lo: &'static str,
    hint_hi: &'static str,
}

const fn sym(limit: f64, hint: &'static str) -> Limits {
    Limits {
        lo: -limit,
        hi: limit,
        hint_lo: hint,
        hint_hi: hint,
    }
}

/// The physical range of a spec column, if the spec implies one.
fn limits(name: &str) -> Option<Limits> {
    Some(match name {
        c::GYRO_X | c::GYRO_Y | c::GYRO_Z | c::TRUTH_P | c::TRUTH_Q | c::TRUTH_R => {
            sym(MAX_RATE_RADPS, HINT_DEGPS)
        }
        c::ELEVATOR | c::AILERON | c::RUDDER => sym(MAX_SURFACE_RAD, HINT_DEG),
        c::PHI | c::TRUTH_PHI => sym(PI, HINT_DEG),
        c::THETA | c::TRUTH_THETA => sym(MAX_THETA_RAD, HINT_DEG),
        c::PSI | c::TRUTH_PSI => sym(TAU, HINT_DEG),
        c::ALPHA | c::BETA | c::TRUTH_ALPHA | c::TRUTH_BETA => sym(FRAC_PI_2, HINT_DEG),
        c::AIRSPEED | c::TRUTH_AIRSPEED => Limits {
            lo: 0.0,
            hi: MAX_AIRSPEED_MPS,
            hint_lo: HINT_SPEED_NEG,
            hint_hi: HINT_SPEED_HIGH,
        },
        c::RPM => Limits {
            lo: 0.0,
            hi: MAX_RPM,
            hint_lo: HINT_RPM_NEG,
            hint_hi: HINT_RPM_HIGH,
        },
        c::THROTTLE => Limits {
            lo: THROTTLE_RANGE.0,
            hi: THROTTLE_RANGE.1,
            hint_lo: HINT_THROTTLE,
            hint_hi: HINT_THROTTLE,
        },
        c::GPS_LAT_DEG => sym(90.0, HINT_LATLON),
        c::GPS_LON_DEG => sym(180.0, HINT_LATLON),
        c::ACCEL_X | c::ACCEL_Y | c::ACCEL_Z => sym(MAX_ACCEL_MPS2, HINT_ACCEL),
        _ => return None,
    })
}

impl FlightLog {
    /// Checks that a command can use the columns `names`.
    ///
    /// In this order: every name must be present ([`FlightLog::has`]; all missing ones are
    /// reported at once); then, column by column in the order given, a dense column must be
    /// finite in every row (a sparse one — rpm, GPS — may be empty but not infinite), and every
    /// value must be physically possible in the column's unit (|rate| ≤ 20 rad/s, |surface| ≤
    /// 1 rad, |φ| ≤ π, |θ| ≤ π/2 + 0.01, |ψ| ≤ 2π, |α|, |β| ≤ π/2, 0 ≤ airspeed ≤ 400 m/s,
    /// 0 ≤ rpm ≤ 100000, −0.01 ≤ throttle ≤ 1.01, |lat| ≤ 90°, |lon| ≤ 180°, |accel| ≤
    /// 300 m/s²; the same limits for the corresponding `truth_*` columns).
    ///
    /// # Errors
    /// [`FlightLogError::MissingColumns`], [`FlightLogError::NonFinite`],
    /// [`FlightLogError::PhysicalRange`], each naming file, row and column.
    pub fn require(&self, names: &[&str]) -> Result<(), FlightLogError> {
        let mut missing: Vec<String> = Vec::new();
        for name in names {
            if !self.has(name) && !missing.iter().any(|m| m == name) {
                missing.push((*name).to_string());
            }
        }
        if !missing.is_empty() {
            return Err(FlightLogError::MissingColumns {
                file: self.file_label(),
                names: missing,
            });
        }
        for name in names {
            let Some(values) = self.column(name) else {
                continue; // unreachable: checked above
            };
            let sparse = c::is_sparse(name);
            let limits = limits(name);
            for (i, &v) in values.iter().enumerate() {
                let bad = if sparse {
                    v.is_infinite()
                } else {
                    !v.is_finite()
                };
                if bad {
                    return Err(FlightLogError::NonFinite {
                        file: self.file_label(),
                        row: self.file_row(i),
                        column: (*name).to_string(),
                    });
                }
                let Some(l) = &limits else { continue };
                let crossed = if v < l.lo {
                    Some((l.lo, l.hint_lo))
                } else if v > l.hi {
                    Some((l.hi, l.hint_hi))
                } else {
                    None
                };
                if let Some((limit, hint)) = crossed {
                    return Err(FlightLogError::PhysicalRange {
                        file: self.file_label(),
                        row: self.file_row(i),
                        column: (*name).to_string(),
                        value: v,
                        limit,
                        hint,
                    });
                }
            }
        }
        Ok(())
    }

    /// Checks that the log spans at least `seconds` (last minus first sample time).
    ///
    /// # Errors
    /// [`FlightLogError::TooShort`] naming `command`, the duration needed and the one found.
    pub fn require_min_duration(&self, seconds: f64, command: &str) -> Result<(), FlightLogError> {
        let duration_s = self.duration_s();
        if duration_s < seconds || seconds.is_nan() {
            return Err(FlightLogError::TooShort {
                file: self.file_label(),
                command: command.to_string(),
                needed_s: seconds,
                duration_s,
            });
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn log_with(name: &str, values: Vec<f64>) -> FlightLog {
        let n = values.len();
        let t: Vec<f64> = (0..n).map(|i| 0.02 * i as f64).collect();
        let mut log = FlightLog::new(t).expect("valid time");
        log.push_column(name, values).expect("fits");
        log
    }

    #[test]
    fn missing_columns_are_all_named_at_once() {
        let mut log = log_with(c::GYRO_Y, vec![0.0, 0.1]);
        log.push_column(c::RPM, vec![f64::NAN, f64::NAN])
            .expect("fits");
        let e = log
            .require(&[c::ELEVATOR, c::GYRO_Y, c::RPM, c::ALPHA, c::ELEVATOR])
            .expect_err("missing");
        match e {
            FlightLogError::MissingColumns { names, .. } => {
                assert_eq!(names, vec!["elevator_rad", "rpm", "alpha_rad"]);
            }
            other => panic!("unexpected {other}"),
        }
    }

    #[test]
    fn dense_nan_and_sparse_inf_are_non_finite() {
        let log = log_with(c::GYRO_X, vec![0.0, 0.1, f64::NAN]);
        assert!(matches!(
            log.require(&[c::GYRO_X]),
            Err(FlightLogError::NonFinite { row: 3, ref column, .. }) if column == c::GYRO_X
        ));
        let log = log_with(c::GPS_ALT_M, vec![10.0, f64::NAN, f64::NEG_INFINITY]);
        assert!(matches!(
            log.require(&[c::GPS_ALT_M]),
            Err(FlightLogError::NonFinite { row: 3, .. })
        ));
        let log = log_with(c::GPS_ALT_M, vec![10.0, f64::NAN, 11.0]);
        log.require(&[c::GPS_ALT_M])
            .expect("empty sparse cells are fine");
        let log = log_with("segment_id", vec![f64::INFINITY, 0.0]);
        assert!(matches!(
            log.require(&["segment_id"]),
            Err(FlightLogError::NonFinite { row: 1, .. })
        ));
    }

    fn range_err(name: &str, v: f64) -> (f64, &'static str) {
        let log = log_with(name, vec![ok_value(name), v]);
        match log.require(&[name]) {
            Err(FlightLogError::PhysicalRange {
                row,
                column,
                value,
                limit,
                hint,
                ..
            }) => {
                assert_eq!(row, 2);
                assert_eq!(column, name);
                assert_eq!(value.to_bits(), v.to_bits());
                (limit, hint)
            }
            other => panic!("{name}={v}: expected PhysicalRange, got {other:?}"),
        }
    }

    fn ok_value(name: &str) -> f64 {
        if name == c::THROTTLE || name == c::AIRSPEED {
            0.5
        } else {
            0.0
        }
    }

    #[test]
    fn physical_ranges() {
        let (limit, hint) = range_err(c::ELEVATOR, 5.0);
        approx::assert_abs_diff_eq!(limit, 1.0);
        assert!(hint.contains("degrees"));
        let (_, hint) = range_err(c::GYRO_Z, -25.0);
        assert!(hint.contains("deg/s"));
        range_err(c::TRUTH_Q, 21.0);
        range_err(c::PHI, 3.2);
        range_err(c::TRUTH_PHI, -3.2);
        range_err(c::THETA, 1.6);
        range_err(c::PSI, 6.3);
        range_err(c::ALPHA, 1.6);
        range_err(c::TRUTH_BETA, -1.6);
        let (limit, _) = range_err(c::AIRSPEED, -1.0);
        approx::assert_abs_diff_eq!(limit, 0.0);
        range_err(c::AIRSPEED, 401.0);
        range_err(c::RPM, 100_001.0);
        range_err(c::RPM, -1.0);
        let (_, hint) = range_err(c::THROTTLE, 65.0);
        assert!(hint.contains("percent"));
        range_err(c::THROTTLE, -0.02);
        range_err(c::GPS_LAT_DEG, 447_258_000.0);
        range_err(c::GPS_LON_DEG, -181.0);
        range_err(c::ACCEL_Z, -981.0);
    }

    #[test]
    fn values_inside_ranges_pass() {
        for (name, v) in [
            (c::ELEVATOR, -1.0),
            (c::GYRO_X, 19.9),
            (c::THETA, 1.575),
            (c::PSI, -6.0),
            (c::THROTTLE, 1.005),
            (c::THROTTLE, -0.005),
            (c::GPS_LAT_DEG, -90.0),
            (c::AIRSPEED, 0.0),
            (c::TRUTH_ALT_M, 1.0e5),
        ] {
            log_with(name, vec![ok_value(name), v])
                .require(&[name])
                .unwrap_or_else(|e| panic!("{name}={v}: {e}"));
        }
    }

    #[test]
    fn min_duration() {
        let log = log_with(c::GYRO_X, vec![0.0; 51]); // 0 .. 1.0 s
        log.require_min_duration(0.5, "identify")
            .expect("long enough");
        match log.require_min_duration(10.0, "identify") {
            Err(FlightLogError::TooShort {
                command,
                needed_s,
                duration_s,
                ..
            }) => {
                assert_eq!(command, "identify");
                approx::assert_abs_diff_eq!(needed_s, 10.0);
                approx::assert_abs_diff_eq!(duration_s, 1.0, epsilon = 1e-12);
            }
            other => panic!("expected TooShort, got {other:?}"),
        }
    }
}
