//! Neighbour search: cell lists + Verlet (half) lists with a skin, rebuilt when any particle has moved
//! more than half the skin since the last build; periodic spatial re-sort of the particles for cache
//! locality; tangential contact history carried across rebuilds and re-sorts.
//!
//! The list holds each pair once (i < j) as CSR rows; a reverse CSR lets every particle gather the
//! forces of the pairs where it is `j`, so that summation order is fixed (deterministic).

use crate::parallel::{chunk_range, map_chunks};
use crate::vec3::Vec3;

/// One candidate pair of the half list: the partner `j` and the tangential history ξ of the contact
/// as seen from the row particle i (ξ_ji = −ξ_ij).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct PairSlot {
    pub j: u32,
    /// 1 if the pair touched at the last force evaluation (its stored forces are then nonzero).
    pub touching: u32,
    pub history: Vec3,
}

/// Verlet half list with history.
#[derive(Debug, Clone, Default)]
pub struct NeighbourList {
    /// Skin distance \[m\].
    pub skin: f64,
    /// CSR row starts (len N+1).
    pub row_start: Vec<u32>,
    /// Pairs of all rows.
    pub pairs: Vec<PairSlot>,
    /// Reverse CSR: the pairs (i, j) with i < j listed under j; `rev_slot[p]` is the position of pair
    /// p in that listing, so that the force kernel writes j's share where j reads it contiguously.
    pub rev_start: Vec<u32>,
    pub rev_slot: Vec<u32>,
    /// Positions at the last build.
    pub x_build: Vec<Vec3>,
    /// Number of builds so far.
    pub builds: u64,
    // scratch buffers reused across builds
    old_row_start: Vec<u32>,
    old_pairs: Vec<PairSlot>,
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
        Grid {
            origin: lo,
            inv_cell: 1.0 / cell,
            dims,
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
        // y (vertical) slowest, then z, then x fastest: cells of one layer are contiguous
        (c[1] * self.dims[2] + c[2]) * self.dims[0] + c[0]
    }

    fn n_cells(&self) -> usize {
        self.dims[0] * self.dims[1] * self.dims[2]
    }
}

impl NeighbourList {
    pub fn new(skin: f64) -> Self {
        NeighbourList {
            skin,
            ..Default::default()
        }
    }

    /// Pairs in the half list (candidates within R_i + R_j + skin at the last build).
    pub fn n_pairs(&self) -> usize {
        self.pairs.len()
    }

    /// Row of particle i.
    #[inline(always)]
    pub fn row(&self, i: usize) -> std::ops::Range<usize> {
        self.row_start[i] as usize..self.row_start[i + 1] as usize
    }

    /// Whether some particle moved more than skin/2 since the last build (given max |Δx|²).
    pub fn needs_rebuild(&self, max_disp2: f64) -> bool {
        self.row_start.is_empty() || max_disp2 > 0.25 * self.skin * self.skin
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
    pub fn build(
        &mut self,
        pos: &[Vec3],
        radius: &[f64],
        max_radius: f64,
        old_of_new: Option<&[u32]>,
    ) {
        let n = pos.len();
        let skin = self.skin;
        let grid = Grid::new(pos, 2.0 * max_radius + skin);
        self.bin(pos, &grid);

        std::mem::swap(&mut self.row_start, &mut self.old_row_start);
        std::mem::swap(&mut self.pairs, &mut self.old_pairs);
        let have_old = self.old_row_start.len() == n + 1;

        // rows by chunk of particles: each chunk collects its candidates j > i (sorted by j)
        let cell_start = &self.cell_start;
        let cell_particles = &self.cell_particles;
        let old_row_start = &self.old_row_start;
        let old_pairs = &self.old_pairs;
        let chunks: Vec<(Vec<u32>, Vec<PairSlot>)> = map_chunks(n, |c| {
            let r = chunk_range(c, n);
            let mut counts = Vec::with_capacity(r.len());
            let mut out: Vec<PairSlot> = Vec::with_capacity(r.len() * 8);
            for i in r {
                let start = out.len();
                let pi = pos[i];
                let ri = radius[i];
                let ci = grid.coords(pi);
                let lo = ci.map(|x| x.saturating_sub(1));
                let hi = [0, 1, 2].map(|k| (ci[k] + 1).min(grid.dims[k] - 1));
                for cy in lo[1]..=hi[1] {
                    for cz in lo[2]..=hi[2] {
                        let a = grid.index([lo[0], cy, cz]);
                        let b = grid.index([hi[0], cy, cz]);
                        for &j in
                            &cell_particles[cell_start[a] as usize..cell_start[b + 1] as usize]
                        {
                            let j = j as usize;
                            if j <= i {
                                continue;
                            }
                            let d = [pos[j][0] - pi[0], pos[j][1] - pi[1], pos[j][2] - pi[2]];
                            let cut = ri + radius[j] + skin;
                            if d[0] * d[0] + d[1] * d[1] + d[2] * d[2] < cut * cut {
                                out.push(PairSlot {
                                    j: j as u32,
                                    touching: 0,
                                    history: [0.0; 3],
                                });
                            }
                        }
                    }
                }
                out[start..].sort_unstable_by_key(|s| s.j);
                if have_old {
                    for s in &mut out[start..] {
                        // a carried pair keeps its history; it counts as touching so that a
                        // separation at the next force evaluation clears the history
                        s.history =
                            carried_history(i, s.j as usize, old_of_new, old_row_start, old_pairs);
                        s.touching = u32::from(s.history != [0.0; 3]);
                    }
                }
                counts.push((out.len() - start) as u32);
            }
            (counts, out)
        });

        // the previous lists were only needed for the history carry-over: free them
        self.old_pairs = Vec::new();
        self.old_row_start = Vec::new();
        let total: usize = chunks.iter().map(|(_, o)| o.len()).sum();
        self.row_start.clear();
        self.row_start.reserve_exact(n + 1);
        self.row_start.push(0);
        self.pairs = Vec::with_capacity(total);
        let mut acc = 0u32;
        for (counts, out) in &chunks {
            for &c in counts {
                acc += c;
                self.row_start.push(acc);
            }
            self.pairs.extend_from_slice(out);
        }

        self.build_reverse(n);
        self.x_build.clear();
        self.x_build.extend_from_slice(pos);
        self.builds += 1;
    }

    /// Whether the rows are a valid half list for `n` particles: `row_start` ascending from 0 to
    /// the number of pairs, and every partner j of row i with i < j < n (the force pass relies on
    /// it). Checked on lists read back from a checkpoint.
    pub fn rows_are_valid(&self, n: usize) -> bool {
        if self.row_start.is_empty() {
            return self.pairs.is_empty();
        }
        self.row_start.len() == n + 1
            && self.row_start[0] == 0
            && self.row_start[n] as usize == self.pairs.len()
            && self.row_start.windows(2).all(|w| w[0] <= w[1])
            && (0..n).all(|i| {
                self.pairs[self.row(i)]
                    .iter()
                    .all(|s| (s.j as usize) > i && (s.j as usize) < n)
            })
    }

    /// Builds the reverse CSR from the rows: pairs (i, j) listed under j, in pair order.
    pub fn build_reverse(&mut self, n: usize) {
        self.rev_start.clear();
        self.rev_start.resize(n + 1, 0);
        for s in &self.pairs {
            self.rev_start[s.j as usize + 1] += 1;
        }
        for k in 0..n {
            self.rev_start[k + 1] += self.rev_start[k];
        }
        self.rev_slot.clear();
        self.rev_slot.reserve_exact(self.pairs.len());
        self.rev_slot.resize(self.pairs.len(), 0);
        self.rev_slot
            .shrink_to(self.pairs.len() + self.pairs.len() / 8);
        let mut fill: Vec<u32> = self.rev_start[..n].to_vec();
        for (p, s) in self.pairs.iter().enumerate() {
            let j = s.j as usize;
            self.rev_slot[p] = fill[j];
            fill[j] += 1;
        }
    }

    /// Bytes held per particle by the list (capacity, including history and scratch).
    pub fn bytes(&self) -> usize {
        let u = std::mem::size_of::<u32>();
        let s = std::mem::size_of::<PairSlot>();
        (self.row_start.capacity() + self.old_row_start.capacity() + self.rev_start.capacity()) * u
            + (self.pairs.capacity() + self.old_pairs.capacity()) * s
            + self.rev_slot.capacity() * u
            + self.x_build.capacity() * std::mem::size_of::<Vec3>()
            + (self.cell_start.capacity()
                + self.cell_particles.capacity()
                + self.cell_of.capacity())
                * u
    }
}

/// History of the pair (i, j) (new indices) at the previous build, oriented as (i, j).
#[inline]
fn carried_history(
    i: usize,
    j: usize,
    old_of_new: Option<&[u32]>,
    old_row_start: &[u32],
    old_pairs: &[PairSlot],
) -> Vec3 {
    let (oi, oj) = match old_of_new {
        Some(m) => (m[i] as usize, m[j] as usize),
        None => (i, j),
    };
    let (a, b, sign) = if oi < oj {
        (oi, oj, 1.0)
    } else {
        (oj, oi, -1.0)
    };
    let row = &old_pairs[old_row_start[a] as usize..old_row_start[a + 1] as usize];
    match row.binary_search_by_key(&(b as u32), |s| s.j) {
        Ok(k) => {
            let h = row[k].history;
            [sign * h[0], sign * h[1], sign * h[2]]
        }
        Err(_) => [0.0; 3],
    }
}
