//! Estimator speed: the full cascade (INS/GPS filter and air data filter) over a 300 s,
//! 50 Hz flight, and the single filter for comparison. Target: >= 2000x real time on one
//! core, i.e. <= 0.15 s per run. Run `cargo bench -p aerofit-airdata -- --quick`.

use aerofit_airdata::{
    AIR_MASS_MODE_NAMES, AIR_MASS_MODES, AirDataFilter, AirDataTuning, AirMass, Architecture,
    EstimatorConfig, ModelDynamics, ModelSchedule, NavMeasurement, run_estimator,
};
use aerofit_flightsim::{
    ManeuverKind, Scenario, TrimSpec, airframes, linear_model, simulate, trim,
};
use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;

fn bench_estimate(c: &mut Criterion) {
    let flight = simulate(&Scenario {
        maneuver: ManeuverKind::Mixed,
        duration_s: 300.0,
        ..Scenario::default()
    })
    .expect("simulates")
    .log;
    let af = airframes::ultrastick120();
    let spec = TrimSpec::straight_and_level(19.0, 300.0);
    let model = linear_model(&af, &trim(&af, &spec).expect("trims"));
    let (dynamics, columns) = ModelDynamics::from_model(&model, "us120").expect("model");
    let schedule = ModelSchedule::single(dynamics, columns);
    let mut group = c.benchmark_group("estimate_300s_50hz");
    // The cascade as it runs by default (the air found from the data: three modes of Filter
    // 2, the covariance stepped as the model's fastest mode allows), the same with the
    // covariance stepped every row, the cascade with the air fixed as calm (one Filter 2),
    // and the single filter.
    let calm = || AirMass::Fixed(AirDataTuning::default());
    for (name, architecture, air_mass, covariance_step_s) in [
        ("cascaded", Architecture::Cascaded, AirMass::default(), None),
        (
            "cascaded_covariance_every_row",
            Architecture::Cascaded,
            AirMass::default(),
            Some(0.0),
        ),
        ("cascaded_air_fixed", Architecture::Cascaded, calm(), None),
        ("single", Architecture::Single, calm(), None),
    ] {
        let cfg = EstimatorConfig {
            architecture,
            air_mass,
            covariance_step_s,
            ..EstimatorConfig::default()
        };
        group.bench_function(name, |b| {
            b.iter(|| {
                let mut last = 0.0;
                let summary = run_estimator(&flight, &schedule, &cfg, |row| {
                    last = row.air.airspeed_mps;
                    Ok(())
                })
                .expect("runs");
                black_box((summary, last))
            })
        });
    }
    group.finish();
    // Filter 2's time update alone, per mode's tuning: 50 steps (1 s at 50 Hz) from the trim.
    let mut group = c.benchmark_group("filter2_predict_50_steps");
    let nav = NavMeasurement {
        v_ned_mps: dynamics.v_trim_body_mps,
        quat_ned_body: nalgebra::UnitQuaternion::identity(),
        omega_body_radps: nalgebra::Vector3::zeros(),
        f_body_mps2: nalgebra::Vector3::new(0.0, 0.0, -9.81),
        cov: nalgebra::SMatrix::<f64, 9, 9>::identity() * 1e-4,
    };
    for (name, turbulence) in AIR_MASS_MODE_NAMES.iter().zip(AIR_MASS_MODES) {
        let start = AirDataFilter::new(
            AirDataTuning::for_turbulence(turbulence),
            &dynamics,
            &nav,
            &nalgebra::Vector3::zeros(),
        );
        let u = dynamics.u_trim;
        group.bench_function(*name, |b| {
            b.iter(|| {
                let mut f = start.clone();
                for _ in 0..50 {
                    f.predict(&dynamics, &u, 0.02);
                }
                black_box(f)
            })
        });
    }
    group.finish();
}

criterion_group!(benches, bench_estimate);
criterion_main!(benches);
