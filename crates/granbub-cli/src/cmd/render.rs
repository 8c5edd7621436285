//! `granbub render DIR`: the figures of a run folder (time strip, centroid height, U* profile
//! through the cluster centre, regime map with this run's point); of a run not finished, the
//! figures so far (from its newest checkpoint).

use crate::error::{CliError, CliResult};
use clap::Args;
use std::path::PathBuf;

#[derive(Debug, Args)]
pub struct RenderArgs {
    /// Run folder.
    dir: PathBuf,
}

pub fn run(a: RenderArgs) -> CliResult {
    if !a.dir.join("case.toml").exists() {
        return Err(CliError::usage(format!(
            "DIR {}: not a run folder (no case.toml)",
            a.dir.display()
        )));
    }
    let csv = a.dir.join(granbub_sim::output::CLUSTER_CSV);
    let so_far = !csv.is_file() && granbub_sim::restart::newest(&a.dir).is_some();
    if so_far {
        eprintln!(
            "{}: not finished; drawing the frames of its newest checkpoint and the strip so far",
            a.dir.display()
        );
    } else if !csv.is_file() {
        return Err(CliError::usage(format!(
            "DIR {}: no {} yet (the run has written no frame: `granbub resume {}` continues it)",
            a.dir.display(),
            granbub_sim::output::CLUSTER_CSV,
            a.dir.display()
        )));
    }
    let figs = granbub_sim::render::render_dir(&a.dir).map_err(CliError::failure)?;
    for f in figs {
        println!("{}", f.display());
    }
    Ok(())
}
