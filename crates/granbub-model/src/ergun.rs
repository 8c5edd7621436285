//! Ergun's packed-bed pressure drop (paper Eq. 3.2 / A.3) and its constant k.

/// Ergun's viscous coefficient, 150 (Eq. 3.2).
pub const ERGUN_VISCOUS: f64 = 150.0;
/// Ergun's inertial coefficient, 1.75 (Eq. 3.2).
pub const ERGUN_INERTIAL: f64 = 1.75;

/// k = 150 (1 − ε) / 1.75, the ratio of Ergun's viscous to inertial term (Eq. 3.3, App. A).
///
/// k = 51.43 at ε = 0.4 (the paper prints 85.7 (1 − ε) ≈ 51.42).
pub fn k(eps: f64) -> f64 {
    ERGUN_VISCOUS * (1.0 - eps) / ERGUN_INERTIAL
}

/// Pressure gradient Δp/L (Pa/m) across a packing of spheres of diameter `d` (m) and void
/// fraction `eps`, for superficial gas velocity `u` (m/s), gas density `rho_g` (kg/m³) and
/// kinematic viscosity `nu` (m²/s) — Ergun's equation (Eq. 3.2 / A.3):
/// Δp/L = 150 μ_g (1−ε)²/(ε³ d²) u + 1.75 ρ_g (1−ε)/(ε³ d) u², with μ_g = ν ρ_g.
pub fn pressure_gradient(u: f64, d: f64, eps: f64, rho_g: f64, nu: f64) -> f64 {
    let e3 = eps * eps * eps;
    let mu = nu * rho_g;
    ERGUN_VISCOUS * mu * (1.0 - eps) * (1.0 - eps) / (e3 * d * d) * u
        + ERGUN_INERTIAL * rho_g * (1.0 - eps) / (e3 * d) * u * u
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn k_at_paper_void_fraction() {
        assert!((k(0.4) - 51.428_571_428_571_43).abs() < 1e-12);
        assert!((k(0.4) - 51.43).abs() < 0.005);
    }

    #[test]
    fn pressure_gradient_at_u_mf_balances_weight() {
        // Eq. 4.1: at U_mf the Ergun pressure gradient equals (1-ε)(ρ_b-ρ_g) g.
        let (d, eps, rho_b, rho_g, nu, g) = (1.16e-3, 0.4, 6000.0, 1.2, 1.5e-5, 9.81);
        let ar = crate::fluidization::archimedes(d, rho_b, rho_g, nu, g);
        let u = crate::fluidization::u_mf(ar, eps, d, nu);
        let dp = pressure_gradient(u, d, eps, rho_g, nu);
        let weight = (1.0 - eps) * (rho_b - rho_g) * g;
        assert!((dp / weight - 1.0).abs() < 1e-12, "{dp} vs {weight}");
        // docs/physics.md §4: 35.3 kPa/m.
        assert!((weight - 35_309.0).abs() < 10.0, "{weight}");
    }
}
