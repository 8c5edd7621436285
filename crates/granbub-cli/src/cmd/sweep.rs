//! `granbub sweep plan|run|run-one|slurm|collect`: parameter sweeps over case keys, run on this
//! machine (bounded worker pool) or as a Slurm job array, collected into results.csv, the
//! simulated regime map and the agreement table (`granbub_sweep`).

use crate::error::{CliError, CliResult};
use clap::{Args, Subcommand};
use granbub_sweep::exec::{self, Outcome, PoolOptions, Runner};
use granbub_sweep::plan::Manifest;
use granbub_sweep::{collect, plan, slurm, SweepError};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Arc, OnceLock};

#[derive(Debug, Args)]
pub struct SweepArgs {
    #[command(subcommand)]
    command: SweepCommand,
}

#[derive(Debug, Subcommand)]
enum SweepCommand {
    /// Write one resolved case per point, and manifest.csv/json, into DIR (idempotent).
    Plan {
        // a clap help text (TOML tables as `[set]`), not rustdoc markdown
        #[allow(rustdoc::broken_intra_doc_links)]
        /// The sweep file (TOML: base, [set], [axes] or points, [run]).
        sweep: PathBuf,
        #[arg(long)]
        out: PathBuf,
        /// Re-plan a folder that holds the plan of another sweep file (or whose points with a
        /// run the new plan would drop).
        #[arg(long)]
        force: bool,
    },
    /// Run the unfinished points on this machine (Ctrl-C stops; a later call resumes).
    Run {
        dir: PathBuf,
        /// Runs at a time.
        #[arg(long, default_value_t = 1)]
        jobs: usize,
        /// Threads per run (default: the sweep file's [run] threads, else the run's default).
        #[arg(long)]
        threads_per_run: Option<usize>,
        /// Also rerun points that failed before.
        #[arg(long)]
        rerun_failed: bool,
    },
    /// Run one point (what a Slurm array task calls); reruns it if it failed before.
    RunOne {
        dir: PathBuf,
        #[arg(long)]
        index: usize,
        #[arg(long)]
        threads_per_run: Option<usize>,
    },
    /// Write DIR/sweep.sbatch (a job array, one index per point) and optionally submit it.
    Slurm {
        dir: PathBuf,
        #[arg(long)]
        partition: Option<String>,
        /// Time limit per task (e.g. 01:00:00).
        #[arg(long)]
        time: Option<String>,
        #[arg(long)]
        cpus_per_task: Option<usize>,
        /// Most array tasks at once (`%K`).
        #[arg(long)]
        throttle: Option<usize>,
        /// Only the failed (and interrupted) points.
        #[arg(long)]
        only_failed: bool,
        /// Submit with sbatch and print the job id.
        #[arg(long)]
        submit: bool,
        /// With --submit: wait until the array has finished (sbatch --wait).
        #[arg(long, requires = "submit")]
        wait: bool,
    },
    /// Gather the summaries into DIR/results.csv, draw the regime map, print the agreement table.
    Collect {
        dir: PathBuf,
        /// Print JSON (rows, agreement, cone band, maps) instead of the text report.
        #[arg(long)]
        json: bool,
    },
}

pub(crate) fn fail(e: SweepError) -> CliError {
    CliError::failure(e.0)
}

pub(crate) fn stop_flag() -> &'static AtomicBool {
    let f = exec::stop_on_signals(&|e| note!("warning: no Ctrl-C handler: {e}"));
    let _ = stop_signal();
    f
}

/// The number of the signal (SIGINT, SIGTERM) that stopped the sweep, 0 if none (recorded
/// beside the pool's own handler, which signal-hook chains to).
fn stop_signal() -> &'static Arc<AtomicUsize> {
    static SIG: OnceLock<Arc<AtomicUsize>> = OnceLock::new();
    SIG.get_or_init(|| {
        let s = Arc::new(AtomicUsize::new(0));
        for sig in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
            let _ = signal_hook::flag::register_usize(sig, s.clone(), sig as usize);
        }
        s
    })
}

/// The error of a sweep stopped by a signal: exit 128 + the signal (130, 143).
pub(crate) fn interrupted(message: String) -> CliError {
    let signal = match stop_signal().load(Ordering::SeqCst) as i32 {
        0 => signal_hook::consts::SIGINT,
        s => s,
    };
    CliError::Interrupted { message, signal }
}

/// Holds `DIR/locks/pool.lock` while `sweep run` works on the sweep in DIR: a second pool on the
/// same sweep is refused naming the first.
pub(crate) fn lock_pool(dir: &Path) -> CliResult<granbub_sim::lock::DirLock> {
    if !dir.join(plan::MANIFEST_JSON).exists() {
        // Manifest::load gives the error with the hint
        Manifest::load(dir).map_err(fail)?;
    }
    let locks = dir.join(exec::LOCK_DIR);
    std::fs::create_dir_all(&locks)
        .map_err(|e| CliError::failure(format!("{}: {e}", locks.display())))?;
    let l = granbub_sim::lock::lock_file(&locks, plan::POOL_LOCK).map_err(|e| match e {
        granbub_sim::lock::LockError::Busy { .. } => CliError::usage(format!(
            "{}: another `granbub sweep run` or `granbub reproduce` works on this sweep: {e}",
            dir.display()
        )),
        e => CliError::failure(e.to_string()),
    })?;
    if let Some(pid) = l.stale_pid {
        note!(
            "warning: {}: taking over the stale pool lock of pid {pid}, which ended without releasing it",
            dir.display()
        );
    }
    Ok(l)
}

/// The most runs `sweep run --jobs` starts at a time.
pub const MAX_JOBS: usize = 1024;

/// Checks a Slurm time limit: minutes, MM:SS, HH:MM:SS, D-HH, D-HH:MM or D-HH:MM:SS (sbatch's
/// forms), or `infinite`/`unlimited`.
fn check_slurm_time(t: &str) -> CliResult {
    let num = |s: &str| !s.is_empty() && s.len() <= 6 && s.bytes().all(|b| b.is_ascii_digit());
    let ok = matches!(t, "infinite" | "unlimited")
        || match t.split_once('-') {
            Some((d, rest)) => {
                num(d) && {
                    let p: Vec<&str> = rest.split(':').collect();
                    (1..=3).contains(&p.len()) && p.iter().all(|x| num(x))
                }
            }
            None => {
                let p: Vec<&str> = t.split(':').collect();
                (1..=3).contains(&p.len()) && p.iter().all(|x| num(x))
            }
        };
    if ok {
        Ok(())
    } else {
        Err(CliError::usage(format!(
            "--time {t:?}: not a Slurm time limit; use minutes, HH:MM:SS or D-HH:MM:SS (e.g. 02:00:00)"
        )))
    }
}

pub(crate) fn runner(dir: &Path, threads: Option<usize>) -> CliResult<Runner> {
    // GRANBUB_SWEEP_RUNNER replaces the executable that runs the points (`EXE run CASE --out
    // DIR`): a wrapper (profiler, container) or a stand-in in tests.
    let exe = match std::env::var_os("GRANBUB_SWEEP_RUNNER") {
        Some(p) => PathBuf::from(p),
        None => std::env::current_exe()
            .map_err(|e| CliError::failure(format!("cannot find the granbub executable: {e}")))?,
    };
    let threads = match threads {
        Some(t) => Some(t),
        None => Manifest::load(dir).map_err(fail)?.threads,
    };
    Ok(Runner { exe, threads })
}

/// Says on stderr which planned points are invalid and which were re-planned (their earlier run
/// moved to run.old).
pub(crate) fn report_plan(m: &Manifest, r: &plan::PlanReport) {
    for p in m.points.iter().filter(|p| !p.valid) {
        note!(
            "point {} ({}): invalid case: {}",
            p.index,
            p.name,
            p.error.as_deref().unwrap_or("")
        );
    }
    for s in &r.stale {
        note!("point {s}: case changed; its previous run moved to run.old");
    }
    for (from, to) in &r.renamed {
        note!("point {to}: was {from} (only its end time changed); its run moved with it");
    }
    for s in r
        .end_time_changed
        .iter()
        .filter(|s| !r.renamed.iter().any(|(_, to)| to == *s))
    {
        note!(
            "point {s}: its end time changed; its run is kept (continued to the new end time, or finished if already past it)"
        );
    }
}

/// The sweep folder given as DIR must hold a plan (a usage error otherwise).
fn planned(dir: &Path) -> CliResult<Manifest> {
    Manifest::load(dir).map_err(|e| CliError::usage(e.0))
}

pub fn run(a: SweepArgs) -> CliResult {
    match &a.command {
        SweepCommand::Run { dir, .. } | SweepCommand::Collect { dir, .. } => {
            planned(dir)?;
        }
        SweepCommand::RunOne { dir, index, .. } => {
            let n = planned(dir)?.points.len();
            if *index >= n {
                return Err(CliError::usage(format!(
                    "--index {index}: the sweep has {n} points (0..={})",
                    n.saturating_sub(1)
                )));
            }
        }
        _ => {}
    }
    match a.command {
        SweepCommand::Plan { sweep, out, force } => {
            let (m, r) = plan::plan_with(&sweep, &out, force).map_err(|e| CliError::usage(e.0))?;
            report_plan(&m, &r);
            let est: f64 = m
                .points
                .iter()
                .filter_map(|p| p.estimated_wall_seconds)
                .sum::<f64>()
                + 0.0; // an empty sum is -0
            let beds: std::collections::BTreeSet<_> = m
                .points
                .iter()
                .filter_map(|p| p.bulk_key.as_ref())
                .collect();
            note!(
                "{} distinct bulk bed(s); estimated {:.0} s of runs in all (DEM at the benchmark speed)",
                beds.len(),
                est
            );
            say!(
                "planned {} points ({} invalid) in {}: {} file(s) written, manifest {}",
                r.points,
                r.invalid,
                out.display(),
                r.written,
                out.join(plan::MANIFEST_CSV).display()
            );
            Ok(())
        }
        SweepCommand::Run {
            dir,
            jobs,
            threads_per_run,
            rerun_failed,
        } => {
            if jobs == 0 || jobs > MAX_JOBS {
                return Err(CliError::usage(format!(
                    "--jobs {jobs}: must be in 1..={MAX_JOBS} (runs at a time on this machine; each run also takes --threads-per-run threads)"
                )));
            }
            granbub_sim::resources::check_threads("--threads-per-run", threads_per_run)
                .map_err(CliError::usage)?;
            let _lock = lock_pool(&dir)?;
            let runner = runner(&dir, threads_per_run)?;
            let stop = stop_flag();
            let log = |s: &str| note!("{s}");
            let r = exec::run_pool(
                &dir,
                &runner,
                &PoolOptions { jobs, rerun_failed },
                stop,
                &log,
            )
            .map_err(fail)?;
            say!("{}", r.line());
            if stop.load(Ordering::SeqCst) {
                return Err(interrupted(
                    "interrupted; run `granbub sweep run` again to resume".into(),
                ));
            }
            if !r.failed.is_empty() {
                return Err(CliError::failure(format!(
                    "{} point(s) failed (indices {:?}); their errors are in POINT/status.json",
                    r.failed.len(),
                    r.failed
                )));
            }
            Ok(())
        }
        SweepCommand::RunOne {
            dir,
            index,
            threads_per_run,
        } => {
            granbub_sim::resources::check_threads("--threads-per-run", threads_per_run)
                .map_err(CliError::usage)?;
            let runner = runner(&dir, threads_per_run)?;
            let (p, o) = exec::run_one(&dir, index, &runner, stop_flag()).map_err(fail)?;
            match o {
                Outcome::Done {
                    wall_seconds,
                    regime,
                } => {
                    say!(
                        "{index} {}: done in {wall_seconds:.1} s, regime {}",
                        p.name,
                        regime.as_deref().unwrap_or("?")
                    );
                    Ok(())
                }
                Outcome::AlreadyDone => {
                    say!("{index} {}: already done", p.name);
                    Ok(())
                }
                Outcome::Failed(e) => Err(CliError::failure(format!("{index} {}: {e}", p.name))),
                Outcome::Interrupted => {
                    Err(interrupted(format!("{index} {}: interrupted", p.name)))
                }
                Outcome::Busy(e) => Err(CliError::usage(format!("{index} {}: {e}", p.name))),
                Outcome::Invalid(e) => Err(CliError::usage(format!(
                    "{index} {}: invalid case: {e}",
                    p.name
                ))),
            }
        }
        SweepCommand::Slurm {
            dir,
            partition,
            time,
            cpus_per_task,
            throttle,
            only_failed,
            submit,
            wait,
        } => {
            if let Some(t) = &time {
                check_slurm_time(t)?;
            }
            if cpus_per_task == Some(0) {
                return Err(CliError::usage(
                    "--cpus-per-task 0: must be >= 1 (threads of each array task)",
                ));
            }
            let exe = std::env::current_exe()
                .map_err(|e| CliError::failure(format!("cannot find granbub: {e}")))?;
            let o = slurm::SlurmOptions {
                partition,
                time,
                cpus_per_task,
                throttle,
                only_failed,
                exe,
            };
            let (path, idx) = slurm::write_sbatch(&dir, &o).map_err(|e| CliError::usage(e.0))?;
            note!(
                "wrote {} (array {}, {} task(s), logs in {})",
                path.display(),
                slurm::compress(&idx),
                idx.len(),
                dir.join(slurm::LOG_DIR).display()
            );
            if submit {
                let id = slurm::submit(&path, wait, &|id| {
                    say!("submitted job {id}");
                })
                .map_err(fail)?;
                if wait {
                    note!("job {id} finished");
                }
            } else {
                say!("{}", path.display());
            }
            Ok(())
        }
        SweepCommand::Collect { dir, json } => {
            let c = collect::collect(&dir).map_err(fail)?;
            if json {
                say!(
                    "{}",
                    serde_json::to_string_pretty(&c).expect("collect serialises")
                );
            } else {
                print_report(&c);
            }
            Ok(())
        }
    }
}

fn print_report(c: &collect::Collected) {
    let done = c.with_status("done").len();
    say!(
        "{} points: {done} done; results in {}",
        c.rows.len(),
        c.results_csv.display()
    );
    for r in c.rows.iter().filter(|r| r.status != "done") {
        say!(
            "  {} {}: {}{}",
            r.index,
            r.name,
            r.status,
            r.note
                .as_deref()
                .map(|n| format!(" ({n})"))
                .unwrap_or_default()
        );
    }
    for r in c.rows.iter().filter(|r| r.status == "done") {
        say!(
            "  {} {}: simulated {}, analytic {}, U_c* sim {} model {}",
            r.index,
            r.name,
            r.regime.as_deref().unwrap_or("?"),
            r.analytic_regime.as_deref().unwrap_or("?"),
            r.u_c_star_sim.map_or("-".into(), |u| format!("{u:.3}")),
            r.u_c_star_model.map_or("-".into(), |u| format!("{u:.3}")),
        );
    }
    say!("\nagreement (finished runs):");
    {
        use std::io::Write as _;
        let _ = write!(
            std::io::stdout(),
            "{}",
            collect::agreement_table(&c.agreement)
        );
    }
    if !c.cone_band.is_empty() {
        say!("\nstagnant cone band, upper bound per d* (largest Δρ* classified stagnant cone):");
        for (d, up) in &c.cone_band {
            say!("  d* = {d}: Δρ*_upper ≥ {up}");
        }
        if c.cone_band.len() < 2 {
            say!("  (one d* only: not drawn; the band needs two)");
        }
    }
    for m in &c.maps {
        say!("map: {}", m.display());
    }
}
