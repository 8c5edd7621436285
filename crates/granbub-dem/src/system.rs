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

use crate::checkpoint::{CheckpointError, Decoder, Encoder};
use crate::contact::batch::LANES;
use crate::contact::{
    contact_batch, ContactBatch, ContactGeometry, ContactLaw, ContactParams, HertzMindlin,
    NormalForceMode, ParamLanes,
};
use crate::container::BoxContainer;
use crate::error::DemError;
use crate::material::MaterialTable;
use crate::neighbour::NeighbourList;
use crate::neighbour::TOUCHING;
use crate::parallel::{chunk_range, map_blocks_dataflow, map_chunks, n_chunks, SharedMut};
use crate::particles::Particles;
use crate::timestep::{self, TimeStep};
use crate::vec3::Vec3;
use std::ops::Range;
use std::sync::Arc;

/// The contact law of the particle pairs and the walls, fixed at compile time (another law is
/// another [`ContactLaw`] implementation named here).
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
            skin: 0.3e-3,
            resort_every: 4,
            normal_mode: NormalForceMode::Unclipped,
            threads: None,
            max_overlap_ratio: 0.25,
        }
    }
}

/// Candidates of one row tested at a time by the gather loop.
const GATHER: usize = 32;

/// Contact force and torque summed on one particle by the pair pass (zero outside
/// [`DemSystem::compute_forces`]: the per-particle pass reads and clears it).
#[derive(Debug, Clone, Copy, Default)]
struct ContactSum {
    f: Vec3,
    t: Vec3,
}

/// A partly filled [`ContactBatch`], where each lane's result goes, and the running sums of the
/// row particle whose lanes are being flushed.
struct Lanes {
    batch: ContactBatch,
    /// Pair index (local to the block) of each lane.
    pair: [usize; LANES],
    /// Row particle i and partner j of each lane (local to the block's sums).
    row: [usize; LANES],
    partner: [usize; LANES],
    /// Material pair (index into the material table's pairs) of each lane.
    material_pair: [u16; LANES],
    n: usize,
    /// The row whose force and torque are summed in `sum_f`, `sum_t` (usize::MAX: none).
    cur: usize,
    sum_f: Vec3,
    sum_t: Vec3,
}

impl Default for Lanes {
    fn default() -> Self {
        Lanes {
            batch: ContactBatch::default(),
            pair: [0; LANES],
            row: [0; LANES],
            partner: [0; LANES],
            material_pair: [0; LANES],
            n: 0,
            cur: usize::MAX,
            sum_f: [0.0; 3],
            sum_t: [0.0; 3],
        }
    }
}

/// Adds a row particle's running sums to its contact sums (rows come in ascending order and every
/// partner j > i, so nothing else writes that particle while its sums run). `cur` = usize::MAX:
/// no row yet.
#[inline(always)]
fn add_row_sums(sums: &mut [ContactSum], cur: usize, f: Vec3, t: Vec3) {
    if cur != usize::MAX {
        let s = &mut sums[cur];
        for k in 0..3 {
            s.f[k] += f[k];
            s.t[k] += t[k];
        }
    }
}

impl Lanes {
    /// Adds the running sums to their row particle (at the end of a block).
    #[inline(always)]
    fn commit(&mut self, sums: &mut [ContactSum]) {
        add_row_sums(sums, self.cur, self.sum_f, self.sum_t);
        (self.cur, self.sum_f, self.sum_t) = (usize::MAX, [0.0; 3], [0.0; 3]);
    }

    /// Computes the filled lanes and stores their results in list order: history, the partner's
    /// share (F_j = −F, T_j) and the row particle's running sums. Returns the largest overlap ratio.
    #[inline(always)]
    fn flush<const KICK: bool>(
        &mut self,
        history: &mut [Vec3],
        sums: &mut [ContactSum],
        mats: &MaterialTable,
        dt: f64,
        mode: NormalForceMode,
    ) -> f64 {
        if self.n == 0 {
            return 0.0;
        }
        let b = &mut self.batch;
        // idle lanes repeat lane 0 (a valid contact) so that they stay finite; their results are unused
        for l in self.n..LANES {
            for k in 0..3 {
                b.d[k][l] = b.d[k][0];
                b.v_rel[k][l] = b.v_rel[k][0];
                b.w_i[k][l] = b.w_i[k][0];
                b.w_j[k][l] = b.w_j[k][0];
                b.history[k][l] = b.history[k][0];
            }
            b.r_i[l] = b.r_i[0];
            b.r_j[l] = b.r_j[0];
            b.m_i[l] = b.m_i[0];
            b.m_j[l] = b.m_j[0];
            self.material_pair[l] = self.material_pair[0];
        }
        let mp = &self.material_pair;
        if mp.iter().all(|&m| m == mp[0]) {
            contact_batch::<Law, _>(b, mats.pair_by_index(mp[0]), dt, mode);
        } else {
            let mut p = ParamLanes::default();
            for (l, &m) in mp.iter().enumerate() {
                p.set(l, mats.pair_by_index(m));
            }
            contact_batch::<Law, _>(b, &p, dt, mode);
        }
        // the running sums stay in registers while their row lasts
        let (mut cur, mut sum_f, mut sum_t) = (self.cur, self.sum_f, self.sum_t);
        let b = &self.batch;
        let mut max_ov = 0.0f64;
        for l in 0..self.n {
            let q = self.pair[l];
            let i = self.row[l];
            let j = self.partner[l];
            if KICK {
                history[q] = [b.history[0][l], b.history[1][l], b.history[2][l]];
            }
            if i != cur {
                add_row_sums(sums, cur, sum_f, sum_t);
                cur = i;
                sum_f = [0.0; 3];
                sum_t = [0.0; 3];
            }
            let sj = &mut sums[j];
            for k in 0..3 {
                let f = b.force[k][l];
                sum_f[k] += f;
                sum_t[k] += b.torque_i[k][l];
                sj.f[k] -= f;
                sj.t[k] += b.torque_j[k][l];
            }
            max_ov = max_ov.max(b.overlap_ratio[l]);
        }
        (self.cur, self.sum_f, self.sum_t) = (cur, sum_f, sum_t);
        self.n = 0;
        max_ov
    }
}

/// What the per-particle work of a range of particles reports.
#[derive(Debug, Clone, Copy, Default)]
struct PassStats {
    /// Force of the range's particles on each wall.
    loads: [Vec3; 6],
    /// Largest wall overlap ratio.
    max_overlap_ratio: f64,
    /// Largest squared displacement since the last list build (after the drift of a fused step).
    max_d2: f64,
}

impl PassStats {
    /// Adds another range's report (in a fixed order: the loads are sums).
    fn merge(&mut self, o: &PassStats) {
        for w in 0..6 {
            for d in 0..3 {
                self.loads[w][d] += o.loads[w][d];
            }
        }
        self.max_overlap_ratio = self.max_overlap_ratio.max(o.max_overlap_ratio);
        self.max_d2 = self.max_d2.max(o.max_d2);
    }
}

/// The half list as the pair pass uses it: rows, partners and history by block.
struct PairLists<'a> {
    row_start: &'a [u32],
    partner: SharedMut<u32>,
    history: SharedMut<Vec3>,
    /// Rows per block ([`NeighbourList::block`]), particles, blocks.
    block: usize,
    n: usize,
    n_blocks: usize,
}

impl PairLists<'_> {
    /// The particles (rows) of block `b`.
    fn block_range(&self, b: usize) -> Range<usize> {
        (b * self.block).min(self.n)..((b + 1) * self.block).min(self.n)
    }
}

/// The per-particle work of a force evaluation: contact sums, walls, body forces, drag, the final
/// half kick (and with `DRIFT` the next step's half kick and drift). Holds the arrays it writes as
/// [`SharedMut`] so that blocks of particles can be finished by different threads.
struct ParticlePass<'a> {
    sums: SharedMut<ContactSum>,
    x: SharedMut<Vec3>,
    v: SharedMut<Vec3>,
    w: SharedMut<Vec3>,
    f_out: SharedMut<Vec3>,
    t_out: SharedMut<Vec3>,
    wall_history: SharedMut<[Vec3; 3]>,
    wall_contact: SharedMut<u8>,
    impulse: SharedMut<Vec3>,
    radius: &'a [f64],
    mass: &'a [f64],
    material: &'a [u8],
    inv_mass: &'a [f64],
    inv_inertia: &'a [f64],
    external_force: &'a [Vec3],
    drag_coefficient: &'a [f64],
    fluid_velocity: &'a [Vec3],
    /// Positions at the last list build (empty before the first build).
    x_build: &'a [Vec3],
    /// Wall planes in [`crate::container::WALL_NAMES`] order (an open top at +∞).
    wall_pos: [f64; 6],
    wall_material: [u8; 6],
    v_wall: Vec3,
    g_eff: Vec3,
    mats: &'a MaterialTable,
    dt: f64,
    mode: NormalForceMode,
}

impl ParticlePass<'_> {
    /// Finishes the particles of range `r` (their contact sums complete), clearing their sums.
    ///
    /// # Safety
    /// No other thread may touch the particles of `r` meanwhile.
    #[inline(always)]
    unsafe fn run<const KICK: bool, const DRIFT: bool>(&self, r: Range<usize>) -> PassStats {
        let (dt, half, mode, mats) = (self.dt, 0.5 * self.dt, self.mode, self.mats);
        let (g_eff, v_wall, wall_pos) = (self.g_eff, self.v_wall, self.wall_pos);
        let (sums, x, f_out, t_out, v, w, wh, wc, imp) = (
            self.sums.slice(r.clone()),
            self.x.slice(r.clone()),
            self.f_out.slice(r.clone()),
            self.t_out.slice(r.clone()),
            self.v.slice(r.clone()),
            self.w.slice(r.clone()),
            self.wall_history.slice(r.clone()),
            self.wall_contact.slice(r.clone()),
            self.impulse.slice(r.clone()),
        );
        let have_xb = !self.x_build.is_empty();
        let mut loads = [[0.0; 3]; 6];
        let mut max_ov = 0.0f64;
        let mut max_d2 = 0.0f64;
        for (k, i) in r.enumerate() {
            let ri = self.radius[i];
            let mi = self.mass[i];
            // the contact sums of the pair pass, cleared for the next one
            let ContactSum { mut f, t: mut tq } = std::mem::take(&mut sums[k]);
            for d in 0..3 {
                f[d] += self.external_force[i][d] + mi * g_eff[d];
            }
            let cd = self.drag_coefficient[i];
            if cd != 0.0 {
                // gas drag with the current particle velocity: F_d = C_d (u_f − v)
                let uf = self.fluid_velocity[i];
                for d in 0..3 {
                    let fd = cd * (uf[d] - v[k][d]);
                    f[d] += fd;
                    if KICK {
                        imp[k][d] += fd * dt;
                    }
                }
            }
            // walls: one slot of history per axis
            let xi = x[k];
            for axis in 0..3 {
                let lo_gap = xi[axis] - wall_pos[2 * axis];
                let hi_gap = wall_pos[2 * axis + 1] - xi[axis];
                let (wall, gap, sign) = if lo_gap <= hi_gap {
                    (2 * axis, lo_gap, 1.0)
                } else {
                    (2 * axis + 1, hi_gap, -1.0)
                };
                let bit = 1u8 << axis;
                if gap >= ri {
                    if wc[k] & bit != 0 {
                        wh[k][axis] = [0.0; 3];
                        wc[k] &= !bit;
                    }
                    continue;
                }
                let delta = ri - gap;
                let mut en = [0.0; 3];
                en[axis] = sign;
                let g = ContactGeometry {
                    en,
                    delta,
                    r_star: ri,
                    m_star: mi,
                };
                let cri = ri - 0.5 * delta;
                let vi = v[k];
                let v_rel = [vi[0] - v_wall[0], vi[1] - v_wall[1], vi[2] - v_wall[2]];
                let w_rel = [cri * w[k][0], cri * w[k][1], cri * w[k][2]];
                let pp = mats.pair(self.material[i], self.wall_material[wall]);
                let mut h = wh[k][axis];
                let cf = Law::contact(
                    &ContactParams::splat(pp),
                    &g,
                    v_rel,
                    w_rel,
                    &mut h,
                    dt,
                    mode,
                );
                if KICK {
                    wh[k][axis] = h;
                    wc[k] |= bit;
                }
                for d in 0..3 {
                    f[d] += cf.force[d];
                    tq[d] -= cri * cf.n_cross_ft[d];
                    loads[wall][d] -= cf.force[d];
                }
                let ov = delta / ri;
                if ov > max_ov {
                    max_ov = ov;
                }
            }
            if !DRIFT {
                // (a fused step's forces are used up by the two kicks below and overwritten by
                // the next step before anything reads them; the run's last step stores them)
                f_out[k] = f;
                t_out[k] = tq;
            }
            if KICK {
                let a = half * self.inv_mass[i];
                let b = half * self.inv_inertia[i];
                for d in 0..3 {
                    v[k][d] += a * f[d];
                    w[k][d] += b * tq[d];
                }
                if DRIFT {
                    // the next step's (1), exactly as in initial_integrate
                    for d in 0..3 {
                        v[k][d] += a * f[d];
                        w[k][d] += b * tq[d];
                        x[k][d] += dt * v[k][d];
                    }
                    if have_xb {
                        let xb = self.x_build[i];
                        let dx = [x[k][0] - xb[0], x[k][1] - xb[1], x[k][2] - xb[2]];
                        let d2 = dx[0] * dx[0] + dx[1] * dx[1] + dx[2] * dx[2];
                        if d2 > max_d2 || d2.is_nan() {
                            max_d2 = if d2.is_nan() { f64::INFINITY } else { d2 };
                        }
                    }
                }
            }
        }
        PassStats {
            loads,
            max_overlap_ratio: max_ov,
            max_d2,
        }
    }

    /// The pairs of block `blk`, each once, added to both particles (the row particle's share
    /// summed in registers), then the per-particle work of the blocks whose contact sums are now
    /// complete; returns the largest overlap ratio, the contacts, and the per-particle report.
    ///
    /// # Safety
    /// Called from [`map_blocks_dataflow`] over the blocks of `lists` (blocks running at once never
    /// adjacent, odd blocks after their even neighbours), with `self` and `lists` over the same
    /// particles and nothing else touching them.
    #[inline(always)]
    unsafe fn pair_block<const KICK: bool, const DRIFT: bool>(
        &self,
        lists: &PairLists,
        blk: usize,
    ) -> (f64, usize, PassStats) {
        let (block, n, n_blocks) = (lists.block, lists.n, lists.n_blocks);
        let r = lists.block_range(blk);
        let b0 = r.start;
        let span = b0..(b0 + 2 * block).min(n);
        let pr = lists.row_start[r.start] as usize..lists.row_start[r.end] as usize;
        let base = pr.start;
        let mut max_ov = 0.0f64;
        let mut contacts = 0usize;
        {
            // SAFETY: the pair ranges of disjoint row blocks are disjoint; the pairs of block b
            // touch the particles of blocks b and b + 1 (NeighbourList::block), and blocks
            // running at once are never adjacent (map_blocks_dataflow); the per-particle work
            // below (blocks o and o + 1 after odd block o) touches no block that another block
            // running now touches. Indexing stays bounds-checked.
            let (partner, history, sums, pos, vel, om) = unsafe {
                (
                    lists.partner.slice(pr.clone()),
                    lists.history.slice(pr),
                    self.sums.slice(span.clone()),
                    &*self.x.slice(span.clone()),
                    &*self.v.slice(span.clone()),
                    &*self.w.slice(span.clone()),
                )
            };
            let (rad, mass, mat) = (
                &self.radius[span.clone()],
                &self.mass[span.clone()],
                &self.material[span],
            );
            let mut lanes = Lanes::default();
            // the touching candidates of a row (filled and read per row: set up once per block)
            let mut touch_q = [0u32; GATHER];
            for i in r.start - b0..r.end - b0 {
                let (xi, vi, wi, ri, mi, mti) = (pos[i], vel[i], om[i], rad[i], mass[i], mat[i]);
                let rows = lists.row_start[b0 + i] as usize - base
                    ..lists.row_start[b0 + i + 1] as usize - base;
                let mut q0 = rows.start;
                while q0 < rows.end {
                    let q1 = (q0 + GATHER).min(rows.end);
                    // (a) which candidates touch, without a branch on the answer (about half
                    // touch, so the branch would mispredict): their pair indices go to a short
                    // buffer whose fill count grows by 0 or 1
                    let mut nt = 0usize;
                    for q in q0..q1 {
                        let pj = partner[q];
                        let j = (pj & !TOUCHING) as usize - b0;
                        debug_assert!(j < pos.len());
                        // SAFETY: list entries of block b's rows are particle indices in blocks b
                        // and b + 1 (built by NeighbourList::build, or checked on restore).
                        let (xj, rj) = unsafe { (*pos.get_unchecked(j), *rad.get_unchecked(j)) };
                        let d = [xi[0] - xj[0], xi[1] - xj[1], xi[2] - xj[2]];
                        let r2 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
                        let rsum = ri + rj;
                        // (a NaN distance counts as touching, so that it reaches the forces)
                        let separated = r2 >= rsum * rsum;
                        let touching = !separated;
                        if touching != (pj & TOUCHING != 0) {
                            // a contact begins or ends (rare): on separation history is dropped
                            partner[q] = pj ^ TOUCHING;
                            if !touching {
                                history[q] = [0.0; 3];
                            }
                        }
                        touch_q[nt] = q as u32;
                        nt += touching as usize;
                    }
                    contacts += nt;
                    // (b) the touching ones into the lanes, in list order
                    for &q in &touch_q[..nt] {
                        let q = q as usize;
                        let j = (partner[q] & !TOUCHING) as usize - b0;
                        // SAFETY: as above, j < pos.len().
                        let (xj, rj, mj, vj, wj, mtj) = unsafe {
                            (
                                *pos.get_unchecked(j),
                                *rad.get_unchecked(j),
                                *mass.get_unchecked(j),
                                *vel.get_unchecked(j),
                                *om.get_unchecked(j),
                                *mat.get_unchecked(j),
                            )
                        };
                        // (d again: recomputing it from cache costs less than storing it for
                        // every candidate)
                        let d = [xi[0] - xj[0], xi[1] - xj[1], xi[2] - xj[2]];
                        let b = &mut lanes.batch;
                        let l = lanes.n;
                        for k in 0..3 {
                            b.d[k][l] = d[k];
                            b.v_rel[k][l] = vi[k] - vj[k];
                            b.w_i[k][l] = wi[k];
                            b.w_j[k][l] = wj[k];
                            b.history[k][l] = history[q][k];
                        }
                        b.r_i[l] = ri;
                        b.r_j[l] = rj;
                        b.m_i[l] = mi;
                        b.m_j[l] = mj;
                        lanes.material_pair[l] = self.mats.pair_index(mti, mtj);
                        lanes.pair[l] = q;
                        lanes.row[l] = i;
                        lanes.partner[l] = j;
                        lanes.n += 1;
                        if lanes.n == LANES {
                            max_ov = max_ov.max(
                                lanes.flush::<KICK>(history, sums, self.mats, self.dt, self.mode),
                            );
                        }
                    }
                    q0 = q1;
                }
            }
            max_ov = max_ov.max(lanes.flush::<KICK>(history, sums, self.mats, self.dt, self.mode));
            lanes.commit(sums);
        }
        // the blocks whose contact sums are now complete
        let done = if n_blocks == 1 {
            0..1
        } else if blk % 2 == 1 {
            (if blk == 1 { 0 } else { blk })..(blk + 2).min(n_blocks)
        } else {
            0..0
        };
        let mut stats = PassStats::default();
        for b in done {
            // SAFETY: see above; no block running now touches blocks blk and blk + 1 (or 0).
            stats.merge(&unsafe { self.run::<KICK, DRIFT>(lists.block_range(b)) });
        }
        (max_ov, contacts, stats)
    }

    /// [`ParticlePass::pair_block`] compiled for AVX-512F (twice the vector registers, so the
    /// gather loop spills less; the same operations, so the same bits).
    ///
    /// # Safety
    /// As [`ParticlePass::pair_block`], and the CPU must support AVX-512F.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx512f")]
    unsafe fn pair_block_avx512<const KICK: bool, const DRIFT: bool>(
        &self,
        lists: &PairLists,
        blk: usize,
    ) -> (f64, usize, PassStats) {
        self.pair_block::<KICK, DRIFT>(lists, blk)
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

/// A DEM system: particles, materials, container and the state of the time loop.
pub struct DemSystem {
    pub particles: Particles,
    pub materials: MaterialTable,
    pub container: BoxContainer,
    pub config: DemConfig,
    /// Time step \[s\].
    pub dt: f64,
    /// Steps done; the time is `step as f64 * dt` (no accumulated round-off).
    pub step: u64,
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
    pub stats: StepStats,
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

    /// Current time \[s\].
    pub fn time(&self) -> f64 {
        self.step as f64 * self.dt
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
            for k in 0..n {
                let max_d2 = match drifted.take() {
                    Some(m) => m,
                    None => s.initial_integrate(),
                };
                if !max_d2.is_finite() {
                    return Err(s.nonfinite_error());
                }
                if s.neighbours.needs_rebuild(max_d2) {
                    s.rebuild();
                }
                let t = (s.step + 1) as f64 * s.dt;
                if k + 1 < n {
                    drifted = Some(s.compute_forces::<true, true>(t));
                } else {
                    s.compute_forces::<true, false>(t);
                }
                s.step += 1;
                s.check_overlap()?;
            }
            Ok(())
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

    fn check_overlap(&self) -> Result<(), DemError> {
        let r = self.stats.max_overlap_ratio;
        if r.is_nan() || r > self.config.max_overlap_ratio {
            return Err(DemError::BlowUp {
                step: self.step,
                time: self.time(),
                what: format!(
                    "overlap {:.1} % of a radius exceeds the guard {:.1} %{} (time step too large, particles inserted overlapping, or a force blow-up)",
                    100.0 * self.stats.max_overlap_ratio,
                    100.0 * self.config.max_overlap_ratio,
                    self.worst_overlap()
                        .map_or(String::new(), |w| format!(" at {w}"))
                ),
            });
        }
        Ok(())
    }

    /// The pair (or particle and wall) with the largest overlap ratio δ/min(r): a text naming the
    /// particle ids, for the overlap guard's message.
    fn worst_overlap(&self) -> Option<String> {
        let p = &self.particles;
        let nl = &self.neighbours;
        let mut best: Option<(f64, String)> = None;
        let mut offer = |ratio: f64, what: &dyn Fn() -> String| {
            if best.as_ref().is_none_or(|(b, _)| ratio > *b) {
                best = Some((ratio, what()));
            }
        };
        if nl.row_start.len() == p.len() + 1 {
            for i in 0..p.len() {
                for q in nl.row(i) {
                    let j = nl.j(q);
                    let d = crate::vec3::sub(p.position[i], p.position[j]);
                    let dist = crate::vec3::dot(d, d).sqrt();
                    let delta = p.radius[i] + p.radius[j] - dist;
                    if delta > 0.0 {
                        let ratio = delta / p.radius[i].min(p.radius[j]);
                        offer(ratio, &|| {
                            format!("particles id {} and id {}", p.id[i], p.id[j])
                        });
                    }
                }
            }
        }
        let c = &self.container;
        let off = c.wall_offset(self.time());
        for i in 0..p.len() {
            let x = p.position[i];
            let r = p.radius[i];
            let lo = [c.lo[0], c.lo[1] + off, c.lo[2]];
            let hi = [c.hi[0], c.hi[1] + off, c.hi[2]];
            for k in 0..3 {
                let walls = [(2 * k, x[k] - lo[k]), (2 * k + 1, hi[k] - x[k])];
                for (w, gap) in walls {
                    let name = crate::container::WALL_NAMES[w];
                    if w == 3 && !c.lid {
                        continue;
                    }
                    let delta = r - gap;
                    if delta > 0.0 {
                        offer(delta / r, &|| {
                            format!("particle id {} and wall {name}", p.id[i])
                        });
                    }
                }
            }
        }
        best.map(|(_, w)| w)
    }

    /// Guard: every particle's position, velocity, angular velocity and force finite. Names the
    /// first particle and quantity that is not.
    pub fn check_finite(&self) -> Result<(), DemError> {
        let p = &self.particles;
        for i in 0..p.len() {
            for (name, v) in [
                ("position", p.position[i]),
                ("velocity", p.velocity[i]),
                ("angular velocity", p.omega[i]),
                ("force", p.force[i]),
                ("torque", p.torque[i]),
            ] {
                if !v.iter().all(|x| x.is_finite()) {
                    return Err(DemError::BlowUp {
                        step: self.step,
                        time: self.time(),
                        what: format!(
                            "non-finite {name} ({:e}, {:e}, {:e}) of particle id {}",
                            v[0], v[1], v[2], p.id[i]
                        ),
                    });
                }
            }
        }
        Ok(())
    }

    /// Guard: every particle inside the box (its centre not beyond a wall plane, nor above the top
    /// of an open box, by more than its radius). Names the first particle outside.
    pub fn check_inside(&self) -> Result<(), DemError> {
        let p = &self.particles;
        let c = &self.container;
        let off = c.wall_offset(self.time());
        let lo = [c.lo[0], c.lo[1] + off, c.lo[2]];
        let hi = [c.hi[0], c.hi[1] + off, c.hi[2]];
        for i in 0..p.len() {
            let x = p.position[i];
            let r = p.radius[i];
            let out = (0..3).find(|&k| !(x[k] >= lo[k] - r && x[k] <= hi[k] + r));
            if let Some(k) = out {
                let side = if x[k] > hi[k] + r {
                    ["x_high", "the top", "z_high"][k]
                } else {
                    ["x_low", "the bottom", "z_low"][k]
                };
                return Err(DemError::BlowUp {
                    step: self.step,
                    time: self.time(),
                    what: format!(
                        "particle id {} at ({:.3}, {:.3}, {:.3}) mm is outside the box ({} of [{:.3}, {:.3}] mm along {}, past {side}){}",
                        p.id[i],
                        1e3 * x[0],
                        1e3 * x[1],
                        1e3 * x[2],
                        1e3 * x[k],
                        1e3 * lo[k],
                        1e3 * hi[k],
                        ["x", "y", "z"][k],
                        if k == 1 && x[k] > hi[k] {
                            ": thrown out of the open top (vibration or gas too strong, or too little freeboard)"
                        } else {
                            ": through a wall (time step too large or a force blow-up)"
                        }
                    ),
                });
            }
        }
        Ok(())
    }

    /// The blow-up error of a step whose displacement came out non-finite: the first particle
    /// and quantity that is not finite ([`DemSystem::check_finite`]).
    fn nonfinite_error(&self) -> DemError {
        self.check_finite()
            .err()
            .unwrap_or_else(|| DemError::BlowUp {
                step: self.step,
                time: self.time(),
                what: "non-finite particle displacement".into(),
            })
    }

    /// (1) Half kick and drift; returns the largest squared displacement since the last build.
    fn initial_integrate(&mut self) -> f64 {
        let dt = self.dt;
        let half = 0.5 * dt;
        let n = self.particles.len();
        let p = &mut self.particles;
        let xb = &self.neighbours.x_build;
        let have_xb = xb.len() == n;
        let pos = SharedMut::new(&mut p.position);
        let vel = SharedMut::new(&mut p.velocity);
        let om = SharedMut::new(&mut p.omega);
        let (force, torque, inv_m, inv_i) = (&p.force, &p.torque, &p.inv_mass, &p.inv_inertia);
        map_chunks(n, |c| {
            let r = chunk_range(c, n);
            // SAFETY: chunks are disjoint ranges of the particle arrays.
            let (x, v, w) = unsafe {
                (
                    pos.slice(r.clone()),
                    vel.slice(r.clone()),
                    om.slice(r.clone()),
                )
            };
            let mut m2 = 0.0f64;
            for (k, i) in r.enumerate() {
                let a = half * inv_m[i];
                let b = half * inv_i[i];
                for d in 0..3 {
                    v[k][d] += a * force[i][d];
                    w[k][d] += b * torque[i][d];
                    x[k][d] += dt * v[k][d];
                }
                if have_xb {
                    let dx = [x[k][0] - xb[i][0], x[k][1] - xb[i][1], x[k][2] - xb[i][2]];
                    let d2 = dx[0] * dx[0] + dx[1] * dx[1] + dx[2] * dx[2];
                    if d2 > m2 || d2.is_nan() {
                        m2 = if d2.is_nan() { f64::INFINITY } else { d2 };
                    }
                }
            }
            m2
        })
        .into_iter()
        .fold(0.0, f64::max)
    }

    /// (2) Rebuilds the neighbour list, re-sorting the particles by cell every `resort_every` builds.
    fn rebuild(&mut self) {
        let rmax = self.particles.max_radius();
        let resort = self.config.resort_every > 0
            && self
                .neighbours
                .builds
                .is_multiple_of(self.config.resort_every);
        if resort {
            let order = self.neighbours.cell_order(&self.particles.position, rmax);
            self.particles.permute(&order);
            let wh: Vec<[Vec3; 3]> = order
                .iter()
                .map(|&o| self.wall_history[o as usize])
                .collect();
            self.wall_history = wh;
            self.wall_contact = order
                .iter()
                .map(|&o| self.wall_contact[o as usize])
                .collect();
            self.neighbours.build(
                &self.particles.position,
                &self.particles.radius,
                rmax,
                Some(&order),
            );
        } else {
            self.neighbours
                .build(&self.particles.position, &self.particles.radius, rmax, None);
        }
        // the sums are all zero between force evaluations: nothing to re-sort
        self.contact_sum
            .resize(self.particles.len(), ContactSum::default());
    }

    /// (3)+(4) Forces at time `t`: pairs, then per particle: contact sums, walls, gravity, external force;
    /// with `KICK` also the final half kick.
    /// With `DRIFT` also the next step's half kick and drift (see [`DemSystem::run`]); returns the
    /// largest squared displacement since the last list build after that drift (0 without).
    ///
    /// The per-particle work of a block runs as soon as its contact sums are complete, while its
    /// particles are still in cache: the sums of block b hold the pairs of blocks b − 1 and b, so
    /// after odd block o the blocks o and o + 1 are complete (and block 0 after block 1).
    /// No block running at the same time reads them (blocks o ± 2 read o ± 2 and o ± 2 + 1), and every
    /// particle goes through the same operations as in a separate pass: the result does not change.
    fn compute_forces<const KICK: bool, const DRIFT: bool>(&mut self, t: f64) -> f64 {
        let dt = self.dt;
        let mode = self.config.normal_mode;
        let n = self.particles.len();
        let p = &mut self.particles;
        let nl = &mut self.neighbours;
        let mats = &self.materials;

        let cont = &self.container;
        let wall_off = cont.wall_offset(t);
        let mut wall_pos = [
            cont.lo[0],
            cont.hi[0],
            cont.lo[1] + wall_off,
            cont.hi[1] + wall_off,
            cont.lo[2],
            cont.hi[2],
        ];
        if !cont.lid {
            wall_pos[3] = f64::INFINITY;
        }
        let pass = ParticlePass {
            sums: SharedMut::new(&mut self.contact_sum),
            x: SharedMut::new(&mut p.position),
            v: SharedMut::new(&mut p.velocity),
            w: SharedMut::new(&mut p.omega),
            f_out: SharedMut::new(&mut p.force),
            t_out: SharedMut::new(&mut p.torque),
            wall_history: SharedMut::new(&mut self.wall_history),
            wall_contact: SharedMut::new(&mut self.wall_contact),
            impulse: SharedMut::new(&mut p.drag_impulse),
            radius: &p.radius,
            mass: &p.mass,
            material: &p.material,
            inv_mass: &p.inv_mass,
            inv_inertia: &p.inv_inertia,
            external_force: &p.external_force,
            drag_coefficient: &p.drag_coefficient,
            fluid_velocity: &p.fluid_velocity,
            x_build: if nl.x_build.len() == n {
                &nl.x_build
            } else {
                &[]
            },
            wall_pos,
            wall_material: cont.wall_material,
            v_wall: cont.wall_velocity(t),
            g_eff: cont.effective_gravity(self.config.gravity, t),
            mats,
            dt,
            mode,
        };

        // --- pairs: each once, added to i (running sums) and to j, block by block; then the
        // per-particle work of the blocks whose sums are complete ---
        let block = nl.block;
        let n_blocks = n.div_ceil(block);
        let lists = PairLists {
            row_start: &nl.row_start,
            partner: SharedMut::new(&mut nl.partner),
            history: SharedMut::new(&mut nl.history),
            block,
            n,
            n_blocks,
        };
        #[cfg(target_arch = "x86_64")]
        let avx512 = crate::simd::avx512();
        let one = |blk: usize| {
            // SAFETY: the blocks of `lists`, in map_blocks_dataflow's order; AVX-512F checked
            // just above.
            unsafe {
                #[cfg(target_arch = "x86_64")]
                if avx512 {
                    return pass.pair_block_avx512::<KICK, DRIFT>(&lists, blk);
                }
                pass.pair_block::<KICK, DRIFT>(&lists, blk)
            }
        };
        let block_stats: Vec<(f64, usize, PassStats)> = map_blocks_dataflow(n_blocks, one);

        let mut stats = PassStats::default();
        let mut contacts = 0;
        for (m, c, s) in &block_stats {
            stats.merge(s);
            stats.max_overlap_ratio = stats.max_overlap_ratio.max(*m);
            contacts += c;
        }
        self.wall_load = stats.loads;
        self.stats = StepStats {
            max_overlap_ratio: stats.max_overlap_ratio,
            contacts,
        };
        stats.max_d2
    }

    /// The complete dynamic state as a checkpoint section (`dem`): particles (all arrays), contact
    /// history and neighbour lists, wall history, step counter. Restoring it into a system built
    /// from the same case continues bit for bit.
    pub fn save_state(&self) -> Vec<u8> {
        let p = &self.particles;
        let nl = &self.neighbours;
        let mut e = Encoder::default();
        e.u64(p.len() as u64);
        e.u64(self.step);
        e.f64(self.dt);
        e.u64(nl.builds);
        e.u64(u64::from(self.initialized));
        for a in [
            &p.position,
            &p.velocity,
            &p.omega,
            &p.force,
            &p.torque,
            &p.external_force,
            &p.fluid_velocity,
            &p.drag_impulse,
        ] {
            e.vec3s(a);
        }
        for a in [
            &p.drag_coefficient,
            &p.radius,
            &p.mass,
            &p.inv_mass,
            &p.inv_inertia,
        ] {
            e.f64s(a);
        }
        e.u8s(&p.material);
        e.u8s(&p.phase);
        e.u32s(&p.id);
        let wh: Vec<Vec3> = self
            .wall_history
            .iter()
            .flat_map(|s| s.iter().copied())
            .collect();
        e.vec3s(&wh);
        e.u32s(&nl.row_start);
        e.u32s(&nl.partner.iter().map(|p| p & !TOUCHING).collect::<Vec<_>>());
        e.u32s(
            &nl.partner
                .iter()
                .map(|p| u32::from(p & TOUCHING != 0))
                .collect::<Vec<_>>(),
        );
        e.vec3s(&nl.history);
        e.vec3s(&nl.x_build);
        e.vec3s(&self.wall_load);
        e.f64(self.stats.max_overlap_ratio);
        e.u64(self.stats.contacts as u64);
        e.0
    }

    /// Builds a system from a state written by [`DemSystem::save_state`] alone (no bed needed):
    /// the particles come from the state, materials, container and configuration from the case.
    pub fn restore(
        materials: MaterialTable,
        container: BoxContainer,
        config: DemConfig,
        data: &[u8],
    ) -> Result<Self, CheckpointError> {
        let mut head = Decoder::new("dem", data);
        let n = head.u64()? as usize;
        let _step = head.u64()?;
        let dt = head.f64()?;
        // placeholders of the right count, inside the box; load_state overwrites every array
        if n.checked_mul(Particles::bytes_per_particle())
            .is_none_or(|b| b > data.len())
        {
            return Err(CheckpointError::Mismatch {
                section: "dem".into(),
                what: format!("{n} particles do not fit in {} bytes", data.len()),
            });
        }
        let mut p = Particles::new();
        let centre = [0, 1, 2].map(|k| 0.5 * (container.lo[k] + container.hi[k]));
        let r = 0.25
            * (0..3)
                .map(|k| container.hi[k] - container.lo[k])
                .fold(f64::INFINITY, f64::min);
        for _ in 0..n {
            p.push(centre, r, 1.0, 0, 0);
        }
        let mismatch = |what: String| CheckpointError::Mismatch {
            section: "dem".into(),
            what,
        };
        let wanted = config.time_step;
        let fixed = DemConfig {
            time_step: TimeStep::Fixed(dt),
            ..config
        };
        let mut s =
            DemSystem::new(p, materials, container, fixed).map_err(|e| mismatch(e.to_string()))?;
        s.load_state(data)?;
        // the case's own time step, resolved with the restored particles, must be the saved one
        let t_r = Self::smallest_rayleigh_time(&s.particles, &s.materials);
        let own = timestep::resolve(wanted, t_r).map_err(|e| mismatch(e.to_string()))?;
        if own.to_bits() != dt.to_bits() {
            return Err(mismatch(format!(
                "dt = {dt:e} s, the case gives {own:e} s (a checkpoint of another case?)"
            )));
        }
        s.config.time_step = wanted;
        Ok(s)
    }

    /// Restores a state written by [`DemSystem::save_state`] into a system built from the same case.
    pub fn load_state(&mut self, data: &[u8]) -> Result<(), CheckpointError> {
        let mut d = Decoder::new("dem", data);
        let mismatch = |what: String| CheckpointError::Mismatch {
            section: "dem".into(),
            what,
        };
        let n = d.u64()? as usize;
        if n != self.particles.len() {
            return Err(mismatch(format!(
                "{n} particles, the case has {} (a checkpoint of another case?)",
                self.particles.len()
            )));
        }
        let step = d.u64()?;
        let dt = d.f64()?;
        if dt.to_bits() != self.dt.to_bits() {
            return Err(mismatch(format!(
                "dt = {dt:e} s, the case has {:e} s",
                self.dt
            )));
        }
        let builds = d.u64()?;
        let initialized = d.u64()? != 0;
        let mut v3 = Vec::new();
        for _ in 0..8 {
            v3.push(d.vec3s()?);
        }
        let mut f = Vec::new();
        for _ in 0..5 {
            f.push(d.f64s()?);
        }
        let material = d.u8s()?;
        let phase = d.u8s()?;
        let id = d.u32s()?;
        let wh = d.vec3s()?;
        let row_start = d.u32s()?;
        let js = d.u32s()?;
        let touching = d.u32s()?;
        let hist = d.vec3s()?;
        let x_build = d.vec3s()?;
        let wall_load = d.vec3s()?;
        let max_ov = d.f64()?;
        let contacts = d.u64()? as usize;
        d.finish()?;
        let per_particle_ok = v3.iter().all(|a| a.len() == n)
            && f.iter().all(|a| a.len() == n)
            && material.len() == n
            && phase.len() == n
            && id.len() == n
            && wh.len() == 3 * n;
        let np = js.len();
        let lists_ok = touching.len() == np
            && hist.len() == np
            && (row_start.is_empty() || row_start.len() == n + 1)
            && row_start.last().is_none_or(|&l| l as usize == np)
            && js.iter().all(|&j| (j as usize) < n)
            && wall_load.len() == 6;
        if !per_particle_ok || !lists_ok {
            return Err(mismatch("inconsistent array lengths or indices".into()));
        }
        // The lists are checked before anything of the system is replaced.
        let mut lists = NeighbourList::new(self.neighbours.skin);
        lists.row_start = row_start;
        if js.iter().any(|&j| j & TOUCHING != 0) || touching.iter().any(|&t| t > 1) {
            return Err(mismatch("a neighbour-list entry out of range".into()));
        }
        lists.partner = js
            .iter()
            .zip(&touching)
            .map(|(&j, &t)| if t != 0 { j | TOUCHING } else { j })
            .collect();
        lists.history = hist;
        if !lists.rows_are_valid(n) {
            return Err(mismatch(
                "a neighbour row is not a half list (i < j < N)".into(),
            ));
        }
        lists.block = lists.block_for_rows(n);
        let p = &mut self.particles;
        let mut it = v3.into_iter();
        p.position = it.next().unwrap();
        p.velocity = it.next().unwrap();
        p.omega = it.next().unwrap();
        p.force = it.next().unwrap();
        p.torque = it.next().unwrap();
        p.external_force = it.next().unwrap();
        p.fluid_velocity = it.next().unwrap();
        p.drag_impulse = it.next().unwrap();
        let mut it = f.into_iter();
        p.drag_coefficient = it.next().unwrap();
        p.radius = it.next().unwrap();
        p.mass = it.next().unwrap();
        p.inv_mass = it.next().unwrap();
        p.inv_inertia = it.next().unwrap();
        p.material = material;
        p.phase = phase;
        p.id = id;
        self.wall_history = wh.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect();
        self.wall_contact = self
            .wall_history
            .iter()
            .map(|h| (0..3).map(|a| u8::from(h[a] != [0.0; 3]) << a).sum())
            .collect();
        let nl = &mut self.neighbours;
        nl.row_start = lists.row_start;
        nl.partner = lists.partner;
        nl.history = lists.history;
        nl.block = lists.block;
        nl.x_build = x_build;
        nl.builds = builds;
        self.contact_sum = vec![ContactSum::default(); n];
        self.wall_load.copy_from_slice(&wall_load);
        self.stats = StepStats {
            max_overlap_ratio: max_ov,
            contacts,
        };
        self.step = step;
        self.initialized = initialized;
        Ok(())
    }

    /// The particle fields for VTK output ([`crate::io::vtk::write_vtu`]).
    pub fn particle_fields(&self) -> crate::io::ParticleFields<'_> {
        let p = &self.particles;
        crate::io::ParticleFields {
            position: &p.position,
            velocity: &p.velocity,
            omega: &p.omega,
            radius: &p.radius,
            phase: &p.phase,
            id: &p.id,
        }
    }

    /// Mean number of neighbour-list partners per particle (full count, i.e. 2 × pairs / N).
    pub fn neighbours_per_particle(&self) -> f64 {
        2.0 * self.neighbours.n_pairs() as f64 / self.particles.len().max(1) as f64
    }

    /// Bytes per particle: particle arrays, lists with history, contact sums, wall history.
    pub fn bytes_per_particle(&self) -> f64 {
        let n = self.particles.len().max(1);
        let total = Particles::bytes_per_particle() * n
            + self.neighbours.bytes()
            + self.contact_sum.capacity() * std::mem::size_of::<ContactSum>()
            + self.wall_history.capacity() * std::mem::size_of::<[Vec3; 3]>()
            + self.wall_contact.capacity();
        total as f64 / n as f64
    }

    /// Mean kinetic energy per particle \[J\] (fixed-order sum).
    pub fn mean_kinetic_energy(&self) -> f64 {
        self.particles.kinetic_energy() / self.particles.len().max(1) as f64
    }

    /// FNV-1a hash of the complete dynamic state (positions, velocities, spins, forces, ids and all
    /// contact history), for bitwise reproducibility checks.
    pub fn state_hash(&self) -> u64 {
        let mut h: u64 = 0xcbf29ce484222325;
        let mut eat = |x: u64| {
            for b in x.to_le_bytes() {
                h ^= b as u64;
                h = h.wrapping_mul(0x100000001b3);
            }
        };
        let p = &self.particles;
        for i in 0..p.len() {
            eat(p.id[i] as u64);
            for a in [
                p.position[i],
                p.velocity[i],
                p.omega[i],
                p.force[i],
                p.torque[i],
            ] {
                for x in a {
                    eat(x.to_bits());
                }
            }
            for s in &self.wall_history[i] {
                for x in s {
                    eat(x.to_bits());
                }
            }
        }
        let nl = &self.neighbours;
        for (q, h) in nl.history.iter().enumerate() {
            eat(nl.j(q) as u64);
            for &x in h {
                eat(x.to_bits());
            }
        }
        eat(self.step);
        h
    }
}
