//! `granbub demo`: the README's main job. Runs the built-in `demo` case (a reduced bed, W = 60 mm,
//! H = 60 mm, T = 10 mm, W_c = 20 mm (W* = 0.33), the Fig. 5a rising bubble d* = 1.75, Δρ* = 0.5) and ends
//! with the regime, the pictures and where they are.

use crate::cmd::run::{execute, report, Start};
use crate::error::{CliError, CliResult};
use clap::Args;
use granbub_sim::case::Case;
use std::path::PathBuf;

#[derive(Debug, Args)]
pub struct DemoArgs {
    /// Output folder.
    #[arg(long, default_value = "demo-out")]
    out: PathBuf,
    /// Overwrite a previous demo in the folder.
    #[arg(long)]
    force: bool,
    /// Override any field of the demo case, e.g. --set time.end_time=1 (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    sets: Vec<String>,
    /// Worker threads (default: all cores).
    #[arg(long)]
    threads: Option<usize>,
}

pub fn run(a: DemoArgs) -> CliResult {
    let case = Case::builtin_with("demo", &a.sets).map_err(|e| CliError::usage(e.to_string()))?;
    let d = case.derived();
    eprintln!(
        "demo: {} particles, d* = {}, Δρ* = {}, W* = {:.2}, up to {} s simulated (estimate ~{:.0} s wall for the DEM alone)",
        d.particles,
        d.d_star,
        d.drho_star,
        d.w_star,
        case.time.end_time,
        d.estimated_wall_seconds
    );
    let s = execute(
        Start::Fresh {
            case: &case,
            force: a.force,
        },
        a.out.clone(),
        a.threads,
        None,
    )?;
    report(&s, &a.out);
    for f in [
        "time_strip.png",
        "centroid_height.png",
        "u_star_profile.png",
        "regime_map.png",
    ] {
        let p = a.out.join(f);
        if p.exists() {
            say!("  picture: {}", p.display());
        }
    }
    Ok(())
}
