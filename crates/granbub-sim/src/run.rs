//! The run loop: the prepared bed with the box vibrating (box frame, g_eff(t)) and the gas of
//! `granbub-cfd` coupled every N DEM steps (cfdemCoupling model A); cluster metrics every
//! `output.metrics_interval`, VTK frames every `output.vtk_interval`, strip snapshots every
//! `output.strip_interval`, checkpoints every `output.checkpoint_interval` ([`crate::restart`]);
//! stops at `time.end_time`, or when the cluster centroid comes within `stop.surface_distance`
//! W_c of the bed surface, or its 5 % height quantile within `stop.bottom_distance` d_c of the
//! bottom (after `stop.min_time`).
//!
//! Reliability: a run or resume holds the lock of its folder ([`crate::lock`]; a second one is
//! refused naming the holder) and first removes temporary files a killed write left there.
//! SIGINT/SIGTERM (the `stop` flag of [`RunOptions`]) write a checkpoint and stop
//! ([`SimError::Interrupted`]; during the bed preparation they stop it at once,
//! [`SimError::InterruptedPreparing`]); [`resume_case`] continues from the newest valid checkpoint bit for
//! bit. Guards after every coupling interval stop the run with [`SimError::BlowUp`] (NaN/inf,
//! overlap above `guard.max_overlap`, a particle outside the box, a gas mass residual above
//! `guard.max_gas_mass_error`, a diverging pressure solve), keeping the last good checkpoint.
//!
//! With `gas.enabled = false` the DEM runs alone with the drag left at zero; summary.json then
//! says `"gas": false`.

use crate::analysis::{cluster_metrics, to_csv, FrameMetrics};
use crate::case::Case;
use crate::classifier::{classify, StopReason};
use crate::output::{self, Snapshot, Summary};
use crate::prepare::{self, PrepareReport, CLUSTER};
use crate::restart::{self, Engine, LoopState};
use granbub_cfd::coupling::{CfdDem, CouplingConfig, InletFrame};
use granbub_cfd::{CfdError, Gas};
use granbub_dem::bed::packed_height;
use granbub_dem::checkpoint::CheckpointError;
use granbub_dem::container::{Vibration, VibrationFrame};
use granbub_dem::io::vtk::{write_vtu, PvdCollection};
use granbub_dem::system::DemSystem;
use granbub_dem::DemError;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

/// A run failure.
#[derive(Debug, thiserror::Error)]
pub enum SimError {
    /// Bad input (the out folder, the case, a checkpoint that cannot be used).
    #[error("{0}")]
    Input(String),
    /// A physical blow-up caught by a guard; the last good checkpoint is kept.
    #[error("blow-up: {what}; {}", match .checkpoint {
        Some(p) => format!("the last good checkpoint {} is kept (fix the case, then start again, or `granbub resume` to see it again)", p.display()),
        None => "no checkpoint was written before it".to_string(),
    })]
    BlowUp {
        what: String,
        checkpoint: Option<PathBuf>,
    },
    /// Stopped by a signal after writing a checkpoint.
    #[error("stopped by {} at t = {time:.4} s (step {step}); checkpoint {}; continue with `granbub resume {}`", signal_name(*.signal), .checkpoint.display(), .dir.display())]
    Interrupted {
        signal: i32,
        time: f64,
        step: u64,
        checkpoint: PathBuf,
        dir: PathBuf,
    },
    /// Stopped by a signal while preparing the bed, before the first checkpoint: nothing to
    /// resume (the run folder is left empty; a bulk bed not yet settled is not cached).
    #[error("stopped by {} during the bed preparation, before the first checkpoint: nothing to resume; run the case again to start over (into {})", signal_name(*.signal), .dir.display())]
    InterruptedPreparing { signal: i32, dir: PathBuf },
    #[error("DEM: {0}")]
    Dem(#[from] DemError),
    #[error("gas: {0}")]
    Cfd(#[from] CfdError),
    #[error("{0}")]
    Io(String),
}

/// SIGINT's number.
pub const SIGINT: i32 = 2;
/// SIGTERM's number.
pub const SIGTERM: i32 = 15;

fn signal_name(s: i32) -> String {
    match s {
        SIGINT => "SIGINT (Ctrl-C)".into(),
        SIGTERM => "SIGTERM".into(),
        s => format!("signal {s}"),
    }
}

fn io_err(path: &Path, e: std::io::Error) -> SimError {
    if e.kind() == std::io::ErrorKind::StorageFull {
        return SimError::Input(format!(
            "{}: no space left on the device: free space (or choose another --out), then start again or `granbub resume` the run folder",
            path.display()
        ));
    }
    SimError::Io(format!("{}: {e}", path.display()))
}

/// An error creating or writing the out folder: the user's input (exit 2).
fn out_err(path: &Path, e: std::io::Error) -> SimError {
    match io_err(path, e) {
        SimError::Io(m) => SimError::Input(format!(
            "--out: cannot write {m} (choose a writable folder)"
        )),
        other => other,
    }
}

fn ckpt_err(e: CheckpointError) -> SimError {
    match e {
        CheckpointError::Io { path, source } => io_err(Path::new(&path), source),
        e => SimError::Input(e.to_string()),
    }
}

/// Progress of a run, reported after each metrics frame.
#[derive(Debug, Clone, Copy)]
pub struct Progress {
    pub time: f64,
    pub end_time: f64,
    pub particle_steps_per_second: f64,
    pub eta_seconds: f64,
    pub centroid_y: f64,
    pub coherence: f64,
}

/// Options of a run.
pub struct RunOptions<'a> {
    pub out: PathBuf,
    pub cache_dir: PathBuf,
    pub threads: Option<usize>,
    /// Overwrite a folder that holds another run.
    pub force: bool,
    pub log: &'a mut dyn FnMut(&str),
    pub progress: &'a mut dyn FnMut(&Progress),
    /// A signal number set asynchronously (SIGINT, SIGTERM): the run writes a checkpoint at the
    /// end of the current coupling interval and stops with [`SimError::Interrupted`].
    pub stop: Option<&'a AtomicUsize>,
    /// Called after every coupling interval with the DEM system (fault injection in tests,
    /// custom diagnostics); the guards run after it.
    pub after_interval: Option<&'a mut dyn FnMut(&mut DemSystem)>,
}

/// Refuses an out folder that holds another run (a case.toml or summary.json) unless `force`.
pub fn check_out_dir(out: &Path, force: bool) -> Result<(), SimError> {
    let holds_run = [output::CASE_FILE, output::SUMMARY_JSON, output::CLUSTER_CSV]
        .iter()
        .any(|f| out.join(f).exists())
        || out.join(restart::CHECKPOINT_DIR).exists();
    if holds_run && !force {
        return Err(SimError::Input(format!(
            "--out {}: holds another run (case.toml/summary.json/checkpoints); choose another folder, `granbub resume {}`, or pass --force to overwrite it",
            out.display(),
            out.display()
        )));
    }
    if out.exists() && !out.is_dir() {
        return Err(SimError::Input(format!(
            "--out {}: is a file, not a folder",
            out.display()
        )));
    }
    Ok(())
}

/// Takes the exclusive lock of a run folder (`granbub_sim::lock`): a second run or resume of
/// the same folder is refused naming the holder; a stale lock of a process that died is taken
/// over with a warning.
fn lock_run_dir(dir: &Path, log: &mut dyn FnMut(&str)) -> Result<crate::lock::DirLock, SimError> {
    let l = crate::lock::lock_dir(dir)
        .map_err(|e| SimError::Input(format!("--out {}: {e}", dir.display())))?;
    if let Some(pid) = l.stale_pid {
        log(&format!(
            "warning: {}: taking over the stale lock of pid {pid}, which ended without releasing it",
            dir.display()
        ));
    }
    Ok(l)
}

/// Removes the temporary files (`.NAME.tmp-PID[-SEQ]` of the atomic writes) that a process
/// killed while writing left in the run folder, its checkpoints, VTK and strip folders (the
/// folder is locked: no other writer is at work). Returns how many it removed.
pub fn remove_stale_temps(dir: &Path) -> usize {
    let mut n = 0;
    for d in [
        dir.to_path_buf(),
        dir.join(restart::CHECKPOINT_DIR),
        dir.join(output::VTK_DIR),
        dir.join(output::STRIP_DIR),
    ] {
        let Ok(rd) = std::fs::read_dir(&d) else {
            continue;
        };
        for e in rd.flatten() {
            let name = e.file_name();
            let name = name.to_string_lossy();
            if name.starts_with('.')
                && name.contains(".tmp-")
                && e.file_type().is_ok_and(|t| t.is_file())
                && std::fs::remove_file(e.path()).is_ok()
            {
                n += 1;
            }
        }
    }
    n
}

fn report_stale_temps(dir: &Path, log: &mut dyn FnMut(&str)) {
    let n = remove_stale_temps(dir);
    if n > 0 {
        log(&format!(
            "removed {n} temporary file(s) left in {} by an interrupted write",
            dir.display()
        ));
    }
}

impl Engine {
    fn dem_mut(&mut self) -> &mut DemSystem {
        match self {
            Engine::Coupled(c) => &mut c.dem,
            Engine::DemOnly(d, _) => d,
        }
    }

    /// One coupling interval (N DEM steps and a gas step); returns the DEM steps done.
    fn advance(&mut self) -> Result<u64, SimError> {
        match self {
            Engine::Coupled(c) => {
                c.step().map_err(blow_up_cfd)?;
                Ok(c.config.dem_steps_per_gas_step)
            }
            Engine::DemOnly(d, n) => {
                d.run(*n).map_err(blow_up_dem)?;
                Ok(*n)
            }
        }
    }

    /// The guards after an interval: every particle finite and inside the box, the gas finite
    /// and its mass residual below the limit.
    fn check(&self, case: &Case) -> Result<(), SimError> {
        let d = self.dem();
        d.check_finite().map_err(blow_up_dem)?;
        d.check_inside().map_err(blow_up_dem)?;
        if let Engine::Coupled(c) = self {
            let t = d.time();
            if let Some(cell) = c.fields.p.iter().position(|p| !p.is_finite()) {
                let g = &c.grid;
                let ijk = [
                    cell % g.n[0],
                    (cell / g.n[0]) % g.n[1],
                    cell / (g.n[0] * g.n[1]),
                ];
                return Err(blow_up(format!(
                    "non-finite gas pressure {} in cell {ijk:?} at t = {t:.6e} s (DEM step {}, gas step {})",
                    c.fields.p[cell], d.step, c.solver.step
                )));
            }
            let m = c.last.gas.mass_error;
            if m > case.guard.max_gas_mass_error || m.is_nan() && c.last.gas.inflow > 0.0 {
                return Err(blow_up(format!(
                    "gas mass residual {m:.3e} exceeds guard.max_gas_mass_error = {:.1e} at t = {t:.6e} s (DEM step {}, gas step {}; {} pressure iterations): the gas solve diverges",
                    case.guard.max_gas_mass_error, d.step, c.solver.step, c.last.gas.cg_iterations
                )));
            }
        }
        Ok(())
    }
}

fn blow_up(what: String) -> SimError {
    SimError::BlowUp {
        what,
        checkpoint: None,
    }
}

fn blow_up_dem(e: DemError) -> SimError {
    match e {
        DemError::BlowUp { step, time, what } => {
            blow_up(format!("{what} at t = {time:.6e} s (DEM step {step})"))
        }
        e => SimError::Dem(e),
    }
}

fn blow_up_cfd(e: CfdError) -> SimError {
    match e {
        CfdError::Dem(d) => blow_up_dem(d),
        CfdError::Unstable { step, what } => blow_up(format!("gas: {what} (gas step {step})")),
        e @ CfdError::NotConverged { .. } => blow_up(format!("gas: {e} (the gas solve diverges)")),
        e => SimError::Cfd(e),
    }
}

/// The coupling settings of a case (`gas.*`).
pub fn coupling_config(case: &Case) -> CouplingConfig {
    CouplingConfig {
        gas: Gas {
            density: case.gas.density,
            viscosity: case.gas.viscosity,
        },
        inlet_velocity: case.gas.inlet_velocity,
        cell_size: case.gas.cell_size,
        dem_steps_per_gas_step: case.gas.dem_steps_per_gas_step,
        drag: case.drag_model(),
        void_fraction: case.void_fraction_scheme(),
        inlet_frame: if case.inlet_in_lab_frame() {
            InletFrame::Lab
        } else {
            InletFrame::Box
        },
        ..Default::default()
    }
}

/// The DEM settings of a cluster run of a case (dt, gravity, contact law, guards).
pub fn run_dem_config(case: &Case, threads: Option<usize>) -> granbub_dem::system::DemConfig {
    let mut c = prepare::dem_config(case, case.dt(), threads);
    c.max_overlap_ratio = case.guard.max_overlap;
    c
}

/// Vibrates the box of `dem` as the case says, in the box frame (g_eff(t)).
pub fn set_vibration(case: &Case, dem: &mut DemSystem) {
    if case.vibration.amplitude > 0.0 && case.vibration.frequency > 0.0 {
        dem.container.vibration = Some(Vibration {
            amplitude: case.vibration.amplitude,
            frequency: case.vibration.frequency,
        });
        dem.container.frame = VibrationFrame::Box;
    }
}

/// What the gas grid shows around the cluster at one frame.
struct GasAroundCluster {
    /// Mean U* over the cluster cells (volume mean).
    u_c_star_volume: f64,
    /// Mean U* over the cluster's cells of the centre line (Fig. 2d, 3a).
    u_c_star_line: f64,
    /// Mean ε of the cluster cells (ε_c) and of the bulk cells beside the cluster (ε_b).
    eps_cluster: f64,
    eps_bulk: f64,
    /// U* along x on the gas-cell row through the cluster centroid, averaged over depth.
    profile: Vec<f64>,
    /// Cluster share of the solid per column on that row.
    share: Vec<f64>,
}

fn mean(v: impl Iterator<Item = f64>) -> f64 {
    let (s, n) = v.fold((0.0, 0usize), |(s, n), x| (s + x, n + 1));
    if n > 0 {
        s / n as f64
    } else {
        f64::NAN
    }
}

/// The gas around the cluster. Cluster cells: solid (by particle centre) ≥ 20 % of the cell and
/// ≥ 50 % of it cluster. Bulk cells beside it: no cluster solid, solid ≥ 20 % of the cell, in the
/// rows that hold cluster cells, within one W_c of the cluster's x-extent. The centre line is the
/// gas-cell row through the cluster centroid; its cluster cells are the columns whose solid is
/// ≥ 50 % cluster (over the depth).
fn gas_around_cluster(c: &CfdDem, m: &FrameMetrics, w_c: f64) -> GasAroundCluster {
    let g = &c.grid;
    let p = &c.dem.particles;
    let n = g.n_cells();
    let mut solid = vec![0.0; n];
    let mut clus = vec![0.0; n];
    for i in 0..p.len() {
        let ijk = g.locate(p.position[i]);
        let cell = g.cell(ijk[0], ijk[1], ijk[2]);
        let v = 4.0 / 3.0 * std::f64::consts::PI * p.radius[i].powi(3);
        solid[cell] += v;
        if p.phase[i] == CLUSTER {
            clus[cell] += v;
        }
    }
    let u_in = c.config.inlet_velocity.max(1e-12);
    let ustar = c.fields.u_star(g, u_in);
    let vol = g.cell_volume();
    let in_cluster = |cell: usize| solid[cell] > 0.2 * vol && clus[cell] >= 0.5 * solid[cell];
    let cluster_cells: Vec<usize> = (0..n).filter(|&cell| in_cluster(cell)).collect();
    let rows: std::collections::BTreeSet<usize> = cluster_cells
        .iter()
        .map(|&cell| (cell / g.n[0]) % g.n[1])
        .collect();
    let half = 0.5 * m.extent_x + w_c;
    let bulk_cells = (0..n).filter(|&cell| {
        let (i, j) = (cell % g.n[0], (cell / g.n[0]) % g.n[1]);
        let x = g.origin[0] + (i as f64 + 0.5) * g.h;
        rows.contains(&j)
            && clus[cell] == 0.0
            && solid[cell] > 0.2 * vol
            && (x - m.centroid_x).abs() <= half
    });
    let eps_bulk = mean(bulk_cells.map(|cell| c.fields.eps[cell]));
    let j = (((m.centroid_y - g.origin[1]) / g.h).floor().max(0.0) as usize).min(g.n[1] - 1);
    let mut profile = vec![0.0; g.n[0]];
    let mut share = vec![0.0; g.n[0]];
    for i in 0..g.n[0] {
        let (mut s, mut sc, mut ss) = (0.0, 0.0, 0.0);
        for k in 0..g.n[2] {
            let cell = g.cell(i, j, k);
            s += ustar[cell];
            sc += clus[cell];
            ss += solid[cell];
        }
        profile[i] = s / g.n[2] as f64;
        share[i] = if ss > 0.0 { sc / ss } else { 0.0 };
    }
    GasAroundCluster {
        u_c_star_volume: mean(cluster_cells.iter().map(|&cell| ustar[cell])),
        u_c_star_line: mean((0..g.n[0]).filter(|&i| share[i] >= 0.5).map(|i| profile[i])),
        eps_cluster: mean(cluster_cells.iter().map(|&cell| c.fields.eps[cell])),
        eps_bulk,
        profile,
        share,
    }
}

/// Centroid rise speed at frame `m` over the last vibration period (1/f; 0.1 s without
/// vibration), or since the first frame if the run is younger.
fn rise_speed(frames: &[FrameMetrics], m: &FrameMetrics, case: &Case) -> f64 {
    let f = case.vibration.frequency;
    let window = if case.vibration.amplitude > 0.0 && f > 0.0 {
        1.0 / f
    } else {
        0.1
    };
    let earlier = frames
        .iter()
        .rev()
        .find(|p| p.time <= m.time - window + 1e-9)
        .or(frames.first());
    match earlier {
        Some(p) if m.time > p.time => (m.centroid_y - p.centroid_y) / (m.time - p.time),
        _ => f64::NAN,
    }
}

/// Superficial gas velocity ε u / U at the cell centres, averaged over depth: (x, y) per (i, j),
/// row-major with i fastest.
fn gas_map(c: &CfdDem) -> Vec<[f64; 2]> {
    let g = &c.grid;
    let u_in = c.config.inlet_velocity.max(1e-12);
    let mut out = vec![[0.0; 2]; g.n[0] * g.n[1]];
    for j in 0..g.n[1] {
        for i in 0..g.n[0] {
            let mut a = [0.0; 2];
            for k in 0..g.n[2] {
                let s = c.fields.superficial_centre(g, g.cell(i, j, k));
                a[0] += s[0];
                a[1] += s[1];
            }
            let nz = g.n[2] as f64 * u_in;
            out[i + g.n[0] * j] = [a[0] / nz, a[1] / nz];
        }
    }
    out
}

fn snapshot(d: &DemSystem, width: f64, time: f64) -> Snapshot {
    let p = &d.particles;
    let half = 0.5 * output::STRIP_FRACTION * width;
    let mid = 0.5 * width;
    let particles = (0..p.len())
        .filter(|&i| (p.position[i][0] - mid).abs() <= half + p.radius[i])
        .map(|i| {
            (
                p.position[i][0] as f32,
                p.position[i][1] as f32,
                p.radius[i] as f32,
                p.phase[i],
            )
        })
        .collect();
    Snapshot { time, particles }
}

/// Runs a case into `opts.out`; returns the summary (also written to summary.json).
pub fn run_case(case: &Case, opts: &mut RunOptions) -> Result<Summary, SimError> {
    let out = opts.out.clone();
    if out.exists() && !out.is_dir() {
        return Err(SimError::Input(format!(
            "--out {}: is a file, not a folder",
            out.display()
        )));
    }
    std::fs::create_dir_all(&out).map_err(|e| out_err(&out, e))?;
    let _lock = lock_run_dir(&out, opts.log)?;
    check_out_dir(&out, opts.force)?;
    report_stale_temps(&out, opts.log);
    // frames of an earlier, longer run must not stay beside the new series
    for d in [output::VTK_DIR, output::STRIP_DIR] {
        let _ = std::fs::remove_dir_all(out.join(d));
    }
    std::fs::create_dir_all(out.join(output::VTK_DIR)).map_err(|e| out_err(&out, e))?;
    std::fs::create_dir_all(out.join(output::STRIP_DIR)).map_err(|e| out_err(&out, e))?;
    for stale in [
        output::SUMMARY_JSON,
        output::CLUSTER_CSV,
        output::PROFILE_CSV,
        output::GAS_MAP_CSV,
    ] {
        let _ = std::fs::remove_file(out.join(stale));
    }
    let _ = std::fs::remove_dir_all(out.join(restart::CHECKPOINT_DIR));
    output::write_text(&out.join(output::CASE_FILE), &case.to_toml())
        .map_err(|e| out_err(&out, e))?;
    let wall0 = Instant::now();
    let Some((prepared, prep)) =
        prepare::prepare_or_stop(case, &opts.cache_dir, opts.threads, opts.log, opts.stop)?
    else {
        // stopped before anything can be resumed: leave the folder as a fresh run finds it
        let _ = std::fs::remove_file(out.join(output::CASE_FILE));
        for d in [output::VTK_DIR, output::STRIP_DIR] {
            let _ = std::fs::remove_dir(out.join(d));
        }
        let signal = opts.stop.map_or(0, |s| s.load(Ordering::SeqCst)) as i32;
        return Err(SimError::InterruptedPreparing { signal, dir: out });
    };
    // A fresh system (t = 0) with the vibration in the box frame.
    let mut dem = DemSystem::new(
        prepared.particles,
        prepared.materials,
        prepared.container,
        run_dem_config(case, opts.threads),
    )?;
    set_vibration(case, &mut dem);
    let engine = if case.gas.enabled {
        Engine::Coupled(Box::new(CfdDem::new(dem, coupling_config(case))?))
    } else {
        Engine::DemOnly(Box::new(dem), case.gas.dem_steps_per_gas_step)
    };
    let pvd = PvdCollection::create(out.join(output::VTK_DIR).join(output::PVD_FILE))
        .map_err(|e| out_err(&out, e))?;
    drive(case, engine, LoopState::new(), prep, pvd, opts, wall0, None)
}

/// Continues the run in `opts.out` from its newest valid checkpoint (falling back to the older
/// one if the newest is damaged, and saying so). `end_time` extends (or shortens) the run: it
/// must lie after the checkpoint. The continued run is bitwise the run that was not stopped.
pub fn resume_case(end_time: Option<f64>, opts: &mut RunOptions) -> Result<Summary, SimError> {
    let dir = opts.out.clone();
    let case_path = dir.join(output::CASE_FILE);
    let _lock = if case_path.is_file() {
        Some(lock_run_dir(&dir, opts.log)?)
    } else {
        None
    };
    let text = std::fs::read_to_string(&case_path).map_err(|e| {
        SimError::Input(format!(
            "{}: {e} (is {} a run folder?)",
            case_path.display(),
            dir.display()
        ))
    })?;
    let mut case = Case::from_toml_str(&text, &[])
        .map_err(|e| SimError::Input(format!("{}: {e}", case_path.display())))?;
    report_stale_temps(&dir, opts.log);
    // A checkpoint of another case (copied in from another run, or case.toml edited after it)
    // is foreign: skipped like a damaged one, the older checkpoints are tried.
    let mut foreign = 0;
    let r = restart::load_where(&dir, &mut |r| {
        let mut same = Case::from_toml_str(&r.case_text, &[])
            .map_err(|e| format!("its case does not validate: {e}"))?;
        // the end time may differ (a run extended with --end-time, or case.toml edited for it)
        same.time.end_time = case.time.end_time;
        if same == case {
            Ok(())
        } else {
            foreign += 1;
            Err(format!(
                "a foreign checkpoint: its case differs from {}",
                case_path.display()
            ))
        }
    });
    let r = match r {
        Ok(r) => r,
        Err(CheckpointError::NoneValid { skipped, .. }) if foreign > 0 && foreign == skipped.len() => {
            return Err(SimError::Input(format!(
                "{}: was changed after its checkpoints were written, or they are of another run (a resume continues the same case, only time.end_time may change; use `--end-time` to extend it, or start again with `granbub run --force`)",
                case_path.display()
            )))
        }
        Err(e @ CheckpointError::NoneValid { .. }) => {
            return Err(SimError::Input(format!(
                "{e}; nothing to resume (start again with `granbub run --force`)"
            )))
        }
        Err(e) => return Err(ckpt_err(e)),
    };
    for s in &r.skipped {
        let kind = if s.contains("a foreign checkpoint") {
            "foreign"
        } else {
            "damaged"
        };
        (opts.log)(&format!("warning: skipped a {kind} checkpoint: {s}"));
    }
    if r.state.stopped_early != 0 {
        return Err(SimError::Input(format!(
            "{}: the run already stopped at t = {:.4} s because {}; nothing to resume",
            dir.display(),
            r.state.frames.last().map_or(0.0, |f| f.time),
            match r.state.stopped_early {
                1 => "the cluster reached the bed surface",
                2 => "the cluster reached the bottom",
                _ => "its regime was decided (stop.when_decided)",
            }
        )));
    }
    let mut dem = DemSystem::restore(
        prepare::materials(&case)?,
        prepare::container(&case),
        run_dem_config(&case, opts.threads),
        &r.dem,
    )
    .map_err(ckpt_err)?;
    set_vibration(&case, &mut dem);
    let t = dem.time();
    let engine = match (&r.gas, case.gas.enabled) {
        (Some(gas), true) => {
            let mut c = CfdDem::new(dem, coupling_config(&case))?;
            c.load_state(gas, &r.dem).map_err(ckpt_err)?;
            Engine::Coupled(Box::new(c))
        }
        (None, false) => Engine::DemOnly(Box::new(dem), case.gas.dem_steps_per_gas_step),
        _ => {
            return Err(SimError::Input(format!(
                "{}: gas section does not match gas.enabled = {}",
                r.path.display(),
                case.gas.enabled
            )))
        }
    };
    let finished = t + 1e-9 >= case.time.end_time;
    if let Some(te) = end_time {
        if !(te.is_finite() && te > t + 1e-9) {
            return Err(SimError::Input(format!(
                "--end-time {te}: must be after the checkpoint's t = {t:.6} s"
            )));
        }
        case.time.end_time = te;
        case.validate()
            .map_err(|e| SimError::Input(format!("--end-time: {e}")))?;
        output::write_text(&case_path, &case.to_toml()).map_err(|e| out_err(&dir, e))?;
    } else if finished {
        return Err(SimError::Input(format!(
            "{}: the run already reached time.end_time = {} s; pass --end-time to extend it",
            dir.display(),
            case.time.end_time
        )));
    }
    let mut pvd = PvdCollection::open_or_create(dir.join(output::VTK_DIR).join(output::PVD_FILE))
        .map_err(|e| out_err(&dir, e))?;
    pvd.truncate_after(t + 1e-12)
        .map_err(|e| out_err(&dir, e))?;
    std::fs::create_dir_all(dir.join(output::STRIP_DIR)).map_err(|e| out_err(&dir, e))?;
    (opts.log)(&format!(
        "resuming {} from {} (t = {t:.6} s, step {})",
        case.name,
        r.path.display(),
        engine.dem().step
    ));
    let mut state = r.state;
    state.resumes += 1;
    let wall0 = Instant::now();
    drive(
        &case,
        engine,
        state,
        r.prepare,
        pvd,
        opts,
        wall0,
        Some(r.path),
    )
}

/// The time loop from the engine's current time to the end; writes the outputs and summary.
#[allow(clippy::too_many_arguments)]
fn drive(
    case: &Case,
    mut engine: Engine,
    mut st: LoopState,
    prep: PrepareReport,
    mut pvd: PvdCollection,
    opts: &mut RunOptions,
    wall0: Instant,
    resumed_from: Option<PathBuf>,
) -> Result<Summary, SimError> {
    let out = opts.out.clone();
    let n = engine.dem().particles.len();
    let n_c = prep.cluster_particles;
    (opts.log)(&format!(
        "running {}: {n} particles ({n_c} cluster), dt = {:.3e} s, gas {}, to t = {} s",
        case.name,
        engine.dem().dt,
        if case.gas.enabled {
            "on"
        } else {
            "off (DEM only, drag zero)"
        },
        case.time.end_time
    ));
    let (t_window0, t_window1) = output::gas_shift_window(case);
    let mut stop = StopReason::EndTime;
    let mut verdicts = crate::classifier::decisions(&st.frames, case.cluster.width);
    let run0 = Instant::now();
    let steps_before = st.steps_done;
    let mut last_checkpoint = resumed_from;
    let eps = 1e-9;
    let ck = case.output.checkpoint_interval;
    let mut result: Result<(), SimError> = Ok(());
    loop {
        let t = engine.dem().time();
        if t + eps >= st.next_metrics {
            let d = engine.dem();
            let p = &d.particles;
            let mut m = cluster_metrics(t, &p.position, &p.radius, &p.phase, Some(&p.velocity));
            m.bed_surface = packed_height(p, &d.container).0;
            m.rise_speed = rise_speed(&st.frames, &m, case);
            if let Engine::Coupled(c) = &engine {
                let gas = gas_around_cluster(c, &m, case.cluster.width);
                m.u_c_star = gas.u_c_star_volume;
                m.u_c_star_line = gas.u_c_star_line;
                m.eps_cluster = gas.eps_cluster;
                m.eps_bulk = gas.eps_bulk;
                let (prof, share) = (gas.profile, gas.share);
                if output::in_window(t, (t_window0, t_window1)) {
                    if st.profile_sum.is_empty() {
                        st.profile_sum = vec![0.0; prof.len()];
                        st.share_sum = vec![0.0; prof.len()];
                    }
                    for i in 0..prof.len() {
                        st.profile_sum[i] += prof[i];
                        st.share_sum[i] += share[i];
                    }
                    st.profile_frames += 1;
                    let gm = gas_map(c);
                    if st.map_sum.is_empty() {
                        st.map_sum = vec![[0.0; 2]; gm.len()];
                    }
                    for (a, b) in st.map_sum.iter_mut().zip(&gm) {
                        a[0] += b[0];
                        a[1] += b[1];
                    }
                }
            }
            st.frames.push(m);
            st.next_metrics += case.output.metrics_interval;
            let wall = run0.elapsed().as_secs_f64().max(1e-9);
            let rate = ((st.steps_done - steps_before) as f64 * n as f64) / wall;
            let remaining = (case.time.end_time - t).max(0.0) / d.dt * n as f64;
            (opts.progress)(&output_progress(t, case, rate, remaining, &m));
            if t >= case.stop.min_time {
                if case.stop.at_surface
                    && m.centroid_y
                        >= m.bed_surface - case.stop.surface_distance * case.cluster.width
                {
                    stop = StopReason::ReachedSurface;
                }
                if case.stop.at_bottom
                    && m.y_bottom <= case.stop.bottom_distance * case.cluster_diameter()
                {
                    stop = StopReason::ReachedBottom;
                }
            }
            verdicts.push(crate::classifier::decision(&st.frames, case.cluster.width));
            if stop == StopReason::EndTime
                && case.stop.when_decided
                && crate::classifier::decided(
                    &verdicts,
                    case.stop.decided_after,
                    case.stop.decided_hold,
                )
                .is_some()
            {
                stop = StopReason::Decided;
            }
        }
        let done = stop != StopReason::EndTime || t + eps >= case.time.end_time;
        if case.output.vtk_interval > 0.0 && (t + eps >= st.next_vtk || done) {
            write_vtk(&engine, &out, &mut pvd, st.vtk_index as usize)?;
            st.vtk_index += 1;
            st.next_vtk += case.output.vtk_interval;
        }
        if t + eps >= st.next_strip || done {
            let s = snapshot(engine.dem(), case.geometry.width, t);
            let path = out
                .join(output::STRIP_DIR)
                .join(format!("strip_{:03}.bin", st.strip_index));
            output::write_snapshot(&path, &s).map_err(|e| io_err(&path, e))?;
            st.strip_index += 1;
            st.next_strip += case.output.strip_interval;
        }
        st.stopped_early = match stop {
            StopReason::EndTime => 0,
            StopReason::ReachedSurface => 1,
            StopReason::ReachedBottom => 2,
            StopReason::Decided => 3,
        };
        let signal = opts.stop.map_or(0, |s| s.load(Ordering::SeqCst)) as i32;
        let due = ck > 0.0 && (t + eps >= st.next_checkpoint || done);
        if due || signal != 0 {
            if due {
                while st.next_checkpoint <= t + eps {
                    st.next_checkpoint += ck;
                }
            }
            // the checkpoint counts the wall time of this segment into the earlier ones
            let mut saved = st.clone();
            saved.wall_before += wall0.elapsed().as_secs_f64();
            saved.run_wall_before += run0.elapsed().as_secs_f64();
            let path = restart::save(&out, case, &engine, &saved, &prep).map_err(ckpt_err)?;
            last_checkpoint = Some(path);
            if signal != 0 && !done {
                let d = engine.dem();
                result = Err(SimError::Interrupted {
                    signal,
                    time: t,
                    step: d.step,
                    checkpoint: last_checkpoint.clone().unwrap(),
                    dir: out.clone(),
                });
                break;
            }
        }
        if done {
            break;
        }
        let step = engine.advance().and_then(|s| {
            if let Some(f) = opts.after_interval.as_mut() {
                f(engine.dem_mut());
            }
            engine.check(case)?;
            Ok(s)
        });
        match step {
            Ok(s) => st.steps_done += s,
            Err(SimError::BlowUp { what, .. }) => {
                result = Err(SimError::BlowUp {
                    what,
                    checkpoint: last_checkpoint.clone(),
                });
                break;
            }
            Err(e) => {
                result = Err(e);
                break;
            }
        }
    }
    let sim_time = engine.dem().time();
    let wall_run = st.run_wall_before + run0.elapsed().as_secs_f64();
    let steps_done = st.steps_done;
    output::write_text(&out.join(output::CLUSTER_CSV), &to_csv(&st.frames))
        .map_err(|e| io_err(&out, e))?;
    result?;
    (opts.log)(&format!(
        "run ended at t = {sim_time:.4} s ({stop:?}): {steps_done} steps in {wall_run:.1} s, {:.3e} particle-steps/s",
        steps_done as f64 * n as f64 / wall_run.max(1e-9)
    ));
    if st.profile_frames > 0 {
        let h = case.gas.cell_size;
        let pf = st.profile_frames as f64;
        let mut s = String::from("x,u_star,cluster_share\n");
        for i in 0..st.profile_sum.len() {
            s.push_str(&format!(
                "{:.6e},{:.6e},{:.6e}\n",
                (i as f64 + 0.5) * h,
                st.profile_sum[i] / pf,
                st.share_sum[i] / pf
            ));
        }
        output::write_text(&out.join(output::PROFILE_CSV), &s).map_err(|e| io_err(&out, e))?;
        let nx = st.profile_sum.len();
        let mut s = String::from("x,y,ux_star,uy_star\n");
        for (c, v) in st.map_sum.iter().enumerate() {
            let (i, j) = (c % nx, c / nx);
            s.push_str(&format!(
                "{:.6e},{:.6e},{:.6e},{:.6e}\n",
                (i as f64 + 0.5) * h,
                (j as f64 + 0.5) * h,
                v[0] / pf,
                v[1] / pf
            ));
        }
        output::write_text(&out.join(output::GAS_MAP_CSV), &s).map_err(|e| io_err(&out, e))?;
    }
    let verdict = classify(&st.frames, case.cluster.width, stop);
    let d = case.derived();
    let summary = Summary {
        case: case.name.clone(),
        gas: case.gas.enabled,
        regime: verdict.name().to_string(),
        confidence: verdict.confidence.to_string(),
        reason: verdict.reason.clone(),
        d_star: d.d_star,
        drho_star: d.drho_star,
        w_star: d.w_star,
        u_c_star_sim: output::u_c_star_volume(&st.frames, case),
        measured: output::measure(&st.frames, case),
        u_over_umf_ergun: d.u_over_umf,
        u_over_umf_drag: d.u_over_umf_drag,
        drag: case.gas.drag.clone(),
        u_c_star_model: d.u_c_star_model,
        analytic_regime: d.analytic_regime,
        particles: n,
        particles_bulk: n - n_c,
        particles_cluster: n_c,
        dt: engine.dem().dt,
        simulated_time: sim_time,
        steps: engine.dem().step,
        wall_seconds: st.wall_before + wall0.elapsed().as_secs_f64(),
        particle_steps_per_second: steps_done as f64 * n as f64 / wall_run.max(1e-9),
        stop_reason: stop,
        frames: st.frames.len(),
        state_hash: format!("{:016x}", engine.state_hash()),
        resumes: st.resumes,
        prepare: prep,
    };
    crate::rate::record(
        &opts.cache_dir,
        &case.name,
        n,
        case.gas.enabled,
        summary.particle_steps_per_second,
    );
    let json = serde_json::to_string_pretty(&summary).expect("summary serialises");
    output::write_text(&out.join(output::SUMMARY_JSON), &json).map_err(|e| io_err(&out, e))?;
    Ok(summary)
}

fn output_progress(t: f64, case: &Case, rate: f64, remaining: f64, m: &FrameMetrics) -> Progress {
    Progress {
        time: t,
        end_time: case.time.end_time,
        particle_steps_per_second: rate,
        eta_seconds: if rate > 0.0 {
            remaining / rate
        } else {
            f64::NAN
        },
        centroid_y: m.centroid_y,
        coherence: m.coherence,
    }
}

fn write_vtk(
    engine: &Engine,
    out: &Path,
    pvd: &mut PvdCollection,
    index: usize,
) -> Result<(), SimError> {
    let dir = out.join(output::VTK_DIR);
    match engine {
        Engine::Coupled(c) => {
            granbub_cfd::output::write_frame(&dir, pvd, c, index).map_err(|e| io_err(&dir, e))
        }
        Engine::DemOnly(d, _) => {
            let pf = d.particle_fields();
            let name = format!("particles_{index:06}.vtu");
            write_vtu(dir.join(&name), &pf, d.time()).map_err(|e| io_err(&dir, e))?;
            pvd.add(d.time(), &name, 0).map_err(|e| io_err(&dir, e))
        }
    }
}
