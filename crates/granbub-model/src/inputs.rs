//! Model inputs: the dimensionless groups (Re_b, Ar_b, ε) and the dimensional bed/gas properties
//! they come from (paper section 2, Eq. 4.2), with validation.

use std::fmt;

use crate::error::{
    check_d_star, check_eps, check_u_c_star, check_w_star, finite, positive, ModelError, Param,
};
use crate::{ergun, fluidization, gas_shift, neutral_buoyancy};

/// Lower end of the d* range where the model is most accurate (section 5).
pub const VALID_D_STAR_MIN: f64 = 0.4;
/// Upper end of the d* range where the model is most accurate (section 5).
pub const VALID_D_STAR_MAX: f64 = 2.5;

/// Dimensional properties of the bulk particles and the gas (paper section 2 and Table 1).
///
/// [`Default`] gives the paper's: d_b = 1.16 mm, ρ_b = 6000 kg/m³, ρ_g = 1.2 kg/m³,
/// ν = 1.5e-5 m²/s, g = 9.81 m/s².
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BedProperties {
    /// Bulk particle diameter d_b (m).
    pub d_b: f64,
    /// Bulk particle density ρ_b (kg/m³).
    pub rho_b: f64,
    /// Gas density ρ_g (kg/m³).
    pub rho_g: f64,
    /// Kinematic gas viscosity ν (m²/s).
    pub nu: f64,
    /// Gravitational acceleration g (m/s²).
    pub g: f64,
}

impl Default for BedProperties {
    fn default() -> Self {
        Self::PAPER
    }
}

impl BedProperties {
    /// The paper's bulk and gas (section 2): glass-like beads in air.
    pub const PAPER: BedProperties = BedProperties {
        d_b: crate::paper::D_B,
        rho_b: crate::paper::RHO_B,
        rho_g: crate::paper::RHO_G,
        nu: crate::paper::NU,
        g: crate::paper::G,
    };

    /// Checks all values are finite and positive and ρ_b > ρ_g.
    pub fn validate(&self) -> Result<(), ModelError> {
        positive(Param::DB, self.d_b)?;
        positive(Param::RhoB, self.rho_b)?;
        positive(Param::RhoG, self.rho_g)?;
        positive(Param::Nu, self.nu)?;
        positive(Param::G, self.g)?;
        if self.rho_b <= self.rho_g {
            return Err(ModelError::BulkNotDenserThanGas {
                rho_b: self.rho_b,
                rho_g: self.rho_g,
            });
        }
        Ok(())
    }

    /// Ar_b = d_b³ (ρ_b − ρ_g) g / (ρ_g ν²) (Eq. 4.2); 3.402e5 for the paper's bulk.
    pub fn archimedes(&self) -> f64 {
        fluidization::archimedes(self.d_b, self.rho_b, self.rho_g, self.nu, self.g)
    }

    /// Re_b = U d_b / ν for a superficial gas velocity `u` in m/s (section 3).
    pub fn reynolds(&self, u: f64) -> f64 {
        u * self.d_b / self.nu
    }

    /// U_mf,b = Re_mf,b ν / d_b in m/s, with Re_mf,b from Eq. 4.2 (1.148 m/s for the paper's bulk
    /// at ε = 0.4; the paper quotes 1.13 m/s and uses that as its inlet velocity).
    pub fn u_mf(&self, eps: f64) -> f64 {
        fluidization::u_mf(self.archimedes(), eps, self.d_b, self.nu)
    }
}

/// The dimensionless inputs of the analytic model: Re_b, Ar_b and ε (sections 3–4).
///
/// [`Default`] is the paper's regime map (Figs. 3–4): ε = 0.4, Ar_b = 3.402e5 from
/// [`BedProperties::PAPER`], and Re_b = Re_mf,b(Ar_b) = 88.75 (i.e. U = U_mf,b, the model's first
/// assumption in section 4). Note that the paper's *simulations* use U = 1.13 m/s (Re_b = 87.4);
/// this type never converts one into the other: build it [`from_dimensional`](Self::from_dimensional)
/// with a velocity when you want that.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ModelInputs {
    re_b: f64,
    ar_b: f64,
    eps: f64,
}

impl Default for ModelInputs {
    fn default() -> Self {
        Self::paper()
    }
}

/// The paper's void fraction ε = 0.4 (section 3).
pub const PAPER_EPS: f64 = 0.4;

impl ModelInputs {
    /// From the dimensionless groups directly. Re_b > 0, Ar_b > 0, 0 < ε < 1, all finite.
    pub fn new(re_b: f64, ar_b: f64, eps: f64) -> Result<Self, ModelError> {
        positive(Param::ReB, re_b)?;
        positive(Param::ArB, ar_b)?;
        check_eps(eps)?;
        Ok(Self { re_b, ar_b, eps })
    }

    /// With the inlet at minimum fluidization of the bulk, U = U_mf,b (section 4): Re_b = Re_mf,b(Ar_b)
    /// from Eq. 4.2.
    pub fn at_minimum_fluidization(ar_b: f64, eps: f64) -> Result<Self, ModelError> {
        positive(Param::ArB, ar_b)?;
        check_eps(eps)?;
        Self::new(fluidization::re_mf(ar_b, eps), ar_b, eps)
    }

    /// From dimensional values: Re_b = U d_b/ν (section 3), Ar_b = d_b³(ρ_b − ρ_g) g/(ρ_g ν²)
    /// (Eq. 4.2). `u` is the superficial inlet gas velocity in m/s.
    pub fn from_dimensional(u: f64, bed: &BedProperties, eps: f64) -> Result<Self, ModelError> {
        positive(Param::U, u)?;
        bed.validate()?;
        Self::new(bed.reynolds(u), bed.archimedes(), eps)
    }

    /// The paper's model inputs (Figs. 3–4): ε = 0.4, Ar_b = 3.402e5, Re_b = 88.75.
    pub fn paper() -> Self {
        let ar_b = BedProperties::PAPER.archimedes();
        Self {
            re_b: fluidization::re_mf(ar_b, PAPER_EPS),
            ar_b,
            eps: PAPER_EPS,
        }
    }

    /// Bulk Reynolds number Re_b = U d_b / ν.
    pub fn re_b(&self) -> f64 {
        self.re_b
    }
    /// Bulk Archimedes number Ar_b = d_b³ (ρ_b − ρ_g) g / (ρ_g ν²).
    pub fn ar_b(&self) -> f64 {
        self.ar_b
    }
    /// Void fraction ε of both packings.
    pub fn eps(&self) -> f64 {
        self.eps
    }
    /// k = 150 (1 − ε)/1.75 (Eq. 3.3).
    pub fn k(&self) -> f64 {
        ergun::k(self.eps)
    }
    /// Re_mf,b(Ar_b) from Eq. 4.2: the Re_b at which the bulk is just fluidized.
    pub fn re_mf_b(&self) -> f64 {
        fluidization::re_mf(self.ar_b, self.eps)
    }
    /// U / U_mf,b = Re_b / Re_mf,b(Ar_b); 1 for the paper's model inputs.
    pub fn fluidization_ratio(&self) -> f64 {
        self.re_b / self.re_mf_b()
    }

    /// Gas shift (U_c*, U_b*) for a cluster with size ratio d* and width W* (Eqs. 3.1, 3.3).
    pub fn gas_shift(&self, d_star: f64, w_star: f64) -> Result<gas_shift::GasShift, ModelError> {
        check_d_star(d_star)?;
        check_w_star(w_star)?;
        Ok(gas_shift::solve(d_star, w_star, self.re_b, self.eps))
    }

    /// Neutral buoyancy limit Δρ*_NB(d*; W*) (section 4, Eq. 4.2 with Re_mf,c = d* Re_b U_c*).
    pub fn delta_rho_nb(&self, d_star: f64, w_star: f64) -> Result<f64, ModelError> {
        check_d_star(d_star)?;
        check_w_star(w_star)?;
        Ok(neutral_buoyancy::delta_rho_nb(
            d_star, w_star, self.re_b, self.ar_b, self.eps,
        ))
    }

    /// The neutral buoyancy limit for a given gas shift U_c* instead of the model's (section 4,
    /// App. B Eqs. B.5-B.7 with Re_mf,c = d* Re_b U_c*): the density at which a cluster whose
    /// particles see u_c = U U_c* is just fluidized. With a simulated U_c* this is the paper's
    /// criterion (the cluster rises where Δρ* < Δρ*_NB) applied to the simulation's own gas shift.
    pub fn delta_rho_nb_at_u_c(&self, d_star: f64, u_c_star: f64) -> Result<f64, ModelError> {
        check_d_star(d_star)?;
        check_u_c_star(u_c_star)?;
        Ok(neutral_buoyancy::delta_rho_nb_from_u_c(
            d_star, u_c_star, self.re_b, self.ar_b, self.eps,
        ))
    }
}

/// A warning that d* is outside 0.4 < d* < 2.5, where the model is most accurate (section 5).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ValidityWarning {
    /// The d* that triggered the warning.
    pub d_star: f64,
}

impl fmt::Display for ValidityWarning {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "d* = {} is outside {VALID_D_STAR_MIN} < d* < {VALID_D_STAR_MAX}, where the model is most \
             accurate (section 5: small particles percolate into the voids of large ones)",
            self.d_star
        )
    }
}

/// `Some` warning when d* is outside the open interval 0.4 < d* < 2.5 (section 5), `None` inside.
/// Non-finite d* also warns (it is rejected by validation anyway).
pub fn validity_warning(d_star: f64) -> Option<ValidityWarning> {
    if finite(Param::DStar, d_star).is_ok()
        && d_star > VALID_D_STAR_MIN
        && d_star < VALID_D_STAR_MAX
    {
        None
    } else {
        Some(ValidityWarning { d_star })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_defaults() {
        let p = ModelInputs::default();
        assert!((p.ar_b() / 3.402e5 - 1.0).abs() < 1e-3, "{}", p.ar_b());
        assert!((p.re_b() - 88.75).abs() < 0.01, "{}", p.re_b());
        assert!((p.k() - 51.43).abs() < 0.005);
        assert_eq!(p.eps(), 0.4);
        assert!((p.fluidization_ratio() - 1.0).abs() < 1e-14);
        assert!((BedProperties::PAPER.u_mf(0.4) - 1.148).abs() < 1e-3);
    }

    #[test]
    fn simulation_velocity_is_kept_separate() {
        let sim = ModelInputs::from_dimensional(1.13, &BedProperties::PAPER, 0.4).unwrap();
        assert!((sim.re_b() - 1.13 * 1.16e-3 / 1.5e-5).abs() < 1e-9);
        assert_eq!(sim.ar_b(), ModelInputs::paper().ar_b());
        assert!(sim.fluidization_ratio() < 0.99);
    }

    #[test]
    fn validation_names_the_parameter() {
        let mut bed = BedProperties::PAPER;
        bed.rho_b = 1.0;
        let e = ModelInputs::from_dimensional(1.0, &bed, 0.4).unwrap_err();
        assert!(matches!(e, ModelError::BulkNotDenserThanGas { .. }));
        assert!(e.to_string().contains("ρ_b"), "{e}");
        let e = ModelInputs::new(88.75, 3.4e5, 1.2).unwrap_err();
        assert_eq!(e.param(), Param::Eps);
        assert!(e.to_string().contains("(0, 1)"), "{e}");
        let e = ModelInputs::paper().gas_shift(-1.0, 0.1).unwrap_err();
        assert!(
            e.to_string().contains("d*") && e.to_string().contains("> 0"),
            "{e}"
        );
        let e = ModelInputs::paper()
            .delta_rho_nb(1.0, f64::INFINITY)
            .unwrap_err();
        assert!(matches!(
            e,
            ModelError::NotFinite {
                param: Param::WStar,
                ..
            }
        ));
        assert!(ModelInputs::new(-1.0, 3.4e5, 0.4).is_err());
        assert!(ModelInputs::from_dimensional(0.0, &BedProperties::PAPER, 0.4).is_err());
    }

    #[test]
    fn neutral_buoyancy_at_a_given_gas_shift() {
        let p = ModelInputs::paper();
        // the model's own U_c* gives the model's limit
        for (d, w) in [(0.5, 0.15), (1.75, 0.15), (2.0, 0.3)] {
            let uc = p.gas_shift(d, w).unwrap().u_c_star;
            let a = p.delta_rho_nb_at_u_c(d, uc).unwrap();
            assert_eq!(a, p.delta_rho_nb(d, w).unwrap());
        }
        // equal particles, no shift, inlet at U_mf,b: Re_mf,c = Re_b, so Ar_c = Ar_b (Eq. 4.2)
        assert!((p.delta_rho_nb_at_u_c(1.0, 1.0).unwrap() - 1.0).abs() < 1e-12);
        // Eq. 4.2 by hand at d* = 0.75, U_c* = 0.897, ε = 0.4: Re_mf,c = 0.75 · 88.75 · 0.897,
        // Ar_c = (1.75/ε³) Re² + (150 (1 − ε)/ε³) Re, over d*³ Ar_b
        let re = 0.75 * p.re_b() * 0.897;
        let ar_c = 1.75 / 0.064 * re * re + 150.0 * 0.6 / 0.064 * re;
        let hand = ar_c / (0.421875 * p.ar_b());
        let nb = p.delta_rho_nb_at_u_c(0.75, 0.897).unwrap();
        assert!((nb / hand - 1.0).abs() < 1e-12, "{nb} vs {hand}");
        assert!((nb - 1.264).abs() < 1e-3, "{nb}");
        // more gas through the cluster supports a denser one
        assert!(
            p.delta_rho_nb_at_u_c(0.75, 0.9).unwrap() < p.delta_rho_nb_at_u_c(0.75, 1.0).unwrap()
        );
        let e = p.delta_rho_nb_at_u_c(1.0, 0.0).unwrap_err();
        assert_eq!(e.param(), Param::UcStar);
        assert!(p.delta_rho_nb_at_u_c(1.0, f64::NAN).is_err());
        assert!(p.delta_rho_nb_at_u_c(-1.0, 1.0).is_err());
    }

    #[test]
    fn validity_range_is_open() {
        assert!(validity_warning(0.4).is_some());
        assert!(validity_warning(0.41).is_none());
        assert!(validity_warning(2.49).is_none());
        assert!(validity_warning(2.5).is_some());
        assert!(validity_warning(3.0)
            .unwrap()
            .to_string()
            .contains("0.4 < d* < 2.5"));
    }
}
