//! Output-error identification of linear aircraft models (thesis Sec. 3.2.2).
//!
//! Given maneuvers (measured inputs and outputs sampled at a fixed interval) and a
//! [`Structure`] saying which entries of A, B and the bias are free, [`fit`] finds the
//! parameters that minimise
//!
//! $$ J(\theta) = \tfrac12 \sum_k v_k^\top R^{-1} v_k,\qquad v_k = z_k - y_k(\theta) $$
//!
//! by Gauss-Newton with the exact zero-order-hold discretisation of the model and analytic
//! output sensitivities, re-estimating R from the residuals until both converge, and reports
//! Cramer-Rao standard errors. It is *not* a flight-log reader or a model-file writer: the CLI
//! turns flights into [`Maneuver`]s and results into model files.
//!
//! # Equation map
//!
//! | thesis | item |
//! |---|---|
//! | (3.30) x_dot = A x + B u + bias | [`Structure`], [`discretise`] |
//! | (3.38) cost J | [`OeResult::cost_history`] |
//! | (3.40) Gauss-Newton information matrix M | [`fit`] |
//! | (3.41) parameter update | [`fit`] |
//! | (3.42) R from the residuals | [`fit`] |
#![deny(missing_docs)]

mod crb;
pub mod delay;
mod discretise;
mod equation_error;
mod error;
pub mod gps_air_data;
mod identify;
pub mod inputs;
pub mod kinematics;
pub mod model_error;
mod model_file;
mod oe;
pub mod plausibility;
pub mod prepare;
mod sensitivity;
mod stats;
mod structure;
#[cfg(feature = "argmin")]
pub mod trust_region;
mod validate;

pub use discretise::{Discrete, discretise};
pub use equation_error::equation_error;
pub use error::{IdentifyError, OeError};
pub use identify::{
    AccelOutputs, AxisFit, Entry, EntryValue, IdentifyConfig, ManeuverFit, TrimSource,
    axis_structure, identify_axis,
};
pub use model_file::{assemble_model, identify_axes, identify_model};
pub use oe::{
    IterationReport, Maneuver, Observer, OeConfig, OeMethod, OeResult, Silent, StopReason, fit,
    fit_observed, simulate, simulate_outputs,
};
pub use stats::{OutputMetrics, output_metrics};
pub use structure::{ExtraOutput, Parameters, Structure};
pub use validate::{InitialState, ManeuverTrace, Validation, validate_axis, validate_axis_traces};
