//! Identification speed: both axes of a 120 s, 50 Hz flight (the bundled Ultra Stick
//! 19 m/s identification flight, first 120 s), on one core: the fit runs in a one-thread
//! rayon pool, with the defaults (each input's delay estimated, issue 17) and with the delays
//! held at 0 (`--input-delay none`). Run `cargo bench -p aerofit-sysid -- --quick`. Target
//! (issues 3 and 17): <= 50 ms with the delays estimated.

use aerofit_model::Axis;
use aerofit_sysid::{IdentifyConfig, Silent, identify_axis};
use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;

fn bench_identify(c: &mut Criterion) {
    let path = aerofit_testkit::bundled_flights_dir().join("us120_v19_id.parquet");
    let log = aerofit_flightlog::read(&path)
        .expect("bundled flight")
        .slice_time(0.0, 120.0)
        .expect("120 s");
    let flights = [log];
    let one_core = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .expect("a one-thread pool");
    for (name, cfg) in [
        (
            "identify_both_axes_120s_50hz_one_core",
            IdentifyConfig::default(),
        ),
        (
            "identify_both_axes_120s_50hz_one_core_input_delays_none",
            IdentifyConfig {
                input_delay: aerofit_sysid::delay::DelayChoice::Off,
                ..IdentifyConfig::default()
            },
        ),
    ] {
        c.bench_function(name, |b| {
            b.iter(|| {
                one_core.install(|| {
                    for axis in [Axis::Longitudinal, Axis::Lateral] {
                        black_box(
                            identify_axis(axis, &flights, &cfg, &mut Silent).expect("identifies"),
                        );
                    }
                })
            })
        });
    }
}

criterion_group!(benches, bench_identify);
criterion_main!(benches);
