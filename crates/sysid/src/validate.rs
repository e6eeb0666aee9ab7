//! Validation: a model's prediction of a flight it was not fitted to.

use crate::delay::delayed;
use crate::identify::{
    IdentifyConfig, air_data, extra_output_columns, extra_outputs, file_name, flights_theta_hint,
    held_bias_row, maneuver_windows, mean_over, smoothed_signals,
};
use crate::inputs::interval_value;
use crate::kinematics::{
    KinematicTrim, Kinematics, apply_forcing, forcing, forcing_names, with_forcing_gains,
};
use crate::prepare::median_dt;
use crate::stats::{OutputMetrics, output_metrics};
use crate::{IdentifyError, Maneuver, Parameters, Structure, fit_observed, simulate_outputs};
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
    // A flight without air data gets them from GPS and attitude, as in identification.
    let reconstructed = crate::identify::with_air_data(std::slice::from_ref(log))?;
    let log = reconstructed.as_ref().map_or(log, |(logs, _)| &logs[0]);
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
    let sample_histories: Vec<Vec<f64>> = (0..m)
        .map(|j| {
            signals.u[input_index[j]]
                .iter()
                .map(|v| v - u_trim[j])
                .collect()
        })
        .collect();
    // A state the flight does not measure (v without a beta vane, u and w without an alpha
    // vane) is seen through the outputs that carry it, as in identification.
    let trim = |name: &str| trim_of(name).unwrap_or(0.0);
    let theta0 = trim_of("theta_rad")
        .or_else(|| flights_theta_hint(std::slice::from_ref(log)))
        .unwrap_or(0.0);
    let phi0 = if axis == Axis::Lateral {
        trim("phi_rad")
    } else {
        0.0
    };
    let uvw0 = air_data(&[trim("airspeed_mps"), trim("alpha_rad"), trim("beta_rad")]).uvw();
    let extra_columns = extra_output_columns(
        axis,
        !signals.unmeasured.is_empty(),
        cfg.accel_outputs.fitted(axis, std::slice::from_ref(log)),
    );
    log.require(&extra_columns)?;
    let extra_outputs = extra_outputs(axis, &extra_columns, uvw0.into(), theta0, phi0);
    let accel: Vec<&[f64]> = extra_outputs
        .iter()
        .map(|e| log.column(&e.name).unwrap_or_default())
        .collect();
    // Specific force about its mean over the quiet segment before the first input (the
    // record's mean without one), as identification takes it: the held bias row has no
    // bias to take up an offset. The airspeed about the model's trim.
    let reference = crate::prepare::auto_trim_window(&raw).unwrap_or(crate::prepare::Window {
        start: 0,
        end: signals.time_s.len(),
    });
    let accel_mean: Vec<f64> = accel
        .iter()
        .zip(&extra_outputs)
        .map(|(a, e)| match e.row {
            Some(_) => mean_over(a, reference),
            None => trim(&e.name),
        })
        .collect();
    let n_out = n + extra_outputs.len();
    let maneuvers: Vec<Maneuver> = windows
        .iter()
        .map(|w| {
            let len = w.end - w.start;
            Maneuver {
                dt_s: dt,
                z: DMatrix::from_fn(len, n_out, |k, j| {
                    if j < n {
                        signals.z[j][w.start + k] - z_trim[j]
                    } else {
                        accel[j - n][w.start + k] - accel_mean[j - n]
                    }
                }),
                u: DMatrix::from_fn(len, m, |k, j| {
                    delayed(&histories[j], w.start + k, delay_samples[j])
                }),
                u_direct: DMatrix::from_fn(len, m, |k, j| {
                    delayed(&sample_histories[j], w.start + k, delay_samples[j])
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
        let kin = KinematicTrim {
            theta0_rad: theta0,
            phi0_rad: phi0,
            uvw0_mps: uvw0.into(),
            pqr0_radps: [0.0; 3],
        };
        let fo = forcing(axis, log, &signals, &kin);
        for (man, w) in maneuvers.iter_mut().zip(&windows) {
            apply_forcing(man, &extra_outputs, n, &fo, w.start);
        }
        inputs.extend(forcing_names(axis));
        b = with_forcing_gains(&b);
    }
    let structure = Structure {
        states: model.states.clone(),
        inputs,
        free_a: Vec::new(),
        free_b: Vec::new(),
        // As in identification, the bias of an unmeasured state's row is held (it and a
        // constant offset of the state are not told apart).
        free_bias: (0..3)
            .filter(|&i| signals.unmeasured.is_empty() || i != held_bias_row(axis))
            .collect(),
        estimate_x0: true,
        extra_outputs,
        unmeasured: signals.unmeasured.clone(),
    };
    let bias0 = model.bias_vector();
    let start = Parameters {
        a: model.a_matrix(),
        b,
        bias: vec![bias0; maneuvers.len()],
        x0: maneuvers
            .iter()
            .map(|man| {
                let mut x0 = man.z.row(0).columns(0, n).transpose();
                for &i in &structure.unmeasured {
                    x0[i] = 0.0;
                }
                x0
            })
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
    let mut z_all: Vec<Vec<f64>> = vec![Vec::new(); n_out];
    let mut y_all: Vec<Vec<f64>> = vec![Vec::new(); n_out];
    let mut traces = Vec::with_capacity(maneuvers.len());
    for (k, (man, w)) in maneuvers.iter().zip(&windows).enumerate() {
        let y = simulate_outputs(&structure, &params, k, man);
        for j in 0..n_out {
            z_all[j].extend(man.z.column(j).iter());
            y_all[j].extend(y.column(j).iter());
        }
        traces.push(ManeuverTrace {
            time_s: signals.time_s[w.start..w.end].to_vec(),
            // An unmeasured state's trace is empty (NaN).
            measured: (0..n)
                .map(|j| {
                    if structure.is_measured(j) {
                        man.z.column(j).iter().copied().collect()
                    } else {
                        vec![f64::NAN; man.z.nrows()]
                    }
                })
                .collect(),
            model: (0..n)
                .map(|j| y.column(j).iter().copied().collect())
                .collect(),
        });
    }
    Ok(Validation {
        // The measured states, then what stands in for the unmeasured ones.
        metrics: (0..n_out)
            .filter(|&j| structure.is_measured(j))
            .map(|j| {
                let name = model
                    .states
                    .get(j)
                    .unwrap_or_else(|| &structure.extra_outputs[j - n].name);
                output_metrics(name, &z_all[j], &y_all[j])
            })
            .collect(),
        maneuvers: traces,
        initial_state,
    })
}
