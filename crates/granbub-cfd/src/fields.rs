//! Gas fields on the MAC grid: void fraction ε (cells, this and the previous gas step), the
//! interstitial velocity u (component d on the faces normal to d), pressure p (cells), and the
//! exchange coefficient K_sl = Σ_j C_d,j / ΔV (`docs/physics.md` §4) per cell and per face, with
//! the particle-velocity source S = Σ_j C_d,j v̄_j / ΔV per face.

use crate::grid::Grid;

/// The gas state on a [`Grid`]: ε, u, p and the drag exchange terms of Eq. 2.4.
#[derive(Debug, Clone)]
pub struct Fields {
    /// Void fraction ε per cell at the current time.
    pub eps: Vec<f64>,
    /// Void fraction at the previous gas step (for ∂ε/∂t).
    pub eps_old: Vec<f64>,
    /// Interstitial velocity u_d on the faces normal to d \[m/s\].
    pub u: [Vec<f64>; 3],
    /// Pressure per cell \[Pa\] (includes the gas hydrostatics).
    pub p: Vec<f64>,
    /// K_sl = Σ C_d / ΔV per cell \[kg/(m³ s)\].
    pub k_cell: Vec<f64>,
    /// K_sl distributed to the faces of component d.
    pub k_face: [Vec<f64>; 3],
    /// Σ C_d v̄_d / ΔV distributed to the faces of component d \[N/m³\].
    pub s_face: [Vec<f64>; 3],
}

impl Fields {
    /// Empty column: ε = 1, u = 0, p = 0.
    pub fn new(g: &Grid) -> Self {
        let nc = g.n_cells();
        let f = |d: usize| vec![0.0; g.n_faces(d)];
        Fields {
            eps: vec![1.0; nc],
            eps_old: vec![1.0; nc],
            u: [f(0), f(1), f(2)],
            p: vec![0.0; nc],
            k_cell: vec![0.0; nc],
            k_face: [f(0), f(1), f(2)],
            s_face: [f(0), f(1), f(2)],
        }
    }

    /// Void fraction on face m along d between the two cells (a boundary face takes its cell's).
    #[inline]
    pub fn eps_face(&self, g: &Grid, d: usize, ijk: [usize; 3], eps: &[f64]) -> f64 {
        let m = ijk[d];
        let mut lo = ijk;
        if m == 0 {
            return eps[g.cell(ijk[0], ijk[1], ijk[2])];
        }
        lo[d] = m - 1;
        let a = eps[g.cell(lo[0], lo[1], lo[2])];
        if m == g.n[d] {
            return a;
        }
        0.5 * (a + eps[g.cell(ijk[0], ijk[1], ijk[2])])
    }

    /// Superficial velocity ε u_y at the centre of each cell, divided by U (the paper's U*).
    pub fn u_star(&self, g: &Grid, u_inlet: f64) -> Vec<f64> {
        let mut out = vec![0.0; g.n_cells()];
        for c in 0..g.n_cells() {
            let s = self.superficial_centre(g, c);
            out[c] = (s[0] * s[0] + s[1] * s[1] + s[2] * s[2]).sqrt() / u_inlet;
        }
        out
    }

    /// Superficial velocity ε u at a cell centre: the mean of the two face fluxes per axis.
    pub fn superficial_centre(&self, g: &Grid, c: usize) -> [f64; 3] {
        let ijk = g.cell_ijk(c);
        [0, 1, 2].map(|d| {
            let mut lo = ijk;
            let mut hi = ijk;
            hi[d] += 1;
            lo[d] = ijk[d];
            let a = self.eps_face(g, d, lo, &self.eps) * self.u[d][g.face(d, lo)];
            let b = self.eps_face(g, d, hi, &self.eps) * self.u[d][g.face(d, hi)];
            0.5 * (a + b)
        })
    }

    /// Interstitial velocity at each cell centre (mean of the two faces per axis), interleaved.
    pub fn velocity_centres(&self, g: &Grid) -> Vec<f64> {
        let mut out = Vec::with_capacity(3 * g.n_cells());
        for c in 0..g.n_cells() {
            let ijk = g.cell_ijk(c);
            for d in 0..3 {
                let mut hi = ijk;
                hi[d] += 1;
                out.push(0.5 * (self.u[d][g.face(d, ijk)] + self.u[d][g.face(d, hi)]));
            }
        }
        out
    }

    /// Gas volume ∫ ε dV.
    pub fn gas_volume(&self, g: &Grid) -> f64 {
        self.eps.iter().sum::<f64>() * g.cell_volume()
    }
}
