//! Errors of the gas phase and the coupling.

use thiserror::Error;

/// An error of the gas phase or the coupling.
#[derive(Debug, Error)]
pub enum CfdError {
    /// An input is out of range; says which, the value and what is allowed.
    #[error("invalid {what} = {value}: {reason}")]
    Invalid {
        /// The setting or quantity (e.g. `cell_size`).
        what: String,
        /// Its value, as written.
        value: String,
        /// What is allowed.
        reason: String,
    },
    /// The run would be (or became) numerically unstable.
    #[error("unstable at gas step {step}: {what}")]
    Unstable {
        /// Gas step at which it was detected.
        step: u64,
        /// What went wrong (e.g. the Courant number and its limit).
        what: String,
    },
    /// The pressure solver did not converge.
    #[error(
        "pressure solver did not converge in {iterations} iterations (residual {residual:.3e})"
    )]
    NotConverged {
        /// Conjugate-gradient iterations done.
        iterations: usize,
        /// Relative residual reached.
        residual: f64,
    },
    /// An error of the DEM.
    #[error(transparent)]
    Dem(#[from] granbub_dem::DemError),
    /// A file could not be read or written.
    #[error(transparent)]
    Io(#[from] std::io::Error),
}

impl CfdError {
    /// A [`CfdError::Invalid`] error for `what` = `value`, with what is allowed.
    pub fn invalid(what: &str, value: impl std::fmt::Display, reason: &str) -> Self {
        CfdError::Invalid {
            what: what.to_string(),
            value: value.to_string(),
            reason: reason.to_string(),
        }
    }
}
