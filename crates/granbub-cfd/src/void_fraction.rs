//! Void fraction and the particle ↔ cell weights that also distribute the drag to the gas and
//! interpolate the gas to the particles (docs/physics.md §4).
//!
//! - "divided" (default, cfdemCoupling `divided`): each sphere is 29 equal-volume pieces, one at
//!   the centre and two shells of 14 (6 on the ±axes, 8 on the diagonals) at 0.628 R and 0.909 R;
//!   each piece's volume goes to the cell that holds it;
//! - "centre": the whole volume goes to the cell of the centre.
//!
//! ε is floored at 0.1 (configurable); the solid volume the floor drops is counted.

use crate::grid::Grid;
use rayon::prelude::*;

/// Radius of the inner shell of the divided scheme, in units of R.
pub const INNER_SHELL: f64 = 0.628;
/// Radius of the outer shell of the divided scheme, in units of R.
pub const OUTER_SHELL: f64 = 0.909;
/// Default floor of ε (cfdemCoupling's minimum void fraction 0.1).
pub const DEFAULT_FLOOR: f64 = 0.1;

/// How a particle's volume is given to the gas cells.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum VoidFractionScheme {
    /// 29 equal-volume pieces, each to the cell that holds it (cfdemCoupling `divided`, default).
    #[default]
    Divided,
    /// The whole volume to the cell of the centre.
    Centre,
}

impl VoidFractionScheme {
    /// The scheme of a name in case files: `divided`, `centre` (or `center`).
    pub fn parse(s: &str) -> Option<Self> {
        match s {
            "divided" => Some(Self::Divided),
            "centre" | "center" => Some(Self::Centre),
            _ => None,
        }
    }
}

/// The 29 piece offsets of the divided scheme in units of R.
pub fn divided_offsets() -> [[f64; 3]; 29] {
    let mut o = [[0.0; 3]; 29];
    let s3 = 1.0 / 3f64.sqrt();
    let mut k = 1;
    for r in [INNER_SHELL, OUTER_SHELL] {
        for d in 0..3 {
            for sg in [-1.0, 1.0] {
                o[k][d] = sg * r;
                k += 1;
            }
        }
        for sx in [-1.0, 1.0] {
            for sy in [-1.0, 1.0] {
                for sz in [-1.0, 1.0] {
                    o[k] = [sx * r * s3, sy * r * s3, sz * r * s3];
                    k += 1;
                }
            }
        }
    }
    o
}

/// Per-particle cell weights (fractions of the particle volume per cell, summing to 1), stored
/// flat: particle j owns entries `start[j]..start[j+1]`.
#[derive(Debug, Clone, Default)]
pub struct ParticleWeights {
    /// Start of each particle's entries (one more than the particles).
    pub start: Vec<usize>,
    /// Cell of each entry.
    pub cell: Vec<u32>,
    /// Fraction of the particle's volume in that cell.
    pub weight: Vec<f64>,
}

impl ParticleWeights {
    /// The (cell, weight) entries of particle j.
    pub fn entries(&self, j: usize) -> impl Iterator<Item = (usize, f64)> + '_ {
        let r = self.start[j]..self.start[j + 1];
        self.cell[r.clone()]
            .iter()
            .zip(&self.weight[r])
            .map(|(&c, &w)| (c as usize, w))
    }
    /// Number of particles.
    pub fn len(&self) -> usize {
        self.start.len().saturating_sub(1)
    }
    /// True without particles.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// The weights of every particle under a scheme.
///
/// The divided scheme needs the cell of each of the 29 pieces; pieces lie within 0.909 R of the
/// centre, so for R < h/2 each is in the centre's cell or a neighbour: the shift per axis is found
/// by comparing the piece offset with the distances to the centre cell's faces (the same answer as
/// locating the piece, without divisions), and a sphere whose outer shell stays inside its cell
/// takes a single entry of weight 1.
pub fn weights(
    g: &Grid,
    position: &[[f64; 3]],
    radius: &[f64],
    scheme: VoidFractionScheme,
) -> ParticleWeights {
    let offs = divided_offsets();
    let h = g.h;
    // per particle: (centre cell, counts of the 27 neighbour cells) or a single cell
    let per: Vec<(u32, [u8; 27], bool)> = position
        .par_iter()
        .zip(radius.par_iter())
        .map(|(x, &r)| {
            let ijk = g.locate(*x);
            let centre = g.cell(ijk[0], ijk[1], ijk[2]) as u32;
            let mut counts = [0u8; 27];
            if scheme == VoidFractionScheme::Centre || OUTER_SHELL * r >= 0.5 * h {
                if scheme == VoidFractionScheme::Centre {
                    return (centre, counts, true);
                }
                // large spheres: locate every piece (general path)
                for o in &offs {
                    let q = g.locate([x[0] + r * o[0], x[1] + r * o[1], x[2] + r * o[2]]);
                    let mut k = 0usize;
                    for d in (0..3).rev() {
                        let s = (q[d] as i64 - ijk[d] as i64).clamp(-1, 1);
                        k = 3 * k + (s + 1) as usize;
                    }
                    counts[k] += 1;
                }
                return (centre, counts, false);
            }
            let mut lo = [0.0; 3];
            let mut hi = [0.0; 3];
            let mut inside = true;
            for d in 0..3 {
                let c0 = g.origin[d] + ijk[d] as f64 * h;
                // distances to the cell faces; a face on the domain boundary never shifts
                lo[d] = if ijk[d] == 0 {
                    f64::INFINITY
                } else {
                    x[d] - c0
                };
                hi[d] = if ijk[d] + 1 == g.n[d] {
                    f64::INFINITY
                } else {
                    c0 + h - x[d]
                };
                let reach = OUTER_SHELL * r;
                if reach >= lo[d] || reach >= hi[d] {
                    inside = false;
                }
            }
            if inside {
                return (centre, counts, true);
            }
            for o in &offs {
                let mut k = 0usize;
                for d in (0..3).rev() {
                    let dx = r * o[d];
                    let s = if dx < -lo[d] {
                        0
                    } else if dx >= hi[d] {
                        2
                    } else {
                        1
                    };
                    k = 3 * k + s;
                }
                counts[k] += 1;
            }
            (centre, counts, false)
        })
        .collect();
    let nx = g.n[0] as i64;
    let nxy = (g.n[0] * g.n[1]) as i64;
    let mut w = ParticleWeights {
        start: Vec::with_capacity(per.len() + 1),
        cell: Vec::with_capacity(2 * per.len()),
        weight: Vec::with_capacity(2 * per.len()),
    };
    w.start.push(0);
    for (centre, counts, single) in &per {
        if *single {
            w.cell.push(*centre);
            w.weight.push(1.0);
        } else {
            for (k, &m) in counts.iter().enumerate() {
                if m == 0 {
                    continue;
                }
                let (sx, sy, sz) = (
                    (k % 3) as i64 - 1,
                    ((k / 3) % 3) as i64 - 1,
                    (k / 9) as i64 - 1,
                );
                let c = *centre as i64 + sx + nx * sy + nxy * sz;
                w.cell.push(c as u32);
                w.weight.push(m as f64 / 29.0);
            }
        }
        w.start.push(w.cell.len());
    }
    w
}

/// What the floor did.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct FloorReport {
    /// Cells whose raw ε fell below the floor.
    pub floor_cells: usize,
    /// Solid volume dropped by the floor \[m³\].
    pub dropped_volume: f64,
    /// Smallest raw ε.
    pub min_raw_eps: f64,
}

/// Solid volume per cell from the weights, then ε = max(1 − V_s/ΔV, floor).
pub fn void_fraction(
    g: &Grid,
    w: &ParticleWeights,
    radius: &[f64],
    floor: f64,
) -> (Vec<f64>, FloorReport) {
    let solid = solid_volume(g, w, radius);
    let vol = g.cell_volume();
    let mut rep = FloorReport {
        min_raw_eps: 1.0,
        ..Default::default()
    };
    let eps = solid
        .iter()
        .map(|&s| {
            let e = 1.0 - s / vol;
            rep.min_raw_eps = rep.min_raw_eps.min(e);
            if e < floor {
                rep.floor_cells += 1;
                rep.dropped_volume += (floor - e) * vol;
                floor
            } else {
                e
            }
        })
        .collect();
    (eps, rep)
}

/// Solid volume per cell \[m³\].
pub fn solid_volume(g: &Grid, w: &ParticleWeights, radius: &[f64]) -> Vec<f64> {
    let mut solid = vec![0.0; g.n_cells()];
    for (j, &r) in radius.iter().enumerate() {
        let v = 4.0 / 3.0 * std::f64::consts::PI * r * r * r;
        for (c, wt) in w.entries(j) {
            solid[c] += wt * v;
        }
    }
    solid
}
