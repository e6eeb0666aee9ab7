//! Fuzz the chunked reader (`LogChunks`, as `aerofit estimate` streams a flight) with
//! arbitrary bytes, as CSV or Parquet by the first byte's parity and in chunks of 1 to 8 rows
//! by the second: it must return chunks or a typed error, never panic; the chunks must number
//! their rows in order and keep time strictly increasing across them; and they must be
//! accepted exactly when the whole read accepts the file, with the same number of rows.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let (Some(&kind), Some(&size)) = (data.first(), data.get(1)) else {
        return;
    };
    let ext = if kind % 2 == 0 { "csv" } else { "parquet" };
    let path = std::env::temp_dir().join(format!("aerofit-fuzz-chunks-{}.{ext}", std::process::id()));
    if std::fs::write(&path, &data[2..]).is_err() {
        return;
    }
    let whole = aerofit_flightlog::read(&path);
    let Ok(chunks) = aerofit_flightlog::LogChunks::open(&path, 1 + usize::from(size % 8)) else {
        assert!(whole.is_err(), "the whole read accepted what the chunked one refused");
        return;
    };
    let mut rows = 0usize;
    let mut last_time = f64::NEG_INFINITY;
    let mut accepted = true;
    for chunk in chunks {
        let Ok(chunk) = chunk else {
            accepted = false;
            break;
        };
        assert_eq!(chunk.first_row(), rows);
        let t = chunk.time_s();
        assert!(t.iter().all(|x| x.is_finite()));
        assert!(t[0] > last_time && t.windows(2).all(|w| w[1] > w[0]));
        last_time = t[t.len() - 1];
        rows += chunk.len();
    }
    assert_eq!(accepted, whole.is_ok(), "chunked and whole reads disagree");
    if let Ok(log) = whole {
        assert_eq!(rows, log.len());
    }
});
