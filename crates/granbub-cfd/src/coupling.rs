//! CFD-DEM coupling (cfdemCoupling model A, docs/physics.md §4): one gas step every N DEM steps.
//!
//! Per coupling interval [t_n, t_n + Δt], Δt = N dt_DEM:
//! 1. the DEM runs N steps with the drag coefficient C_d, the interstitial gas velocity u_f and the
//!    external force −V_p ∇p set at t_n: it applies F_d = C_d (u_f − v_p) at every DEM step with the
//!    current particle velocity and accumulates the impulse I = Σ F_d dt;
//! 2. ε at t_n + Δt from the particle positions (divided or centre weights, floored);
//! 3. the gas step, with the drag implicit: the gas receives −Σ_j a_jf C_d,j (u_f^{n+1} − v̄_j) on
//!    face f, where v̄_j = u_f,j − I_j/(C_d,j Δt) is exactly the mean particle velocity the DEM used
//!    and a_jf the face weights (cell weights of the void fraction, split over the two faces of a
//!    cell); gathering u to the particles with the same weights makes the total exactly
//!    −Σ_j C_d,j (u_f,j^{n+1} − v̄_j) Δt;
//! 4. the difference to the DEM impulse, M_j = C_d,j (u_f,j^{n+1} − u_f,j^n) Δt (the particles saw
//!    the old gas velocity), is given to the particles as a constant external force M_j/Δt in the
//!    next interval. Thus Σ(impulse to particles) + Σ(impulse to gas) + (pending M) = 0 exactly
//!    (Newton's third law across the coupling, see [`MomentumLedger`]).
//!
//! Vibration: the DEM must run in the box frame (`VibrationFrame::Box`) and the gas uses the same
//! g_eff(t) (exact for a rigid box; the gas equations are then those of the box frame).

use crate::boundary::{is_unknown, Boundaries};
use crate::drag::{DragInput, DragModel};
use crate::error::CfdError;
use crate::fields::Fields;
use crate::grid::{Grid, DEFAULT_CELL_SIZE};
use crate::solver::{GasSolver, GasStepReport, SolverConfig};
use crate::void_fraction::{self, FloorReport, ParticleWeights, VoidFractionScheme};
use crate::Gas;
use granbub_dem::checkpoint::{CheckpointError, Decoder, Encoder};
use granbub_dem::container::VibrationFrame;
use granbub_dem::system::DemSystem;
use rayon::prelude::*;

/// Settings of a coupled run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CouplingConfig {
    /// Gas density and viscosity (paper: air).
    pub gas: Gas,
    /// Superficial inlet velocity U \[m/s\] (paper: 1.13).
    pub inlet_velocity: f64,
    /// Gas cell edge \[m\] (default 5 mm).
    pub cell_size: f64,
    /// DEM steps per gas step N (default 30: 30 × 1.7e-5 s ≈ 5e-4 s, cfdemCoupling's CFD step).
    pub dem_steps_per_gas_step: u64,
    /// Drag law (default Koch-Hill, as the paper).
    pub drag: DragModel,
    /// How particle volume is given to the cells (default "divided").
    pub void_fraction: VoidFractionScheme,
    /// Floor of ε (default 0.1).
    pub eps_floor: f64,
    /// More floored cells than this is an error (the packing is unphysical or the cells too small).
    pub max_floor_cells: usize,
    /// Apply the pressure-gradient force −V_p ∇p to the particles (model A; default true).
    pub pressure_force: bool,
    /// Gas solver settings; its `dt` is replaced by N dt_DEM.
    pub solver: SolverConfig,
    /// Frame in which the inlet velocity U is fixed.
    pub inlet_frame: InletFrame,
}

/// Where the gas inlet is fixed. The gas is solved in the vibrating box's frame (g_eff(t)).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum InletFrame {
    /// The inlet moves with the box: u = (0, U, 0) at the bottom in the box frame.
    #[default]
    Box,
    /// A static mesh with moving walls (cfdemCoupling's usual vibrated-bed set-up): the inlet
    /// blows U in the lab, so in the box frame it blows U − ẏ_box(t) (±A 2πf, 5.6 % of U in the
    /// paper), the "small fluctuations in the local gas velocity due to bed vibration".
    Lab,
}

impl Default for CouplingConfig {
    fn default() -> Self {
        CouplingConfig {
            gas: Gas::paper(),
            inlet_velocity: granbub_model::paper::INLET_VELOCITY,
            cell_size: DEFAULT_CELL_SIZE,
            dem_steps_per_gas_step: 30,
            drag: DragModel::KochHill,
            void_fraction: VoidFractionScheme::Divided,
            eps_floor: void_fraction::DEFAULT_FLOOR,
            max_floor_cells: 3,
            pressure_force: true,
            solver: SolverConfig::default(),
            inlet_frame: InletFrame::Box,
        }
    }
}

/// Cumulative drag impulse exchanged \[N s\] per component.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct MomentumLedger {
    /// Given to the particles: DEM drag impulses plus the correction forces × Δt.
    pub to_particles: [f64; 3],
    /// Received by the gas equations.
    pub to_gas: [f64; 3],
    /// Correction still to be given to the particles in the next interval.
    pub pending: [f64; 3],
}

impl MomentumLedger {
    /// |to_particles + to_gas + pending| / max |to_particles| (zero if nothing was exchanged).
    pub fn relative_imbalance(&self) -> f64 {
        let mut num = 0.0f64;
        let mut den = 0.0f64;
        for d in 0..3 {
            num = num.max((self.to_particles[d] + self.to_gas[d] + self.pending[d]).abs());
            den = den
                .max(self.to_particles[d].abs())
                .max(self.to_gas[d].abs());
        }
        if den == 0.0 {
            0.0
        } else {
            num / den
        }
    }
}

/// What one coupling interval did.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct CouplingReport {
    /// What the gas step did (fluxes, mass error, CG iterations, Courant number).
    pub gas: GasStepReport,
    /// What the void-fraction floor dropped.
    pub floor: FloorReport,
    /// Time at the end of the interval \[s\].
    pub time: f64,
}

/// Wall seconds of the coupling's tasks in [`CfdDem::step`], for the profile of a run
/// (summary.json `step_profile`); not part of the state.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct CouplingPhaseSeconds {
    /// The particles' mean velocity over the interval and the exchange coefficients K_sl on
    /// cells and faces.
    pub exchange: f64,
    /// The particle volume spread onto the cells (ε) and the faces' solid shares.
    pub void_fraction: f64,
    /// The gas step: momentum predictor and the pressure solve.
    pub gas_solve: f64,
    /// Each particle's drag coefficient, gas velocity and pressure-gradient force.
    pub particle_update: f64,
    /// Threads the last interval's coupling tasks ran on (the DEM's pool).
    pub threads: usize,
}

/// A coupled CFD-DEM system.
pub struct CfdDem {
    /// The particles (in the box frame).
    pub dem: DemSystem,
    /// The gas grid covering the box.
    pub grid: Grid,
    /// The gas fields.
    pub fields: Fields,
    /// The gas solver and its boundaries.
    pub solver: GasSolver,
    /// The coupling settings.
    pub config: CouplingConfig,
    /// Drag impulse exchanged so far (particles, gas, pending correction).
    pub ledger: MomentumLedger,
    /// Report of the last interval.
    pub last: CouplingReport,
    /// Time of the gas \[s\] (equals the DEM time unless particles are held fixed).
    pub time: f64,
    /// Wall-clock seconds spent in the DEM steps and in the coupling work (void fraction, gas
    /// step, exchange, particle update) by [`CfdDem::step`], for the benchmark: the DEM part.
    pub wall_dem: f64,
    /// The coupling part of that wall-clock time \[s\].
    pub wall_coupling: f64,
    /// The coupling part split by task (a profile, not state).
    pub phase_seconds: CouplingPhaseSeconds,
    weights: ParticleWeights,
    /// Per cell and component: the (up to two) faces that receive the cell's share and their
    /// fractions (see [`CfdDem::cell_faces`]).
    shares: Vec<[[(u32, f64); 2]; 3]>,
    correction: Vec<[f64; 3]>,
    correction_total: [f64; 3],
}

impl CfdDem {
    /// Couples a DEM system to a gas grid covering its container; sets the initial gas (plug flow,
    /// hydrostatic pressure) and the particles' drag and pressure forces.
    pub fn new(dem: DemSystem, config: CouplingConfig) -> Result<Self, CfdError> {
        if config.dem_steps_per_gas_step == 0 {
            return Err(CfdError::invalid(
                "DEM steps per gas step",
                0,
                "must be >= 1",
            ));
        }
        if !(config.eps_floor > 0.0 && config.eps_floor < 1.0) {
            return Err(CfdError::invalid(
                "ε floor",
                config.eps_floor,
                "must be in (0, 1)",
            ));
        }
        if dem.container.vibration.is_some() && dem.container.frame != VibrationFrame::Box {
            return Err(CfdError::invalid(
                "vibration frame",
                "Lab",
                "the coupled gas is solved in the box frame: use VibrationFrame::Box (exact for a rigid box)",
            ));
        }
        let grid = Grid::covering(&dem.container, config.cell_size)?;
        let d_max = 2.0 * dem.particles.max_radius();
        if d_max > grid.h {
            return Err(CfdError::invalid(
                "cell size",
                format!("{} m", grid.h),
                &format!(
                    "must be at least the largest particle diameter {d_max} m (unresolved CFD-DEM averages over several particles per cell)"
                ),
            ));
        }
        let mut sc = config.solver;
        sc.dt = config.dem_steps_per_gas_step as f64 * dem.dt;
        let solver = GasSolver::new(
            config.gas,
            Boundaries::table2(config.inlet_velocity, config.gas.density),
            sc,
        )?;
        let mut s = CfdDem {
            fields: Fields::new(&grid),
            grid,
            solver,
            config,
            ledger: MomentumLedger::default(),
            last: CouplingReport::default(),
            time: dem.time(),
            wall_dem: 0.0,
            wall_coupling: 0.0,
            phase_seconds: CouplingPhaseSeconds::default(),
            weights: ParticleWeights::default(),
            shares: Vec::new(),
            correction: Vec::new(),
            correction_total: [0.0; 3],
            dem,
        };
        s.shares = (0..s.grid.n_cells())
            .map(|c| {
                [0, 1, 2].map(|d| {
                    let mut out = [(0u32, 0.0f64); 2];
                    let mut k = 0;
                    Self::cell_faces(&s.grid, d, c, 1.0, |fi, a| {
                        out[k] = (fi as u32, a);
                        k += 1;
                    });
                    out
                })
            })
            .collect();
        let floor = s.update_void_fraction()?;
        s.fields.eps_old = s.fields.eps.clone();
        let g = s.gravity(s.time);
        s.solver.initialize(&s.grid, &mut s.fields, g);
        s.last.floor = floor;
        s.last.time = s.time;
        s.correction = vec![[0.0; 3]; s.dem.particles.len()];
        s.update_particles(false);
        s.check_coupling_step()?;
        Ok(s)
    }

    /// Inlet velocity in the box frame at time t: U, or U − ẏ_box(t) with the inlet fixed in
    /// the lab ([`InletFrame::Lab`]).
    pub fn inlet_velocity(&self, t: f64) -> f64 {
        match self.config.inlet_frame {
            InletFrame::Box => self.config.inlet_velocity,
            InletFrame::Lab => self.config.inlet_velocity - self.dem.container.box_velocity(t),
        }
    }

    /// Gas time step Δt = N dt_DEM.
    pub fn gas_dt(&self) -> f64 {
        self.solver.config.dt
    }

    /// Effective gravity at time t (g_eff(t) in the box frame, as the DEM).
    pub fn gravity(&self, t: f64) -> [f64; 3] {
        self.dem
            .container
            .effective_gravity(self.dem.config.gravity, t)
    }

    /// Refuses a coupling interval longer than the fastest particle relaxation time m/C_d: the
    /// particles would then follow the gas within one interval and the explicit exchange of the
    /// gas velocity seen by the DEM oscillates.
    fn check_coupling_step(&self) -> Result<(), CfdError> {
        let p = &self.dem.particles;
        let tau = (0..p.len())
            .filter(|&j| p.drag_coefficient[j] > 0.0)
            .map(|j| p.mass[j] / p.drag_coefficient[j])
            .fold(f64::INFINITY, f64::min);
        let dt = self.gas_dt();
        if dt > tau {
            return Err(CfdError::Unstable {
                step: self.solver.step,
                what: format!(
                    "coupling interval {dt:e} s exceeds the shortest particle relaxation time m/C_d = {tau:e} s: use fewer DEM steps per gas step"
                ),
            });
        }
        Ok(())
    }

    /// Weights and ε from the current particle positions.
    fn update_void_fraction(&mut self) -> Result<FloorReport, CfdError> {
        let p = &self.dem.particles;
        self.weights = void_fraction::weights(
            &self.grid,
            &p.position,
            &p.radius,
            self.config.void_fraction,
        );
        let (eps, rep) = void_fraction::void_fraction(
            &self.grid,
            &self.weights,
            &p.radius,
            self.config.eps_floor,
        );
        if rep.floor_cells > self.config.max_floor_cells {
            return Err(CfdError::invalid(
                "void fraction",
                format!("{:.3} (raw minimum)", rep.min_raw_eps),
                &format!(
                    "{} cells fell below the floor ε = {} (more than {} allowed; {:.3e} m³ of solid dropped): overlapping or too dense particles, or cells too small for the particles",
                    rep.floor_cells, self.config.eps_floor, self.config.max_floor_cells, rep.dropped_volume
                ),
            ));
        }
        self.fields.eps = eps;
        Ok(rep)
    }

    /// Calls `f(face, weight)` for the faces of component d that receive a cell's share.
    #[inline]
    fn cell_faces(g: &Grid, d: usize, c: usize, w: f64, mut f: impl FnMut(usize, f64)) {
        let ijk = g.cell_ijk(c);
        let mut hi = ijk;
        hi[d] += 1;
        let (a, b) = (is_unknown(d, ijk[d], g.n[d]), is_unknown(d, hi[d], g.n[d]));
        match (a, b) {
            (true, true) => {
                f(g.face(d, ijk), 0.5 * w);
                f(g.face(d, hi), 0.5 * w);
            }
            (true, false) => f(g.face(d, ijk), w),
            (false, true) => f(g.face(d, hi), w),
            (false, false) => {}
        }
    }

    /// Face pressure gradient of component d.
    fn face_gradp(&self, d: usize, fi_ijk: [usize; 3]) -> f64 {
        let g = &self.grid;
        let m = fi_ijk[d];
        let mut lo = fi_ijk;
        lo[d] = m - 1;
        let plo = self.fields.p[g.cell(lo[0], lo[1], lo[2])];
        if m < g.n[d] {
            (self.fields.p[g.cell(fi_ijk[0], fi_ijk[1], fi_ijk[2])] - plo) / g.h
        } else {
            (self.solver.bc.outlet_pressure - plo) / (0.5 * g.h)
        }
    }

    /// Gathers u_f, ∇p and ε to each particle with the current weights.
    fn gather(&self) -> Vec<([f64; 3], [f64; 3], f64)> {
        let g = &self.grid;
        let f = &self.fields;
        // face pressure gradients
        let gradp: [Vec<f64>; 3] = [0, 1, 2].map(|d| {
            let mut v = vec![0.0; g.n_faces(d)];
            for (ijk, fi) in g.faces(d) {
                if is_unknown(d, ijk[d], g.n[d]) {
                    v[fi] = self.face_gradp(d, ijk);
                }
            }
            v
        });
        let w = &self.weights;
        let shares = &self.shares;
        (0..w.len())
            .into_par_iter()
            .map(|j| {
                let mut u = [0.0; 3];
                let mut gp = [0.0; 3];
                let mut e = 0.0;
                for (c, wt) in w.entries(j) {
                    e += wt * f.eps[c];
                    for d in 0..3 {
                        for &(fi, a) in &shares[c][d] {
                            let fi = fi as usize;
                            u[d] += wt * a * f.u[d][fi];
                            gp[d] += wt * a * gradp[d][fi];
                        }
                    }
                }
                (u, gp, e)
            })
            .collect()
    }

    /// Sets C_d, u_f and the external force (−V_p ∇p + correction) of every particle from the
    /// current gas; with `with_mismatch`, the correction M_j/Δt of the last gas step.
    fn update_particles(&mut self, with_mismatch: bool) {
        let gathered = self.gather();
        let dt = self.gas_dt();
        let law = self.config.drag.law();
        let gas = self.config.gas;
        let pforce = self.config.pressure_force;
        let p = &self.dem.particles;
        let n = p.len();
        // (C_d, u_f, external force, correction force) per particle, in parallel
        type Update = (f64, [f64; 3], [f64; 3], [f64; 3]);
        let new: Vec<Update> = (0..n)
            .into_par_iter()
            .map(|j| {
                let (u, gp, e) = gathered[j];
                let mut corr = [0.0; 3];
                if with_mismatch {
                    let cd_old = p.drag_coefficient[j];
                    for d in 0..3 {
                        corr[d] = cd_old * (u[d] - p.fluid_velocity[j][d]);
                    }
                }
                let v = p.velocity[j];
                let slip =
                    ((u[0] - v[0]).powi(2) + (u[1] - v[1]).powi(2) + (u[2] - v[2]).powi(2)).sqrt();
                let r = p.radius[j];
                let cd = law.coefficient(&DragInput {
                    diameter: 2.0 * r,
                    eps: e,
                    slip,
                    gas,
                });
                let vp = 4.0 / 3.0 * std::f64::consts::PI * r * r * r;
                let mut ext = [0.0; 3];
                for d in 0..3 {
                    let fp = if pforce { -vp * gp[d] } else { 0.0 };
                    ext[d] = fp + corr[d];
                }
                (cd, u, ext, corr)
            })
            .collect();
        let p = &mut self.dem.particles;
        self.correction.resize(n, [0.0; 3]);
        let mut pending = [0.0; 3];
        let mut corr_total = [0.0; 3];
        for (j, (cd, u, ext, corr)) in new.into_iter().enumerate() {
            for d in 0..3 {
                // M_j = C_d,old (u_f^{n+1} − u_f^n) Δt, given back as the force M_j/Δt
                pending[d] += corr[d] * dt;
                corr_total[d] += corr[d];
            }
            p.drag_coefficient[j] = cd;
            p.fluid_velocity[j] = u;
            p.external_force[j] = ext;
            self.correction[j] = corr;
        }
        self.ledger.pending = pending;
        self.correction_total = corr_total;
    }

    /// Distributes C_d and C_d v̄ to the faces: K_f, S_f (fixed particle chunks, summed in chunk
    /// order: deterministic for any thread count).
    fn exchange_coefficients(&mut self, vbar: &[[f64; 3]]) {
        const CHUNKS: usize = 8;
        let g = &self.grid;
        let inv_v = 1.0 / g.cell_volume();
        let p = &self.dem.particles;
        let n = p.len();
        let w = &self.weights;
        let shares = &self.shares;
        let nf = [g.n_faces(0), g.n_faces(1), g.n_faces(2)];
        let nc = g.n_cells();
        type Acc = ([Vec<f64>; 3], [Vec<f64>; 3], Vec<f64>);
        let parts: Vec<Acc> = (0..CHUNKS)
            .into_par_iter()
            .map(|ch| {
                let mut k: [Vec<f64>; 3] = nf.map(|m| vec![0.0; m]);
                let mut sv: [Vec<f64>; 3] = nf.map(|m| vec![0.0; m]);
                let mut kc = vec![0.0; nc];
                for j in ch * n / CHUNKS..(ch + 1) * n / CHUNKS {
                    let cd = p.drag_coefficient[j];
                    if cd == 0.0 {
                        continue;
                    }
                    let vb = vbar[j];
                    for (c, wt) in w.entries(j) {
                        let x = wt * cd * inv_v;
                        kc[c] += x;
                        for d in 0..3 {
                            for &(fi, a) in &shares[c][d] {
                                k[d][fi as usize] += a * x;
                                sv[d][fi as usize] += a * x * vb[d];
                            }
                        }
                    }
                }
                (k, sv, kc)
            })
            .collect();
        let f = &mut self.fields;
        for d in 0..3 {
            f.k_face[d].iter_mut().for_each(|x| *x = 0.0);
            f.s_face[d].iter_mut().for_each(|x| *x = 0.0);
        }
        f.k_cell.iter_mut().for_each(|x| *x = 0.0);
        for (k, sv, kc) in &parts {
            for d in 0..3 {
                for (a, b) in f.k_face[d].iter_mut().zip(&k[d]) {
                    *a += b;
                }
                for (a, b) in f.s_face[d].iter_mut().zip(&sv[d]) {
                    *a += b;
                }
            }
            for (a, b) in f.k_cell.iter_mut().zip(kc) {
                *a += b;
            }
        }
    }

    /// One coupling interval: N DEM steps, then one gas step, all on the DEM's threads (its
    /// pool, so that `--threads N` holds for the coupling's tasks too; they give the same bits on
    /// any number of threads).
    pub fn step(&mut self) -> Result<CouplingReport, CfdError> {
        self.on_dem_threads(Self::step_on_this_pool)
    }

    /// Runs `f` in the DEM's thread pool (rayon's global one if it has none), recording the
    /// pool's size in [`CouplingPhaseSeconds::threads`].
    fn on_dem_threads<R: Send>(&mut self, f: impl FnOnce(&mut Self) -> R + Send) -> R {
        let run = |s: &mut Self| {
            s.phase_seconds.threads = rayon::current_num_threads();
            f(s)
        };
        match self.dem.thread_pool() {
            Some(p) => p.install(|| run(self)),
            None => run(self),
        }
    }

    fn step_on_this_pool(&mut self) -> Result<CouplingReport, CfdError> {
        let dt = self.gas_dt();
        for imp in self.dem.particles.drag_impulse.iter_mut() {
            *imp = [0.0; 3];
        }
        let t0 = self.time;
        let clock = std::time::Instant::now();
        self.dem.run(self.config.dem_steps_per_gas_step)?;
        let clock2 = std::time::Instant::now();
        self.wall_dem += (clock2 - clock).as_secs_f64();
        self.time = self.dem.time();
        let p = &self.dem.particles;
        let n = p.len();
        let mut vbar = vec![[0.0; 3]; n];
        let mut to_p = self.correction_total.map(|c| c * dt);
        for j in 0..n {
            let cd = p.drag_coefficient[j];
            for d in 0..3 {
                let imp = p.drag_impulse[j][d];
                to_p[d] += imp;
                vbar[j][d] = if cd > 0.0 {
                    p.fluid_velocity[j][d] - imp / (cd * dt)
                } else {
                    p.velocity[j][d]
                };
            }
        }
        for d in 0..3 {
            self.ledger.to_particles[d] += to_p[d];
        }
        self.phase_seconds.exchange += clock2.elapsed().as_secs_f64();
        self.fields.eps_old = std::mem::take(&mut self.fields.eps);
        let clock3 = std::time::Instant::now();
        let floor = self.update_void_fraction()?;
        self.phase_seconds.void_fraction += clock3.elapsed().as_secs_f64();
        let r = self.gas_step(&vbar, t0, floor);
        self.wall_coupling += clock2.elapsed().as_secs_f64();
        r
    }

    /// One gas step with the particles held fixed (not moved, their velocities kept): the drag
    /// impulse is C_d (u_f − v) Δt exactly as the DEM would apply it to a particle at rest. On
    /// the DEM's threads, as [`CfdDem::step`].
    pub fn step_fixed(&mut self) -> Result<CouplingReport, CfdError> {
        self.on_dem_threads(Self::step_fixed_on_this_pool)
    }

    fn step_fixed_on_this_pool(&mut self) -> Result<CouplingReport, CfdError> {
        let dt = self.gas_dt();
        let t0 = self.time;
        self.time += dt;
        let p = &self.dem.particles;
        let mut to_p = self.correction_total.map(|c| c * dt);
        let vbar: Vec<[f64; 3]> = p.velocity.clone();
        for j in 0..p.len() {
            for d in 0..3 {
                to_p[d] += p.drag_coefficient[j] * (p.fluid_velocity[j][d] - vbar[j][d]) * dt;
            }
        }
        for d in 0..3 {
            self.ledger.to_particles[d] += to_p[d];
        }
        self.fields.eps_old = self.fields.eps.clone();
        let floor = self.last.floor;
        self.gas_step(&vbar, t0, floor)
    }

    fn gas_step(
        &mut self,
        vbar: &[[f64; 3]],
        t0: f64,
        floor: FloorReport,
    ) -> Result<CouplingReport, CfdError> {
        let clock = std::time::Instant::now();
        self.exchange_coefficients(vbar);
        let clock2 = std::time::Instant::now();
        self.phase_seconds.exchange += (clock2 - clock).as_secs_f64();
        let t_mid = t0 + 0.5 * self.gas_dt();
        if self.config.inlet_frame == InletFrame::Lab {
            // with the inlet fixed to the box the solver keeps the U it was given (a caller,
            // e.g. the fluidization validation, may have changed it)
            self.solver.bc.inlet_velocity = self.inlet_velocity(t_mid);
        }
        let g_eff = self.gravity(t_mid);
        let rep = self.solver.step(&self.grid, &mut self.fields, g_eff)?;
        let clock3 = std::time::Instant::now();
        self.phase_seconds.gas_solve += (clock3 - clock2).as_secs_f64();
        for d in 0..3 {
            self.ledger.to_gas[d] += rep.drag_impulse_on_gas[d];
        }
        self.update_particles(true);
        self.phase_seconds.particle_update += clock3.elapsed().as_secs_f64();
        self.last = CouplingReport {
            gas: rep,
            floor,
            time: self.time,
        };
        Ok(self.last)
    }

    /// Recomputes the weights and ε from the current particle positions (ε_old = ε) and sets every
    /// particle's C_d, u_f and −V_p ∇p from the current gas, dropping any pending drag correction
    /// (so the momentum ledger restarts). For use after the particles were moved outside the
    /// coupling, e.g. by DEM steps run alone.
    pub fn resync(&mut self) -> Result<(), CfdError> {
        self.last.floor = self.update_void_fraction()?;
        self.fields.eps_old = self.fields.eps.clone();
        self.update_particles(false);
        self.ledger = MomentumLedger::default();
        self.time = self.dem.time();
        Ok(())
    }

    /// The gas side of a checkpoint (section `gas`): ε and ε of the previous coupling, u, p,
    /// K_sl and the particle source on cells and faces, the pending drag correction per particle,
    /// the momentum ledger, the gas time and step counter. With [`DemSystem::save_state`] it is
    /// the complete state of a coupled run.
    pub fn save_state(&self) -> Vec<u8> {
        let f = &self.fields;
        let mut e = Encoder::default();
        e.u64(self.grid.n_cells() as u64);
        e.u64(self.solver.step);
        e.f64(self.time);
        e.f64(self.gas_dt());
        for a in [&f.eps, &f.eps_old, &f.p, &f.k_cell] {
            e.f64s(a);
        }
        for d in 0..3 {
            e.f64s(&f.u[d]);
            e.f64s(&f.k_face[d]);
            e.f64s(&f.s_face[d]);
        }
        e.vec3s(&self.correction);
        e.f64s(&self.correction_total);
        let l = &self.ledger;
        for a in [l.to_particles, l.to_gas, l.pending] {
            e.f64s(&a);
        }
        e.0
    }

    /// Restores a state written by [`CfdDem::save_state`] into a system built from the same case
    /// (same grid and gas step), then the DEM state `dem` over what [`CfdDem::new`] set on the
    /// particles (drag coefficient, gas velocity, external force).
    pub fn load_state(&mut self, gas: &[u8], dem: &[u8]) -> Result<(), CheckpointError> {
        let mismatch = |what: String| CheckpointError::Mismatch {
            section: "gas".into(),
            what,
        };
        let mut d = Decoder::new("gas", gas);
        let nc = d.u64()? as usize;
        if nc != self.grid.n_cells() {
            return Err(mismatch(format!(
                "{nc} gas cells, the case has {} (a checkpoint of another case?)",
                self.grid.n_cells()
            )));
        }
        let step = d.u64()?;
        let time = d.f64()?;
        let dt = d.f64()?;
        if dt.to_bits() != self.gas_dt().to_bits() {
            return Err(mismatch(format!(
                "gas step {dt:e} s, the case has {:e} s",
                self.gas_dt()
            )));
        }
        let mut cells = Vec::new();
        for _ in 0..4 {
            cells.push(d.f64s()?);
        }
        let mut faces = Vec::new();
        for _ in 0..9 {
            faces.push(d.f64s()?);
        }
        let correction = d.vec3s()?;
        let total = d.f64s()?;
        let mut ledger = Vec::new();
        for _ in 0..3 {
            ledger.push(d.f64s()?);
        }
        d.finish()?;
        let g = &self.grid;
        let ok = cells.iter().all(|a| a.len() == nc)
            && (0..3).all(|k| (0..3).all(|m| faces[3 * k + m].len() == g.n_faces(k)))
            && correction.len() == self.dem.particles.len()
            && total.len() == 3
            && ledger.iter().all(|a| a.len() == 3);
        if !ok {
            return Err(mismatch("inconsistent array lengths".into()));
        }
        self.dem.load_state(dem)?;
        let f = &mut self.fields;
        let mut it = cells.into_iter();
        f.eps = it.next().unwrap();
        f.eps_old = it.next().unwrap();
        f.p = it.next().unwrap();
        f.k_cell = it.next().unwrap();
        let mut it = faces.into_iter();
        for k in 0..3 {
            f.u[k] = it.next().unwrap();
            f.k_face[k] = it.next().unwrap();
            f.s_face[k] = it.next().unwrap();
        }
        self.correction = correction;
        self.correction_total = [total[0], total[1], total[2]];
        let v3 = |a: &Vec<f64>| [a[0], a[1], a[2]];
        self.ledger = MomentumLedger {
            to_particles: v3(&ledger[0]),
            to_gas: v3(&ledger[1]),
            pending: v3(&ledger[2]),
        };
        self.solver.step = step;
        self.time = time;
        self.last.time = time;
        Ok(())
    }

    /// FNV-1a hash of the gas state (the bytes of [`CfdDem::save_state`]).
    pub fn gas_state_hash(&self) -> u64 {
        granbub_dem::checkpoint::fnv1a(&self.save_state())
    }

    /// Runs `n` coupling intervals (particles moving).
    pub fn run(&mut self, n: u64) -> Result<CouplingReport, CfdError> {
        for _ in 0..n {
            self.step()?;
        }
        Ok(self.last)
    }
}
