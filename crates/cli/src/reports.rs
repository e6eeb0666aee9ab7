//! The HTML reports of `identify`, `validate`, `estimate` and `demo` (issue 6): what the field
//! looks at before trusting a model or an estimate. Angles are shown in degrees.

use crate::exit::{Failure, other};
use aerofit_airdata::EstimateRow;
use aerofit_flightlog::{FlightLog, columns as col};
use aerofit_model::{Axis, LinearModel};
use aerofit_report::{Report, Series, Shade};
use aerofit_sysid::{AxisFit, InitialState, OutputMetrics, Validation};
use std::path::Path;

/// Display scale and unit of a state or output name: radians become degrees.
fn display_unit(name: &str) -> (f64, String) {
    let deg = 180.0 / std::f64::consts::PI;
    if let Some(base) = name.strip_suffix("_radps") {
        (deg, format!("{base} [deg/s]"))
    } else if let Some(base) = name.strip_suffix("_rad") {
        (deg, format!("{base} [deg]"))
    } else if let Some(base) = name.strip_suffix("_mps2") {
        (1.0, format!("{base} [m/s^2]"))
    } else if let Some(base) = name.strip_suffix("_mps") {
        (1.0, format!("{base} [m/s]"))
    } else {
        (1.0, name.to_owned())
    }
}

fn metrics_table(report: &mut Report, metrics: &[OutputMetrics]) {
    let rows: Vec<Vec<String>> = metrics
        .iter()
        .map(|m| {
            let (scale, unit) = display_unit(&m.name);
            vec![
                unit,
                format!("{:.4}", m.rms * scale),
                format!("{:.4}", m.max_abs * scale),
                format!("{:.3}", m.theil_u),
                format!(
                    "{:.2} / {:.2} / {:.2}",
                    m.theil_bias, m.theil_variance, m.theil_covariance
                ),
                format!("{:.3}", m.r2),
                format!(
                    "{:.2} / {:.2} / {:.2}",
                    m.residual_autocorrelation[0],
                    m.residual_autocorrelation[1],
                    m.residual_autocorrelation[2]
                ),
            ]
        })
        .collect();
    report.table(
        &[
            "output (perturbation from trim)",
            "RMS error",
            "max error",
            "Theil U",
            "U bias / variance / covariance",
            "R^2",
            "residual autocorrelation, lags 1 / 5 / 25",
        ],
        &rows,
    );
}

/// Overlays of measured and model outputs, and the residuals, maneuver after maneuver on
/// one time axis.
fn overlays(report: &mut Report, states: &[String], validation: &Validation, flight: &str) {
    let mut time = Vec::new();
    let n = states.len();
    let mut measured = vec![Vec::new(); n];
    let mut model = vec![Vec::new(); n];
    for m in &validation.maneuvers {
        // A NaN between maneuvers breaks the lines.
        time.extend(m.time_s.iter().copied().chain([f64::NAN]));
        for j in 0..n {
            measured[j].extend(m.measured[j].iter().copied().chain([f64::NAN]));
            model[j].extend(m.model[j].iter().copied().chain([f64::NAN]));
        }
    }
    // Breaks on the time axis too: keep the NaN rows out of x by giving them the previous
    // time (their y is NaN, so nothing is drawn).
    for k in 1..time.len() {
        if time[k].is_nan() {
            time[k] = time[k - 1];
        }
    }
    for j in 0..n {
        let (scale, unit) = display_unit(&states[j]);
        let z: Vec<f64> = measured[j].iter().map(|v| v * scale).collect();
        let y: Vec<f64> = model[j].iter().map(|v| v * scale).collect();
        let e: Vec<f64> = z.iter().zip(&y).map(|(a, b)| a - b).collect();
        report.time_series(
            &format!("{flight}: {} measured and model", states[j]),
            "time [s]",
            &unit,
            &time,
            &[Series::line("measured", &z), Series::line("model", &y)],
        );
        report.time_series(
            &format!("{flight}: {} residual (measured - model)", states[j]),
            "time [s]",
            &unit,
            &time,
            &[Series::line("residual", &e)],
        );
    }
}

fn initial_state_note(initial: InitialState) -> &'static str {
    match initial {
        InitialState::FromData => {
            "Each maneuver starts from its first measured sample, with the model's own bias."
        }
        InitialState::Reestimated => {
            "Each maneuver's initial state and bias were re-estimated (A and B are the model's)."
        }
    }
}

/// The identification report: per axis the parameter table with standard errors, the
/// correlation heat map, the cost history, and measured against model on the
/// identification flights.
pub fn identification(
    model: &LinearModel,
    fits: &[AxisFit],
    validations: &[(String, Axis, Validation)],
) -> Report {
    let mut r = Report::new(&format!("Identification: {}", model.aircraft));
    r.paragraph(&format!(
        "Trim airspeed {:.2} m/s; {}. Output-error method (thesis Sec. 3.2.2) with Cramer-Rao standard errors corrected for coloured residuals.",
        model.trim.get("airspeed_mps").unwrap_or(f64::NAN),
        model.envelope_phrase()
    ));
    for fit in fits {
        r.heading(&format!(
            "{} axis ({} maneuvers, {} iterations)",
            fit.axis.key(),
            fit.windows.len(),
            fit.oe.iterations
        ));
        let n_shared = fit.structure.n_shared();
        let rows: Vec<Vec<String>> = (0..n_shared)
            .map(|k| {
                let (v, s) = (fit.oe.theta[k], fit.oe.theta_std[k]);
                vec![
                    fit.oe.theta_names[k].clone(),
                    format!("{v:.5e}"),
                    format!("{s:.3e}"),
                    format!("{:.1}%", 100.0 * s / v.abs().max(f64::MIN_POSITIVE)),
                ]
            })
            .collect();
        r.table(&["parameter", "estimate", "standard error", "std %"], &rows);
        for w in &fit.warnings {
            r.paragraph(&format!("warning: {w}"));
        }
        metrics_table(&mut r, &fit.metrics);
        if !fit.maneuver_fits.is_empty() {
            r.paragraph(
                "Maneuvers, each with its residual power per sample (every measured output over its noise variance R) over the axis's mean: one far above the rest has left the range where the linear model holds (--window leaves it out).",
            );
            let rows: Vec<Vec<String>> = fit
                .maneuver_fits
                .iter()
                .map(|m| {
                    vec![
                        m.flight.to_string(),
                        format!("{:.2}-{:.2}", m.window_s.0, m.window_s.1),
                        format!("{:.2}", m.residual_ratio),
                        format!("{:.1}-{:.1}", m.airspeed_mps[0], m.airspeed_mps[1]),
                    ]
                })
                .collect();
            r.table(
                &[
                    "flight",
                    "window [s]",
                    "residual power / mean",
                    "airspeed [m/s]",
                ],
                &rows,
            );
        }
        let names: Vec<String> = fit.oe.theta_names[..n_shared].to_vec();
        let matrix: Vec<Vec<f64>> = (0..fit.correlation.nrows())
            .map(|i| fit.correlation.row(i).iter().copied().collect())
            .collect();
        r.heatmap(
            &format!(
                "{}: parameter correlation (red +1, blue -1; columns numbered as the rows)",
                fit.axis.key()
            ),
            &names,
            &matrix,
        );
        let iterations: Vec<f64> = (0..fit.oe.cost_history.len()).map(|k| k as f64).collect();
        r.time_series(
            &format!("{}: convergence of the cost", fit.axis.key()),
            "iteration",
            "cost (N/2) ln det R",
            &iterations,
            &[Series::line("cost", &fit.oe.cost_history)],
        );
        for (flight, axis, v) in validations.iter().filter(|(_, a, _)| *a == fit.axis) {
            let states = &model
                .axis(*axis)
                .expect("invariant: a fitted axis is in the model")
                .states;
            r.subheading(&format!("{flight}: measured and model"));
            r.paragraph(initial_state_note(v.initial_state));
            overlays(&mut r, states, v, flight);
        }
    }
    r
}

/// The validation report: overlays and metrics on each flight.
pub fn validation(model: &LinearModel, results: &[(String, Axis, Validation)]) -> Report {
    let mut r = Report::new(&format!("Validation: {}", model.aircraft));
    r.paragraph(&format!(
        "Model trimmed at {:.2} m/s ({}), simulated from each flight's measured inputs and compared with its measured outputs, as perturbations from the model's trim. Theil U at or below 0.25-0.3 is the field's acceptance line.",
        model.trim.get("airspeed_mps").unwrap_or(f64::NAN),
        model.envelope_phrase()
    ));
    for (flight, axis, v) in results {
        r.heading(&format!("{flight}: {} axis", axis.key()));
        r.paragraph(initial_state_note(v.initial_state));
        metrics_table(&mut r, &v.metrics);
        let states = &model
            .axis(*axis)
            .expect("invariant: a validated axis is in the model")
            .states;
        overlays(&mut r, states, v, flight);
    }
    r
}

/// What the estimation report keeps of each row (every `stride`-th row).
#[derive(Clone, Debug, Default)]
pub struct EstimateTrace {
    stride: usize,
    seen: usize,
    row: Vec<usize>,
    time_s: Vec<f64>,
    value: [Vec<f64>; 3],
    sigma: [Vec<f64>; 3],
    wind: [Vec<f64>; 3],
    nis: Vec<f64>,
    nis_time_s: Vec<f64>,
    model_position: Vec<f64>,
    /// Stretches the consistency test flagged.
    inconsistent: Stretches,
    /// Stretches with the airspeed estimate beyond the models' envelope.
    out_of_envelope: Stretches,
    /// Stretches with the model extrapolated beyond the identification's excursions.
    extrapolated: Stretches,
    last_time_s: f64,
}

/// Stretches (start, end) \[s\] of the rows a flag marks, and the start of the one still
/// open.
#[derive(Clone, Debug, Default)]
struct Stretches {
    closed: Vec<(f64, f64)>,
    open_since_s: Option<f64>,
}

impl Stretches {
    /// Takes the flag of the row at `time_s`.
    fn add(&mut self, flagged: bool, time_s: f64) {
        match (flagged, self.open_since_s) {
            (true, None) => self.open_since_s = Some(time_s),
            (false, Some(t0)) => {
                self.closed.push((t0, time_s));
                self.open_since_s = None;
            }
            _ => {}
        }
    }

    /// The stretches, the open one closed at `last_time_s`.
    fn spans(&self, last_time_s: f64) -> Vec<(f64, f64)> {
        let mut spans = self.closed.clone();
        spans.extend(self.open_since_s.map(|t0| (t0, last_time_s)));
        spans
    }
}

/// Rows a trace keeps at most.
const TRACE_ROWS: usize = 20_000;

impl EstimateTrace {
    /// A trace for a flight of `rows` rows.
    pub fn for_rows(rows: usize) -> Self {
        Self {
            stride: rows.div_ceil(TRACE_ROWS).max(1),
            ..Self::default()
        }
    }

    /// Adds an estimator row.
    pub fn add(&mut self, r: &EstimateRow) {
        if let Some(u) = r.update {
            self.nis.push(u.nis);
            self.nis_time_s.push(r.time_s);
        }
        self.inconsistent.add(r.consistent == Some(false), r.time_s);
        self.out_of_envelope.add(r.out_of_envelope, r.time_s);
        self.extrapolated.add(r.extrapolated, r.time_s);
        self.last_time_s = r.time_s;
        self.seen += 1;
        if !(self.seen - 1).is_multiple_of(self.stride) {
            return;
        }
        let a = &r.air;
        self.row.push(r.row);
        self.time_s.push(r.time_s);
        for (k, (v, s)) in [
            (a.airspeed_mps, a.airspeed_sigma_mps),
            (a.alpha_rad, a.alpha_sigma_rad),
            (a.beta_rad, a.beta_sigma_rad),
        ]
        .into_iter()
        .enumerate()
        {
            self.value[k].push(v);
            self.sigma[k].push(s);
        }
        for k in 0..3 {
            self.wind[k].push(a.wind_ned_mps[k]);
        }
        self.model_position
            .push(r.active.lower as f64 + r.active.weight_upper);
    }
}

/// The estimation report: V, alpha, beta against the reference with the filter's 3-sigma
/// band, the errors with their bands and histograms, the wind, NIS, and the active models.
pub fn estimation(
    flight: &Path,
    log: &FlightLog,
    trace: &EstimateTrace,
    model_names: &[String],
    summary_rows: &[Vec<String>],
    settle_s: f64,
) -> Report {
    let flight_name = flight.file_name().map_or_else(
        || flight.display().to_string(),
        |n| n.to_string_lossy().into_owned(),
    );
    let mut r = Report::new(&format!("Air data estimate: {flight_name}"));
    r.paragraph("Estimated from IMU, GPS, surface positions and rpm only. Bands are the filter's own 3 sigma.");
    let inconsistent = trace.inconsistent.spans(trace.last_time_s);
    let out_of_envelope = trace.out_of_envelope.spans(trace.last_time_s);
    let extrapolated = trace.extrapolated.spans(trace.last_time_s);
    let total_s = |spans: &[(f64, f64)]| -> f64 { spans.iter().map(|(a, b)| b - a).sum() };
    r.paragraph(&format!(
        "Shaded red: the stretches where the windowed chi-square test of the filter's innovations finds them larger than its covariance allows (the consistent column is 0), {:.1} s in {} stretches. There the bounds should not be trusted. Shaded amber: the stretches where the airspeed estimate is beyond the models' envelope (the out_of_envelope column is 1), {:.1} s in {} stretches. There the model is extrapolated and the bounds are widened by the change of the dynamic pressure; they stand on the estimate's own airspeed. Shaded blue: the stretches where a rate, a velocity component or an input lies beyond how far the identification maneuvers took it (the model_extrapolated column is 1), {:.1} s in {} stretches. There the model's terms beyond that range are taken as uncertain by their own size, and the cascade's bounds widen with them.",
        total_s(&inconsistent),
        inconsistent.len(),
        total_s(&out_of_envelope),
        out_of_envelope.len(),
        total_s(&extrapolated),
        extrapolated.len()
    ));
    let shades = [
        Shade {
            spans: &inconsistent,
            name: "inconsistent",
        },
        Shade {
            spans: &out_of_envelope,
            name: "beyond the envelope",
        },
        Shade {
            spans: &extrapolated,
            name: "model extrapolated",
        },
    ];
    r.table(
        &[
            "quantity",
            "reference",
            "RMS error",
            "mean error",
            "max error",
            "inside 3 sigma",
        ],
        summary_rows,
    );
    let reference = |names: [&str; 3]| -> Option<[Vec<f64>; 3]> {
        let cols: Vec<&[f64]> = names.iter().map(|n| log.column(n)).collect::<Option<_>>()?;
        Some(std::array::from_fn(|k| {
            trace.row.iter().map(|&i| cols[k][i]).collect()
        }))
    };
    let truth = reference([col::TRUTH_AIRSPEED, col::TRUTH_ALPHA, col::TRUTH_BETA]);
    // Without truth, each quantity against its air-data column where the log has one.
    let (reference_values, reference_name): ([Option<Vec<f64>>; 3], &str) = match truth {
        Some(t) => (t.map(Some), "truth"),
        None => (
            [col::AIRSPEED, col::ALPHA, col::BETA].map(|name| {
                log.column(name)
                    .map(|c| trace.row.iter().map(|&i| c[i]).collect())
            }),
            "air data",
        ),
    };
    let deg = 180.0 / std::f64::consts::PI;
    let quantities = [
        ("airspeed", "V [m/s]", 1.0),
        ("angle of attack", "alpha [deg]", deg),
        ("sideslip", "beta [deg]", deg),
    ];
    for (k, (name, unit, scale)) in quantities.iter().enumerate() {
        r.heading(name);
        let est: Vec<f64> = trace.value[k].iter().map(|v| v * scale).collect();
        let three: Vec<f64> = trace.sigma[k].iter().map(|s| 3.0 * s * scale).collect();
        let hi: Vec<f64> = est.iter().zip(&three).map(|(e, s)| e + s).collect();
        let lo: Vec<f64> = est.iter().zip(&three).map(|(e, s)| e - s).collect();
        let mut series = vec![Series::line("estimate", &est)];
        let reference_scaled: Option<Vec<f64>> = reference_values[k]
            .as_ref()
            .map(|r| r.iter().map(|v| v * scale).collect());
        if let Some(reference) = &reference_scaled {
            series.push(Series::line(reference_name, reference));
        }
        series.push(Series::dashed("+3 sigma", &hi));
        series.push(Series::dashed("-3 sigma", &lo));
        r.time_series_shaded(
            &format!("{name}: estimate, {reference_name} and the filter's 3-sigma band"),
            "time [s]",
            unit,
            &trace.time_s,
            &series,
            &shades,
        );
        if let Some(reference) = &reference_scaled {
            let error: Vec<f64> = est.iter().zip(reference).map(|(e, t)| e - t).collect();
            r.band(
                &format!("{name}: error and the filter's 3-sigma bound"),
                ("time [s]", &format!("error {unit}")),
                &trace.time_s,
                &Series::line("error", &error),
                &three,
                "3 sigma",
                &shades,
            );
            // The histogram, like the statistics, leaves out the convergence transient.
            let t0 = trace.time_s.first().copied().unwrap_or(0.0) + settle_s;
            let settled: Vec<usize> = (0..error.len())
                .filter(|&i| trace.time_s[i] >= t0)
                .collect();
            let errors: Vec<f64> = settled.iter().map(|&i| error[i]).collect();
            let mean_sigma = settled
                .iter()
                .map(|&i| three[i] / 3.0)
                .filter(|s| s.is_finite())
                .sum::<f64>()
                / settled.len().max(1) as f64;
            r.histogram(&format!("{name}: error distribution after the first {settle_s} s against a Gaussian of the filter's mean sigma ({mean_sigma:.3})"), &format!("error {unit}"), &errors, mean_sigma);
        }
    }
    r.heading("wind");
    let truth_wind = reference([col::TRUTH_WIND_N, col::TRUTH_WIND_E, col::TRUTH_WIND_D]);
    let axes = ["north", "east", "down"];
    let mut wind_series: Vec<Series<'_>> = Vec::new();
    for (k, axis) in axes.iter().enumerate() {
        wind_series.push(Series::line(&format!("{axis} estimate"), &trace.wind[k]));
    }
    if let Some(t) = &truth_wind {
        for (k, axis) in axes.iter().enumerate() {
            wind_series.push(Series::dashed(&format!("{axis} truth"), &t[k]));
        }
    }
    r.time_series(
        "wind (air-mass velocity), NED",
        "time [s]",
        "wind [m/s]",
        &trace.time_s,
        &wind_series,
    );
    r.heading("filter health");
    r.time_series(
        "normalised innovation squared of each velocity-and-attitude update (6 dof; gate 27.9)",
        "time [s]",
        "NIS",
        &trace.nis_time_s,
        &[Series::line("NIS", &trace.nis)],
    );
    if model_names.len() > 1 {
        r.paragraph(&format!(
            "Models of the set, by position: {}",
            model_names
                .iter()
                .enumerate()
                .map(|(k, n)| format!("{k} = {n}"))
                .collect::<Vec<_>>()
                .join(", ")
        ));
        r.time_series(
            "active model (position in the set; between two integers, the blend)",
            "time [s]",
            "model position",
            &trace.time_s,
            &[Series::line("active model", &trace.model_position)],
        );
    }
    r
}

/// Writes a report atomically.
pub fn write(report: Report, path: &Path) -> Result<(), Failure> {
    let html = report.finish();
    aerofit_flightlog::write_file_atomic(path, |f| std::io::Write::write_all(f, html.as_bytes()))
        .map_err(other)
}
