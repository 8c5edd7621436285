//! The gas solver: paper Eqs. 2.3-2.4 (cfdemCoupling model A, docs/physics.md §4),
//!
//!   ∂ε/∂t + ∇·(εu) = 0,
//!   ∂(εu)/∂t + ∇·(εuu) = −ε∇p/ρ_g − R/ρ_g + εν∇²u + εg,
//!
//! on the MAC grid with an incremental pressure projection (Chorin 1968; van Kan 1986) in which
//! the drag is implicit through K_sl, as in cfdemSolverPiso (the drag enters the diagonal of the
//! momentum equation and the pressure equation's coefficients ε²/(ρ_g ε/Δt + K_sl)):
//!
//! 1. predictor: (ρ_g ε^{n+1}/Δt + K) u* = ρ_g ε^n u^n/Δt − ρ_g ∇·(εuu)^n + ρ_g ε ν ∇²u^n
//!    − ε∇p^n + ρ_g ε g + S, with R = K u − S, S = Σ C_d v̄ / ΔV (first-order upwind convection);
//! 2. pressure: ∇·(ε²/(ρ_g ε/Δt + K) ∇φ) = ∇·(ε u*) + ∂ε/∂t, Jacobi-preconditioned CG;
//! 3. corrector: u^{n+1} = u* − ε∇φ/(ρ_g ε/Δt + K), p^{n+1} = p^n + φ.
//!
//! Mass conservation is then exact to the CG tolerance: outflow = inflow − d/dt ∫ε dV.
//! Vibration: the gas is solved in the box frame with the same g_eff(t) as the particles
//! (`VibrationFrame::Box`): for a rigid box this is exact (the inertial force of the accelerated
//! frame is a uniform body force ρ ÿ_box acting on gas and particles alike, and all box walls
//! move with the frame).

use crate::boundary::{is_unknown, side, Boundaries, Side};
use crate::error::CfdError;
use crate::fields::Fields;
use crate::grid::Grid;
use crate::linear::FaceOperator;
use crate::Gas;

/// Settings of the gas solver.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SolverConfig {
    /// Gas time step Δt \[s\] (cfdemCoupling Ergun tutorial: 5e-4 s).
    pub dt: f64,
    /// Largest accepted Courant number Σ_d |u_d| Δt / h of the explicit convection.
    pub cfl_max: f64,
    /// Mass-conservation tolerance: the CG stops when the continuity defect is below this fraction
    /// of the inlet flux.
    pub mass_tolerance: f64,
    /// Most CG iterations per pressure solve (more is [`CfdError::NotConverged`]).
    pub max_cg_iterations: usize,
}

impl Default for SolverConfig {
    fn default() -> Self {
        SolverConfig {
            dt: 5e-4,
            cfl_max: 1.0,
            mass_tolerance: 1e-12,
            max_cg_iterations: 10_000,
        }
    }
}

/// What one gas step did.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct GasStepReport {
    /// Inlet volume flux U A \[m³/s\].
    pub inflow: f64,
    /// Outlet volume flux Σ ε u_y h² \[m³/s\].
    pub outflow: f64,
    /// d/dt ∫ε dV over the step \[m³/s\].
    pub gas_volume_rate: f64,
    /// |inflow − outflow − d/dt ∫ε dV| / inflow.
    pub mass_error: f64,
    /// CG iterations of the pressure solve.
    pub cg_iterations: usize,
    /// Courant number of the old velocity.
    pub cfl: f64,
    /// Drag impulse the gas received in this step, −Δt Σ_faces ΔV (K u − S) \[N s\].
    pub drag_impulse_on_gas: [f64; 3],
}

/// The gas solver state.
#[derive(Debug, Clone)]
pub struct GasSolver {
    /// Gas density and viscosity.
    pub gas: Gas,
    /// Inlet velocity and outlet pressure (Table 2).
    pub bc: Boundaries,
    /// Time step and tolerances.
    pub config: SolverConfig,
    /// Gas steps done.
    pub step: u64,
    phi: Vec<f64>,
}

impl GasSolver {
    /// A solver for `gas` with boundaries `bc`; refuses a time step that is not positive, a
    /// negative inlet velocity and a gas without positive density and viscosity.
    pub fn new(gas: Gas, bc: Boundaries, config: SolverConfig) -> Result<Self, CfdError> {
        if !(config.dt.is_finite() && config.dt > 0.0) {
            return Err(CfdError::invalid(
                "gas time step",
                config.dt,
                "must be > 0 s",
            ));
        }
        if !(bc.inlet_velocity.is_finite() && bc.inlet_velocity >= 0.0) {
            return Err(CfdError::invalid(
                "inlet velocity",
                bc.inlet_velocity,
                "must be >= 0 m/s",
            ));
        }
        if !(gas.density > 0.0 && gas.viscosity > 0.0) {
            return Err(CfdError::invalid(
                "gas",
                format!("{gas:?}"),
                "density and viscosity must be > 0",
            ));
        }
        Ok(GasSolver {
            gas,
            bc,
            config,
            step: 0,
            phi: Vec::new(),
        })
    }

    /// Plug flow u_y = U/ε on every y face and hydrostatic pressure p = p_out − ρ_g g_y (H − y)
    /// (a good start; the first step corrects both).
    pub fn initialize(&self, g: &Grid, f: &mut Fields, g_eff: [f64; 3]) {
        let u = self.bc.inlet_velocity;
        let [nx, ny, nz] = g.n;
        for d in [0, 2] {
            f.u[d].iter_mut().for_each(|v| *v = 0.0);
        }
        for k in 0..nz {
            for j in 0..=ny {
                for i in 0..nx {
                    let e = f.eps_face(g, 1, [i, j, k], &f.eps);
                    f.u[1][g.face(1, [i, j, k])] = u / e;
                }
            }
        }
        let hgt = g.height();
        for c in 0..g.n_cells() {
            let y = g.cell_centre(g.cell_ijk(c))[1] - g.origin[1];
            f.p[c] = self.bc.outlet_pressure - self.gas.density * g_eff[1] * (hgt - y);
        }
    }

    /// Courant number max_cells Σ_d |u_d| Δt / h (cell-centre velocities).
    pub fn courant(&self, g: &Grid, f: &Fields) -> f64 {
        let v = f.velocity_centres(g);
        v.chunks(3)
            .map(|c| (c[0].abs() + c[1].abs() + c[2].abs()) * self.config.dt / g.h)
            .fold(0.0, f64::max)
    }

    /// One gas step from t to t + Δt. `f.eps` must hold ε at t + Δt and `f.eps_old` ε at t;
    /// `f.k_face`, `f.s_face` the exchange of this step; `g_eff` the (effective) gravity.
    pub fn step(
        &mut self,
        g: &Grid,
        f: &mut Fields,
        g_eff: [f64; 3],
    ) -> Result<GasStepReport, CfdError> {
        let dt = self.config.dt;
        let rho = self.gas.density;
        let nu = self.gas.viscosity;
        let h = g.h;
        let area = g.face_area();
        let vol = g.cell_volume();
        let u_in = self.bc.inlet_velocity;
        let p_out = self.bc.outlet_pressure;
        let n = g.n;

        let cfl = self.courant(g, f);
        if !(cfl <= self.config.cfl_max) {
            return Err(CfdError::Unstable {
                step: self.step,
                what: format!(
                    "Courant number {cfl:.3} exceeds {:.2}: reduce the gas time step (now {dt:e} s) or the coupling interval",
                    self.config.cfl_max
                ),
            });
        }

        // inlet faces with the new void fraction: superficial velocity U
        for k in 0..n[2] {
            for i in 0..n[0] {
                let e = f.eps[g.cell(i, 0, k)];
                f.u[1][g.face(1, [i, 0, k])] = u_in / e;
            }
        }
        // superficial fluxes of the old velocity with the old void fraction
        let mut flux: [Vec<f64>; 3] = [0, 1, 2].map(|d| vec![0.0; g.n_faces(d)]);
        for (d, fl) in flux.iter_mut().enumerate() {
            for (ijk, fi) in g.faces(d) {
                fl[fi] = if d == 1 && ijk[1] == 0 {
                    u_in
                } else {
                    f.eps_face(g, d, ijk, &f.eps_old) * f.u[d][fi]
                };
            }
        }

        // --- predictor ---
        let mut u_star: [Vec<f64>; 3] = f.u.clone();
        let mut diag: [Vec<f64>; 3] = [0, 1, 2].map(|d| vec![0.0; g.n_faces(d)]);
        for d in 0..3 {
            for (ijk, fi) in g.faces(d) {
                let [i, j, k] = ijk;
                if !is_unknown(d, ijk[d], n[d]) {
                    continue;
                }
                let conv = convection(g, f, &flux, d, ijk);
                let lap = laplacian(g, f, d, ijk);
                let md = ijk[d];
                let mut lo = ijk;
                lo[d] = md - 1;
                let p_lo = f.p[g.cell(lo[0], lo[1], lo[2])];
                let gradp = if md < n[d] {
                    (f.p[g.cell(i, j, k)] - p_lo) / h
                } else {
                    (p_out - p_lo) / (0.5 * h)
                };
                let e_new = f.eps_face(g, d, ijk, &f.eps);
                let e_old = f.eps_face(g, d, ijk, &f.eps_old);
                let dd = rho * e_new / dt + f.k_face[d][fi];
                let rhs = rho * e_old * f.u[d][fi] / dt - rho * conv + rho * e_new * nu * lap
                    - e_new * gradp
                    + rho * e_new * g_eff[d]
                    + f.s_face[d][fi];
                u_star[d][fi] = rhs / dd;
                diag[d][fi] = dd;
            }
        }

        // --- pressure equation ---
        let mut coef: [Vec<f64>; 3] = [0, 1, 2].map(|d| vec![0.0; g.n_faces(d)]);
        for d in 0..3 {
            for (ijk, fi) in g.faces(d) {
                if !is_unknown(d, ijk[d], n[d]) {
                    continue;
                }
                let e = f.eps_face(g, d, ijk, &f.eps);
                let dist = if ijk[d] < n[d] { h } else { 0.5 * h };
                coef[d][fi] = area * e * e / (diag[d][fi] * dist);
            }
        }
        let net_out = |u: &[Vec<f64>; 3], f: &Fields, c: usize| -> f64 {
            let ijk = g.cell_ijk(c);
            let mut s = 0.0;
            for (d, ud) in u.iter().enumerate() {
                let mut hi = ijk;
                hi[d] += 1;
                s += f.eps_face(g, d, hi, &f.eps) * ud[g.face(d, hi)]
                    - f.eps_face(g, d, ijk, &f.eps) * ud[g.face(d, ijk)];
            }
            s * area
        };
        let nc = g.n_cells();
        let mut b = vec![0.0; nc];
        for (c, bc) in b.iter_mut().enumerate() {
            *bc = -(vol * (f.eps[c] - f.eps_old[c]) / dt + net_out(&u_star, f, c));
        }
        let op = FaceOperator::new(g, coef);
        let inflow = u_in * g.inlet_area();
        let scale = inflow.max(1e-6 * g.inlet_area());
        let abs_tol = self.config.mass_tolerance * scale / (nc as f64).sqrt();
        self.phi.clear();
        self.phi.resize(nc, 0.0);
        let stats = op.solve_cg(g, &b, &mut self.phi, abs_tol, self.config.max_cg_iterations)?;

        // --- corrector ---
        let phi = &self.phi;
        for d in 0..3 {
            for (ijk, fi) in g.faces(d) {
                let [i, j, k] = ijk;
                if !is_unknown(d, ijk[d], n[d]) {
                    continue;
                }
                let md = ijk[d];
                let mut lo = ijk;
                lo[d] = md - 1;
                let phi_lo = phi[g.cell(lo[0], lo[1], lo[2])];
                let gphi = if md < n[d] {
                    (phi[g.cell(i, j, k)] - phi_lo) / h
                } else {
                    (0.0 - phi_lo) / (0.5 * h)
                };
                let e = f.eps_face(g, d, ijk, &f.eps);
                u_star[d][fi] -= e * gphi / diag[d][fi];
            }
        }
        f.u = u_star;
        for c in 0..nc {
            f.p[c] += phi[c];
        }
        for d in 0..3 {
            if let Some(fi) = f.u[d].iter().position(|v| !v.is_finite()) {
                let m = g.face_dims(d);
                let ijk = [fi % m[0], (fi / m[0]) % m[1], fi / (m[0] * m[1])];
                return Err(CfdError::Unstable {
                    step: self.step,
                    what: format!(
                        "non-finite gas velocity u_{} = {} on the face {ijk:?} (low side of cell {ijk:?})",
                        ["x", "y", "z"][d],
                        f.u[d][fi]
                    ),
                });
            }
        }

        // --- report ---
        let mut outflow = 0.0;
        for k in 0..n[2] {
            for i in 0..n[0] {
                let ijk = [i, n[1], k];
                outflow += f.eps_face(g, 1, ijk, &f.eps) * f.u[1][g.face(1, ijk)] * area;
            }
        }
        let rate: f64 = (0..nc).map(|c| vol * (f.eps[c] - f.eps_old[c]) / dt).sum();
        let mut drag = [0.0; 3];
        for (d, dr) in drag.iter_mut().enumerate() {
            let mut s = 0.0;
            for fi in 0..g.n_faces(d) {
                s += f.s_face[d][fi] - f.k_face[d][fi] * f.u[d][fi];
            }
            *dr = s * vol * dt;
        }
        self.step += 1;
        Ok(GasStepReport {
            inflow,
            outflow,
            gas_volume_rate: rate,
            mass_error: (inflow - outflow - rate).abs() / scale,
            cg_iterations: stats.iterations,
            cfl,
            drag_impulse_on_gas: drag,
        })
    }
}

/// ∇·(ε u u_d) at face ijk of component d, first-order upwind, conservative (the superficial
/// fluxes `flux` are those of the old velocity).
fn convection(g: &Grid, f: &Fields, flux: &[Vec<f64>; 3], d: usize, ijk: [usize; 3]) -> f64 {
    let h = g.h;
    let n = g.n;
    let ud = &f.u[d];
    let md = ijk[d];
    let at = |a: [usize; 3]| ud[g.face(d, a)];
    let mut total = 0.0;
    for e in 0..3 {
        if e == d {
            let mut lo = ijk;
            lo[d] = md - 1;
            let mut hi = ijk;
            hi[d] = md + 1;
            let fl = 0.5 * (flux[d][g.face(d, lo)] + flux[d][g.face(d, ijk)]);
            let phi_lo = if fl > 0.0 { at(lo) } else { at(ijk) };
            let (fh, phi_hi) = if md < n[d] {
                let fh = 0.5 * (flux[d][g.face(d, ijk)] + flux[d][g.face(d, hi)]);
                (fh, if fh > 0.0 { at(ijk) } else { at(hi) })
            } else {
                (flux[d][g.face(d, ijk)], at(ijk))
            };
            total += (fh * phi_hi - fl * phi_lo) / h;
        } else {
            let t = ijk[e];
            // mass flux through the edge at e-face index s, averaged over the two cells along d
            let edge_flux = |s: usize| -> f64 {
                let mut a = ijk;
                a[d] = md - 1;
                a[e] = s;
                let fa = flux[e][g.face(e, a)];
                if md < n[d] {
                    let mut b = ijk;
                    b[e] = s;
                    0.5 * (fa + flux[e][g.face(e, b)])
                } else {
                    fa
                }
            };
            let edge = |s: usize| -> f64 {
                let fl = edge_flux(s);
                if s == 0 {
                    match side(e, false) {
                        Side::SlipWall | Side::Inlet => 0.0, // no flux, or inflow of u_d = 0
                        Side::Outlet => fl * at(ijk),
                    }
                } else if s == n[e] {
                    match side(e, true) {
                        Side::SlipWall | Side::Inlet => 0.0,
                        Side::Outlet => fl * at(ijk),
                    }
                } else {
                    let mut a = ijk;
                    a[e] = s - 1;
                    let mut b = ijk;
                    b[e] = s;
                    fl * if fl > 0.0 { at(a) } else { at(b) }
                }
            };
            total += (edge(t + 1) - edge(t)) / h;
        }
    }
    total
}

/// ∇²u_d at face ijk with the ghost values of the boundaries (wall faces of the normal
/// component are at the wall; tangential ghosts: slip and outlet zero gradient, inlet zero).
fn laplacian(g: &Grid, f: &Fields, d: usize, ijk: [usize; 3]) -> f64 {
    let n = g.n;
    let ud = &f.u[d];
    let at = |a: [usize; 3]| ud[g.face(d, a)];
    let u0 = at(ijk);
    let mut s = 0.0;
    for e in 0..3 {
        let t = ijk[e];
        let (minus, plus);
        if e == d {
            let mut lo = ijk;
            lo[d] = t - 1;
            minus = at(lo);
            plus = if t < n[d] {
                let mut hi = ijk;
                hi[d] = t + 1;
                at(hi)
            } else {
                u0
            };
        } else {
            let ghost = |high: bool| match side(e, high) {
                Side::Inlet => -u0,
                Side::SlipWall | Side::Outlet => u0,
            };
            minus = if t > 0 {
                let mut a = ijk;
                a[e] = t - 1;
                at(a)
            } else {
                ghost(false)
            };
            plus = if t + 1 < n[e] {
                let mut a = ijk;
                a[e] = t + 1;
                at(a)
            } else {
                ghost(true)
            };
        }
        s += plus + minus - 2.0 * u0;
    }
    s / (g.h * g.h)
}
