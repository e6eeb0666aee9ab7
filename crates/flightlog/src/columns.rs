//! Column names of flight-log-v1, one `const` per column the spec names.
//!
//! Every name carries its unit (`_radps`, `_mps2`, `_rad`, `_deg`, `_m`, `_mps`, `_n`);
//! the only unitless ones are `rpm` (rev/min) and `throttle` (0..1). Use these constants
//! instead of string literals so that a typo is a compile error.
//!
//! ```
//! use aerofit_flightlog::columns;
//! assert_eq!(columns::GYRO_X, "gyro_x_radps");
//! assert!(columns::is_sparse(columns::GPS_LAT_DEG));
//! assert!(!columns::is_sparse(columns::GYRO_X));
//! assert!(columns::is_spec_column(columns::TRUTH_AIRSPEED));
//! ```

/// Sample time, s, strictly increasing (need not be uniform). The only required column.
pub const TIME_S: &str = "time_s";

/// Measured body roll rate p, rad/s.
pub const GYRO_X: &str = "gyro_x_radps";
/// Measured body pitch rate q, rad/s.
pub const GYRO_Y: &str = "gyro_y_radps";
/// Measured body yaw rate r, rad/s.
pub const GYRO_Z: &str = "gyro_z_radps";

/// Measured specific force along body x, m/s² (gravity excluded).
pub const ACCEL_X: &str = "accel_x_mps2";
/// Measured specific force along body y, m/s² (gravity excluded).
pub const ACCEL_Y: &str = "accel_y_mps2";
/// Measured specific force along body z, m/s² (level flight reads ≈ −9.81).
pub const ACCEL_Z: &str = "accel_z_mps2";

/// Measured elevator deflection, rad, positive trailing edge down.
pub const ELEVATOR: &str = "elevator_rad";
/// Measured aileron deflection, rad, positive for a right-wing-down rolling moment.
pub const AILERON: &str = "aileron_rad";
/// Measured rudder deflection, rad, positive trailing edge left.
pub const RUDDER: &str = "rudder_rad";

/// Measured propeller speed, rev/min. Sparse: empty on rows without a new sample.
pub const RPM: &str = "rpm";
/// Thrust, N, where the aircraft measures or models it instead of rpm.
pub const THRUST_N: &str = "thrust_n";
/// Fan speed N1 of a jet, % (mean of the engines), where neither rpm nor thrust is logged.
pub const ENGINE_N1: &str = "engine_n1_pct";
/// Throttle command, 0..1.
pub const THROTTLE: &str = "throttle";

/// GPS latitude, deg, WGS-84. Sparse: empty on rows without a new fix.
pub const GPS_LAT_DEG: &str = "gps_lat_deg";
/// GPS longitude, deg, WGS-84. Sparse.
pub const GPS_LON_DEG: &str = "gps_lon_deg";
/// GPS height above the WGS-84 ellipsoid, m. Sparse.
pub const GPS_ALT_M: &str = "gps_alt_m";
/// GPS north velocity, m/s. Sparse.
pub const GPS_VN: &str = "gps_vn_mps";
/// GPS east velocity, m/s. Sparse.
pub const GPS_VE: &str = "gps_ve_mps";
/// GPS down velocity, m/s. Sparse.
pub const GPS_VD: &str = "gps_vd_mps";

/// INS roll attitude φ, rad.
pub const PHI: &str = "phi_rad";
/// INS pitch attitude θ, rad.
pub const THETA: &str = "theta_rad";
/// INS heading ψ, rad.
pub const PSI: &str = "psi_rad";

/// Conventional (pitot-static) airspeed, m/s.
pub const AIRSPEED: &str = "airspeed_mps";
/// Angle of attack from a vane, rad.
pub const ALPHA: &str = "alpha_rad";
/// Sideslip angle from a vane, rad.
pub const BETA: &str = "beta_rad";

/// Simulation truth: true airspeed, m/s.
pub const TRUTH_AIRSPEED: &str = "truth_airspeed_mps";
/// Simulation truth: angle of attack, rad.
pub const TRUTH_ALPHA: &str = "truth_alpha_rad";
/// Simulation truth: sideslip angle, rad.
pub const TRUTH_BETA: &str = "truth_beta_rad";
/// Simulation truth: air-relative body velocity u, m/s.
pub const TRUTH_U: &str = "truth_u_mps";
/// Simulation truth: air-relative body velocity v, m/s.
pub const TRUTH_V: &str = "truth_v_mps";
/// Simulation truth: air-relative body velocity w, m/s.
pub const TRUTH_W: &str = "truth_w_mps";
/// Simulation truth: body roll rate p relative to the Earth, rad/s.
pub const TRUTH_P: &str = "truth_p_radps";
/// Simulation truth: body pitch rate q relative to the Earth, rad/s.
pub const TRUTH_Q: &str = "truth_q_radps";
/// Simulation truth: body yaw rate r relative to the Earth, rad/s.
pub const TRUTH_R: &str = "truth_r_radps";
/// Simulation truth: roll attitude φ, rad.
pub const TRUTH_PHI: &str = "truth_phi_rad";
/// Simulation truth: pitch attitude θ, rad.
pub const TRUTH_THETA: &str = "truth_theta_rad";
/// Simulation truth: heading ψ, rad.
pub const TRUTH_PSI: &str = "truth_psi_rad";
/// Simulation truth: air-mass velocity north (where the air moves to), m/s.
pub const TRUTH_WIND_N: &str = "truth_wind_n_mps";
/// Simulation truth: air-mass velocity east, m/s.
pub const TRUTH_WIND_E: &str = "truth_wind_e_mps";
/// Simulation truth: air-mass velocity down, m/s.
pub const TRUTH_WIND_D: &str = "truth_wind_d_mps";
/// Simulation truth: ground velocity north, m/s.
pub const TRUTH_VN: &str = "truth_vn_mps";
/// Simulation truth: ground velocity east, m/s.
pub const TRUTH_VE: &str = "truth_ve_mps";
/// Simulation truth: ground velocity down, m/s.
pub const TRUTH_VD: &str = "truth_vd_mps";
/// Simulation truth: height above the WGS-84 ellipsoid, m.
pub const TRUTH_ALT_M: &str = "truth_alt_m";

/// The sparse columns: empty on rows without a new sample; empty in every row counts as absent.
pub const SPARSE: &[&str] = &[
    RPM,
    GPS_LAT_DEG,
    GPS_LON_DEG,
    GPS_ALT_M,
    GPS_VN,
    GPS_VE,
    GPS_VD,
];

/// The six GPS columns (position and velocity), filled together on rows with a new fix.
pub const GPS: &[&str] = &[GPS_LAT_DEG, GPS_LON_DEG, GPS_ALT_M, GPS_VN, GPS_VE, GPS_VD];

/// The six IMU columns: gyro x, y, z then accelerometer x, y, z.
pub const IMU: &[&str] = &[GYRO_X, GYRO_Y, GYRO_Z, ACCEL_X, ACCEL_Y, ACCEL_Z];

/// The 19 simulation-truth columns, in the spec's order.
pub const TRUTH: &[&str] = &[
    TRUTH_AIRSPEED,
    TRUTH_ALPHA,
    TRUTH_BETA,
    TRUTH_U,
    TRUTH_V,
    TRUTH_W,
    TRUTH_P,
    TRUTH_Q,
    TRUTH_R,
    TRUTH_PHI,
    TRUTH_THETA,
    TRUTH_PSI,
    TRUTH_WIND_N,
    TRUTH_WIND_E,
    TRUTH_WIND_D,
    TRUTH_VN,
    TRUTH_VE,
    TRUTH_VD,
    TRUTH_ALT_M,
];

/// The measured (non-truth) columns of the spec, `time_s` first, in the spec's order.
pub const SENSORS: &[&str] = &[
    TIME_S,
    GYRO_X,
    GYRO_Y,
    GYRO_Z,
    ACCEL_X,
    ACCEL_Y,
    ACCEL_Z,
    ELEVATOR,
    AILERON,
    RUDDER,
    RPM,
    THRUST_N,
    ENGINE_N1,
    THROTTLE,
    GPS_LAT_DEG,
    GPS_LON_DEG,
    GPS_ALT_M,
    GPS_VN,
    GPS_VE,
    GPS_VD,
    PHI,
    THETA,
    PSI,
    AIRSPEED,
    ALPHA,
    BETA,
];

/// Whether `name` is one of the [`SPARSE`] columns (rpm, GPS), where empty cells are allowed.
pub fn is_sparse(name: &str) -> bool {
    SPARSE.contains(&name)
}

/// Whether `name` is a column the spec names (a [`SENSORS`] or a [`TRUTH`] column).
pub fn is_spec_column(name: &str) -> bool {
    SENSORS.contains(&name) || TRUTH.contains(&name)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn counts_match_the_spec() {
        assert_eq!(TRUTH.len(), 19);
        assert_eq!(SENSORS.len(), 26);
        assert_eq!(SPARSE.len(), 7);
        assert!(GPS.iter().all(|c| is_sparse(c)));
    }

    #[test]
    fn names_are_unique_and_carry_units() {
        let mut all: Vec<&str> = SENSORS.iter().chain(TRUTH).copied().collect();
        all.sort_unstable();
        let n = all.len();
        all.dedup();
        assert_eq!(all.len(), n, "duplicate column name");
        let unit_suffixes = [
            "_s", "_radps", "_mps2", "_rad", "_deg", "_m", "_mps", "_n", "_pct",
        ];
        for name in SENSORS.iter().chain(TRUTH) {
            let unitless = *name == RPM || *name == THROTTLE;
            assert!(
                unitless || unit_suffixes.iter().any(|u| name.ends_with(u)),
                "{name} has no unit suffix"
            );
        }
    }

    #[test]
    fn sparse_and_spec_membership() {
        assert!(is_sparse("rpm"));
        assert!(is_sparse("gps_vd_mps"));
        assert!(!is_sparse("thrust_n"));
        assert!(!is_sparse("time_s"));
        assert!(is_spec_column("truth_alt_m"));
        assert!(is_spec_column("time_s"));
        assert!(!is_spec_column("segment_id"));
        assert!(!is_spec_column("gyro_x_rad"));
    }
}
