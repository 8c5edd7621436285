//! Neighbour search: cell lists + Verlet (half) lists with a skin, rebuilt when any particle has moved
//! more than half the skin since the last build; periodic spatial re-sort of the particles for cache
//! locality; tangential contact history carried across rebuilds and re-sorts.
//!
//! The list holds each pair once (i < j) as CSR rows, partners ascending. The force pass adds each
//! contact to both particles at once, in blocks of rows that are [`NeighbourList::block`] long:
//! the partners of a block's rows lie in that block or the next, so blocks that are not adjacent
//! can run in parallel, and with each odd block after its two even neighbours
//! ([`crate::parallel::map_blocks_dataflow`]) every particle's sum has a fixed order
//! (deterministic).

use crate::parallel::{chunk_range, map_chunks, CHUNK};
use crate::vec3::Vec3;

/// Bit of a [`NeighbourList::partner`] entry set when the pair touched at the last force
/// evaluation (its history may then be nonzero); the other bits are the partner index j.
pub const TOUCHING: u32 = 1 << 31;

/// The default Verlet skin \[m\]: the benchmark inputs' (`bench/peers/`); in coupled runs of the
/// reduced W* = 0.15 case no skin of 0.1-0.4 mm ran faster beyond the noise (docs/performance.md,
/// "The neighbour skin").
pub const DEFAULT_SKIN: f64 = 0.3e-3;

/// Verlet half list with history.
#[derive(Debug, Clone, Default)]
pub struct NeighbourList {
    /// Skin distance \[m\] of the next build.
    pub skin: f64,
    /// Skin the current lists were built with \[m\]: the rebuild test uses it, so a list
    /// restored from a checkpoint made with another skin stays complete until its next build.
    pub built_skin: f64,
    /// CSR row starts (len N+1).
    pub row_start: Vec<u32>,
    /// Partner j of every pair (rows one after the other, j ascending in a row), with the
    /// [`TOUCHING`] bit. Kept apart from the history so that the force pass streams 4 bytes per
    /// candidate and reads history only for pairs in contact.
    pub partner: Vec<u32>,
    /// Tangential history ξ of every pair as seen from the row particle i (ξ_ji = −ξ_ij).
    pub history: Vec<Vec3>,
    /// Rows per block of the force pass: at least [`CHUNK`] and at least the largest j − i of any
    /// pair, so that the pairs of rows in block b reach no further than block b + 1.
    pub block: usize,
    /// Positions at the last build.
    pub x_build: Vec<Vec3>,
    /// Number of builds so far.
    pub builds: u64,
    // scratch buffers reused across builds
    old_row_start: Vec<u32>,
    old_partner: Vec<u32>,
    old_history: Vec<Vec3>,
    cell_start: Vec<u32>,
    cell_particles: Vec<u32>,
    cell_of: Vec<u32>,
}

/// A uniform grid of cells covering the particles.
#[derive(Debug, Clone, Copy)]
struct Grid {
    origin: Vec3,
    inv_cell: f64,
    dims: [usize; 3],
    /// Axes from slowest to fastest in the cell index: the longest first, the shortest last
    /// (ties in axis order), so that a layer of cells of the slowest axis, the span of a
    /// particle's partners in storage order, holds as few particles as the box allows.
    order: [usize; 3],
}

impl Grid {
    fn new(pos: &[Vec3], cell: f64) -> Grid {
        let mut lo = [f64::INFINITY; 3];
        let mut hi = [f64::NEG_INFINITY; 3];
        for p in pos {
            for k in 0..3 {
                lo[k] = lo[k].min(p[k]);
                hi[k] = hi[k].max(p[k]);
            }
        }
        if pos.is_empty() {
            lo = [0.0; 3];
            hi = [0.0; 3];
        }
        let mut cell = cell;
        // keep the number of cells bounded (particles flying apart must not exhaust memory)
        let max_cells = (4 * pos.len()).max(1000) as f64;
        loop {
            let n: f64 = (0..3)
                .map(|k| ((hi[k] - lo[k]) / cell).floor() + 1.0)
                .product();
            if n <= max_cells {
                break;
            }
            cell *= 1.25;
        }
        let dims = [0, 1, 2].map(|k| (((hi[k] - lo[k]) / cell).floor() as usize) + 1);
        let mut order = [0, 1, 2];
        order.sort_by_key(|&k| std::cmp::Reverse(dims[k]));
        Grid {
            origin: lo,
            inv_cell: 1.0 / cell,
            dims,
            order,
        }
    }

    #[inline]
    fn coords(&self, p: Vec3) -> [usize; 3] {
        [0, 1, 2].map(|k| {
            let c = ((p[k] - self.origin[k]) * self.inv_cell) as isize;
            c.clamp(0, self.dims[k] as isize - 1) as usize
        })
    }

    #[inline]
    fn index(&self, c: [usize; 3]) -> usize {
        let [a, b, f] = self.order;
        (c[a] * self.dims[b] + c[b]) * self.dims[f] + c[f]
    }

    fn n_cells(&self) -> usize {
        self.dims[0] * self.dims[1] * self.dims[2]
    }
}

impl NeighbourList {
    /// An empty list with Verlet skin `skin` \[m\] (built on the first [`NeighbourList::build`]).
    pub fn new(skin: f64) -> Self {
        NeighbourList {
            skin,
            built_skin: skin,
            ..Default::default()
        }
    }

    /// Pairs in the half list (candidates within R_i + R_j + skin at the last build).
    pub fn n_pairs(&self) -> usize {
        self.partner.len()
    }

    /// Partner j of pair q.
    #[inline(always)]
    pub fn j(&self, q: usize) -> usize {
        (self.partner[q] & !TOUCHING) as usize
    }

    /// Whether pair q touched at the last force evaluation.
    #[inline(always)]
    pub fn touching(&self, q: usize) -> bool {
        self.partner[q] & TOUCHING != 0
    }

    /// Row of particle i.
    #[inline(always)]
    pub fn row(&self, i: usize) -> std::ops::Range<usize> {
        self.row_start[i] as usize..self.row_start[i + 1] as usize
    }

    /// Whether some particle moved more than half the skin of the current lists since their
    /// build (given max |Δx|²): then two particles may have closed the gap of a pair left out.
    pub fn needs_rebuild(&self, max_disp2: f64) -> bool {
        self.row_start.is_empty() || max_disp2 > 0.25 * self.built_skin * self.built_skin
    }

    /// Bins the particles into cells of edge `cell` and returns the cell order of the particles
    /// (a stable counting sort: particles of one cell keep their index order).
    pub fn cell_order(&mut self, pos: &[Vec3], max_radius: f64) -> Vec<u32> {
        let grid = Grid::new(pos, 2.0 * max_radius + self.skin);
        self.bin(pos, &grid);
        self.cell_particles.clone()
    }

    fn bin(&mut self, pos: &[Vec3], grid: &Grid) {
        let n = pos.len();
        let nc = grid.n_cells();
        self.cell_of.resize(n, 0);
        for (c, p) in self.cell_of.iter_mut().zip(pos) {
            *c = grid.index(grid.coords(*p)) as u32;
        }
        self.cell_start.clear();
        self.cell_start.resize(nc + 1, 0);
        for &c in &self.cell_of {
            self.cell_start[c as usize + 1] += 1;
        }
        for k in 0..nc {
            self.cell_start[k + 1] += self.cell_start[k];
        }
        self.cell_particles.resize(n, 0);
        let mut fill = self.cell_start.clone();
        for (i, &c) in self.cell_of.iter().enumerate() {
            self.cell_particles[fill[c as usize] as usize] = i as u32;
            fill[c as usize] += 1;
        }
    }

    /// Builds the list for the current positions. `old_of_new[i]` is the index that particle i had at
    /// the previous build (identity if the particles were not re-sorted); history of pairs that
    /// persist is carried over (negated where the pair's orientation flipped).
    ///
    /// The search runs in two parts when a few particles are much larger than the rest (a
    /// cluster of coarse particles in a bed, d* > 1): the particles up to the
    /// [`search_radius`] R_s look for each other in cells of edge 2 R_s + skin (27 cells each),
    /// and each larger particle looks for all its partners in as many of those cells as its reach
    /// R_i + R_max + skin spans. One grid sized for the largest particles would make every bulk
    /// particle test (2 R_max + skin)³ / (2 R_s + skin)³ times as many candidates (5.9x in the
    /// paper's d* = 2 case). The rows hold the same pairs either way (each row is sorted), so the
    /// list, and every bit of a run, do not depend on the split.
    pub fn build(
        &mut self,
        pos: &[Vec3],
        radius: &[f64],
        max_radius: f64,
        old_of_new: Option<&[u32]>,
    ) {
        let n = pos.len();
        let skin = self.skin;
        let r_small = search_radius(radius, max_radius, skin);
        let grid = Grid::new(pos, 2.0 * r_small + skin);
        self.bin(pos, &grid);

        assert!(
            n < TOUCHING as usize,
            "at most 2^31 - 1 particles ({n} given)"
        );
        std::mem::swap(&mut self.row_start, &mut self.old_row_start);
        std::mem::swap(&mut self.partner, &mut self.old_partner);
        std::mem::swap(&mut self.history, &mut self.old_history);
        let have_old = self.old_row_start.len() == n + 1;

        let cell_start = &self.cell_start;
        let cell_particles = &self.cell_particles;
        // the pairs of the large particles, as (row, partner), sorted
        let large_pairs = large_particle_pairs(
            pos,
            radius,
            max_radius,
            r_small,
            skin,
            &grid,
            cell_start,
            cell_particles,
        );

        // rows by chunk of particles: each chunk collects its candidates j > i (sorted by j)
        let old = OldLists {
            row_start: &self.old_row_start,
            partner: &self.old_partner,
            history: &self.old_history,
        };
        let chunks: Vec<(Vec<u32>, Vec<u32>, Vec<Vec3>)> = map_chunks(n, |c| {
            let r = chunk_range(c, n);
            let mut counts = Vec::with_capacity(r.len());
            let mut out: Vec<u32> = Vec::with_capacity(r.len() * 8);
            let mut hist: Vec<Vec3> = Vec::with_capacity(r.len() * 8);
            let mut e = large_pairs.partition_point(|p| (p.0 as usize) < r.start);
            for i in r {
                let start = out.len();
                let pi = pos[i];
                let ri = radius[i];
                if ri <= r_small {
                    let ci = grid.coords(pi);
                    let lo = ci.map(|x| x.saturating_sub(1));
                    let hi = [0, 1, 2].map(|k| (ci[k] + 1).min(grid.dims[k] - 1));
                    let [oa, ob, of] = grid.order;
                    for ca in lo[oa]..=hi[oa] {
                        for cb in lo[ob]..=hi[ob] {
                            // the cells along the fastest axis are contiguous in the index
                            let mut c = [0; 3];
                            (c[oa], c[ob], c[of]) = (ca, cb, lo[of]);
                            let a = grid.index(c);
                            c[of] = hi[of];
                            let b = grid.index(c);
                            for &j in
                                &cell_particles[cell_start[a] as usize..cell_start[b + 1] as usize]
                            {
                                let j = j as usize;
                                if j <= i || radius[j] > r_small {
                                    continue;
                                }
                                let d = [pos[j][0] - pi[0], pos[j][1] - pi[1], pos[j][2] - pi[2]];
                                let cut = ri + radius[j] + skin;
                                if d[0] * d[0] + d[1] * d[1] + d[2] * d[2] < cut * cut {
                                    out.push(j as u32);
                                }
                            }
                        }
                    }
                }
                while e < large_pairs.len() && large_pairs[e].0 as usize == i {
                    out.push(large_pairs[e].1);
                    e += 1;
                }
                out[start..].sort_unstable();
                for s in &mut out[start..] {
                    // a carried pair keeps its history; it counts as touching so that a
                    // separation at the next force evaluation clears the history
                    let h = if have_old {
                        old.carried_history(i, *s as usize, old_of_new)
                    } else {
                        [0.0; 3]
                    };
                    if h != [0.0; 3] {
                        *s |= TOUCHING;
                    }
                    hist.push(h);
                }
                counts.push((out.len() - start) as u32);
            }
            (counts, out, hist)
        });

        // the previous lists were only needed for the history carry-over: free them
        self.old_partner = Vec::new();
        self.old_history = Vec::new();
        self.old_row_start = Vec::new();
        let total: usize = chunks.iter().map(|(_, o, _)| o.len()).sum();
        self.row_start.clear();
        self.row_start.reserve_exact(n + 1);
        self.row_start.push(0);
        self.partner = Vec::with_capacity(total);
        self.history = Vec::with_capacity(total);
        let mut acc = 0u32;
        for (counts, out, hist) in &chunks {
            for &c in counts {
                acc += c;
                self.row_start.push(acc);
            }
            self.partner.extend_from_slice(out);
            self.history.extend_from_slice(hist);
        }

        self.block = self.block_for_rows(n);
        self.x_build.clear();
        self.x_build.extend_from_slice(pos);
        self.builds += 1;
        self.built_skin = skin;
    }

    /// Whether the rows are a valid half list for `n` particles: `row_start` ascending from 0 to
    /// the number of pairs, and the partners j of row i strictly ascending with i < j < n (the force
    /// pass relies on it: no pair twice, no pair outside its block and the next). Checked on lists
    /// read back from a checkpoint.
    pub fn rows_are_valid(&self, n: usize) -> bool {
        if self.row_start.is_empty() {
            return self.partner.is_empty() && self.history.is_empty();
        }
        let j = |p: &u32| (p & !TOUCHING) as usize;
        self.row_start.len() == n + 1
            && self.row_start[0] == 0
            && self.row_start[n] as usize == self.partner.len()
            && self.history.len() == self.partner.len()
            && self.row_start.windows(2).all(|w| w[0] <= w[1])
            && (0..n).all(|i| {
                let row = &self.partner[self.row(i)];
                row.windows(2).all(|w| j(&w[0]) < j(&w[1]))
                    && row.iter().all(|p| j(p) > i && j(p) < n)
            })
    }

    /// Rows per block for the current rows of `n` particles: max([`CHUNK`], max over pairs of
    /// j − i). Rows i in block b = [bS, (b+1)S) have partners j ≤ i + S < (b+2)S.
    pub fn block_for_rows(&self, n: usize) -> usize {
        let span = (0..n.min(self.row_start.len().saturating_sub(1)))
            .map(|i| {
                self.partner[self.row(i)]
                    .iter()
                    .map(|&p| (p & !TOUCHING) as usize - i)
                    .max()
                    .unwrap_or(0)
            })
            .max()
            .unwrap_or(0);
        span.max(CHUNK)
    }

    /// Bytes held per particle by the list (capacity, including history and scratch).
    pub fn bytes(&self) -> usize {
        let u = std::mem::size_of::<u32>();
        let h = std::mem::size_of::<Vec3>();
        (self.row_start.capacity() + self.old_row_start.capacity()) * u
            + (self.partner.capacity() + self.old_partner.capacity()) * u
            + (self.history.capacity() + self.old_history.capacity()) * h
            + self.x_build.capacity() * std::mem::size_of::<Vec3>()
            + (self.cell_start.capacity()
                + self.cell_particles.capacity()
                + self.cell_of.capacity())
                * u
    }
}

/// At most this share of the particles (1/16) is searched as large by [`NeighbourList::build`].
const LARGE_SHARE_DENOMINATOR: usize = 16;

/// The radius R_s up to which [`NeighbourList::build`] searches particles in the fine grid: the
/// radius of rank n − n/16 (so at most one particle in 16 is larger), or R_max where that grid's
/// cells (2 R_s + skin) would not be at least a quarter smaller than those of one grid for all
/// (2 R_max + skin): then the second search would cost more than the (3/4)³ of the candidates
/// it saves. A bed of one material's size spread (0.9-1.1 d) is thus one grid, a bed with a
/// cluster of coarse particles two.
pub fn search_radius(radius: &[f64], max_radius: f64, skin: f64) -> f64 {
    let n = radius.len();
    if n < LARGE_SHARE_DENOMINATOR {
        return max_radius;
    }
    let mut r = radius.to_vec();
    let k = n - 1 - n / LARGE_SHARE_DENOMINATOR;
    let (_, &mut r_s, _) = r.select_nth_unstable_by(k, f64::total_cmp);
    if 2.0 * r_s + skin <= 0.75 * (2.0 * max_radius + skin) {
        r_s
    } else {
        max_radius
    }
}

/// Every pair with a particle larger than `r_small`, as (i, j) with i < j, sorted: each large
/// particle scans the cells within its reach R_i + R_max + skin and keeps the partners within
/// R_i + R_j + skin; a pair of two large particles is kept by the lower index.
#[allow(clippy::too_many_arguments)]
fn large_particle_pairs(
    pos: &[Vec3],
    radius: &[f64],
    max_radius: f64,
    r_small: f64,
    skin: f64,
    grid: &Grid,
    cell_start: &[u32],
    cell_particles: &[u32],
) -> Vec<(u32, u32)> {
    let large: Vec<u32> = (0..pos.len() as u32)
        .filter(|&i| radius[i as usize] > r_small)
        .collect();
    let mut pairs: Vec<(u32, u32)> = map_chunks(large.len(), |c| {
        let mut out = Vec::new();
        for &b in &large[chunk_range(c, large.len())] {
            let b = b as usize;
            let (pb, rb) = (pos[b], radius[b]);
            // |Δx| < k h puts the partner's cell at most k cells away on each axis
            let k = ((rb + max_radius + skin) * grid.inv_cell).ceil() as usize;
            let cb = grid.coords(pb);
            let lo = cb.map(|x| x.saturating_sub(k));
            let hi = [0, 1, 2].map(|a| (cb[a] + k).min(grid.dims[a] - 1));
            let [oa, ob, of] = grid.order;
            for ca in lo[oa]..=hi[oa] {
                for cc in lo[ob]..=hi[ob] {
                    let mut c = [0; 3];
                    (c[oa], c[ob], c[of]) = (ca, cc, lo[of]);
                    let first = grid.index(c);
                    c[of] = hi[of];
                    let last = grid.index(c);
                    for &j in
                        &cell_particles[cell_start[first] as usize..cell_start[last + 1] as usize]
                    {
                        let j = j as usize;
                        if j == b || (radius[j] > r_small && j < b) {
                            continue;
                        }
                        let d = [pos[j][0] - pb[0], pos[j][1] - pb[1], pos[j][2] - pb[2]];
                        let cut = rb + radius[j] + skin;
                        if d[0] * d[0] + d[1] * d[1] + d[2] * d[2] < cut * cut {
                            out.push((b.min(j) as u32, b.max(j) as u32));
                        }
                    }
                }
            }
        }
        out
    })
    .concat();
    pairs.sort_unstable();
    pairs
}

/// The lists of the previous build, for the history carry-over.
struct OldLists<'a> {
    row_start: &'a [u32],
    partner: &'a [u32],
    history: &'a [Vec3],
}

impl OldLists<'_> {
    /// History of the pair (i, j) (new indices) at the previous build, oriented as (i, j).
    #[inline]
    fn carried_history(&self, i: usize, j: usize, old_of_new: Option<&[u32]>) -> Vec3 {
        let (oi, oj) = match old_of_new {
            Some(m) => (m[i] as usize, m[j] as usize),
            None => (i, j),
        };
        let (a, b, sign) = if oi < oj {
            (oi, oj, 1.0)
        } else {
            (oj, oi, -1.0)
        };
        let row = self.row_start[a] as usize..self.row_start[a + 1] as usize;
        match self.partner[row.clone()].binary_search_by_key(&(b as u32), |p| p & !TOUCHING) {
            Ok(k) => {
                let h = self.history[row.start + k];
                [sign * h[0], sign * h[1], sign * h[2]]
            }
            Err(_) => [0.0; 3],
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    /// The half list holds exactly the pairs within R_i + R_j + skin (against all pairs), each
    /// once with j > i and partners ascending, in boxes elongated along each axis in turn (the
    /// cell order puts the longest axis slowest, so each box takes another order), for a bed of
    /// one size spread (one grid) and for the same bed with 3 % of particles 2.3-2.9 times as
    /// large (the two-part search of the large particles' pairs).
    #[test]
    fn list_holds_exactly_the_pairs_within_the_cutoff_in_any_cell_order() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let skin = 0.3e-3;
        for large_share in [0.0, 0.03] {
            for long_axis in 0..3 {
                let mut extent = [8e-3; 3];
                extent[long_axis] = 40e-3;
                let n = 1500;
                let pos: Vec<Vec3> = (0..n)
                    .map(|_| [0, 1, 2].map(|k| rng.gen_range(0.0..extent[k])))
                    .collect();
                let radius: Vec<f64> = (0..n)
                    .map(|_| {
                        if rng.gen_bool(large_share) {
                            rng.gen_range(1.6e-3..2.0e-3)
                        } else {
                            rng.gen_range(0.4e-3..0.7e-3)
                        }
                    })
                    .collect();
                let r_max = radius.iter().cloned().fold(0.0, f64::max);
                let grid = Grid::new(&pos, 2.0 * r_max + skin);
                assert_eq!(grid.order[0], long_axis, "longest axis slowest");
                let r_s = search_radius(&radius, r_max, skin);
                if large_share > 0.0 {
                    assert!(r_s < 0.7e-3, "two-part search: R_s {r_s} of R_max {r_max}");
                } else {
                    assert_eq!(r_s, r_max, "one size spread: one grid");
                }
                let mut nl = NeighbourList::new(skin);
                nl.build(&pos, &radius, r_max, None);
                let mut want = 0;
                for i in 0..n {
                    let row: Vec<usize> = nl.row(i).map(|q| nl.j(q)).collect();
                    assert!(row.windows(2).all(|w| w[0] < w[1]), "row {i} ascending");
                    let expect: Vec<usize> = (i + 1..n)
                        .filter(|&j| {
                            let d2: f64 = (0..3).map(|k| (pos[i][k] - pos[j][k]).powi(2)).sum();
                            let cut = radius[i] + radius[j] + skin;
                            d2 < cut * cut
                        })
                        .collect();
                    want += expect.len();
                    assert_eq!(row, expect, "row {i}, long axis {long_axis}");
                }
                assert!(
                    want > 2 * n,
                    "the test bed must be dense enough ({want} pairs)"
                );
                assert_eq!(nl.n_pairs(), want);
            }
        }
    }
}
