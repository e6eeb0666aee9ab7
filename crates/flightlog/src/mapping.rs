//! Explicit column mappings: how a log in other names or units becomes flight-log-v1.
//!
//! The spec forbids guessing units, so a foreign log comes in through a mapping that says,
//! per column, `target = source * scale + offset`.

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::columns;
use crate::csv::RawTable;
use crate::error::{FlightLogError, io_err};

/// Prefix of custom target columns that are not in the spec (`x_...`).
pub const CUSTOM_PREFIX: &str = "x_";

/// A set of column conversions, read from JSON such as
///
/// ```json
/// {"columns": [{"source": "gx_dps", "target": "gyro_x_radps",
///               "scale": 0.017453292519943295, "offset": 0.0}],
///  "keep_unmapped": false}
/// ```
///
/// Unknown keys are refused (a misspelt `"scael"` must not silently mean 1).
#[derive(Serialize, Deserialize, Clone, Debug, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ColumnMapping {
    /// The conversions, in output column order.
    pub columns: Vec<ColumnMap>,
    /// Keep the file's columns that no mapping uses, under their own names (default `false`:
    /// only mapped columns, plus `time_s` if the file has it and no mapping targets it).
    #[serde(default)]
    pub keep_unmapped: bool,
}

/// One conversion: `target = source * scale + offset` (empty cells stay empty).
#[derive(Serialize, Deserialize, Clone, Debug, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ColumnMap {
    /// Column name in the file.
    pub source: String,
    /// flight-log-v1 column name ([`columns`]), or a custom name starting with `x_`.
    pub target: String,
    /// Factor from the source unit to the target unit (default 1), e.g. π/180 for deg -> rad.
    #[serde(default = "one")]
    pub scale: f64,
    /// Added after scaling, in the target unit (default 0).
    #[serde(default)]
    pub offset: f64,
}

fn one() -> f64 {
    1.0
}

impl ColumnMapping {
    /// Reads and [validates](Self::validate) a mapping file.
    ///
    /// # Errors
    /// [`FlightLogError::Io`], [`FlightLogError::MappingParse`] (invalid JSON, unknown key),
    /// [`FlightLogError::MappingInvalid`].
    pub fn from_json_file(path: &Path) -> Result<Self, FlightLogError> {
        let text = std::fs::read_to_string(path).map_err(|e| io_err(path, "reading mapping", e))?;
        let mapping: Self =
            serde_json::from_str(&text).map_err(|source| FlightLogError::MappingParse {
                file: path.to_path_buf(),
                source,
            })?;
        mapping.validate(path)?;
        Ok(mapping)
    }

    /// Checks that every target is a spec column or starts with `x_`, no target repeats, and
    /// every scale and offset is finite with a nonzero scale. `file` labels the errors.
    ///
    /// # Errors
    /// [`FlightLogError::MappingInvalid`] naming the target.
    pub fn validate(&self, file: &Path) -> Result<(), FlightLogError> {
        let invalid = |target: &str, reason: String| FlightLogError::MappingInvalid {
            file: file.to_path_buf(),
            target: target.to_string(),
            reason,
        };
        for (i, m) in self.columns.iter().enumerate() {
            let t = m.target.as_str();
            if !columns::is_spec_column(t) && !t.starts_with(CUSTOM_PREFIX) {
                return Err(invalid(
                    t,
                    format!(
                        "not a flight-log-v1 column (typo?); name custom columns with the \
                         prefix {CUSTOM_PREFIX:?}"
                    ),
                ));
            }
            if t.len() == CUSTOM_PREFIX.len() && t.starts_with(CUSTOM_PREFIX) {
                return Err(invalid(t, "a custom column needs a name after x_".into()));
            }
            if self.columns[..i].iter().any(|o| o.target == m.target) {
                return Err(invalid(t, "mapped more than once".into()));
            }
            if !m.scale.is_finite() || m.scale == 0.0 || !m.offset.is_finite() {
                return Err(invalid(
                    t,
                    format!(
                        "scale must be finite and nonzero and offset finite (scale {}, offset {})",
                        m.scale, m.offset
                    ),
                ));
            }
        }
        Ok(())
    }

    /// Applies the mapping to a table read from `file`.
    pub(crate) fn apply(&self, file: &Path, raw: RawTable) -> Result<RawTable, FlightLogError> {
        self.validate(file)?;
        let find = |name: &str| raw.names.iter().position(|n| n == name);
        let mut missing: Vec<String> = Vec::new();
        for m in &self.columns {
            if find(&m.source).is_none() && !missing.contains(&m.source) {
                missing.push(m.source.clone());
            }
        }
        if !missing.is_empty() {
            return Err(FlightLogError::MappingSourceMissing {
                file: file.to_path_buf(),
                names: missing,
            });
        }
        let mut names = Vec::new();
        let mut cols = Vec::new();
        let targets_time = self.columns.iter().any(|m| m.target == columns::TIME_S);
        if !targets_time && let Some(i) = find(columns::TIME_S) {
            names.push(columns::TIME_S.to_string());
            cols.push(raw.columns[i].clone());
        }
        for m in &self.columns {
            let Some(i) = find(&m.source) else { continue };
            names.push(m.target.clone());
            // (target = source * scale + offset); NaN (empty) stays NaN
            cols.push(
                raw.columns[i]
                    .iter()
                    .map(|v| v * m.scale + m.offset)
                    .collect(),
            );
        }
        if self.keep_unmapped {
            for (name, values) in raw.names.iter().zip(&raw.columns) {
                let used = self.columns.iter().any(|m| &m.source == name)
                    || (!targets_time && name == columns::TIME_S);
                if used {
                    continue;
                }
                if names.contains(name) {
                    return Err(FlightLogError::DuplicateColumn {
                        file: file.to_path_buf(),
                        column: name.clone(),
                    });
                }
                names.push(name.clone());
                cols.push(values.clone());
            }
        }
        Ok(RawTable {
            names,
            columns: cols,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn map(source: &str, target: &str) -> ColumnMap {
        ColumnMap {
            source: source.into(),
            target: target.into(),
            scale: 1.0,
            offset: 0.0,
        }
    }

    #[test]
    fn json_defaults_and_unknown_keys() {
        let m: ColumnMapping =
            serde_json::from_str(r#"{"columns":[{"source":"t","target":"time_s"}]}"#)
                .expect("valid");
        assert!(!m.keep_unmapped);
        assert_eq!(m.columns[0].scale.to_bits(), 1.0f64.to_bits());
        assert_eq!(m.columns[0].offset.to_bits(), 0.0f64.to_bits());
        assert!(
            serde_json::from_str::<ColumnMapping>(
                r#"{"columns":[{"source":"t","target":"time_s","scael":2}]}"#
            )
            .is_err()
        );
    }

    #[test]
    fn validate_targets() {
        let f = Path::new("m.json");
        let ok = ColumnMapping {
            columns: vec![map("a", "gyro_x_radps"), map("b", "x_custom")],
            keep_unmapped: false,
        };
        ok.validate(f).expect("valid");
        for bad in [
            vec![map("a", "gyro_x_rad")],
            vec![map("a", "x_")],
            vec![map("a", "rpm"), map("b", "rpm")],
            vec![ColumnMap {
                scale: 0.0,
                ..map("a", "rpm")
            }],
        ] {
            let m = ColumnMapping {
                columns: bad,
                keep_unmapped: false,
            };
            assert!(
                matches!(m.validate(f), Err(FlightLogError::MappingInvalid { .. })),
                "{m:?}"
            );
        }
    }

    #[test]
    fn apply_scales_renames_and_keeps() {
        let raw = RawTable {
            names: vec!["t".into(), "gx_dps".into(), "other".into()],
            columns: vec![vec![0.0, 1.0], vec![180.0, f64::NAN], vec![7.0, 8.0]],
        };
        let m = ColumnMapping {
            columns: vec![
                map("t", "time_s"),
                ColumnMap {
                    scale: std::f64::consts::PI / 180.0,
                    ..map("gx_dps", "gyro_x_radps")
                },
            ],
            keep_unmapped: true,
        };
        let out = m.apply(Path::new("f.csv"), raw).expect("maps");
        assert_eq!(out.names, vec!["time_s", "gyro_x_radps", "other"]);
        approx::assert_abs_diff_eq!(out.columns[1][0], std::f64::consts::PI, epsilon = 1e-15);
        assert!(out.columns[1][1].is_nan());
    }
}
