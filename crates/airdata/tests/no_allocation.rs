//! The filter loop allocates nothing per step (issue 4): once the air data filter runs, a
//! thousand more rows through the cascade, and through the single filter, make no heap
//! allocation at all (counted by a counting global allocator, on this thread).

use aerofit_airdata::{Architecture, Estimator, EstimatorConfig, SensorColumns};
use aerofit_testkit::bundled_flights_dir;

mod common;

#[test]
fn a_thousand_steps_of_either_filter_allocate_nothing() {
    // The counter is live (else a zero below would prove nothing).
    let probe = allocation_counter::measure(|| {
        std::hint::black_box(Vec::<u8>::with_capacity(64));
    });
    assert_eq!(probe.count_total, 1);
    let schedule = common::v19_schedule();
    let log = aerofit_flightlog::read(&bundled_flights_dir().join("us120_v19_turns.parquet"))
        .expect("bundled");
    let columns = SensorColumns::new(&log, schedule.input_columns()).expect("columns");
    for architecture in [Architecture::Cascaded, Architecture::Single] {
        let cfg = EstimatorConfig {
            architecture,
            ..EstimatorConfig::default()
        };
        let mut estimator = Estimator::new(&schedule, &cfg).expect("tuning");
        let rows = std::cell::Cell::new(0u64);
        let mut sink = |_: &aerofit_airdata::EstimateRow, ()| {
            rows.set(rows.get() + 1);
            Ok(())
        };
        // Warm up: alignment and the air data filter's start (which allocate once).
        for i in 0..2000 {
            estimator.push(columns.row(i), (), &mut sink).expect("runs");
        }
        let before = rows.get();
        let info = allocation_counter::measure(|| {
            for i in 2000..3000 {
                estimator.push(columns.row(i), (), &mut sink).expect("runs");
            }
        });
        assert_eq!(
            rows.get() - before,
            1000,
            "{architecture:?}: the filter ran every row"
        );
        assert_eq!(
            info.count_total, 0,
            "{architecture:?}: {} allocations ({} bytes) in 1000 steps",
            info.count_total, info.bytes_total
        );
    }
}
