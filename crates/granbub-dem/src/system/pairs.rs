//! The pair pass of a force evaluation: the touching pairs of a block of rows staged into
//! [`ContactBatch`] lanes, computed by the contact law eight at a time, and their force and torque
//! added to both particles (the row particle's share summed in registers).

use super::particle::{ContactSum, ParticlePass, PassStats};
use super::Law;
use crate::contact::batch::LANES;
use crate::contact::{contact_batch, ContactBatch, NormalForceMode, ParamLanes};
use crate::material::MaterialTable;
use crate::neighbour::TOUCHING;
use crate::parallel::{DataflowBlocks, SharedMut};
use crate::vec3::Vec3;
use std::ops::Range;

/// Candidates of one row tested at a time by the gather loop.
const GATHER: usize = 32;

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

/// The half list as the pair pass uses it: rows, partners and history, by the blocks of
/// [`DataflowBlocks`].
pub(super) struct PairLists<'a> {
    pub(super) row_start: &'a [u32],
    pub(super) partner: SharedMut<u32>,
    pub(super) history: SharedMut<Vec3>,
    /// The blocks of rows ([`crate::neighbour::NeighbourList::block`] rows each).
    pub(super) blocks: DataflowBlocks,
}

/// The particles of a block's span (blocks b and b + 1, [`DataflowBlocks::span`]) as the pair
/// pass reads them, indexed from the block's first row.
struct SpanParticles<'a> {
    pos: &'a [Vec3],
    vel: &'a [Vec3],
    om: &'a [Vec3],
    rad: &'a [f64],
    mass: &'a [f64],
    mat: &'a [u8],
}

/// The row particle of the candidates being tested, loaded once per row.
#[derive(Clone, Copy)]
struct RowParticle {
    /// Index in the span.
    i: usize,
    x: Vec3,
    v: Vec3,
    w: Vec3,
    r: f64,
    m: f64,
    mat: u8,
}

impl SpanParticles<'_> {
    /// The row particle `i` (index in the span).
    #[inline(always)]
    fn row(&self, i: usize) -> RowParticle {
        RowParticle {
            i,
            x: self.pos[i],
            v: self.vel[i],
            w: self.om[i],
            r: self.rad[i],
            m: self.mass[i],
            mat: self.mat[i],
        }
    }
}

/// Stage (a) of the pair pass: which candidates `qs` of row `row` touch, without a branch on the
/// answer (about half touch, so the branch would mispredict): their pair indices go to `touch_q`,
/// whose fill count (returned) grows by 0 or 1 per candidate. A contact that begins or ends flips
/// its flag; on separation its history is dropped. A NaN distance counts as touching, so that it
/// reaches the forces.
///
/// # Safety
/// Every partner of `qs`, less `b0`, indexes `span` (list entries of block b's rows are particles
/// of blocks b and b + 1: built by `NeighbourList::build`, or checked on restore).
#[inline(always)]
unsafe fn gather_touching(
    span: &SpanParticles,
    row: &RowParticle,
    (qs, b0): (Range<usize>, usize),
    partner: &mut [u32],
    history: &mut [Vec3],
    touch_q: &mut [u32; GATHER],
) -> usize {
    let (xi, ri) = (row.x, row.r);
    let mut nt = 0usize;
    for q in qs {
        let pj = partner[q];
        let j = (pj & !TOUCHING) as usize - b0;
        debug_assert!(j < span.pos.len());
        // SAFETY: j < span.pos.len() = span.rad.len() (the caller's contract).
        let (xj, rj) = unsafe { (*span.pos.get_unchecked(j), *span.rad.get_unchecked(j)) };
        let d = [xi[0] - xj[0], xi[1] - xj[1], xi[2] - xj[2]];
        let r2 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
        let rsum = ri + rj;
        let separated = r2 >= rsum * rsum;
        let touching = !separated;
        if touching != (pj & TOUCHING != 0) {
            // a contact begins or ends (rare)
            partner[q] = pj ^ TOUCHING;
            if !touching {
                history[q] = [0.0; 3];
            }
        }
        touch_q[nt] = q as u32;
        nt += touching as usize;
    }
    nt
}

impl Lanes {
    /// Stage (b) of the pair pass: the touching pair `q` of row `row` into the next lane (d again:
    /// recomputing it from cache costs less than storing it for every candidate). Returns whether
    /// the batch is full.
    ///
    /// # Safety
    /// As [`gather_touching`]: the partner of `q`, less `b0`, indexes `span`.
    #[inline(always)]
    unsafe fn stage(
        &mut self,
        span: &SpanParticles,
        row: &RowParticle,
        (q, b0): (usize, usize),
        (partner, history): (&[u32], &[Vec3]),
        mats: &MaterialTable,
        sums: &[ContactSum],
    ) -> bool {
        let j = (partner[q] & !TOUCHING) as usize - b0;
        debug_assert!(j < span.pos.len());
        // the flush adds the partner's share to sums[j], up to eight stages later: ask for it now
        crate::simd::prefetch(sums, j);
        // SAFETY: j indexes the span's arrays, all of its length (the caller's contract).
        let (xj, rj, mj, vj, wj, mtj) = unsafe {
            (
                *span.pos.get_unchecked(j),
                *span.rad.get_unchecked(j),
                *span.mass.get_unchecked(j),
                *span.vel.get_unchecked(j),
                *span.om.get_unchecked(j),
                *span.mat.get_unchecked(j),
            )
        };
        let (xi, vi, wi) = (row.x, row.v, row.w);
        let d = [xi[0] - xj[0], xi[1] - xj[1], xi[2] - xj[2]];
        let b = &mut self.batch;
        let l = self.n;
        for k in 0..3 {
            b.d[k][l] = d[k];
            b.v_rel[k][l] = vi[k] - vj[k];
            b.w_i[k][l] = wi[k];
            b.w_j[k][l] = wj[k];
            b.history[k][l] = history[q][k];
        }
        b.r_i[l] = row.r;
        b.r_j[l] = rj;
        b.m_i[l] = row.m;
        b.m_j[l] = mj;
        self.material_pair[l] = mats.pair_index(row.mat, mtj);
        self.pair[l] = q;
        self.row[l] = row.i;
        self.partner[l] = j;
        self.n += 1;
        self.n == LANES
    }
}

impl ParticlePass<'_> {
    /// The pairs of block `blk`, each once, added to both particles (the row particle's share
    /// summed in registers): per row, (a) [`gather_touching`] in groups of [`GATHER`] candidates,
    /// (b) the touching ones staged into the lanes in list order, flushed by eight through the
    /// contact law; then the per-particle work ([`ParticlePass::run`]) of the blocks whose contact
    /// sums are now complete. Returns the largest overlap ratio, the contacts, and the
    /// per-particle report.
    ///
    /// # Safety
    /// Called as the task of block `blk` of [`crate::parallel::map_blocks_dataflow`] over
    /// `lists.blocks`, with `self` and `lists` over the same particles and nothing else touching
    /// them (the aliasing argument of [`DataflowBlocks`]).
    #[inline(always)]
    pub(super) unsafe fn pair_block<const KICK: bool, const DRIFT: bool>(
        &self,
        lists: &PairLists,
        blk: usize,
    ) -> (f64, usize, PassStats) {
        let blocks = lists.blocks;
        let r = blocks.rows(blk);
        let span = blocks.span(blk);
        let b0 = r.start;
        let pr = lists.row_start[r.start] as usize..lists.row_start[r.end] as usize;
        let base = pr.start;
        let mut max_ov = 0.0f64;
        let mut contacts = 0usize;
        {
            // SAFETY: the pair entries of block blk's rows and the particles of its span, which
            // no other task running now touches ([`DataflowBlocks`]). Indexing into these
            // slices is bounds-checked, except the partner reads of the stages (a) and (b)
            // (`get_unchecked`, argued there).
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
            let particles = SpanParticles {
                pos,
                vel,
                om,
                rad: &self.radius[span.clone()],
                mass: &self.mass[span.clone()],
                mat: &self.material[span],
            };
            let mut lanes = Lanes::default();
            // the touching candidates of a row (filled and read per row: set up once per block)
            let mut touch_q = [0u32; GATHER];
            for i in r.start - b0..r.end - b0 {
                let row = particles.row(i);
                let rows = lists.row_start[b0 + i] as usize - base
                    ..lists.row_start[b0 + i + 1] as usize - base;
                let mut q0 = rows.start;
                while q0 < rows.end {
                    let q1 = (q0 + GATHER).min(rows.end);
                    // SAFETY: list entries of block blk's rows are particles of its span
                    // (NeighbourList::block; built by NeighbourList::build, or checked on restore).
                    let nt = unsafe {
                        gather_touching(
                            &particles,
                            &row,
                            (q0..q1, b0),
                            partner,
                            history,
                            &mut touch_q,
                        )
                    };
                    contacts += nt;
                    for &q in &touch_q[..nt] {
                        // SAFETY: as for (a).
                        let full = unsafe {
                            lanes.stage(
                                &particles,
                                &row,
                                (q as usize, b0),
                                (partner, history),
                                self.mats,
                                sums,
                            )
                        };
                        if full {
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
        let mut stats = PassStats::default();
        for b in blocks.completed_by(blk) {
            // SAFETY: the slices of the pairs above are gone; block b is touched by no other
            // task running now (point 3 of [`DataflowBlocks`]).
            stats.merge(&unsafe { self.run::<KICK, DRIFT>(blocks.rows(b)) });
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
    pub(super) unsafe fn pair_block_avx512<const KICK: bool, const DRIFT: bool>(
        &self,
        lists: &PairLists,
        blk: usize,
    ) -> (f64, usize, PassStats) {
        // SAFETY: the caller's contract.
        unsafe { self.pair_block::<KICK, DRIFT>(lists, blk) }
    }
}
