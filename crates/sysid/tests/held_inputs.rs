//! Known truth with inputs held between samples, as a flight computer logs its commands
//! (issue 17): flights simulated from a known linear model with zero-order-hold inputs,
//! through the whole identification (trim, maneuver split, input treatment, fit), with the
//! default options. The interval means and the 5-sample smoothing that suit sampled surface
//! positions would smear the exact steps and bias the derivatives; the identifier must see
//! from the data that the inputs are held.

use aerofit_flightlog::FlightLog;
use aerofit_model::Axis;
use aerofit_sysid::delay::{DelayChoice, DelayStatus};
use aerofit_sysid::inputs::{HoldChoice, InputHold, SmoothingChoice};
use aerofit_sysid::{
    IdentifyConfig, Maneuver, Parameters, Silent, identify_axis, simulate, validate_axis,
};
use nalgebra::{DMatrix, DVector};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

const G_MPS2: f64 = 9.80665;
const DT_S: f64 = 0.02;
/// Trim of thesis D.3: 19.2 m/s, alpha 4.47 deg, theta 5.47 deg.
const V0_MPS: f64 = 19.2;
const ALPHA0_DEG: f64 = 4.47;
const THETA0_DEG: f64 = 5.47;
/// Output noise 1-sigma: u, w [m/s], q [rad/s], theta [rad].
const NOISE_STD: [f64; 4] = [0.3, 0.3, 0.005, 0.004];

/// Table D.2's aerodynamic entries with the gravity entries of the D.3 trim.
fn truth() -> (DMatrix<f64>, DMatrix<f64>) {
    let theta0 = THETA0_DEG.to_radians();
    let a = DMatrix::from_row_slice(
        4,
        4,
        &[
            -0.437,
            -0.621,
            6.777,
            -G_MPS2 * theta0.cos(),
            -0.605,
            -4.236,
            18.149,
            -G_MPS2 * theta0.sin(),
            -0.112,
            -2.008,
            -3.535,
            0.0,
            0.0,
            0.0,
            1.0,
            0.0,
        ],
    );
    let b = DMatrix::from_row_slice(4, 2, &[13.444, 2e-3, -1.077, 0.0, -37.329, 0.0, 0.0, 0.0]);
    (a, b)
}

/// A 100 s record: 4 s of trim, then doublets and 3-2-1-1s of 0.35-0.6 s on the elevator and
/// rpm steps, each followed by its free response; commands held between samples.
fn flight(seed: u64) -> FlightLog {
    delayed_flight(seed, 0)
}

/// Substeps of the truth simulation per logged sample, so that a delay of a fraction of a
/// sample is simulated exactly.
const SUBSTEPS: usize = 4;

/// [`flight`] with the logged elevator command reaching the aircraft `delay_substeps` x
/// DT_S / SUBSTEPS later (held between its samples all the same).
fn delayed_flight(seed: u64, delay_substeps: usize) -> FlightLog {
    let n = 5000;
    let pulse = |t: f64, t0: f64, width: f64, pattern: &[f64]| -> f64 {
        let k = ((t - t0) / width).floor();
        if t < t0 || k as usize >= pattern.len() {
            0.0
        } else {
            pattern[k as usize]
        }
    };
    let u = DMatrix::from_fn(n, 2, |i, j| {
        let t = i as f64 * DT_S;
        if j == 0 {
            0.035
                * (pulse(t, 4.0, 0.35, &[1.0, -1.0])
                    + pulse(t, 20.0, 0.5, &[-1.0, 1.0])
                    + pulse(t, 36.0, 0.4, &[1.0, 1.0, 1.0, -1.0, -1.0, 1.0, -1.0])
                    + pulse(t, 60.0, 0.6, &[1.0, -1.0])
                    + pulse(t, 76.0, 0.45, &[-1.0, -1.0, -1.0, 1.0, 1.0, -1.0, 1.0]))
        } else {
            300.0
                * (pulse(t, 12.0, 3.0, &[1.0]) - pulse(t, 52.0, 3.0, &[1.0])
                    + pulse(t, 88.0, 3.0, &[0.6]))
        }
    });
    let (a, b) = truth();
    let p = Parameters {
        a,
        b,
        bias: vec![DVector::zeros(4)],
        x0: vec![DVector::zeros(4)],
    };
    // The truth at SUBSTEPS times the log's rate, each logged command held over its sample
    // interval and the elevator's shifted by the delay.
    let fine = DMatrix::from_fn(n * SUBSTEPS, 2, |i, j| {
        let lag = if j == 0 { delay_substeps } else { 0 };
        i.checked_sub(lag).map_or(0.0, |i| u[(i / SUBSTEPS, j)])
    });
    let x_fine = simulate(
        &p,
        0,
        &Maneuver::held(
            DT_S / SUBSTEPS as f64,
            fine,
            DMatrix::zeros(n * SUBSTEPS, 4),
        ),
    );
    let x = DMatrix::from_fn(n, 4, |i, j| x_fine[(i * SUBSTEPS, j)]);
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut noise = |j: usize| {
        let z: f64 = StandardNormal.sample(&mut rng);
        NOISE_STD[j] * z
    };
    let (alpha0, theta0) = (ALPHA0_DEG.to_radians(), THETA0_DEG.to_radians());
    let (u0, w0) = (V0_MPS * alpha0.cos(), V0_MPS * alpha0.sin());
    let mut columns: Vec<Vec<f64>> = (0..4).map(|_| Vec::with_capacity(n)).collect();
    for i in 0..n {
        let (u_b, w_b) = (u0 + x[(i, 0)] + noise(0), w0 + x[(i, 1)] + noise(1));
        columns[0].push(u_b.hypot(w_b));
        columns[1].push(w_b.atan2(u_b));
        columns[2].push(x[(i, 2)] + noise(2));
        columns[3].push(theta0 + x[(i, 3)] + noise(3));
    }
    let mut log = FlightLog::new((0..n).map(|i| i as f64 * DT_S).collect()).expect("time");
    log.push_column("elevator_rad", (0..n).map(|i| -0.076 + u[(i, 0)]).collect())
        .expect("elevator");
    log.push_column("rpm", (0..n).map(|i| 2000.0 + u[(i, 1)]).collect())
        .expect("rpm");
    for (name, values) in ["airspeed_mps", "alpha_rad", "gyro_y_radps", "theta_rad"]
        .iter()
        .zip(columns)
    {
        log.push_column(name, values).expect("column");
    }
    log
}

/// Share of the free entries within 3 of their own standard errors of the truth, over the
/// seeds, with `cfg`.
fn within_3_sigma(cfg: &IdentifyConfig, seeds: std::ops::Range<u64>) -> f64 {
    within_3_sigma_of(cfg, seeds, flight)
}

/// [`within_3_sigma`] on the flights `make` simulates for each seed.
fn within_3_sigma_of(
    cfg: &IdentifyConfig,
    seeds: std::ops::Range<u64>,
    make: impl Fn(u64) -> FlightLog,
) -> f64 {
    let (a_true, b_true) = truth();
    let (mut inside, mut total) = (0usize, 0usize);
    for seed in seeds {
        let fit = identify_axis(Axis::Longitudinal, &[make(seed)], cfg, &mut Silent)
            .unwrap_or_else(|e| panic!("seed {seed}: {e}"));
        for &(i, j) in &fit.structure.free_a {
            total += 1;
            inside +=
                usize::from((fit.a[(i, j)] - a_true[(i, j)]).abs() <= 3.0 * fit.a_std[(i, j)]);
        }
        for &(i, j) in &fit.structure.free_b {
            total += 1;
            inside +=
                usize::from((fit.b[(i, j)] - b_true[(i, j)]).abs() <= 3.0 * fit.b_std[(i, j)]);
        }
    }
    inside as f64 / total as f64
}

/// With the defaults the identifier sees that the commands are held (they repeat between
/// their steps), takes them as held and leaves them unsmoothed, and at least 90% of the free
/// entries over 20 seeds lie within 3 sigma of the truth (issue 17's line). Forcing the
/// treatment of a sampled position on the same flights is reported for comparison.
#[test]
fn held_commands_are_detected_and_the_truth_is_recovered_within_its_standard_errors() {
    let fit = identify_axis(
        Axis::Longitudinal,
        &[flight(1)],
        &IdentifyConfig::default(),
        &mut Silent,
    )
    .expect("identifies");
    for tr in &fit.input_treatments[0] {
        assert_eq!(tr.hold, InputHold::Zoh, "{tr}");
        assert_eq!(tr.smoothing_samples, 1, "{tr}");
    }
    let share = within_3_sigma(&IdentifyConfig::default(), 0..20);
    let as_positions = within_3_sigma(
        &IdentifyConfig {
            input_hold: HoldChoice::Linear,
            input_smoothing: SmoothingChoice::Samples(5),
            ..IdentifyConfig::default()
        },
        0..20,
    );
    eprintln!(
        "held inputs: {:.1}% of free entries within 3 sigma (taken as sampled positions: {:.1}%)",
        100.0 * share,
        100.0 * as_positions
    );
    assert!(share >= 0.9, "{:.1}% within 3 sigma", 100.0 * share);
}

/// Issue 17, item 2: the elevator command reaches the aircraft 30 ms (1.5 samples) after it
/// is logged. With the delays estimated (`--input-delay auto`) the identifier estimates that delay within 3 of its standard
/// errors of the truth on every seed, holds the rpm's (none) at 0 or finds it within 3 sigma
/// of 0, and recovers A and B as it does without a delay; with the delays off the same fit
/// leaves fewer entries within their standard errors of the truth.
#[test]
fn a_fractional_input_delay_is_estimated_with_its_standard_error() {
    let auto = IdentifyConfig {
        input_delay: DelayChoice::Auto,
        ..IdentifyConfig::default()
    };
    let delay_s = 6.0 * DT_S / SUBSTEPS as f64;
    let delayed = |seed: u64| delayed_flight(seed, 6);
    for seed in 0..5 {
        let fit = identify_axis(Axis::Longitudinal, &[delayed(seed)], &auto, &mut Silent)
            .unwrap_or_else(|e| panic!("seed {seed}: {e}"));
        let (elevator, rpm) = (&fit.delays[0], &fit.delays[1]);
        eprintln!("seed {seed}: {elevator}; {rpm}");
        assert_eq!(elevator.status, DelayStatus::Estimated, "{elevator}");
        assert!(
            (elevator.delay_s - delay_s).abs() <= 3.0 * elevator.std_s && elevator.std_s < 0.005,
            "{elevator}"
        );
        assert!(rpm.delay_s <= 3.0 * rpm.std_s, "{rpm}");
        if seed == 0 {
            // validate applies the model's delays: on another delayed flight the pitch rate
            // is predicted better with them than with the same model's delays removed.
            let trim = |name: &str| fit.trim_value(name);
            let theil_q = |model: &aerofit_model::AxisModel| {
                validate_axis(
                    Axis::Longitudinal,
                    model,
                    &trim,
                    &delayed(99),
                    &IdentifyConfig::default(),
                )
                .expect("validates")[2]
                    .theil_u
            };
            let model = fit.axis_model();
            let without = aerofit_model::AxisModel {
                input_delay_s: None,
                ..model.clone()
            };
            let (with_q, without_q) = (theil_q(&model), theil_q(&without));
            eprintln!("holdout q Theil U: {with_q:.3} with the delay, {without_q:.3} without");
            assert!(with_q < 0.9 * without_q, "{with_q} against {without_q}");
        }
    }
    let share = within_3_sigma_of(&auto, 0..10, delayed);
    let ignored = within_3_sigma_of(
        &IdentifyConfig {
            input_delay: DelayChoice::Off,
            ..IdentifyConfig::default()
        },
        0..10,
        delayed,
    );
    eprintln!(
        "30 ms elevator delay: {:.1}% of free entries within 3 sigma (delays off: {:.1}%)",
        100.0 * share,
        100.0 * ignored
    );
    assert!(share >= 0.9, "{:.1}% within 3 sigma", 100.0 * share);
    assert!(ignored < share, "{ignored} against {share}");
}
