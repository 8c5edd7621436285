//! The observers of the run loop (in the manner of OpenFOAM's function objects or LAMMPS
//! fixes): the loop of [`crate::run`] only advances the [`Engine`] by coupling intervals and
//! calls, in list order, every [`Observer`]:
//! - [`Observer::at_frame`] at every metrics time (`output.metrics_interval`) with the [`Frame`]
//!   just measured;
//! - [`Observer::on_step`] once per coupling interval, before the engine advances (and once
//!   more at the end, with [`Cx::done`] set);
//! - [`Observer::finish`] once when the loop has ended (also after a blow-up or a signal).
//!
//! The observers of a run, in their order: [`ClusterMetrics`] (the metric frames, the progress
//! report, `cluster.csv`), [`GasProfiles`] (the gas-shift window sums, `gas_profile.csv`,
//! `gas_map.csv`), [`StopRules`] (bed surface, bottom, decided regime, signals), [`VtkOutput`],
//! [`TimeStrips`] and [`Checkpoints`]. Their state that a resume needs lives in the shared
//! [`LoopState`] (saved whole in each checkpoint), so a resumed run continues bit for bit.

use crate::analysis::{cluster_metrics, to_csv, FrameMetrics};
use crate::case::Case;
use crate::classifier::{self, Decision, StopReason};
use crate::engine::Engine;
use crate::error::{ckpt_err, io_err, Progress, SimError};
use crate::output::{self, Snapshot};
use crate::prepare::{PrepareReport, CLUSTER};
use crate::restart::{self, LoopState};
use granbub_cfd::coupling::CfdDem;
use granbub_dem::bed::packed_height;
use granbub_dem::io::vtk::{write_vtu, PvdCollection};
use granbub_dem::system::DemSystem;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

/// Round-off slack of the output times \[s\].
pub(crate) const EPS: f64 = 1e-9;

/// What the observers share: the case, the run folder, the loop state and the loop's flags.
pub(crate) struct Cx<'a> {
    /// The case being run.
    pub case: &'a Case,
    /// The run folder.
    pub out: &'a Path,
    /// The loop state (saved in the checkpoints).
    pub st: LoopState,
    /// Simulated time of the current pass \[s\].
    pub t: f64,
    /// Why the run stops (`EndTime` while it goes on to the end).
    pub stop: StopReason,
    /// Whether this pass is the last: a stop rule fired or the end time is reached.
    pub done: bool,
    /// Whether the run resumed from its final checkpoint to write its outputs only: that
    /// checkpoint was saved after the last pass's frames, strips and checkpoint, which are
    /// not written again.
    pub finishing: bool,
    /// The signal received (0: none), read once per pass.
    pub signal: i32,
    /// Start of this segment (preparation included).
    pub wall0: Instant,
    /// Start of this segment's time loop.
    pub run0: Instant,
    /// Steps done before this segment.
    pub steps_before: u64,
    /// The newest checkpoint written (or resumed from).
    pub last_checkpoint: Option<PathBuf>,
    /// Set by an observer that stops the run early with an error (a signal).
    pub interrupted: Option<SimError>,
    /// Wall seconds of this segment in the observers (frames, strips, VTK, checkpoints,
    /// progress), for the step profile.
    pub observer_seconds: f64,
    /// Wall seconds of this segment in the guards after each interval (finite, inside the box,
    /// gas mass).
    pub check_seconds: f64,
}

/// One hook set of the run loop; every hook does nothing unless implemented.
pub(crate) trait Observer {
    /// At a metrics time, with the frame just measured (already in `cx.st.frames` for the
    /// observers after [`ClusterMetrics`]).
    fn at_frame(&mut self, _cx: &mut Cx, _engine: &Engine, _frame: &Frame) -> Result<(), SimError> {
        Ok(())
    }
    /// Once per coupling interval, before the engine advances.
    fn on_step(&mut self, _cx: &mut Cx, _engine: &Engine) -> Result<(), SimError> {
        Ok(())
    }
    /// When the loop has ended; `ok` is false after a blow-up or a signal.
    fn finish(&mut self, _cx: &mut Cx, _engine: &Engine, _ok: bool) -> Result<(), SimError> {
        Ok(())
    }
}

/// The measurements of one metrics time: the cluster metrics and, with gas, the gas around the
/// cluster.
pub(crate) struct Frame {
    /// The cluster metrics (with the gas quantities filled in when the gas is coupled).
    pub metrics: FrameMetrics,
    /// The gas around the cluster (coupled runs).
    pub gas: Option<GasAroundCluster>,
}

impl Frame {
    /// Measures the engine's state at its current time; `frames` are the earlier frames (for
    /// the rise speed).
    pub fn measure(engine: &Engine, frames: &[FrameMetrics], case: &Case) -> Frame {
        let d = engine.dem();
        let p = &d.particles;
        let mut m = cluster_metrics(
            d.time(),
            &p.position,
            &p.radius,
            &p.phase,
            Some(&p.velocity),
        );
        m.bed_surface = packed_height(p, &d.container).0;
        m.rise_speed = rise_speed(frames, &m, case);
        let gas = match engine {
            Engine::Coupled(c) => {
                let gas = gas_around_cluster(c, &m, case.cluster.width);
                m.u_c_star = gas.u_c_star_volume;
                m.u_c_star_line = gas.u_c_star_line;
                m.eps_cluster = gas.eps_cluster;
                m.eps_bulk = gas.eps_bulk;
                Some(gas)
            }
            Engine::DemOnly(..) => None,
        };
        Frame { metrics: m, gas }
    }
}

/// The metric frames: records each frame (and, with gas, the gas of the cluster's parts),
/// reports the progress after it, writes `cluster.csv` and `gas_parts.csv` at the end (also
/// after a blow-up or a signal).
pub(crate) struct ClusterMetrics<'a> {
    /// Particles of the run.
    pub particles: usize,
    /// The progress report.
    pub progress: &'a mut dyn FnMut(&Progress),
}

impl Observer for ClusterMetrics<'_> {
    fn at_frame(&mut self, cx: &mut Cx, engine: &Engine, frame: &Frame) -> Result<(), SimError> {
        let m = frame.metrics;
        cx.st.frames.push(m);
        if let Some(g) = &frame.gas {
            cx.st.parts.push(crate::analysis::PartsFrame {
                time: m.time,
                u_lead_star: g.u_lead_star,
                eps_lead: g.eps_lead,
                u_below_star: g.u_below_star,
                eps_below: g.eps_below,
            });
        }
        cx.st.next_metrics += cx.case.output.metrics_interval;
        let n = self.particles as f64;
        let wall = cx.run0.elapsed().as_secs_f64().max(1e-9);
        let rate = ((cx.st.steps_done - cx.steps_before) as f64 * n) / wall;
        let remaining = (cx.case.time.end_time - cx.t).max(0.0) / engine.dem().dt * n;
        (self.progress)(&Progress {
            time: cx.t,
            end_time: cx.case.time.end_time,
            particle_steps_per_second: rate,
            eta_seconds: if rate > 0.0 {
                remaining / rate
            } else {
                f64::NAN
            },
            centroid_y: m.centroid_y,
            coherence: m.coherence,
        });
        Ok(())
    }

    fn finish(&mut self, cx: &mut Cx, engine: &Engine, _ok: bool) -> Result<(), SimError> {
        output::write_text(&cx.out.join(output::CLUSTER_CSV), &to_csv(&cx.st.frames))
            .map_err(|e| io_err(cx.out, e))?;
        if let Engine::Coupled(..) = engine {
            let csv = output::parts_csv(&cx.st.parts, cx.case);
            output::write_text(&cx.out.join(output::PARTS_CSV), &csv)
                .map_err(|e| io_err(cx.out, e))?;
        }
        Ok(())
    }
}

/// The gas profile through the cluster and the gas map, summed over the frames of the gas-shift
/// window ([`output::gas_shift_window`]); their means go to `gas_profile.csv` and
/// `gas_map.csv` at the end of a run that ended well.
pub(crate) struct GasProfiles {
    /// The gas-shift window \[t0, t1).
    pub window: (f64, f64),
}

impl Observer for GasProfiles {
    fn at_frame(&mut self, cx: &mut Cx, engine: &Engine, frame: &Frame) -> Result<(), SimError> {
        let (Engine::Coupled(c), Some(gas)) = (engine, &frame.gas) else {
            return Ok(());
        };
        if !output::in_window(cx.t, self.window) {
            return Ok(());
        }
        let st = &mut cx.st;
        let (prof, share) = (&gas.profile, &gas.share);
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
        Ok(())
    }

    fn finish(&mut self, cx: &mut Cx, _engine: &Engine, ok: bool) -> Result<(), SimError> {
        let st = &cx.st;
        if !ok || st.profile_frames == 0 {
            return Ok(());
        }
        let out = cx.out;
        let h = cx.case.gas.cell_size;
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
        output::write_text(&out.join(output::PROFILE_CSV), &s).map_err(|e| io_err(out, e))?;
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
        output::write_text(&out.join(output::GAS_MAP_CSV), &s).map_err(|e| io_err(out, e))
    }
}

/// The stop rules: after `stop.min_time`, the cluster centroid within `stop.surface_distance`
/// W_c of the bed surface or its 5 % height quantile within `stop.bottom_distance` d_c of the
/// bottom; the regime decided beyond doubt (`stop.when_decided`, [`classifier::decided`]);
/// and the signal flag, read once per coupling interval.
pub(crate) struct StopRules<'a> {
    /// The verdict on every prefix of the frame history.
    pub verdicts: Vec<Decision>,
    /// The signal flag (SIGINT, SIGTERM) set asynchronously.
    pub signal: Option<&'a AtomicUsize>,
}

impl Observer for StopRules<'_> {
    fn at_frame(&mut self, cx: &mut Cx, _engine: &Engine, frame: &Frame) -> Result<(), SimError> {
        let (case, m) = (cx.case, &frame.metrics);
        if cx.t >= case.stop.min_time {
            if case.stop.at_surface
                && m.centroid_y >= m.bed_surface - case.stop.surface_distance * case.cluster.width
            {
                cx.stop = StopReason::ReachedSurface;
            }
            if case.stop.at_bottom
                && m.y_bottom <= case.stop.bottom_distance * case.cluster_diameter()
            {
                cx.stop = StopReason::ReachedBottom;
            }
        }
        self.verdicts
            .push(classifier::decision(&cx.st.frames, case.cluster.width));
        if cx.stop == StopReason::EndTime
            && case.stop.when_decided
            && classifier::decided(
                &self.verdicts,
                case.stop.decided_after,
                case.stop.decided_hold,
                (case.d_star(), case.drho_star()),
            )
            .is_some()
        {
            cx.stop = StopReason::Decided;
        }
        Ok(())
    }

    fn on_step(&mut self, cx: &mut Cx, _engine: &Engine) -> Result<(), SimError> {
        cx.st.stopped_early = cx.stop.code();
        cx.signal = self.signal.map_or(0, |s| s.load(Ordering::SeqCst)) as i32;
        Ok(())
    }
}

/// The VTK series (`output.vtk_interval`; 0: none): particles, and the gas with gas, at every
/// interval and at the end.
pub(crate) struct VtkOutput {
    /// The ParaView collection of the series.
    pub pvd: PvdCollection,
}

impl Observer for VtkOutput {
    fn on_step(&mut self, cx: &mut Cx, engine: &Engine) -> Result<(), SimError> {
        let every = cx.case.output.vtk_interval;
        if every > 0.0 && !cx.finishing && (cx.t + EPS >= cx.st.next_vtk || cx.done) {
            write_vtk(engine, cx.out, &mut self.pvd, cx.st.vtk_index as usize)?;
            cx.st.vtk_index += 1;
            cx.st.next_vtk += every;
        }
        Ok(())
    }
}

/// The time-strip snapshots (`output.strip_interval`, and at the end): the particles of the
/// central cut-out ([`output::STRIP_FRACTION`] W) in `strip/strip_NNN.bin`.
pub(crate) struct TimeStrips;

impl Observer for TimeStrips {
    fn on_step(&mut self, cx: &mut Cx, engine: &Engine) -> Result<(), SimError> {
        if !cx.finishing && (cx.t + EPS >= cx.st.next_strip || cx.done) {
            let s = snapshot(engine.dem(), cx.case.geometry.width, cx.t);
            let path = cx
                .out
                .join(output::STRIP_DIR)
                .join(output::strip_file(cx.st.strip_index));
            output::write_snapshot(&path, &s).map_err(|e| io_err(&path, e))?;
            cx.st.strip_index += 1;
            cx.st.next_strip += cx.case.output.strip_interval;
        }
        Ok(())
    }
}

/// The checkpoints (`output.checkpoint_interval`; 0: none), at every interval, at the end and
/// on a signal; a signal before the end then stops the run with [`SimError::Interrupted`]. The
/// checkpoint counts the wall time of this segment into the earlier ones.
pub(crate) struct Checkpoints<'a> {
    /// The preparation report (saved with each checkpoint).
    pub prepare: &'a PrepareReport,
}

impl Observer for Checkpoints<'_> {
    fn on_step(&mut self, cx: &mut Cx, engine: &Engine) -> Result<(), SimError> {
        let ck = cx.case.output.checkpoint_interval;
        let due = ck > 0.0 && !cx.finishing && (cx.t + EPS >= cx.st.next_checkpoint || cx.done);
        if !due && cx.signal == 0 {
            return Ok(());
        }
        if due {
            while cx.st.next_checkpoint <= cx.t + EPS {
                cx.st.next_checkpoint += ck;
            }
        }
        let mut saved = cx.st.clone();
        saved.wall_before += cx.wall0.elapsed().as_secs_f64();
        saved.run_wall_before += cx.run0.elapsed().as_secs_f64();
        let path =
            restart::save(cx.out, cx.case, engine, &saved, self.prepare).map_err(ckpt_err)?;
        cx.last_checkpoint = Some(path.clone());
        if cx.signal != 0 && !cx.done {
            cx.interrupted = Some(SimError::Interrupted {
                signal: cx.signal,
                time: cx.t,
                step: engine.dem().step,
                checkpoint: path,
                dir: cx.out.to_path_buf(),
            });
        }
        Ok(())
    }
}

/// What the gas grid shows around the cluster at one frame.
pub(crate) struct GasAroundCluster {
    /// Mean U* over the cluster cells (volume mean).
    pub u_c_star_volume: f64,
    /// Mean U* over the cluster's cells of the centre line (Fig. 2d, 3a).
    pub u_c_star_line: f64,
    /// Mean ε of the cluster cells (ε_c).
    pub eps_cluster: f64,
    /// Mean U* over the cluster cells of the leading part: those holding the centre of one of
    /// the highest [`crate::analysis::LEAD_FRACTION`] of the cluster's particles (the part whose
    /// width is the lead width).
    pub u_lead_star: f64,
    /// Mean ε of those cells.
    pub eps_lead: f64,
    /// Mean U* over the bulk cells beneath the cluster: no cluster solid, solid ≥ 20 % of the
    /// cell, within the cluster's x-extent (5-95 %), in the rows from one W_c below its base
    /// (5 % height quantile) up to it (the bulk a stagnant cone rests on, the paper's section 5).
    pub u_below_star: f64,
    /// Mean ε of those cells.
    pub eps_below: f64,
    /// Mean ε of the bulk cells beside the cluster (ε_b).
    pub eps_bulk: f64,
    /// U* along x on the gas-cell row through the cluster centroid, averaged over depth.
    pub profile: Vec<f64>,
    /// Cluster share of the solid per column on that row.
    pub share: Vec<f64>,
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
    let cluster_y: Vec<f64> = (0..p.len())
        .filter(|&i| p.phase[i] == CLUSTER)
        .map(|i| p.position[i][1])
        .collect();
    let y_lead = crate::analysis::quantile(&cluster_y, 1.0 - crate::analysis::LEAD_FRACTION);
    let mut solid = vec![0.0; n];
    let mut clus = vec![0.0; n];
    let mut lead = vec![false; n];
    for i in 0..p.len() {
        let ijk = g.locate(p.position[i]);
        let cell = g.cell(ijk[0], ijk[1], ijk[2]);
        let v = granbub_dem::particles::sphere_volume(p.radius[i]);
        solid[cell] += v;
        if p.phase[i] == CLUSTER {
            clus[cell] += v;
            lead[cell] |= p.position[i][1] >= y_lead;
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
    let below: Vec<usize> = (0..n)
        .filter(|&cell| {
            let (i, j) = (cell % g.n[0], (cell / g.n[0]) % g.n[1]);
            let x = g.origin[0] + (i as f64 + 0.5) * g.h;
            let y = g.origin[1] + (j as f64 + 0.5) * g.h;
            clus[cell] == 0.0
                && solid[cell] > 0.2 * vol
                && (x - m.centroid_x).abs() <= 0.5 * m.extent_x
                && y < m.y_bottom
                && y >= m.y_bottom - w_c
        })
        .collect();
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
        u_lead_star: mean(
            cluster_cells
                .iter()
                .filter(|&&c| lead[c])
                .map(|&c| ustar[c]),
        ),
        eps_lead: mean(
            cluster_cells
                .iter()
                .filter(|&&cell| lead[cell])
                .map(|&cell| c.fields.eps[cell]),
        ),
        eps_bulk,
        u_below_star: mean(below.iter().map(|&cell| ustar[cell])),
        eps_below: mean(below.iter().map(|&cell| c.fields.eps[cell])),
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
            use granbub_cfd::output::{frame_file, PARTICLES_PART};
            let name = frame_file(PARTICLES_PART, index as u64);
            write_vtu(dir.join(&name), &pf, d.time()).map_err(|e| io_err(&dir, e))?;
            pvd.add(d.time(), &name, PARTICLES_PART)
                .map_err(|e| io_err(&dir, e))
        }
    }
}
