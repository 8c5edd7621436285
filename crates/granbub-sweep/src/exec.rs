//! Running points: `granbub sweep run` (a bounded pool of worker threads, each running one point
//! at a time as a subprocess `EXE run POINT/case.toml --out POINT/run`) and `granbub sweep
//! run-one` (one point, what a Slurm array task calls).
//!
//! A point is **finished** when `POINT/run/summary.json` exists, unless its run ended at its own
//! end time before the `time.end_time` the point's plan now asks for (a re-plan with a longer
//! end time keeps the run): such a run is continued from its last checkpoint with `EXE resume
//! POINT/run --end-time T`, like an interrupted one ([`extend_to`]). Finished points are skipped.
//! `POINT/status.json` records the state of the last attempt: `running`, `done`, `failed` (with
//! the error: the run's last `error:` line, or its last log lines), `interrupted` (stopped by
//! Ctrl-C/SIGTERM, to the pool or to the run alone; the run got the signal or the pool's
//! [`STOP_REQUEST`], wrote a checkpoint, exited 130/143, and the next call continues it with
//! `EXE resume POINT/run`, bit for bit) or `invalid` (the case did not validate at plan time;
//! never run). Failed points are rerun only with `--rerun-failed` (the pool) or by `run-one`.
//!
//! **Bulk beds:** the children get `GRANBUB_CACHE=DIR/bed-cache` (unless it is set already), and
//! the first run of each distinct bulk bed prepares it alone (holding `DIR/locks/bulk-KEY.lock`
//! until the settled bed is in the cache; later points of that bed wait, locally by scheduling
//! other beds first, under Slurm on the lock), so each bulk bed is prepared once and then read
//! from the cache while the first run goes on.

use crate::plan::{Manifest, PointEntry};
use crate::SweepError;
use serde::Serialize;
use std::collections::{HashSet, VecDeque};
use std::fs::File;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Condvar, Mutex};
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

pub use crate::status::{Status, CACHE_DIR, LOCK_DIR, RUN_DIR, RUN_LOG, STATUS_JSON, SUMMARY_JSON};

/// State of a point as found on disk.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum PointState {
    /// Never run (or its last attempt left no status).
    Pending,
    /// Finished: summary.json exists.
    Done,
    /// The last attempt failed (its error).
    Failed(String),
    /// The last attempt was stopped by a signal.
    Interrupted,
    /// The case does not resolve or validate (why).
    Invalid(String),
    /// A status says running (another process runs it, or a run that was killed hard).
    Running,
}

impl PointState {
    /// The state's name in results.csv and status.json.
    pub fn name(&self) -> &'static str {
        match self {
            PointState::Pending => "pending",
            PointState::Done => "done",
            PointState::Failed(_) => "failed",
            PointState::Interrupted => "interrupted",
            PointState::Invalid(_) => "invalid",
            PointState::Running => "running",
        }
    }
}

/// A run child dies with its pool: SIGTERM (a checkpoint, then exit 143) when the pool process
/// ends for any reason, SIGKILL included (Linux `PR_SET_PDEATHSIG`), so that no orphan goes on
/// preparing or running a point that the next pool takes up.
fn die_with_the_pool(cmd: &mut Command) {
    #[cfg(target_os = "linux")]
    {
        use std::os::unix::process::CommandExt;
        // SAFETY: prctl(2), getppid(2) and raise(3) are async-signal-safe; nothing else runs
        // between fork and exec.
        let parent = unsafe { libc::getpid() };
        unsafe {
            cmd.pre_exec(move || {
                if libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGTERM) != 0 {
                    return Err(std::io::Error::last_os_error());
                }
                // the pool died between fork and prctl
                if libc::getppid() != parent {
                    libc::raise(libc::SIGTERM);
                }
                Ok(())
            });
        }
    }
    #[cfg(not(target_os = "linux"))]
    let _ = cmd;
}

/// The state of point `p` of the sweep in `dir`, read from its run where the pool's record
/// (`status.json`) may be out of date: a summary.json that reads is done (even if the record says
/// failed: a run that finished after its pool died), a damaged one is not; a record that says
/// running while no process holds the point is interrupted (with a checkpoint) or pending.
pub fn point_state(dir: &Path, p: &PointEntry) -> PointState {
    let pdir = Manifest::point_dir(dir, p);
    if !p.valid {
        return PointState::Invalid(p.error.clone().unwrap_or_default());
    }
    let run = pdir.join(RUN_DIR);
    let resumable = granbub_sim::restart::newest(&run).is_some();
    let summary = run.join(SUMMARY_JSON);
    if summary.exists() {
        if granbub_sim::output::Summary::read(&summary).is_ok() {
            return if extend_to(&pdir).is_some() {
                PointState::Interrupted
            } else {
                PointState::Done
            };
        }
        if !resumable {
            return PointState::Failed(format!(
                "{}: damaged, and no checkpoint to finish it from",
                summary.display()
            ));
        }
        return PointState::Interrupted;
    }
    match Status::load(&pdir) {
        None => PointState::Pending,
        Some(s) => match s.state.as_str() {
            "failed" => PointState::Failed(s.error.unwrap_or_default()),
            "interrupted" => PointState::Interrupted,
            "running" if !held(&pdir) => {
                if resumable {
                    PointState::Interrupted
                } else {
                    PointState::Pending
                }
            }
            "running" => PointState::Running,
            "invalid" => PointState::Invalid(s.error.unwrap_or_default()),
            _ => PointState::Pending,
        },
    }
}

/// Whether a process holds the point folder's lock now (a pool or `run-one` runs it).
fn held(pdir: &Path) -> bool {
    if !pdir.join(granbub_sim::lock::LOCK_FILE).exists() {
        return false;
    }
    matches!(
        granbub_sim::lock::lock_dir(pdir),
        Err(granbub_sim::lock::LockError::Busy { .. })
    )
}

pub use granbub_sim::output::END_TIME_TOLERANCE;

/// `time.end_time` of the case file at `path` \[s\].
fn end_time_of(path: &Path) -> Option<f64> {
    granbub_sim::Case::read_file(path).map(|c| c.time.end_time)
}

/// The point's planned `time.end_time` (`POINT/case.toml`) \[s\].
pub fn planned_end_time(pdir: &Path) -> Option<f64> {
    end_time_of(&pdir.join("case.toml"))
}

/// The time a finished run of the point in `pdir` is to be extended to, if any: the run ended
/// at its own end time (`stop_reason = "end_time"`) more than [`END_TIME_TOLERANCE`] before the
/// point's planned `time.end_time` (a re-plan with a longer end time, which keeps the run: see
/// [`crate::plan::plan_with`]). A run that stopped at the surface, at the bottom or as decided
/// is finished whatever the plan's end time.
pub fn extend_to(pdir: &Path) -> Option<f64> {
    let planned = planned_end_time(pdir)?;
    let s = granbub_sim::output::Summary::read(&pdir.join(RUN_DIR).join(SUMMARY_JSON)).ok()?;
    s.summary.ended_short_of(planned).then_some(planned)
}

/// Gives the run in `pdir` the point's case name where the two differ: a point whose swept
/// end time changed was renamed with its run (see [`crate::plan::plan_with`]), and the
/// continued run's summary.json is to carry the new name. The name is a label; `resume`
/// accepts the run's checkpoints under either.
fn adopt_point_name(pdir: &Path) -> Result<(), SweepError> {
    let run_case = pdir.join(RUN_DIR).join(granbub_sim::output::CASE_FILE);
    if let (Some(point), Some(mut run)) = (
        granbub_sim::Case::read_file(&pdir.join("case.toml")),
        granbub_sim::Case::read_file(&run_case),
    ) {
        if point.name != run.name {
            run.name = point.name;
            granbub_sim::output::write_text(&run_case, &run.to_toml())
                .map_err(|e| SweepError(format!("{}: {e}", run_case.display())))?;
        }
    }
    Ok(())
}

/// How points are run.
#[derive(Debug, Clone)]
pub struct Runner {
    /// The `granbub` executable (`std::env::current_exe()` in the CLI).
    pub exe: PathBuf,
    /// Threads per run (`--threads T` of `granbub run`); None: the run's default.
    pub threads: Option<usize>,
}

/// The result of one attempt.
#[derive(Debug, Clone, PartialEq)]
pub enum Outcome {
    /// The run finished.
    Done {
        /// Wall seconds of the attempt.
        wall_seconds: f64,
        /// The simulated regime.
        regime: Option<String>,
    },
    /// The run failed (its error).
    Failed(String),
    /// The run was stopped by a signal.
    Interrupted,
    /// The case is invalid (why).
    Invalid(String),
    /// Finished before: not run again.
    AlreadyDone,
    /// Another process runs the point now (its lock holder, said in the message); not touched.
    Busy(String),
}

fn now() -> f64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map(|d| d.as_secs_f64())
        .unwrap_or(0.0)
}

fn hostname() -> Option<String> {
    std::fs::read_to_string("/proc/sys/kernel/hostname")
        .ok()
        .map(|s| s.trim().to_string())
}

/// The error of a failed run from its log: the last `error:` line, else the last 3 lines.
fn error_from_log(log: &Path) -> String {
    let text = std::fs::read_to_string(log).unwrap_or_default();
    let lines: Vec<&str> = text
        .lines()
        .map(str::trim)
        .filter(|l| !l.is_empty())
        .collect();
    if let Some(l) = lines.iter().rev().find(|l| l.starts_with("error")) {
        return l.to_string();
    }
    let n = lines.len();
    lines[n.saturating_sub(3)..].join(" | ")
}

fn regime_of(summary: &Path) -> Option<String> {
    let r = granbub_sim::output::Summary::read(summary).ok()?;
    (!r.lacks.contains(&"regime")).then_some(r.summary.regime)
}

/// Holds `DIR/locks/bulk-KEY.lock` while the first run of a bulk bed prepares it.
/// Whether the settled bulk bed with `key` is in the sweep's bed cache.
fn bed_cached(dir: &Path, key: &str) -> bool {
    let cache_dir = std::env::var_os("GRANBUB_CACHE")
        .map(PathBuf::from)
        .unwrap_or_else(|| dir.join(CACHE_DIR));
    granbub_sim::prepare::bulk_cache_path(&cache_dir, key).exists()
}

/// The signal with which the pool asks a run to write a checkpoint and stop (`granbub run`
/// treats it as a first SIGTERM). Unlike a second SIGINT or SIGTERM it never ends a run at once:
/// a run that already got the terminal's Ctrl-C or Slurm's SIGTERM directly, and is writing its
/// checkpoint, just goes on writing it.
pub const STOP_REQUEST: i32 = libc::SIGUSR1;

/// `granbub run`'s exit code after SIGINT (128 + 2), with a checkpoint written (or, during the
/// bed preparation, with nothing to resume).
pub const RUN_STOPPED_BY_SIGINT: i32 = 130;
/// `granbub run`'s exit code after SIGTERM or [`STOP_REQUEST`] (128 + 15).
pub const RUN_STOPPED_BY_SIGTERM: i32 = 143;

/// How long [`stop_child`] waits for a run that was asked to stop to write its checkpoint
/// (the end of its coupling interval, then a checkpoint of a few hundred MB at the paper's
/// scale) before it sends SIGTERM.
pub const CHECKPOINT_WAIT: Duration = Duration::from_secs(120);

/// Stops a run so that it can be resumed: waits `grace` for it to stop by itself (a terminal's
/// Ctrl-C or Slurm's SIGTERM reach it directly; it then writes a checkpoint and exits), then
/// sends [`STOP_REQUEST`] (the same, and harmless to a run already stopping) and waits
/// [`CHECKPOINT_WAIT`] for it; then SIGTERM, after 10 s a second SIGTERM (which ends a run at once;
/// the cached bed and the last checkpoint are kept), and after 5 s more SIGKILL.
/// Returns the run's exit code (None if a signal ended it).
fn stop_child(child: &mut std::process::Child, grace: Duration) -> Option<i32> {
    let wait = |child: &mut std::process::Child, d: Duration| {
        let t0 = Instant::now();
        while t0.elapsed() < d {
            if let Ok(Some(s)) = child.try_wait() {
                return Some(s.code());
            }
            std::thread::sleep(Duration::from_millis(20));
        }
        None
    };
    let send = |child: &std::process::Child, signal: i32| {
        if let Ok(pid) = i32::try_from(child.id()) {
            // SAFETY: kill(2) on our own child's pid; no memory is touched.
            unsafe {
                libc::kill(pid, signal);
            }
        }
    };
    if let Some(c) = wait(child, grace) {
        return c;
    }
    send(child, STOP_REQUEST);
    if let Some(c) = wait(child, CHECKPOINT_WAIT) {
        return c;
    }
    send(child, libc::SIGTERM);
    if let Some(c) = wait(child, Duration::from_secs(10)) {
        return c;
    }
    send(child, libc::SIGTERM);
    if let Some(c) = wait(child, Duration::from_secs(5)) {
        return c;
    }
    let _ = child.kill();
    child.wait().ok().and_then(|s| s.code())
}

struct BedGuard {
    _file: Option<File>,
    ready: Option<PathBuf>,
}

fn bed_guard(dir: &Path, p: &PointEntry) -> BedGuard {
    let none = BedGuard {
        _file: None,
        ready: None,
    };
    let Some(key) = &p.bulk_key else { return none };
    let locks = dir.join(LOCK_DIR);
    let ready = locks.join(format!("bulk-{key}.ready"));
    if ready.exists() || std::fs::create_dir_all(&locks).is_err() {
        return none;
    }
    let Ok(f) = File::options()
        .create(true)
        .truncate(false)
        .write(true)
        .open(locks.join(format!("bulk-{key}.lock")))
    else {
        return none;
    };
    if f.lock().is_err() {
        return none;
    }
    if ready.exists() {
        return none;
    }
    BedGuard {
        _file: Some(f),
        ready: Some(ready),
    }
}

/// Runs point `p` of the sweep in `dir` (unless finished); `stop` interrupts it.
pub fn run_point(
    dir: &Path,
    p: &PointEntry,
    runner: &Runner,
    stop: &AtomicBool,
) -> Result<Outcome, SweepError> {
    let pdir = Manifest::point_dir(dir, p);
    if !p.valid {
        return Ok(Outcome::Invalid(p.error.clone().unwrap_or_default()));
    }
    let run = pdir.join(RUN_DIR);
    let summary = run.join(SUMMARY_JSON);
    let io = |path: &Path, e: std::io::Error| SweepError(format!("{}: {e}", path.display()));
    std::fs::create_dir_all(&pdir).map_err(|e| io(&pdir, e))?;
    // one process per point: a second pool, or a run-one of a point the pool runs, leaves it
    let _lock = match granbub_sim::lock::lock_dir(&pdir) {
        Ok(l) => l,
        Err(e @ granbub_sim::lock::LockError::Busy { .. }) => {
            return Ok(Outcome::Busy(format!("{}: {e}", pdir.display())))
        }
        Err(e) => return Err(SweepError(e.to_string())),
    };
    let extend = extend_to(&pdir);
    // a damaged summary.json is not a finished point: its run is finished from its checkpoint
    if granbub_sim::output::Summary::read(&summary).is_ok() && extend.is_none() {
        return Ok(Outcome::AlreadyDone);
    }
    let case = pdir.join("case.toml");
    if !case.exists() {
        let prev = Status::load(&pdir).unwrap_or_default();
        let msg = format!("{}: missing (re-plan the sweep)", case.display());
        Status {
            state: "failed".into(),
            error: Some(msg.clone()),
            finished: Some(now()),
            attempts: prev.attempts + 1,
            host: hostname(),
            ..Default::default()
        }
        .save(&pdir)?;
        return Ok(Outcome::Failed(msg));
    }
    let guard = bed_guard(dir, p);
    if stop.load(Ordering::SeqCst) {
        return Ok(Outcome::Interrupted);
    }
    // a run stopped by a signal (or killed) continues from its checkpoint, bit for bit
    let resume = granbub_sim::restart::newest(&run).is_some()
        && run.join(granbub_sim::output::CASE_FILE).exists();
    if let (Some(t), false) = (extend, resume) {
        // a finished run is never deleted to be run longer
        let msg = format!(
            "{}: finished at its own end time, and the plan asks for t = {t} s, but it has no checkpoint to continue from; run the point anew by removing {}",
            pdir.display(),
            run.display()
        );
        return Ok(Outcome::Failed(msg));
    }
    if run.exists() && !resume {
        // a run that still works there (an orphan of a pool that was killed) keeps its folder
        match granbub_sim::lock::lock_dir(&run) {
            Err(e @ granbub_sim::lock::LockError::Busy { .. }) => {
                return Ok(Outcome::Busy(format!("{}: {e}", run.display())))
            }
            Ok(l) => drop(l),
            Err(_) => {}
        }
        std::fs::remove_dir_all(&run).map_err(|e| io(&run, e))?;
    }
    if resume {
        adopt_point_name(&pdir)?;
    }
    let prev = Status::load(&pdir).unwrap_or_default();
    let mut status = Status {
        state: "running".into(),
        started: Some(now()),
        attempts: prev.attempts + 1,
        host: hostname(),
        slurm_task: match (
            std::env::var("SLURM_ARRAY_JOB_ID"),
            std::env::var("SLURM_ARRAY_TASK_ID"),
        ) {
            (Ok(j), Ok(t)) => Some(format!("{j}_{t}")),
            _ => std::env::var("SLURM_JOB_ID").ok(),
        },
        ..Default::default()
    };
    status.save(&pdir)?;
    let log_path = pdir.join(RUN_LOG);
    let log = if resume {
        File::options().append(true).create(true).open(&log_path)
    } else {
        File::create(&log_path)
    }
    .map_err(|e| io(&log_path, e))?;
    let log2 = log.try_clone().map_err(|e| io(&log_path, e))?;
    let mut cmd = Command::new(&runner.exe);
    if resume {
        cmd.arg("resume").arg(&run);
        // the plan's end time rules: a re-plan may have moved it (an extension, see
        // `extend_to`, is such a move)
        let own = end_time_of(&run.join(granbub_sim::output::CASE_FILE));
        if let Some(t) = planned_end_time(&pdir).filter(|&t| Some(t) != own) {
            cmd.arg("--end-time").arg(format!("{t}"));
        }
    } else {
        cmd.arg("run").arg(&case).arg("--out").arg(&run);
    }
    if let Some(t) = runner.threads {
        cmd.arg("--threads").arg(t.to_string());
        cmd.env("RAYON_NUM_THREADS", t.to_string());
    }
    if std::env::var_os("GRANBUB_CACHE").is_none() {
        cmd.env("GRANBUB_CACHE", dir.join(CACHE_DIR));
    }
    cmd.stdin(Stdio::null())
        .stdout(Stdio::from(log))
        .stderr(Stdio::from(log2));
    let t0 = Instant::now();
    let finish = |status: &mut Status, state: &str, error: Option<String>, code: Option<i32>| {
        status.state = state.into();
        status.error = error;
        status.exit_code = code;
        status.finished = Some(now());
        status.wall_seconds = Some(t0.elapsed().as_secs_f64());
        status.save(&pdir)
    };
    die_with_the_pool(&mut cmd);
    let mut child = match cmd.spawn() {
        Ok(c) => c,
        Err(e) => {
            let msg = format!("cannot start {}: {e}", runner.exe.display());
            finish(&mut status, "failed", Some(msg.clone()), None)?;
            return Ok(Outcome::Failed(msg));
        }
    };
    let mut guard = guard;
    let exit = loop {
        // the bulk bed is cached as soon as it settled: let the other points read it
        if let (Some(ready), Some(key)) = (&guard.ready, &p.bulk_key) {
            if bed_cached(dir, key) {
                let _ = std::fs::write(ready, b"");
                guard = BedGuard {
                    _file: None,
                    ready: None,
                };
            }
        }
        if stop.load(Ordering::SeqCst) {
            // the run writes a checkpoint at the end of its coupling interval and exits 143;
            // the next call resumes it (see stop_child)
            let code = stop_child(&mut child, Duration::from_secs(2));
            if code == Some(0) && summary.exists() {
                // the run finished within the grace time: it is done, not interrupted
                finish(&mut status, "done", None, code)?;
                return Ok(Outcome::Done {
                    wall_seconds: t0.elapsed().as_secs_f64(),
                    regime: regime_of(&summary),
                });
            }
            finish(&mut status, "interrupted", None, code)?;
            return Ok(Outcome::Interrupted);
        }
        match child.try_wait() {
            Ok(Some(s)) => break s,
            Ok(None) => std::thread::sleep(Duration::from_millis(50)),
            Err(e) => return Err(SweepError(format!("waiting for the run: {e}"))),
        }
    };
    let wall = t0.elapsed().as_secs_f64();
    let outcome = if summary.exists() {
        finish(&mut status, "done", None, exit.code())?;
        Outcome::Done {
            wall_seconds: wall,
            regime: regime_of(&summary),
        }
    } else if stop.load(Ordering::SeqCst) {
        // The terminal's SIGINT reached the child too.
        finish(&mut status, "interrupted", None, exit.code())?;
        return Ok(Outcome::Interrupted);
    } else if matches!(
        exit.code(),
        Some(RUN_STOPPED_BY_SIGINT | RUN_STOPPED_BY_SIGTERM)
    ) {
        // The run alone got SIGINT/SIGTERM (`kill PID`), wrote its checkpoint and exited: it is
        // resumed like a point the pool stopped, not skipped as failed. The pool goes on.
        finish(&mut status, "interrupted", None, exit.code())?;
        Outcome::Interrupted
    } else {
        let msg = if exit.success() {
            "the run exited 0 but wrote no summary.json".to_string()
        } else {
            let e = error_from_log(&log_path);
            let code = exit
                .code()
                .map_or("a signal".to_string(), |c| format!("code {c}"));
            if e.is_empty() {
                format!("the run exited with {code}")
            } else {
                format!("the run exited with {code}: {e}")
            }
        };
        finish(&mut status, "failed", Some(msg.clone()), exit.code())?;
        Outcome::Failed(msg)
    };
    if let Some(ready) = &guard.ready {
        let _ = std::fs::write(ready, b"");
    }
    drop(guard);
    Ok(outcome)
}

/// Options of `granbub sweep run`.
#[derive(Debug, Clone)]
pub struct PoolOptions {
    /// Points run at once.
    pub jobs: usize,
    /// Run the points that failed before again.
    pub rerun_failed: bool,
}

/// What a pool call did.
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize)]
pub struct PoolReport {
    /// Points of the sweep.
    pub points: usize,
    /// Finished by this call.
    pub done: Vec<usize>,
    /// Skipped as finished before.
    pub skipped_done: Vec<usize>,
    /// Skipped because they failed before (no --rerun-failed).
    pub skipped_failed: Vec<usize>,
    /// Failed in this call.
    pub failed: Vec<usize>,
    /// Invalid points.
    pub invalid: Vec<usize>,
    /// Stopped by a signal in this call.
    pub interrupted: Vec<usize>,
    /// Run by another process at the time (locked): left to it.
    pub busy: Vec<usize>,
}

impl PoolReport {
    /// One line: "12 points: 4 done now, 6 already done, 1 failed, 1 invalid".
    pub fn line(&self) -> String {
        let mut parts = vec![format!("{} done now", self.done.len())];
        for (n, what) in [
            (self.skipped_done.len(), "already done"),
            (self.failed.len(), "failed"),
            (
                self.skipped_failed.len(),
                "failed before (not rerun; --rerun-failed reruns them)",
            ),
            (self.invalid.len(), "invalid"),
            (self.interrupted.len(), "interrupted (a later call resumes)"),
            (self.busy.len(), "run by another process"),
        ] {
            if n > 0 {
                parts.push(format!("{n} {what}"));
            }
        }
        format!("{} points: {}", self.points, parts.join(", "))
    }
}

struct Sched {
    pending: VecDeque<usize>,
    /// Bulk keys whose first run is in flight.
    first_in_flight: HashSet<String>,
    /// Bulk keys with a finished run (the bed is cached).
    ready: HashSet<String>,
}

/// Runs every unfinished point of the sweep in `dir` on `opts.jobs` workers.
pub fn run_pool(
    dir: &Path,
    runner: &Runner,
    opts: &PoolOptions,
    stop: &AtomicBool,
    log: &(dyn Fn(&str) + Sync),
) -> Result<PoolReport, SweepError> {
    let m = Manifest::load(dir)?;
    let mut report = PoolReport {
        points: m.points.len(),
        ..Default::default()
    };
    let mut pending = VecDeque::new();
    for p in &m.points {
        match point_state(dir, p) {
            PointState::Done => report.skipped_done.push(p.index),
            PointState::Invalid(e) => {
                log(&format!(
                    "[{}] {}: invalid case, not run: {e}",
                    p.index, p.name
                ));
                report.invalid.push(p.index)
            }
            PointState::Failed(e) if !opts.rerun_failed => {
                log(&format!(
                    "[{}] {}: failed before, not rerun (--rerun-failed): {e}",
                    p.index, p.name
                ));
                report.skipped_failed.push(p.index)
            }
            _ => pending.push_back(p.index),
        }
    }
    let total = pending.len();
    log(&format!(
        "{}: {} points, {} to run on {} worker(s), {} already done",
        dir.display(),
        m.points.len(),
        total,
        opts.jobs.max(1),
        report.skipped_done.len()
    ));
    let sched = Mutex::new(Sched {
        pending,
        first_in_flight: HashSet::new(),
        ready: HashSet::new(),
    });
    let cv = Condvar::new();
    let results = Mutex::new(Vec::<(usize, Result<Outcome, SweepError>)>::new());
    let started = std::sync::atomic::AtomicUsize::new(0);
    std::thread::scope(|s| {
        for _ in 0..opts.jobs.max(1) {
            s.spawn(|| loop {
                let idx = {
                    let mut g = sched.lock().unwrap();
                    loop {
                        if stop.load(Ordering::SeqCst) || g.pending.is_empty() {
                            break None;
                        }
                        // a point waits while the first point of its bulk bed prepares it
                        let pos = g.pending.iter().position(|&i| {
                            m.points[i].bulk_key.as_ref().is_none_or(|k| {
                                g.ready.contains(k)
                                    || !g.first_in_flight.contains(k)
                                    || bed_cached(dir, k)
                            })
                        });
                        if let Some(pos) = pos {
                            let i = g.pending.remove(pos).unwrap();
                            if let Some(k) = &m.points[i].bulk_key {
                                if !g.ready.contains(k) {
                                    g.first_in_flight.insert(k.clone());
                                }
                            }
                            break Some(i);
                        }
                        g = cv.wait_timeout(g, Duration::from_millis(200)).unwrap().0;
                    }
                };
                let Some(i) = idx else { break };
                let p = &m.points[i];
                let n = started.fetch_add(1, Ordering::SeqCst) + 1;
                log(&format!("[{n}/{total}] {} (index {i}): started", p.name));
                let r = run_point(dir, p, runner, stop);
                match &r {
                    Ok(Outcome::Done {
                        wall_seconds,
                        regime,
                    }) => log(&format!(
                        "[{n}/{total}] {}: done in {wall_seconds:.1} s, regime {}",
                        p.name,
                        regime.as_deref().unwrap_or("?")
                    )),
                    Ok(Outcome::Failed(e)) => {
                        log(&format!("[{n}/{total}] {}: FAILED: {e}", p.name))
                    }
                    Ok(Outcome::Interrupted) => {
                        log(&format!("[{n}/{total}] {}: interrupted", p.name))
                    }
                    Ok(Outcome::Busy(e)) => log(&format!("[{n}/{total}] {}: skipped: {e}", p.name)),
                    Ok(_) => {}
                    Err(e) => log(&format!("[{n}/{total}] {}: error: {e}", p.name)),
                }
                {
                    let mut g = sched.lock().unwrap();
                    if let Some(k) = &p.bulk_key {
                        g.first_in_flight.remove(k);
                        g.ready.insert(k.clone());
                    }
                }
                cv.notify_all();
                results.lock().unwrap().push((i, r));
            });
        }
    });
    let mut results = results.into_inner().unwrap();
    results.sort_by_key(|r| r.0);
    let mut first_err = None;
    for (i, r) in results {
        match r {
            Ok(Outcome::Done { .. }) => report.done.push(i),
            Ok(Outcome::AlreadyDone) => report.skipped_done.push(i),
            Ok(Outcome::Failed(_)) => report.failed.push(i),
            Ok(Outcome::Interrupted) => report.interrupted.push(i),
            Ok(Outcome::Invalid(_)) => report.invalid.push(i),
            Ok(Outcome::Busy(_)) => report.busy.push(i),
            Err(e) => {
                report.failed.push(i);
                first_err.get_or_insert(e);
            }
        }
    }
    // Points never started because of a stop.
    for i in sched.into_inner().unwrap().pending {
        report.interrupted.push(i);
    }
    report.interrupted.sort();
    if let Some(e) = first_err {
        log(&format!("error: {e}"));
    }
    Ok(report)
}

/// Runs point `index` of the sweep in `dir` (`granbub sweep run-one`).
pub fn run_one(
    dir: &Path,
    index: usize,
    runner: &Runner,
    stop: &AtomicBool,
) -> Result<(PointEntry, Outcome), SweepError> {
    let m = Manifest::load(dir)?;
    let p = m.points.get(index).cloned().ok_or_else(|| {
        SweepError(format!(
            "--index {index}: the sweep has {} points (0..={})",
            m.points.len(),
            m.points.len().saturating_sub(1)
        ))
    })?;
    let o = run_point(dir, &p, runner, stop)?;
    Ok((p, o))
}

/// The process's stop flag, set by Ctrl-C (SIGINT), SIGTERM (Slurm's time limit, `scancel`) or
/// SIGHUP; the handler (a signal-hook thread, so it may print) is installed on the first call.
/// `warn` gets the error if it cannot be.
pub fn stop_on_signals(warn: &dyn Fn(&str)) -> &'static AtomicBool {
    static STOP: AtomicBool = AtomicBool::new(false);
    static INSTALLED: std::sync::Once = std::sync::Once::new();
    INSTALLED.call_once(|| {
        use signal_hook::consts::{SIGHUP, SIGINT, SIGTERM};
        match signal_hook::iterator::Signals::new([SIGINT, SIGTERM, SIGHUP]) {
            Ok(mut signals) => {
                std::thread::spawn(move || {
                    for _ in signals.forever() {
                        if !STOP.swap(true, Ordering::SeqCst) {
                            eprintln!(
                                "stopping: the running points write a checkpoint and stop \
                                 (a later call resumes them)"
                            );
                        }
                    }
                });
            }
            Err(e) => warn(&e.to_string()),
        }
    });
    &STOP
}
