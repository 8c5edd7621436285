//! Numbers derived from a case without running it (`granbub check`).

use super::*;

impl Case {
    /// Derived numbers shown by `granbub check`.
    pub fn derived(&self) -> Derived {
        let g = &self.geometry;
        let bd = self.bulk_distribution();
        let cd = self.cluster_distribution();
        let phi = crate::prepare::BED_SOLID_FRACTION;
        let vc = self.cluster.width * self.cluster.width * g.depth;
        let bulk_total = (phi * g.width * g.depth * g.fill_height / bd.mean_volume()).round();
        let removed = (phi * vc / bd.mean_volume()).round();
        let cluster = (phi * vc / cd.mean_volume()).round() as usize;
        let bulk = (bulk_total - removed).max(0.0) as usize;
        let particles = bulk + cluster;
        let tr = self.smallest_rayleigh_time();
        let dt = self.dt();
        let bed = self.bed_properties();
        let u_mf = bed.u_mf(self.model.eps);
        let u_mf_drag = self.u_mf_drag(self.model.eps);
        let h = self.gas.cell_size;
        let cells = [g.width / h, (g.fill_height + g.freeboard) / h, g.depth / h]
            .map(|r| r.round() as usize);
        let steps = (self.time.end_time / dt).ceil();
        let particle_steps = particles as f64 * steps;
        let inputs = self.model_inputs().unwrap_or_default();
        let model = RegimeMap::new(inputs, self.w_star().min(0.999), None)
            .ok()
            .and_then(|m| m.classify(self.d_star(), self.drho_star()).ok())
            .map(|r| r.name().to_string());
        let u_c_model = inputs
            .gas_shift(self.d_star(), self.w_star())
            .ok()
            .map(|g| g.u_c_star);
        Derived {
            particles,
            particles_bulk: bulk,
            particles_cluster: cluster,
            rayleigh_time: tr,
            dt,
            dt_over_rayleigh: dt / tr,
            u_mf_b: u_mf,
            u_over_umf: self.gas.inlet_velocity / u_mf,
            u_mf_b_drag: u_mf_drag,
            u_over_umf_drag: self.gas.inlet_velocity / u_mf_drag,
            drag: self.gas.drag.clone(),
            re_b_sim: bed.reynolds(self.gas.inlet_velocity),
            re_b_model: self.model.re_b,
            ar_b_sim: bed.archimedes(),
            ar_b_model: self.model.ar_b,
            w_star: self.w_star(),
            d_star: self.d_star(),
            drho_star: self.drho_star(),
            d_c: self.cluster_diameter(),
            rho_c: self.cluster_density(),
            d_c_over_w_c: self.cluster_diameter() / self.cluster.width,
            gamma: self.vibration.amplitude
                * (2.0 * std::f64::consts::PI * self.vibration.frequency).powi(2)
                / self.gas.gravity,
            cells: cells[0] * cells[1] * cells[2],
            cells_xyz: cells,
            steps: steps as u64,
            particle_steps,
            estimated_wall_seconds: particle_steps / BENCHMARK_PARTICLE_STEPS_PER_SECOND,
            u_c_star_model: u_c_model,
            analytic_regime: model,
            validity_warning: granbub_model::validity_warning(self.d_star()).map(|w| w.to_string()),
            u_c_star_2d: None,
            u_c_star_2d_gas_grid: None,
            gas_grid_shift_error: None,
            gas_grid_warning: None,
        }
    }

    /// [`Case::derived`] with the 2-D model's check of the gas grid ([`Case::gas_grid_shift`],
    /// two small solves, about 0.2 s): what `granbub check` shows.
    pub fn derived_with_gas_grid(&self) -> Derived {
        let mut d = self.derived();
        if let Some(g) = self.gas_grid_shift() {
            d.u_c_star_2d = Some(g.converged);
            d.u_c_star_2d_gas_grid = Some(g.on_gas_grid);
            d.gas_grid_shift_error = Some(g.error());
            d.gas_grid_warning = g.warning(self.gas.cell_size);
        }
        d
    }

    /// The 2-D finite-cluster model's U_c* of this case (at `model.eps` in both regions, with
    /// the case's drag law, Ergun where the model does not have it), converged and on the run's
    /// gas grid: how far the grid alone puts the simulated gas shift from the continuum's.
    /// `None` where the model gives no answer (no gas, W* outside (0, 1)).
    pub fn gas_grid_shift(&self) -> Option<GasGridShift> {
        if !self.gas.enabled {
            return None;
        }
        let law = self.finite_cluster_resistance().unwrap_or_default();
        let eps = self.model.eps;
        let m = self.finite_cluster(eps, eps, law);
        let (nx, ny) = self.gas_cells_over_bed();
        let converged = m.solve().ok()?.u_c_star;
        let on_gas_grid = m.solve_on_cells(nx, ny, None).ok()?.u_c_star;
        (converged.is_finite() && on_gas_grid.is_finite()).then_some(GasGridShift {
            converged,
            on_gas_grid,
            cells_across: self.cluster.width / self.gas.cell_size,
        })
    }
}

/// How far the gas grid of a case puts the gas shift from the grid limit, by the 2-D
/// finite-cluster model ([`Case::gas_grid_shift`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct GasGridShift {
    /// U_c* of the 2-D model, converged.
    pub converged: f64,
    /// U_c* of the 2-D model on the case's gas cells, measured as a run measures its centre line.
    pub on_gas_grid: f64,
    /// Gas cells across the cluster, W_c/cell_size.
    pub cells_across: f64,
}

/// The largest grid error of the gas shift, |U_c*(gas grid)/U_c*(converged) − 1| by the 2-D
/// model, that a case may have without a warning: 3 %, the tolerance to which the paper-scale
/// Fig. 3a runs are held to the 2-D model (docs/reproduction/fig3a.md).
pub const GAS_GRID_TOLERANCE: f64 = 0.03;

impl GasGridShift {
    /// U_c*(gas grid)/U_c*(converged) − 1.
    pub fn error(&self) -> f64 {
        self.on_gas_grid / self.converged - 1.0
    }

    /// A warning when the grid error exceeds [`GAS_GRID_TOLERANCE`].
    pub fn warning(&self, cell_size: f64) -> Option<String> {
        let e = self.error();
        (e.abs() > GAS_GRID_TOLERANCE).then(|| {
            format!(
                "the gas grid ({:.1} cells across the cluster, gas.cell_size = {} m) puts the gas shift {:+.1} % from the grid limit by the 2-D finite-cluster model (U_c* {:.3} against {:.3}); more cells across the cluster (a smaller gas.cell_size, or --scale paper) give a faithful shift",
                self.cells_across,
                cell_size,
                100.0 * e,
                self.on_gas_grid,
                self.converged
            )
        })
    }
}

/// Measured DEM throughput on 2 cores (`granbub bench dem`), used for wall-time estimates.
pub const BENCHMARK_PARTICLE_STEPS_PER_SECOND: f64 = 1.0e7;

/// Numbers derived from a case without running it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Derived {
    /// Particles of the run (bulk and cluster).
    pub particles: usize,
    /// Bulk particles (after the cuboid is cut out).
    pub particles_bulk: usize,
    /// Cluster particles.
    pub particles_cluster: usize,
    /// Smallest Rayleigh time T_R \[s\].
    pub rayleigh_time: f64,
    /// DEM time step \[s\].
    pub dt: f64,
    /// dt / T_R.
    pub dt_over_rayleigh: f64,
    /// Ergun U_mf,b at the model's ε \[m/s\].
    pub u_mf_b: f64,
    /// U / (Ergun U_mf,b).
    pub u_over_umf: f64,
    /// Homogeneous U_mf,b under the case's drag law at the model's ε \[m/s\].
    pub u_mf_b_drag: f64,
    /// U / (U_mf,b under the case's drag law).
    pub u_over_umf_drag: f64,
    /// The case's drag law (`gas.drag`).
    pub drag: String,
    /// Re_b = U d_b/ν of the simulation's U.
    pub re_b_sim: f64,
    /// Re_b of the model inputs.
    pub re_b_model: f64,
    /// Archimedes number Ar_b = g d_b³ (ρ_b − ρ_g)/(ρ_g ν²) of the simulation's bulk and gas.
    pub ar_b_sim: f64,
    /// Ar_b of the model inputs.
    pub ar_b_model: f64,
    /// W* = W_c / W.
    pub w_star: f64,
    /// d* = d_c / d_b.
    pub d_star: f64,
    /// Δρ* = (ρ_c − ρ_g)/(ρ_b − ρ_g).
    pub drho_star: f64,
    /// Cluster particle diameter d_c \[m\].
    pub d_c: f64,
    /// Cluster particle density ρ_c \[kg/m³\].
    pub rho_c: f64,
    /// d_c / W_c.
    pub d_c_over_w_c: f64,
    /// Γ = A (2π f)²/g.
    pub gamma: f64,
    /// Gas cells.
    pub cells: usize,
    /// Gas cells along x, y, z.
    pub cells_xyz: [usize; 3],
    /// DEM steps to `time.end_time`.
    pub steps: u64,
    /// Particle-steps to `time.end_time` (particles × steps).
    pub particle_steps: f64,
    /// At [`BENCHMARK_PARTICLE_STEPS_PER_SECOND`] (DEM alone; the gas adds to it).
    pub estimated_wall_seconds: f64,
    /// The model's U_c* (gas shift, Eq. 3.3; None where the model gives none).
    pub u_c_star_model: Option<f64>,
    /// The model's regime at (d*, Δρ*, W*) (Fig. 4; None where the model gives none).
    pub analytic_regime: Option<String>,
    /// A warning when the case lies outside the model's range of validity.
    pub validity_warning: Option<String>,
    /// U_c* of the 2-D finite-cluster model at `model.eps` with the case's drag law, converged
    /// (filled by [`Case::derived_with_gas_grid`], else null).
    pub u_c_star_2d: Option<f64>,
    /// The same on the case's gas grid, measured as a run measures its centre line.
    pub u_c_star_2d_gas_grid: Option<f64>,
    /// u_c_star_2d_gas_grid/u_c_star_2d − 1: the gas grid's own error of the shift.
    pub gas_grid_shift_error: Option<f64>,
    /// A warning when that error exceeds 3 % ([`GAS_GRID_TOLERANCE`]).
    pub gas_grid_warning: Option<String>,
}
