//! From axis fits to an `aerofit-linear-model` (model-file-v1).

use crate::kinematics::Kinematics;
use crate::{AxisFit, IdentifyConfig, IdentifyError, Observer, Silent, identify_axis};
use aerofit_flightlog::FlightLog;
use aerofit_model::{Axis, LinearModel, Trim};
use serde_json::json;

/// The model file of identified axes: their A, B, bias and standard errors, the trim (from
/// the first fit that has each value), the airspeed envelope seen, and the fit statistics
/// under `fit`. Provenance is the caller's to add.
pub fn assemble_model(fits: &[AxisFit], aircraft: &str) -> LinearModel {
    let mut trim = Trim::new();
    for fit in fits {
        for (name, value) in &fit.trim {
            // Body rates trim at zero by definition (the mean gyro over the trim window is
            // the gyro bias, removed from the perturbations but not a flight condition).
            if !matches!(name.as_str(), "p_radps" | "q_radps" | "r_radps")
                && trim.get(name).is_none()
            {
                trim.set(name, *value);
            }
        }
    }
    let low = fits
        .iter()
        .map(|f| f.airspeed_range_mps[0])
        .fold(f64::INFINITY, f64::min);
    let high = fits
        .iter()
        .map(|f| f.airspeed_range_mps[1])
        .fold(f64::NEG_INFINITY, f64::max);
    let mut model = LinearModel::new(aircraft, trim, [low, high]);
    // The kinematics of the fits (all axes are fitted with the same settings); linear, the
    // thesis's form, is left unsaid so that such files stay as they were.
    model.kinematics = fits
        .iter()
        .map(|f| f.kinematics)
        .find(|k| *k == aerofit_model::Kinematics::Nonlinear);
    let mut fit_json = serde_json::Map::new();
    for fit in fits {
        let am = fit.axis_model();
        match fit.axis {
            Axis::Longitudinal => model.longitudinal = Some(am),
            Axis::Lateral => model.lateral = Some(am),
        }
        fit_json.insert(
            fit.axis.key().to_owned(),
            json!({
                "outputs": fit.metrics,
                "iterations": fit.oe.iterations,
                "cost_history": fit.oe.cost_history,
                "r_hat": fit.oe.r_hat.iter().collect::<Vec<_>>(),
                "kinematics": fit.kinematics.to_string(),
                "kinematics_reason": fit.kinematics_reason,
                "trim_sources": fit.trim_sources.iter().map(ToString::to_string).collect::<Vec<_>>(),
                "inputs": fit.input_treatments.iter().enumerate().flat_map(|(f, ts)| ts.iter().map(move |t| json!({
                    "flight": f,
                    "input": t.input,
                    "hold": t.hold.to_string(),
                    "smoothing_samples": t.smoothing_samples,
                    "repeat_share": t.repeat_share,
                    "sharp_steps": t.sharp_steps,
                    "noise": t.noise,
                }))).collect::<Vec<_>>(),
                "input_delays": fit.delays.iter().map(|d| json!({
                    "input": d.input,
                    "delay_s": d.delay_s,
                    "std_s": d.std_s,
                    "status": d.to_string(),
                })).collect::<Vec<_>>(),
                "maneuvers": fit.maneuver_fits.iter().map(|m| json!({"flight": m.flight, "t0_s": m.window_s.0, "t1_s": m.window_s.1, "residual_ratio": m.residual_ratio, "airspeed_mps": m.airspeed_mps})).collect::<Vec<_>>(),
                "warnings": fit.warnings,
                "model_error": fit.model_error,
                "excursions": fit.excursions.iter().map(|(name, x)| (name.clone(), json!(x))).collect::<serde_json::Map<_, _>>(),
                "input_excursions": fit.input_excursions.iter().map(|(name, x)| (name.clone(), json!(x))).collect::<serde_json::Map<_, _>>(),
                "correlation": {
                    "parameters": fit.oe.theta_names[..fit.structure.n_shared()],
                    "matrix": (0..fit.correlation.nrows()).map(|i| fit.correlation.row(i).iter().copied().collect::<Vec<_>>()).collect::<Vec<_>>(),
                },
                "equation_error": {
                    "a": (0..4).map(|i| fit.equation_error.a.row(i).iter().copied().collect::<Vec<_>>()).collect::<Vec<_>>(),
                    "b": (0..4).map(|i| fit.equation_error.b.row(i).iter().copied().collect::<Vec<_>>()).collect::<Vec<_>>(),
                },
            }),
        );
    }
    model.fit = Some(serde_json::Value::Object(fit_json));
    model
}

/// Identifies `axes` from `flights`, each axis reported to its own
/// `observer_for(axis, kinematics)` (`auto` fits some twice, once with each kinematics).
///
/// With linear kinematics and `cfg.kinematics_auto`, the axes are identified with the linear
/// and again with the nonlinear kinematics ([`crate::kinematics`]), and the fit with the
/// higher likelihood is kept: with the same parameters the lower maximum-likelihood cost
/// summed over the axes is the better model of these data (a record that banks or pitches
/// far from its trim needs the terms the linear model's fixed entries leave out; one from a
/// linear simulator does not); where they keep different input delays, each parameter costs
/// one unit (Akaike's criterion). One that fails (no convergence, a model that cannot be
/// used) loses to one that does not. Without a vane (some air velocity unmeasured) the
/// nonlinear kinematics are tried only where the linear ones fail. One model file has one
/// kind of kinematics; each fit's `kinematics_reason` says which won and by how much.
///
/// # Errors
/// As [`identify_axis`].
pub fn identify_axes(
    flights: &[FlightLog],
    axes: &[Axis],
    cfg: &IdentifyConfig,
    observer_for: &mut dyn FnMut(Axis, Kinematics) -> Box<dyn Observer>,
) -> Result<Vec<AxisFit>, IdentifyError> {
    // Air data reconstructed from GPS once for every axis (and any refit), not per axis.
    let reconstructed = crate::identify::with_air_data(flights)?;
    let (flights, air_data_notes) = match &reconstructed {
        Some((logs, notes)) => (logs.as_slice(), notes.as_slice()),
        None => (flights, &[][..]),
    };
    let mut fits = fit_axes(flights, axes, cfg, observer_for)?;
    for fit in &mut fits {
        fit.warnings.splice(0..0, air_data_notes.iter().cloned());
    }
    Ok(fits)
}

/// [`identify_axes`] on flights with their air data.
fn fit_axes(
    flights: &[FlightLog],
    axes: &[Axis],
    cfg: &IdentifyConfig,
    observer_for: &mut dyn FnMut(Axis, Kinematics) -> Box<dyn Observer>,
) -> Result<Vec<AxisFit>, IdentifyError> {
    let mut fit_all = |cfg: &IdentifyConfig| {
        axes.iter()
            .map(|&axis| {
                identify_axis(
                    axis,
                    flights,
                    cfg,
                    observer_for(axis, cfg.kinematics).as_mut(),
                )
                .map_err(|e| (axis, e))
            })
            .collect::<Result<Vec<_>, _>>()
    };
    if !(cfg.kinematics == Kinematics::Linear && cfg.kinematics_auto) {
        return fit_all(cfg).map_err(|(_, e)| e);
    }
    let nonlinear_cfg = IdentifyConfig {
        kinematics: Kinematics::Nonlinear,
        ..cfg.clone()
    };
    let linear = fit_all(cfg);
    // The forcing's rate-velocity products need the whole air velocity: where a vane is
    // missing they would take its state at trim, so the nonlinear kinematics compete only
    // when the linear ones fail.
    use aerofit_flightlog::columns as col;
    let air_velocity_measured = flights.iter().all(|log| {
        [col::AIRSPEED, col::ALPHA, col::BETA]
            .iter()
            .all(|c| log.has(c))
    });
    let nonlinear = (air_velocity_measured || linear.is_err()).then(|| fit_all(&nonlinear_cfg));
    // A fit that failed (no convergence, a model that cannot be used, a divergence) loses
    // to one that did not.
    let why = |(axis, e): &(Axis, IdentifyError)| match e {
        IdentifyError::Oe { source, .. } => format!("the {} axis ended in {source}", axis.key()),
        _ => e.to_string(),
    };
    // The cost (N/2) ln det R summed over the axes, and the parameter count: the same for
    // both kinematics unless they keep different input delays, when Akaike's criterion
    // (cost plus count, in the cost's units) decides.
    let cost_and_count = |fits: &[AxisFit]| {
        fits.iter().fold((0.0, 0usize), |(c, k), f| {
            let delays = f
                .delays
                .iter()
                .filter(|d| d.status == crate::delay::DelayStatus::Estimated)
                .count();
            (
                c + f.oe.cost_history.last().copied().unwrap_or(f64::INFINITY),
                k + f.oe.theta.len() + delays,
            )
        })
    };
    let (mut fits, reason) = match (linear, nonlinear) {
        (Ok(lin), None) => (
            lin,
            "linear kinematics: without a vane the nonlinear ones' rate-velocity products would take the unmeasured air velocity at its trim".to_owned(),
        ),
        (Ok(lin), Some(Ok(nl))) => {
            let ((cost_lin, k_lin), (cost_nl, k_nl)) = (cost_and_count(&lin), cost_and_count(&nl));
            let (c_lin, c_nl) = (cost_lin + k_lin as f64, cost_nl + k_nl as f64);
            let mut costs = format!(
                "maximum-likelihood cost {cost_nl:.1} with the nonlinear kinematics against {cost_lin:.1} with the linear ones"
            );
            if k_lin == k_nl {
                costs.push_str(", for the same parameters");
            } else {
                costs.push_str(&format!(
                    ", with {k_nl} and {k_lin} parameters (Akaike's criterion {c_nl:.1} against {c_lin:.1})"
                ));
            }
            if c_nl < c_lin {
                (
                    nl,
                    format!("the nonlinear kinematics fit the data better: {costs}"),
                )
            } else {
                (
                    lin,
                    format!("the linear kinematics fit the data as well: {costs}"),
                )
            }
        }
        (Err(e), Some(Ok(nl))) => (
            nl,
            format!(
                "with the linear kinematics {}; identified with the nonlinear kinematics instead",
                why(&e)
            ),
        ),
        (Ok(lin), Some(Err(e))) => (
            lin,
            format!(
                "with the nonlinear kinematics {}; identified with the linear kinematics",
                why(&e)
            ),
        ),
        (Err(e), _) => return Err(e.1),
    };
    for fit in &mut fits {
        fit.kinematics_reason = Some(reason.clone());
    }
    Ok(fits)
}

/// Identifies `axes` from `flights` and assembles the model (no progress output): the fit
/// `aerofit identify` makes, for tools that call it without the CLI.
///
/// # Errors
/// As [`identify_axis`].
pub fn identify_model(
    flights: &[FlightLog],
    axes: &[Axis],
    cfg: &IdentifyConfig,
) -> Result<(LinearModel, Vec<AxisFit>), IdentifyError> {
    let fits = identify_axes(flights, axes, cfg, &mut |_, _| Box::new(Silent))?;
    let aircraft = flights
        .first()
        .and_then(|f| f.meta())
        .and_then(|m| m.aircraft.clone())
        .unwrap_or_else(|| "unknown".to_owned());
    Ok((assemble_model(&fits, &aircraft), fits))
}
