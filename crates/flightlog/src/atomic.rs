//! Atomic file replacement: write a temporary file beside the target, fsync, rename.

use std::fs::{self, File, OpenOptions};
use std::io;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

use crate::error::{FlightLogError, io_err};

/// Distinguishes temporary files of concurrent writes within one process.
static COUNTER: AtomicU64 = AtomicU64::new(0);

/// How many temporary names to try before giving up (only stale files from a crashed process
/// with the same pid can collide).
const MAX_ATTEMPTS: u32 = 100;

/// Removes the temporary file unless disarmed (on every early return and on a panic).
struct TempGuard {
    path: PathBuf,
    armed: bool,
}

impl Drop for TempGuard {
    fn drop(&mut self) {
        if self.armed {
            // Best effort: the error being returned is the one that matters.
            let _ = fs::remove_file(&self.path);
        }
    }
}

/// Replaces `path` atomically with what `write` writes.
///
/// `write` gets a fresh temporary file `.NAME.tmp.<pid>.<counter>` in the target's folder
/// (so the final rename stays on one file system). After it returns `Ok`, the file is flushed
/// to disk (`fsync`) and renamed over `path`, then the folder is synced (best effort). Readers
/// see either the old file or the complete new one, never a partial write. If `write`, the
/// sync or the rename fails, the temporary file is removed and an existing `path` is untouched.
///
/// # Errors
/// [`FlightLogError::Io`] naming `path` and the step that failed (the closure's own error is
/// the `source` of the "writing temporary file" step).
pub fn write_file_atomic(
    path: &Path,
    write: impl FnOnce(&mut File) -> io::Result<()>,
) -> Result<(), FlightLogError> {
    let Some(name) = path.file_name() else {
        return Err(io_err(
            path,
            "choosing a temporary file name",
            io::Error::new(io::ErrorKind::InvalidInput, "the path has no file name"),
        ));
    };
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let pid = std::process::id();
    let mut attempt = 0;
    let (mut file, guard) = loop {
        let n = COUNTER.fetch_add(1, Ordering::Relaxed);
        let mut tmp_name = std::ffi::OsString::from(".");
        tmp_name.push(name);
        tmp_name.push(format!(".tmp.{pid}.{n}"));
        let tmp = dir.join(tmp_name);
        match OpenOptions::new().write(true).create_new(true).open(&tmp) {
            Ok(f) => {
                break (
                    f,
                    TempGuard {
                        path: tmp,
                        armed: true,
                    },
                );
            }
            Err(e) if e.kind() == io::ErrorKind::AlreadyExists && attempt < MAX_ATTEMPTS => {
                attempt += 1;
            }
            Err(e) => return Err(io_err(path, "creating temporary file", e)),
        }
    };
    let mut guard = guard;
    write(&mut file).map_err(|e| io_err(path, "writing temporary file", e))?;
    file.sync_all()
        .map_err(|e| io_err(path, "syncing temporary file", e))?;
    drop(file);
    fs::rename(&guard.path, path)
        .map_err(|e| io_err(path, "renaming temporary file over target", e))?;
    guard.armed = false;
    // Make the rename itself durable; not possible everywhere (e.g. Windows), so best effort.
    if let Ok(d) = File::open(&dir) {
        let _ = d.sync_all();
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use std::io::Write as _;

    use super::*;

    fn scratch(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!(
            "aerofit-flightlog-unit-{}-{name}",
            std::process::id()
        ));
        let _ = fs::remove_dir_all(&d);
        fs::create_dir_all(&d).expect("temp dir");
        d
    }

    fn leftovers(dir: &Path) -> Vec<String> {
        fs::read_dir(dir)
            .expect("readable")
            .filter_map(Result::ok)
            .map(|e| e.file_name().to_string_lossy().into_owned())
            .filter(|n| n.contains(".tmp."))
            .collect()
    }

    #[test]
    fn writes_and_replaces() {
        let d = scratch("replace");
        let p = d.join("a.txt");
        write_file_atomic(&p, |f| f.write_all(b"one")).expect("writes");
        assert_eq!(fs::read(&p).expect("exists"), b"one");
        write_file_atomic(&p, |f| f.write_all(b"two")).expect("writes");
        assert_eq!(fs::read(&p).expect("exists"), b"two");
        assert!(leftovers(&d).is_empty());
        let _ = fs::remove_dir_all(&d);
    }

    #[test]
    fn failing_writer_leaves_target_and_no_temp() {
        let d = scratch("fail");
        let p = d.join("model.json");
        fs::write(&p, b"original").expect("writes");
        let e = write_file_atomic(&p, |f| {
            f.write_all(b"partial")?;
            Err(io::Error::other("boom"))
        })
        .expect_err("closure failed");
        match &e {
            FlightLogError::Io { file, action, .. } => {
                assert_eq!(file, &p);
                assert_eq!(*action, "writing temporary file");
            }
            other => panic!("unexpected {other}"),
        }
        assert!(e.to_string().contains("boom"));
        assert_eq!(fs::read(&p).expect("still there"), b"original");
        assert!(leftovers(&d).is_empty(), "{:?}", leftovers(&d));
        let _ = fs::remove_dir_all(&d);
    }

    #[test]
    fn missing_folder_is_an_error() {
        let d = scratch("nofolder");
        let p = d.join("no/such/dir/x.csv");
        assert!(matches!(
            write_file_atomic(&p, |f| f.write_all(b"x")),
            Err(FlightLogError::Io {
                action: "creating temporary file",
                ..
            })
        ));
        let _ = fs::remove_dir_all(&d);
    }
}
