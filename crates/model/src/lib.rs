//! Linear aircraft models and the versioned model-file JSON (`aerofit-linear-model`, and
//! `aerofit-model-set` for models at several trims scheduled by airspeed).
//!
//! A [`LinearModel`] is what the identifier writes and the estimator reads: per axis,
//! `x_dot = A x + B u + bias` in perturbations from a trim (model-file-v1). This crate parses
//! and checks the file (format, schema version, matrix shapes, finite entries, a trim value for
//! every state and input) so that every later stage can trust what it holds. It does not
//! identify, simulate or write files: the identifier, the simulator and the CLI do.
//!
//! # Example
//!
//! ```
//! use aerofit_model::{LinearModel, Axis};
//! let json = r#"{
//!   "format": "aerofit-linear-model", "schema_version": 1, "aircraft": "demo",
//!   "trim": {"airspeed_mps": 20.0, "u_mps": 20.0, "w_mps": 1.0, "q_radps": 0.0,
//!            "theta_rad": 0.05, "elevator_rad": -0.05, "rpm": 3000.0},
//!   "longitudinal": {
//!     "states": ["u_mps", "w_mps", "q_radps", "theta_rad"], "inputs": ["elevator_rad", "rpm"],
//!     "a": [[-0.1,0.1,-1.0,-9.8],[-0.6,-4.0,19.0,-0.5],[0.0,-2.0,-3.5,0.0],[0.0,0.0,1.0,0.0]],
//!     "b": [[0.0,0.002],[-1.0,0.0],[-37.0,0.0],[0.0,0.0]], "bias": [0.0,0.0,0.0,0.0]
//!   },
//!   "envelope": {"airspeed_mps": [18.0, 22.0]}
//! }"#;
//! let model = LinearModel::from_json_str(json, "inline")?;
//! let lon = model.axis(Axis::Longitudinal).expect("has longitudinal");
//! assert_eq!(lon.a_matrix()[(2, 1)], -2.0);
//! # Ok::<(), aerofit_model::ModelError>(())
//! ```
#![deny(missing_docs)]

mod error;
mod linear;
mod set;
mod trim;

pub use error::ModelError;
pub use linear::{
    Axis, AxisModel, Envelope, FORMAT_LINEAR_MODEL, Kinematics, LinearModel, MAX_INPUT_DELAY_S,
    PROPULSION_INPUTS, Provenance, SCHEMA_VERSION,
};
pub use set::{FORMAT_MODEL_SET, ModelSet, SCHEDULE_INTERPOLATIONS, SCHEDULE_VARIABLES, Schedule};
pub use trim::Trim;
