//! # granbub-cfd — gas phase and CFD-DEM coupling
//!
//! The volume-averaged, incompressible gas equations of the paper (Metzger et al., JFM 2022,
//! Eqs. 2.3-2.5, cfdemCoupling "model A"; `docs/physics.md` §4) on a uniform MAC
//! (staggered) grid, coupled to the DEM of `granbub-dem`.
//!
//! Modules, named like the physics:
//! - [`grid`]: the uniform Cartesian grid of cubes covering the box;
//! - [`fields`]: void fraction ε, interstitial velocity u (on faces), pressure p, exchange K_sl;
//! - [`drag`]: the [`drag::DragLaw`] trait with Koch-Hill (default), Di Felice, Beetstra, Gidaspow, Wen-Yu;
//! - [`void_fraction`]: the 29-piece "divided" scheme (default) and the "centre" scheme;
//! - [`boundary`]: Table 2 of the paper (inlet, outlet, full-slip walls);
//! - [`linear`]: the Jacobi-preconditioned conjugate gradient for the pressure equation;
//! - [`solver`]: the pressure-velocity algorithm (incremental projection, drag implicit via K_sl);
//! - [`coupling`]: gas step every N DEM steps, drag and pressure-gradient forces, momentum ledger;
//! - [`validate`]: verification cases (`granbub validate`);
//! - [`output`]: VTK ImageData of the gas in the same `.pvd` series as the particles;
//! - [`benchmark`]: the coupled benchmark bed (`granbub bench cfd-dem`).
//!
//! Axes: x = width, **y = vertical**, z = depth.

#![warn(missing_docs)]
// Index loops over components and cells mirror the equations; iterator chains would obscure them.
#![allow(clippy::needless_range_loop)]
// `!(x > 0.0)` style guards are deliberate: they also reject NaN.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod benchmark;
pub mod boundary;
pub mod coupling;
pub mod drag;
pub mod error;
pub mod fields;
pub mod grid;
pub mod linear;
pub mod output;
pub mod solver;
pub mod validate;
pub mod void_fraction;

pub use error::CfdError;

/// Gas properties (paper Table 1: air, ρ_g = 1.2 kg/m³, ν = 1.5e-5 m²/s).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Gas {
    /// Density ρ_g \[kg/m³\].
    pub density: f64,
    /// Kinematic viscosity ν \[m²/s\].
    pub viscosity: f64,
}

impl Gas {
    /// The paper's air.
    pub fn paper() -> Self {
        Gas {
            density: 1.2,
            viscosity: 1.5e-5,
        }
    }
    /// Dynamic viscosity μ = ρ_g ν.
    pub fn mu(&self) -> f64 {
        self.density * self.viscosity
    }
}

impl Default for Gas {
    fn default() -> Self {
        Self::paper()
    }
}
