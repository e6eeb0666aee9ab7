//! Simulation speed: one RK4 step, and a whole flight with sensors (simulated seconds per
//! wall second = the elem/s of `flight_60s`). Run `cargo bench -p
//! aerofit-flightsim -- --quick` for a short run.

use aerofit_flightsim::{ManeuverKind, Scenario, TrimSpec, airframes, rk4_step, simulate, trim};
use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use nalgebra::Vector3;
use std::hint::black_box;

fn bench_step(c: &mut Criterion) {
    let airframe = airframes::ultrastick120();
    let point = trim(
        &airframe,
        &TrimSpec {
            airspeed_mps: 19.0,
            bank_rad: 0.0,
            gamma_rad: 0.0,
            altitude_m: 300.0,
        },
    )
    .expect("trims");
    let state = point.state(Vector3::new(0.0, 0.0, -300.0), 0.0, &Vector3::zeros());
    c.bench_function("rk4_step_ultrastick", |b| {
        b.iter(|| {
            rk4_step(
                &airframe,
                black_box(&state),
                &point.controls,
                &Vector3::zeros(),
                0.005,
            )
        })
    });
}

fn bench_flight(c: &mut Criterion) {
    let scenario = Scenario {
        maneuver: ManeuverKind::Doublets,
        duration_s: 60.0,
        sim_rate_hz: 200.0,
        ..Scenario::default()
    };
    let mut group = c.benchmark_group("simulate");
    // One element = one simulated second: criterion's elem/s is the real-time factor.
    group.throughput(Throughput::Elements(60));
    group.bench_function("flight_60s_ultrastick_200hz_with_sensors", |b| {
        b.iter(|| simulate(black_box(&scenario)).expect("flies"))
    });
    group.finish();
}

criterion_group!(benches, bench_step, bench_flight);
criterion_main!(benches);
