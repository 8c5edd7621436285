//! Normal/tangential damping sub-model: viscoelastic damping from the restitution coefficient
//! (LIGGGHTS `hertz`, `docs/physics.md` §3): γ = −2 sqrt(5/6) β sqrt(S m*),
//! β = ln e / sqrt(ln² e + π²).
//! With Hertz stiffness this makes the restitution independent of the impact speed.

/// β = ln e / sqrt(ln² e + π²) (≤ 0).
pub fn beta(restitution: f64) -> f64 {
    let l = restitution.ln();
    l / (l * l + std::f64::consts::PI.powi(2)).sqrt()
}

/// γ = damping_factor · sqrt(S m*), where damping_factor = −2 sqrt(5/6) β.
#[inline(always)]
pub fn viscoelastic(damping_factor: f64, stiffness: f64, m_star: f64) -> f64 {
    damping_factor * (stiffness * m_star).sqrt()
}
