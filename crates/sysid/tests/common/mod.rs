//! Helpers the identification test files share: the flights, labelled by name, and the
//! simulator's own linearisation to compare with.
#![allow(dead_code)]

use aerofit_flightlog::FlightLog;
use std::path::{Path, PathBuf};

/// The flight at `path`, its errors and labels naming it `name`.
pub fn read_as(path: &Path, name: &str) -> FlightLog {
    let mut log = aerofit_flightlog::read(path).unwrap_or_else(|e| panic!("{e}"));
    log.set_source(PathBuf::from(name));
    log
}

/// A bundled flight of `flights/` by file name.
pub fn bundled(name: &str) -> FlightLog {
    read_as(&aerofit_testkit::bundled_flights_dir().join(name), name)
}

/// A JSBSim flight of `flights/jsbsim/` by stem.
pub fn jsbsim(name: &str) -> FlightLog {
    read_as(&aerofit_testkit::jsbsim_flight(name), name)
}

/// Both axes of `log` identified with the default options, as `aerofit identify` does.
pub fn identify_defaults(log: &FlightLog) -> Vec<aerofit_sysid::AxisFit> {
    use aerofit_model::Axis;
    aerofit_sysid::identify_axes(
        std::slice::from_ref(log),
        &[Axis::Longitudinal, Axis::Lateral],
        &aerofit_sysid::IdentifyConfig::default(),
        &mut |_, _| Box::new(aerofit_sysid::Silent),
    )
    .unwrap_or_else(|e| {
        let name = log
            .source()
            .map(|p| p.display().to_string())
            .unwrap_or_default();
        panic!("{name}: {e}")
    })
}

/// Our simulator's linearisation of `aircraft` in straight and level flight at `v_mps`, at
/// the airframe's default altitude: the truth the bundled flights' fits are held to.
pub fn level_flight_linearisation(aircraft: &str, v_mps: f64) -> aerofit_model::LinearModel {
    use aerofit_flightsim::{TrimSpec, airframes, linear_model, trim};
    let airframe = airframes::by_name(aircraft).expect("airframe");
    let point = trim(
        &airframe,
        &TrimSpec {
            airspeed_mps: v_mps,
            bank_rad: 0.0,
            gamma_rad: 0.0,
            altitude_m: airframe.default_altitude_m,
        },
    )
    .expect("trims");
    linear_model(&airframe, &point)
}
