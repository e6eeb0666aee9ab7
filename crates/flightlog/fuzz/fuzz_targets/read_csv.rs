//! Fuzz the flight-log reader with arbitrary CSV bytes: it must return Ok or a typed error,
//! never panic, and what it accepts must hold finite, strictly increasing time.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let path = std::env::temp_dir().join(format!("aerofit-fuzz-{}.csv", std::process::id()));
    if std::fs::write(&path, data).is_err() {
        return;
    }
    if let Ok(log) = aerofit_flightlog::read(&path) {
        let t = log.time_s();
        assert!(t.iter().all(|x| x.is_finite()));
        assert!(t.windows(2).all(|w| w[1] > w[0]));
    }
});
