//! The gas shift of a finite cluster: the steady, volume-averaged gas flow through the bed seen
//! face on, solved in two dimensions.
//!
//! The paper's model (section 3, Eqs. 3.1-3.3, appendix A) puts the cluster and the bulk in two
//! parallel columns as tall as the bed, so that both see the same pressure drop. A real cluster is
//! a W_c × H_c block inside the bed: gas that it draws in (d* > 1) or pushes away (d* < 1) has to
//! turn round its corners, and the shift is smaller than the columns' model says. This module
//! solves that flow.
//!
//! # The problem
//! Lengths in units of the bed width W, velocities in units of the inlet's superficial velocity U,
//! pressure in units of a_b U W (a_b the bulk's viscous resistance, below). The bed is the
//! rectangle 0 ≤ x ≤ 1, 0 ≤ y ≤ H/W; the cluster is the block |x − ½| ≤ W*/2,
//! y_0 ≤ y ≤ y_0 + W* (H_c/W_c). With u the superficial velocity and p the dynamic pressure:
//!
//! * continuity: ∇·u = 0;
//! * Darcy-Forchheimer: −∇p = (α + β |u|) u, with α = 1, β = β_b in the bulk and α_c, β_c in
//!   the cluster (the drag law's resistance per unit volume, isotropic in the slip);
//! * inflow u_y = 1 at the bottom, p = 0 at the top (the bed's surface), no flux through the
//!   side walls.
//!
//! The resistance of a uniform fixed bed is Forchheimer's a U + b U² under both drag laws:
//!
//! * Ergun (the paper's model, Eq. 3.2): a = 150 μ φ²/(ε³ d²), b = 1.75 ρ_g φ/(ε³ d);
//! * Koch-Hill (the simulations' law, [`crate::koch_hill`]): a = 18 μ φ F0(φ)/d²,
//!   b = 9 ρ_g φ F3(φ)/d;
//!
//! with φ = 1 − ε. Divided by the bulk's a_b, the bulk has α = 1 and β_b = b_b U/a_b (Ergun:
//! Re_b/k(ε_b), the r of Eq. 3.3; Koch-Hill: Re_b F3/(2 F0)), and the cluster, whose particles
//! are d* times larger at its own ε_c, has α_c = a_c/a_b and β_c = b_c U/a_b.
//!
//! # The discretisation and the solve
//! Cell-centred finite volumes on a tensor grid whose lines pass through the cluster's edges
//! and its horizontal centre line, uniform across the cluster (`cells_across` cells over W_c) and
//! graded outside it (each cell at most [`GRADING`] times its neighbour, at most [`COARSEST`]
//! times the cluster's cells). The face flux between two cells is the two-point flux with the
//! harmonic (series) transmissibility of the half cells. A cell that holds a share s of cluster
//! has α = s α_c + (1 − s) α_b (and β alike): the drag of its particles adds up, as in a
//! CFD-DEM cell. The nonlinear problem is solved by Picard iteration on the resistance (the
//! speed |u| of each cell from the previous iterate), each linear problem by conjugate gradients
//! with an incomplete Cholesky preconditioner, to a relative residual of the nonlinear equations
//! below [`TOLERANCE`].
//!
//! # What is measured
//! * U_c*: the mean vertical velocity across the cluster on its horizontal centre line (the
//!   paper's definition, Fig. 2d, 3a), from the face fluxes through that line;
//! * U_b*: the same beside the cluster, so that W* U_c* + (1 − W*) U_b* = 1;
//! * the cluster mean of the vertical velocity;
//! * the pressure drop over the bed relative to the bed without a cluster.
//!
//! A cluster as tall as the bed, far from the inlet, is the columns' model ([`columns`], and
//! with Ergun the paper's Eq. 3.3, [`crate::gas_shift::solve_contrast`]); a circular inclusion in a
//! Darcy flow draws 2κ/(1 + κ) of the far-field velocity (κ its permeability ratio). The tests
//! hold the solver to both.

use std::fmt;

use crate::error::{check_d_star, check_eps, check_w_star, finite, positive, ModelError, Param};
use crate::gas_shift::GasShift;
use crate::{ergun, koch_hill};

/// The paper's bed aspect H/W = 250 mm / 200 mm (section 2).
pub const PAPER_BED_ASPECT: f64 = 1.25;
/// The paper's cluster: a square, H_c/W_c = 1 (section 2).
pub const PAPER_CLUSTER_ASPECT: f64 = 1.0;
/// The paper's cluster bottom y_0/W = 30 mm / 200 mm (section 2).
pub const PAPER_CLUSTER_BOTTOM: f64 = 0.15;
/// Cells across the cluster's width on the default grid: the grid study in the tests puts its
/// centre-line U_c* within 0.2 % of the converged value over d* = 0.5-2.5.
pub const DEFAULT_CELLS_ACROSS: usize = 16;
/// The largest ratio of neighbouring cell sizes of the graded grid outside the cluster.
pub const GRADING: f64 = 1.15;
/// The largest cell outside the cluster, in cluster cells (or [`COARSEST_ABSOLUTE`] where that
/// is larger: a very narrow cluster).
pub const COARSEST: f64 = 6.0;
/// The largest cell outside the cluster may always be this large (units of W).
pub const COARSEST_ABSOLUTE: f64 = 0.05;
/// The most cells of a grid (a solve above it is refused as an input error).
pub const MAX_CELLS: usize = 4_000_000;
/// The Picard iteration stops when the nonlinear residual, relative to the inflow, is below this.
pub const TOLERANCE: f64 = 1e-11;
/// The most Picard iterations before the solve reports that it did not converge.
pub const MAX_ITERATIONS: usize = 500;

/// The drag law whose resistance the gas sees.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Resistance {
    /// Ergun (Eq. 3.2), the paper's model (default).
    #[default]
    Ergun,
    /// Koch-Hill, the drag law of the paper's simulations ([`crate::koch_hill`]).
    KochHill,
}

impl Resistance {
    /// `ergun` or `koch-hill`.
    pub fn name(self) -> &'static str {
        match self {
            Resistance::Ergun => "ergun",
            Resistance::KochHill => "koch-hill",
        }
    }
    /// The law of a [`name`](Self::name).
    pub fn parse(s: &str) -> Option<Self> {
        match s {
            "ergun" => Some(Resistance::Ergun),
            "koch-hill" => Some(Resistance::KochHill),
            _ => None,
        }
    }
    /// The parts of Forchheimer's a = A(ε) μ/d² and b = B(ε) ρ_g/d that depend on ε: (A, B).
    fn viscous_inertial(self, eps: f64) -> (f64, f64) {
        // a d²/μ and b d/ρ_g, the parts that depend on ε only.
        let phi = 1.0 - eps;
        match self {
            Resistance::Ergun => {
                let e3 = eps * eps * eps;
                (
                    ergun::ERGUN_VISCOUS * phi * phi / e3,
                    ergun::ERGUN_INERTIAL * phi / e3,
                )
            }
            Resistance::KochHill => (
                18.0 * phi * koch_hill::f0(phi),
                9.0 * phi * koch_hill::f3(phi),
            ),
        }
    }
}

/// Dimensionless resistance of the two materials: −∇p = (α + β|u|) u in units of a_b U / W.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Coefficients {
    /// β_b of the bulk (α_b = 1).
    pub beta_b: f64,
    /// α_c of the cluster.
    pub alpha_c: f64,
    /// β_c of the cluster.
    pub beta_c: f64,
}

impl Coefficients {
    /// The coefficients of `law` for size ratio d*, bulk Reynolds number Re_b = U d_b/ν and the
    /// void fractions ε_b, ε_c. With a = A(ε) μ/d² and b = B(ε) ρ_g/d:
    /// β_b = Re_b B(ε_b)/A(ε_b), α_c = A(ε_c)/(A(ε_b) d*²), β_c = Re_b B(ε_c)/(A(ε_b) d*).
    pub fn new(law: Resistance, d_star: f64, re_b: f64, eps_b: f64, eps_c: f64) -> Self {
        let (ab, bb) = law.viscous_inertial(eps_b);
        let (ac, bc) = law.viscous_inertial(eps_c);
        Coefficients {
            beta_b: re_b * bb / ab,
            alpha_c: ac / (ab * d_star * d_star),
            beta_c: re_b * bc / (ab * d_star),
        }
    }
}

/// The columns' model (section 3, appendix A) with these coefficients: a cluster column of
/// width W* and a bulk column beside it, both as tall as the bed, with equal pressure drops,
/// U_b* + β_b U_b*² = α_c U_c* + β_c U_c*², and continuity (Eq. 3.1). With Ergun this is
/// [`crate::gas_shift::solve_contrast`]; with Koch-Hill the same balance under the simulations'
/// law ([`crate::gas_shift::solve_balance`]).
pub fn columns(c: Coefficients, w_star: f64) -> GasShift {
    crate::gas_shift::solve_balance(c.beta_b, c.alpha_c, c.beta_c, w_star)
}

/// A cluster in a bed, in the dimensionless inputs of the 2-D model.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FiniteCluster {
    /// d* = d_c/d_b.
    pub d_star: f64,
    /// W* = W_c/W, 0 < W* < 1.
    pub w_star: f64,
    /// Re_b = U d_b/ν.
    pub re_b: f64,
    /// ε_b, the bulk's void fraction.
    pub eps_b: f64,
    /// ε_c, the cluster's void fraction.
    pub eps_c: f64,
    /// The drag law of the resistance.
    pub drag: Resistance,
    /// H/W, the bed's aspect (default 1.25, the paper's).
    pub bed_aspect: f64,
    /// H_c/W_c, the cluster's aspect (default 1, a square).
    pub cluster_aspect: f64,
    /// y_0/W, the height of the cluster's lower edge (default 0.15, the paper's).
    pub cluster_bottom: f64,
}

/// Why a finite-cluster solve gave no answer.
#[derive(Debug, Clone, PartialEq)]
pub enum FiniteClusterError {
    /// An input is out of its range.
    Input(ModelError),
    /// The cluster does not fit in the bed: y_0 + W* H_c/W_c > H/W.
    ClusterAboveBed {
        /// y_0/W + W* H_c/W_c, the cluster's top.
        top: f64,
        /// H/W, the bed's top.
        bed: f64,
    },
    /// The Picard iteration did not reach [`TOLERANCE`].
    NotConverged {
        /// Iterations made.
        iterations: usize,
        /// The relative residual reached.
        residual: f64,
    },
}

impl From<ModelError> for FiniteClusterError {
    fn from(e: ModelError) -> Self {
        FiniteClusterError::Input(e)
    }
}

impl fmt::Display for FiniteClusterError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            FiniteClusterError::Input(e) => e.fmt(f),
            FiniteClusterError::ClusterAboveBed { top, bed } => write!(
                f,
                "the cluster's top y_0/W + W* H_c/W_c = {top:.4} is above the bed's top H/W = {bed:.4}: lower the cluster bottom, the cluster aspect or W*, or raise the bed aspect"
            ),
            FiniteClusterError::NotConverged {
                iterations,
                residual,
            } => write!(
                f,
                "the 2-D gas solve did not converge: relative residual {residual:.3e} after {iterations} Picard iterations (tolerance {TOLERANCE:e})"
            ),
        }
    }
}

impl std::error::Error for FiniteClusterError {}

/// The result of a 2-D solve.
#[derive(Debug, Clone, PartialEq)]
pub struct FiniteClusterShift {
    /// U_c* on the cluster's horizontal centre line (the paper's definition).
    pub u_c_star: f64,
    /// U_b* beside the cluster on the same line.
    pub u_b_star: f64,
    /// The mean vertical velocity over the cluster (its volume mean).
    pub u_c_star_mean: f64,
    /// The bed's pressure drop over that of the bed without a cluster.
    pub pressure_drop: f64,
    /// The columns' model with the same drag law and void fractions ([`columns`]).
    pub u_c_star_columns: f64,
    /// Picard iterations made.
    pub iterations: usize,
    /// The relative nonlinear residual at the end.
    pub residual: f64,
    /// (outflow − inflow)/inflow.
    pub mass_balance: f64,
    /// Cells of the grid (x, y).
    pub cells: (usize, usize),
}

/// The solved field, cell by cell (row-major, x fastest).
#[derive(Debug, Clone, PartialEq)]
pub struct Field {
    /// Cell-centre x (units of W).
    pub x: Vec<f64>,
    /// Cell-centre y (units of W).
    pub y: Vec<f64>,
    /// The cluster's share of each cell.
    pub share: Vec<f64>,
    /// u_x/U at the cell centres.
    pub u_x: Vec<f64>,
    /// u_y/U at the cell centres.
    pub u_y: Vec<f64>,
    /// p/(a_b U W) at the cell centres (0 at the bed's top).
    pub pressure: Vec<f64>,
}

impl FiniteCluster {
    /// The paper's geometry (bed aspect 1.25, a square cluster 0.15 W above the bottom) with one
    /// void fraction for both regions and Ergun's resistance.
    pub fn new(d_star: f64, w_star: f64, re_b: f64, eps: f64) -> Self {
        FiniteCluster {
            d_star,
            w_star,
            re_b,
            eps_b: eps,
            eps_c: eps,
            drag: Resistance::Ergun,
            bed_aspect: PAPER_BED_ASPECT,
            cluster_aspect: PAPER_CLUSTER_ASPECT,
            cluster_bottom: PAPER_CLUSTER_BOTTOM,
        }
    }

    /// Checks the inputs: d* > 0, 0 < W* < 1, Re_b > 0, 0 < ε_b, ε_c < 1, aspects > 0,
    /// y_0 ≥ 0, and the cluster inside the bed.
    pub fn validate(&self) -> Result<(), FiniteClusterError> {
        check_d_star(self.d_star)?;
        check_w_star(self.w_star)?;
        if self.w_star == 0.0 {
            return Err(ModelError::OutOfRange {
                param: Param::WStar,
                value: 0.0,
                allowed: "in (0, 1) for a finite cluster",
            }
            .into());
        }
        positive(Param::ReB, self.re_b)?;
        check_eps(self.eps_b).map_err(|e| rename(e, Param::EpsB))?;
        check_eps(self.eps_c).map_err(|e| rename(e, Param::EpsC))?;
        positive(Param::BedAspect, self.bed_aspect)?;
        positive(Param::ClusterAspect, self.cluster_aspect)?;
        finite(Param::ClusterBottom, self.cluster_bottom)?;
        if self.cluster_bottom < 0.0 {
            return Err(ModelError::OutOfRange {
                param: Param::ClusterBottom,
                value: self.cluster_bottom,
                allowed: ">= 0",
            }
            .into());
        }
        let top = self.cluster_top();
        if top > self.bed_aspect * (1.0 + 1e-12) {
            return Err(FiniteClusterError::ClusterAboveBed {
                top,
                bed: self.bed_aspect,
            });
        }
        Ok(())
    }

    /// y_0/W + W* H_c/W_c.
    pub fn cluster_top(&self) -> f64 {
        self.cluster_bottom + self.w_star * self.cluster_aspect
    }

    /// The dimensionless resistances of bulk and cluster.
    pub fn coefficients(&self) -> Coefficients {
        Coefficients::new(self.drag, self.d_star, self.re_b, self.eps_b, self.eps_c)
    }

    /// The columns' model with this drag law and these void fractions.
    pub fn columns(&self) -> GasShift {
        columns(self.coefficients(), self.w_star)
    }

    /// The neutral-buoyancy limit Δρ*_NB (section 4, App. B) at the gas shift `u_c_star` (e.g.
    /// this model's): Re_mf,c = d* Re_b U_c*, with the cluster's void fraction ε_c in Eq. 4.2.
    pub fn delta_rho_nb(&self, u_c_star: f64, ar_b: f64) -> f64 {
        crate::neutral_buoyancy::delta_rho_nb_from_u_c(
            self.d_star,
            u_c_star,
            self.re_b,
            ar_b,
            self.eps_c,
        )
    }

    /// Solves on the default grid ([`DEFAULT_CELLS_ACROSS`] cells across the cluster).
    pub fn solve(&self) -> Result<FiniteClusterShift, FiniteClusterError> {
        self.solve_with(DEFAULT_CELLS_ACROSS).map(|(s, _)| s)
    }

    /// Solves on the graded grid with `cells_across` cells across the cluster; also returns the
    /// field.
    pub fn solve_with(
        &self,
        cells_across: usize,
    ) -> Result<(FiniteClusterShift, Field), FiniteClusterError> {
        self.validate()?;
        if cells_across > 4096 {
            return Err(too_many(cells_across * cells_across));
        }
        let n = cells_across.max(2);
        let h = self.w_star / n as f64;
        let x0 = 0.5 - 0.5 * self.w_star;
        let x1 = 0.5 + 0.5 * self.w_star;
        let y0 = self.cluster_bottom;
        let y1 = self.cluster_top().min(self.bed_aspect);
        let ym = 0.5 * (y0 + y1);
        let half_rows = ((0.5 * (y1 - y0) / h).round() as usize).max(1);
        let mut xs = graded(x0, h, true);
        xs.extend(vec![self.w_star / n as f64; n]);
        xs.extend(graded(1.0 - x1, h, false));
        let mut ys = graded(y0, h, true);
        let line = ys.len() + half_rows;
        ys.extend(vec![(ym - y0) / half_rows as f64; half_rows]);
        ys.extend(vec![(y1 - ym) / half_rows as f64; half_rows]);
        ys.extend(graded(self.bed_aspect - y1, h, false));
        if xs.len() * ys.len() > MAX_CELLS {
            return Err(too_many(xs.len() * ys.len()));
        }
        let grid = Grid::new(&xs, &ys);
        let share = grid.rectangle_share([x0, x1], [y0, y1]);
        let flow = grid.solve(self.coefficients(), &share)?;
        let (u_c, u_b) = flow.line_means(&grid, line, [x0, x1]);
        let out = self.result(&grid, &share, &flow, u_c, u_b);
        let field = flow.field(&grid, &share);
        Ok((out, field))
    }

    /// Solves on a uniform grid of `nx` × `ny` cells over the bed (a CFD-DEM run's gas grid), with
    /// the cluster as `share`, the cluster's share of each cell (row-major, x fastest; `None`: the
    /// rectangle's cell-averaged share). U_c* is measured as a run measures it: the mean of the
    /// cell-centre speed over the cells of the row through the cluster's centre whose share is at
    /// least one half; U_b* by continuity on that row.
    pub fn solve_on_cells(
        &self,
        nx: usize,
        ny: usize,
        share: Option<&[f64]>,
    ) -> Result<FiniteClusterShift, FiniteClusterError> {
        self.solve_on_cells_with_field(nx, ny, share)
            .map(|(s, _)| s)
    }

    /// [`solve_on_cells`](Self::solve_on_cells) with the field (the cells of the bed, row-major).
    pub fn solve_on_cells_with_field(
        &self,
        nx: usize,
        ny: usize,
        share: Option<&[f64]>,
    ) -> Result<(FiniteClusterShift, Field), FiniteClusterError> {
        self.validate()?;
        if nx < 3 || ny < 3 {
            return Err(ModelError::OutOfRange {
                param: Param::Cells,
                value: nx.min(ny) as f64,
                allowed: ">= 3 in each direction",
            }
            .into());
        }
        if nx.saturating_mul(ny) > MAX_CELLS {
            return Err(too_many(nx.saturating_mul(ny)));
        }
        let xs = vec![1.0 / nx as f64; nx];
        let ys = vec![self.bed_aspect / ny as f64; ny];
        let grid = Grid::new(&xs, &ys);
        let x0 = 0.5 - 0.5 * self.w_star;
        let x1 = 0.5 + 0.5 * self.w_star;
        let y0 = self.cluster_bottom;
        let y1 = self.cluster_top().min(self.bed_aspect);
        let share = match share {
            Some(s) => {
                if s.len() != nx * ny {
                    return Err(ModelError::OutOfRange {
                        param: Param::Cells,
                        value: s.len() as f64,
                        allowed: "one share per cell (nx × ny)",
                    }
                    .into());
                }
                s.iter().map(|v| v.clamp(0.0, 1.0)).collect()
            }
            None => grid.rectangle_share([x0, x1], [y0, y1]),
        };
        let flow = grid.solve(self.coefficients(), &share)?;
        let ym = 0.5 * (y0 + y1);
        let j = ((ym / (self.bed_aspect / ny as f64)).floor() as usize).min(ny - 1);
        let (mut s, mut k) = (0.0, 0usize);
        for i in 0..nx {
            if share[j * nx + i] >= 0.5 {
                let c = j * nx + i;
                s += flow.ux[c].hypot(flow.uy[c]);
                k += 1;
            }
        }
        let u_c = if k > 0 { s / k as f64 } else { f64::NAN };
        let w_line = k as f64 / nx as f64;
        let u_b = if w_line < 1.0 {
            (1.0 - w_line * u_c) / (1.0 - w_line)
        } else {
            f64::NAN
        };
        let field = flow.field(&grid, &share);
        Ok((self.result(&grid, &share, &flow, u_c, u_b), field))
    }

    fn result(
        &self,
        grid: &Grid,
        share: &[f64],
        flow: &Flow,
        u_c: f64,
        u_b: f64,
    ) -> FiniteClusterShift {
        let (mut s, mut v) = (0.0, 0.0);
        for j in 0..grid.ny {
            for i in 0..grid.nx {
                let c = j * grid.nx + i;
                let a = grid.dx[i] * grid.dy[j] * share[c];
                s += a * flow.uy[c];
                v += a;
            }
        }
        let coef = self.coefficients();
        let inlet: f64 = (0..grid.nx)
            .map(|i| grid.dx[i] * flow.inlet_pressure(grid, i))
            .sum();
        let uniform = (1.0 + coef.beta_b) * self.bed_aspect;
        FiniteClusterShift {
            u_c_star: u_c,
            u_b_star: u_b,
            u_c_star_mean: s / v,
            pressure_drop: inlet / uniform,
            u_c_star_columns: columns(coef, self.w_star).u_c_star,
            iterations: flow.iterations,
            residual: flow.residual,
            mass_balance: flow.outflow - 1.0,
            cells: (grid.nx, grid.ny),
        }
    }
}

fn too_many(cells: usize) -> FiniteClusterError {
    ModelError::OutOfRange {
        param: Param::Cells,
        value: cells as f64,
        allowed: "<= 4e6 cells (a cluster this narrow against the bed, or this fine a grid, is beyond the 2-D model's grid)",
    }
    .into()
}

fn rename(e: ModelError, param: Param) -> ModelError {
    match e {
        ModelError::OutOfRange { value, allowed, .. } => ModelError::OutOfRange {
            param,
            value,
            allowed,
        },
        ModelError::NotFinite { value, .. } => ModelError::NotFinite { param, value },
        other => other,
    }
}

/// Cell sizes over a length `len` that start at `h` next to the cluster and grow by at most
/// [`GRADING`] per cell up to [`COARSEST`] `h`, scaled to fill `len` exactly. `toward_zero`:
/// the cluster is at the end of the interval (the sizes are returned from 0 outward).
fn graded(len: f64, h: f64, toward_zero: bool) -> Vec<f64> {
    if len <= 1e-12 * h {
        return Vec::new();
    }
    let mut sizes = Vec::new();
    let (mut sum, mut s) = (0.0, h);
    while sum + 0.5 * s < len || sizes.is_empty() {
        sizes.push(s);
        sum += s;
        s = (s * GRADING).min((COARSEST * h).max(COARSEST_ABSOLUTE));
    }
    let scale = len / sum;
    for v in &mut sizes {
        *v *= scale;
    }
    if toward_zero {
        sizes.reverse();
    }
    sizes
}

/// A tensor grid of cells over [0, Σdx] × [0, Σdy].
pub(crate) struct Grid {
    nx: usize,
    ny: usize,
    dx: Vec<f64>,
    dy: Vec<f64>,
    xf: Vec<f64>,
    yf: Vec<f64>,
}

impl Grid {
    pub(crate) fn new(dx: &[f64], dy: &[f64]) -> Self {
        let faces = |d: &[f64]| {
            let mut f = Vec::with_capacity(d.len() + 1);
            let mut s = 0.0;
            f.push(0.0);
            for v in d {
                s += v;
                f.push(s);
            }
            f
        };
        Grid {
            nx: dx.len(),
            ny: dy.len(),
            dx: dx.to_vec(),
            dy: dy.to_vec(),
            xf: faces(dx),
            yf: faces(dy),
        }
    }

    /// The area share of each cell inside the rectangle.
    fn rectangle_share(&self, x: [f64; 2], y: [f64; 2]) -> Vec<f64> {
        let overlap = |a0: f64, a1: f64, b0: f64, b1: f64| (a1.min(b1) - a0.max(b0)).max(0.0);
        let mut s = vec![0.0; self.nx * self.ny];
        for j in 0..self.ny {
            let oy = overlap(self.yf[j], self.yf[j + 1], y[0], y[1]) / self.dy[j];
            for i in 0..self.nx {
                let ox = overlap(self.xf[i], self.xf[i + 1], x[0], x[1]) / self.dx[i];
                s[j * self.nx + i] = ox * oy;
            }
        }
        s
    }

    #[cfg(test)]
    /// The share of each cell inside the disc of `radius` round `centre`, from 16 × 16 samples
    /// per cell.
    pub(crate) fn disc_share(&self, centre: [f64; 2], radius: f64) -> Vec<f64> {
        const N: usize = 16;
        let mut s = vec![0.0; self.nx * self.ny];
        for j in 0..self.ny {
            for i in 0..self.nx {
                let mut k = 0;
                for a in 0..N {
                    for b in 0..N {
                        let x = self.xf[i] + (a as f64 + 0.5) / N as f64 * self.dx[i];
                        let y = self.yf[j] + (b as f64 + 0.5) / N as f64 * self.dy[j];
                        if (x - centre[0]).hypot(y - centre[1]) < radius {
                            k += 1;
                        }
                    }
                }
                s[j * self.nx + i] = k as f64 / (N * N) as f64;
            }
        }
        s
    }

    /// Solves the Darcy-Forchheimer problem (inflow 1 at the bottom, p = 0 at the top).
    pub(crate) fn solve(&self, c: Coefficients, share: &[f64]) -> Result<Flow, FiniteClusterError> {
        let n = self.nx * self.ny;
        let alpha: Vec<f64> = share.iter().map(|s| 1.0 + s * (c.alpha_c - 1.0)).collect();
        let beta: Vec<f64> = share
            .iter()
            .map(|s| c.beta_b + s * (c.beta_c - c.beta_b))
            .collect();
        let mut speed = vec![1.0; n];
        let mut p = vec![0.0; n];
        let mut sys = System::new(self);
        let mut residual = f64::INFINITY;
        let mut iterations = 0;
        let mut flow = Flow::empty(n);
        let mut k = vec![0.0; n];
        while iterations < MAX_ITERATIONS {
            for i in 0..n {
                k[i] = 1.0 / (alpha[i] + beta[i] * speed[i]);
            }
            sys.assemble(self, &k);
            residual = sys.relative_residual(&p);
            if residual < TOLERANCE {
                break;
            }
            iterations += 1;
            // Solve the linearised problem well below the current nonlinear residual.
            let tol = (1e-3 * residual).max(1e-3 * TOLERANCE);
            sys.pcg(&mut p, tol);
            flow = Flow::from_pressure(self, &sys, &p);
            for (v, (ux, uy)) in speed.iter_mut().zip(flow.ux.iter().zip(&flow.uy)) {
                *v = ux.hypot(*uy);
            }
        }
        if residual >= TOLERANCE {
            return Err(FiniteClusterError::NotConverged {
                iterations,
                residual,
            });
        }
        if iterations == 0 {
            flow = Flow::from_pressure(self, &sys, &p);
        }
        flow.iterations = iterations;
        flow.residual = residual;
        flow.pressure = p;
        flow.permeability = k;
        Ok(flow)
    }
}

/// The linear system of one Picard step: A p = b, A the two-point-flux Laplacian.
struct System {
    nx: usize,
    ny: usize,
    /// Transmissibility of the face east of cell c (0 at the wall).
    east: Vec<f64>,
    /// Transmissibility of the face north of cell c (to the top's p = 0 in the last row).
    north: Vec<f64>,
    diag: Vec<f64>,
    rhs: Vec<f64>,
    /// The incomplete-Cholesky pivots.
    pivot: Vec<f64>,
}

impl System {
    fn new(g: &Grid) -> Self {
        let n = g.nx * g.ny;
        let mut rhs = vec![0.0; n];
        rhs[..g.nx].copy_from_slice(&g.dx);
        System {
            nx: g.nx,
            ny: g.ny,
            east: vec![0.0; n],
            north: vec![0.0; n],
            diag: vec![0.0; n],
            rhs,
            pivot: vec![0.0; n],
        }
    }

    /// Transmissibilities from the cell permeabilities `k` (harmonic over the half cells).
    fn assemble(&mut self, g: &Grid, k: &[f64]) {
        let (nx, ny) = (self.nx, self.ny);
        for j in 0..ny {
            for i in 0..nx {
                let c = j * nx + i;
                self.east[c] = if i + 1 < nx {
                    g.dy[j] / (0.5 * g.dx[i] / k[c] + 0.5 * g.dx[i + 1] / k[c + 1])
                } else {
                    0.0
                };
                self.north[c] = if j + 1 < ny {
                    g.dx[i] / (0.5 * g.dy[j] / k[c] + 0.5 * g.dy[j + 1] / k[c + nx])
                } else {
                    g.dx[i] / (0.5 * g.dy[j] / k[c])
                };
            }
        }
        for c in 0..nx * ny {
            let (i, j) = (c % nx, c / nx);
            let mut d = self.east[c] + self.north[c];
            if i > 0 {
                d += self.east[c - 1];
            }
            if j > 0 {
                d += self.north[c - nx];
            }
            self.diag[c] = d;
        }
        // IC(0) pivots: d_c − w_c²/d_{c−1} − s_c²/d_{c−nx}.
        for c in 0..nx * ny {
            let (i, j) = (c % nx, c / nx);
            let mut d = self.diag[c];
            if i > 0 {
                d -= self.east[c - 1] * self.east[c - 1] / self.pivot[c - 1];
            }
            if j > 0 {
                d -= self.north[c - nx] * self.north[c - nx] / self.pivot[c - nx];
            }
            self.pivot[c] = d;
        }
    }

    fn apply(&self, p: &[f64], out: &mut [f64]) {
        let nx = self.nx;
        for c in 0..p.len() {
            let (i, j) = (c % nx, c / nx);
            let mut v = self.diag[c] * p[c];
            if i > 0 {
                v -= self.east[c - 1] * p[c - 1];
            }
            if i + 1 < nx {
                v -= self.east[c] * p[c + 1];
            }
            if j > 0 {
                v -= self.north[c - nx] * p[c - nx];
            }
            if j + 1 < self.ny {
                v -= self.north[c] * p[c + nx];
            }
            out[c] = v;
        }
    }

    /// ‖b − A p‖₂/‖b‖₂.
    fn relative_residual(&self, p: &[f64]) -> f64 {
        let mut ap = vec![0.0; p.len()];
        self.apply(p, &mut ap);
        let r: f64 = ap
            .iter()
            .zip(&self.rhs)
            .map(|(a, b)| (b - a) * (b - a))
            .sum();
        let b: f64 = self.rhs.iter().map(|b| b * b).sum();
        (r / b).sqrt()
    }

    /// z = M⁻¹ r with M = (D + L) D⁻¹ (D + Lᵀ), the IC(0) factors.
    fn precondition(&self, r: &[f64], z: &mut [f64]) {
        let nx = self.nx;
        let n = r.len();
        for c in 0..n {
            let (i, j) = (c % nx, c / nx);
            let mut v = r[c];
            if i > 0 {
                v += self.east[c - 1] * z[c - 1];
            }
            if j > 0 {
                v += self.north[c - nx] * z[c - nx];
            }
            z[c] = v / self.pivot[c];
        }
        for c in (0..n).rev() {
            let (i, j) = (c % nx, c / nx);
            let mut v = 0.0;
            if i + 1 < nx {
                v += self.east[c] * z[c + 1];
            }
            if j + 1 < self.ny {
                v += self.north[c] * z[c + nx];
            }
            z[c] += v / self.pivot[c];
        }
    }

    /// Preconditioned conjugate gradients from `p` until ‖b − A p‖/‖b‖ < `tol`.
    fn pcg(&self, p: &mut [f64], tol: f64) {
        let n = p.len();
        let mut r = vec![0.0; n];
        self.apply(p, &mut r);
        for (rc, b) in r.iter_mut().zip(&self.rhs) {
            *rc = b - *rc;
        }
        let bnorm = self.rhs.iter().map(|b| b * b).sum::<f64>().sqrt();
        let mut z = vec![0.0; n];
        self.precondition(&r, &mut z);
        let mut d = z.clone();
        let mut rz: f64 = r.iter().zip(&z).map(|(a, b)| a * b).sum();
        let mut ad = vec![0.0; n];
        for _ in 0..20 * n {
            let rn = r.iter().map(|v| v * v).sum::<f64>().sqrt();
            if rn <= tol * bnorm {
                break;
            }
            self.apply(&d, &mut ad);
            let dad: f64 = d.iter().zip(&ad).map(|(a, b)| a * b).sum();
            if dad <= 0.0 {
                break;
            }
            let a = rz / dad;
            for c in 0..n {
                p[c] += a * d[c];
                r[c] -= a * ad[c];
            }
            self.precondition(&r, &mut z);
            let rz_new: f64 = r.iter().zip(&z).map(|(a, b)| a * b).sum();
            let b = rz_new / rz;
            rz = rz_new;
            for c in 0..n {
                d[c] = z[c] + b * d[c];
            }
        }
    }
}

/// Fluxes and cell-centre velocities of a pressure field.
pub(crate) struct Flow {
    /// Upward volume flux through the face below cell c (per unit depth).
    flux_south: Vec<f64>,
    pub(crate) ux: Vec<f64>,
    pub(crate) uy: Vec<f64>,
    pressure: Vec<f64>,
    /// 1/(α + β|u|) of each cell at the last iterate.
    permeability: Vec<f64>,
    outflow: f64,
    iterations: usize,
    residual: f64,
}

impl Flow {
    fn empty(n: usize) -> Self {
        Flow {
            flux_south: vec![0.0; n],
            ux: vec![0.0; n],
            uy: vec![0.0; n],
            pressure: vec![0.0; n],
            permeability: vec![0.0; n],
            outflow: 0.0,
            iterations: 0,
            residual: 0.0,
        }
    }

    fn from_pressure(g: &Grid, s: &System, p: &[f64]) -> Self {
        let (nx, ny) = (g.nx, g.ny);
        let n = nx * ny;
        let mut f = Flow::empty(n);
        let mut outflow = 0.0;
        for j in 0..ny {
            for i in 0..nx {
                let c = j * nx + i;
                let west = if i > 0 {
                    s.east[c - 1] * (p[c - 1] - p[c])
                } else {
                    0.0
                };
                let east = if i + 1 < nx {
                    s.east[c] * (p[c] - p[c + 1])
                } else {
                    0.0
                };
                let south = if j > 0 {
                    s.north[c - nx] * (p[c - nx] - p[c])
                } else {
                    g.dx[i]
                };
                let north = if j + 1 < ny {
                    s.north[c] * (p[c] - p[c + nx])
                } else {
                    let q = s.north[c] * p[c];
                    outflow += q;
                    q
                };
                f.flux_south[c] = south;
                f.ux[c] = 0.5 * (west + east) / g.dy[j];
                f.uy[c] = 0.5 * (south + north) / g.dx[i];
            }
        }
        f.outflow = outflow;
        f
    }

    /// The mean vertical velocity through face row `row` inside and outside x ∈ [x0, x1] (the
    /// cluster's columns are whole cells).
    fn line_means(&self, g: &Grid, row: usize, x: [f64; 2]) -> (f64, f64) {
        let (mut qi, mut wi, mut qo, mut wo) = (0.0, 0.0, 0.0, 0.0);
        for i in 0..g.nx {
            // the centre line lies half_rows ≥ 1 cells below the cluster top: a face row below the top
            let q = self.flux_south[row * g.nx + i];
            let xc = 0.5 * (g.xf[i] + g.xf[i + 1]);
            if xc > x[0] && xc < x[1] {
                qi += q;
                wi += g.dx[i];
            } else {
                qo += q;
                wo += g.dx[i];
            }
        }
        (qi / wi, qo / wo)
    }

    /// The pressure at the inlet face of column `i`: p of the bottom cell plus the drop over its
    /// lower half at the inflow u_y = 1.
    fn inlet_pressure(&self, g: &Grid, i: usize) -> f64 {
        self.pressure[i] + 0.5 * g.dy[0] / self.permeability[i]
    }

    fn field(&self, g: &Grid, share: &[f64]) -> Field {
        let mut x = Vec::with_capacity(g.nx * g.ny);
        let mut y = Vec::with_capacity(g.nx * g.ny);
        for j in 0..g.ny {
            for i in 0..g.nx {
                x.push(0.5 * (g.xf[i] + g.xf[i + 1]));
                y.push(0.5 * (g.yf[j] + g.yf[j + 1]));
            }
        }
        Field {
            x,
            y,
            share: share.to_vec(),
            u_x: self.ux.clone(),
            u_y: self.uy.clone(),
            pressure: self.pressure.clone(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{ergun, gas_shift};

    const RE_B: f64 = 88.75;

    /// A cluster as tall as a bed six widths high, standing on the inlet: away from the inlet,
    /// where the gas has sorted itself into the two columns, the flow is the columns' model.
    #[test]
    fn a_cluster_as_tall_as_the_bed_is_the_columns_model() {
        for &drag in &[Resistance::Ergun, Resistance::KochHill] {
            for &(d, w, eb, ec) in &[
                (0.5, 0.15, 0.4, 0.4),
                (2.0, 0.15, 0.4, 0.4),
                (2.5, 0.3, 0.395, 0.38),
            ] {
                let fc = FiniteCluster {
                    eps_b: eb,
                    eps_c: ec,
                    drag,
                    bed_aspect: 6.0,
                    cluster_bottom: 0.0,
                    cluster_aspect: 6.0 / w,
                    ..FiniteCluster::new(d, w, RE_B, eb)
                };
                let s = fc.solve_with(8).unwrap().0;
                let columns = fc.columns().u_c_star;
                assert!(
                    (s.u_c_star / columns - 1.0).abs() < 1e-3,
                    "{drag:?} d*={d}: 2-D {} columns {columns}",
                    s.u_c_star
                );
                assert_eq!(s.u_c_star_columns, columns);
                eprintln!("{drag:?} d*={d}: 2-D {} columns {columns}", s.u_c_star);
                if drag == Resistance::Ergun {
                    // The paper's Eq. 3.2 in dimensional form: both columns see one Ergun
                    // pressure gradient at the columns' velocities (the paper's bed and gas).
                    let (db, nu, rho) = (1.16e-3, 1.5e-5, 1.2);
                    let u = RE_B * nu / db;
                    let g = fc.columns();
                    let pb = ergun::pressure_gradient(u * g.u_b_star, db, eb, rho, nu);
                    let pc = ergun::pressure_gradient(u * g.u_c_star, d * db, ec, rho, nu);
                    assert!((pb / pc - 1.0).abs() < 1e-12, "{pb} {pc}");
                    if eb == ec {
                        let closed = gas_shift::solve(d, w, RE_B, eb).u_c_star;
                        assert!((s.u_c_star / closed - 1.0).abs() < 1e-3);
                    }
                }
            }
        }
    }

    /// Darcy flow (no inertia) past a circular inclusion of permeability ratio κ in a large
    /// domain: the velocity inside is uniform and 2κ/(1 + κ) times the far field (the 2-D
    /// analogue of Maxwell's conductivity problem; e.g. Bear, *Dynamics of Fluids in Porous
    /// Media*, 1972, § 7.7).
    #[test]
    fn darcy_flow_through_a_circular_inclusion() {
        let (radius, centre) = (0.02, [0.5, 0.5]);
        let n = 48; // cells across the diameter
        let h = 2.0 * radius / n as f64;
        let mut xs = graded(centre[0] - radius, h, true);
        xs.extend(vec![h; n]);
        xs.extend(graded(1.0 - centre[0] - radius, h, false));
        let mut ys = graded(centre[1] - radius, h, true);
        ys.extend(vec![h; n]);
        ys.extend(graded(1.0 - centre[1] - radius, h, false));
        let grid = Grid::new(&xs, &ys);
        let share = grid.disc_share(centre, radius);
        for kappa in [4.0, 0.25] {
            let c = Coefficients {
                beta_b: 0.0,
                alpha_c: 1.0 / kappa,
                beta_c: 0.0,
            };
            let flow = grid.solve(c, &share).unwrap();
            let (mut s, mut k) = (0.0, 0);
            for j in 0..grid.ny {
                for i in 0..grid.nx {
                    let x = 0.5 * (grid.xf[i] + grid.xf[i + 1]);
                    let y = 0.5 * (grid.yf[j] + grid.yf[j + 1]);
                    if (x - centre[0]).hypot(y - centre[1]) < 0.5 * radius {
                        s += flow.uy[j * grid.nx + i];
                        k += 1;
                    }
                }
            }
            let inside = s / k as f64;
            let exact = 2.0 * kappa / (1.0 + kappa);
            eprintln!("circle κ = {kappa}: {inside} against {exact}");
            assert!(
                (inside / exact - 1.0).abs() < 0.01,
                "κ = {kappa}: {inside} against {exact}"
            );
        }
    }

    /// The grid study: the centre-line U_c* converges at first order or better (the cluster's
    /// corners), and the default grid is within 0.2 % of the Richardson-extrapolated value.
    #[test]
    fn grid_study_order_and_default_grid_error() {
        for &(d, drag) in &[(0.5, Resistance::Ergun), (2.5, Resistance::KochHill)] {
            let fc = FiniteCluster {
                drag,
                ..FiniteCluster::new(d, 0.15, RE_B, 0.4)
            };
            let u: Vec<f64> = [8, 16, 32, 64]
                .iter()
                .map(|&n| fc.solve_with(n).unwrap().0.u_c_star)
                .collect();
            let order = ((u[1] - u[0]) / (u[2] - u[1])).abs().log2();
            let order_fine = ((u[2] - u[1]) / (u[3] - u[2])).abs().log2();
            assert!(
                order > 0.8 && order_fine > 0.8,
                "d* = {d}: orders {order} {order_fine}"
            );
            let p = order_fine;
            let converged = u[3] + (u[3] - u[2]) / (2f64.powf(p) - 1.0);
            let default = fc.solve().unwrap().u_c_star;
            assert_eq!(default, u[1], "the default grid has 16 cells across");
            let err = (default / converged - 1.0).abs();
            eprintln!("grid study d* = {d}: {u:?}, orders {order:.2} {order_fine:.2}, converged {converged}, default error {err:.2e}");
            assert!(
                err < 2e-3,
                "d* = {d}: default {default}, converged {converged}"
            );
        }
    }

    #[test]
    fn mass_is_conserved() {
        for &d in &[0.5, 1.5, 2.5] {
            for &drag in &[Resistance::Ergun, Resistance::KochHill] {
                let fc = FiniteCluster {
                    drag,
                    ..FiniteCluster::new(d, 0.15, RE_B, 0.4)
                };
                let s = fc.solve().unwrap();
                assert!(
                    s.mass_balance.abs() < 1e-10,
                    "{d} {drag:?}: {}",
                    s.mass_balance
                );
                // And on every horizontal line: the centre line's fluxes add up to the inflow.
                let total = 0.15 * s.u_c_star + 0.85 * s.u_b_star;
                assert!((total - 1.0).abs() < 1e-10, "{total}");
            }
        }
    }

    #[test]
    fn equal_particles_draw_no_gas_and_the_shift_is_monotone() {
        let s = FiniteCluster::new(1.0, 0.15, RE_B, 0.4).solve().unwrap();
        assert!((s.u_c_star - 1.0).abs() < 1e-10 && (s.pressure_drop - 1.0).abs() < 1e-10);
        // A finite cluster shifts less than the columns, in both directions.
        let mut last = 0.0;
        for d in [0.5, 0.75, 1.25, 1.5, 2.0, 2.5] {
            let s = FiniteCluster::new(d, 0.15, RE_B, 0.4).solve().unwrap();
            assert!(s.u_c_star > last);
            last = s.u_c_star;
            assert!(
                (s.u_c_star - 1.0).abs() < (s.u_c_star_columns - 1.0).abs(),
                "{d}"
            );
            assert!((s.u_c_star - 1.0).signum() == (d - 1.0f64).signum());
        }
    }

    #[test]
    fn a_taller_cluster_draws_more_gas() {
        // The finger: the same width, twice and four times as tall.
        let base = FiniteCluster::new(2.0, 0.15, RE_B, 0.4);
        let u = |a: f64| {
            FiniteCluster {
                cluster_aspect: a,
                ..base
            }
            .solve()
            .unwrap()
            .u_c_star
        };
        let (u1, u2, u4) = (u(1.0), u(2.0), u(4.0));
        assert!(
            u1 < u2 && u2 < u4 && u4 < base.columns().u_c_star,
            "{u1} {u2} {u4}"
        );
    }

    #[test]
    fn on_a_run_grid() {
        // The paper's gas grid: 5 mm cells, 40 × 50 over the bed; the cluster is 6 × 6 cells.
        let fc = FiniteCluster::new(2.0, 0.15, RE_B, 0.4);
        let coarse = fc.solve_on_cells(40, 50, None).unwrap();
        let fine = fc.solve().unwrap();
        assert!(coarse.mass_balance.abs() < 1e-10);
        assert!((coarse.u_c_star / fine.u_c_star - 1.0).abs() < 0.05);
        // No cluster: the uniform flow.
        let none = fc.solve_on_cells(40, 50, Some(&[0.0; 2000])).unwrap();
        assert!(none.u_c_star.is_nan());
        assert!((none.pressure_drop - 1.0).abs() < 1e-10);
        assert!(matches!(
            fc.solve_on_cells(40, 50, Some(&[0.0; 3])),
            Err(FiniteClusterError::Input(_))
        ));
    }

    #[test]
    fn bad_inputs_name_the_parameter() {
        let ok = FiniteCluster::new(2.0, 0.15, RE_B, 0.4);
        let param = |fc: FiniteCluster| match fc.validate() {
            Err(FiniteClusterError::Input(e)) => Some(e.param()),
            _ => None,
        };
        assert_eq!(
            param(FiniteCluster { d_star: -1.0, ..ok }),
            Some(Param::DStar)
        );
        assert_eq!(
            param(FiniteCluster { w_star: 0.0, ..ok }),
            Some(Param::WStar)
        );
        assert_eq!(param(FiniteCluster { eps_c: 1.0, ..ok }), Some(Param::EpsC));
        assert_eq!(
            param(FiniteCluster {
                eps_b: f64::NAN,
                ..ok
            }),
            Some(Param::EpsB)
        );
        assert_eq!(
            param(FiniteCluster {
                bed_aspect: 0.0,
                ..ok
            }),
            Some(Param::BedAspect)
        );
        assert_eq!(
            param(FiniteCluster {
                cluster_bottom: -0.1,
                ..ok
            }),
            Some(Param::ClusterBottom)
        );
        assert!(matches!(
            FiniteCluster {
                cluster_aspect: 10.0,
                ..ok
            }
            .validate(),
            Err(FiniteClusterError::ClusterAboveBed { .. })
        ));
    }
}
