//! Which linear model the air data filter uses at each step: one model, or a set scheduled by
//! airspeed (thesis Sec. 6.2).
//!
//! Filter 2 carries the full body velocity, not a perturbation from one trim, so changing the
//! model changes only the derivative: blending or switching never moves the state estimate.
//! The perturbations are taken from the blended trim (states and inputs alike), so the trim
//! shift is consistent with the blended matrices. With `linear` interpolation every matrix,
//! bias and trim value is interpolated between the two neighbouring trims, so the derivative
//! is continuous in airspeed; with `nearest` a hysteresis band keeps noise from switching
//! back and forth. The airspeed that schedules is the estimate smoothed over
//! [`SCHEDULE_SMOOTHING_TAU_S`], so gusts and noise do not make the model chatter.
//!
//! The scheduling variable. A linear model's dimensional derivatives scale with dynamic
//! pressure (forces and moments per control deflection as `q_bar`, damping derivatives as
//! `q_bar / V`), which argues for `dynamic_pressure_pa`: with it the blend follows how the
//! derivatives actually change between trims. Airspeed is what model-file-v1 names and what
//! the pilot flies; both are measured on the bundled sweep flight by the scheduling tests
//! (see the closing notes of issue 5). Density is not estimated: the flights of one set are
//! flown at one altitude, so `q_bar` is taken proportional to `V^2`.

use crate::AirDataError;
use crate::dynamics::{InputColumns, Inputs, ModelDynamics};
use aerofit_model::ModelSet;

/// How a set blends its models between two trims.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Interpolation {
    /// Linear in the scheduling variable.
    Linear,
    /// The nearest trim, with hysteresis.
    Nearest,
}

/// What the blend between two trims is linear in.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ScheduleVariable {
    /// True airspeed.
    Airspeed,
    /// Dynamic pressure (taken as proportional to the airspeed squared).
    DynamicPressure,
}

impl ScheduleVariable {
    /// The coordinate the blend is linear in, for airspeed `v_mps`.
    fn coordinate(self, v_mps: f64) -> f64 {
        match self {
            Self::Airspeed => v_mps,
            Self::DynamicPressure => v_mps * v_mps,
        }
    }
}

/// Time constant of the first-order smoothing of the scheduling airspeed \[s\]: long against
/// sample noise and short gusts, short against the tens of seconds a speed change takes.
pub const SCHEDULE_SMOOTHING_TAU_S: f64 = 1.0;

/// One model or a scheduled set, with the flight-log columns of its inputs.
#[derive(Clone, Debug, PartialEq)]
pub struct ModelSchedule {
    /// Models sorted by trim airspeed (at least one).
    models: Vec<ModelDynamics>,
    interpolation: Interpolation,
    variable: ScheduleVariable,
    columns: InputColumns,
}

/// Fraction of the distance between neighbouring trims by which the airspeed must pass the
/// midpoint before `nearest` switches (hysteresis).
const NEAREST_HYSTERESIS_FRACTION: f64 = 0.1;

/// Which model(s) are in use at one step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ActiveModels {
    /// Index of the lower model.
    pub lower: usize,
    /// Index of the upper model (== lower when one model is used).
    pub upper: usize,
    /// Weight of the upper model (0..1).
    pub weight_upper: f64,
    /// The airspeed lies outside the scheduled trims and the end model is held.
    pub beyond_range: bool,
}

impl ModelSchedule {
    /// One model.
    pub fn single(model: ModelDynamics, columns: InputColumns) -> Self {
        Self {
            models: vec![model],
            interpolation: Interpolation::Linear,
            variable: ScheduleVariable::Airspeed,
            columns,
        }
    }

    /// The schedule of a checked model set (sorted, distinct trims, same inputs).
    ///
    /// # Errors
    /// A member model cannot drive the estimator (named by its index in `source_name`).
    pub fn from_set(set: &ModelSet, source_name: &str) -> Result<Self, AirDataError> {
        let mut models = Vec::with_capacity(set.models.len());
        let mut columns = None;
        for (k, m) in set.models.iter().enumerate() {
            let (dynamics, cols) =
                ModelDynamics::from_model(m, &format!("{source_name} models[{k}]"))?;
            models.push(dynamics);
            columns.get_or_insert(cols);
        }
        let columns = columns.ok_or_else(|| {
            AirDataError::Model(aerofit_model::ModelError::Set {
                source_name: source_name.to_owned(),
                message: "a model set holds at least one model".to_owned(),
            })
        })?;
        let interpolation = match set.schedule.interpolation.as_str() {
            "nearest" => Interpolation::Nearest,
            _ => Interpolation::Linear,
        };
        let variable = match set.schedule.variable.as_str() {
            "dynamic_pressure_pa" => ScheduleVariable::DynamicPressure,
            _ => ScheduleVariable::Airspeed,
        };
        Ok(Self {
            models,
            interpolation,
            variable,
            columns,
        })
    }

    /// The same models, blended in `variable`.
    pub fn with_variable(mut self, variable: ScheduleVariable) -> Self {
        self.variable = variable;
        self
    }

    /// The same models, blended by `interpolation`.
    pub fn with_interpolation(mut self, interpolation: Interpolation) -> Self {
        self.interpolation = interpolation;
        self
    }

    /// The input columns every model reads.
    pub fn input_columns(&self) -> &InputColumns {
        &self.columns
    }

    /// The models, sorted by trim airspeed.
    pub fn models(&self) -> &[ModelDynamics] {
        &self.models
    }

    /// Each packed input's delay \[s\] at `airspeed_mps`: the models' delays interpolated
    /// linearly in trim airspeed, held beyond the end trims. (The delays of one aircraft's
    /// models differ by little, so the blend need not follow the schedule's own
    /// interpolation.)
    pub fn input_delays_at(&self, airspeed_mps: f64) -> Inputs {
        let models = &self.models;
        let n = models.len();
        let trim = |i: usize| models[i].airspeed_trim_mps;
        if n == 1 || airspeed_mps.is_nan() || airspeed_mps <= trim(0) {
            return models[0].input_delay_s;
        }
        if airspeed_mps >= trim(n - 1) {
            return models[n - 1].input_delay_s;
        }
        let j = (0..n - 1)
            .rev()
            .find(|&j| trim(j) <= airspeed_mps)
            .unwrap_or(0);
        let t = (airspeed_mps - trim(j)) / (trim(j + 1) - trim(j));
        models[j]
            .input_delay_s
            .lerp(&models[j + 1].input_delay_s, t)
    }

    /// The largest eigenvalue magnitude of any model's `[V_B; omega]` dynamics \[rad/s\]
    /// ([`ModelDynamics::fastest_mode_radps`]).
    pub fn fastest_mode_radps(&self) -> f64 {
        self.models
            .iter()
            .map(ModelDynamics::fastest_mode_radps)
            .fold(0.0, f64::max)
    }

    /// The longest delay of any input of any model \[s\].
    pub fn max_input_delay_s(&self) -> f64 {
        self.models
            .iter()
            .map(|m| m.input_delay_s.max())
            .fold(0.0, f64::max)
    }

    /// Lowest trim airspeed \[m/s\].
    pub fn lowest_trim_mps(&self) -> f64 {
        self.models[0].airspeed_trim_mps
    }

    /// Whether `airspeed_mps` lies inside some model's envelope. A model whose envelope is
    /// unknown (a file without one) holds everywhere: nothing is flagged against it.
    pub fn inside_envelope(&self, airspeed_mps: f64) -> bool {
        self.models.iter().any(|m| {
            m.envelope_airspeed_mps
                .is_none_or(|[low, high]| (low..=high).contains(&airspeed_mps))
        })
    }

    /// The union of the models' airspeed envelopes \[m/s\], or `None` when some model's
    /// envelope is unknown.
    pub fn envelope_mps(&self) -> Option<[f64; 2]> {
        let mut union = [f64::INFINITY, f64::NEG_INFINITY];
        for m in &self.models {
            let [low, high] = m.envelope_airspeed_mps?;
            union = [union[0].min(low), union[1].max(high)];
        }
        Some(union)
    }

    /// A cursor that remembers the last choice (for the hysteresis of `nearest`).
    pub fn cursor(&self) -> ScheduleCursor<'_> {
        ScheduleCursor {
            schedule: self,
            smoothed_mps: None,
            nearest: None,
            active: ActiveModels {
                lower: 0,
                upper: 0,
                weight_upper: 0.0,
                beyond_range: false,
            },
        }
    }
}

/// Stateful model lookup along a flight.
#[derive(Clone, Debug)]
pub struct ScheduleCursor<'a> {
    schedule: &'a ModelSchedule,
    smoothed_mps: Option<f64>,
    nearest: Option<usize>,
    active: ActiveModels,
}

impl ScheduleCursor<'_> {
    /// The model for the airspeed estimate `airspeed_mps`, `dt_s` after the previous call
    /// (the estimate is smoothed over [`SCHEDULE_SMOOTHING_TAU_S`] first).
    pub fn model_at(&mut self, airspeed_mps: f64, dt_s: f64) -> ModelDynamics {
        let smoothed = match self.smoothed_mps {
            Some(s) if airspeed_mps.is_finite() => {
                s + (1.0 - (-dt_s / SCHEDULE_SMOOTHING_TAU_S).exp()) * (airspeed_mps - s)
            }
            Some(s) => s,
            None => airspeed_mps,
        };
        self.smoothed_mps = Some(smoothed);
        let airspeed_mps = smoothed;
        let models = &self.schedule.models;
        let n = models.len();
        let trim = |i: usize| models[i].airspeed_trim_mps;
        let coordinate = |v: f64| self.schedule.variable.coordinate(v);
        if n == 1 || airspeed_mps <= trim(0) || airspeed_mps >= trim(n - 1) {
            let i = if n == 1 || airspeed_mps <= trim(0) {
                0
            } else {
                n - 1
            };
            self.active = ActiveModels {
                lower: i,
                upper: i,
                weight_upper: 0.0,
                beyond_range: n > 1 && (airspeed_mps < trim(0) || airspeed_mps > trim(n - 1)),
            };
            self.nearest = Some(i);
            return models[i];
        }
        // trim(j) <= V < trim(j + 1)
        let j = (0..n - 1)
            .rev()
            .find(|&j| trim(j) <= airspeed_mps)
            .unwrap_or(0);
        let t = (coordinate(airspeed_mps) - coordinate(trim(j)))
            / (coordinate(trim(j + 1)) - coordinate(trim(j)));
        match self.schedule.interpolation {
            Interpolation::Linear => {
                self.active = ActiveModels {
                    lower: j,
                    upper: j + 1,
                    weight_upper: t,
                    beyond_range: false,
                };
                models[j].lerp(&models[j + 1], t)
            }
            Interpolation::Nearest => {
                let candidate = if t < 0.5 { j } else { j + 1 };
                let keep = match self.nearest {
                    Some(prev) if prev == j || prev == j + 1 => {
                        // Switch only once past the midpoint by the hysteresis band.
                        let past = if prev == j { t - 0.5 } else { 0.5 - t };
                        if past > NEAREST_HYSTERESIS_FRACTION {
                            candidate
                        } else {
                            prev
                        }
                    }
                    _ => candidate,
                };
                self.nearest = Some(keep);
                self.active = ActiveModels {
                    lower: keep,
                    upper: keep,
                    weight_upper: 0.0,
                    beyond_range: false,
                };
                models[keep]
            }
        }
    }

    /// The model(s) the last lookup used.
    pub fn active(&self) -> ActiveModels {
        self.active
    }
}
