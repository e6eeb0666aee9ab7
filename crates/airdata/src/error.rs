//! Errors of the estimators.

/// What can stop an estimator.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum AirDataError {
    /// The flight log lacks what the estimator needs, or holds bad values.
    #[error(transparent)]
    FlightLog(#[from] aerofit_flightlog::FlightLogError),
    /// The single filter's only aiding is GPS velocity, and a fix has none.
    #[error(
        "the single filter needs GPS velocity (gps_vn_mps, gps_ve_mps, gps_vd_mps), and the fix at t = {time_s:.2} s has none; the cascaded filter (the default) updates on position alone"
    )]
    SingleNeedsGpsVelocity {
        /// Time of the fix [s].
        time_s: f64,
    },
    /// No GPS fix with which to start the INS.
    #[error("{file}: no GPS fix with velocity above {min_speed_mps} m/s to align the INS on")]
    NoAlignment {
        /// The flight.
        file: String,
        /// The speed the alignment waits for.
        min_speed_mps: f64,
    },
    /// The model cannot drive the estimator.
    #[error(transparent)]
    Model(#[from] aerofit_model::ModelError),
    /// A tuning value is out of range.
    #[error("tuning: {message}")]
    Tuning {
        /// Which value and why.
        message: String,
    },
    /// Writing the output failed.
    #[error("{message}")]
    Output {
        /// What failed.
        message: String,
    },
    /// The IMU and the GPS disagree beyond what noise explains.
    #[error(
        "{file}: the INS/GPS filter rejected {rejected} of {fixes} GPS fixes: the IMU and GPS columns disagree; is a gyro in deg/s instead of rad/s, an accelerometer in g instead of m/s^2, or an axis flipped?"
    )]
    ImuGpsInconsistent {
        /// The flight.
        file: String,
        /// Fixes rejected.
        rejected: u64,
        /// Fixes seen.
        fixes: u64,
    },
    /// The covariance lost positive definiteness (a numerical failure).
    #[error("the filter covariance is no longer positive definite at t = {time_s:.2} s")]
    CovarianceNotPositiveDefinite {
        /// When.
        time_s: f64,
    },
}
