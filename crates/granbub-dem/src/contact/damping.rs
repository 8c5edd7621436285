//! Normal/tangential damping sub-model: viscoelastic damping from the restitution coefficient
//! (LIGGGHTS `hertz`, `docs/physics.md` §3): γ = −2 sqrt(5/6) β sqrt(S m*),
//! β = ln e / sqrt(ln² e + π²).
//! With Hertz stiffness this makes the restitution independent of the impact speed.

use crate::simd::Real;

/// β = ln e / sqrt(ln² e + π²) (≤ 0).
pub fn beta(restitution: f64) -> f64 {
    let l = restitution.ln();
    l / (l * l + std::f64::consts::PI.powi(2)).sqrt()
}

/// γ = damping_factor · sqrt(S m*), where damping_factor = −2 sqrt(5/6) β, for the contact
/// stiffness S (S_n normal; the tangential γ_t = γ_n sqrt(S_t/S_n) is formed from it) and the
/// effective mass m*.
#[inline(always)]
pub fn viscoelastic<T: Real>(damping_factor: T, stiffness: T, m_star: T) -> T {
    damping_factor * (stiffness * m_star).sqrt()
}
