//! Synthetic air data estimation (thesis Ch. 4): Filter 1, the INS/GPS error-state EKF.
//!
//! [`Ins`] mechanises the IMU in a local NED frame and corrects it with GPS position and
//! velocity; its velocity, attitude and their covariance are what the air data filter
//! (Filter 2, thesis Sec. 4.2) takes as measurement and R. [`run_ins`] runs it over a
//! flight log. This crate never reads air data or truth columns: only IMU and GPS.
//! It is *not* a navigation-grade INS: flat, non-rotating earth (Earth rate, 7.3e-5 rad/s,
//! is below a consumer gyro's noise), no lever arms.
//!
//! # Equation map
//!
//! | thesis | item |
//! |---|---|
//! | (4.13) 15-state INS/GPS error model | [`Ins::predict`] |
//! | (4.16)-(4.27) measurement update, error reset | [`Ins::update_gps`] |
//! | (4.18) velocity and attitude covariance for Filter 2 | [`InsEstimate::v_att_cov`] |
#![deny(missing_docs)]

mod error;
mod ins;
mod run;

pub use error::AirDataError;
pub use ins::{GpsFix, Innovation, Ins, InsConfig, InsEstimate, idx};
pub use run::{InsTrack, run_ins};
