//! Hertz-Mindlin with tangential history: the composition of [`normal::hertz`](super::normal::hertz),
//! [`damping::viscoelastic`](super::damping::viscoelastic) and
//! [`tangential::history`](super::tangential::history) (LIGGGHTS `gran model hertz tangential history`).

use super::{damping, normal, tangential};
use crate::material::PairParams;
use crate::vec3::{cross, dot, scale, sub, Vec3};

/// How the normal force enters the contact.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum NormalForceMode {
    /// LIGGGHTS default: F_n = k_n δ − γ_n v_n, attractive values kept (and |F_n| caps friction).
    #[default]
    Unclipped,
    /// F_n clipped at zero (no attraction near separation); an option, not the default.
    ClipAttractive,
}

/// Geometry of one contact.
#[derive(Debug, Clone, Copy)]
pub struct ContactGeometry {
    /// Unit normal pointing from j (or the wall) to i.
    pub en: Vec3,
    /// Overlap δ > 0 \[m\].
    pub delta: f64,
    /// R* = R_i R_j/(R_i + R_j) (wall: R_i).
    pub r_star: f64,
    /// m* = m_i m_j/(m_i + m_j) (wall: m_i).
    pub m_star: f64,
}

/// Result of one contact: the force on i (j gets −force) and n × F_t for the torques
/// T_i = −(R_i − δ/2) (n × F_t), T_j = −(R_j − δ/2) (n × F_t).
#[derive(Debug, Clone, Copy, Default)]
pub struct ContactForce {
    pub force: Vec3,
    pub n_cross_ft: Vec3,
    /// Normal force F_n (signed, positive repulsive).
    pub f_n: f64,
}

/// Contact force between i and j.
///
/// `v_rel` = v_i − v_j, `w_rel` = (R_i − δ/2) ω_i + (R_j − δ/2) ω_j (wall: only i's term);
/// relative velocity at the contact point v_c = v_rel − w_rel × n; v_n = v_c·n (negative when approaching).
/// F_n = k_n δ − γ_n v_n along n; F_t from the history model; F = F_n n + F_t.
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
    let en = g.en;
    let vn = dot(v_rel, en);
    let v_t = sub(sub(v_rel, scale(en, vn)), cross(w_rel, en));
    let hz = normal::hertz(p.e_star, g.r_star, g.delta);
    let gamma_n = damping::viscoelastic(p.damping_factor, hz.s_n, g.m_star);
    let mut f_n = hz.k_n * g.delta - gamma_n * vn;
    if mode == NormalForceMode::ClipAttractive && f_n < 0.0 {
        f_n = 0.0;
    }
    // S_t = 8 G* sqrt(R* δ); k_t = S_t; γ_t = −2 sqrt(5/6) β sqrt(S_t m*) = γ_n sqrt(S_t/S_n).
    let k_t = 8.0 * p.g_star * hz.sqrt_rd;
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
