//! The uniform Cartesian gas grid: cubes of edge h (default 5 mm, paper section 2) covering the box.
//! Cell (i, j, k) has index i + nx (j + ny k) (x fastest, VTK order). Velocities live on the
//! faces (MAC staggering): component d on the faces normal to axis d, an array of
//! (n_d + 1) × n_e × n_f values indexed like the cells with n_d + 1 along d.

use crate::error::CfdError;
use granbub_dem::container::BoxContainer;

/// Default cell size: 5 mm cubes (paper section 2).
pub const DEFAULT_CELL_SIZE: f64 = 5e-3;

/// A uniform Cartesian grid of cubic cells; cell (i, j, k) has index i + n_x (j + n_y k), and the
/// faces normal to axis d form an (n + e_d) array indexed the same way (MAC staggering).
#[derive(Debug, Clone, PartialEq)]
pub struct Grid {
    /// Cells per axis.
    pub n: [usize; 3],
    /// Cell edge \[m\].
    pub h: f64,
    /// Lower corner \[m\].
    pub origin: [f64; 3],
}

impl Grid {
    /// A grid of cubes of edge `h` covering \[lo, hi\]; refuses a cell size that does not divide
    /// the box (to 1e-6 of a cell) or fewer than 2 cells along any axis (the MAC grid needs one
    /// interior face per axis for the side walls' tangential exchange).
    pub fn new(lo: [f64; 3], hi: [f64; 3], h: f64) -> Result<Self, CfdError> {
        if !(h.is_finite() && h > 0.0) {
            return Err(CfdError::invalid("cell size", h, "must be > 0 m"));
        }
        let mut n = [0; 3];
        for (k, axis) in ["x (width)", "y (height)", "z (depth)"].iter().enumerate() {
            let ext = hi[k] - lo[k];
            let r = ext / h;
            let m = r.round();
            if !(ext > 0.0) || (r - m).abs() > 1e-6 || m < 2.0 {
                return Err(CfdError::invalid(
                    "cell size",
                    format!("{h} m"),
                    &format!(
                        "must divide the box extent along {axis} ({ext} m = {r:.6} cells) into an integer number >= 2 of cells"
                    ),
                ));
            }
            n[k] = m as usize;
        }
        Ok(Grid { n, h, origin: lo })
    }

    /// The grid covering a DEM container (at rest).
    pub fn covering(c: &BoxContainer, h: f64) -> Result<Self, CfdError> {
        Self::new(c.lo, c.hi, h)
    }

    /// Number of cells.
    pub fn n_cells(&self) -> usize {
        self.n[0] * self.n[1] * self.n[2]
    }
    /// Cell volume ΔV = h³.
    pub fn cell_volume(&self) -> f64 {
        self.h * self.h * self.h
    }
    /// Face area h².
    pub fn face_area(&self) -> f64 {
        self.h * self.h
    }
    /// Index of cell (i, j, k).
    #[inline]
    pub fn cell(&self, i: usize, j: usize, k: usize) -> usize {
        i + self.n[0] * (j + self.n[1] * k)
    }
    /// (i, j, k) of a cell index.
    #[inline]
    pub fn cell_ijk(&self, c: usize) -> [usize; 3] {
        let i = c % self.n[0];
        let j = (c / self.n[0]) % self.n[1];
        [i, j, c / (self.n[0] * self.n[1])]
    }
    /// Dimensions of the face array of component d.
    #[inline]
    pub fn face_dims(&self, d: usize) -> [usize; 3] {
        let mut m = self.n;
        m[d] += 1;
        m
    }
    /// Number of faces normal to axis d.
    pub fn n_faces(&self, d: usize) -> usize {
        let m = self.face_dims(d);
        m[0] * m[1] * m[2]
    }
    /// Every face normal to d as ((i, j, k), face index), in face-index order (i fastest).
    pub fn faces(&self, d: usize) -> impl Iterator<Item = ([usize; 3], usize)> {
        let m = self.face_dims(d);
        (0..m[0] * m[1] * m[2])
            .map(move |fi| ([fi % m[0], (fi / m[0]) % m[1], fi / (m[0] * m[1])], fi))
    }
    /// Index of the face (i, j, k) normal to d (index along d runs 0..=n_d).
    #[inline]
    pub fn face(&self, d: usize, ijk: [usize; 3]) -> usize {
        let m = self.face_dims(d);
        ijk[0] + m[0] * (ijk[1] + m[1] * ijk[2])
    }
    /// Centre of a cell.
    pub fn cell_centre(&self, ijk: [usize; 3]) -> [f64; 3] {
        [0, 1, 2].map(|d| self.origin[d] + (ijk[d] as f64 + 0.5) * self.h)
    }
    /// The cell holding point x (clamped to the grid).
    #[inline]
    pub fn locate(&self, x: [f64; 3]) -> [usize; 3] {
        [0, 1, 2].map(|d| {
            let s = ((x[d] - self.origin[d]) / self.h).floor();
            if s <= 0.0 {
                0
            } else {
                (s as usize).min(self.n[d] - 1)
            }
        })
    }
    /// Domain height (y extent).
    pub fn height(&self) -> f64 {
        self.n[1] as f64 * self.h
    }
    /// Area of the inlet (x-z cross-section).
    pub fn inlet_area(&self) -> f64 {
        self.n[0] as f64 * self.n[2] as f64 * self.h * self.h
    }
}
