//! Void fraction and the particle ↔ cell weights that also distribute the drag to the gas and
//! interpolate the gas to the particles (physics.md §4).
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

#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum VoidFractionScheme {
    #[default]
    Divided,
    Centre,
}

impl VoidFractionScheme {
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
    pub start: Vec<usize>,
    pub cell: Vec<u32>,
    pub weight: Vec<f64>,
}

impl ParticleWeights {
    pub fn entries(&self, j: usize) -> impl Iterator<Item = (usize, f64)> + '_ {
        let r = self.start[j]..self.start[j + 1];
        self.cell[r.clone()]
            .iter()
            .zip(&self.weight[r])
            .map(|(&c, &w)| (c as usize, w))
    }
    pub fn len(&self) -> usize {
        self.start.len().saturating_sub(1)
    }
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// The weights of every particle under a scheme.
pub fn weights(
    g: &Grid,
    position: &[[f64; 3]],
    radius: &[f64],
    scheme: VoidFractionScheme,
) -> ParticleWeights {
    let offs = divided_offsets();
    let per: Vec<([u32; 29], [u8; 29], u8)> = position
        .par_iter()
        .zip(radius.par_iter())
        .map(|(x, &r)| {
            let mut cells = [0u32; 29];
            let mut count = [0u8; 29];
            let mut m = 0usize;
            let mut add = |c: u32| {
                for q in 0..m {
                    if cells[q] == c {
                        count[q] += 1;
                        return;
                    }
                }
                cells[m] = c;
                count[m] = 1;
                m += 1;
            };
            match scheme {
                VoidFractionScheme::Centre => {
                    let ijk = g.locate(*x);
                    for _ in 0..29 {
                        add(g.cell(ijk[0], ijk[1], ijk[2]) as u32);
                    }
                }
                VoidFractionScheme::Divided => {
                    for o in &offs {
                        let ijk = g.locate([x[0] + r * o[0], x[1] + r * o[1], x[2] + r * o[2]]);
                        add(g.cell(ijk[0], ijk[1], ijk[2]) as u32);
                    }
                }
            }
            (cells, count, m as u8)
        })
        .collect();
    let mut w = ParticleWeights {
        start: Vec::with_capacity(per.len() + 1),
        cell: Vec::new(),
        weight: Vec::new(),
    };
    w.start.push(0);
    for (cells, count, m) in &per {
        for q in 0..*m as usize {
            w.cell.push(cells[q]);
            w.weight.push(count[q] as f64 / 29.0);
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
