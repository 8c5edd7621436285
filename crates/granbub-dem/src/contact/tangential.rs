//! Tangential sub-model: Mindlin-type spring with history and a Coulomb cap (LIGGGHTS
//! `tangential history`, docs/physics.md §3).

use crate::vec3::{dot, scale, sub, Vec3};

/// Updates the tangential history ξ and returns the tangential force on particle i.
///
/// ξ += v_t dt, then ξ −= (ξ·n) n (rotation onto the tangent plane); F_t = −k_t ξ.
/// If k_t|ξ| > μ|F_n| the force is scaled to μ|F_n|, ξ is reset to −F_t/k_t and no damping is added;
/// otherwise F_t = −k_t ξ − γ_t v_t. |F_n| includes damping and F_n may be attractive (LIGGGHTS).
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub fn history(
    xi: &mut Vec3,
    v_t: Vec3,
    en: Vec3,
    k_t: f64,
    gamma_t: f64,
    friction: f64,
    f_n_abs: f64,
    dt: f64,
) -> Vec3 {
    let mut s = [
        xi[0] + v_t[0] * dt,
        xi[1] + v_t[1] * dt,
        xi[2] + v_t[2] * dt,
    ];
    let sn = dot(s, en);
    s = sub(s, scale(en, sn));
    let s2 = dot(s, s);
    let ft_friction = friction * f_n_abs;
    // k_t|ξ| > μ|F_n|, compared squared (no square root while sticking)
    let ft = if k_t * k_t * s2 > ft_friction * ft_friction {
        if s2 != 0.0 {
            // scale F_t to μ|F_n|; ξ = −F_t/k_t is ξ scaled by the same ratio
            let ratio = ft_friction / (k_t * s2.sqrt());
            s = scale(s, ratio);
            scale(s, -k_t)
        } else {
            [0.0; 3]
        }
    } else {
        sub(scale(s, -k_t), scale(v_t, gamma_t))
    };
    *xi = s;
    ft
}
