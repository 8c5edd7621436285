//! `granbub reproduce fig5|fig3a|fig2d|fig4 --scale paper|reduced|tiny --out DIR`: the paper's
//! simulated figures (Metzger et al., JFM 2022) as one command each.
//!
//! A figure is a sweep with explicit points written as `DIR/sweep.toml` over the scale's case
//! (`DIR/case.toml`: the built-in `paper` case written out, or `cases/reduced.toml`,
//! `cases/tiny.toml` embedded in the binary), planned with `granbub_sweep::plan` and run with
//! the sweep pool, so that running the same command again resumes it (finished points are
//! skipped, interrupted ones continue from their checkpoint) and `granbub sweep slurm DIR` runs
//! the same points on a cluster. The figure and a table of paper vs granbub (`DIR/table.md`,
//! `DIR/table.csv`) are then drawn from the points' `summary.json`, `cluster.csv` and
//! `gas_profile.csv`.
//!
//! - [`points`](mod@points): each figure's points at each scale, their end times and the sweep file;
//! - `help`: the long help, with the points and their cost on this machine;
//! - `draw`: the figures and the tables from the finished points;
//! - here: the command (plan, seed, run or resume, draw, export).

use crate::cmd::sweep;
use crate::error::{CliError, CliResult};
use clap::{Args, ValueEnum};
use granbub_model::{ModelInputs, Regime, RegimeMap};
use granbub_sim::case::Case;
use granbub_sim::output::Summary;
use granbub_sweep::archive;
use granbub_sweep::exec::{self, PoolOptions};
use granbub_sweep::plan::{self, Manifest, PointEntry};
use granbub_sweep::{collect, write_if_changed};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::sync::atomic::Ordering;

mod draw;
mod help;
mod points;

use crate::cmd::check::human_seconds as human;
use draw::*;
use help::*;
pub use points::*;

#[derive(Debug, Args)]
#[command(
    long_about = "Reproduce one of the paper's simulated figures (Metzger et al., JFM 2022): plan its \
points as a sweep in --out DIR, run (or resume) them, and draw the figure with a table of paper vs \
granbub (DIR/table.md, DIR/table.csv).",
    after_long_help = help_text()
)]
pub struct ReproduceArgs {
    /// The figure: fig5, fig3a, fig2d or fig4.
    #[arg(value_enum)]
    figure: FigureName,
    /// paper (the paper's bed), reduced (W* = 0.15, lengths × 0.6) or tiny (a test of the command); every scale runs at dt = 0.15 T_R, the step of the shipped points (a case of one's own: 0.2).
    #[arg(long, value_enum)]
    scale: Scale,
    /// The folder of the reproduction (created; the same folder again resumes it).
    #[arg(long)]
    out: PathBuf,
    /// Runs at a time.
    #[arg(long, default_value_t = 1)]
    jobs: usize,
    /// Threads per run (default: the run's default).
    #[arg(long)]
    threads_per_run: Option<usize>,
    /// Write the plan (case.toml, sweep.toml, the points) and print the cost and each point's
    /// state (a running, interrupted or failed point with its newest checkpoint's time), run
    /// nothing.
    #[arg(long)]
    plan_only: bool,
    /// Draw the figure and the table (and --export) from the points finished so far and run
    /// nothing: for a folder whose points run elsewhere (Slurm, another `reproduce` or `sweep
    /// run-one`) or are not all done yet.
    #[arg(long, conflicts_with_all = ["plan_only", "points", "rerun_failed"])]
    draw_only: bool,
    /// Also rerun points that failed before.
    #[arg(long)]
    rerun_failed: bool,
    /// Run only the first N points (fig5: 1 = the rising bubble, the cheapest clear case); the
    /// plan holds all of them, a later call without --points runs the rest. Failed points among
    /// the N are rerun.
    #[arg(long, value_name = "N")]
    points: Option<usize>,
    /// fig5: add the rows of another fig5 folder (e.g. the other scale) to the table, point by
    /// point, to compare the scales (regime and rise speed side by side).
    #[arg(long, value_name = "DIR")]
    compare: Option<PathBuf>,
    /// fig4: also put the finished points of a `granbub reproduce fig5` folder of the same scale
    /// on the map and in the tables (the five examples are map points too, on the same case), so
    /// that they need not be run twice; that folder is only read.
    #[arg(long, value_name = "DIR")]
    with_fig5: Option<PathBuf>,
    /// Copy the small results (tables, figures, case and sweep files, each finished point's
    /// summary.json, cluster.csv, gas_profile.csv and time strip; no checkpoints, beds or VTK)
    /// to DEST/FIGURE-SCALE/, e.g. --export docs/reproduction.
    #[arg(long, value_name = "DEST")]
    export: Option<PathBuf>,
    /// Take the finished points of an export (`--export DEST` of the same figure and scale,
    /// e.g. docs/reproduction of the repository) as finished here: a fresh --out carries on
    /// from them and runs only the others. A point is seeded only where its exported case is
    /// the planned one (but for its end time) and its run did not stop short of the plan's end
    /// time (an export holds no checkpoint); a point with a run here is kept.
    #[arg(long, value_name = "DEST")]
    seed_from: Option<PathBuf>,
}

/// What a reproduction folder's marker says.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
struct Marker {
    figure: String,
    scale: String,
}

fn io_err(p: &Path, e: impl std::fmt::Display) -> CliError {
    CliError::failure(format!("{}: {e}", p.display()))
}

fn write_text(p: &Path, text: &str) -> CliResult {
    write_if_changed(p, text)
        .map(|_| ())
        .map_err(|e| CliError::failure(e.0))
}

/// `--with-fig5 DIR`: DIR must be a `reproduce fig5` folder of `scale` whose case is the scale's
/// (the same bed and gas as the map's points).
fn fig5_folder_of_scale(w: &Path, scale: Scale) -> CliResult<PathBuf> {
    match marker(w)? {
        Some(m) if m.figure == "fig5" && m.scale == scale.name() => {}
        Some(m) => {
            return Err(CliError::usage(format!(
                "--with-fig5 {}: holds {} at scale {}; give a `granbub reproduce fig5 --scale {}` folder",
                w.display(),
                m.figure,
                m.scale,
                scale.name()
            )))
        }
        None => {
            return Err(CliError::usage(format!(
                "--with-fig5 {}: not a `granbub reproduce fig5` folder (no {MARKER}); run `granbub reproduce fig5 --scale {} --out {}` first",
                w.display(),
                scale.name(),
                w.display()
            )))
        }
    }
    let case = w.join("case.toml");
    let text = std::fs::read_to_string(&case)
        .map_err(|e| CliError::usage(format!("--with-fig5: {}: {e}", case.display())))?;
    // the case it resolves to, not its text: comments may differ between versions
    if Case::from_toml_str(&text, &[]).ok() != Some(scale.case()) {
        return Err(CliError::usage(format!(
            "--with-fig5 {}: its case.toml is not this version's {} case; run `granbub reproduce fig5 --scale {} --out {} --plan-only` to plan it anew (its points keep their runs where their case stays the same), or leave --with-fig5 out",
            w.display(),
            scale.name(),
            scale.name(),
            w.display()
        )));
    }
    Ok(w.to_path_buf())
}

/// The marker of DIR, if any.
fn marker(dir: &Path) -> CliResult<Option<Marker>> {
    let p = dir.join(MARKER);
    match std::fs::read_to_string(&p) {
        Ok(t) => serde_json::from_str(&t)
            .map(Some)
            .map_err(|e| CliError::usage(format!("--out {}: {MARKER}: {e}", dir.display()))),
        Err(_) => Ok(None),
    }
}

pub fn run(a: ReproduceArgs) -> CliResult {
    if a.jobs == 0 {
        return Err(CliError::usage("--jobs 0: must be >= 1"));
    }
    granbub_sim::resources::check_threads("--threads-per-run", a.threads_per_run)
        .map_err(CliError::usage)?;
    if a.points == Some(0) {
        return Err(CliError::usage("--points 0: must be >= 1"));
    }
    let compare = match (&a.compare, a.figure) {
        (None, _) => None,
        (Some(c), FigureName::Fig5) => match marker(c)? {
            Some(m) if m.figure == "fig5" => Some((c.clone(), m)),
            _ => {
                return Err(CliError::usage(format!(
                    "--compare {}: not a `granbub reproduce fig5` folder (no {MARKER} of fig5)",
                    c.display()
                )))
            }
        },
        (Some(_), f) => {
            return Err(CliError::usage(format!(
                "--compare: only for fig5 (the scales compared point by point), not {}",
                f.name()
            )))
        }
    };
    let with_fig5 = match (&a.with_fig5, a.figure) {
        (None, _) => None,
        (Some(w), FigureName::Fig4) => Some(fig5_folder_of_scale(w, a.scale)?),
        (Some(_), f) => {
            return Err(CliError::usage(format!(
                "--with-fig5: only for fig4 (the map takes the examples' points), not {}",
                f.name()
            )))
        }
    };
    let dir = a.out.clone();
    if dir.exists() && !dir.is_dir() {
        return Err(CliError::usage(format!(
            "--out {}: is a file; give a folder",
            dir.display()
        )));
    }
    let want = Marker {
        figure: a.figure.name().into(),
        scale: a.scale.name().into(),
    };
    // fig2d on a fig3a folder of the same scale reads fig3a's runs
    let mut reuse_fig3a = false;
    match marker(&dir)? {
        Some(m) if m == want => {}
        Some(m) if m.scale == want.scale && m.figure == "fig3a" && a.figure == FigureName::Fig2d => {
            reuse_fig3a = true;
        }
        Some(m) => {
            return Err(CliError::usage(format!(
                "--out {}: holds the reproduction of {} at scale {}; give another --out for {} at scale {}",
                dir.display(),
                m.figure,
                m.scale,
                want.figure,
                want.scale
            )))
        }
        None if a.draw_only && a.seed_from.is_none() => {
            return Err(CliError::usage(format!(
                "--draw-only: {} holds no reproduction to draw; run `granbub reproduce {} --scale {} --out {}` (or with --plan-only) first",
                dir.display(),
                a.figure.name(),
                a.scale.name(),
                dir.display()
            )))
        }
        None => {
            plan::refuse_run_folder(&dir).map_err(|e| CliError::usage(e.0))?;
            if dir.join(plan::MANIFEST_JSON).exists() {
                return Err(CliError::usage(format!(
                    "--out {}: holds a sweep that `granbub reproduce` did not plan; give another --out",
                    dir.display()
                )));
            }
        }
    }
    std::fs::create_dir_all(&dir)
        .map_err(|e| CliError::usage(format!("--out {}: {e}", dir.display())))?;
    if !reuse_fig3a {
        write_text(&dir.join("case.toml"), &a.scale.case_text())?;
        write_text(&dir.join("sweep.toml"), &sweep_text(a.figure, a.scale))?;
        let (m, r) = plan::plan_with(&dir.join("sweep.toml"), &dir, false)
            .map_err(|e| CliError::usage(e.0))?;
        super::sweep::report_plan(&m, &r);
        let json = serde_json::to_string_pretty(&want).expect("marker serialises") + "\n";
        write_text(&dir.join(MARKER), &json)?;
    } else {
        note!(
            "{}: holds fig3a at scale {}; fig2d uses its runs at d* = 1.5 and 0.5",
            dir.display(),
            a.scale.name()
        );
    }
    let manifest = Manifest::load(&dir).map_err(|e| CliError::usage(e.0))?;
    if let Some(dest) = &a.seed_from {
        let figure = if reuse_fig3a {
            "fig3a"
        } else {
            a.figure.name()
        };
        let root = dest.join(format!("{figure}-{}", a.scale.name()));
        if !root.join(plan::POINTS_DIR).is_dir() {
            return Err(CliError::usage(format!(
                "--seed-from {}: holds no {figure}-{}/points; give the folder that `--export` wrote to (e.g. docs/reproduction)",
                dest.display(),
                a.scale.name()
            )));
        }
        let s = archive::seed(&dir, &manifest, &root).map_err(|e| CliError::failure(e.0))?;
        say!(
            "--seed-from: seeded {} finished point(s) from {}",
            s.seeded.len(),
            root.display()
        );
        for (name, why) in &s.skipped {
            say!("  not seeded: {name}: {why}");
        }
    }
    print_plan(&dir, &manifest, a.scale);
    if a.plan_only {
        say!(
            "planned {} points in {}; run them with `granbub reproduce {} --scale {} --out {}` or `granbub sweep slurm {} --submit`",
            manifest.points.len(),
            dir.display(),
            a.figure.name(),
            a.scale.name(),
            dir.display(),
            dir.display()
        );
        return Ok(());
    }
    let report = if a.draw_only {
        let done = manifest
            .points
            .iter()
            .filter(|p| exec::point_state(&dir, p) == exec::PointState::Done)
            .count();
        say!(
            "--draw-only: {done} of the {} points finished; drawing from those",
            manifest.points.len()
        );
        exec::PoolReport::default()
    } else {
        let _lock = sweep::lock_pool(&dir)?;
        let runner = sweep::runner(&dir, a.threads_per_run)?;
        let stop = sweep::stop_flag();
        let log = |s: &str| note!("{s}");
        let r = match a.points {
            None => exec::run_pool(
                &dir,
                &runner,
                &PoolOptions {
                    jobs: a.jobs,
                    rerun_failed: a.rerun_failed,
                },
                stop,
                &log,
            )
            .map_err(sweep::fail)?,
            Some(n) => run_first(&dir, &manifest, n, a.jobs, &runner, stop)?,
        };
        say!("{}", r.line());
        if stop.load(Ordering::SeqCst) {
            return Err(sweep::interrupted(format!(
                "interrupted; run `granbub reproduce {} --scale {} --out {}` again to resume",
                a.figure.name(),
                a.scale.name(),
                dir.display()
            )));
        }
        r
    };
    let written = match a.figure {
        FigureName::Fig5 => draw_fig5(&dir, &manifest, a.scale, compare.as_ref())?,
        FigureName::Fig3a => draw_fig3a(&dir, &manifest, a.scale)?,
        FigureName::Fig2d => draw_fig2d(&dir, &manifest, a.scale)?,
        FigureName::Fig4 => draw_fig4(&dir, &manifest, a.scale, with_fig5.as_deref())?,
    };
    for w in &written {
        say!("wrote {}", w.display());
    }
    if let Some(dest) = &a.export {
        let (root, n) = export(&dir, &manifest, a.figure, a.scale, dest)?;
        say!("exported {n} file(s) to {}", root.display());
    }
    if !report.failed.is_empty() || !report.skipped_failed.is_empty() {
        let mut idx = report.failed.clone();
        idx.extend(&report.skipped_failed);
        return Err(CliError::failure(format!(
            "{} point(s) failed (indices {idx:?}); their errors are in DIR/points/NAME/status.json (--rerun-failed runs them again)",
            idx.len()
        )));
    }
    Ok(())
}

/// Files of a reproduction folder that [`export`] copies (those that exist).
const EXPORTED: [&str; 12] = [
    "case.toml",
    "sweep.toml",
    "manifest.csv",
    "table.md",
    "table.csv",
    "table_fig2d.md",
    "table_fig2d.csv",
    "results.csv",
    "cone_band.csv",
    "fig3a.png",
    "fig2d.png",
    "fig4.png",
];

/// Copies the small results of the reproduction in `dir` to `dest/FIGURE-SCALE/` (files
/// unchanged are not rewritten); returns the folder and the number of files.
fn export(
    dir: &Path,
    m: &Manifest,
    figure: FigureName,
    scale: Scale,
    dest: &Path,
) -> CliResult<(PathBuf, usize)> {
    let root = dest.join(format!("{}-{}", figure.name(), scale.name()));
    std::fs::create_dir_all(&root)
        .map_err(|e| CliError::usage(format!("--export {}: {e}", dest.display())))?;
    let mut n = 0;
    let mut copy = |from: &Path, to: &Path| -> CliResult {
        archive::copy_if_changed(from, to).map_err(|e| CliError::failure(e.0))?;
        n += 1;
        Ok(())
    };
    for f in EXPORTED {
        if dir.join(f).is_file() {
            copy(&dir.join(f), &root.join(f))?;
        }
    }
    if let Ok(rd) = std::fs::read_dir(dir.join("fig5")) {
        let mut pngs: Vec<PathBuf> = rd.filter_map(|e| e.ok().map(|e| e.path())).collect();
        pngs.sort();
        for p in pngs
            .iter()
            .filter(|p| p.extension().is_some_and(|x| x == "png"))
        {
            copy(p, &root.join("fig5").join(p.file_name().expect("a file")))?;
        }
    }
    n += archive::export_points(dir, m, &root).map_err(|e| CliError::failure(e.0))?;
    Ok((root, n))
}

/// Runs (or resumes) the first `n` points, `jobs` at a time (`--points N`).
fn run_first(
    dir: &Path,
    m: &Manifest,
    n: usize,
    jobs: usize,
    runner: &exec::Runner,
    stop: &std::sync::atomic::AtomicBool,
) -> CliResult<exec::PoolReport> {
    use exec::Outcome;
    let n = n.min(m.points.len());
    let next = std::sync::atomic::AtomicUsize::new(0);
    let results = std::sync::Mutex::new(Vec::new());
    let mut error = None;
    std::thread::scope(|sc| {
        let handles: Vec<_> = (0..jobs.min(n).max(1))
            .map(|_| {
                sc.spawn(|| -> Result<(), granbub_sweep::SweepError> {
                    loop {
                        let i = next.fetch_add(1, Ordering::SeqCst);
                        if i >= n || stop.load(Ordering::SeqCst) {
                            return Ok(());
                        }
                        note!("[{}/{n}] {}: started", i + 1, m.points[i].name);
                        let (p, o) = exec::run_one(dir, i, runner, stop)?;
                        note!("[{}/{n}] {}: {o:?}", i + 1, p.name);
                        results.lock().expect("results").push((i, o));
                    }
                })
            })
            .collect();
        for h in handles {
            if let Ok(Err(e)) = h.join() {
                error = Some(e);
            }
        }
    });
    if let Some(e) = error {
        return Err(sweep::fail(e));
    }
    let mut r = exec::PoolReport {
        points: m.points.len(),
        ..Default::default()
    };
    let mut res = results.into_inner().expect("results");
    res.sort_by_key(|x| x.0);
    for (i, o) in res {
        match o {
            Outcome::Done { .. } => r.done.push(i),
            Outcome::AlreadyDone => r.skipped_done.push(i),
            Outcome::Failed(_) => r.failed.push(i),
            Outcome::Interrupted => r.interrupted.push(i),
            Outcome::Invalid(_) => r.invalid.push(i),
            Outcome::Busy(_) => r.busy.push(i),
        }
    }
    note!(
        "--points {n}: {} of the {} points not run",
        m.points.len() - n,
        m.points.len()
    );
    Ok(r)
}

/// How far a point that is running, interrupted or failed has got: its newest valid checkpoint's
/// time against the planned end time (empty for the other states, or without a checkpoint).
fn progress(dir: &Path, p: &PointEntry, state: &exec::PointState) -> String {
    use exec::PointState::{Failed, Interrupted, Running};
    if !matches!(state, Running | Interrupted | Failed(_)) {
        return String::new();
    }
    let pdir = Manifest::point_dir(dir, p);
    let Some(t) = granbub_sim::restart::resumes_from(&pdir.join(exec::RUN_DIR)) else {
        return String::new();
    };
    match exec::planned_end_time(&pdir) {
        Some(end) => format!(" (newest checkpoint at t = {t:.3} s of {end} s)"),
        None => format!(" (newest checkpoint at t = {t:.3} s)"),
    }
}

/// Prints the points with their estimated cost.
fn print_plan(dir: &Path, m: &Manifest, scale: Scale) {
    let cache = dir.join(exec::CACHE_DIR);
    let measured = if granbub_sim::rate::recorded(&cache).is_some() {
        rate(&cache)
    } else {
        rate(&granbub_sim::prepare::default_cache_dir())
    };
    let (r, source, scope) = (
        measured.particle_steps_per_second,
        &measured.source,
        rate_scope(&measured),
    );
    let mut total = 0.0;
    note!(
        "{} points at scale {} in {} (cost at {r:.3e} particle-steps/s, {source}):",
        m.points.len(),
        scale.name(),
        dir.display()
    );
    for p in &m.points {
        let state = exec::point_state(dir, p);
        let est = p.particles.zip(p.estimated_wall_seconds).map(|(n, w)| {
            let ps = w * granbub_sim::case::BENCHMARK_PARTICLE_STEPS_PER_SECOND;
            total += ps / r;
            format!("{n} particles, ~{}", human(ps / r))
        });
        note!(
            "  {} {}: {}, {}{}",
            p.index,
            p.name,
            est.unwrap_or_else(|| "invalid".into()),
            state.name(),
            progress(dir, p, &state)
        );
    }
    note!("  in all ~{} of runs ({scope})", human(total));
    // The gas grid's own error of the gas shift, by the 2-D finite-cluster model (the same for
    // every point of a scale but for d*): warn where it exceeds 3 %.
    for p in &m.points {
        let case = Case::read_file(&Manifest::point_dir(dir, p).join("case.toml"));
        if let Some(w) =
            case.and_then(|c| c.gas_grid_shift().and_then(|g| g.warning(c.gas.cell_size)))
        {
            note!("warning: {}: {w}", p.name);
        }
    }
}
