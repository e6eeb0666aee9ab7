//! Errors of the simulator.

/// What can go wrong when simulating.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SimError {
    /// A setting is out of range or inconsistent.
    #[error("invalid simulation settings: {0}")]
    Config(String),
    /// No trim exists for the requested condition.
    #[error("{0}")]
    Trim(String),
    /// The simulated aircraft left the range the simulator is valid in.
    #[error("the simulation diverged at t = {time_s:.2} s: {why}")]
    Diverged {
        /// Simulation time [s].
        time_s: f64,
        /// What went out of range.
        why: String,
    },
    /// Building the flight log failed.
    #[error(transparent)]
    FlightLog(#[from] aerofit_flightlog::FlightLogError),
}
