//! A 6-DoF flight simulator with real sensor models, for testing identification and air data
//! estimation on flights whose truth is known.
//!
//! Flat-earth rigid-body dynamics (thesis (3.9), (3.10), quaternion attitude), the two
//! airframes of the thesis (the simulated Cessna 172 of Appendix A and the Ultra Stick 120 of
//! Appendix D), a trim solver, numerical linearisation into the model-file-v1 structure,
//! constant wind plus Dryden turbulence, servo and rpm dynamics, maneuvers flown open loop
//! on top of trim with simple holds in between, and the sensors of a small UAV. It is *not* a
//! general-purpose flight simulator: no ground, no engine model beyond a held rpm, no
//! aeroelasticity.
//!
//! # Example
//!
//! ```
//! use aerofit_flightsim::{airframes, trim, TrimSpec, linear_model};
//! let airframe = airframes::ultrastick120();
//! let point = trim(&airframe, &TrimSpec { airspeed_mps: 19.2, bank_rad: 0.0,
//!                                          gamma_rad: 0.0, altitude_m: 300.0 })?;
//! assert!(point.alpha_rad > 0.0 && point.alpha_rad < 0.2);
//! let model = linear_model(&airframe, &point);
//! assert_eq!(model.longitudinal.expect("lon").states[0], "u_mps");
//! # Ok::<(), aerofit_flightsim::SimError>(())
//! ```
//!
//! # Equation map
//!
//! | thesis | item |
//! |---|---|
//! | (3.9), (3.10) rigid-body EOM | [`derivatives`] |
//! | (3.11), (3.12) propeller thrust and torque | [`Propeller::thrust_torque`] |
//! | (3.13), (3.14) aerodynamic forces and moments | [`Airframe`]'s [`ForceModel`] impl |
//! | (3.16) Euler kinematics (linearisation) | [`linearise()`] |
//! | Table A.1, A.2 | [`airframes::c172`] |
//! | Tables D.1, D.2, D.3, eqs. (D.1), (D.2) | [`airframes::ultrastick120`] |
#![deny(missing_docs)]

mod airframe;
pub mod airframes;
mod autopilot;
mod eom;
mod error;
mod linearise;
mod maneuvers;
pub mod sensors;
mod simulate;
mod trim;
pub mod wind;

pub use airframe::{
    ActuatorLimits, AeroCoefficients, AeroModel, AeroState, Airframe, Controls, ForceModel,
    ForceMoment, Geometry, MassProperties, Propeller,
};
pub use autopilot::{Autopilot, Command, Gains, TrimTable};
pub use eom::{RigidBodyState, StateDerivative, aero_state, derivatives, rk4_step};
pub use error::SimError;
pub use linearise::{Linearisation, idx, linear_model, linearise};
pub use maneuvers::{
    FlightPlan, Input, InputAxis, InputSet, InputShape, ManeuverKind, Phase, PhaseMode,
    bank_limit_rad, flight_plan,
};
pub use simulate::{Scenario, SimOutput, simulate};
pub use trim::{TrimPoint, TrimSpec, stall_speed_mps, trim};
