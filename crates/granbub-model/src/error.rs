//! Typed validation errors of the model inputs (hand-written `Display`, no dependencies).

use std::fmt;

/// A model parameter, named so that front ends (the CLI) can map it to their own flag names.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Param {
    /// Relative particle diameter d* = d_c / d_b.
    DStar,
    /// Relative cluster width W* = W_c / W.
    WStar,
    /// Relative density difference Δρ* = (ρ_c − ρ_g)/(ρ_b − ρ_g).
    DeltaRho,
    /// Void fraction ε.
    Eps,
    /// Bulk Reynolds number Re_b = U d_b / ν.
    ReB,
    /// Bulk Archimedes number Ar_b.
    ArB,
    /// Superficial inlet gas velocity U (m/s).
    U,
    /// Bulk particle diameter d_b (m).
    DB,
    /// Bulk particle density ρ_b (kg/m³).
    RhoB,
    /// Gas density ρ_g (kg/m³).
    RhoG,
    /// Kinematic gas viscosity ν (m²/s).
    Nu,
    /// Gravitational acceleration g (m/s²).
    G,
    /// A cone-band table entry (d*, Δρ*_upper).
    ConeBand,
    /// Gas shift U_c* = u_c / U (a measured one, for Δρ*_NB at a given gas shift).
    UcStar,
    /// The bulk's void fraction ε_b (the finite-cluster model).
    EpsB,
    /// The cluster's void fraction ε_c (the finite-cluster model).
    EpsC,
    /// The bed's aspect H/W (the finite-cluster model).
    BedAspect,
    /// The cluster's aspect H_c/W_c (the finite-cluster model).
    ClusterAspect,
    /// The height of the cluster's lower edge over the bed width, y_0/W (the finite-cluster model).
    ClusterBottom,
    /// Cells of a grid (the finite-cluster model on a given grid).
    Cells,
}

impl Param {
    /// The symbol of the parameter as written in the paper (plain text).
    pub fn symbol(self) -> &'static str {
        match self {
            Param::DStar => "d*",
            Param::WStar => "W*",
            Param::DeltaRho => "Δρ*",
            Param::Eps => "ε",
            Param::ReB => "Re_b",
            Param::ArB => "Ar_b",
            Param::U => "U",
            Param::DB => "d_b",
            Param::RhoB => "ρ_b",
            Param::RhoG => "ρ_g",
            Param::Nu => "ν",
            Param::G => "g",
            Param::ConeBand => "cone band",
            Param::UcStar => "U_c*",
            Param::EpsB => "ε_b",
            Param::EpsC => "ε_c",
            Param::BedAspect => "H/W",
            Param::ClusterAspect => "H_c/W_c",
            Param::ClusterBottom => "y_0/W",
            Param::Cells => "cells",
        }
    }
}

impl fmt::Display for Param {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.symbol())
    }
}

/// Error returned when a model input is outside its physical range.
#[derive(Debug, Clone, PartialEq)]
pub enum ModelError {
    /// `param` has the value `value`, which is not in `allowed` (e.g. "> 0", "[0, 1)").
    OutOfRange {
        /// Which parameter.
        param: Param,
        /// The rejected value.
        value: f64,
        /// The allowed range, human readable.
        allowed: &'static str,
    },
    /// `param` is NaN or infinite.
    NotFinite {
        /// Which parameter.
        param: Param,
        /// The rejected value.
        value: f64,
    },
    /// The bulk particles are not denser than the gas (ρ_b ≤ ρ_g), so Ar_b ≤ 0.
    BulkNotDenserThanGas {
        /// Bulk particle density ρ_b (kg/m³).
        rho_b: f64,
        /// Gas density ρ_g (kg/m³).
        rho_g: f64,
    },
    /// A cone band table is malformed (unsorted d*, too few points, ...).
    InvalidConeBand(String),
}

impl ModelError {
    /// The parameter this error is about.
    pub fn param(&self) -> Param {
        match self {
            ModelError::OutOfRange { param, .. } | ModelError::NotFinite { param, .. } => *param,
            ModelError::BulkNotDenserThanGas { .. } => Param::RhoB,
            ModelError::InvalidConeBand(_) => Param::ConeBand,
        }
    }
}

impl fmt::Display for ModelError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ModelError::OutOfRange {
                param,
                value,
                allowed,
            } => write!(f, "{param} = {value} is out of range: allowed is {param} {allowed}"),
            ModelError::NotFinite { param, value } => {
                write!(f, "{param} = {value} is not a finite number")
            }
            ModelError::BulkNotDenserThanGas { rho_b, rho_g } => write!(
                f,
                "ρ_b = {rho_b} kg/m³ must be larger than ρ_g = {rho_g} kg/m³ (bulk particles denser than the gas)"
            ),
            ModelError::InvalidConeBand(msg) => write!(f, "invalid cone band: {msg}"),
        }
    }
}

impl std::error::Error for ModelError {}

/// Checks that `value` is finite.
pub(crate) fn finite(param: Param, value: f64) -> Result<f64, ModelError> {
    if value.is_finite() {
        Ok(value)
    } else {
        Err(ModelError::NotFinite { param, value })
    }
}

/// Checks `value > 0` (and finite).
pub(crate) fn positive(param: Param, value: f64) -> Result<f64, ModelError> {
    finite(param, value)?;
    if value > 0.0 {
        Ok(value)
    } else {
        Err(ModelError::OutOfRange {
            param,
            value,
            allowed: "> 0",
        })
    }
}

/// Checks `value >= 0` (and finite).
pub(crate) fn non_negative(param: Param, value: f64) -> Result<f64, ModelError> {
    finite(param, value)?;
    if value >= 0.0 {
        Ok(value)
    } else {
        Err(ModelError::OutOfRange {
            param,
            value,
            allowed: ">= 0",
        })
    }
}

/// Validates a relative particle diameter d* > 0.
pub fn check_d_star(d_star: f64) -> Result<f64, ModelError> {
    positive(Param::DStar, d_star)
}

/// Validates a gas shift U_c* > 0.
pub fn check_u_c_star(u_c_star: f64) -> Result<f64, ModelError> {
    positive(Param::UcStar, u_c_star)
}

/// Validates a relative cluster width 0 ≤ W* < 1.
pub fn check_w_star(w_star: f64) -> Result<f64, ModelError> {
    finite(Param::WStar, w_star)?;
    if (0.0..1.0).contains(&w_star) {
        Ok(w_star)
    } else {
        Err(ModelError::OutOfRange {
            param: Param::WStar,
            value: w_star,
            allowed: "in [0, 1)",
        })
    }
}

/// Validates a void fraction 0 < ε < 1.
pub fn check_eps(eps: f64) -> Result<f64, ModelError> {
    finite(Param::Eps, eps)?;
    if eps > 0.0 && eps < 1.0 {
        Ok(eps)
    } else {
        Err(ModelError::OutOfRange {
            param: Param::Eps,
            value: eps,
            allowed: "in (0, 1)",
        })
    }
}

/// Validates a relative density difference Δρ* ≥ 0.
pub fn check_delta_rho(delta_rho: f64) -> Result<f64, ModelError> {
    non_negative(Param::DeltaRho, delta_rho)
}
