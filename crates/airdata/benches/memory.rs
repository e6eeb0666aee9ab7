//! Peak memory of the estimator on long flights: simulates a flight of each length, runs the
//! full cascade over it with a sink that keeps nothing, and prints the process's peak
//! resident set (VmHWM) after each. Run `cargo bench -p aerofit-airdata --bench memory`
//! (`-- --quick` for 10 and 20 minutes instead of 10 minutes and 2 hours).
//!
//! What grows with the flight is the flight log itself (every column of every row in
//! memory, as `aerofit_flightlog::read` returns it); the filters' state is fixed-size and
//! the rows stream out.

use aerofit_airdata::{EstimatorConfig, ModelDynamics, ModelSchedule, run_estimator};
use aerofit_flightsim::{
    ManeuverKind, Scenario, TrimSpec, airframes, linear_model, simulate, trim,
};

fn peak_rss_kib() -> u64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("VmHWM:"))
                .and_then(|l| l.split_whitespace().nth(1))
                .and_then(|v| v.parse().ok())
        })
        .unwrap_or(0)
}

fn main() {
    let quick = std::env::args().any(|a| a == "--quick");
    let durations: &[f64] = if quick {
        &[600.0, 1200.0]
    } else {
        &[600.0, 7200.0]
    };
    let af = airframes::ultrastick120();
    let spec = TrimSpec::straight_and_level(19.0, 300.0);
    let model = linear_model(&af, &trim(&af, &spec).expect("trims"));
    let (dynamics, columns) = ModelDynamics::from_model(&model, "us120").expect("model");
    let schedule = ModelSchedule::single(dynamics, columns);
    for &duration_s in durations {
        let log = simulate(&Scenario {
            maneuver: ManeuverKind::Mixed,
            duration_s,
            ..Scenario::default()
        })
        .expect("simulates")
        .log;
        let before = peak_rss_kib();
        let start = std::time::Instant::now();
        let mut rows = 0u64;
        run_estimator(&log, &schedule, &EstimatorConfig::default(), |_| {
            rows += 1;
            Ok(())
        })
        .expect("runs");
        println!(
            "estimate {:>5.0} s flight ({} rows, {} columns): {:.2} s, peak RSS {} MiB after the log was built, {} MiB after the run",
            duration_s,
            log.len(),
            log.column_names().len(),
            start.elapsed().as_secs_f64(),
            before / 1024,
            peak_rss_kib() / 1024
        );
        assert!(rows > 0);
    }
}
