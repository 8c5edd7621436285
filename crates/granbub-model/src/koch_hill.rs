//! The Koch-Hill drag correlation (Koch & Hill 2001, Annu. Rev. Fluid Mech. 33; Hill, Koch &
//! Ladd 2001, JFM 448), as cfdemCoupling's `KochHillDrag` codes it: the drag law of the paper's
//! simulations (section 2). This is the one definition of F0 and F3; `granbub-cfd`'s drag law
//! and the finite-cluster model ([`crate::finite_cluster`]) both call it.
//!
//! With φ = 1 − ε and Re_p = d ε w/ν (w the interstitial slip), the drag per unit volume of the
//! fluid-particle system is β w with β = 18 μ ε² (F0 + F3 Re_p/2)/d². In a fixed bed at
//! superficial velocity U (w = U/ε) the dynamic pressure gradient is φ β U/ε² (model A), which is
//! Forchheimer's form a U + b U² with
//!
//! * a = 18 μ φ F0(φ)/d²,
//! * b = 9 ρ_g φ F3(φ)/d.

/// F0(φ) of cfdemCoupling: (1 + 3√(φ/2) + 135/64 φ ln φ + 16.14 φ)/(1 + 0.681 φ − 8.48 φ² + 8.16 φ³)
/// for φ < 0.4, 10 φ/ε³ otherwise.
#[inline]
pub fn f0(phi: f64) -> f64 {
    let eps = 1.0 - phi;
    if phi < 0.4 {
        let ln = if phi > 0.0 { phi * phi.ln() } else { 0.0 };
        (1.0 + 3.0 * (0.5 * phi).sqrt() + 135.0 / 64.0 * ln + 16.14 * phi)
            / (1.0 + 0.681 * phi - 8.48 * phi * phi + 8.16 * (phi * phi * phi))
    } else {
        10.0 * phi / (eps * eps * eps)
    }
}

/// F3(φ) of cfdemCoupling: 0.0673 + 0.212 φ + 0.0232/ε⁵.
#[inline]
pub fn f3(phi: f64) -> f64 {
    let eps = 1.0 - phi;
    let eps2 = eps * eps;
    0.0673 + 0.212 * phi + 0.0232 / (eps2 * eps2 * eps)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn f0_is_continuous_enough_at_the_switch_and_matches_the_dense_form() {
        // Above φ = 0.4 the dense-bed form 10 φ/ε³; at φ = 0.6 (ε = 0.4): 10·0.6/0.064 = 93.75.
        assert!((f0(0.6) - 93.75).abs() < 1e-12);
        // The dilute form tends to Stokes drag (F0 → 1) as φ → 0.
        assert!((f0(0.0) - 1.0).abs() < 1e-15);
        assert!((f3(0.0) - (0.0673 + 0.0232)).abs() < 1e-15);
    }
}
