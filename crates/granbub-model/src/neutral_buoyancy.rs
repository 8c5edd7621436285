//! The neutral buoyancy limit Δρ*_NB (paper section 4, Eqs. 3.1–4.2; appendix B).
//!
//! A cluster is neutrally buoyant when the gas velocity through it, u_c = U U_c*, equals the
//! minimum fluidization velocity of its own particles, U_mf,c. In dimensionless form
//! Re_mf,c = d* Re_b U_c*, Ar_c follows from Eq. 4.2, and since Ar_c/Ar_b = d*³ Δρ*,
//! Δρ*_NB = Ar_c / (d*³ Ar_b), with Δρ* = (ρ_c − ρ_g)/(ρ_b − ρ_g).

use crate::fluidization;
use crate::gas_shift;

/// Δρ*_NB(d*; W*, Re_b, Ar_b, ε), the relative density difference at which a cluster of width
/// W* and particle-size ratio d* is neutrally buoyant (section 4, Eq. 4.2 with Re_mf,c = d* Re_b U_c*,
/// App. B Eqs. B.5–B.7). Inputs are not validated (see [`crate::ModelInputs::delta_rho_nb`]).
///
/// With W* = 0 and Ar_b = Ar(Re_b) (i.e. U = U_mf,b) this is exactly 1 for every d* (App. B).
pub fn delta_rho_nb(d_star: f64, w_star: f64, re_b: f64, ar_b: f64, eps: f64) -> f64 {
    let gs = gas_shift::solve(d_star, w_star, re_b, eps);
    delta_rho_nb_from_u_c(d_star, gs.u_c_star, re_b, ar_b, eps)
}

/// Δρ*_NB for a known gas shift U_c* (App. B Eqs. B.5–B.7): Re_mf,c = d* Re_b U_c*,
/// Ar_c = (1.75/ε³) Re_mf,c² + (150(1−ε)/ε³) Re_mf,c (Eq. 4.2), Δρ*_NB = Ar_c / (d*³ Ar_b).
pub fn delta_rho_nb_from_u_c(d_star: f64, u_c_star: f64, re_b: f64, ar_b: f64, eps: f64) -> f64 {
    let re_c = d_star * re_b * u_c_star;
    let ar_c = fluidization::archimedes_from_re_mf(re_c, eps);
    ar_c / (d_star * d_star * d_star * ar_b)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn infinitely_small_cluster_is_neutral_at_equal_density() {
        let re_b = 88.75;
        let ar_b = fluidization::archimedes_from_re_mf(re_b, 0.4);
        for d in [0.3, 0.5, 1.0, 1.7, 3.0] {
            let nb = delta_rho_nb(d, 0.0, re_b, ar_b, 0.4);
            assert!((nb - 1.0).abs() < 1e-12, "d* = {d}: {nb}");
        }
    }

    #[test]
    fn fig3b_shape() {
        // Fig. 3(b): above 1 for d* < 1, below 1 for d* > 1, flatter for smaller W*.
        let ar_b = 3.402e5;
        let re_b = fluidization::re_mf(ar_b, 0.4);
        let nb = |d, w| delta_rho_nb(d, w, re_b, ar_b, 0.4);
        assert!(nb(0.5, 0.15) > 1.0 && nb(2.0, 0.15) < 1.0);
        assert!(nb(0.5, 0.4) > nb(0.5, 0.15) && nb(2.0, 0.4) < nb(2.0, 0.15));
        // W* = 1: no gas shift, Δρ*_NB = Ar(d* Re_b)/(d*³ Ar_b).
        let full = delta_rho_nb_from_u_c(2.0, 1.0, re_b, ar_b, 0.4);
        assert!(full < nb(2.0, 0.4));
    }
}
