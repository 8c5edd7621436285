//! Materials and their pair mixing for the Hertz-Mindlin contact (docs/physics.md §3).

use crate::error::DemError;

/// An elastic, frictional material (paper Table 1: E = 5 MPa, ν = 0.45, e = 0.3, μ = 0.15).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Material {
    /// Young's modulus E \[Pa\].
    pub youngs_modulus: f64,
    /// Poisson ratio ν \[-\].
    pub poisson_ratio: f64,
    /// Coefficient of normal restitution e \[-\] (0 < e ≤ 1).
    pub restitution: f64,
    /// Coulomb friction coefficient μ \[-\].
    pub friction: f64,
    /// Particle density ρ \[kg/m³\] (unused for walls).
    pub density: f64,
}

impl Material {
    /// The paper's bulk material (Table 1).
    pub fn paper_bulk() -> Self {
        use granbub_model::paper;
        Material {
            youngs_modulus: paper::YOUNGS_MODULUS,
            poisson_ratio: paper::POISSON_RATIO,
            restitution: paper::RESTITUTION,
            friction: paper::FRICTION,
            density: paper::RHO_B,
        }
    }

    /// Shear modulus G = E / (2(1 + ν)).
    pub fn shear_modulus(&self) -> f64 {
        self.youngs_modulus / (2.0 * (1.0 + self.poisson_ratio))
    }

    /// Checks every property's range; errors name `name`.field.
    pub fn validate(&self, name: &str) -> Result<(), DemError> {
        let f = |k: &str| format!("{name}.{k}");
        if !(self.youngs_modulus.is_finite() && self.youngs_modulus > 0.0) {
            return Err(DemError::invalid(
                &f("youngs_modulus"),
                self.youngs_modulus,
                "must be > 0 Pa",
            ));
        }
        if !(self.poisson_ratio.is_finite()
            && self.poisson_ratio > -1.0
            && self.poisson_ratio < 0.5)
        {
            return Err(DemError::invalid(
                &f("poisson_ratio"),
                self.poisson_ratio,
                "must be in (-1, 0.5)",
            ));
        }
        if !(self.restitution.is_finite() && self.restitution > 0.0 && self.restitution <= 1.0) {
            return Err(DemError::invalid(
                &f("restitution"),
                self.restitution,
                "must be in (0, 1]",
            ));
        }
        if !(self.friction.is_finite() && self.friction >= 0.0) {
            return Err(DemError::invalid(
                &f("friction"),
                self.friction,
                "must be >= 0",
            ));
        }
        if !(self.density.is_finite() && self.density > 0.0) {
            return Err(DemError::invalid(
                &f("density"),
                self.density,
                "must be > 0 kg/m3",
            ));
        }
        Ok(())
    }
}

/// Pair constants of the contact law between two materials (docs/physics.md §3).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PairParams {
    /// Effective Young's modulus: 1/E* = (1−ν_i²)/E_i + (1−ν_j²)/E_j.
    pub e_star: f64,
    /// Effective shear modulus: 1/G* = 2(2−ν_i)(1+ν_i)/E_i + 2(2−ν_j)(1+ν_j)/E_j.
    pub g_star: f64,
    /// Damping factor −2 sqrt(5/6) β with β = ln e / sqrt(ln² e + π²) (≥ 0).
    pub damping_factor: f64,
    /// sqrt(S_t / S_n) = sqrt(4 G*/E*): γ_t = γ_n sqrt(S_t/S_n).
    pub tangential_damping_ratio: f64,
    /// Friction coefficient μ of the pair.
    pub friction: f64,
}

impl PairParams {
    /// Mixes two materials. Restitution and friction of a pair: LIGGGHTS takes them per type pair;
    /// for two different materials we use the smaller restitution and the smaller friction
    /// (for equal materials, as in the paper, this is just their value).
    pub fn mix(a: &Material, b: &Material) -> Self {
        let e_star = 1.0
            / ((1.0 - a.poisson_ratio.powi(2)) / a.youngs_modulus
                + (1.0 - b.poisson_ratio.powi(2)) / b.youngs_modulus);
        let g_star = 1.0
            / (2.0 * (2.0 - a.poisson_ratio) * (1.0 + a.poisson_ratio) / a.youngs_modulus
                + 2.0 * (2.0 - b.poisson_ratio) * (1.0 + b.poisson_ratio) / b.youngs_modulus);
        let beta = crate::contact::damping::beta(a.restitution.min(b.restitution));
        PairParams {
            e_star,
            g_star,
            damping_factor: -2.0 * (5.0f64 / 6.0).sqrt() * beta,
            tangential_damping_ratio: (4.0 * g_star / e_star).sqrt(),
            friction: a.friction.min(b.friction),
        }
    }
}

/// Pair constants for every (material, material) and (material, wall material) combination.
#[derive(Debug, Clone)]
pub struct MaterialTable {
    /// The materials, by index.
    pub materials: Vec<Material>,
    n: usize,
    pairs: Vec<PairParams>,
}

impl MaterialTable {
    /// The table of the materials (1 to 255), each validated, with every pair mixed.
    pub fn new(materials: Vec<Material>) -> Result<Self, DemError> {
        if materials.is_empty() || materials.len() > 255 {
            return Err(DemError::invalid(
                "materials",
                materials.len(),
                "need 1..255 materials",
            ));
        }
        for (k, m) in materials.iter().enumerate() {
            m.validate(&format!("materials[{k}]"))?;
        }
        let n = materials.len();
        let mut pairs = Vec::with_capacity(n * n);
        for a in &materials {
            for b in &materials {
                pairs.push(PairParams::mix(a, b));
            }
        }
        Ok(MaterialTable {
            materials,
            n,
            pairs,
        })
    }

    /// The pair constants of materials `a` and `b`.
    #[inline(always)]
    pub fn pair(&self, a: u8, b: u8) -> &PairParams {
        self.pair_by_index(self.pair_index(a, b))
    }

    /// Index of the pair (a, b) for [`MaterialTable::pair_by_index`] (at most 255² pairs).
    #[inline(always)]
    pub fn pair_index(&self, a: u8, b: u8) -> u16 {
        (a as usize * self.n + b as usize) as u16
    }

    #[inline(always)]
    /// The pair constants of pair index `k` ([`MaterialTable::pair_index`]).
    pub fn pair_by_index(&self, k: u16) -> &PairParams {
        &self.pairs[k as usize]
    }

    /// Number of materials.
    pub fn len(&self) -> usize {
        self.n
    }

    /// Whether there is no material.
    pub fn is_empty(&self) -> bool {
        self.n == 0
    }
}
