//! Errors of the DEM engine. Messages name the quantity, the allowed range and the fix.

use thiserror::Error;

/// An error of the DEM engine.
#[derive(Debug, Error)]
pub enum DemError {
    /// A parameter outside its allowed range.
    #[error("{field} = {value}: {reason}")]
    InvalidParameter {
        /// The parameter.
        field: String,
        /// Its value.
        value: String,
        /// The allowed range and the fix.
        reason: String,
    },
    /// The requested time step is too large for a stable soft-sphere integration.
    #[error(
        "time step dt = {dt:.4e} s is {fraction:.3} of the smallest particle's Rayleigh time \
         T_R = {rayleigh:.4e} s; the largest allowed is 0.3 T_R = {max_dt:.4e} s \
         (use a Rayleigh fraction of 0.15-0.2)"
    )]
    TimeStepTooLarge {
        /// The time step \[s\].
        dt: f64,
        /// The smallest Rayleigh time T_R \[s\].
        rayleigh: f64,
        /// dt / T_R.
        fraction: f64,
        /// The largest allowed time step, 0.3 T_R \[s\].
        max_dt: f64,
    },
    /// Particles could not be placed without overlap.
    #[error("bed builder: {0}")]
    Insertion(String),
    /// A physical blow-up: NaN/inf or runaway overlap.
    #[error("blow-up at step {step} (t = {time:.6e} s): {what}")]
    BlowUp {
        /// The step.
        step: u64,
        /// The time \[s\].
        time: f64,
        /// What went wrong, naming the particle.
        what: String,
    },
    /// The bed did not settle in the allowed number of steps.
    #[error("bed did not settle within {steps} steps: mean kinetic energy per particle {ke:.3e} J > threshold {threshold:.3e} J (raise the step limit or the threshold)")]
    NotSettled {
        /// The step limit.
        steps: u64,
        /// The mean kinetic energy per particle reached \[J\].
        ke: f64,
        /// The threshold \[J\].
        threshold: f64,
    },
    /// A file could not be read or written.
    #[error(transparent)]
    Io(#[from] std::io::Error),
}

impl DemError {
    /// [`DemError::InvalidParameter`] for `field` = `value`, with the allowed range and fix.
    pub fn invalid(field: &str, value: impl std::fmt::Display, reason: &str) -> Self {
        DemError::InvalidParameter {
            field: field.to_string(),
            value: value.to_string(),
            reason: reason.to_string(),
        }
    }
}
