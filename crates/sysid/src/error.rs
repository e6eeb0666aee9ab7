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
        "the model diverges in simulation at iteration {iteration}: the identified model is unstable over the maneuver ({why})"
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
