//! Minimum fluidization from Ergun's equation (paper Eqs. 4.1–4.2, App. B Eq. B.4).

use crate::ergun::{ERGUN_INERTIAL, ERGUN_VISCOUS};

/// Archimedes number Ar = d³ (ρ − ρ_g) g / (ρ_g ν²) (Eq. 4.2 and App. B), dimensionless.
///
/// `d` particle diameter (m), `rho` particle density and `rho_g` gas density (kg/m³),
/// `nu` kinematic gas viscosity (m²/s), `g` gravity (m/s²).
pub fn archimedes(d: f64, rho: f64, rho_g: f64, nu: f64, g: f64) -> f64 {
    d * d * d * (rho - rho_g) * g / (rho_g * nu * nu)
}

/// The coefficients (a, b) of Eq. 4.2, a Re² + b Re = Ar, with a = 1.75/ε³ and b = 150(1−ε)/ε³.
pub fn eq42_coefficients(eps: f64) -> (f64, f64) {
    let e3 = eps * eps * eps;
    (ERGUN_INERTIAL / e3, ERGUN_VISCOUS * (1.0 - eps) / e3)
}

/// Ar(Re_mf, ε) = (1.75/ε³) Re_mf² + (150(1−ε)/ε³) Re_mf, the inverse of [`re_mf`] (Eq. 4.2).
pub fn archimedes_from_re_mf(re_mf: f64, eps: f64) -> f64 {
    let (a, b) = eq42_coefficients(eps);
    (a * re_mf + b) * re_mf
}

/// Minimum-fluidization Reynolds number Re_mf = d U_mf / ν solving Eq. 4.2,
/// (1.75/ε³) Re_mf² + (150(1−ε)/ε³) Re_mf = Ar, for Ar ≥ 0.
///
/// Positive root in the cancellation-free form Re_mf = 2 Ar / (b + sqrt(b² + 4 a Ar)).
/// Re_mf(3.402e5, 0.4) = 88.75 (the paper's bulk).
pub fn re_mf(ar: f64, eps: f64) -> f64 {
    let (a, b) = eq42_coefficients(eps);
    2.0 * ar / (b + (b * b + 4.0 * a * ar).sqrt())
}

/// Minimum fluidization velocity U_mf = Re_mf ν / d in m/s (Eq. 4.1–4.2), for particles of
/// diameter `d` (m) with Archimedes number `ar`, in a gas of kinematic viscosity `nu` (m²/s).
pub fn u_mf(ar: f64, eps: f64, d: f64, nu: f64) -> f64 {
    re_mf(ar, eps) * nu / d
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_bulk_numbers() {
        let ar = archimedes(1.16e-3, 6000.0, 1.2, 1.5e-5, 9.81);
        assert!((ar / 3.402e5 - 1.0).abs() < 1e-3, "Ar_b = {ar}");
        let re = re_mf(ar, 0.4);
        assert!((re - 88.75).abs() < 0.01, "Re_mf,b = {re}");
        let u = u_mf(ar, 0.4, 1.16e-3, 1.5e-5);
        assert!((u - 1.148).abs() < 1e-3, "U_mf,b = {u}");
    }

    #[test]
    fn re_mf_inverts_archimedes_over_many_decades() {
        for i in 0..=60 {
            let ar = 10f64.powf(-6.0 + 0.25 * i as f64);
            let re = re_mf(ar, 0.4);
            let back = archimedes_from_re_mf(re, 0.4);
            assert!((back / ar - 1.0).abs() < 1e-13, "Ar = {ar}: {back}");
        }
        assert_eq!(re_mf(0.0, 0.4), 0.0);
    }

    #[test]
    fn creeping_and_inertial_limits() {
        // Small Ar: Re ≈ Ar / b; large Ar: Re ≈ sqrt(Ar / a).
        let (a, b) = eq42_coefficients(0.4);
        assert!((re_mf(1e-8, 0.4) / (1e-8 / b) - 1.0).abs() < 1e-9);
        assert!((re_mf(1e16, 0.4) / (1e16f64 / a).sqrt() - 1.0).abs() < 1e-3);
    }
}
