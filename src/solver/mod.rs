//! Solvers: static equilibrium, natural modes, and the implicit time integration of the
//! pantograph–rail interaction with the penalty contact solved inside each step.
//! Solvers return raw results and do no I/O.

pub mod contact;
pub mod interaction;
pub mod modal;
pub mod newmark;
pub mod partitioned;
pub mod statics;
mod unit_response;

use crate::linalg::LinalgError;
use thiserror::Error;

/// Failures of the solvers.
#[derive(Debug, Error, Clone, PartialEq)]
#[non_exhaustive]
pub enum SolveError {
    /// Occurs when a matrix that must be positive definite is not (an unrestrained structure).
    #[error(transparent)]
    Linalg(#[from] LinalgError),
    /// Occurs when a solver setting is outside its range.
    #[error("solver setting `{name}` = {value}: must be in {allowed}")]
    InvalidSetting {
        /// Setting name.
        name: String,
        /// Value given.
        value: f64,
        /// Allowed range.
        allowed: String,
    },
    /// Occurs when the time integration blows up: a displacement became non-finite or larger
    /// than a span length (e.g. a conditionally stable Newmark β with too large a step).
    #[error(
        "numerical blow-up at t = {time_s:.6} s, x = {position_m:.3} m: {what}; \
         try a smaller simulation.time_step or newmark_beta >= newmark_gamma / 2"
    )]
    Diverged {
        /// Time of detection \[s\].
        time_s: f64,
        /// Contact-point position \[m\].
        position_m: f64,
        /// What was found.
        what: String,
    },
    /// Occurs when the caller cancelled the run ([`interaction::Interaction::run_cancellable`]).
    #[error("cancelled at t = {time_s:.6} s")]
    Cancelled {
        /// Simulated time reached \[s\].
        time_s: f64,
    },
}

impl SolveError {
    /// Whether the error is the input's (a setting out of range), not the computation's.
    pub fn is_input_error(&self) -> bool {
        matches!(self, SolveError::InvalidSetting { .. })
    }
}
