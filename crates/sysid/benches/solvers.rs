//! The built-in Levenberg-Marquardt iteration against argmin's trust region (Steihaug's
//! subproblem) on the same maximum-likelihood cost, on the JSBSim identification flights
//! the defaults found hardest: iterations to the same convergence test, the cost reached,
//! and the time on one core. Run
//! `cargo bench -p aerofit-sysid --features argmin --bench solvers -- --quick`.

use aerofit_model::Axis;
use aerofit_sysid::kinematics::Kinematics;
use aerofit_sysid::{IdentifyConfig, OeConfig, OeMethod, Silent, identify_axis};
use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;

fn config(method: OeMethod) -> IdentifyConfig {
    IdentifyConfig {
        kinematics: Kinematics::Nonlinear,
        oe: OeConfig {
            method,
            max_iterations: 100,
            ..OeConfig::default()
        },
        ..IdentifyConfig::default()
    }
}

fn bench_solvers(c: &mut Criterion) {
    let one_core = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .expect("a one-thread pool");
    for name in ["us25e_v22_all", "us120_v18_all", "us120_v15_all"] {
        let log = aerofit_flightlog::read(&aerofit_testkit::jsbsim_flight(name)).expect("flight");
        let flights = [log];
        for (label, method) in [
            ("levenberg_marquardt", OeMethod::LevenbergMarquardt),
            ("argmin_trust_region", OeMethod::ArgminTrustRegion),
        ] {
            let mut cfg = config(method);
            match identify_axis(Axis::Longitudinal, &flights, &cfg, &mut Silent) {
                Ok(fit) => {
                    eprintln!(
                        "{name} longitudinal, {label}: {} iterations, cost {:.1}",
                        fit.oe.iterations,
                        fit.oe.cost_history.last().copied().unwrap_or(f64::NAN)
                    );
                    // argmin's trust region has no stopping test of its own: time it over
                    // the iterations it took to meet the built-in one.
                    if method == OeMethod::ArgminTrustRegion {
                        cfg.oe.max_iterations = fit.oe.iterations;
                    }
                }
                Err(e) => eprintln!("{name} longitudinal, {label}: {e:#}"),
            }
            c.bench_function(&format!("{name}_longitudinal_{label}_one_core"), |b| {
                b.iter(|| {
                    one_core.install(|| {
                        black_box(identify_axis(
                            Axis::Longitudinal,
                            &flights,
                            &cfg,
                            &mut Silent,
                        ))
                    })
                })
            });
        }
    }
}

criterion_group!(benches, bench_solvers);
criterion_main!(benches);
