//! `granbub run CASE|--case NAME [--out DIR] [--set k=v ...]`: prepares the bed and runs the
//! cluster (gas on, box vibrating) into DIR, with a progress bar on a terminal (simulated time,
//! particle-steps/s, ETA) and plain log lines otherwise; then analyses and draws the figures.
//! Checkpoints go to DIR/checkpoints every `output.checkpoint_interval` s; SIGINT/SIGTERM (and
//! SIGUSR1, the sweep pool's stop request) write one and exit 130/143; `granbub resume DIR`
//! continues bit for bit; a blow-up exits 3.

use crate::cmd::check::CaseArgs;
use crate::error::{CliError, CliResult};
use clap::Args;
use granbub_sim::case::Case;
use granbub_sim::output::Summary;
use granbub_sim::prepare::default_cache_dir;
use granbub_sim::run::{resume_case, run_case, Progress, RunOptions, SimError};
use granbub_sweep::exec;
use indicatif::{ProgressBar, ProgressStyle};
use std::io::IsTerminal;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, AtomicUsize};
use std::sync::{Arc, OnceLock};
use std::time::Instant;

#[derive(Debug, Args)]
pub struct RunArgs {
    #[command(flatten)]
    pub case: CaseArgs,
    // a clap help text (a placeholder as `<case name>`), not rustdoc markdown
    #[allow(rustdoc::invalid_html_tags)]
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
    /// Run to time.end_time even when the regime is decided early (the same as
    /// --set stop.when_decided=false).
    #[arg(long)]
    pub no_early_stop: bool,
}

/// The default out folder `runs/NAME`: the name must be one plain folder name (a name like
/// `../x`, `/tmp/x` or an empty one would put the run, and `--force`'s deletions, elsewhere).
fn default_out(name: &str) -> CliResult<PathBuf> {
    let plain = !name.is_empty()
        && name.len() <= 200
        && !name.starts_with('.')
        && !name.starts_with('-')
        && name
            .chars()
            .all(|c| c.is_alphanumeric() || "_-+=.,@".contains(c));
    if !plain {
        let shown: String = name.chars().take(60).collect();
        return Err(CliError::usage(format!(
            "name = {shown:?}: not usable as the folder runs/NAME (use letters, digits and _ - + = . , @, not starting with `.` or `-`, no spaces, at most 200 characters), or give --out DIR"
        )));
    }
    Ok(PathBuf::from("runs").join(name))
}

pub fn run(a: RunArgs) -> CliResult {
    let mut case = a.case.load()?;
    if a.no_early_stop {
        case.stop.when_decided = false;
    }
    let out = match &a.out {
        Some(o) => o.clone(),
        None => default_out(&case.name)?,
    };
    granbub_sim::resources::check_run_memory(&case).map_err(CliError::usage)?;
    let s = execute(
        Start::Fresh {
            case: &case,
            force: a.force,
        },
        out.clone(),
        a.threads,
        a.cache.clone(),
    )?;
    report(&s, &out);
    Ok(())
}

/// How a run starts: a fresh case into an empty folder, or a resume of a run folder.
pub enum Start<'a> {
    Fresh { case: &'a Case, force: bool },
    Resume { end_time: Option<f64> },
}

/// The stop flag of runs: SIGINT or SIGTERM stores its number; the run then writes a
/// checkpoint and stops. A second SIGINT or SIGTERM ends the process at once. SIGUSR1, the sweep
/// pool's stop request ([`exec::STOP_REQUEST`]), stores SIGTERM's number and is
/// never escalated: a run that got the terminal's Ctrl-C or Slurm's SIGTERM directly and then the
/// pool's request goes on writing its checkpoint.
pub fn stop_flag() -> Arc<AtomicUsize> {
    static FLAG: OnceLock<Arc<AtomicUsize>> = OnceLock::new();
    FLAG.get_or_init(|| {
        let f = Arc::new(AtomicUsize::new(0));
        let _ = signal_hook::flag::register_usize(
            exec::STOP_REQUEST,
            f.clone(),
            signal_hook::consts::SIGTERM as usize,
        );
        for (sig, code) in [
            (signal_hook::consts::SIGINT, exec::RUN_STOPPED_BY_SIGINT),
            (signal_hook::consts::SIGTERM, exec::RUN_STOPPED_BY_SIGTERM),
        ] {
            let seen = Arc::new(AtomicBool::new(false));
            // the second signal exits at once; the first sets the flag
            let _ = signal_hook::flag::register_conditional_shutdown(sig, code, seen.clone());
            let _ = signal_hook::flag::register(sig, seen);
            let _ = signal_hook::flag::register_usize(sig, f.clone(), sig as usize);
        }
        f
    })
    .clone()
}

/// Runs (or resumes) a case with progress output; draws the figures.
pub fn execute(
    start: Start,
    out: PathBuf,
    threads: Option<usize>,
    cache: Option<PathBuf>,
) -> CliResult<Summary> {
    granbub_sim::resources::check_threads("--threads", threads).map_err(CliError::usage)?;
    let tty = std::io::stderr().is_terminal();
    let t0 = Instant::now();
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
        None => note!("[{:8.1} s] {m}", t0.elapsed().as_secs_f64()),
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
                let wall = t0.elapsed().as_secs_f64();
                if wall - last_line >= 10.0 || p.time == 0.0 {
                    last_line = wall;
                    note!("[{wall:8.1} s] {msg}");
                }
            }
        }
    };
    let flag = stop_flag();
    let mut opts = RunOptions {
        out: out.clone(),
        cache_dir: cache.unwrap_or_else(default_cache_dir),
        threads,
        force: false,
        log: &mut log,
        progress: &mut progress,
        stop: Some(&flag),
        after_interval: None,
    };
    let r = match start {
        Start::Fresh { case, force } => {
            opts.force = force;
            run_case(case, &mut opts)
        }
        Start::Resume { end_time } => resume_case(end_time, &mut opts),
    };
    if let Some(b) = &bar {
        b.finish_and_clear();
    }
    let s = r.map_err(|e| match e {
        SimError::Input(m) => CliError::usage(m),
        e @ SimError::BlowUp { .. } => CliError::BlowUp(e.to_string()),
        SimError::Interrupted { signal, .. } | SimError::InterruptedPreparing { signal, .. } => {
            CliError::Interrupted {
                message: e.to_string(),
                signal,
            }
        }
        e => CliError::failure(e.to_string()),
    })?;
    let figs = granbub_sim::render::render_dir(&out)
        .map_err(|e| CliError::failure(format!("figures: {e}")))?;
    for f in figs {
        note!("wrote {}", f.display());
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
    say!(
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
    say!(
        "regime: {} ({} confidence); analytic model: {}",
        s.regime,
        s.confidence,
        s.analytic_regime.as_deref().unwrap_or("-")
    );
    say!("  {}", s.reason);
    print_point_line(
        [s.d_star, s.drho_star, s.w_star],
        s.u_c_star_sim,
        s.u_c_star_model,
    );
    say!("outputs in {}", out.display());
}

/// Prints a run's point and its U_c* (simulated, model), as `run` and `analyze` report them.
pub fn print_point_line(
    [d_star, drho_star, w_star]: [f64; 3],
    u_c_star_sim: Option<f64>,
    u_c_star_model: Option<f64>,
) {
    let or_dash = |u: Option<f64>| u.map_or("-".into(), |u| format!("{u:.3}"));
    say!(
        "  d* = {d_star:.3}, Δρ* = {drho_star:.3}, W* = {w_star:.3}; U_c* simulated {}, model {}",
        or_dash(u_c_star_sim),
        or_dash(u_c_star_model)
    );
}
