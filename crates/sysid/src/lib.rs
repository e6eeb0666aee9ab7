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

mod discretise;
mod error;
mod oe;
mod structure;

pub use discretise::{Discrete, discretise};
pub use error::OeError;
pub use oe::{Maneuver, OeConfig, OeResult, StopReason, fit, simulate};
pub use structure::{Parameters, Structure};
