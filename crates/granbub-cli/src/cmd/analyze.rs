//! `granbub analyze DIR [--json]`: re-reads a run folder (case.toml, cluster.csv), classifies the
//! cluster's history into a regime (thresholds: `granbub_sim::classifier`) and updates
//! summary.json.

use crate::error::{CliError, CliResult};
use clap::Args;
use std::path::PathBuf;

#[derive(Debug, Args)]
pub struct AnalyzeArgs {
    /// Run folder.
    dir: PathBuf,
    /// Print JSON.
    #[arg(long)]
    json: bool,
}

pub fn run(a: AnalyzeArgs) -> CliResult {
    if !a.dir.join("case.toml").exists() {
        return Err(CliError::usage(format!(
            "DIR {}: not a run folder (no case.toml)",
            a.dir.display()
        )));
    }
    // the classification is written into summary.json: a run without one (not finished, or the
    // file damaged) has nothing to update
    let sp = a.dir.join(granbub_sim::output::SUMMARY_JSON);
    let text = std::fs::read_to_string(&sp).map_err(|e| {
        CliError::usage(format!(
            "{}: {e} (the run has not finished: `granbub resume {}` completes it and writes it)",
            sp.display(),
            a.dir.display()
        ))
    })?;
    if let Err(e) = serde_json::from_str::<serde_json::Map<String, serde_json::Value>>(&text) {
        return Err(CliError::usage(format!(
            "{}: damaged ({e}); rerun the case (`granbub run --force`) to write it again",
            sp.display()
        )));
    }
    let r = granbub_sim::output::analyze_dir(&a.dir).map_err(CliError::usage)?;
    if a.json {
        let v = serde_json::to_value(&r).map_err(|e| CliError::failure(e.to_string()))?;
        println!("{v}");
        return Ok(());
    }
    println!(
        "{}: {} frames; regime {} ({} confidence); analytic model {}",
        r.case,
        r.frames,
        r.verdict.name(),
        r.verdict.confidence,
        r.analytic_regime.as_deref().unwrap_or("-")
    );
    println!("  {}", r.verdict.reason);
    super::run::print_point_line(
        [r.d_star, r.drho_star, r.w_star],
        r.u_c_star_sim,
        r.u_c_star_model,
    );
    Ok(())
}
