//! `aerofit estimate`: a model and a flight in, estimate-v1 rows out.

use crate::exit::{Failure, bad_input, other};
use aerofit_airdata::{
    AIR_MASS_MODE_NAMES, AirDataError, AirDataTuning, AirMass, AirMassConfig, Architecture,
    DEFAULT_SETTLE_S, ErrorStats, EstimateRow, EstimatorConfig, ModelDynamics, ModelSchedule,
    QuantityStats, Reference, ReferenceKind, ReferenceRow, RunSummary, Turbulence,
    run_estimator_on_chunks,
};
use aerofit_flightlog::FlightLog;
use aerofit_model::{LinearModel, ModelSet};
use anyhow::anyhow;
use serde_json::{Value, json};
use std::io::Write;
use std::path::{Path, PathBuf};

/// `aerofit estimate` flags (cli-v1, plus `--tuning` and `--settle-s`).
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Model file (aerofit-linear-model) or model set (aerofit-model-set).
    #[arg(long)]
    model: PathBuf,
    /// The flight (flight-log-v1 with IMU, GPS, surfaces and rpm).
    flight: PathBuf,
    /// Output file (estimate-v1 CSV).
    #[arg(short = 'o', long = "output")]
    output: PathBuf,
    /// Print error statistics against the truth (or air data) columns on stdout, as JSON.
    #[arg(long)]
    json: bool,
    /// Filter architecture: cascaded (INS/GPS filter, then the air data filter; thesis Sec.
    /// 4.2) or single (one filter with the model and the raw IMU; thesis Sec. 4.1).
    #[arg(long, default_value = "cascaded")]
    architecture: String,
    /// Write an HTML report: estimates against the reference with the 3-sigma bands, error
    /// histograms, wind, NIS, active models.
    #[arg(long)]
    report: Option<PathBuf>,
    /// How rough the air is: `auto` (the default) finds it from the data, row by row (a
    /// multiple-model estimator over the three tunings; the output gives each one's
    /// probability); none, light or moderate fixes it (how fast the wind and the model's error
    /// may change).
    #[arg(long, default_value = "auto")]
    turbulence: String,
    /// Air data filter tuning (JSON, any subset of the keys, over the --turbulence preset;
    /// with `auto`, over each of the three).
    #[arg(long)]
    tuning: Option<PathBuf>,
    /// Also give `--json` statistics over the samples with the reference airspeed in
    /// LO:HI m/s (repeatable), e.g. `0:15` for the slow segment of a speed sweep.
    #[arg(long = "band")]
    bands: Vec<String>,
    /// Seconds after the filter starts that `--json` leaves out as the convergence transient.
    #[arg(long = "settle-s", default_value_t = DEFAULT_SETTLE_S)]
    settle_s: f64,
    #[arg(long = "sensor-positions", help = crate::sensors::HELP)]
    sensor_positions: Option<PathBuf>,
    /// Longest covariance step of the air data filter, in seconds (whole rows, one at
    /// least; 0 steps every row), or `auto` (the default): half the time constant of the
    /// models' fastest mode.
    #[arg(long = "covariance-step", default_value = "auto")]
    covariance_step: String,
}

/// Refuses a model of another aircraft than the flight's (when the flight's sidecar names it).
pub fn check_aircraft(log: &FlightLog, model_aircraft: &str, model: &Path) -> Result<(), Failure> {
    check_aircraft_of(log.meta(), log.source(), model_aircraft, model)
}

/// [`check_aircraft`] with the flight's sidecar `meta` and its file.
fn check_aircraft_of(
    meta: Option<&aerofit_flightlog::Meta>,
    flight: Option<&Path>,
    model_aircraft: &str,
    model: &Path,
) -> Result<(), Failure> {
    if let Some(flight_aircraft) = meta.and_then(|m| m.aircraft.as_deref())
        && flight_aircraft != model_aircraft
    {
        let flight = flight.map_or_else(|| "the flight".to_owned(), |p| p.display().to_string());
        return Err(bad_input(anyhow!(
            "{}: the model is of aircraft `{model_aircraft}` but {flight} was flown by `{flight_aircraft}`",
            model.display()
        )));
    }
    Ok(())
}

/// The shortest flight `estimate` takes [s]: the INS aligns, the air data filter starts, and
/// its statistics leave out a transient of 30 s; below a few tens of seconds there is nothing
/// to estimate honestly.
pub const MIN_FLIGHT_S: f64 = 20.0;

/// The estimate-v1 columns, then the health and state columns this build adds.
pub const COLUMNS: &[&str] = &[
    "time_s",
    "airspeed_mps",
    "alpha_rad",
    "beta_rad",
    "airspeed_sigma_mps",
    "alpha_sigma_rad",
    "beta_sigma_rad",
    "wind_n_mps",
    "wind_e_mps",
    "wind_d_mps",
    "wind_n_sigma_mps",
    "wind_e_sigma_mps",
    "wind_d_sigma_mps",
    "u_mps",
    "v_mps",
    "w_mps",
    "phi_rad",
    "theta_rad",
    "psi_rad",
    "aero_bias_x_mps2",
    "aero_bias_y_mps2",
    "aero_bias_z_mps2",
    "aero_bias_l_radps2",
    "aero_bias_m_radps2",
    "aero_bias_n_radps2",
    "nis",
    "update_accepted",
    "rejected_updates",
    "gps_rejected",
    "gps_age_s",
    "imu_spikes",
    "rpm_age_s",
    "stuck_input_s",
    "out_of_envelope",
    "model_lower",
    "model_upper",
    "model_upper_weight",
    "beyond_schedule",
    "consistent",
    "air_calm_probability",
    "air_light_probability",
    "air_moderate_probability",
    "model_extrapolated",
    "air_moderate_intensity",
    "air_moderate_roll_psd",
    "air_moderate_pitch_psd",
    "air_moderate_yaw_psd",
    "air_moderate_vertical_intensity",
];

/// Reads a model file (`aerofit-linear-model`) or a model set (`aerofit-model-set`) as the
/// estimator's schedule, with the aircraft it is of.
pub fn read_schedule(path: &Path) -> Result<(ModelSchedule, String), Failure> {
    let name = path.display().to_string();
    let text = std::fs::read_to_string(path)
        .map_err(|e| bad_input(anyhow!("{name}: cannot read the model file: {e}")))?;
    let format = serde_json::from_str::<Value>(&text)
        .ok()
        .and_then(|v| v.get("format").and_then(Value::as_str).map(str::to_owned));
    if format.as_deref() == Some(aerofit_model::FORMAT_MODEL_SET) {
        let set = ModelSet::from_json_str(&text, &name).map_err(bad_input)?;
        let schedule = ModelSchedule::from_set(&set, &name).map_err(bad_input)?;
        return Ok((schedule, set.aircraft));
    }
    let model = LinearModel::from_json_str(&text, &name).map_err(bad_input)?;
    let (dynamics, columns) = ModelDynamics::from_model(&model, &name).map_err(bad_input)?;
    Ok((ModelSchedule::single(dynamics, columns), model.aircraft))
}

/// One CSV row (empty cell for a missing value).
fn csv_row(r: &EstimateRow, out: &mut String) {
    use std::fmt::Write as _;
    let a = &r.air;
    let cells: [f64; COLUMNS.len()] = [
        r.time_s,
        a.airspeed_mps,
        a.alpha_rad,
        a.beta_rad,
        a.airspeed_sigma_mps,
        a.alpha_sigma_rad,
        a.beta_sigma_rad,
        a.wind_ned_mps.x,
        a.wind_ned_mps.y,
        a.wind_ned_mps.z,
        a.wind_sigma_mps.x,
        a.wind_sigma_mps.y,
        a.wind_sigma_mps.z,
        a.v_body_mps.x,
        a.v_body_mps.y,
        a.v_body_mps.z,
        a.euler.phi_rad,
        a.euler.theta_rad,
        a.euler.psi_rad,
        a.aero_bias[0],
        a.aero_bias[1],
        a.aero_bias[2],
        a.aero_bias[3],
        a.aero_bias[4],
        a.aero_bias[5],
        r.update.map_or(f64::NAN, |u| u.nis),
        r.update
            .map_or(f64::NAN, |u| f64::from(u8::from(u.accepted))),
        r.rejected_updates as f64,
        r.gps_rejected as f64,
        r.gps_age_s,
        r.imu_spikes as f64,
        r.rpm_age_s,
        r.stuck_input_s,
        f64::from(u8::from(r.out_of_envelope)),
        r.active.lower as f64,
        r.active.upper as f64,
        r.active.weight_upper,
        f64::from(u8::from(r.active.beyond_range)),
        r.consistent.map_or(f64::NAN, |c| f64::from(u8::from(c))),
        r.air_mass_probability.map_or(f64::NAN, |p| p[0]),
        r.air_mass_probability.map_or(f64::NAN, |p| p[1]),
        r.air_mass_probability.map_or(f64::NAN, |p| p[2]),
        f64::from(u8::from(r.extrapolated)),
        r.roughest.map_or(f64::NAN, |m| m.intensity),
        r.roughest.map_or(f64::NAN, |m| m.rate_disturbance_psd[0]),
        r.roughest.map_or(f64::NAN, |m| m.rate_disturbance_psd[1]),
        r.roughest.map_or(f64::NAN, |m| m.rate_disturbance_psd[2]),
        r.roughest.map_or(f64::NAN, |m| m.vertical_intensity),
    ];
    out.clear();
    for (i, v) in cells.iter().enumerate() {
        if i > 0 {
            out.push(',');
        }
        if v.is_finite() {
            let _ = write!(out, "{v}");
        }
    }
    out.push('\n');
}

/// What the estimator concluded about the air: per mode, its mean probability over the
/// rows and the share of rows it was the most likely in (`null` where the air was fixed).
fn air_mass_json(summary: &RunSummary) -> Value {
    let Some(a) = &summary.air_mass else {
        return Value::Null;
    };
    let modes: serde_json::Map<String, Value> = AIR_MASS_MODE_NAMES
        .iter()
        .zip(a.per_mode(summary.rows))
        .map(|(name, (mean, share))| {
            (
                (*name).to_owned(),
                json!({ "mean_probability": mean, "most_likely_share": share }),
            )
        })
        .collect();
    json!({
        "method": "switching multiple-model estimator over Filter 2 tuned for calm, light and moderate air",
        "modes": modes,
        "moderate_intensity": {
            "mean": a.roughest_intensity.mean(summary.rows),
            "max": a.roughest_intensity.max,
        },
        "moderate_vertical_intensity": {
            "mean": a.roughest_vertical_intensity.mean(summary.rows),
            "max": a.roughest_vertical_intensity.max,
        },
        "moderate_rate_disturbance_psd": {
            "axes": ["roll", "pitch", "yaw"],
            "unit": "rad^2/s^3",
            "mean": a.rate_disturbance_psd.map(|t| t.mean(summary.rows)),
            "max": a.rate_disturbance_psd.map(|t| t.max),
        },
    })
}

fn quantity_json(q: &QuantityStats) -> Value {
    json!({
        "rms": q.rms(),
        "max_abs": q.max_abs(),
        "mean": q.mean(),
        "inside_3sigma": q.fraction_inside_3sigma(),
        "samples": q.count(),
    })
}

/// The `--json` report.
pub fn stats_json(
    flight: &Path,
    model: &Path,
    architecture: &str,
    summary: &RunSummary,
    stats: Option<(&ErrorStats, &str)>,
) -> Value {
    let mut v = json!({
        "file": flight.display().to_string(),
        "model": model.display().to_string(),
        "architecture": architecture,
        "start_time_s": summary.start_time_s,
        "rows": summary.rows,
        "updates": summary.updates,
        "rejected_updates": summary.rejected_updates,
        "gps_rejected": summary.gps_rejected,
        "gps_fixes": summary.gps_fixes,
        "gps_position_only_fixes": summary.gps_position_only_fixes,
        "out_of_envelope_rows": summary.out_of_envelope_rows,
        "extrapolated_rows": summary.extrapolated_rows,
        "consistency": {
            "test": "windowed chi-square of Filter 2's normalised innovations, upper tail",
            "checked_rows": summary.consistency_checked_rows,
            "inconsistent_rows": summary.inconsistent_rows,
        },
        "air_mass": air_mass_json(summary),
        // The cascade's Filter 2 only (the single filter steps every row).
        "covariance_step": (architecture == "cascaded").then(|| json!({
            "limit_s": summary.covariance_step_limit_s,
            "steps": summary.covariance_steps,
            "fastest_mode_radps": summary.fastest_mode_radps,
        })),
    });
    if let Some((s, reference)) = stats {
        v["reference"] = json!(reference);
        v["transient"] = json!({
            "rule": "fixed time after the air data filter starts",
            "settle_s": s.settle_s,
            "from_time_s": s.from_time_s,
        });
        // A quantity the flight has no reference for (an air-data computer without a
        // sideslip vane) is left out.
        for (key, q) in [
            ("airspeed_mps", &s.airspeed),
            ("alpha_rad", &s.alpha),
            ("beta_rad", &s.beta),
        ] {
            if q.count() > 0 {
                v[key] = quantity_json(q);
            }
        }
        v["bands"] = Value::Array(
            s.bands
                .iter()
                .map(|b| {
                    json!({
                        "airspeed_band_mps": b.airspeed_band_mps,
                        "airspeed_mps": quantity_json(&b.airspeed),
                        "alpha_rad": quantity_json(&b.alpha),
                        "beta_rad": quantity_json(&b.beta),
                    })
                })
                .collect(),
        );
        if s.wind[0].count() > 0 {
            v["wind_n_mps"] = quantity_json(&s.wind[0]);
            v["wind_e_mps"] = quantity_json(&s.wind[1]);
            v["wind_d_mps"] = quantity_json(&s.wind[2]);
        }
    }
    v
}

fn estimator_failure(e: AirDataError) -> Failure {
    match e {
        AirDataError::FlightLog(_)
        | AirDataError::Model(_)
        | AirDataError::Tuning { .. }
        | AirDataError::NoAlignment { .. }
        | AirDataError::ImuGpsInconsistent { .. }
        | AirDataError::SingleNeedsGpsVelocity { .. } => bad_input(e),
        _ => other(e),
    }
}

/// Error statistics of a run and which reference columns they are against.
pub struct Evaluation {
    /// The statistics.
    pub stats: ErrorStats,
    /// `truth` or `air data`.
    pub reference: &'static str,
}

/// Rows per chunk when `estimate` streams a flight from its file (80 s at 50 Hz; 45
/// columns of it are 1.5 MB).
pub const CHUNK_ROWS: usize = 4096;

/// Runs the estimator on a flight that comes in `chunks` (a whole log is one), writing
/// estimate-v1 rows to `output` atomically and returning the summary and the error
/// statistics (`stats`, empty, says what to leave out and which bands to add; they come back
/// filled when the flight has a reference). Nothing is kept per row but the optional
/// report `trace` (decimated).
pub fn estimate_to_file<L: std::borrow::Borrow<FlightLog>>(
    chunks: impl IntoIterator<Item = Result<L, aerofit_flightlog::FlightLogError>>,
    schedule: &ModelSchedule,
    cfg: &EstimatorConfig,
    output: &Path,
    mut stats: ErrorStats,
    mut trace: Option<&mut crate::reports::EstimateTrace>,
    mut progress: Option<&mut crate::progress::Progress>,
) -> Result<(RunSummary, Option<Evaluation>), Failure> {
    let mut rows_done = 0u64;
    let mut reference_kind: Option<ReferenceKind> = None;
    let mut result: Option<Result<RunSummary, AirDataError>> = None;
    aerofit_flightlog::write_file_atomic(output, |file| {
        let mut w = std::io::BufWriter::new(file);
        writeln!(w, "{}", COLUMNS.join(","))?;
        let mut line = String::with_capacity(512);
        let run = run_estimator_on_chunks(
            chunks,
            schedule,
            cfg,
            |chunk| match Reference::from_log(chunk) {
                Some(r) => {
                    reference_kind.get_or_insert(r.kind());
                    (0..chunk.len()).map(|i| Some(r.at(i))).collect()
                }
                None => vec![None; chunk.len()],
            },
            |row, reference: Option<ReferenceRow>| {
                if let Some(r) = &reference {
                    stats.add_row(row, r);
                }
                if let Some(t) = trace.as_deref_mut() {
                    t.add(row);
                }
                rows_done += 1;
                if let Some(p) = progress.as_deref_mut()
                    && rows_done.is_multiple_of(512)
                {
                    p.set(rows_done, &format!("rows, t = {:.0} s", row.time_s));
                }
                csv_row(row, &mut line);
                w.write_all(line.as_bytes())
                    .map_err(|e| AirDataError::Output {
                        message: format!("writing {}: {e}", output.display()),
                    })
            },
        );
        let failed = run.is_err();
        result = Some(run);
        if failed {
            return Err(std::io::Error::other("the estimator failed"));
        }
        w.flush()
    })
    .map_err(|e| match result.take() {
        Some(Err(run_error)) => estimator_failure(run_error),
        _ => other(e),
    })?;
    let summary = result
        .ok_or_else(|| other(anyhow!("the estimator did not run")))?
        .map_err(estimator_failure)?;
    let kind = reference_kind.map(|k| match k {
        ReferenceKind::Truth => "truth",
        ReferenceKind::AirData => "air data",
    });
    Ok((
        summary,
        kind.map(|reference| Evaluation { stats, reference }),
    ))
}

/// Empty error statistics that leave out the first `settle_s` and add the airspeed `bands`.
pub fn error_stats(settle_s: f64, bands: &[[f64; 2]]) -> ErrorStats {
    bands
        .iter()
        .fold(ErrorStats::new(settle_s), |s, b| s.with_band(*b))
}

/// The report's summary table: per quantity the reference and the error statistics.
pub fn summary_rows(e: &Evaluation) -> Vec<Vec<String>> {
    let deg = 180.0 / std::f64::consts::PI;
    let s = &e.stats;
    let mut rows = Vec::new();
    for (name, q, scale, unit) in [
        ("airspeed", &s.airspeed, 1.0, "m/s"),
        ("alpha", &s.alpha, deg, "deg"),
        ("beta", &s.beta, deg, "deg"),
        ("wind north", &s.wind[0], 1.0, "m/s"),
        ("wind east", &s.wind[1], 1.0, "m/s"),
        ("wind down", &s.wind[2], 1.0, "m/s"),
    ] {
        if q.count() == 0 {
            continue;
        }
        rows.push(vec![
            name.to_owned(),
            e.reference.to_owned(),
            format!("{:.3} {unit}", q.rms() * scale),
            format!("{:+.3} {unit}", q.mean() * scale),
            format!("{:.3} {unit}", q.max_abs() * scale),
            format!("{:.1}%", 100.0 * q.fraction_inside_3sigma()),
        ]);
    }
    rows
}

/// Parses `--band LO:HI`.
fn parse_band(text: &str) -> Result<[f64; 2], Failure> {
    let parsed = text.split_once(':').and_then(|(a, b)| {
        let (a, b) = (a.trim().parse::<f64>().ok()?, b.trim().parse::<f64>().ok()?);
        (a.is_finite() && b.is_finite() && a < b).then_some([a, b])
    });
    parsed.ok_or_else(|| {
        bad_input(anyhow!(
            "--band `{text}`: expected LO:HI in m/s with LO < HI, e.g. 0:15"
        ))
    })
}

/// Runs `aerofit estimate`.
/// The air as `--turbulence` and `--tuning` give it, said on stderr.
fn air_mass(args: &Args, architecture: Architecture) -> Result<AirMass, Failure> {
    let patch = args
        .tuning
        .as_ref()
        .map(|p| {
            std::fs::read_to_string(p)
                .map(|text| (p, text))
                .map_err(|e| bad_input(anyhow!("{}: cannot read: {e}", p.display())))
        })
        .transpose()?;
    let over = |preset: AirDataTuning| match &patch {
        Some((p, text)) => AirDataTuning::from_json_str_over(text, &preset)
            .map_err(|e| bad_input(anyhow!("{}: {e}", p.display()))),
        None => Ok(preset),
    };
    if args.turbulence == "auto" && architecture == Architecture::Cascaded {
        let mut config = AirMassConfig::default();
        for t in &mut config.tunings {
            *t = over(t.clone())?;
        }
        eprintln!(
            "air: found from the data, row by row (modes calm, light and moderate turbulence, equally likely at the start, the air holding one for {:.0} s on average)",
            config.mean_sojourn_s
        );
        return Ok(AirMass::Estimated(config));
    }
    let turbulence = match args.turbulence.as_str() {
        "auto" => {
            eprintln!(
                "note: the single filter takes the air as calm (--turbulence light or moderate fixes another; only the cascade finds it from the data)"
            );
            Turbulence::None
        }
        name => Turbulence::from_name(name).ok_or_else(|| {
            bad_input(anyhow!(
                "--turbulence `{name}`: expected auto, none, light or moderate"
            ))
        })?,
    };
    Ok(AirMass::Fixed(over(AirDataTuning::for_turbulence(
        turbulence,
    ))?))
}

pub fn run(args: &Args) -> Result<(), Failure> {
    let architecture = Architecture::from_name(&args.architecture).ok_or_else(|| {
        bad_input(anyhow!(
            "--architecture `{}`: expected cascaded or single",
            args.architecture
        ))
    })?;
    if !(args.settle_s.is_finite() && args.settle_s >= 0.0) {
        return Err(bad_input(anyhow!(
            "--settle-s {}: expected a non-negative number of seconds",
            args.settle_s
        )));
    }
    let air_mass = air_mass(args, architecture)?;
    let (schedule, aircraft) = read_schedule(&args.model)?;
    let envelope = schedule.envelope_mps();
    if envelope.is_none() {
        eprintln!(
            "note: {}: a model has no envelope; the envelope is unknown, so no row is flagged out_of_envelope against it",
            args.model.display()
        );
    }
    let max_delay_s = schedule.max_input_delay_s();
    if max_delay_s > 0.0 {
        eprintln!(
            "input delays: up to {:.1} ms (the models' input_delay_s): each input acts its delay after it is logged",
            1e3 * max_delay_s
        );
    }
    let covariance_step_s = match args.covariance_step.as_str() {
        "auto" => None,
        text => Some(
            text.parse::<f64>()
                .ok()
                .filter(|s| s.is_finite() && *s >= 0.0)
                .ok_or_else(|| {
                    bad_input(anyhow!(
                        "--covariance-step `{text}`: expected auto or a non-negative number of \
                         seconds"
                    ))
                })?,
        ),
    };
    if covariance_step_s.is_some() && architecture == Architecture::Single {
        eprintln!(
            "note: --covariance-step sets the cascade's air data filter; the single filter steps its covariance every row"
        );
    }
    // Beyond the fastest mode's time constant the transition's series and the carried
    // 1-sigma no longer hold (the default is half of it).
    let fastest_mode_radps = schedule.fastest_mode_radps();
    let longest_s = 1.0 / fastest_mode_radps;
    if let Some(step_s) = covariance_step_s.filter(|s| *s > longest_s) {
        return Err(bad_input(anyhow!(
            "--covariance-step {step_s}: longer than the time constant of the models' fastest \
             mode ({longest_s:.3} s, {:.1} rad/s), where the covariance's series and the 1-sigma \
             carried between steps no longer hold; at most {longest_s:.3}",
            fastest_mode_radps
        )));
    }
    let cfg = EstimatorConfig {
        air_mass,
        architecture,
        covariance_step_s,
        ..EstimatorConfig::default()
    };
    let bands = args
        .bands
        .iter()
        .map(|b| parse_band(b))
        .collect::<Result<Vec<_>, _>>()?;
    let given = args
        .sensor_positions
        .as_deref()
        .map(crate::sensors::read_file)
        .transpose()?;
    let Some(report) = &args.report else {
        // No report: the flight streams from its file, a chunk of rows at a time (each
        // brought to the CG on its own: the gyro derivative is one-sided at a chunk's ends).
        let chunks = aerofit_flightlog::LogChunks::open(&args.flight, CHUNK_ROWS)
            .map_err(bad_input)?
            .with_min_duration(MIN_FLIGHT_S, "estimate");
        check_aircraft_of(chunks.meta(), Some(&args.flight), &aircraft, &args.model)?;
        let positions = crate::sensors::positions_in(chunks.meta(), given.as_ref(), &args.flight)?;
        crate::sensors::announce(None, positions.as_ref());
        let chunks = chunks.map(move |chunk| match &positions {
            Some((p, _)) => chunk.and_then(|log| p.corrected_to_cg(&log)),
            None => chunk,
        });
        let (summary, stats) = estimate_to_file(
            chunks,
            &schedule,
            &cfg,
            &args.output,
            error_stats(args.settle_s, &bands),
            None,
            Some(&mut crate::progress::Progress::new("estimate", None)),
        )?;
        return finish(args, &summary, stats.as_ref(), envelope);
    };
    // The report plots the flight's own columns too, so the log is read whole.
    let log = aerofit_flightlog::read(&args.flight).map_err(bad_input)?;
    log.require_min_duration(MIN_FLIGHT_S, "estimate")
        .map_err(bad_input)?;
    let log = crate::sensors::to_cg(vec![log], given.as_ref())?
        .0
        .remove(0);
    check_aircraft(&log, &aircraft, &args.model)?;
    let mut trace = crate::reports::EstimateTrace::for_rows(log.len());
    let (summary, stats) = estimate_to_file(
        std::iter::once(Ok(&log)),
        &schedule,
        &cfg,
        &args.output,
        error_stats(args.settle_s, &bands),
        Some(&mut trace),
        Some(&mut crate::progress::Progress::new("estimate", None)),
    )?;
    let rows = stats.as_ref().map(summary_rows).unwrap_or_default();
    let names: Vec<String> = (0..schedule.models().len())
        .map(|k| format!("{:.1} m/s", schedule.models()[k].airspeed_trim_mps))
        .collect();
    crate::reports::write(
        crate::reports::estimation(&args.flight, &log, &trace, &names, &rows, args.settle_s),
        report,
    )?;
    eprintln!("wrote {}", report.display());
    finish(args, &summary, stats.as_ref(), envelope)
}

/// What set the longest covariance step, for the closing lines.
fn covariance_step_said(args: &Args, summary: &RunSummary) -> String {
    let limit_ms = 1e3 * summary.covariance_step_limit_s;
    if args.covariance_step == "auto" {
        format!(
            "up to {limit_ms:.0} ms, half the fastest mode's time constant; --covariance-step S overrides"
        )
    } else {
        format!("up to {limit_ms:.0} ms, as --covariance-step gave")
    }
}

/// Prints the `--json` statistics (with the model's airspeed envelope, `null` when unknown)
/// and the closing line.
fn finish(
    args: &Args,
    summary: &RunSummary,
    stats: Option<&Evaluation>,
    envelope: Option<[f64; 2]>,
) -> Result<(), Failure> {
    if let Some(a) = &summary.air_mass {
        let said: Vec<String> = AIR_MASS_MODE_NAMES
            .iter()
            .zip(a.per_mode(summary.rows))
            .map(|(name, (mean, share))| {
                format!(
                    "{name} {:.0}% of rows (mean probability {mean:.2})",
                    100.0 * share
                )
            })
            .collect();
        eprintln!("air: most likely {}", said.join(", "));
        if a.roughest_intensity.max > 1.0 {
            eprintln!(
                "air: rougher than the moderate preset at times: its gusts taken up to {:.2} times the preset's (mean {:.2}) and its vertical wind up to {:.2} (mean {:.2}), from the moderate mode's innovations",
                a.roughest_intensity.max,
                a.roughest_intensity.mean(summary.rows),
                a.roughest_vertical_intensity.max,
                a.roughest_vertical_intensity.mean(summary.rows)
            );
        }
        let m = a.rate_disturbance_psd.map(|t| t.max);
        if m.iter().any(|q| *q >= a.rate_disturbance_unit_psd) {
            let mean = a.rate_disturbance_psd.map(|t| t.mean(summary.rows));
            eprintln!(
                "air: the air turns the aircraft (rotational gusts): the moderate mode's angular-acceleration noise roll / pitch / yaw up to {:.2e} / {:.2e} / {:.2e} rad^2/s^3 (mean {:.2e} / {:.2e} / {:.2e}), from its attitude innovations",
                m[0], m[1], m[2], mean[0], mean[1], mean[2]
            );
        }
    }
    if summary.covariance_steps > 0 {
        eprintln!(
            "air data filter: covariance stepped every {:.1} rows on average ({}; the models' fastest mode {:.1} rad/s)",
            summary.rows as f64 / summary.covariance_steps as f64,
            covariance_step_said(args, summary),
            summary.fastest_mode_radps
        );
    }
    if summary.extrapolated_rows > 0 {
        eprintln!(
            "model extrapolated on {:.1}% of rows (model_extrapolated 1): a rate, velocity component or input beyond how far the identification maneuvers took it (the model files' fit.<axis>.excursions and input_excursions); the cascade's bounds widen there",
            100.0 * summary.extrapolated_rows as f64 / summary.rows.max(1) as f64
        );
    }
    if summary.gps_position_only_fixes > 0 {
        eprintln!(
            "note: GPS without velocity on {} of {} fixes: Filter 1 updated on their position alone (the log has no gps_vn_mps, gps_ve_mps, gps_vd_mps)",
            summary.gps_position_only_fixes, summary.gps_fixes
        );
    }
    if args.json {
        let mut v = stats_json(
            &args.flight,
            &args.model,
            &args.architecture,
            summary,
            stats.map(|e| (&e.stats, e.reference)),
        );
        v["envelope_airspeed_mps"] = json!(envelope);
        println!("{}", serde_json::to_string_pretty(&v).map_err(other)?);
    }
    eprintln!(
        "wrote {} ({} rows; {} updates, {} rejected)",
        args.output.display(),
        summary.rows,
        summary.updates,
        summary.rejected_updates
    );
    Ok(())
}
