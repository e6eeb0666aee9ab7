//! Frames, rotations, the ISA atmosphere, air-data kinematics and constants.
//!
//! `aerofit-core` is the bottom of the aerofit workspace: plain `f64` maths with no I/O, used by
//! the simulator, the identifier and the estimator alike. It is *not* a navigation library: it
//! has the flat-earth and local-tangent-plane pieces the thesis needs, nothing more.
//!
//! # Conventions
//!
//! - Body axes: x forward, y right wing, z down. NED: north, east, down.
//! - Euler angles are 3-2-1 (yaw `psi`, then pitch `theta`, then roll `phi`).
//! - Rotations are named `c_<to>_<from>`: `v_body = c_body_ned * v_ned`.
//! - Quaternions are Hamilton, scalar first, named the same way: `quat_ned_body` rotates body
//!   vectors into NED (`v_ned = quat_ned_body * v_body`).
//! - Air-relative velocity in body axes `[u v w]`: `V = |[u v w]|`, `alpha = atan2(w, u)`,
//!   `beta = asin(v / V)` (flight-log-v1).
//!
//! # Example
//!
//! ```
//! use aerofit_core::{c_body_ned, euler_from_c_body_ned, Euler, AirData};
//! let att = Euler { phi_rad: 0.3, theta_rad: 0.1, psi_rad: -2.0 };
//! let c = c_body_ned(&att);
//! let back = euler_from_c_body_ned(&c);
//! assert!((back.phi_rad - 0.3).abs() < 1e-12);
//!
//! let air = AirData::from_uvw(&nalgebra::Vector3::new(19.14, 0.0, 1.49));
//! assert!((air.airspeed_mps - 19.198).abs() < 1e-3);
//! ```
//!
//! # Equation map
//!
//! | thesis | item |
//! |---|---|
//! | (3.16) Euler kinematics | [`euler_rates`] |
//! | (3.2) V, alpha, beta from body air velocity | [`AirData::from_uvw`] |
//! | (3.13), (3.14) dynamic pressure | [`Atmosphere::qbar_pa`] |
#![deny(missing_docs)]

mod airdata;
mod atmosphere;
mod constants;
mod geodesy;
mod rotation;

pub use airdata::AirData;
pub use atmosphere::Atmosphere;
pub use constants::*;
pub use geodesy::{GeodeticOrigin, ned_from_geodetic};
pub use rotation::{
    Euler, c_body_ned, euler_from_c_body_ned, euler_from_quat_ned_body, euler_rates,
    quat_ned_body_from_euler, wrap_pi,
};
