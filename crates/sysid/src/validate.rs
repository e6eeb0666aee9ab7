//! Validation: a model's prediction of a flight it was not fitted to.

use crate::delay::delayed;
use crate::identify::{
    IdentifyConfig, air_data, file_name, flights_theta_hint, maneuver_windows, smoothed_signals,
};
use crate::inputs::interval_value;
use crate::kinematics::{
    KinematicTrim, Kinematics, forcing, forcing_names, with_forcing, with_forcing_gains,
};
use crate::prepare::median_dt;
use crate::stats::{OutputMetrics, output_metrics};
use crate::{IdentifyError, Maneuver, Parameters, Structure, fit_observed, simulate};
use aerofit_flightlog::FlightLog;
use aerofit_model::{Axis, AxisModel};
use nalgebra::DMatrix;

/// How a validation starts each maneuver's simulation.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum InitialState {
    /// The first measured sample is the initial state; the model's own bias.
    FromData,
    /// Each maneuver's initial state and bias re-estimated (output error on those alone),
    /// as identification treats maneuvers; A and B stay the model's.
    Reestimated,
}

/// One maneuver of a validation: measured and predicted outputs, perturbations from trim.
#[derive(Clone, Debug, PartialEq)]
pub struct ManeuverTrace {
    /// Sample times [s].
    pub time_s: Vec<f64>,
    /// Measured outputs, one vector per state of the axis.
    pub measured: Vec<Vec<f64>>,
    /// The model's outputs.
    pub model: Vec<Vec<f64>>,
}

/// A model's prediction of a flight, with the metrics of each output.
#[derive(Clone, Debug, PartialEq)]
pub struct Validation {
    /// Metrics per output, over all maneuvers.
    pub metrics: Vec<OutputMetrics>,
    /// The maneuvers' time histories.
    pub maneuvers: Vec<ManeuverTrace>,
    /// How each maneuver was started.
    pub initial_state: InitialState,
}

/// Validation of an axis model on a flight: the model simulated from each maneuver's
/// measured inputs, with only the initial state and bias of each maneuver re-estimated,
/// against the measured outputs, as perturbations from the model's trim.
///
/// # Errors
/// As [`identify_axis`] for the flight data; an output-error failure of the re-estimation.
pub fn validate_axis(
    axis: Axis,
    model: &AxisModel,
    trim_of: &dyn Fn(&str) -> Option<f64>,
    log: &FlightLog,
    cfg: &IdentifyConfig,
) -> Result<Vec<OutputMetrics>, IdentifyError> {
    validate_axis_traces(axis, model, trim_of, log, cfg, InitialState::Reestimated)
        .map(|v| v.metrics)
}

/// [`validate_axis`] with the choice of initial state, returning the time histories too.
///
/// # Errors
/// As [`validate_axis`].
pub fn validate_axis_traces(
    axis: Axis,
    model: &AxisModel,
    trim_of: &dyn Fn(&str) -> Option<f64>,
    log: &FlightLog,
    cfg: &IdentifyConfig,
    initial_state: InitialState,
) -> Result<Validation, IdentifyError> {
    let (raw, signals, treatments) = smoothed_signals(axis, log, cfg)?;
    let windows = maneuver_windows(&raw, cfg);
    let axis_key = axis.key();
    if windows.is_empty() {
        return Err(IdentifyError::NoManeuvers {
            axis: axis_key,
            files: vec![file_name(log)],
        });
    }
    let n = 4;
    let m = model.inputs.len();
    let z_trim: Vec<f64> = model
        .states
        .iter()
        .map(|s| trim_of(s).unwrap_or(0.0))
        .collect();
    let u_trim: Vec<f64> = model
        .inputs
        .iter()
        .map(|s| trim_of(s).unwrap_or(0.0))
        .collect();
    let input_index: Vec<usize> = model
        .inputs
        .iter()
        .map(|name| signals.inputs.iter().position(|i| i == name))
        .collect::<Option<Vec<_>>>()
        .ok_or_else(|| {
            IdentifyError::FlightLog(aerofit_flightlog::FlightLogError::MissingColumns {
                file: log
                    .source()
                    .map(std::path::Path::to_path_buf)
                    .unwrap_or_default(),
                names: model
                    .inputs
                    .iter()
                    .filter(|i| !signals.inputs.contains(&i.as_str()))
                    .cloned()
                    .collect(),
            })
        })?;
    let dt = median_dt(&signals.time_s);
    // Each input over the whole record about the trim, delayed as the model says.
    let delay_samples: Vec<f64> = model.input_delays_s().iter().map(|d| d / dt).collect();
    let histories: Vec<Vec<f64>> = (0..m)
        .map(|j| {
            let i = input_index[j];
            (0..signals.u[i].len())
                .map(|k| interval_value(&signals.u[i], k, treatments[i].hold) - u_trim[j])
                .collect()
        })
        .collect();
    let maneuvers: Vec<Maneuver> = windows
        .iter()
        .map(|w| {
            let len = w.end - w.start;
            Maneuver {
                dt_s: dt,
                z: DMatrix::from_fn(len, n, |k, j| signals.z[j][w.start + k] - z_trim[j]),
                u: DMatrix::from_fn(len, m, |k, j| {
                    delayed(&histories[j], w.start + k, delay_samples[j])
                }),
            }
        })
        .collect();
    let mut maneuvers = maneuvers;
    let mut inputs = model.inputs.clone();
    let mut b = model.b_matrix();
    if cfg.kinematics == Kinematics::Nonlinear {
        // The same forcing identification fits with, about the model's trim (its body rates
        // trim at zero: a gyro bias stays in the measured rates).
        let trim = |name: &str| trim_of(name).unwrap_or(0.0);
        let theta0 = trim_of("theta_rad")
            .or_else(|| flights_theta_hint(std::slice::from_ref(log)))
            .unwrap_or(0.0);
        let kin = KinematicTrim {
            theta0_rad: theta0,
            phi0_rad: if axis == Axis::Lateral {
                trim("phi_rad")
            } else {
                0.0
            },
            uvw0_mps: air_data(&[trim("airspeed_mps"), trim("alpha_rad"), trim("beta_rad")])
                .uvw()
                .into(),
            pqr0_radps: [0.0; 3],
        };
        let fo = forcing(axis, log, &signals, &kin);
        for (man, w) in maneuvers.iter_mut().zip(&windows) {
            man.u = with_forcing(&man.u, &fo, w.start);
        }
        inputs.extend(forcing_names(axis));
        b = with_forcing_gains(&b);
    }
    let structure = Structure {
        states: model.states.clone(),
        inputs,
        free_a: Vec::new(),
        free_b: Vec::new(),
        free_bias: vec![0, 1, 2],
        estimate_x0: true,
        extra_outputs: Vec::new(),
    };
    let bias0 = model.bias_vector();
    let start = Parameters {
        a: model.a_matrix(),
        b,
        bias: vec![bias0; maneuvers.len()],
        x0: maneuvers
            .iter()
            .map(|man| man.z.row(0).transpose())
            .collect(),
    };
    let params = match initial_state {
        InitialState::FromData => start,
        InitialState::Reestimated => {
            fit_observed(&structure, &start, &maneuvers, &cfg.oe, &mut crate::Silent)
                .map_err(|source| IdentifyError::Oe {
                    axis: axis_key,
                    source,
                })?
                .params
        }
    };
    let mut z_all: Vec<Vec<f64>> = vec![Vec::new(); n];
    let mut y_all: Vec<Vec<f64>> = vec![Vec::new(); n];
    let mut traces = Vec::with_capacity(maneuvers.len());
    for (k, (man, w)) in maneuvers.iter().zip(&windows).enumerate() {
        let y = simulate(&params, k, man);
        for j in 0..n {
            z_all[j].extend(man.z.column(j).iter());
            y_all[j].extend(y.column(j).iter());
        }
        traces.push(ManeuverTrace {
            time_s: signals.time_s[w.start..w.end].to_vec(),
            measured: (0..n)
                .map(|j| man.z.column(j).iter().copied().collect())
                .collect(),
            model: (0..n)
                .map(|j| y.column(j).iter().copied().collect())
                .collect(),
        });
    }
    Ok(Validation {
        metrics: (0..n)
            .map(|j| output_metrics(&model.states[j], &z_all[j], &y_all[j]))
            .collect(),
        maneuvers: traces,
        initial_state,
    })
}
