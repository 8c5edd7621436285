//! Normal elastic sub-model: Hertz (docs/physics.md §3), with the viscoelastic normal force.

use super::NormalForceMode;
use crate::simd::Real;

/// Hertz stiffnesses at overlap δ: S_n = 2 E* sqrt(R* δ), k_n = (4/3) E* sqrt(R* δ),
/// so that the elastic force k_n δ = (4/3) E* sqrt(R*) δ^{3/2}.
#[derive(Debug, Clone, Copy)]
pub struct HertzStiffness<T = f64> {
    /// sqrt(R* δ) \[m\].
    pub sqrt_rd: T,
    /// Contact stiffness S_n = 2 E* sqrt(R* δ) \[N/m\].
    pub s_n: T,
    /// Secant stiffness k_n = (4/3) E* sqrt(R* δ) \[N/m\].
    pub k_n: T,
}

/// Hertz normal stiffness for effective modulus `e_star`, effective radius `r_star`, overlap `delta`
/// (one contact with `f64`, eight with [`crate::simd::F64x8`]).
#[inline(always)]
pub fn hertz<T: Real>(e_star: T, r_star: T, delta: T) -> HertzStiffness<T> {
    let sqrt_rd = (r_star * delta).sqrt();
    HertzStiffness {
        sqrt_rd,
        s_n: T::splat(2.0) * e_star * sqrt_rd,
        k_n: T::splat(4.0 / 3.0) * e_star * sqrt_rd,
    }
}

/// Normal force F_n = k_n δ − γ_n v_n (signed, positive repulsive; v_n < 0 approaching).
/// [`NormalForceMode::Unclipped`] keeps attractive values (LIGGGHTS);
/// [`NormalForceMode::ClipAttractive`] gives max(F_n, 0).
#[inline(always)]
pub fn force<T: Real>(k_n: T, delta: T, gamma_n: T, v_n: T, mode: NormalForceMode) -> T {
    let f_n = k_n * delta - gamma_n * v_n;
    if mode == NormalForceMode::ClipAttractive {
        f_n.max(T::splat(0.0))
    } else {
        f_n
    }
}
