//! Errors of the identifier.

/// Why an identification failed.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum OeError {
    /// Data and structure disagree (shapes, too few samples).
    #[error("invalid identification data: {0}")]
    Data(String),
    /// The information matrix is singular: some parameters are not identifiable from the data.
    #[error("the data cannot identify {names:?} (information matrix rank {rank} of {n_theta})")]
    SingularInformationMatrix {
        /// Rank found.
        rank: usize,
        /// Number of parameters.
        n_theta: usize,
        /// Parameters in the null space.
        names: Vec<String>,
    },
    /// The model response grew without bound during the iterations.
    #[error(
        "the model diverges in simulation at iteration {iteration} ({why}): the model is unstable over the maneuvers; choose shorter maneuvers with --window T0:T1"
    )]
    Diverged {
        /// Iteration at which it happened.
        iteration: usize,
        /// What was seen.
        why: String,
    },
    /// No convergence within the iteration limit.
    #[error(
        "no convergence after {iterations} iterations (cost {cost:.6e}, last relative change {relative_change:.2e})"
    )]
    NotConverged {
        /// Iterations run.
        iterations: usize,
        /// Cost at the end.
        cost: f64,
        /// Relative cost change of the last iteration.
        relative_change: f64,
    },
}

/// Why identifying an axis from flights failed.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum IdentifyError {
    /// The flight data is unusable (missing columns, bad values): bad input.
    #[error(transparent)]
    FlightLog(#[from] aerofit_flightlog::FlightLogError),
    /// An input was not moved enough, against the noise of its reading, to identify its
    /// derivatives.
    #[error(
        "{axis}: {input} has {rms:.3} {unit} RMS about trim in its most active maneuver against {noise:.3} {unit} of noise in its reading; below {snr} times its noise the input's errors bias its derivatives by more than 10% (errors in variables): {advice}"
    )]
    NoExcitation {
        /// `longitudinal` or `lateral`.
        axis: &'static str,
        /// The input column.
        input: String,
        /// Its largest RMS perturbation over one maneuver, in `unit`.
        rms: f64,
        /// The noise standard deviation of the input as fitted (after smoothing), in `unit`.
        noise: f64,
        /// The smallest ratio of RMS to noise accepted.
        snr: f64,
        /// `deg`, `rpm` or `N`.
        unit: &'static str,
        /// What input would do.
        advice: &'static str,
    },
    /// No maneuvers were found in the flights.
    #[error(
        "{axis}: no maneuvers found in {files:?}: no input steps above the noise (give --window T0:T1)"
    )]
    NoManeuvers {
        /// `longitudinal` or `lateral`.
        axis: &'static str,
        /// The flights searched.
        files: Vec<String>,
    },
    /// The trim window given holds too few samples to average.
    #[error("{file}: the trim window holds under 10 samples; give a longer --trim-window T0:T1")]
    NoTrim {
        /// The flight.
        file: String,
    },
    /// The sample interval is not uniform enough for a fixed-step discretisation.
    #[error(
        "{file}: sample interval varies ({min_s} to {max_s} s) inside a maneuver; resample the log to a fixed rate first"
    )]
    NonUniformTime {
        /// The flight.
        file: String,
        /// Smallest interval [s].
        min_s: f64,
        /// Largest interval [s].
        max_s: f64,
    },
    /// The output-error iteration failed. The message is the axis; what failed is the
    /// error's source, which `{:#}` (and every error report) prints after it.
    #[error("{axis}")]
    Oe {
        /// `longitudinal` or `lateral`.
        axis: &'static str,
        /// What failed.
        source: OeError,
    },
    /// The converged model predicts a rate it was fitted to worse than that rate's mean
    /// does: it cannot be used.
    #[error(
        "{axis}: the identified model predicts {output} worse than its mean over the maneuvers (R^2 {r2:.2}): these data do not identify the axis; maneuvers of its inputs (or --window around them) would"
    )]
    Unusable {
        /// `longitudinal` or `lateral`.
        axis: &'static str,
        /// The output.
        output: String,
        /// Its coefficient of determination over the maneuvers.
        r2: f64,
    },
    /// Two inputs of an axis moved together over the maneuvers.
    #[error(
        "{axis}: {first} and {second} moved together (correlation {correlation:+.3} over the maneuvers): their effects cannot be told apart; fly a maneuver on each alone"
    )]
    CollinearInputs {
        /// `longitudinal` or `lateral`.
        axis: &'static str,
        /// One input.
        first: String,
        /// The other.
        second: String,
        /// Their correlation.
        correlation: f64,
    },
}
