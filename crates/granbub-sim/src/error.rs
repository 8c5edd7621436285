//! The run's errors and progress: [`SimError`] (what a run, a resume or a preparation ends
//! with), the helpers that turn I/O and checkpoint errors into it, and [`Progress`], what a
//! run reports after each metrics frame. The engine, the observers, the checkpoints and the run
//! loop all use them; they use none of those.

use granbub_cfd::CfdError;
use granbub_dem::checkpoint::CheckpointError;
use granbub_dem::DemError;
use std::path::{Path, PathBuf};

/// A run failure.
#[derive(Debug, thiserror::Error)]
pub enum SimError {
    /// Bad input (the out folder, the case, a checkpoint that cannot be used).
    #[error("{0}")]
    Input(String),
    /// A physical blow-up caught by a guard; the last good checkpoint is kept.
    #[error("blow-up: {what}; {}", match .checkpoint {
        Some(p) => format!("the last good checkpoint {} is kept (fix the case, then start again, or `granbub resume` to see it again)", p.display()),
        None => "no checkpoint was written before it".to_string(),
    })]
    BlowUp {
        /// What blew up, where and when.
        what: String,
        /// The last good checkpoint, if any.
        checkpoint: Option<PathBuf>,
    },
    /// Stopped by a signal after writing a checkpoint.
    #[error("stopped by {} at t = {time:.4} s (step {step}); checkpoint {}; continue with `granbub resume {}`", signal_name(*.signal), .checkpoint.display(), .dir.display())]
    Interrupted {
        /// The signal's number.
        signal: i32,
        /// Simulated time at the stop \[s\].
        time: f64,
        /// DEM step at the stop.
        step: u64,
        /// The checkpoint written.
        checkpoint: PathBuf,
        /// The run folder.
        dir: PathBuf,
    },
    /// Stopped by a signal while preparing the bed, before the first checkpoint: nothing to
    /// resume (the run folder is left empty; a bulk bed not yet settled is not cached).
    #[error("stopped by {} during the bed preparation, before the first checkpoint: nothing to resume; run the case again to start over (into {})", signal_name(*.signal), .dir.display())]
    InterruptedPreparing {
        /// The signal's number.
        signal: i32,
        /// The run folder.
        dir: PathBuf,
    },
    #[error("DEM: {0}")]
    /// An error of the DEM.
    Dem(#[from] DemError),
    #[error("gas: {0}")]
    /// An error of the gas solver.
    Cfd(#[from] CfdError),
    #[error("{0}")]
    /// An I/O error (with the path).
    Io(String),
}

/// SIGINT's number.
pub const SIGINT: i32 = 2;
/// SIGTERM's number.
pub const SIGTERM: i32 = 15;

pub(crate) fn signal_name(s: i32) -> String {
    match s {
        SIGINT => "SIGINT (Ctrl-C)".into(),
        SIGTERM => "SIGTERM".into(),
        s => format!("signal {s}"),
    }
}

pub(crate) fn io_err(path: &Path, e: std::io::Error) -> SimError {
    if e.kind() == std::io::ErrorKind::StorageFull {
        return SimError::Input(format!(
            "{}: no space left on the device: free space (or choose another --out), then start again or `granbub resume` the run folder",
            path.display()
        ));
    }
    SimError::Io(format!("{}: {e}", path.display()))
}

/// An error creating or writing the out folder: the user's input (exit 2).
pub(crate) fn out_err(path: &Path, e: std::io::Error) -> SimError {
    match io_err(path, e) {
        SimError::Io(m) => SimError::Input(format!(
            "--out: cannot write {m} (choose a writable folder)"
        )),
        other => other,
    }
}

pub(crate) fn ckpt_err(e: CheckpointError) -> SimError {
    match e {
        CheckpointError::Io { path, source } => io_err(Path::new(&path), source),
        e => SimError::Input(e.to_string()),
    }
}

/// Progress of a run, reported after each metrics frame.
#[derive(Debug, Clone, Copy)]
pub struct Progress {
    /// Simulated time \[s\].
    pub time: f64,
    /// End time \[s\].
    pub end_time: f64,
    /// Particle-steps per wall second of this segment.
    pub particle_steps_per_second: f64,
    /// Estimated wall seconds to the end.
    pub eta_seconds: f64,
    /// Cluster centroid height \[m\].
    pub centroid_y: f64,
    /// Coherence of the cluster.
    pub coherence: f64,
}
