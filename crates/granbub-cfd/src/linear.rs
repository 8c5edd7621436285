//! The pressure equation: a symmetric positive definite 7-point operator given by one coefficient
//! per face, (Mφ)_c = Σ_faces c_f (φ_c − φ_nb), where a face on the grid boundary with a nonzero
//! coefficient is a Dirichlet face (φ = 0 beyond it: the fixed outlet pressure). Solved by the
//! conjugate gradient method with a Jacobi preconditioner (Saad, *Iterative Methods for Sparse
//! Linear Systems*, 2003, Alg. 9.1); tested against a dense direct solve.

use crate::error::CfdError;
use crate::grid::Grid;

/// A 7-point operator from face coefficients `c[d]` (arrays shaped like the face arrays).
#[derive(Debug, Clone)]
pub struct FaceOperator {
    /// Coefficient c_f of each face normal to axis d.
    pub c: [Vec<f64>; 3],
    diag: Vec<f64>,
}

/// Result of a CG solve.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CgStats {
    /// Iterations done.
    pub iterations: usize,
    /// Final residual norm ‖b − Mx‖₂.
    pub residual: f64,
}

impl FaceOperator {
    /// The operator of coefficients `c` on grid `g`; the diagonal Σ_faces c_f is precomputed.
    pub fn new(g: &Grid, c: [Vec<f64>; 3]) -> Self {
        let mut diag = vec![0.0; g.n_cells()];
        for (cell, dg) in diag.iter_mut().enumerate() {
            let ijk = g.cell_ijk(cell);
            for (d, cd) in c.iter().enumerate() {
                let mut hi = ijk;
                hi[d] += 1;
                *dg += cd[g.face(d, ijk)] + cd[g.face(d, hi)];
            }
        }
        FaceOperator { c, diag }
    }

    /// The diagonal Σ_faces c_f per cell (the Jacobi preconditioner).
    pub fn diagonal(&self) -> &[f64] {
        &self.diag
    }

    /// y = M x.
    pub fn apply(&self, g: &Grid, x: &[f64], y: &mut [f64]) {
        let [nx, ny, nz] = g.n;
        for k in 0..nz {
            for j in 0..ny {
                for i in 0..nx {
                    let c = g.cell(i, j, k);
                    let mut s = self.diag[c] * x[c];
                    if i > 0 {
                        s -= self.c[0][g.face(0, [i, j, k])] * x[c - 1];
                    }
                    if i + 1 < nx {
                        s -= self.c[0][g.face(0, [i + 1, j, k])] * x[c + 1];
                    }
                    if j > 0 {
                        s -= self.c[1][g.face(1, [i, j, k])] * x[c - nx];
                    }
                    if j + 1 < ny {
                        s -= self.c[1][g.face(1, [i, j + 1, k])] * x[c + nx];
                    }
                    if k > 0 {
                        s -= self.c[2][g.face(2, [i, j, k])] * x[c - nx * ny];
                    }
                    if k + 1 < nz {
                        s -= self.c[2][g.face(2, [i, j, k + 1])] * x[c + nx * ny];
                    }
                    y[c] = s;
                }
            }
        }
    }

    /// The dense matrix (tests).
    pub fn to_dense(&self, g: &Grid) -> Vec<Vec<f64>> {
        let n = g.n_cells();
        let mut m = vec![vec![0.0; n]; n];
        let mut e = vec![0.0; n];
        let mut y = vec![0.0; n];
        for col in 0..n {
            e[col] = 1.0;
            self.apply(g, &e, &mut y);
            for row in 0..n {
                m[row][col] = y[row];
            }
            e[col] = 0.0;
        }
        m
    }

    /// Jacobi-preconditioned CG from the initial guess in `x`; stops when ‖r‖ ≤ `abs_tol`.
    pub fn solve_cg(
        &self,
        g: &Grid,
        b: &[f64],
        x: &mut [f64],
        abs_tol: f64,
        max_iter: usize,
    ) -> Result<CgStats, CfdError> {
        let n = b.len();
        let inv_d: Vec<f64> = self
            .diag
            .iter()
            .map(|&d| if d > 0.0 { 1.0 / d } else { 1.0 })
            .collect();
        let mut r = vec![0.0; n];
        self.apply(g, x, &mut r);
        for i in 0..n {
            r[i] = b[i] - r[i];
        }
        let mut z: Vec<f64> = (0..n).map(|i| inv_d[i] * r[i]).collect();
        let mut p = z.clone();
        let mut q = vec![0.0; n];
        let mut rz = dot(&r, &z);
        let mut res = dot(&r, &r).sqrt();
        let mut it = 0;
        while res > abs_tol {
            if it >= max_iter {
                return Err(CfdError::NotConverged {
                    iterations: it,
                    residual: res,
                });
            }
            self.apply(g, &p, &mut q);
            let pq = dot(&p, &q);
            if !(pq > 0.0) {
                return Err(CfdError::NotConverged {
                    iterations: it,
                    residual: res,
                });
            }
            let alpha = rz / pq;
            for i in 0..n {
                x[i] += alpha * p[i];
                r[i] -= alpha * q[i];
            }
            for i in 0..n {
                z[i] = inv_d[i] * r[i];
            }
            let rz_new = dot(&r, &z);
            let beta = rz_new / rz;
            rz = rz_new;
            for i in 0..n {
                p[i] = z[i] + beta * p[i];
            }
            res = dot(&r, &r).sqrt();
            it += 1;
        }
        Ok(CgStats {
            iterations: it,
            residual: res,
        })
    }
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// Dense Gaussian elimination with partial pivoting (test reference).
pub fn dense_solve(mut a: Vec<Vec<f64>>, mut b: Vec<f64>) -> Vec<f64> {
    let n = b.len();
    for col in 0..n {
        let piv = (col..n)
            .max_by(|&i, &j| a[i][col].abs().total_cmp(&a[j][col].abs()))
            .unwrap_or(col);
        a.swap(col, piv);
        b.swap(col, piv);
        for row in col + 1..n {
            let f = a[row][col] / a[col][col];
            if f != 0.0 {
                for k in col..n {
                    a[row][k] -= f * a[col][k];
                }
                b[row] -= f * b[col];
            }
        }
    }
    let mut x = vec![0.0; n];
    for row in (0..n).rev() {
        let mut s = b[row];
        for k in row + 1..n {
            s -= a[row][k] * x[k];
        }
        x[row] = s / a[row][row];
    }
    x
}
