//! Hertz-Mindlin with tangential history: the composition of [`normal::hertz`],
//! [`damping::viscoelastic`] and [`tangential::history`] (LIGGGHTS
//! `gran model hertz tangential history`, docs/physics.md §3).

use super::{
    cross, damping, dot, normal, tangential, ContactForce, ContactGeometry, ContactLaw,
    ContactParams, NormalForceMode, Vec3T,
};
use crate::material::PairParams;
use crate::simd::Real;
use crate::vec3::Vec3;

/// Hertz-Mindlin with tangential history, LIGGGHTS-compatible (docs/physics.md §3):
///
/// relative velocity at the contact point v_c = v_rel − w_rel × n, v_n = v_c·n (negative when
/// approaching), v_t = v_rel − v_n n − w_rel × n;
/// F_n = k_n δ − γ_n v_n with k_n = (4/3) E* sqrt(R* δ), γ_n = −2 sqrt(5/6) β sqrt(S_n m*),
/// S_n = 2 E* sqrt(R* δ) ([`normal`], [`damping`]);
/// F_t from the history spring k_t = 8 G* sqrt(R* δ), γ_t = γ_n sqrt(S_t/S_n), capped at μ|F_n|
/// ([`tangential::history`]); F = F_n n + F_t.
#[derive(Debug, Clone, Copy, Default)]
pub struct HertzMindlin;

impl ContactLaw for HertzMindlin {
    #[inline(always)]
    fn contact<T: Real>(
        p: &ContactParams<T>,
        g: &ContactGeometry<T>,
        v_rel: Vec3T<T>,
        w_rel: Vec3T<T>,
        history: &mut Vec3T<T>,
        dt: T,
        mode: NormalForceMode,
    ) -> ContactForce<T> {
        let en = g.en;
        let vn = dot(v_rel, en);
        let wxn = cross(w_rel, en);
        let v_t = [
            v_rel[0] - vn * en[0] - wxn[0],
            v_rel[1] - vn * en[1] - wxn[1],
            v_rel[2] - vn * en[2] - wxn[2],
        ];
        let hz = normal::hertz(p.e_star, g.r_star, g.delta);
        let gamma_n = damping::viscoelastic(p.damping_factor, hz.s_n, g.m_star);
        let f_n = normal::force(hz.k_n, g.delta, gamma_n, vn, mode);
        // S_t = 8 G* sqrt(R* δ); k_t = S_t; γ_t = −2 sqrt(5/6) β sqrt(S_t m*) = γ_n sqrt(S_t/S_n).
        let k_t = tangential::mindlin_stiffness(p.g_star, hz.sqrt_rd);
        let gamma_t = gamma_n * p.tangential_damping_ratio;
        let ft = tangential::history(history, v_t, en, k_t, gamma_t, p.friction, f_n.abs(), dt);
        ContactForce {
            force: [
                f_n * en[0] + ft[0],
                f_n * en[1] + ft[1],
                f_n * en[2] + ft[2],
            ],
            n_cross_ft: cross(en, ft),
            f_n,
        }
    }
}

/// [`HertzMindlin`] for one contact between i and j (or i and a wall), with the pair constants
/// `p`; `v_rel`, `w_rel` as in [`ContactLaw::contact`].
#[inline(always)]
pub fn hertz_mindlin(
    p: &PairParams,
    g: &ContactGeometry,
    v_rel: Vec3,
    w_rel: Vec3,
    history: &mut Vec3,
    dt: f64,
    mode: NormalForceMode,
) -> ContactForce {
    HertzMindlin::contact(&ContactParams::splat(p), g, v_rel, w_rel, history, dt, mode)
}
