//! Errors of the DEM engine. Messages name the quantity, the allowed range and the fix.

use thiserror::Error;

#[derive(Debug, Error)]
pub enum DemError {
    /// A parameter outside its allowed range.
    #[error("{field} = {value}: {reason}")]
    InvalidParameter {
        field: String,
        value: String,
        reason: String,
    },
    /// The requested time step is too large for a stable soft-sphere integration.
    #[error(
        "time step dt = {dt:.4e} s is {fraction:.3} of the smallest particle's Rayleigh time \
         T_R = {rayleigh:.4e} s; the largest allowed is 0.3 T_R = {max_dt:.4e} s \
         (use a Rayleigh fraction of 0.15-0.2)"
    )]
    TimeStepTooLarge {
        dt: f64,
        rayleigh: f64,
        fraction: f64,
        max_dt: f64,
    },
    /// Particles could not be placed without overlap.
    #[error("bed builder: {0}")]
    Insertion(String),
    /// A physical blow-up: NaN/inf or runaway overlap.
    #[error("blow-up at step {step} (t = {time:.6e} s): {what}")]
    BlowUp { step: u64, time: f64, what: String },
    /// The bed did not settle in the allowed number of steps.
    #[error("bed did not settle within {steps} steps: mean kinetic energy per particle {ke:.3e} J > threshold {threshold:.3e} J (raise the step limit or the threshold)")]
    NotSettled { steps: u64, ke: f64, threshold: f64 },
    #[error(transparent)]
    Io(#[from] std::io::Error),
}

impl DemError {
    pub fn invalid(field: &str, value: impl std::fmt::Display, reason: &str) -> Self {
        DemError::InvalidParameter {
            field: field.to_string(),
            value: value.to_string(),
            reason: reason.to_string(),
        }
    }
}
