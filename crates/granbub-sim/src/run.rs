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

use crate::case::Case;
use crate::classifier::{classify, StopReason};
use crate::engine::Engine;
use crate::error::{ckpt_err, io_err, out_err};
pub use crate::error::{Progress, SimError, SIGINT, SIGTERM};
use crate::observe::{
    Checkpoints, ClusterMetrics, Cx, Frame, GasProfiles, Observer, StopRules, TimeStrips,
    VtkOutput, EPS,
};
use crate::output::{self, Summary};
use crate::prepare::{self, PrepareReport};
use crate::restart::{self, LoopState};
use granbub_cfd::coupling::{CfdDem, CouplingConfig, InletFrame};
use granbub_cfd::output::{frame_file, frame_of_file, GAS_PART, PARTICLES_PART};
use granbub_cfd::Gas;
use granbub_dem::checkpoint::CheckpointError;
use granbub_dem::container::{Vibration, VibrationFrame};
use granbub_dem::io::vtk::PvdCollection;
use granbub_dem::system::DemSystem;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

/// Options of a run.
pub struct RunOptions<'a> {
    /// The run folder.
    pub out: PathBuf,
    /// Folder of the settled-bed cache.
    pub cache_dir: PathBuf,
    /// DEM worker threads (None: rayon's global pool).
    pub threads: Option<usize>,
    /// Overwrite a folder that holds another run.
    pub force: bool,
    /// Receives the log lines.
    pub log: &'a mut dyn FnMut(&str),
    /// Receives the progress after each metrics frame.
    pub progress: &'a mut dyn FnMut(&Progress),
    /// A signal number set asynchronously (SIGINT, SIGTERM): the run writes a checkpoint at the
    /// end of the current coupling interval and stops with [`SimError::Interrupted`].
    pub stop: Option<&'a AtomicUsize>,
    /// Called after every coupling interval with the DEM system (fault injection in tests,
    /// custom diagnostics); the guards run after it.
    pub after_interval: Option<&'a mut dyn FnMut(&mut DemSystem)>,
}

/// The names granbub writes at the top of a run folder (besides the temporary files of its
/// atomic writes, `.NAME.tmp-PID`).
const RUN_FOLDER_NAMES: [&str; 16] = [
    output::CASE_FILE,
    output::SUMMARY_JSON,
    output::CLUSTER_CSV,
    output::PARTS_CSV,
    output::PROFILE_CSV,
    output::GAS_MAP_CSV,
    output::VTK_DIR,
    output::STRIP_DIR,
    restart::CHECKPOINT_DIR,
    crate::lock::LOCK_FILE,
    "time_strip.png",
    "centroid_height.png",
    "u_star_profile.png",
    "gas_map.png",
    "gas_parts.png",
    "regime_map.png",
];

fn is_temp(name: &str) -> bool {
    name.starts_with('.') && name.contains(".tmp-")
}

/// What granbub writes in a run folder's `vtk/` and `strip/`.
fn is_frame_file(sub: &str, name: &str) -> bool {
    is_temp(name)
        || if sub == output::VTK_DIR {
            name == output::PVD_FILE || frame_of_file(name).is_some()
        } else {
            output::strip_of_file(name).is_some()
        }
}

/// The entries of a run folder that granbub did not write (relative paths, sorted): anything
/// at the top but [`RUN_FOLDER_NAMES`] and temporary files, anything in `vtk/` or `strip/` but
/// their frames, and a known name of the wrong kind (a folder named `summary.json`, a symbolic
/// link).
pub fn foreign_entries(out: &Path) -> Vec<String> {
    let mut v = Vec::new();
    let Ok(rd) = std::fs::read_dir(out) else {
        return v;
    };
    for e in rd.flatten() {
        let name = e.file_name().to_string_lossy().to_string();
        let Ok(ft) = std::fs::symlink_metadata(e.path()).map(|m| m.file_type()) else {
            continue;
        };
        let dir_name =
            [output::VTK_DIR, output::STRIP_DIR, restart::CHECKPOINT_DIR].contains(&name.as_str());
        if ft.is_symlink() || !(RUN_FOLDER_NAMES.contains(&name.as_str()) || is_temp(&name)) {
            v.push(name);
            continue;
        }
        if dir_name != ft.is_dir() {
            v.push(name);
            continue;
        }
        if name == output::VTK_DIR || name == output::STRIP_DIR {
            if let Ok(sub) = std::fs::read_dir(e.path()) {
                for f in sub.flatten() {
                    let fname = f.file_name().to_string_lossy().to_string();
                    let file = f.file_type().is_ok_and(|t| t.is_file());
                    if !(file && is_frame_file(&name, &fname)) {
                        v.push(format!("{name}/{fname}"));
                    }
                }
            }
        }
    }
    v.sort();
    v
}

/// Refuses an out folder that holds another run (a case.toml, summary.json, cluster.csv or
/// checkpoints) or anything granbub did not write ([`foreign_entries`]) unless `force`. A
/// folder that holds only the case.toml of this very case (a run killed while it prepared the
/// bed, before its first checkpoint) is taken without `force`: the run starts again.
pub fn check_out_dir(out: &Path, force: bool, case_text: &str) -> Result<(), SimError> {
    if out.exists() && !out.is_dir() {
        return Err(SimError::Input(format!(
            "--out {}: is a file, not a folder",
            out.display()
        )));
    }
    if force {
        return Ok(());
    }
    let foreign = foreign_entries(out);
    if !foreign.is_empty() {
        let shown: Vec<&str> = foreign.iter().take(3).map(String::as_str).collect();
        let more = if foreign.len() > 3 {
            format!(" and {} more", foreign.len() - 3)
        } else {
            String::new()
        };
        return Err(SimError::Input(format!(
            "--out {}: holds files granbub did not write ({}{more}); choose an empty or new folder, or pass --force to replace the run's files there",
            out.display(),
            shown.join(", ")
        )));
    }
    let finished_or_resumable = [output::SUMMARY_JSON, output::CLUSTER_CSV]
        .iter()
        .any(|f| out.join(f).exists())
        || out.join(restart::CHECKPOINT_DIR).exists();
    let other_case = out.join(output::CASE_FILE).exists()
        && std::fs::read_to_string(out.join(output::CASE_FILE))
            .ok()
            .as_deref()
            != Some(case_text);
    if finished_or_resumable || other_case {
        return Err(SimError::Input(format!(
            "--out {}: holds another run (case.toml/summary.json/checkpoints); choose another folder, `granbub resume {}`, or pass --force to overwrite it",
            out.display(),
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
    c.skin = case.neighbour.skin;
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

/// Runs a case into `opts.out`; returns the summary (also written to summary.json).
pub fn run_case(case: &Case, opts: &mut RunOptions) -> Result<Summary, SimError> {
    let out = opts.out.clone();
    if out.exists() && !out.is_dir() {
        return Err(SimError::Input(format!(
            "--out {}: is a file, not a folder",
            out.display()
        )));
    }
    // refused before anything is created in it (the lock file included)
    let case_text = case.to_toml();
    check_out_dir(&out, opts.force, &case_text)?;
    std::fs::create_dir_all(&out).map_err(|e| out_err(&out, e))?;
    let _lock = lock_run_dir(&out, opts.log)?;
    check_out_dir(&out, opts.force, &case_text)?;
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
        output::PARTS_CSV,
        output::PROFILE_CSV,
        output::GAS_MAP_CSV,
    ] {
        let _ = std::fs::remove_file(out.join(stale));
    }
    let _ = std::fs::remove_dir_all(out.join(restart::CHECKPOINT_DIR));
    let case_path = out.join(output::CASE_FILE);
    output::write_text(&case_path, &case_text).map_err(|e| out_err(&case_path, e))?;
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

/// The case of the run folder `dir` (its case.toml), or a one-line error naming the file.
pub fn read_run_case(dir: &Path) -> Result<Case, SimError> {
    let case_path = dir.join(output::CASE_FILE);
    let text = std::fs::read_to_string(&case_path).map_err(|e| {
        SimError::Input(format!(
            "{}: {e} (is {} a run folder?)",
            case_path.display(),
            dir.display()
        ))
    })?;
    Case::from_toml_str(&text, &[])
        .map_err(|e| SimError::Input(format!("{}: {e}", case_path.display())))
}

/// The engine of the checkpoint `r` of a run of `case`, on `threads` threads.
pub fn engine_from_checkpoint(
    case: &Case,
    r: &restart::Restored,
    threads: Option<usize>,
) -> Result<Engine, SimError> {
    let mut dem = DemSystem::restore(
        prepare::materials(case)?,
        prepare::container(case),
        run_dem_config(case, threads),
        &r.dem,
    )
    .map_err(ckpt_err)?;
    set_vibration(case, &mut dem);
    match (&r.gas, case.gas.enabled) {
        (Some(gas), true) => {
            let mut c = CfdDem::new(dem, coupling_config(case))?;
            c.load_state(gas, &r.dem).map_err(ckpt_err)?;
            Ok(Engine::Coupled(Box::new(c)))
        }
        (None, false) => Ok(Engine::DemOnly(
            Box::new(dem),
            case.gas.dem_steps_per_gas_step,
        )),
        _ => Err(SimError::Input(format!(
            "{}: gas section does not match gas.enabled = {}",
            r.path.display(),
            case.gas.enabled
        ))),
    }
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
    let mut case = read_run_case(&dir)?;
    report_stale_temps(&dir, opts.log);
    // A checkpoint of another case (copied in from another run, or case.toml edited after it)
    // is foreign: skipped like a damaged one, the older checkpoints are tried.
    let (r, foreign) = restart::load_of_case(&dir, &case);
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
    for w in restart::skipped_warnings(&r.skipped) {
        (opts.log)(&w);
    }
    let engine = engine_from_checkpoint(&case, &r, opts.threads)?;
    let t = engine.dem().time();
    let finished = t + 1e-9 >= case.time.end_time;
    // A run whose final checkpoint was written but not its outputs (killed, or a write failed,
    // after it): finish them from that checkpoint. A complete run is not run again.
    let stopped_early = r.state.stopped_early != 0;
    let same_end = end_time.is_none_or(|te| (te - case.time.end_time).abs() <= 1e-9);
    let finishing = (finished || stopped_early) && same_end;
    if finishing && outputs_complete(&dir, engine.dem().step) {
        return Err(SimError::Input(if stopped_early {
            format!(
                "{}: the run already stopped at t = {:.4} s because {}; nothing to resume",
                dir.display(),
                r.state.frames.last().map_or(0.0, |f| f.time),
                match r.state.stopped_early {
                    1 => "the cluster reached the bed surface",
                    2 => "the cluster reached the bottom",
                    _ => "its regime was decided (stop.when_decided)",
                }
            )
        } else {
            format!(
                "{}: the run already reached time.end_time = {} s; pass --end-time to extend it",
                dir.display(),
                case.time.end_time
            )
        }));
    }
    if stopped_early && !finishing {
        return Err(SimError::Input(format!(
            "{}: the run stopped early at t = {:.4} s (stop rules); it cannot be extended with --end-time (run it again with stop.when_decided = false, stop.at_surface = false or stop.at_bottom = false)",
            dir.display(),
            r.state.frames.last().map_or(0.0, |f| f.time),
        )));
    }
    if finishing {
        (opts.log)(&format!(
            "{}: the final checkpoint (t = {t:.6} s) has no complete outputs beside it; writing them from it",
            dir.display()
        ));
    } else if let Some(te) = end_time {
        if !(te.is_finite() && te > t + 1e-9) {
            return Err(SimError::Input(format!(
                "--end-time {te}: must be after the checkpoint's t = {t:.6} s"
            )));
        }
        case.time.end_time = te;
        case.validate()
            .map_err(|e| SimError::Input(format!("--end-time: {e}")))?;
        output::write_text(&case_path, &case.to_toml()).map_err(|e| out_err(&dir, e))?;
    }
    let pvd_path = dir.join(output::VTK_DIR).join(output::PVD_FILE);
    let loaded = PvdCollection::load(&pvd_path).and_then(|p| {
        // a series that does not list the frames before the checkpoint is damaged too
        let listed: std::collections::BTreeSet<&str> =
            p.entries().iter().map(|e| e.file.as_str()).collect();
        let present = frame_files(&dir, r.state.vtk_index);
        if present.iter().all(|(_, n)| listed.contains(n.as_str())) {
            Ok(p)
        } else {
            Err(std::io::Error::new(
                std::io::ErrorKind::InvalidData,
                "it does not list every frame before the checkpoint",
            ))
        }
    });
    let mut pvd = match loaded {
        Ok(p) => p,
        // lost or damaged: rebuilt from the frames the checkpoint counts, each with its own time
        Err(e) if case.output.vtk_interval > 0.0 => {
            let why = if e.kind() == std::io::ErrorKind::NotFound {
                "missing".to_string()
            } else {
                format!("damaged ({e})")
            };
            let entries = frames_of(&dir, r.state.vtk_index);
            (opts.log)(&format!(
                "warning: {} is {why}; rebuilt from the {} frame file(s) before the checkpoint",
                pvd_path.display(),
                entries.len()
            ));
            PvdCollection::from_entries(&pvd_path, entries).map_err(|e| out_err(&pvd_path, e))?
        }
        Err(_) => PvdCollection::create(&pvd_path).map_err(|e| out_err(&pvd_path, e))?,
    };
    pvd.truncate_after(t + 1e-12)
        .map_err(|e| out_err(&pvd_path, e))?;
    std::fs::create_dir_all(dir.join(output::STRIP_DIR)).map_err(|e| out_err(&dir, e))?;
    (opts.log)(&format!(
        "resuming {} from {} (t = {t:.6} s, step {})",
        case.name,
        r.path.display(),
        engine.dem().step
    ));
    let mut state = r.state;
    state.resumes += 1;
    // frames of a trajectory after this checkpoint (a longer run resumed from an older
    // checkpoint, or killed after it) are not this run's: removed, so that render and ParaView
    // see only the run that goes on from here
    remove_frames_from(&dir, state.strip_index, state.vtk_index);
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

/// The frame files (part, name) `vtk/particles_NNNNNN.vtu`, `vtk/gas_NNNNNN.vti` with
/// NNNNNN < `count` that exist, in the order the run writes them.
fn frame_files(dir: &Path, count: u64) -> Vec<(u32, String)> {
    let vtk = dir.join(output::VTK_DIR);
    (0..count)
        .flat_map(|k| [PARTICLES_PART, GAS_PART].map(|part| (part, frame_file(part, k))))
        .filter(|(_, n)| vtk.join(n).is_file())
        .collect()
}

/// The VTK series entries of the frames of [`frame_files`], each at the time it carries
/// ([`granbub_dem::io::read_frame_time`]); unreadable frames are left out.
fn frames_of(dir: &Path, count: u64) -> Vec<granbub_dem::io::PvdEntry> {
    let vtk = dir.join(output::VTK_DIR);
    frame_files(dir, count)
        .into_iter()
        .filter_map(|(part, file)| {
            let time = granbub_dem::io::read_frame_time(&vtk.join(&file)).ok()?;
            Some(granbub_dem::io::PvdEntry { time, part, file })
        })
        .collect()
}

/// Removes the strip snapshots with index ≥ `strip_from` and the VTK frames with index ≥
/// `vtk_from`.
fn remove_frames_from(dir: &Path, strip_from: u64, vtk_from: u64) {
    for (sub, from) in [(output::STRIP_DIR, strip_from), (output::VTK_DIR, vtk_from)] {
        let Ok(rd) = std::fs::read_dir(dir.join(sub)) else {
            continue;
        };
        for e in rd.flatten() {
            let name = e.file_name().to_string_lossy().to_string();
            let index = if sub == output::STRIP_DIR {
                output::strip_of_file(&name)
            } else {
                frame_of_file(&name).map(|(_, i)| i)
            };
            if index.is_some_and(|i| i >= from) {
                let _ = std::fs::remove_file(e.path());
            }
        }
    }
}

/// Whether the run folder holds the outputs of the run that ended at DEM step `step`: a
/// summary.json that parses and names that step, and its cluster.csv.
fn outputs_complete(dir: &Path, step: u64) -> bool {
    dir.join(output::CLUSTER_CSV).is_file()
        && output::Summary::read(&dir.join(output::SUMMARY_JSON))
            .is_ok_and(|s| s.summary.steps == step)
}

/// The time loop from the engine's current time to the end: advances the engine by coupling
/// intervals and calls the observers of the run ([`crate::observe`]) around each; then writes
/// the summary.
#[allow(clippy::too_many_arguments)]
fn drive(
    case: &Case,
    mut engine: Engine,
    st: LoopState,
    prep: PrepareReport,
    pvd: PvdCollection,
    opts: &mut RunOptions,
    wall0: Instant,
    resumed_from: Option<PathBuf>,
) -> Result<Summary, SimError> {
    let RunOptions {
        out,
        cache_dir,
        log,
        progress,
        stop,
        after_interval,
        ..
    } = opts;
    log_start(case, &engine, &prep, log);
    let mut observers: Vec<Box<dyn Observer + '_>> = vec![
        Box::new(ClusterMetrics {
            particles: engine.dem().particles.len(),
            progress: &mut **progress,
        }),
        Box::new(GasProfiles {
            window: output::gas_shift_window(case),
        }),
        Box::new(StopRules {
            verdicts: crate::classifier::decisions(&st.frames, case.cluster.width),
            signal: *stop,
        }),
        Box::new(VtkOutput { pvd }),
        Box::new(TimeStrips),
        Box::new(Checkpoints { prepare: &prep }),
    ];
    // a run resumed from the checkpoint of its end (or early stop) finishes its outputs only
    let early_stop = StopReason::from_code(st.stopped_early);
    let finishing = resumed_from.is_some()
        && (early_stop != StopReason::EndTime || engine.dem().time() + EPS >= case.time.end_time);
    let mut cx = Cx {
        case,
        out: out.as_path(),
        steps_before: st.steps_done,
        st,
        t: 0.0,
        stop: early_stop,
        done: false,
        finishing,
        signal: 0,
        wall0,
        run0: Instant::now(),
        last_checkpoint: resumed_from,
        interrupted: None,
        observer_seconds: 0.0,
        check_seconds: 0.0,
    };
    engine.reset_profile();
    let result = time_loop(&mut cx, &mut engine, &mut observers, after_interval);
    let wall_run = cx.st.run_wall_before + cx.run0.elapsed().as_secs_f64();
    for o in observers.iter_mut() {
        o.finish(&mut cx, &engine, result.is_ok())?;
    }
    drop(observers);
    result?;
    write_summary(&cx, &engine, prep, wall_run, cache_dir, log)
}

fn log_start(case: &Case, engine: &Engine, prep: &PrepareReport, log: &mut dyn FnMut(&str)) {
    log(&format!(
        "running {}: {} particles ({} cluster), dt = {:.3e} s, gas {}, to t = {} s",
        case.name,
        engine.dem().particles.len(),
        prep.cluster_particles,
        engine.dem().dt,
        if case.gas.enabled {
            "on"
        } else {
            "off (DEM only, drag zero)"
        },
        case.time.end_time
    ));
}

/// Advances the engine by coupling intervals to the end, with the observers at each frame and
/// each pass; a guard's blow-up names the last good checkpoint.
fn time_loop(
    cx: &mut Cx,
    engine: &mut Engine,
    observers: &mut [Box<dyn Observer + '_>],
    after_interval: &mut Option<&mut dyn FnMut(&mut DemSystem)>,
) -> Result<(), SimError> {
    let case = cx.case;
    loop {
        cx.t = engine.dem().time();
        let clock = Instant::now();
        if cx.t + EPS >= cx.st.next_metrics {
            let frame = Frame::measure(engine, &cx.st.frames, case);
            for o in observers.iter_mut() {
                o.at_frame(cx, engine, &frame)?;
            }
        }
        cx.done = cx.stop != StopReason::EndTime || cx.t + EPS >= case.time.end_time;
        for o in observers.iter_mut() {
            o.on_step(cx, engine)?;
        }
        cx.observer_seconds += clock.elapsed().as_secs_f64();
        if let Some(e) = cx.interrupted.take() {
            return Err(e);
        }
        if cx.done {
            return Ok(());
        }
        let step = engine.advance().and_then(|s| {
            if let Some(f) = after_interval.as_mut() {
                f(engine.dem_mut());
            }
            let clock = Instant::now();
            let checked = engine.check(case);
            cx.check_seconds += clock.elapsed().as_secs_f64();
            checked.map(|_| s)
        });
        match step {
            Ok(s) => cx.st.steps_done += s,
            Err(SimError::BlowUp { what, .. }) => {
                return Err(SimError::BlowUp {
                    what,
                    checkpoint: cx.last_checkpoint.clone(),
                })
            }
            Err(e) => return Err(e),
        }
    }
}

/// The summary of a run that ended well, written to summary.json, its rate recorded in the bed
/// cache ([`crate::rate`]).
fn write_summary(
    cx: &Cx,
    engine: &Engine,
    prep: PrepareReport,
    wall_run: f64,
    cache_dir: &Path,
    log: &mut dyn FnMut(&str),
) -> Result<Summary, SimError> {
    let case = cx.case;
    let summary = summarize(cx, engine, prep, wall_run);
    log(&format!(
        "run ended at t = {:.4} s ({:?}): {} steps in {wall_run:.1} s, {:.3e} particle-steps/s",
        summary.simulated_time,
        summary.stop_reason,
        cx.st.steps_done,
        summary.particle_steps_per_second
    ));
    log(&format!(
        "where the time loop went ({} threads): {}",
        summary.step_profile.threads,
        summary.step_profile.shares_line()
    ));
    crate::rate::record(
        cache_dir,
        &case.name,
        summary.particles,
        case.gas.enabled,
        summary.particle_steps_per_second,
    );
    let json = serde_json::to_string_pretty(&summary).expect("summary serialises");
    let summary_path = cx.out.join(output::SUMMARY_JSON);
    output::write_text(&summary_path, &json).map_err(|e| io_err(&summary_path, e))?;
    Ok(summary)
}

/// The summary of a run that ended well (`wall_run`: wall seconds of its time loops).
fn summarize(cx: &Cx, engine: &Engine, prep: PrepareReport, wall_run: f64) -> Summary {
    let (case, st) = (cx.case, &cx.st);
    let n = engine.dem().particles.len();
    let n_c = prep.cluster_particles;
    let verdict = classify(&st.frames, case.cluster.width, cx.stop);
    let d = case.derived();
    Summary {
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
        simulated_time: engine.dem().time(),
        steps: engine.dem().step,
        neighbour_builds: engine.dem().neighbours.builds,
        wall_seconds: st.wall_before + cx.wall0.elapsed().as_secs_f64(),
        particle_steps_per_second: st.steps_done as f64 * n as f64 / wall_run.max(1e-9),
        stop_reason: cx.stop,
        frames: st.frames.len(),
        state_hash: format!("{:016x}", engine.state_hash()),
        resumes: st.resumes,
        prepare: prep,
        step_profile: step_profile(cx, engine),
    }
}

/// Where this segment's time loop spent its wall time ([`output::StepProfile`]).
fn step_profile(cx: &Cx, engine: &Engine) -> output::StepProfile {
    engine.profile(
        cx.run0.elapsed().as_secs_f64(),
        cx.check_seconds,
        cx.observer_seconds,
        engine.dem().step - cx.steps_before,
    )
}
