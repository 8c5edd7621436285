//! `granbub resume DIR [--end-time T]`: continues a run folder from its newest valid checkpoint
//! (DIR/checkpoints; the older one is used, with a warning, if the newest is damaged). The result
//! is bitwise the run that was never stopped (summary.json's `state_hash`), and the VTK series,
//! strip snapshots and cluster.csv continue without duplicate or missing frames.

use crate::cmd::run::{execute, report, Start};
use crate::error::CliResult;
use clap::Args;
use std::path::PathBuf;

#[derive(Debug, Args)]
pub struct ResumeArgs {
    /// The run folder (as given to `granbub run --out`).
    pub dir: PathBuf,
    // a clap help text (units as `[s]`), not rustdoc markdown
    #[allow(rustdoc::broken_intra_doc_links)]
    /// Run to this simulated time instead of the case's time.end_time [s] (extends a finished
    /// run; must lie after the checkpoint).
    #[arg(long)]
    pub end_time: Option<f64>,
    /// Worker threads (default: all cores; any count gives the same result).
    #[arg(long)]
    pub threads: Option<usize>,
}

pub fn run(a: ResumeArgs) -> CliResult {
    let s = execute(
        Start::Resume {
            end_time: a.end_time,
        },
        a.dir.clone(),
        a.threads,
        None,
    )?;
    report(&s, &a.dir);
    Ok(())
}
