//! The DEM time loop: velocity Verlet for translation and rotation (LIGGGHTS/LAMMPS `nve/sphere`),
//! Hertz-Mindlin contacts between particles and with the walls, gravity (or g_eff(t) in the box
//! frame), an external per-particle force (the gas pressure-gradient force from the coupling) and the
//! gas drag F_d = C_d (u_f − v) with the current particle velocity at every step.
//!
//! One step, like LAMMPS: (1) v += dt/2 F/m, ω += dt/2 T/I, x += dt v; (2) rebuild the neighbour list
//! if a particle moved more than skin/2; (3) forces at t + dt: every pair once, added to both
//! particles in blocks of rows of a fixed order (deterministic for any thread count, see
//! [`crate::parallel::map_blocks_dataflow`]), then walls and body forces per particle;
//! (4) v += dt/2 F/m, ω += dt/2 T/I.
//!
//! Where the pieces are: this file holds the configuration, the system and its loop
//! ([`DemSystem::run`], [`DemSystem::step`]); `integrate.rs` steps (1) and (2); `forces.rs` the
//! fused force evaluation (3)+(4) over the blocks of [`crate::parallel::DataflowBlocks`];
//! `pairs.rs` its pair pass (stage (a) which candidates touch, stage (b) into the 8-lane batch,
//! the flush through the contact law [`Law`] and the scatter to both particles); `particle.rs`
//! the per-particle work (body forces, drag, kicks, drift) and `walls.rs` the wall contacts;
//! `guards.rs` the overlap, finiteness and inside-the-box guards; `state.rs` save and restore;
//! `diagnostics.rs` output fields, memory, energy and the state hash.

mod diagnostics;
mod forces;
mod guards;
mod integrate;
mod pairs;
mod particle;
mod state;
mod walls;

use crate::contact::{HertzMindlin, NormalForceMode};
use crate::container::BoxContainer;
use crate::error::DemError;
use crate::material::MaterialTable;
use crate::neighbour::NeighbourList;
use crate::parallel::n_chunks;
use crate::particles::Particles;
use crate::timestep::{self, TimeStep};
use crate::vec3::Vec3;
use particle::ContactSum;
use std::sync::Arc;

/// The contact law of the particle pairs and the walls, fixed at compile time (another law is
/// another [`crate::contact::ContactLaw`] implementation named here).
pub type Law = HertzMindlin;

/// Settings of a DEM system.
#[derive(Debug, Clone, PartialEq)]
pub struct DemConfig {
    /// Gravity vector \[m/s²\] (default (0, −9.81, 0): y is vertical).
    pub gravity: Vec3,
    /// Time step (default 0.15 of the smallest Rayleigh time).
    pub time_step: TimeStep,
    /// Verlet skin \[m\] (default 0.3 mm, as the benchmark).
    pub skin: f64,
    /// Re-sort particles by cell every this many neighbour-list builds (0 = never).
    pub resort_every: u64,
    /// Normal-force convention (default: LIGGGHTS, unclipped).
    pub normal_mode: NormalForceMode,
    /// Worker threads (None = rayon's global pool).
    pub threads: Option<usize>,
    /// Overlap guard: stop when an overlap exceeds this fraction of the smaller radius.
    pub max_overlap_ratio: f64,
}

impl Default for DemConfig {
    fn default() -> Self {
        DemConfig {
            gravity: [0.0, -9.81, 0.0],
            time_step: TimeStep::default(),
            skin: crate::neighbour::DEFAULT_SKIN,
            resort_every: 4,
            normal_mode: NormalForceMode::Unclipped,
            threads: None,
            max_overlap_ratio: 0.25,
        }
    }
}

/// Diagnostics of the last force evaluation.
#[derive(Debug, Clone, Copy, Default)]
pub struct StepStats {
    /// Largest overlap divided by the smaller radius of its pair (or the particle radius at a wall).
    pub max_overlap_ratio: f64,
    /// Number of particle-particle contacts (δ > 0).
    pub contacts: usize,
}

/// Wall seconds spent in each part of the DEM step since the system was made, for the profile
/// of a run (summary.json `step_profile`); not part of the state (not hashed, not checkpointed).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct DemPhaseSeconds {
    /// Neighbour-list builds with the periodic re-sort of the particles.
    pub neighbour_build: f64,
    /// Force evaluations: the pair pass with the per-particle work done inside it (walls, body
    /// forces, both half kicks and the next step's drift).
    pub force_pass: f64,
    /// Drifts done apart from a force pass (the first step of each [`DemSystem::run`]).
    pub drift: f64,
    /// The overlap guard after each step.
    pub guards: f64,
}

/// Adds the wall time of `f` to `*acc` and returns what `f` returned.
#[inline]
fn timed<R>(acc: &mut f64, f: impl FnOnce() -> R) -> R {
    let t0 = std::time::Instant::now();
    let r = f();
    *acc += t0.elapsed().as_secs_f64();
    r
}

/// A DEM system: particles, materials, container and the state of the time loop.
pub struct DemSystem {
    /// The particles.
    pub particles: Particles,
    /// Materials and their pair constants.
    pub materials: MaterialTable,
    /// The box and its vibration.
    pub container: BoxContainer,
    /// Settings.
    pub config: DemConfig,
    /// Time step \[s\].
    pub dt: f64,
    /// Steps done; the time is `step as f64 * dt` (no accumulated round-off).
    pub step: u64,
    /// Verlet half list with the contact history.
    pub neighbours: NeighbourList,
    /// Tangential history of the wall contacts, one slot per axis (x, y, z): a particle touches at
    /// most one wall of each axis.
    pub wall_history: Vec<[Vec3; 3]>,
    /// Bit `axis` set when that wall slot's history may be nonzero (so that the particles away from
    /// the walls, nearly all, need not read their 72 bytes of wall history every step).
    wall_contact: Vec<u8>,
    /// Force the particles exert on each wall at the last force evaluation (see
    /// [`crate::container::WALL_NAMES`]); the bottom's y component is −(weight carried).
    pub wall_load: [Vec3; 6],
    /// Diagnostics of the last force evaluation.
    pub stats: StepStats,
    /// Wall time per part of the step (a profile, not state).
    pub phase_seconds: DemPhaseSeconds,
    /// Contact sums of the pair pass, per particle (zero between force evaluations).
    contact_sum: Vec<ContactSum>,
    pool: Option<Arc<rayon::ThreadPool>>,
    initialized: bool,
}

impl DemSystem {
    /// Creates a system; resolves and checks the time step against the smallest Rayleigh time.
    pub fn new(
        particles: Particles,
        materials: MaterialTable,
        container: BoxContainer,
        config: DemConfig,
    ) -> Result<Self, DemError> {
        let n = particles.len();
        for i in 0..n {
            if particles.material[i] as usize >= materials.len() {
                return Err(DemError::invalid(
                    "particle.material",
                    particles.material[i],
                    "no such material",
                ));
            }
            if !particles.position[i].iter().all(|x| x.is_finite())
                || particles.radius[i].is_nan()
                || particles.radius[i] <= 0.0
            {
                return Err(DemError::invalid(
                    "particle",
                    i,
                    "position must be finite and radius > 0",
                ));
            }
        }
        if container
            .wall_material
            .iter()
            .any(|&m| m as usize >= materials.len())
        {
            return Err(DemError::invalid(
                "container.wall_material",
                "",
                "no such material",
            ));
        }
        container.validate(2.0 * particles.max_radius())?;
        if !(config.skin.is_finite() && config.skin > 0.0) {
            return Err(DemError::invalid(
                "skin",
                config.skin,
                "must be > 0 m (default 0.3 mm)",
            ));
        }
        let t_r = Self::smallest_rayleigh_time(&particles, &materials);
        let dt = timestep::resolve(config.time_step, t_r)?;
        let pool = match config.threads {
            Some(t) => Some(Arc::new(
                rayon::ThreadPoolBuilder::new()
                    .num_threads(t.max(1))
                    .build()
                    .map_err(|e| DemError::invalid("threads", t, &e.to_string()))?,
            )),
            None => None,
        };
        Ok(DemSystem {
            wall_history: vec![[[0.0; 3]; 3]; n],
            wall_contact: vec![0; n],
            neighbours: NeighbourList::new(config.skin),
            particles,
            materials,
            container,
            config,
            dt,
            step: 0,
            wall_load: [[0.0; 3]; 6],
            stats: StepStats::default(),
            phase_seconds: DemPhaseSeconds::default(),
            contact_sum: vec![ContactSum::default(); n],
            pool,
            initialized: false,
        })
    }

    /// Smallest Rayleigh time over all particles (docs/physics.md §3).
    pub fn smallest_rayleigh_time(p: &Particles, m: &MaterialTable) -> f64 {
        (0..p.len())
            .map(|i| timestep::rayleigh_time(p.radius[i], &m.materials[p.material[i] as usize]))
            .fold(f64::INFINITY, f64::min)
    }

    /// Threads the system's steps run on: its own pool's, or rayon's global pool's.
    pub fn threads(&self) -> usize {
        self.pool
            .as_ref()
            .map_or_else(rayon::current_num_threads, |p| p.current_num_threads())
    }

    /// Current time \[s\].
    pub fn time(&self) -> f64 {
        self.step as f64 * self.dt
    }

    /// The system's own thread pool (None: rayon's global pool), for work beside the DEM's
    /// steps that should run on the same threads (the coupling's tasks).
    pub fn thread_pool(&self) -> Option<Arc<rayon::ThreadPool>> {
        self.pool.clone()
    }

    /// Runs `f` inside this system's thread pool (a system of one chunk runs inline).
    fn with_pool<R: Send>(&mut self, f: impl FnOnce(&mut Self) -> R + Send) -> R {
        match self.pool.clone() {
            Some(p) if n_chunks(self.particles.len()) > 1 => p.install(|| f(self)),
            _ => f(self),
        }
    }

    /// Builds the lists and evaluates the forces at the current time without moving anything
    /// (history is not advanced, like LAMMPS's setup).
    pub fn setup(&mut self) -> Result<(), DemError> {
        self.with_pool(|s| {
            s.rebuild();
            s.compute_forces::<false, false>(s.time());
        });
        self.initialized = true;
        self.check_overlap()
    }

    /// Advances `n` steps. Inside the loop the final half kick of one step and the half kick and
    /// drift of the next are done in the same pass over the particles (the same operations in the
    /// same order as [`DemSystem::step`], so the result is bitwise that of `n` calls of `step`, with
    /// one pass over the particle arrays less per step). After an error the state is not meant for
    /// continuing (positions may already be drifted).
    pub fn run(&mut self, n: u64) -> Result<(), DemError> {
        if n == 0 {
            return Ok(());
        }
        if !self.initialized {
            self.setup()?;
        }
        self.with_pool(|s| {
            let mut drifted: Option<f64> = None;
            let mut clock = s.phase_seconds;
            let r = (|| {
                for k in 0..n {
                    let max_d2 = match drifted.take() {
                        Some(m) => m,
                        None => timed(&mut clock.drift, || s.initial_integrate()),
                    };
                    if !max_d2.is_finite() {
                        return Err(s.nonfinite_error());
                    }
                    if s.neighbours.needs_rebuild(max_d2) {
                        timed(&mut clock.neighbour_build, || s.rebuild());
                    }
                    let t = (s.step + 1) as f64 * s.dt;
                    if k + 1 < n {
                        drifted = Some(timed(&mut clock.force_pass, || {
                            s.compute_forces::<true, true>(t)
                        }));
                    } else {
                        timed(&mut clock.force_pass, || s.compute_forces::<true, false>(t));
                    }
                    s.step += 1;
                    timed(&mut clock.guards, || s.check_overlap())?;
                }
                Ok(())
            })();
            s.phase_seconds = clock;
            r
        })
    }

    /// One velocity-Verlet step.
    pub fn step(&mut self) -> Result<(), DemError> {
        if !self.initialized {
            self.setup()?;
        }
        let r = self.with_pool(|s| {
            let max_d2 = s.initial_integrate();
            if !max_d2.is_finite() {
                return Err(s.nonfinite_error());
            }
            if s.neighbours.needs_rebuild(max_d2) {
                s.rebuild();
            }
            let t = (s.step + 1) as f64 * s.dt;
            s.compute_forces::<true, false>(t);
            s.step += 1;
            Ok(())
        });
        r?;
        self.check_overlap()
    }
}
