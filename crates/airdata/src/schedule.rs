//! Which linear model the air data filter uses at each step: one model, or a set scheduled by
//! airspeed (thesis Sec. 6.2).
//!
//! Filter 2 carries the full body velocity, not a perturbation from one trim, so changing the
//! model changes only the derivative: blending or switching never moves the state estimate.
//! With `linear` interpolation every matrix, bias and trim value (states and inputs) is
//! interpolated between the two neighbouring trims, so the derivative is continuous in
//! airspeed; with `nearest` a hysteresis band keeps noise from switching back and forth.

use crate::dynamics::{InputColumns, ModelDynamics};

/// How a set blends its models between two trims.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Interpolation {
    /// Linear in the scheduling variable.
    Linear,
    /// The nearest trim, with hysteresis.
    Nearest,
}

/// One model or a scheduled set, with the flight-log columns of its inputs.
#[derive(Clone, Debug, PartialEq)]
pub struct ModelSchedule {
    /// Models sorted by trim airspeed (at least one).
    models: Vec<ModelDynamics>,
    interpolation: Interpolation,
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
            columns,
        }
    }

    /// A set; `models` must be sorted by trim airspeed with distinct trims and share inputs
    /// (the model-set reader checks this).
    ///
    /// # Panics
    /// `models` is empty (an invariant the reader guarantees).
    pub fn set(
        models: Vec<ModelDynamics>,
        interpolation: Interpolation,
        columns: InputColumns,
    ) -> Self {
        assert!(
            !models.is_empty(),
            "invariant: a model set holds at least one model"
        );
        Self {
            models,
            interpolation,
            columns,
        }
    }

    /// The input columns every model reads.
    pub fn input_columns(&self) -> &InputColumns {
        &self.columns
    }

    /// The models, sorted by trim airspeed.
    pub fn models(&self) -> &[ModelDynamics] {
        &self.models
    }

    /// Lowest trim airspeed [m/s].
    pub fn lowest_trim_mps(&self) -> f64 {
        self.models[0].airspeed_trim_mps
    }

    /// The union of the models' airspeed envelopes [m/s].
    pub fn envelope_mps(&self) -> [f64; 2] {
        let low = self
            .models
            .iter()
            .map(|m| m.envelope_airspeed_mps[0])
            .fold(f64::INFINITY, f64::min);
        let high = self
            .models
            .iter()
            .map(|m| m.envelope_airspeed_mps[1])
            .fold(f64::NEG_INFINITY, f64::max);
        [low, high]
    }

    /// A cursor that remembers the last choice (for the hysteresis of `nearest`).
    pub fn cursor(&self) -> ScheduleCursor<'_> {
        ScheduleCursor {
            schedule: self,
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
    nearest: Option<usize>,
    active: ActiveModels,
}

impl ScheduleCursor<'_> {
    /// The model for airspeed `airspeed_mps`.
    pub fn model_at(&mut self, airspeed_mps: f64) -> ModelDynamics {
        let models = &self.schedule.models;
        let n = models.len();
        let trim = |i: usize| models[i].airspeed_trim_mps;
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
        let t = (airspeed_mps - trim(j)) / (trim(j + 1) - trim(j));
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
