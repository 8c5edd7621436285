//! The CLI's error type and exit codes: input/usage errors exit 2 (like clap's own parse
//! errors), a physical blow-up caught by a guard exits 3, a run stopped by SIGINT/SIGTERM (after
//! writing its checkpoint) exits 130/143 (128 + the signal), other failures exit 1. Errors print
//! as one line `error: ...` on stderr.

use std::fmt;
use std::process::ExitCode;

use granbub_model::{ModelError, Param};
use granbub_plot::PlotError;

/// A CLI failure.
#[derive(Debug)]
pub enum CliError {
    /// Bad input from the user (a flag value, an input file's content): exit code 2.
    Usage(String),
    /// Anything else (I/O on output, drawing): exit code 1.
    Failure(String),
    /// A physical blow-up stopped a run (NaN, runaway overlap, ...): exit code 3.
    BlowUp(String),
    /// A run stopped by a signal after its checkpoint: exit code 128 + signal (130, 143).
    Interrupted { message: String, signal: i32 },
}

/// Result of a subcommand.
pub type CliResult<T = ()> = Result<T, CliError>;

impl CliError {
    /// A usage error with a message.
    pub fn usage(msg: impl Into<String>) -> Self {
        CliError::Usage(msg.into())
    }

    /// A non-usage failure with a message.
    pub fn failure(msg: impl Into<String>) -> Self {
        CliError::Failure(msg.into())
    }

    /// The process exit code of this error.
    pub fn exit_code(&self) -> ExitCode {
        match self {
            CliError::Usage(_) => ExitCode::from(2),
            CliError::Failure(_) => ExitCode::from(1),
            CliError::BlowUp(_) => ExitCode::from(3),
            CliError::Interrupted { signal, .. } => {
                ExitCode::from((128 + signal).clamp(0, 255) as u8)
            }
        }
    }
}

impl fmt::Display for CliError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            CliError::Usage(m) | CliError::Failure(m) | CliError::BlowUp(m) => f.write_str(m),
            CliError::Interrupted { message, .. } => f.write_str(message),
        }
    }
}

impl std::error::Error for CliError {}

/// The command-line flag that sets a model parameter.
pub fn flag_for(param: Param) -> &'static str {
    match param {
        Param::DStar => "--d-star",
        Param::WStar => "--w-star",
        Param::DeltaRho => "--drho",
        Param::Eps => "--eps",
        Param::ReB => "--re-b",
        Param::ArB => "--ar-b",
        Param::U => "--u",
        Param::DB => "--d-b",
        Param::RhoB => "--rho-b",
        Param::RhoG => "--rho-g",
        Param::Nu => "--nu",
        Param::G => "--g",
        Param::ConeBand => "--cone",
    }
}

impl From<ModelError> for CliError {
    fn from(e: ModelError) -> Self {
        let flag = match &e {
            ModelError::BulkNotDenserThanGas { .. } => "--rho-b/--rho-g",
            other => flag_for(other.param()),
        };
        CliError::Usage(format!("invalid {flag}: {e}"))
    }
}

impl From<PlotError> for CliError {
    fn from(e: PlotError) -> Self {
        match e {
            PlotError::Model(m) => m.into(),
            e if e.is_input_error() => CliError::Usage(format!("invalid --out: {e}")),
            e => CliError::Failure(e.to_string()),
        }
    }
}
