//! Outputs of a run in its folder (all written atomically via `granbub_dem::io::atomic`):
//! - `case.toml`: the fully resolved case;
//! - `vtk/series.pvd` with `vtk/particles_NNNNNN.vtu` (and `vtk/gas_NNNNNN.vti` with gas);
//! - `cluster.csv`: the cluster metrics per frame ([`crate::analysis`]);
//! - `gas_profile.csv`: U* along the horizontal line through the cluster centre (Fig. 2d),
//!   averaged over whole vibration periods early in the run ([`gas_shift_window`]);
//! - `gas_map.csv`: the superficial gas velocity ε u/U per cell (averaged over depth and the
//!   first part of the run), for the gas-speed map with streamlines (Fig. 2a-b);
//! - `strip/strip_NNN.bin`: the central 0.375 W cut-out at the strip times (for the time strip);
//! - `summary.json`.

use crate::analysis::{from_csv, FrameMetrics};
use crate::case::Case;
use crate::classifier::{classify, Observables, StopReason, Verdict, MIN_FRAMES};
use crate::json::f64_or_nan;
use granbub_dem::io::write_atomic_bytes;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// File names.
pub const CASE_FILE: &str = "case.toml";
/// Cluster metrics per frame.
pub const CLUSTER_CSV: &str = "cluster.csv";
/// The run's summary ([`Summary`]).
pub const SUMMARY_JSON: &str = "summary.json";
/// U* along the line through the cluster centre (Fig. 2d).
pub const PROFILE_CSV: &str = "gas_profile.csv";
/// The gas in the cluster's leading part and in the bulk beneath it, per frame
/// ([`crate::analysis::PartsFrame`], [`parts_csv`]).
pub const PARTS_CSV: &str = "gas_parts.csv";
/// Superficial gas velocity per cell (Fig. 2a-b).
pub const GAS_MAP_CSV: &str = "gas_map.csv";
/// Folder of the strip snapshots.
pub const STRIP_DIR: &str = "strip";

/// The file of strip snapshot `index` in [`STRIP_DIR`]: `strip_NNN.bin`.
pub fn strip_file(index: u64) -> String {
    format!("strip_{index:03}.bin")
}

/// The index of a strip file name of [`strip_file`] (None for any other name).
pub fn strip_of_file(name: &str) -> Option<u64> {
    name.strip_prefix("strip_")?
        .strip_suffix(".bin")
        .filter(|d| !d.is_empty())?
        .parse()
        .ok()
}
/// Folder of the VTK series.
pub const VTK_DIR: &str = "vtk";
/// ParaView collection of the VTK series.
pub const PVD_FILE: &str = "series.pvd";

/// Width of the time strip's central cut-out as a fraction of W (Figs. 1b, 5).
pub const STRIP_FRACTION: f64 = 0.375;

/// `summary.json`, written by a run and read back by the sweep ([`Summary::read`]).
///
/// Reading is lenient, so that the files of older versions still read: a missing field takes
/// its value of [`Summary::default`] (NaN for numbers, empty texts, zero counts, `gas = true`),
/// and a number written as `null` (serde_json writes NaN and ±inf so) reads as NaN.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(default)]
pub struct Summary {
    /// Case name.
    pub case: String,
    /// Whether the gas was coupled (false: DEM only, drag zero).
    pub gas: bool,
    /// Simulated regime (classifier name, or `ambiguous`).
    pub regime: String,
    /// Confidence of the verdict: high, medium or low.
    pub confidence: String,
    /// The classifier's reason, with its numbers.
    pub reason: String,
    #[serde(deserialize_with = "f64_or_nan")]
    /// d* = d_c/d_b.
    pub d_star: f64,
    #[serde(deserialize_with = "f64_or_nan")]
    /// Δρ* = (ρ_c − ρ_g)/(ρ_b − ρ_g).
    pub drho_star: f64,
    #[serde(deserialize_with = "f64_or_nan")]
    /// W* = W_c/W.
    pub w_star: f64,
    /// Mean U* over the cluster's gas cells (volume mean) in the gas-shift window (null
    /// without gas).
    pub u_c_star_sim: Option<f64>,
    /// The measurements of section 3 and 5 (flattened into the summary's top level).
    #[serde(flatten)]
    pub measured: Measurements,
    /// U/U_mf,b of the bulk at the model's ε: Ergun (Eq. 4.2) and the case's drag law.
    #[serde(deserialize_with = "f64_or_nan")]
    pub u_over_umf_ergun: f64,
    #[serde(deserialize_with = "f64_or_nan")]
    /// U/U_mf,b under the case's drag law.
    pub u_over_umf_drag: f64,
    /// The gas-particle drag law of the run (`gas.drag`).
    pub drag: String,
    /// The model's U_c* (Eq. 3.3; null where the model gives none).
    pub u_c_star_model: Option<f64>,
    /// The model's regime at (d*, Δρ*, W*) (Fig. 4).
    pub analytic_regime: Option<String>,
    /// Particles of the run.
    pub particles: usize,
    /// Bulk particles.
    pub particles_bulk: usize,
    /// Cluster particles.
    pub particles_cluster: usize,
    #[serde(deserialize_with = "f64_or_nan")]
    /// DEM time step \[s\].
    pub dt: f64,
    #[serde(deserialize_with = "f64_or_nan")]
    /// Simulated time at the end \[s\].
    pub simulated_time: f64,
    /// DEM steps from t = 0.
    pub steps: u64,
    /// Neighbour-list builds from t = 0 (with `neighbour.skin`, what the list costs).
    pub neighbour_builds: u64,
    #[serde(deserialize_with = "f64_or_nan")]
    /// Wall seconds of the run, preparation included, over all segments.
    pub wall_seconds: f64,
    #[serde(deserialize_with = "f64_or_nan")]
    /// Particle-steps per wall second of the time loop.
    pub particle_steps_per_second: f64,
    /// Why the run ended.
    pub stop_reason: StopReason,
    /// Metric frames recorded.
    pub frames: usize,
    /// FNV-1a hash of the complete final state (particles, contact history, gas), hex: equal for
    /// equal runs whatever the thread count and however often it was stopped and resumed.
    pub state_hash: String,
    /// How many times the run was resumed from a checkpoint.
    pub resumes: u64,
    /// What the preparation did.
    pub prepare: crate::prepare::PrepareReport,
    /// Where the time loop of the segment that finished the run spent its wall time.
    #[serde(default)]
    pub step_profile: StepProfile,
}

/// Where the time loop of one segment of a run (the process that finished it; a resumed run
/// profiles its last segment only) spent its wall time, in seconds: the DEM's phases, the
/// coupling's tasks, the observers and guards of the run loop, and `other`, the rest of
/// `time_loop` (the pool's hand-offs, the per-interval bookkeeping). summary.json
/// `step_profile`; `granbub run` prints the shares at its end.
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct StepProfile {
    /// Threads of the DEM's pool.
    pub threads: usize,
    /// DEM steps in the segment.
    pub steps: u64,
    /// Wall seconds of the segment's time loop.
    pub time_loop: f64,
    /// Neighbour-list builds with the periodic re-sort.
    pub neighbour_build: f64,
    /// Force evaluations: the pair pass with the per-particle work inside it (walls, body
    /// forces, kicks, the next drift).
    pub force_pass: f64,
    /// Drifts apart from a force pass (the first DEM step of each coupling interval).
    pub drift: f64,
    /// The blow-up guards (overlap after each DEM step; finite, inside and gas mass after each
    /// interval).
    pub guards: f64,
    /// The particles' mean velocity over the interval and the exchange coefficients.
    pub exchange: f64,
    /// ε and the faces' solid shares from the particles.
    pub void_fraction: f64,
    /// The gas step (predictor and pressure solve).
    pub gas_solve: f64,
    /// The particles' drag coefficient, gas velocity and pressure-gradient force.
    pub particle_update: f64,
    /// Metrics frames, gas profiles, stop rules, VTK, strips, checkpoints and progress.
    pub observers: f64,
    /// The rest of the time loop.
    pub other: f64,
}

impl StepProfile {
    /// The parts with their names, in the order of the struct.
    pub fn parts(&self) -> [(&'static str, f64); 10] {
        [
            ("neighbour build", self.neighbour_build),
            ("force pass", self.force_pass),
            ("drift", self.drift),
            ("guards", self.guards),
            ("exchange", self.exchange),
            ("void fraction", self.void_fraction),
            ("gas solve", self.gas_solve),
            ("particle update", self.particle_update),
            ("observers", self.observers),
            ("other", self.other),
        ]
    }

    /// Adds the seconds and steps of `b` (a later turn of the same engine) to these; the
    /// threads are `b`'s.
    pub fn add(&mut self, b: &StepProfile) {
        self.threads = b.threads;
        self.steps += b.steps;
        self.time_loop += b.time_loop;
        for (x, y) in [
            (&mut self.neighbour_build, b.neighbour_build),
            (&mut self.force_pass, b.force_pass),
            (&mut self.drift, b.drift),
            (&mut self.guards, b.guards),
            (&mut self.exchange, b.exchange),
            (&mut self.void_fraction, b.void_fraction),
            (&mut self.gas_solve, b.gas_solve),
            (&mut self.particle_update, b.particle_update),
            (&mut self.observers, b.observers),
            (&mut self.other, b.other),
        ] {
            *x += y;
        }
    }

    /// One line of the shares of `time_loop`, largest first, e.g. "force pass 78.1 %, ...".
    pub fn shares_line(&self) -> String {
        let mut p = self.parts();
        p.sort_by(|a, b| b.1.total_cmp(&a.1));
        let total = self.time_loop.max(1e-12);
        p.iter()
            .map(|(name, s)| format!("{name} {:.1} %", 100.0 * s / total))
            .collect::<Vec<_>>()
            .join(", ")
    }
}

impl Default for Summary {
    /// The values of the fields a summary.json lacks.
    fn default() -> Self {
        let nan = f64::NAN;
        Summary {
            case: String::new(),
            gas: true,
            regime: String::new(),
            confidence: String::new(),
            reason: String::new(),
            d_star: nan,
            drho_star: nan,
            w_star: nan,
            u_c_star_sim: None,
            measured: Measurements::default(),
            u_over_umf_ergun: nan,
            u_over_umf_drag: nan,
            drag: String::new(),
            u_c_star_model: None,
            analytic_regime: None,
            particles: 0,
            particles_bulk: 0,
            particles_cluster: 0,
            dt: nan,
            simulated_time: nan,
            steps: 0,
            neighbour_builds: 0,
            wall_seconds: nan,
            particle_steps_per_second: nan,
            stop_reason: StopReason::EndTime,
            frames: 0,
            state_hash: String::new(),
            resumes: 0,
            prepare: crate::prepare::PrepareReport::default(),
            step_profile: StepProfile::default(),
        }
    }
}

/// A summary.json read back: the summary and the keys of [`Summary::REQUIRED`] the file lacks
/// (none for the summary of a finished run).
#[derive(Debug, Clone)]
pub struct ReadSummary {
    /// The summary, the missing fields at their defaults.
    pub summary: Summary,
    /// The required keys the file lacks.
    pub lacks: Vec<&'static str>,
}

/// How far a run that ended at its end time may fall short of a later, longer end time and
/// still count as finished \[s\]: far above one DEM step (≤ 2e-5 s) and the end-time rounding of
/// a run, far below any planned change of an end time.
pub const END_TIME_TOLERANCE: f64 = 1e-3;

impl Summary {
    /// Keys a summary.json must have to count as the summary of a finished run.
    pub const REQUIRED: [&'static str; 4] = ["regime", "d_star", "drho_star", "w_star"];

    /// Whether this run ended at its own end time (`stop_reason = "end_time"`) more than
    /// [`END_TIME_TOLERANCE`] before `end_time` \[s\]: a run to be continued (a plan or a
    /// `resume --end-time` with a longer end time), not a finished one. A run that stopped at the
    /// surface, at the bottom or as decided is finished whatever the end time.
    pub fn ended_short_of(&self, end_time: f64) -> bool {
        self.stop_reason == StopReason::EndTime
            && end_time > self.simulated_time + END_TIME_TOLERANCE
    }

    /// The run's u_c/U_mf,c: the summary's own, or for a summary written before it had one, from
    /// the run's case (the file `case_file`, read only then) and the summary's `u_c_star_line`
    /// and `eps_cluster` ([`cluster_fluidization_number`]).
    pub fn u_c_over_u_mf_c_or_from(&self, case_file: &Path) -> Option<f64> {
        self.measured.u_c_over_u_mf_c.or_else(|| {
            cluster_fluidization_number(
                &Case::read_file(case_file)?,
                self.measured.u_c_star_line,
                self.measured.eps_cluster,
            )
        })
    }

    /// Reads a summary.json; the error (the file cannot be read, is not JSON, or a field has
    /// the wrong type) is the reader's message, without the path.
    pub fn read(path: &Path) -> Result<ReadSummary, String> {
        let text = std::fs::read_to_string(path).map_err(|e| e.to_string())?;
        let v: serde_json::Value = serde_json::from_str(&text).map_err(|e| e.to_string())?;
        let lacks = Self::REQUIRED
            .iter()
            .copied()
            .filter(|k| v.get(k).is_none())
            .collect();
        let summary = Summary::deserialize(v).map_err(|e| e.to_string())?;
        Ok(ReadSummary { summary, lacks })
    }
}

/// Writes a text file atomically.
pub fn write_text(path: &Path, text: &str) -> std::io::Result<()> {
    write_atomic_bytes(path, text.as_bytes())
}

/// Reads the rows of a numeric CSV of a run folder ([`PROFILE_CSV`]: x, u*, cluster share;
/// [`GAS_MAP_CSV`]: x, y, ux*, uy*; written at the end of a run) after its header line, keeping
/// the rows of exactly `N` cells that all parse as numbers; `None` when the file cannot be read
/// or holds no such row.
pub fn read_table<const N: usize>(path: &Path) -> Option<Vec<[f64; N]>> {
    let text = std::fs::read_to_string(path).ok()?;
    let rows: Vec<[f64; N]> = text
        .lines()
        .skip(1)
        .filter_map(|line| {
            let v: Vec<f64> = line
                .split(',')
                .map(|c| c.parse().ok())
                .collect::<Option<_>>()?;
            v.try_into().ok()
        })
        .collect();
    (!rows.is_empty()).then_some(rows)
}

/// A strip snapshot: the particles of the central cut-out at one time.
#[derive(Debug, Clone, PartialEq)]
pub struct Snapshot {
    /// Time of the snapshot \[s\].
    pub time: f64,
    /// (x, y, r, phase) of each particle.
    pub particles: Vec<(f32, f32, f32, u8)>,
}

/// Writes a snapshot (`GBSNAP01`, time, count, then x, y, r as f32 and the phase byte).
pub fn write_snapshot(path: &Path, s: &Snapshot) -> std::io::Result<()> {
    let mut b = Vec::with_capacity(24 + 13 * s.particles.len());
    b.extend_from_slice(b"GBSNAP01");
    b.extend_from_slice(&s.time.to_le_bytes());
    b.extend_from_slice(&(s.particles.len() as u64).to_le_bytes());
    for &(x, y, r, ph) in &s.particles {
        b.extend_from_slice(&x.to_le_bytes());
        b.extend_from_slice(&y.to_le_bytes());
        b.extend_from_slice(&r.to_le_bytes());
        b.push(ph);
    }
    write_atomic_bytes(path, &b)
}

/// Reads a snapshot written by [`write_snapshot`].
pub fn read_snapshot(path: &Path) -> Result<Snapshot, String> {
    let b = std::fs::read(path).map_err(|e| format!("{}: {e}", path.display()))?;
    if b.len() < 24 || &b[..8] != b"GBSNAP01" {
        return Err(format!("{}: not a granbub snapshot", path.display()));
    }
    let time = f64::from_le_bytes(b[8..16].try_into().unwrap());
    let n = u64::from_le_bytes(b[16..24].try_into().unwrap()) as usize;
    if b.len() != 24 + 13 * n {
        return Err(format!("{}: truncated snapshot", path.display()));
    }
    let f = |o: usize| f32::from_le_bytes(b[o..o + 4].try_into().unwrap());
    let particles = (0..n)
        .map(|k| {
            let o = 24 + 13 * k;
            (f(o), f(o + 4), f(o + 8), b[o + 12])
        })
        .collect();
    Ok(Snapshot { time, particles })
}

/// The analysis of a finished run folder.
#[derive(Debug, Clone, Serialize)]
pub struct RunAnalysis {
    /// Case name.
    pub case: String,
    /// Metric frames.
    pub frames: usize,
    /// The classifier's verdict.
    pub verdict: Verdict,
    /// d* = d_c/d_b.
    pub d_star: f64,
    /// Δρ* = (ρ_c − ρ_g)/(ρ_b − ρ_g).
    pub drho_star: f64,
    /// W* = W_c/W.
    pub w_star: f64,
    /// Mean volume-mean U_c* over the gas-shift window (null without gas).
    pub u_c_star_sim: Option<f64>,
    /// The model's U_c* (Eq. 3.3).
    pub u_c_star_model: Option<f64>,
    /// The model's regime (Fig. 4).
    pub analytic_regime: Option<String>,
    #[serde(flatten)]
    /// The measurements of sections 3 and 5.
    pub measured: Measurements,
    /// The last frame.
    pub last: Option<FrameMetrics>,
}

/// Whether frame time `t` lies in the half-open window `[t0, t1)` (to round-off).
pub fn in_window(t: f64, (t0, t1): (f64, f64)) -> bool {
    t >= t0 - 1e-9 && t < t1 - 1e-9
}

/// Start of the gas-shift window \[s\]: the gas field has settled (it follows the inlet within a
/// few milliseconds) and the cluster has not moved yet.
pub const GAS_WINDOW_START: f64 = 0.05;

/// Whole vibration periods in the gas-shift window, the same for every run: 2 (0.05-0.25 s at
/// the paper's 10 Hz). The shipped centroid histories (docs/reproduction/fig5-*) show why not
/// more: by 0.25 s no cluster has moved more than 0.07 W_c, by 0.45 s the rising bubble at the
/// reduced scale has risen 0.20 W_c and the d* = 0.5 cluster's centre-line U_c* has begun to
/// change (0.61 over 0.05-0.25 s and 0.25-0.45 s, 0.86 over 0.45-0.85 s), so a longer window
/// would average a deforming cluster. Two periods is also the span of the Fig. 3a runs.
pub const GAS_WINDOW_PERIODS: f64 = 2.0;

/// Length of the window without vibration \[s\].
pub const GAS_WINDOW_UNVIBRATED: f64 = 0.2;

/// The gas-shift window \[t0, t1) \[s\]: [`GAS_WINDOW_PERIODS`] whole vibration periods from
/// [`GAS_WINDOW_START`] (or `output.gas_window_start`), independent of the planned end time, so that every run of a table
/// averages over the same span and a resumed or extended run keeps its window;
/// `output.gas_window_end` (if the case gives it) ends it earlier or later, at whole periods.
/// Without vibration \[0.05 s, 0.25 s). A run that ends inside the window measures the whole
/// periods it has ([`Measurements::gas_window_periods`], [`Measurements::gas_window_complete`]).
pub fn gas_shift_window(case: &Case) -> (f64, f64) {
    let t0 = case.output.gas_window_start.unwrap_or(GAS_WINDOW_START);
    let f = case.vibration.frequency;
    let vibrated = case.vibration.amplitude > 0.0 && f > 0.0;
    let span = if vibrated {
        GAS_WINDOW_PERIODS / f
    } else {
        GAS_WINDOW_UNVIBRATED
    };
    let t1 = case.output.gas_window_end.unwrap_or(t0 + span);
    if vibrated {
        let k = ((t1 - t0) * f + 1e-9).floor().max(1.0);
        (t0, t0 + k / f)
    } else {
        (t0, t1 + 1e-6)
    }
}

/// The part of the gas-shift window a run of `end_time` covers: the whole periods of it that end
/// by `end_time` (at least the window's start to the end without whole periods), and whether
/// that is the whole window.
pub fn covered_window(case: &Case, end_time: f64) -> ((f64, f64), bool) {
    let (t0, t1) = gas_shift_window(case);
    if end_time + 1e-9 >= t1 {
        return ((t0, t1), true);
    }
    let f = case.vibration.frequency;
    if case.vibration.amplitude > 0.0 && f > 0.0 {
        let k = ((end_time - t0) * f + 1e-9).floor();
        if k >= 1.0 {
            return ((t0, t0 + k / f), false);
        }
    }
    ((t0, end_time + 1e-6), false)
}

/// What a run measured beside its regime (summary.json).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct Measurements {
    /// The gas-shift window \[t0, t1) \[s\] ([`gas_shift_window`]).
    pub gas_window: [f64; 2],
    /// Whole vibration periods in it (0 without vibration).
    #[serde(deserialize_with = "f64_or_nan")]
    pub gas_window_periods: f64,
    /// Frames averaged (fewer than the window holds if the run ended inside it).
    pub gas_window_frames: usize,
    /// Whether the run covered the whole gas-shift window; false: it ended inside it, and the
    /// window is the whole periods it has.
    #[serde(default = "yes")]
    pub gas_window_complete: bool,
    /// U_c* as the paper measures it: U* on the cluster's cells of the horizontal line through
    /// the cluster centre, averaged over the window (Figs. 2d, 3a); null without gas.
    pub u_c_star_line: Option<f64>,
    /// Mean void fraction ε_c of the cluster cells and ε_b of the bulk cells beside the cluster
    /// over the window (solid fraction = 1 − ε); null without gas.
    pub eps_cluster: Option<f64>,
    /// Mean ε_b of the bulk cells beside the cluster over the window.
    pub eps_bulk: Option<f64>,
    /// The model's U_c* at the measured ε_b and ε_c instead of one ε for both (Eq. 3.3 before
    /// appendix A equates them; `granbub_model::gas_shift::solve_contrast`): how much of the
    /// difference to the simulated U_c* the packing contrast explains.
    pub u_c_star_model_measured_eps: Option<f64>,
    /// The model's neutral buoyancy limit at the measured U_c* (`u_c_star_line`) instead of the
    /// model's own (App. B Eqs. B.5-B.7 at the case's model inputs,
    /// `ModelInputs::delta_rho_nb_at_u_c`): by the paper's criterion the cluster rises where
    /// Δρ* is below it and sinks where above, so this tests the criterion on the simulation's own
    /// gas shift.
    pub drho_nb_at_u_c_line: Option<f64>,
    /// The cluster's fluidization number under the simulation's own physics:
    /// u_c / U_mf,c with u_c = U `u_c_star_line` and U_mf,c the homogeneous minimum fluidization
    /// velocity of the cluster's particles under the case's drag law at the measured
    /// `eps_cluster` ([`cluster_fluidization_number`]); the paper's criterion has the cluster
    /// rise where this exceeds 1.
    pub u_c_over_u_mf_c: Option<f64>,
    /// Centroid rise speed over the whole run (least-squares slope of ȳ(t)) \[m/s\] and in W_c/s.
    pub rise_speed: Option<f64>,
    /// The rise speed in W_c/s.
    pub rise_speed_w_c_per_s: Option<f64>,
    /// The quantities the classifier decided on (null with fewer frames than it needs).
    pub observables: Option<Observables>,
}

impl Default for Measurements {
    /// The values of the fields an older summary.json lacks.
    fn default() -> Self {
        Measurements {
            gas_window: [f64::NAN; 2],
            gas_window_periods: f64::NAN,
            gas_window_frames: 0,
            gas_window_complete: true,
            u_c_star_line: None,
            eps_cluster: None,
            eps_bulk: None,
            u_c_star_model_measured_eps: None,
            drho_nb_at_u_c_line: None,
            u_c_over_u_mf_c: None,
            rise_speed: None,
            rise_speed_w_c_per_s: None,
            observables: None,
        }
    }
}

fn window_mean(
    frames: &[FrameMetrics],
    w: (f64, f64),
    x: impl Fn(&FrameMetrics) -> f64,
) -> Option<f64> {
    let v: Vec<f64> = frames
        .iter()
        .filter(|f| in_window(f.time, w))
        .map(x)
        .filter(|v| v.is_finite())
        .collect();
    (!v.is_empty()).then(|| v.iter().sum::<f64>() / v.len() as f64)
}

/// The direction the paper's criterion gives a cluster of relative density `drho_star` against
/// the neutral buoyancy limit `drho_nb` (section 4): "rise" below it, "sink" at or above it.
pub fn criterion_direction(drho_star: f64, drho_nb: f64) -> &'static str {
    if drho_star < drho_nb {
        "rise"
    } else {
        "sink"
    }
}

/// u_c / U_mf,c: the gas speed through the cluster, U × `u_c_star_line`, over the homogeneous
/// minimum fluidization velocity of its particles at the void fraction `eps_cluster` under the
/// case's drag law ([`Case::u_mf_cluster_drag`]). None without a measured gas shift or with a
/// void fraction outside (0, 1).
pub fn cluster_fluidization_number(
    case: &Case,
    u_c_star_line: Option<f64>,
    eps_cluster: Option<f64>,
) -> Option<f64> {
    let (u, eps) = (u_c_star_line?, eps_cluster?);
    (u.is_finite() && eps > 0.0 && eps < 1.0)
        .then(|| case.gas.inlet_velocity * u / case.u_mf_cluster_drag(eps))
}

/// U U*/U_mf,b(ε) of gas cells of the bulk under the case's drag law: above 1 the bulk there is
/// fluidized, below 1 it holds what rests on it (None without a finite U* or with ε outside
/// (0, 1)).
pub fn bulk_fluidization_number(case: &Case, u_star: f64, eps: f64) -> Option<f64> {
    (u_star.is_finite() && eps > 0.0 && eps < 1.0)
        .then(|| case.gas.inlet_velocity * u_star / case.u_mf_drag(eps))
}

/// `gas_parts.csv`: per frame the time, U* and ε of the leading part's cells with their
/// fluidization number u/U_mf,c ([`cluster_fluidization_number`]), and U* and ε of the bulk
/// cells beneath the cluster with theirs ([`bulk_fluidization_number`]); NaN where a part has no
/// cells (pandas reads it as missing).
pub fn parts_csv(parts: &[crate::analysis::PartsFrame], case: &Case) -> String {
    let mut s = String::from(
        "time,u_star_lead,eps_lead,u_over_umf_lead,u_star_below,eps_below,u_over_umf_below\n",
    );
    let finite = |x: f64| x.is_finite().then_some(x);
    for p in parts {
        let lead = cluster_fluidization_number(case, finite(p.u_lead_star), finite(p.eps_lead));
        let below = bulk_fluidization_number(case, p.u_below_star, p.eps_below);
        let row = [
            p.time,
            p.u_lead_star,
            p.eps_lead,
            lead.unwrap_or(f64::NAN),
            p.u_below_star,
            p.eps_below,
            below.unwrap_or(f64::NAN),
        ];
        let cells: Vec<String> = row.iter().map(|v| format!("{v:.6e}")).collect();
        s.push_str(&cells.join(","));
        s.push('\n');
    }
    s
}

fn yes() -> bool {
    true
}

/// The measurements of a metric history.
pub fn measure(frames: &[FrameMetrics], case: &Case) -> Measurements {
    let end = frames.last().map_or(0.0, |f| f.time);
    let (w, complete) = covered_window(case, end);
    let f = case.vibration.frequency;
    let periods = if case.vibration.amplitude > 0.0 && f > 0.0 {
        ((w.1 - w.0) * f).round()
    } else {
        0.0
    };
    let n = frames.len() as f64;
    let slope = (frames.len() >= 2).then(|| {
        let tm = frames.iter().map(|f| f.time).sum::<f64>() / n;
        let ym = frames.iter().map(|f| f.centroid_y).sum::<f64>() / n;
        let (mut a, mut b) = (0.0, 0.0);
        for f in frames {
            a += (f.time - tm) * (f.centroid_y - ym);
            b += (f.time - tm) * (f.time - tm);
        }
        a / b.max(1e-300)
    });
    let eps_cluster = window_mean(frames, w, |f| f.eps_cluster);
    let eps_bulk = window_mean(frames, w, |f| f.eps_bulk);
    let contrast = eps_bulk.zip(eps_cluster).and_then(|(eb, ec)| {
        granbub_model::gas_shift::try_solve_contrast(
            case.d_star(),
            case.w_star(),
            case.model.re_b,
            eb,
            ec,
        )
        .ok()
        .map(|g| g.u_c_star)
    });
    let u_c_star_line = window_mean(frames, w, |f| f.u_c_star_line);
    let drho_nb_at_u_c_line = u_c_star_line.and_then(|u| {
        case.model_inputs()
            .and_then(|m| m.delta_rho_nb_at_u_c(case.d_star(), u))
            .ok()
    });
    let u_c_over_u_mf_c = cluster_fluidization_number(case, u_c_star_line, eps_cluster);
    Measurements {
        gas_window: [w.0, w.1],
        gas_window_periods: periods,
        gas_window_frames: frames.iter().filter(|f| in_window(f.time, w)).count(),
        gas_window_complete: complete,
        u_c_star_line,
        eps_cluster,
        eps_bulk,
        u_c_star_model_measured_eps: contrast,
        drho_nb_at_u_c_line,
        u_c_over_u_mf_c,
        rise_speed: slope,
        rise_speed_w_c_per_s: slope.map(|s| s / case.cluster.width),
        observables: (frames.len() >= MIN_FRAMES)
            .then(|| Observables::of(frames, case.cluster.width)),
    }
}

/// Mean volume-mean U_c* over the frames of the gas-shift window ([`gas_shift_window`]).
pub fn u_c_star_volume(frames: &[FrameMetrics], case: &Case) -> Option<f64> {
    let end = frames.last().map_or(0.0, |f| f.time);
    window_mean(frames, covered_window(case, end).0, |f| f.u_c_star)
}

/// Classifies and measures the metric frames of a run of `case` that ended with `stop`.
pub fn analyze_frames(case: &Case, frames: &[FrameMetrics], stop: StopReason) -> RunAnalysis {
    let d = case.derived();
    RunAnalysis {
        case: case.name.clone(),
        frames: frames.len(),
        d_star: d.d_star,
        drho_star: d.drho_star,
        w_star: d.w_star,
        u_c_star_sim: u_c_star_volume(frames, case),
        u_c_star_model: d.u_c_star_model,
        analytic_regime: d.analytic_regime.clone(),
        measured: measure(frames, case),
        last: frames.last().copied(),
        verdict: classify(frames, case.cluster.width, stop),
    }
}

/// The summary of a finished run folder as the current rules read it: its summary.json, with the
/// verdict (regime, confidence, reason) and the measurements (the one gas window of every run,
/// the end state over the last periods) recomputed from its cluster.csv and case.toml
/// ([`analyze_dir`]) where those agree with the summary. The file itself is not changed; the
/// tables of `granbub reproduce` and `sweep collect` are drawn from this, so that every point of a
/// table is read by one rule and one window, whenever it ran.
pub fn read_current(run_dir: &Path) -> Result<ReadSummary, String> {
    let mut r = Summary::read(&run_dir.join(SUMMARY_JSON))?;
    if let Ok(a) = analyze_with_summary(run_dir, Some(&r.summary)) {
        r.summary.regime = a.verdict.name().to_string();
        r.summary.confidence = a.verdict.confidence.to_string();
        r.summary.reason = a.verdict.reason;
        // the run's own measurements at full precision where its window is today's; else
        // today's window over cluster.csv (7 significant digits)
        let same_window = r
            .summary
            .measured
            .gas_window
            .iter()
            .zip(&a.measured.gas_window)
            .all(|(x, y)| (x - y).abs() < 1e-6);
        if same_window {
            // the end state by today's rule, the displacements at the run's full precision
            if let (Some(o), Some(n)) = (
                r.summary.measured.observables.as_mut(),
                a.measured.observables,
            ) {
                o.take_end_state(&n);
            }
        } else {
            r.summary.measured = a.measured;
            r.summary.u_c_star_sim = a.u_c_star_sim;
        }
    }
    Ok(r)
}

/// Re-analyses a run folder: reads `case.toml`, `cluster.csv` and the stop reason of
/// `summary.json` (end time if absent) and classifies; writes nothing (summary.json stays the
/// run's own, at full precision). Refuses a cluster.csv whose frame count, or a case.toml whose
/// d* or Δρ*, disagree with summary.json.
pub fn analyze_dir(dir: &Path) -> Result<RunAnalysis, String> {
    let summary = Summary::read(&dir.join(SUMMARY_JSON))
        .ok()
        .map(|r| r.summary);
    analyze_with_summary(dir, summary.as_ref())
}

/// [`analyze_dir`] with the folder's summary.json already read (None: it has none).
fn analyze_with_summary(dir: &Path, summary: Option<&Summary>) -> Result<RunAnalysis, String> {
    let case_text = std::fs::read_to_string(dir.join(CASE_FILE))
        .map_err(|e| format!("{}: {e}", dir.join(CASE_FILE).display()))?;
    let case = Case::from_toml_str(&case_text, &[]).map_err(|e| format!("case.toml: {e}"))?;
    let csv = std::fs::read_to_string(dir.join(CLUSTER_CSV))
        .map_err(|e| format!("{}: {e}", dir.join(CLUSTER_CSV).display()))?;
    let frames = from_csv(&csv)?;
    let summary_path = dir.join(SUMMARY_JSON);
    if let Some(s) = summary {
        // the three files are one run's: refuse a truncated cluster.csv or an edited case.toml
        if s.frames != frames.len() {
            return Err(format!(
                "{}: holds {} frames, but {} says the run wrote {}: cluster.csv was truncated or replaced (run the case again with `granbub run --force` to write it anew)",
                dir.join(CLUSTER_CSV).display(),
                frames.len(),
                summary_path.display(),
                s.frames
            ));
        }
        let same = |a: f64, b: f64| (a - b).abs() <= 1e-9 * a.abs().max(b.abs()).max(1e-300);
        if !same(s.d_star, case.d_star()) || !same(s.drho_star, case.drho_star()) {
            return Err(format!(
                "{}: d* = {}, Δρ* = {}, but {} says the run had d* = {}, Δρ* = {}: case.toml was edited after the run (restore it, or run the new case with `granbub run`)",
                dir.join(CASE_FILE).display(),
                case.d_star(),
                case.drho_star(),
                summary_path.display(),
                s.d_star,
                s.drho_star
            ));
        }
    }
    let stop = summary
        .as_ref()
        .map_or(StopReason::EndTime, |s| s.stop_reason);
    Ok(analyze_frames(&case, &frames, stop))
}

/// One shipped run read again by the current rules: its folder (relative), the verdict its
/// summary.json holds (the rules of the day it ran: the last frame's end state), and the
/// verdict of the current rules on its cluster.csv.
#[derive(Debug, Clone, PartialEq)]
pub struct Reread {
    /// The point folder, relative to the root given.
    pub point: String,
    /// `regime (confidence)` as shipped.
    pub shipped: String,
    /// `regime (confidence)` by the current rules.
    pub now: String,
}

/// Re-reads every exported run under `root` (`*/points/*/` with case.toml, summary.json and
/// cluster.csv: `docs/reproduction`), sorted by folder.
pub fn reread_exports(root: &std::path::Path) -> Vec<Reread> {
    let mut out = Vec::new();
    let Ok(figs) = std::fs::read_dir(root) else {
        return out;
    };
    let mut figs: Vec<_> = figs.flatten().map(|e| e.path()).collect();
    figs.sort();
    for fig in figs {
        let Ok(points) = std::fs::read_dir(fig.join("points")) else {
            continue;
        };
        let mut points: Vec<_> = points.flatten().map(|e| e.path()).collect();
        points.sort();
        for p in points {
            // a point whose files disagree with each other is left out, as analyze refuses it
            let Ok(s) = Summary::read(&p.join(SUMMARY_JSON)) else {
                continue;
            };
            let Ok(a) = analyze_with_summary(&p, Some(&s.summary)) else {
                continue;
            };
            let rel = p.strip_prefix(root).unwrap_or(&p).display().to_string();
            out.push(Reread {
                point: rel,
                shipped: format!("{} ({})", s.summary.regime, s.summary.confidence),
                now: format!("{} ({})", a.verdict.name(), a.verdict.confidence),
            });
        }
    }
    out
}

/// [`reread_exports`] as a Markdown table.
pub fn reread_table(rows: &[Reread]) -> String {
    let mut t = String::from("| point | verdict shipped (last frame) | verdict now (last two periods) | changed |\n|---|---|---|---|\n");
    for r in rows {
        t.push_str(&format!(
            "| {} | {} | {} | {} |\n",
            r.point,
            r.shipped,
            r.now,
            if r.shipped == r.now { "" } else { "**yes**" }
        ));
    }
    t
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn summary_reads_back_what_a_run_writes() {
        let mut s = Summary {
            case: "tiny".into(),
            regime: "rising_bubble".into(),
            d_star: 1.75,
            drho_star: 0.5,
            w_star: 1.0 / 3.0,
            u_c_star_sim: Some(1.0),
            u_over_umf_drag: f64::NAN,
            stop_reason: StopReason::ReachedSurface,
            frames: 201,
            ..Default::default()
        };
        s.measured.gas_window = [0.05, 1.95];
        s.prepare.cache_key = "e84ec436cf5b1dd3".into();
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join(SUMMARY_JSON);
        let json = serde_json::to_string_pretty(&s).unwrap();
        write_text(&p, &json).unwrap();
        let r = Summary::read(&p).unwrap();
        assert!(r.lacks.is_empty());
        // NaN is written as null and reads back as NaN; the rest is the same
        assert!(r.summary.u_over_umf_drag.is_nan());
        assert_eq!(serde_json::to_string_pretty(&r.summary).unwrap(), json);
        assert_eq!(r.summary.stop_reason, StopReason::ReachedSurface);
    }

    #[test]
    fn a_run_ended_short_only_at_its_own_end_time_and_beyond_the_tolerance() {
        let at = |stop_reason, simulated_time| Summary {
            stop_reason,
            simulated_time,
            ..Default::default()
        };
        assert!(at(StopReason::EndTime, 2.5).ended_short_of(8.0));
        assert!(!at(StopReason::EndTime, 2.5).ended_short_of(2.5 + 0.5 * END_TIME_TOLERANCE));
        assert!(!at(StopReason::EndTime, 8.0).ended_short_of(8.0));
        for stop in [
            StopReason::Decided,
            StopReason::ReachedSurface,
            StopReason::ReachedBottom,
        ] {
            assert!(!at(stop, 1.1).ended_short_of(8.0), "{stop:?}");
        }
    }

    #[test]
    fn a_table_reads_back_its_full_rows_only() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join(PROFILE_CSV);
        assert_eq!(read_table::<3>(&p), None, "no file");
        write_text(&p, "x,u_star,cluster_share\n").unwrap();
        assert_eq!(read_table::<3>(&p), None, "header only");
        write_text(
            &p,
            "x,u_star,cluster_share\n1.5e-3,1.25e0,0\n2.5e-3,nope,1\n3.5e-3,1.0\n4.5e-3,0.5,1,7\n5.5e-3,x,0.5,1,7\n",
        )
        .unwrap();
        assert_eq!(read_table::<3>(&p), Some(vec![[1.5e-3, 1.25, 0.0]]));
        assert_eq!(read_table::<4>(&p), Some(vec![[4.5e-3, 0.5, 1.0, 7.0]]));
    }

    #[test]
    fn an_older_summary_reads_with_defaults_and_names_what_it_lacks() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join(SUMMARY_JSON);
        write_text(
            &p,
            r#"{"d_star": 1.5, "drho_star": 1.5, "wall_seconds": null}"#,
        )
        .unwrap();
        let r = Summary::read(&p).unwrap();
        assert_eq!(r.lacks, ["regime", "w_star"]);
        assert_eq!(r.summary.d_star, 1.5);
        assert!(r.summary.w_star.is_nan() && r.summary.wall_seconds.is_nan());
        assert!(r.summary.gas && r.summary.regime.is_empty());
        assert_eq!(r.summary.stop_reason, StopReason::EndTime);
        assert!(r.summary.measured.observables.is_none());
        // not JSON, or a field of the wrong type: an error
        write_text(&p, r#"{"regime": "#).unwrap();
        assert!(Summary::read(&p).is_err());
        write_text(&p, r#"{"regime": 5}"#).unwrap();
        assert!(Summary::read(&p).is_err());
    }
}
