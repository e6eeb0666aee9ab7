//! The two airframes: the thesis's simulated Cessna 172 and the Ultra Stick 120.

mod c172;
mod ultrastick120;

pub use c172::{C172Aero, c172};
pub use ultrastick120::{
    TableD2, UltraStickAero, calibrated, d3_trim_spec, table_d2_entries_of, table_d2_targets,
    ultrastick120,
};

use crate::Airframe;

/// Names accepted by [`by_name`] and `aerofit simulate --aircraft`.
pub const AIRFRAME_NAMES: &[&str] = &["ultrastick120", "c172"];

/// The airframe of a command-line name.
pub fn by_name(name: &str) -> Option<Airframe> {
    match name {
        "ultrastick120" => Some(ultrastick120()),
        "c172" => Some(c172()),
        _ => None,
    }
}

/// Non-dimensional body rates (p b / 2V, q c / 2V, r b / 2V), guarded at zero airspeed.
pub(crate) fn hat_rates(state: &crate::AeroState, geometry: &crate::Geometry) -> (f64, f64, f64) {
    let two_v = 2.0 * state.airspeed_mps.max(1.0);
    let w = state.omega_body_radps;
    (
        w.x * geometry.span_m / two_v,
        w.y * geometry.chord_m / two_v,
        w.z * geometry.span_m / two_v,
    )
}
