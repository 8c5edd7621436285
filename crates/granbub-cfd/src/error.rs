//! Errors of the gas phase and the coupling.

use thiserror::Error;

#[derive(Debug, Error)]
pub enum CfdError {
    /// An input is out of range; says which, the value and what is allowed.
    #[error("invalid {what} = {value}: {reason}")]
    Invalid {
        what: String,
        value: String,
        reason: String,
    },
    /// The run would be (or became) numerically unstable.
    #[error("unstable at gas step {step}: {what}")]
    Unstable { step: u64, what: String },
    /// The pressure solver did not converge.
    #[error(
        "pressure solver did not converge in {iterations} iterations (residual {residual:.3e})"
    )]
    NotConverged { iterations: usize, residual: f64 },
    #[error(transparent)]
    Dem(#[from] granbub_dem::DemError),
    #[error(transparent)]
    Io(#[from] std::io::Error),
}

impl CfdError {
    pub fn invalid(what: &str, value: impl std::fmt::Display, reason: &str) -> Self {
        CfdError::Invalid {
            what: what.to_string(),
            value: value.to_string(),
            reason: reason.to_string(),
        }
    }
}
