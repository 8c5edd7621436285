//! The run loop: the prepared bed with the box vibrating (box frame, g_eff(t)) and the gas of
//! `granbub-cfd` coupled every N DEM steps (cfdemCoupling model A); cluster metrics every
//! `output.metrics_interval`, VTK frames every `output.vtk_interval`, strip snapshots every
//! `output.strip_interval`; stops at `time.end_time`, or when the cluster centroid comes within
//! `stop.surface_distance` W_c of the bed surface, or its 5 % height quantile within
//! `stop.bottom_distance` d_c of the bottom (after `stop.min_time`).
//!
//! With `gas.enabled = false` the DEM runs alone with the drag left at zero; summary.json then
//! says `"gas": false`.

use crate::analysis::{cluster_metrics, to_csv, FrameMetrics};
use crate::case::Case;
use crate::classifier::{classify, StopReason};
use crate::output::{self, Snapshot, Summary};
use crate::prepare::{self, CLUSTER};
use granbub_cfd::coupling::{CfdDem, CouplingConfig};
use granbub_cfd::Gas;
use granbub_dem::bed::packed_height;
use granbub_dem::container::{Vibration, VibrationFrame};
use granbub_dem::io::vtk::{write_vtu, PvdCollection};
use granbub_dem::system::DemSystem;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// A run failure.
#[derive(Debug, thiserror::Error)]
pub enum SimError {
    /// Bad input (the out folder, the case).
    #[error("{0}")]
    Input(String),
    #[error("DEM: {0}")]
    Dem(#[from] granbub_dem::DemError),
    #[error("gas: {0}")]
    Cfd(#[from] granbub_cfd::CfdError),
    #[error("{0}")]
    Io(String),
}

fn io_err(path: &Path, e: std::io::Error) -> SimError {
    SimError::Io(format!("{}: {e}", path.display()))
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
}

/// Refuses an out folder that holds another run (a case.toml or summary.json) unless `force`.
pub fn check_out_dir(out: &Path, force: bool) -> Result<(), SimError> {
    let holds_run = [output::CASE_FILE, output::SUMMARY_JSON, output::CLUSTER_CSV]
        .iter()
        .any(|f| out.join(f).exists());
    if holds_run && !force {
        return Err(SimError::Input(format!(
            "--out {}: holds another run (case.toml/summary.json); choose another folder or pass --force",
            out.display()
        )));
    }
    Ok(())
}

enum Engine {
    Coupled(Box<CfdDem>),
    DemOnly(Box<DemSystem>, u64),
}

impl Engine {
    fn dem(&self) -> &DemSystem {
        match self {
            Engine::Coupled(c) => &c.dem,
            Engine::DemOnly(d, _) => d,
        }
    }
    fn advance(&mut self) -> Result<u64, SimError> {
        match self {
            Engine::Coupled(c) => {
                c.step()?;
                Ok(c.config.dem_steps_per_gas_step)
            }
            Engine::DemOnly(d, n) => {
                d.run(*n)?;
                Ok(*n)
            }
        }
    }
}

/// Gas cells inside the cluster: cells whose solid (by particle centre) is ≥ 50 % cluster and
/// whose solid fraction is ≥ 0.2. Returns (mean U* over them, U* profile along x through the
/// cluster centroid row averaged over depth, cluster share per column on that row).
fn gas_in_cluster(c: &CfdDem, centroid_y: f64) -> (f64, Vec<f64>, Vec<f64>) {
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
    let (mut sum, mut cnt) = (0.0, 0usize);
    for cell in 0..n {
        if solid[cell] > 0.2 * vol && clus[cell] >= 0.5 * solid[cell] {
            sum += ustar[cell];
            cnt += 1;
        }
    }
    let j = (((centroid_y - g.origin[1]) / g.h).floor().max(0.0) as usize).min(g.n[1] - 1);
    let mut prof = vec![0.0; g.n[0]];
    let mut share = vec![0.0; g.n[0]];
    for i in 0..g.n[0] {
        let (mut s, mut sc, mut ss) = (0.0, 0.0, 0.0);
        for k in 0..g.n[2] {
            let cell = g.cell(i, j, k);
            s += ustar[cell];
            sc += clus[cell];
            ss += solid[cell];
        }
        prof[i] = s / g.n[2] as f64;
        share[i] = if ss > 0.0 { sc / ss } else { 0.0 };
    }
    (
        if cnt > 0 { sum / cnt as f64 } else { f64::NAN },
        prof,
        share,
    )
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
    check_out_dir(&out, opts.force)?;
    std::fs::create_dir_all(out.join(output::VTK_DIR)).map_err(|e| io_err(&out, e))?;
    std::fs::create_dir_all(out.join(output::STRIP_DIR)).map_err(|e| io_err(&out, e))?;
    for stale in [
        output::SUMMARY_JSON,
        output::CLUSTER_CSV,
        output::PROFILE_CSV,
    ] {
        let _ = std::fs::remove_file(out.join(stale));
    }
    output::write_text(&out.join(output::CASE_FILE), &case.to_toml())
        .map_err(|e| io_err(&out, e))?;
    let wall0 = Instant::now();
    let (prepared, prep) = prepare::prepare(case, &opts.cache_dir, opts.threads, opts.log)?;
    // A fresh system (t = 0) with the vibration in the box frame.
    let mut dem = DemSystem::new(
        prepared.particles,
        prepared.materials,
        prepared.container,
        prepare::dem_config(case, case.dt(), opts.threads),
    )?;
    if case.vibration.amplitude > 0.0 && case.vibration.frequency > 0.0 {
        dem.container.vibration = Some(Vibration {
            amplitude: case.vibration.amplitude,
            frequency: case.vibration.frequency,
        });
        dem.container.frame = VibrationFrame::Box;
    }
    let n_steps = case.gas.dem_steps_per_gas_step;
    let mut engine = if case.gas.enabled {
        let cfg = CouplingConfig {
            gas: Gas {
                density: case.gas.density,
                viscosity: case.gas.viscosity,
            },
            inlet_velocity: case.gas.inlet_velocity,
            cell_size: case.gas.cell_size,
            dem_steps_per_gas_step: n_steps,
            ..Default::default()
        };
        Engine::Coupled(Box::new(CfdDem::new(dem, cfg)?))
    } else {
        Engine::DemOnly(Box::new(dem), n_steps)
    };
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
    let mut pvd = PvdCollection::create(out.join(output::VTK_DIR).join(output::PVD_FILE))
        .map_err(|e| io_err(&out, e))?;
    let mut frames: Vec<FrameMetrics> = Vec::new();
    let mut profile_sum: Vec<f64> = Vec::new();
    let mut share_sum: Vec<f64> = Vec::new();
    let mut profile_frames = 0usize;
    let mut map_sum: Vec<[f64; 2]> = Vec::new();
    let (mut vtk_index, mut strip_index) = (0usize, 0usize);
    let (mut next_metrics, mut next_vtk, mut next_strip) = (0.0f64, 0.0f64, 0.0f64);
    let (t_first0, t_first) = output::first_part(case.time.end_time);
    let mut stop = StopReason::EndTime;
    let run0 = Instant::now();
    let mut steps_done = 0u64;
    let eps = 1e-9;
    loop {
        let t = engine.dem().time();
        if t + eps >= next_metrics {
            let d = engine.dem();
            let p = &d.particles;
            let mut m = cluster_metrics(t, &p.position, &p.radius, &p.phase, Some(&p.velocity));
            m.bed_surface = packed_height(p, &d.container).0;
            if let Engine::Coupled(c) = &engine {
                let (u, prof, share) = gas_in_cluster(c, m.centroid_y);
                m.u_c_star = u;
                if t >= t_first0 - eps && t <= t_first + eps {
                    if profile_sum.is_empty() {
                        profile_sum = vec![0.0; prof.len()];
                        share_sum = vec![0.0; prof.len()];
                    }
                    for i in 0..prof.len() {
                        profile_sum[i] += prof[i];
                        share_sum[i] += share[i];
                    }
                    profile_frames += 1;
                    let gm = gas_map(c);
                    if map_sum.is_empty() {
                        map_sum = vec![[0.0; 2]; gm.len()];
                    }
                    for (a, b) in map_sum.iter_mut().zip(&gm) {
                        a[0] += b[0];
                        a[1] += b[1];
                    }
                }
            }
            frames.push(m);
            next_metrics += case.output.metrics_interval;
            let wall = run0.elapsed().as_secs_f64().max(1e-9);
            let rate = (steps_done as f64 * n as f64) / wall;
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
        }
        let done = stop != StopReason::EndTime || t + eps >= case.time.end_time;
        if case.output.vtk_interval > 0.0 && (t + eps >= next_vtk || done) {
            write_vtk(&engine, &out, &mut pvd, vtk_index)?;
            vtk_index += 1;
            next_vtk += case.output.vtk_interval;
        }
        if t + eps >= next_strip || done {
            let s = snapshot(engine.dem(), case.geometry.width, t);
            let path = out
                .join(output::STRIP_DIR)
                .join(format!("strip_{strip_index:03}.bin"));
            output::write_snapshot(&path, &s).map_err(|e| io_err(&path, e))?;
            strip_index += 1;
            next_strip += case.output.strip_interval;
        }
        if done {
            break;
        }
        steps_done += engine.advance()?;
    }
    let sim_time = engine.dem().time();
    let wall_run = run0.elapsed().as_secs_f64();
    (opts.log)(&format!(
        "run ended at t = {sim_time:.4} s ({stop:?}): {steps_done} steps in {wall_run:.1} s, {:.3e} particle-steps/s",
        steps_done as f64 * n as f64 / wall_run.max(1e-9)
    ));
    output::write_text(&out.join(output::CLUSTER_CSV), &to_csv(&frames))
        .map_err(|e| io_err(&out, e))?;
    if profile_frames > 0 {
        let h = case.gas.cell_size;
        let mut s = String::from("x,u_star,cluster_share\n");
        for i in 0..profile_sum.len() {
            s.push_str(&format!(
                "{:.6e},{:.6e},{:.6e}\n",
                (i as f64 + 0.5) * h,
                profile_sum[i] / profile_frames as f64,
                share_sum[i] / profile_frames as f64
            ));
        }
        output::write_text(&out.join(output::PROFILE_CSV), &s).map_err(|e| io_err(&out, e))?;
        let nx = profile_sum.len();
        let mut s = String::from("x,y,ux_star,uy_star\n");
        for (c, v) in map_sum.iter().enumerate() {
            let (i, j) = (c % nx, c / nx);
            s.push_str(&format!(
                "{:.6e},{:.6e},{:.6e},{:.6e}\n",
                (i as f64 + 0.5) * h,
                (j as f64 + 0.5) * h,
                v[0] / profile_frames as f64,
                v[1] / profile_frames as f64
            ));
        }
        output::write_text(&out.join(output::GAS_MAP_CSV), &s).map_err(|e| io_err(&out, e))?;
    }
    let verdict = classify(&frames, case.cluster.width, stop);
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
        u_c_star_sim: output::u_c_star_first_part(&frames, case.time.end_time),
        u_c_star_model: d.u_c_star_model,
        analytic_regime: d.analytic_regime,
        particles: n,
        particles_bulk: n - n_c,
        particles_cluster: n_c,
        dt: engine.dem().dt,
        simulated_time: sim_time,
        wall_seconds: wall0.elapsed().as_secs_f64(),
        particle_steps_per_second: steps_done as f64 * n as f64 / wall_run.max(1e-9),
        stop_reason: stop,
        frames: frames.len(),
        prepare: prep,
    };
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
