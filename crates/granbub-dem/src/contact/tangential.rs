//! Tangential sub-model: Mindlin-type spring with history and a Coulomb cap (LIGGGHTS
//! `tangential history`, docs/physics.md §3).

use super::{dot, Vec3T};
use crate::simd::Real;

/// Mindlin tangential stiffness k_t = S_t = 8 G* sqrt(R* δ), from G* and sqrt(R* δ) of
/// [`super::normal::hertz`].
#[inline(always)]
pub fn mindlin_stiffness<T: Real>(g_star: T, sqrt_rd: T) -> T {
    T::splat(8.0) * g_star * sqrt_rd
}

/// Updates the tangential history ξ and returns the tangential force on particle i.
///
/// ξ += v_t dt, then ξ −= (ξ·n) n (rotation onto the tangent plane); F_t = −k_t ξ.
/// If k_t|ξ| > μ|F_n| the force is scaled to μ|F_n|, ξ is reset to −F_t/k_t and no damping is added;
/// otherwise F_t = −k_t ξ − γ_t v_t. |F_n| includes damping and F_n may be attractive (LIGGGHTS).
///
/// Branch-free (both forms computed, one selected per lane), so that it vectorises over
/// [`crate::simd::F64x8`].
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub fn history<T: Real>(
    xi: &mut Vec3T<T>,
    v_t: Vec3T<T>,
    en: Vec3T<T>,
    k_t: T,
    gamma_t: T,
    friction: T,
    f_n_abs: T,
    dt: T,
) -> Vec3T<T> {
    let mut s = [
        xi[0] + v_t[0] * dt,
        xi[1] + v_t[1] * dt,
        xi[2] + v_t[2] * dt,
    ];
    let sn = dot(s, en);
    for k in 0..3 {
        s[k] = s[k] - sn * en[k];
    }
    let s2 = dot(s, s);
    let ft_friction = friction * f_n_abs;
    // k_t|ξ| > μ|F_n|, compared squared (no square root in the test)
    let (kts2, ff2) = (k_t * k_t * s2, ft_friction * ft_friction);
    // sliding implies s2 > 0 (k_t > 0, μ|F_n| ≥ 0); the max() only keeps sticking lanes finite.
    // Scaling F_t to μ|F_n|: ξ = −F_t/k_t is ξ scaled by the same ratio.
    let ratio = ft_friction / (k_t * s2.max(T::splat(f64::MIN_POSITIVE)).sqrt());
    let mut ft = s;
    for k in 0..3 {
        let sk = kts2.if_gt(ff2, s[k] * ratio, s[k]);
        let spring = -k_t * sk;
        ft[k] = kts2.if_gt(ff2, spring, spring - gamma_t * v_t[k]);
        xi[k] = sk;
    }
    ft
}
