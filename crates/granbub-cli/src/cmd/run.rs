//! `granbub run CASE|--case NAME [--out DIR] [--set k=v ...]`: prepares the bed and runs the
//! cluster (gas on, box vibrating) into DIR, with a progress bar on a terminal (simulated time,
//! particle-steps/s, ETA) and plain log lines otherwise; then analyses and draws the figures.

use crate::cmd::check::CaseArgs;
use crate::error::{CliError, CliResult};
use clap::Args;
use granbub_sim::case::Case;
use granbub_sim::output::Summary;
use granbub_sim::prepare::default_cache_dir;
use granbub_sim::run::{run_case, Progress, RunOptions, SimError};
use indicatif::{ProgressBar, ProgressStyle};
use std::io::IsTerminal;
use std::path::PathBuf;
use std::time::Instant;

#[derive(Debug, Args)]
pub struct RunArgs {
    #[command(flatten)]
    pub case: CaseArgs,
    /// Output folder (default runs/<case name>).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Overwrite a folder that holds another run.
    #[arg(long)]
    pub force: bool,
    /// Worker threads (default: all cores).
    #[arg(long)]
    pub threads: Option<usize>,
    /// Cache of settled bulk beds (default $GRANBUB_CACHE or .granbub-cache).
    #[arg(long)]
    pub cache: Option<PathBuf>,
}

pub fn run(a: RunArgs) -> CliResult {
    let case = a.case.load()?;
    let out = a
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("runs").join(&case.name));
    let s = execute(&case, out.clone(), a.force, a.threads, a.cache.clone())?;
    report(&s, &out);
    Ok(())
}

/// Runs a case with progress output; draws the figures.
pub fn execute(
    case: &Case,
    out: PathBuf,
    force: bool,
    threads: Option<usize>,
    cache: Option<PathBuf>,
) -> CliResult<Summary> {
    let tty = std::io::stderr().is_terminal();
    let start = Instant::now();
    let bar = if tty {
        let b = ProgressBar::new(1000);
        b.set_style(
            ProgressStyle::with_template("{bar:40} {msg}")
                .unwrap_or_else(|_| ProgressStyle::default_bar()),
        );
        Some(b)
    } else {
        None
    };
    let mut last_line = -1.0f64;
    let mut log = |m: &str| match &bar {
        Some(b) => b.println(m),
        None => eprintln!("[{:8.1} s] {m}", start.elapsed().as_secs_f64()),
    };
    let bar2 = bar.clone();
    let mut progress = |p: &Progress| {
        let msg = format!(
            "t = {:.3}/{} s, {:.2e} particle-steps/s, ETA {}, centroid {:.1} mm, coherence {:.2}",
            p.time,
            p.end_time,
            p.particle_steps_per_second,
            eta(p.eta_seconds),
            1e3 * p.centroid_y,
            p.coherence
        );
        match &bar2 {
            Some(b) => {
                b.set_position((1000.0 * p.time / p.end_time).min(1000.0) as u64);
                b.set_message(msg);
            }
            None => {
                let wall = start.elapsed().as_secs_f64();
                if wall - last_line >= 10.0 || p.time == 0.0 {
                    last_line = wall;
                    eprintln!("[{wall:8.1} s] {msg}");
                }
            }
        }
    };
    let mut opts = RunOptions {
        out: out.clone(),
        cache_dir: cache.unwrap_or_else(default_cache_dir),
        threads,
        force,
        log: &mut log,
        progress: &mut progress,
    };
    let r = run_case(case, &mut opts);
    if let Some(b) = &bar {
        b.finish_and_clear();
    }
    let s = r.map_err(|e| match e {
        SimError::Input(m) => CliError::usage(m),
        e => CliError::failure(e.to_string()),
    })?;
    let figs = granbub_sim::render::render_dir(&out)
        .map_err(|e| CliError::failure(format!("figures: {e}")))?;
    for f in figs {
        eprintln!("wrote {}", f.display());
    }
    Ok(s)
}

fn eta(s: f64) -> String {
    if !s.is_finite() {
        "?".into()
    } else if s >= 3600.0 {
        format!("{:.1} h", s / 3600.0)
    } else if s >= 60.0 {
        format!("{:.1} min", s / 60.0)
    } else {
        format!("{s:.0} s")
    }
}

/// Prints the summary of a run.
pub fn report(s: &Summary, out: &std::path::Path) {
    println!(
        "{}: {} particles ({} cluster), simulated {:.3} s in {:.0} s wall ({:.2e} particle-steps/s), stop: {:?}{}",
        s.case,
        s.particles,
        s.particles_cluster,
        s.simulated_time,
        s.wall_seconds,
        s.particle_steps_per_second,
        s.stop_reason,
        if s.gas { "" } else { ", gas OFF (DEM only)" }
    );
    println!(
        "regime: {} ({} confidence); analytic model: {}",
        s.regime,
        s.confidence,
        s.analytic_regime.as_deref().unwrap_or("-")
    );
    println!("  {}", s.reason);
    println!(
        "  d* = {:.3}, Δρ* = {:.3}, W* = {:.3}; U_c* simulated {}, model {}",
        s.d_star,
        s.drho_star,
        s.w_star,
        s.u_c_star_sim.map_or("-".into(), |u| format!("{u:.3}")),
        s.u_c_star_model.map_or("-".into(), |u| format!("{u:.3}"))
    );
    println!("outputs in {}", out.display());
}
