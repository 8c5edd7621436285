//! Gas boundaries of paper Table 2:
//! - inlet (bottom, y = 0): u = (0, U, 0) with U superficial (the face carries the flux U h²),
//!   zero-gradient pressure;
//! - outlet (top): fixed pressure p/ρ_g = 1e5 m²/s², zero-gradient velocity;
//! - the four side walls: full slip (no flux through the wall, zero normal gradient of the
//!   tangential velocity), zero-gradient pressure.
//!
//! On the MAC grid this fixes which faces are unknowns: the x and z faces on the side walls are
//! zero, the bottom y faces carry the inlet flux, and the top y faces (outlet) are unknowns whose
//! pressure gradient uses the fixed outlet pressure half a cell above the last cell centre.

/// Table 2 outlet pressure over density, p/ρ_g \[m²/s²\].
pub const OUTLET_KINEMATIC_PRESSURE: f64 = 1e5;

/// The boundary values of Table 2: inlet velocity and outlet pressure.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Boundaries {
    /// Superficial inlet velocity U \[m/s\] (paper: 1.13 m/s).
    pub inlet_velocity: f64,
    /// Outlet pressure \[Pa\].
    pub outlet_pressure: f64,
}

impl Boundaries {
    /// Table 2 with inlet velocity U and gas density ρ_g: p_out = 1e5 m²/s² · ρ_g.
    pub fn table2(inlet_velocity: f64, rho_g: f64) -> Self {
        Boundaries {
            inlet_velocity,
            outlet_pressure: OUTLET_KINEMATIC_PRESSURE * rho_g,
        }
    }
}

/// Whether face `m` (index along d) of component d is an unknown of the momentum equation:
/// interior faces, plus the outlet faces for y. Side-wall faces (x, z) and inlet faces (y = 0) are
/// fixed.
#[inline]
pub fn is_unknown(d: usize, m: usize, n_d: usize) -> bool {
    if d == 1 {
        m >= 1
    } else {
        m >= 1 && m < n_d
    }
}

/// What lies beyond the grid along axis e on side `high`: used for ghost values of tangential
/// velocity components.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Side {
    /// Full-slip wall: ghost = interior (zero gradient), no flux.
    SlipWall,
    /// Inlet: tangential velocity 0 (ghost = −interior), flux U.
    Inlet,
    /// Outlet: zero gradient.
    Outlet,
}

/// Which boundary the low (`high` = false) or high side of axis `e` is: the bottom of the vertical
/// axis (1) is the inlet, its top the outlet, every other side a full-slip wall (Table 2).
#[inline]
pub fn side(e: usize, high: bool) -> Side {
    match (e, high) {
        (1, false) => Side::Inlet,
        (1, true) => Side::Outlet,
        _ => Side::SlipWall,
    }
}
