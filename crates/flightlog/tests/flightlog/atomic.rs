//! `write_file_atomic` and `write` never leave a half-written target behind.

use std::io::Write as _;

use aerofit_flightlog::{FlightLog, FlightLogError, write, write_file_atomic};

use crate::common::{fixture, scratch, temp_leftovers};

#[test]
fn failing_writer_keeps_the_existing_file() {
    let dir = scratch("atomic_fail");
    let target = fixture(&dir, "model.json", b"{\"version\": 1}");
    let e = write_file_atomic(&target, |f| {
        f.write_all(b"{\"version\": 2, \"trunc")?;
        Err(std::io::Error::other("disk full (simulated)"))
    })
    .expect_err("closure failed");
    assert!(matches!(e, FlightLogError::Io { .. }), "{e:?}");
    assert!(e.to_string().contains("model.json"), "{e}");
    assert_eq!(
        std::fs::read(&target).expect("still there"),
        b"{\"version\": 1}"
    );
    assert!(
        temp_leftovers(&dir).is_empty(),
        "{:?}",
        temp_leftovers(&dir)
    );
}

#[test]
fn panicking_writer_keeps_the_existing_file() {
    let dir = scratch("atomic_panic");
    let target = fixture(&dir, "a.csv", b"old");
    let result = std::panic::catch_unwind(|| {
        let _ = write_file_atomic(&target, |f| {
            f.write_all(b"new")?;
            panic!("writer bug");
        });
    });
    assert!(result.is_err());
    assert_eq!(std::fs::read(&target).expect("still there"), b"old");
    assert!(
        temp_leftovers(&dir).is_empty(),
        "{:?}",
        temp_leftovers(&dir)
    );
}

#[test]
fn successful_write_replaces() {
    let dir = scratch("atomic_ok");
    let target = fixture(&dir, "a.txt", b"old");
    write_file_atomic(&target, |f| f.write_all(b"new")).expect("writes");
    assert_eq!(std::fs::read(&target).expect("exists"), b"new");
    assert!(temp_leftovers(&dir).is_empty());
}

#[test]
fn write_to_a_missing_folder_fails_cleanly() {
    let dir = scratch("atomic_nodir");
    let log = FlightLog::new(vec![0.0, 1.0]).expect("valid time");
    let e = write(&log, &dir.join("no/such/a.csv")).expect_err("no folder");
    assert!(matches!(e, FlightLogError::Io { .. }), "{e:?}");
    let e = write(&log, &dir.join("a.xlsx")).expect_err("extension");
    assert!(matches!(e, FlightLogError::UnsupportedExtension { .. }));
}
