//! The optional sidecar `NAME.meta.json` beside `NAME.csv` / `NAME.parquet`.

use std::io::Write as _;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::atomic::write_file_atomic;
use crate::error::{FlightLogError, io_err};

/// The sidecar's contents. The four keys the spec names are fields; every other key is kept,
/// unchanged, in `extra` (readers tolerate unknown keys).
#[derive(Serialize, Deserialize, Clone, Debug, Default, PartialEq)]
pub struct Meta {
    /// Aircraft name, e.g. `"c172p"`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub aircraft: Option<String>,
    /// `"simulation"` or `"flight"`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub source: Option<String>,
    /// Free text.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub notes: Option<String>,
    /// Sensor description, free-form.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sensors: Option<serde_json::Value>,
    /// Every other key of the sidecar.
    #[serde(flatten)]
    pub extra: serde_json::Map<String, serde_json::Value>,
}

/// `NAME.meta.json` for `NAME.csv` / `NAME.parquet` (the last extension is replaced), and
/// for `NAME.csv.gz` / `NAME.csv.zst` (the compression's extension goes too).
pub fn sidecar_path(log_path: &Path) -> PathBuf {
    let compressed = log_path
        .extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| ["gz", "zst", "zstd"].contains(&e.to_ascii_lowercase().as_str()));
    let base = if compressed {
        log_path.with_extension("")
    } else {
        log_path.to_path_buf()
    };
    base.with_extension("meta.json")
}

/// Reads the sidecar of `log_path` if it exists.
pub(crate) fn read_sidecar(log_path: &Path) -> Result<Option<Meta>, FlightLogError> {
    let path = sidecar_path(log_path);
    let text = match std::fs::read_to_string(&path) {
        Ok(t) => t,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
        Err(e) => return Err(io_err(&path, "reading sidecar", e)),
    };
    serde_json::from_str(&text)
        .map(Some)
        .map_err(|source| FlightLogError::Sidecar { file: path, source })
}

/// Writes `meta` as the sidecar of `log_path`, atomically, as pretty JSON.
pub(crate) fn write_sidecar(log_path: &Path, meta: &Meta) -> Result<(), FlightLogError> {
    let path = sidecar_path(log_path);
    let mut text =
        serde_json::to_string_pretty(meta).map_err(|source| FlightLogError::Sidecar {
            file: path.clone(),
            source,
        })?;
    text.push('\n');
    write_file_atomic(&path, |f| f.write_all(text.as_bytes()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unknown_keys_are_kept() {
        let m: Meta = serde_json::from_str(
            r#"{"aircraft":"c172p","source":"simulation","trim":{"airspeed_mps":45.0},"n_rows":3}"#,
        )
        .expect("valid sidecar");
        assert_eq!(m.aircraft.as_deref(), Some("c172p"));
        assert_eq!(m.source.as_deref(), Some("simulation"));
        assert!(m.notes.is_none());
        assert!(m.extra.contains_key("trim"));
        assert_eq!(m.extra.get("n_rows"), Some(&serde_json::json!(3)));
        let back: Meta =
            serde_json::from_str(&serde_json::to_string(&m).expect("serialises")).expect("parses");
        assert_eq!(back, m);
    }

    #[test]
    fn wrong_type_is_an_error() {
        assert!(serde_json::from_str::<Meta>(r#"{"aircraft": 5}"#).is_err());
        assert!(serde_json::from_str::<Meta>("[1,2]").is_err());
    }

    #[test]
    fn sidecar_path_replaces_extension() {
        assert_eq!(
            sidecar_path(Path::new("/a/b/flight.csv")),
            PathBuf::from("/a/b/flight.meta.json")
        );
        assert_eq!(
            sidecar_path(Path::new("x.v2.parquet")),
            PathBuf::from("x.v2.meta.json")
        );
        assert_eq!(
            sidecar_path(Path::new("/a/flight.csv.gz")),
            PathBuf::from("/a/flight.meta.json")
        );
    }
}
