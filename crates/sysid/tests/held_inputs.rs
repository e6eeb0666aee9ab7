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
    simulated_flight(seed, delay_substeps, 0.0)
}

/// [`delayed_flight`] with noise of `elevator_noise_deg` 1-sigma on every logged elevator
/// command, which the aircraft then flies, held: a command logged as the flight computer
/// sent it, but no longer repeating between its steps.
fn simulated_flight(seed: u64, delay_substeps: usize, elevator_noise_deg: f64) -> FlightLog {
    let n = 5000;
    let mut input_rng = ChaCha8Rng::seed_from_u64(seed.wrapping_add(1_000_003));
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
            let z: f64 = StandardNormal.sample(&mut input_rng);
            elevator_noise_deg.to_radians() * z
                + 0.035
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
    monte_carlo(cfg, seeds, make).within_3_sigma
}

/// What the fits of a set of seeds say of the identifier's standard errors.
struct MonteCarlo {
    /// Share of the free entries within 3 of their own standard errors of the truth.
    within_3_sigma: f64,
    /// Per free entry, the scatter of the estimates over the seeds against their mean
    /// reported standard error.
    scatter_over_sigma: Vec<f64>,
}

/// Identifies the longitudinal axis from the flight `make` simulates for each seed, with
/// `cfg`, against the truth.
fn monte_carlo(
    cfg: &IdentifyConfig,
    seeds: std::ops::Range<u64>,
    make: impl Fn(u64) -> FlightLog,
) -> MonteCarlo {
    let (a_true, b_true) = truth();
    // Per seed, each free entry's error and standard error.
    let mut fits: Vec<Vec<(f64, f64)>> = Vec::new();
    for seed in seeds {
        let fit = identify_axis(Axis::Longitudinal, &[make(seed)], cfg, &mut Silent)
            .unwrap_or_else(|e| panic!("seed {seed}: {e}"));
        let a = fit
            .structure
            .free_a
            .iter()
            .map(|&(i, j)| (fit.a[(i, j)] - a_true[(i, j)], fit.a_std[(i, j)]));
        let b = fit
            .structure
            .free_b
            .iter()
            .map(|&(i, j)| (fit.b[(i, j)] - b_true[(i, j)], fit.b_std[(i, j)]));
        fits.push(a.chain(b).collect());
    }
    let entries: Vec<(f64, f64)> = fits.iter().flatten().copied().collect();
    let inside = entries.iter().filter(|(e, s)| e.abs() <= 3.0 * s).count();
    let n = fits.len() as f64;
    let scatter_over_sigma = (0..fits[0].len())
        .map(|k| {
            let mean = fits.iter().map(|f| f[k].0).sum::<f64>() / n;
            let var = fits.iter().map(|f| (f[k].0 - mean).powi(2)).sum::<f64>() / (n - 1.0);
            let sigma = fits.iter().map(|f| f[k].1).sum::<f64>() / n;
            var.sqrt() / sigma
        })
        .collect();
    MonteCarlo {
        within_3_sigma: inside as f64 / entries.len() as f64,
        scatter_over_sigma,
    }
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

/// Issue 17's held commands logged with 0.05 deg of noise, which the aircraft flies: the
/// command no longer repeats between its steps, so the identifier takes it as a sampled
/// position (interval mean) and the estimated delay takes up the half sample that the
/// interval mean leads a held command by (about 10 ms). With the defaults, over 20 seeds,
/// the three lines hold: at least 90% of the free entries within 3 sigma of the
/// truth, each entry's scatter between 0.67 and 1.5 of its reported sigma, and a holdout
/// Theil U at most 1.15x the true model's, on every output (the true model validated with
/// its inputs held, as they were flown). Measured: 97.7%, scatter 0.76-1.25, Theil U within
/// 2% of the truth's; without the delay (`--input-delay off`) 81.9% within 3 sigma.
#[test]
fn held_commands_logged_with_noise_meet_the_monte_carlo_lines() {
    let noisy = |seed: u64| simulated_flight(seed, 0, 0.05);
    let cfg = IdentifyConfig::default();
    let mc = monte_carlo(&cfg, 0..20, noisy);
    eprintln!(
        "noisy held inputs: {:.1}% within 3 sigma, scatter over sigma {:?}",
        100.0 * mc.within_3_sigma,
        mc.scatter_over_sigma
    );
    assert!(
        mc.within_3_sigma >= 0.9,
        "{:.1}%",
        100.0 * mc.within_3_sigma
    );
    for (k, r) in mc.scatter_over_sigma.iter().enumerate() {
        assert!((0.67..=1.5).contains(r), "entry {k}: scatter {r:.2} sigma");
    }
    // The delay is what carries it.
    let off = IdentifyConfig {
        input_delay: DelayChoice::Off,
        ..IdentifyConfig::default()
    };
    let without = monte_carlo(&off, 0..20, noisy).within_3_sigma;
    eprintln!("without the delay: {:.1}% within 3 sigma", 100.0 * without);
    assert!(
        without < mc.within_3_sigma,
        "{without} against {}",
        mc.within_3_sigma
    );
    let fit = identify_axis(Axis::Longitudinal, &[noisy(0)], &cfg, &mut Silent).expect("fits");
    let (a_true, b_true) = truth();
    let model = fit.axis_model();
    let true_model = aerofit_model::AxisModel {
        a: (0..4)
            .map(|i| (0..4).map(|j| a_true[(i, j)]).collect())
            .collect(),
        b: (0..4)
            .map(|i| (0..2).map(|j| b_true[(i, j)]).collect())
            .collect(),
        bias: vec![0.0; 4],
        input_delay_s: None,
        ..model.clone()
    };
    let (alpha0, theta0) = (ALPHA0_DEG.to_radians(), THETA0_DEG.to_radians());
    let true_trim = |name: &str| match name {
        "u_mps" => Some(V0_MPS * alpha0.cos()),
        "w_mps" => Some(V0_MPS * alpha0.sin()),
        "q_radps" => Some(0.0),
        "theta_rad" => Some(theta0),
        "elevator_rad" => Some(-0.076),
        "rpm" => Some(2000.0),
        _ => None,
    };
    let held = IdentifyConfig {
        input_hold: HoldChoice::Zoh,
        ..IdentifyConfig::default()
    };
    for seed in 100..103 {
        let holdout = noisy(seed);
        let fitted = validate_axis(
            Axis::Longitudinal,
            &model,
            &|n| fit.trim_value(n),
            &holdout,
            &cfg,
        )
        .expect("validates");
        let true_u = validate_axis(Axis::Longitudinal, &true_model, &true_trim, &holdout, &held)
            .expect("validates");
        for (f, t) in fitted.iter().zip(&true_u) {
            eprintln!(
                "holdout {seed}: Theil U {:.3} against the truth's {:.3}",
                f.theil_u, t.theil_u
            );
            assert!(
                f.theil_u <= 1.15 * t.theil_u,
                "{:.3} against {:.3}",
                f.theil_u,
                t.theil_u
            );
        }
    }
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
