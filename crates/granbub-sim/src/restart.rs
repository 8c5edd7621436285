//! Checkpoints of a run (`DIR/checkpoints/checkpoint-STEP.ckpt`, the newest two kept): the
//! container of `granbub_dem::checkpoint` with the sections
//! - `case`: the resolved case as TOML (a resume refuses a checkpoint of another case);
//! - `run`: the run loop (metric frames, gas-profile sums, output counters and next output times,
//!   next checkpoint time, steps done, wall time so far, resumes);
//! - `prepare`: the preparation report (JSON);
//! - `dem`: particles, contact history, neighbour lists ([`granbub_dem::system::DemSystem::save_state`]);
//! - `gas` (coupled runs): ε, ε of the previous coupling, u, p, K_sl, sources, pending drag
//!   correction, momentum ledger ([`granbub_cfd::coupling::CfdDem::save_state`]).
//!
//! The time is `step × dt` and the vibration phase follows from it; the run uses no random numbers
//! after the preparation (whose seed is in the case), so this is the complete state: a resumed run
//! continues bit for bit.

use crate::analysis::{FrameMetrics, PartsFrame, N_COLUMNS};
use crate::case::Case;
use crate::engine::Engine;
use crate::prepare::PrepareReport;
use granbub_dem::checkpoint::{self, CheckpointError, Decoder, Encoder};
use std::path::{Path, PathBuf};

/// Folder of the checkpoints inside a run folder.
pub const CHECKPOINT_DIR: &str = "checkpoints";
/// Checkpoints kept.
pub const KEEP: usize = 2;

/// The run loop's own state.
#[derive(Debug, Clone, PartialEq)]
pub struct LoopState {
    /// The metric frames so far.
    pub frames: Vec<FrameMetrics>,
    /// Sum of the U* profiles through the cluster over the gas-shift window.
    pub profile_sum: Vec<f64>,
    /// Sum of the cluster shares per column over the window.
    pub share_sum: Vec<f64>,
    /// Frames summed.
    pub profile_frames: u64,
    /// Sum of the gas maps (ε u/U per cell, x and y) over the window.
    pub map_sum: Vec<[f64; 2]>,
    /// Index of the next VTK frame.
    pub vtk_index: u64,
    /// Index of the next strip snapshot.
    pub strip_index: u64,
    /// Time of the next metrics frame \[s\].
    pub next_metrics: f64,
    /// Time of the next VTK frame \[s\].
    pub next_vtk: f64,
    /// Time of the next strip snapshot \[s\].
    pub next_strip: f64,
    /// Time of the next checkpoint \[s\].
    pub next_checkpoint: f64,
    /// Steps advanced by this run (all segments).
    pub steps_done: u64,
    /// Wall seconds of the earlier segments: all (preparation included) and the time loop alone.
    pub wall_before: f64,
    /// Wall seconds of the earlier segments' time loops.
    pub run_wall_before: f64,
    /// How many times the run was resumed.
    pub resumes: u64,
    /// 0: running (or ended at time.end_time), 1: stopped at the bed surface, 2: at the bottom.
    pub stopped_early: u64,
    /// The gas of the cluster's parts per frame (coupled runs), in the checkpoint's `parts`
    /// section; empty after a resume from a checkpoint without it (made before 2026-12-24),
    /// which then holds the frames from the resume on.
    pub parts: Vec<PartsFrame>,
}

impl LoopState {
    /// The state at t = 0.
    pub fn new() -> Self {
        LoopState {
            frames: Vec::new(),
            profile_sum: Vec::new(),
            share_sum: Vec::new(),
            profile_frames: 0,
            map_sum: Vec::new(),
            vtk_index: 0,
            strip_index: 0,
            next_metrics: 0.0,
            next_vtk: 0.0,
            next_strip: 0.0,
            next_checkpoint: 0.0,
            steps_done: 0,
            wall_before: 0.0,
            run_wall_before: 0.0,
            resumes: 0,
            stopped_early: 0,
            parts: Vec::new(),
        }
    }

    /// The `parts` section: the per-frame table of [`PartsFrame`]s.
    pub fn encode_parts(&self) -> Vec<u8> {
        let mut e = Encoder::default();
        e.u64(PartsFrame::WIDTH as u64);
        let v: Vec<f64> = self.parts.iter().flat_map(PartsFrame::values).collect();
        e.f64s(&v);
        e.0
    }

    /// Reads the `parts` section.
    pub fn decode_parts(data: &[u8]) -> Result<Vec<PartsFrame>, CheckpointError> {
        let mut d = Decoder::new("parts", data);
        let width = d.u64()? as usize;
        let v = d.f64s()?;
        if width != PartsFrame::WIDTH || v.len() % width != 0 {
            return Err(CheckpointError::Mismatch {
                section: "parts".into(),
                what: format!(
                    "a table of {width} numbers per frame, this granbub records {}",
                    PartsFrame::WIDTH
                ),
            });
        }
        d.finish()?;
        Ok(v.chunks_exact(width).map(PartsFrame::from_values).collect())
    }

    /// The `run` section.
    pub fn encode(&self) -> Vec<u8> {
        let mut e = Encoder::default();
        let fr: Vec<f64> = self.frames.iter().flat_map(FrameMetrics::values).collect();
        e.u64(N_COLUMNS as u64);
        e.f64s(&fr);
        e.f64s(&self.profile_sum);
        e.f64s(&self.share_sum);
        e.u64(self.profile_frames);
        let m: Vec<f64> = self.map_sum.iter().flatten().copied().collect();
        e.f64s(&m);
        for v in [
            self.vtk_index,
            self.strip_index,
            self.steps_done,
            self.resumes,
            self.stopped_early,
        ] {
            e.u64(v);
        }
        for v in [
            self.next_metrics,
            self.next_vtk,
            self.next_strip,
            self.next_checkpoint,
            self.wall_before,
            self.run_wall_before,
        ] {
            e.f64(v);
        }
        e.0
    }

    /// Reads the `run` section.
    pub fn decode(data: &[u8]) -> Result<Self, CheckpointError> {
        let mut d = Decoder::new("run", data);
        let width = d.u64()?;
        if width != N_COLUMNS as u64 {
            return Err(CheckpointError::Mismatch {
                section: "run".into(),
                what: format!(
                    "frame table of {width} metrics per frame, this granbub records {N_COLUMNS} (resume it with the granbub version that wrote it)"
                ),
            });
        }
        let fr = d.f64s()?;
        if fr.len() % N_COLUMNS != 0 {
            return Err(CheckpointError::Mismatch {
                section: "run".into(),
                what: "frame table of the wrong length".into(),
            });
        }
        let frames = fr
            .chunks_exact(N_COLUMNS)
            .map(FrameMetrics::from_values)
            .collect();
        let profile_sum = d.f64s()?;
        let share_sum = d.f64s()?;
        let profile_frames = d.u64()?;
        let m = d.f64s()?;
        if m.len() % 2 != 0 || share_sum.len() != profile_sum.len() {
            return Err(CheckpointError::Mismatch {
                section: "run".into(),
                what: "gas profile sums of the wrong length".into(),
            });
        }
        let map_sum = m.chunks_exact(2).map(|c| [c[0], c[1]]).collect();
        let (vtk_index, strip_index, steps_done, resumes, stopped_early) =
            (d.u64()?, d.u64()?, d.u64()?, d.u64()?, d.u64()?);
        let s = LoopState {
            frames,
            profile_sum,
            share_sum,
            profile_frames,
            map_sum,
            vtk_index,
            strip_index,
            steps_done,
            resumes,
            stopped_early,
            parts: Vec::new(),
            next_metrics: d.f64()?,
            next_vtk: d.f64()?,
            next_strip: d.f64()?,
            next_checkpoint: d.f64()?,
            wall_before: d.f64()?,
            run_wall_before: d.f64()?,
        };
        d.finish()?;
        Ok(s)
    }
}

impl Default for LoopState {
    fn default() -> Self {
        Self::new()
    }
}

/// Writes a checkpoint of the run into `dir/checkpoints` (atomic, fsynced; the newest two kept).
pub fn save(
    dir: &Path,
    case: &Case,
    engine: &Engine,
    state: &LoopState,
    prep: &PrepareReport,
) -> Result<PathBuf, CheckpointError> {
    let case_text = case.to_toml();
    let run = state.encode();
    let parts = state.encode_parts();
    let prep = serde_json::to_vec(prep).expect("the preparation report serialises");
    let dem = engine.dem().save_state();
    let gas = match engine {
        Engine::Coupled(c) => Some(c.save_state()),
        Engine::DemOnly(..) => None,
    };
    let mut sections: Vec<(&str, &[u8])> = vec![
        ("case", case_text.as_bytes()),
        ("run", &run),
        ("prepare", &prep),
        ("dem", &dem),
        ("parts", &parts),
    ];
    if let Some(g) = &gas {
        sections.push(("gas", g));
    }
    let bytes = checkpoint::seal(&sections);
    let cdir = dir.join(CHECKPOINT_DIR);
    std::fs::create_dir_all(&cdir).map_err(|e| CheckpointError::Io {
        path: cdir.display().to_string(),
        source: e,
    })?;
    checkpoint::save_rotating(&cdir, engine.dem().step, &bytes, KEEP)
}

/// A checkpoint read back for a resume.
pub struct Restored {
    /// The checkpoint file.
    pub path: PathBuf,
    /// Newer checkpoints that were damaged and skipped, with the reason.
    pub skipped: Vec<String>,
    /// The case of the checkpoint (TOML).
    pub case_text: String,
    /// The run loop's state.
    pub state: LoopState,
    /// The preparation report.
    pub prepare: PrepareReport,
    /// The `dem` section.
    pub dem: Vec<u8>,
    /// The `gas` section (coupled runs).
    pub gas: Option<Vec<u8>>,
}

/// Reads the newest valid checkpoint of the run folder `dir` (falls back to the older one).
pub fn load(dir: &Path) -> Result<Restored, CheckpointError> {
    load_where(dir, &mut |_| Ok(()))
}

fn decode(path: &Path, bytes: &[u8]) -> Result<Restored, CheckpointError> {
    let sections = checkpoint::unseal(&path.display().to_string(), bytes)?;
    let get = |n: &str| checkpoint::section(&sections, n).map(|s| s.to_vec());
    let case_text = String::from_utf8(get("case")?).map_err(|_| CheckpointError::Mismatch {
        section: "case".into(),
        what: "not UTF-8".into(),
    })?;
    let mut state = LoopState::decode(&get("run")?)?;
    // a checkpoint made before the parts were recorded has no such section
    if let Ok(parts) = get("parts") {
        state.parts = LoopState::decode_parts(&parts)?;
    }
    let prepare =
        serde_json::from_slice(&get("prepare")?).map_err(|e| CheckpointError::Mismatch {
            section: "prepare".into(),
            what: e.to_string(),
        })?;
    let dem = get("dem")?;
    let gas = get("gas").ok();
    Ok(Restored {
        path: path.to_path_buf(),
        skipped: Vec::new(),
        case_text,
        state,
        prepare,
        dem,
        gas,
    })
}

/// Reads the newest valid checkpoint of the run folder `dir` that `accept` takes, newest first:
/// damaged ones and those `accept` refuses (with its reason, e.g. a checkpoint of another run)
/// are listed in `skipped`. A run folder without `checkpoints/` has no valid checkpoint.
pub fn load_where(
    dir: &Path,
    accept: &mut dyn FnMut(&Restored) -> Result<(), String>,
) -> Result<Restored, CheckpointError> {
    let cdir = dir.join(CHECKPOINT_DIR);
    if !cdir.is_dir() {
        return Err(CheckpointError::NoneValid {
            dir: cdir.display().to_string(),
            skipped: Vec::new(),
        });
    }
    let mut skipped = Vec::new();
    for path in checkpoint::list(&cdir)?.into_iter().rev() {
        let r = match std::fs::read(&path) {
            Ok(b) => decode(&path, &b).map_err(|e| e.to_string()),
            Err(e) => Err(format!("{}: {e}", path.display())),
        };
        match r {
            Ok(mut r) => match accept(&r) {
                Ok(()) => {
                    r.skipped = skipped;
                    return Ok(r);
                }
                Err(why) => skipped.push(format!("{}: {why}", path.display())),
            },
            Err(e) => skipped.push(e),
        }
    }
    Err(CheckpointError::NoneValid {
        dir: cdir.display().to_string(),
        skipped,
    })
}

/// The newest valid checkpoint of the run folder `dir` that belongs to `case` (the folder's
/// case.toml): a checkpoint of another case (copied in from another run, or case.toml edited
/// after it) is foreign and skipped like a damaged one; only the end time and the name may
/// differ (a run extended with `--end-time`, a sweep point renamed). Returns the checkpoint and
/// how many foreign ones were skipped; the skipped ones (damaged or foreign) are in
/// [`Restored::skipped`].
pub fn load_of_case(dir: &Path, case: &Case) -> (Result<Restored, CheckpointError>, usize) {
    let mut foreign = 0;
    let r = load_where(dir, &mut |r| match of_case(r, case) {
        Ok(()) => Ok(()),
        Err(CaseMismatch::Invalid(why)) => Err(why),
        Err(CaseMismatch::Foreign) => {
            foreign += 1;
            Err(format!(
                "a foreign checkpoint: its case differs from {}",
                dir.join(crate::output::CASE_FILE).display()
            ))
        }
    });
    (r, foreign)
}

/// Why a checkpoint does not belong to a case.
enum CaseMismatch {
    /// Its case does not validate (the message says why).
    Invalid(String),
    /// Its case is another.
    Foreign,
}

/// Whether the checkpoint `r` belongs to `case` (all but the end time and the name equal).
fn of_case(r: &Restored, case: &Case) -> Result<(), CaseMismatch> {
    let mut same = Case::from_toml_str(&r.case_text, &[])
        .map_err(|e| CaseMismatch::Invalid(format!("its case does not validate: {e}")))?;
    same.time.end_time = case.time.end_time;
    same.name.clone_from(&case.name);
    if &same == case {
        Ok(())
    } else {
        Err(CaseMismatch::Foreign)
    }
}

/// The checkpoint file `path` if it is valid and belongs to `case` (as [`load_of_case`]
/// checks), else why not.
pub fn load_file_of_case(path: &Path, case: &Case) -> Result<Restored, String> {
    let bytes = std::fs::read(path).map_err(|e| e.to_string())?;
    let r = decode(path, &bytes).map_err(|e| e.to_string())?;
    of_case(&r, case).map_err(|e| match e {
        CaseMismatch::Invalid(why) => why,
        CaseMismatch::Foreign => {
            "a foreign checkpoint: its case differs from the run's case.toml".into()
        }
    })?;
    Ok(r)
}

/// The warning lines of the checkpoints a load skipped (damaged or foreign).
pub fn skipped_warnings(skipped: &[String]) -> Vec<String> {
    skipped
        .iter()
        .map(|s| {
            let kind = if s.contains("a foreign checkpoint") {
                "foreign"
            } else {
                "damaged"
            };
            format!("warning: skipped a {kind} checkpoint: {s}")
        })
        .collect()
}

/// The simulated time a resume of the run folder `dir` would start from: that of its newest
/// valid checkpoint \[s\] (read and checked whole, as [`load`] does); `None` without one.
pub fn resumes_from(dir: &Path) -> Option<f64> {
    let r = load(dir).ok()?;
    granbub_dem::system::DemSystem::saved_time(&r.dem).ok()
}

/// A run that has not finished, analysed from its newest valid checkpoint.
pub struct PartialAnalysis {
    /// The checkpoint's simulated time \[s\].
    pub time: f64,
    /// The run's end time \[s\]: `time.end_time` of the folder's case.toml (of the checkpoint's
    /// case where that does not read).
    pub end_time: f64,
    /// The frames so far, classified and measured as if the run had ended at the checkpoint.
    pub analysis: crate::output::RunAnalysis,
    /// Warnings: the newer checkpoints skipped (damaged or foreign).
    pub warnings: Vec<String>,
}

/// Analyses the frames of the newest valid checkpoint of the unfinished run folder `dir` (read
/// only: nothing in `dir` changes, and a running run can be looked at).
pub fn analyze_partial(dir: &Path) -> Result<PartialAnalysis, String> {
    let folder_case = Case::read_file(&dir.join(crate::output::CASE_FILE)).ok_or_else(|| {
        format!(
            "{}: missing or not a valid case",
            dir.join(crate::output::CASE_FILE).display()
        )
    })?;
    let (r, foreign) = load_of_case(dir, &folder_case);
    let r = r.map_err(|e| match e {
        CheckpointError::NoneValid { ref skipped, .. }
            if foreign > 0 && foreign == skipped.len() =>
        {
            format!(
                "{}: was changed after its checkpoints were written, or they are of another run",
                dir.join(crate::output::CASE_FILE).display()
            )
        }
        e => e.to_string(),
    })?;
    let case = Case::from_toml_str(&r.case_text, &[])
        .map_err(|e| format!("{}: its case: {e}", r.path.display()))?;
    let time = granbub_dem::system::DemSystem::saved_time(&r.dem).map_err(|e| e.to_string())?;
    use crate::classifier::StopReason;
    let stop = StopReason::from_code(r.state.stopped_early);
    let analysis = crate::output::analyze_frames(&case, &r.state.frames, stop);
    // the folder's case.toml holds the end time the run is heading for now (`resume --end-time`
    // lengthens it before the first checkpoint of the longer run)
    let end_time = Case::read_file(&dir.join(crate::output::CASE_FILE))
        .map_or(case.time.end_time, |c| c.time.end_time);
    Ok(PartialAnalysis {
        time,
        end_time,
        analysis,
        warnings: skipped_warnings(&r.skipped),
    })
}

/// The newest checkpoint file of a run folder, if any (valid or not).
pub fn newest(dir: &Path) -> Option<PathBuf> {
    checkpoint::list(&dir.join(CHECKPOINT_DIR)).ok()?.pop()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn loop_state_round_trips_bit_for_bit() {
        let mut s = LoopState::new();
        let mut f = FrameMetrics {
            time: 0.1,
            centroid_y: 1.0 / 3.0,
            u_c_star: f64::NAN,
            fragments: 3,
            ..Default::default()
        };
        s.frames.push(f);
        f.time = 0.2;
        f.bed_surface = -0.0;
        s.frames.push(f);
        s.profile_sum = vec![0.1, 0.2];
        s.share_sum = vec![0.3, 0.4];
        s.profile_frames = 7;
        s.map_sum = vec![[1.0, 2.0], [3.0, f64::MIN_POSITIVE]];
        s.vtk_index = 4;
        s.strip_index = 5;
        s.next_metrics = 0.21;
        s.next_vtk = 0.3;
        s.next_strip = 0.4;
        s.next_checkpoint = 0.5;
        s.steps_done = 12345;
        s.wall_before = 9.5;
        s.run_wall_before = 8.5;
        s.resumes = 2;
        let back = LoopState::decode(&s.encode()).unwrap();
        assert_eq!(back.encode(), s.encode());
        assert_eq!(back.frames.len(), 2);
        assert!(back.frames[0].u_c_star.is_nan());
        assert_eq!(back.frames[1].bed_surface.to_bits(), (-0.0f64).to_bits());
        assert_eq!(back.resumes, 2);
        // a truncated section is refused, not misread
        let b = s.encode();
        assert!(LoopState::decode(&b[..b.len() - 3]).is_err());
    }

    #[test]
    fn the_parts_table_round_trips_and_a_checkpoint_without_it_reads_with_none() {
        let mut s = LoopState::new();
        s.frames.push(FrameMetrics {
            time: 0.1,
            ..Default::default()
        });
        s.parts = vec![
            PartsFrame {
                time: 0.1,
                u_lead_star: 1.0 / 3.0,
                eps_lead: 0.41,
                u_below_star: f64::NAN,
                eps_below: -0.0,
            },
            PartsFrame {
                time: 0.2,
                u_lead_star: 1.5,
                eps_lead: 0.45,
                u_below_star: 0.9,
                eps_below: 0.39,
            },
        ];
        let back = LoopState::decode_parts(&s.encode_parts()).unwrap();
        assert_eq!(back.len(), 2);
        for (a, b) in back.iter().zip(&s.parts) {
            let bits = |p: &PartsFrame| p.values().map(f64::to_bits);
            assert_eq!(bits(a), bits(b));
        }
        let b = s.encode_parts();
        assert!(LoopState::decode_parts(&b[..b.len() - 3]).is_err());
        // a whole checkpoint with the section, and one written before it existed
        let prep = serde_json::to_vec(&PrepareReport::default()).unwrap();
        let (run, parts) = (s.encode(), s.encode_parts());
        let with = checkpoint::seal(&[
            ("case", b"x"),
            ("run", &run),
            ("prepare", &prep),
            ("dem", b""),
            ("parts", &parts),
        ]);
        let without = checkpoint::seal(&[
            ("case", b"x"),
            ("run", &run),
            ("prepare", &prep),
            ("dem", b""),
        ]);
        let p = Path::new("c.ckpt");
        assert_eq!(decode(p, &with).unwrap().state.parts.len(), 2);
        let old = decode(p, &without).unwrap().state;
        assert!(old.parts.is_empty());
        assert_eq!(old.frames.len(), 1);
    }
}
