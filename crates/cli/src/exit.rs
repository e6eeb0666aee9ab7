//! How a command failed, and the exit status that says so (cli-v1: 2 bad input, 1 other).

use std::fmt;

/// A failed command.
#[derive(Debug)]
pub enum Failure {
    /// Bad usage or bad input: exit status 2.
    BadInput(anyhow::Error),
    /// Anything else: exit status 1.
    Other(anyhow::Error),
}

impl Failure {
    /// The process exit status.
    pub fn exit_code(&self) -> i32 {
        match self {
            Failure::BadInput(_) => 2,
            Failure::Other(_) => 1,
        }
    }
}

impl fmt::Display for Failure {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Failure::BadInput(e) | Failure::Other(e) => write!(f, "{e:#}"),
        }
    }
}

/// Marks an error as bad input.
pub fn bad_input(e: impl Into<anyhow::Error>) -> Failure {
    Failure::BadInput(e.into())
}

/// Marks an error as another failure.
pub fn other(e: impl Into<anyhow::Error>) -> Failure {
    Failure::Other(e.into())
}

/// A simulator error, classified: settings and trims the airframe cannot fly are bad input.
pub fn sim_failure(e: aerofit_flightsim::SimError) -> Failure {
    use aerofit_flightsim::SimError;
    match e {
        SimError::Config(_) | SimError::Trim(_) => bad_input(e),
        _ => other(e),
    }
}
