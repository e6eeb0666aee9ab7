//! Polars may panic on a corrupt file instead of returning an error (fuzzing found a
//! Parquet file whose page offsets run past its buffer). A reader must not: [`guarded`] runs
//! the call with the panic turned into [`FlightLogError::Corrupt`], and keeps the panic's
//! own report off stderr while it does.

use crate::FlightLogError;
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::Path;
use std::sync::Mutex;

/// Serialises the swapping of the process's panic hook.
static HOOK: Mutex<()> = Mutex::new(());

/// Runs `f`, turning a panic inside it (in this thread or in a pool thread whose panic it
/// resumes) into [`FlightLogError::Corrupt`] naming `file` and `action`. While `f` runs the
/// panic hook is silent, so the only report is the error.
pub(crate) fn guarded<T>(
    file: &Path,
    action: &'static str,
    f: impl FnOnce() -> Result<T, FlightLogError>,
) -> Result<T, FlightLogError> {
    let _lock = HOOK
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner);
    let previous = std::panic::take_hook();
    std::panic::set_hook(Box::new(|_| {}));
    let outcome = catch_unwind(AssertUnwindSafe(f));
    std::panic::set_hook(previous);
    match outcome {
        Ok(result) => result,
        Err(payload) => {
            let detail = payload
                .downcast_ref::<&str>()
                .map(|s| (*s).to_owned())
                .or_else(|| payload.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "the decoder failed".to_owned());
            Err(FlightLogError::Corrupt {
                file: file.to_path_buf(),
                action,
                detail,
            })
        }
    }
}
