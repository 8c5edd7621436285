//! # granbub-sweep — parameter sweeps and the simulated regime map
//!
//! The paper's Fig. 4 is a sweep over (d*, Δρ*) at W* = 0.15, repeated for other W*
//! (Metzger et al., JFM 2022, section 5). This crate plans such sweeps over any case key of
//! `granbub-sim`, runs them on this machine with a bounded worker pool or on a Slurm cluster as
//! a job array, and collects the results into `results.csv`, the simulated regime map and the
//! agreement table.
//!
//! - [`spec`]: the sweep file (base case, `[set]`, `[axes]` lists/ranges or `points`, `[run]`);
//! - [`plan`]: stable point names, resolved cases, `manifest.json`/`manifest.csv`;
//! - [`exec`]: point state, one point as a subprocess, the worker pool, `run-one`;
//! - [`slurm`]: the sbatch job-array script and its submission;
//! - [`collect`]: results.csv, regime map(s), agreement table, cone band estimate;
//! - [`archive`]: the small results of finished points, exported (to ship them) and seeded back
//!   into a fresh folder (to carry on from them).

#![warn(missing_docs)]

pub mod archive;
pub mod collect;
pub mod exec;
pub mod plan;
pub mod slurm;
pub mod spec;
pub mod status;

use std::fmt;
use std::path::Path;

/// A sweep error (says which file or key).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SweepError(pub String);

impl fmt::Display for SweepError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}
impl std::error::Error for SweepError {}

/// Writes `text` to `path` atomically (`granbub_sim::output::write_text`: temp file, fsync,
/// rename) unless the file already holds
/// exactly `text`; returns whether it wrote.
pub fn write_if_changed(path: &Path, text: &str) -> Result<bool, SweepError> {
    if std::fs::read(path).ok().as_deref() == Some(text.as_bytes()) {
        return Ok(false);
    }
    let io = |e: std::io::Error| SweepError(format!("{}: {e}", path.display()));
    if let Some(d) = path.parent() {
        std::fs::create_dir_all(d).map_err(io)?;
    }
    granbub_sim::output::write_text(path, text).map_err(io)?;
    Ok(true)
}
