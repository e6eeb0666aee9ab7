//! Physical constants (SI).

/// Standard gravity g0 [m/s^2] (ISO 80000, also the ISA reference).
pub const G0_MPS2: f64 = 9.80665;

/// ISA sea-level density rho0 [kg/m^3].
pub const RHO0_KGPM3: f64 = 1.225;

/// ISA sea-level temperature T0 [K].
pub const T0_K: f64 = 288.15;

/// ISA sea-level pressure p0 [Pa].
pub const P0_PA: f64 = 101_325.0;

/// Specific gas constant of dry air R [J/(kg K)].
pub const R_AIR_JPKGK: f64 = 287.052_87;

/// ISA troposphere lapse rate [K/m] (temperature falls with height).
pub const LAPSE_KPM: f64 = 0.0065;

/// WGS-84 semi-major axis [m].
pub const WGS84_A_M: f64 = 6_378_137.0;

/// WGS-84 first eccentricity squared [-].
pub const WGS84_E2: f64 = 6.694_379_990_14e-3;

/// Earth rotation rate [rad/s] (WGS-84).
pub const OMEGA_EARTH_RADPS: f64 = 7.292_115e-5;
