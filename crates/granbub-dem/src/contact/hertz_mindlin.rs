//! Hertz-Mindlin with tangential history: the composition of [`normal::hertz`],
//! [`damping::viscoelastic`] and
//! [`tangential::history`] (LIGGGHTS `gran model hertz tangential history`).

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

/// Lanes of a contact batch (a multiple of the SIMD width: 8 f64 = two AVX2 or one AVX-512 vector).
pub const LANES: usize = 8;

/// A batch of particle-particle contacts in lane-major (structure-of-arrays) form, so that
/// [`hertz_mindlin_batch`] compiles to SIMD code. Inputs are filled per lane; after the call the
/// output fields hold the results.
#[derive(Debug, Clone, Copy, Default)]
pub struct ContactBatch {
    // inputs
    /// x_i − x_j.
    pub d: [[f64; LANES]; 3],
    pub r_i: [f64; LANES],
    pub r_j: [f64; LANES],
    pub m_i: [f64; LANES],
    pub m_j: [f64; LANES],
    /// v_i − v_j.
    pub v_rel: [[f64; LANES]; 3],
    pub w_i: [[f64; LANES]; 3],
    pub w_j: [[f64; LANES]; 3],
    /// Tangential history ξ (in: before, out: after the step).
    pub history: [[f64; LANES]; 3],
    // outputs
    /// Force on i.
    pub force: [[f64; LANES]; 3],
    /// Torque on i: −(R_i − δ/2)(n × F_t).
    pub torque_i: [[f64; LANES]; 3],
    /// Torque on j: −(R_j − δ/2)(n × F_t).
    pub torque_j: [[f64; LANES]; 3],
    /// Overlap over the smaller radius.
    pub overlap_ratio: [f64; LANES],
}

/// The pair constants of each lane of a batch: one [`PairParams`] for all lanes (one material
/// pair, the common case: nothing to fill per contact) or [`ParamLanes`], one per lane.
pub trait LaneParams {
    /// The constants of lane `l`.
    fn lane(&self, l: usize) -> PairParams;
}

impl LaneParams for PairParams {
    #[inline(always)]
    fn lane(&self, _: usize) -> PairParams {
        *self
    }
}

/// Pair constants lane by lane (a batch mixing material pairs).
#[derive(Debug, Clone, Copy, Default)]
pub struct ParamLanes {
    pub e_star: [f64; LANES],
    pub g_star: [f64; LANES],
    pub damping_factor: [f64; LANES],
    pub tangential_damping_ratio: [f64; LANES],
    pub friction: [f64; LANES],
}

impl ParamLanes {
    /// Fills lane `l` with the pair constants `p`.
    #[inline(always)]
    pub fn set(&mut self, l: usize, p: &PairParams) {
        self.e_star[l] = p.e_star;
        self.g_star[l] = p.g_star;
        self.damping_factor[l] = p.damping_factor;
        self.tangential_damping_ratio[l] = p.tangential_damping_ratio;
        self.friction[l] = p.friction;
    }
}

impl LaneParams for ParamLanes {
    #[inline(always)]
    fn lane(&self, l: usize) -> PairParams {
        PairParams {
            e_star: self.e_star[l],
            g_star: self.g_star[l],
            damping_factor: self.damping_factor[l],
            tangential_damping_ratio: self.tangential_damping_ratio[l],
            friction: self.friction[l],
        }
    }
}

/// [`hertz_mindlin`] for a batch of touching particle pairs (every lane must have overlap > 0),
/// written branch-free over the lanes so that it vectorises. Same equations, same order of the
/// sub-models; a unit test checks it against the scalar composition.
/// The same IEEE operations on the same values whichever [`LaneParams`] supplies the constants, so
/// the two forms give identical bits.
///
/// On a CPU with AVX-512 the batch runs as one 8-lane vector (chosen at run time,
/// [`crate::simd`]), else as two 4-lane AVX2 vectors: the same correctly rounded operations lane by lane (no
/// fused multiply-add either way), so the results are the same bits on both.
#[inline(never)]
pub fn hertz_mindlin_batch<P: LaneParams>(
    b: &mut ContactBatch,
    p: &P,
    dt: f64,
    mode: NormalForceMode,
) {
    #[cfg(target_arch = "x86_64")]
    if crate::simd::avx512() {
        // SAFETY: the CPU has AVX-512F (checked just above).
        unsafe { batch_avx512(b, p, dt, mode) };
        return;
    }
    batch_lanes(b, p, dt, mode)
}

/// [`batch_lanes`] compiled for AVX-512F.
///
/// # Safety
/// The CPU must support AVX-512F.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
unsafe fn batch_avx512<P: LaneParams>(b: &mut ContactBatch, p: &P, dt: f64, mode: NormalForceMode) {
    batch_lanes(b, p, dt, mode)
}

/// The kernel of [`hertz_mindlin_batch`], inlined into each instruction-set version.
#[inline(always)]
fn batch_lanes<P: LaneParams>(b: &mut ContactBatch, p: &P, dt: f64, mode: NormalForceMode) {
    let clip = mode == NormalForceMode::ClipAttractive;
    for l in 0..LANES {
        let (dx, dy, dz) = (b.d[0][l], b.d[1][l], b.d[2][l]);
        let (ri, rj, mi, mj) = (b.r_i[l], b.r_j[l], b.m_i[l], b.m_j[l]);
        let pl = p.lane(l);
        let dist = (dx * dx + dy * dy + dz * dz).sqrt();
        let inv = 1.0 / dist;
        let rsum = ri + rj;
        let delta = rsum - dist;
        let en = [dx * inv, dy * inv, dz * inv];
        let msum = mi + mj;
        let x = 1.0 / (rsum * msum);
        let r_star = ri * rj * msum * x;
        let m_star = mi * mj * rsum * x;
        let hd = 0.5 * delta;
        let (cri, crj) = (ri - hd, rj - hd);
        let wr = [
            cri * b.w_i[0][l] + crj * b.w_j[0][l],
            cri * b.w_i[1][l] + crj * b.w_j[1][l],
            cri * b.w_i[2][l] + crj * b.w_j[2][l],
        ];
        let vr = [b.v_rel[0][l], b.v_rel[1][l], b.v_rel[2][l]];
        // relative velocity at the contact point: v_rel − (w_rel × n); normal part v_n
        let vn = vr[0] * en[0] + vr[1] * en[1] + vr[2] * en[2];
        let wxn = [
            wr[1] * en[2] - wr[2] * en[1],
            wr[2] * en[0] - wr[0] * en[2],
            wr[0] * en[1] - wr[1] * en[0],
        ];
        let vt = [
            vr[0] - vn * en[0] - wxn[0],
            vr[1] - vn * en[1] - wxn[1],
            vr[2] - vn * en[2] - wxn[2],
        ];
        // normal: Hertz + viscoelastic damping
        let sqrt_rd = (r_star * delta).sqrt();
        let s_n = 2.0 * pl.e_star * sqrt_rd;
        let k_n = (4.0 / 3.0) * pl.e_star * sqrt_rd;
        let gamma_n = pl.damping_factor * (s_n * m_star).sqrt();
        let f_n_raw = k_n * delta - gamma_n * vn;
        let f_n = if clip { f_n_raw.max(0.0) } else { f_n_raw };
        // tangential: history spring with Coulomb cap
        let k_t = 8.0 * pl.g_star * sqrt_rd;
        let gamma_t = gamma_n * pl.tangential_damping_ratio;
        let mut s = [
            b.history[0][l] + vt[0] * dt,
            b.history[1][l] + vt[1] * dt,
            b.history[2][l] + vt[2] * dt,
        ];
        let sn = s[0] * en[0] + s[1] * en[1] + s[2] * en[2];
        for k in 0..3 {
            s[k] -= sn * en[k];
        }
        let s2 = s[0] * s[0] + s[1] * s[1] + s[2] * s[2];
        let ft_friction = pl.friction * f_n.abs();
        let slide = k_t * k_t * s2 > ft_friction * ft_friction;
        // sliding implies s2 > 0 (k_t > 0, μ|F_n| ≥ 0); the max() only keeps idle lanes finite
        let ratio = ft_friction / (k_t * s2.max(f64::MIN_POSITIVE).sqrt());
        let mut ft = [0.0; 3];
        for k in 0..3 {
            let sk = if slide { s[k] * ratio } else { s[k] };
            ft[k] = if slide {
                -k_t * sk
            } else {
                -k_t * sk - gamma_t * vt[k]
            };
            b.history[k][l] = sk;
            b.force[k][l] = f_n * en[k] + ft[k];
        }
        let nt = [
            en[1] * ft[2] - en[2] * ft[1],
            en[2] * ft[0] - en[0] * ft[2],
            en[0] * ft[1] - en[1] * ft[0],
        ];
        for (k, ntk) in nt.iter().enumerate() {
            b.torque_i[k][l] = -cri * ntk;
            b.torque_j[k][l] = -crj * ntk;
        }
        b.overlap_ratio[l] = delta / ri.min(rj);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::material::{Material, PairParams};
    use rand::{Rng, SeedableRng};

    /// The outputs of two batches are the same bits in every lane.
    fn assert_same_bits(a: &ContactBatch, b: &ContactBatch, what: &str) {
        for k in 0..3 {
            for l in 0..LANES {
                for (x, y) in [
                    (a.force[k][l], b.force[k][l]),
                    (a.history[k][l], b.history[k][l]),
                    (a.torque_i[k][l], b.torque_i[k][l]),
                    (a.torque_j[k][l], b.torque_j[k][l]),
                    (a.overlap_ratio[l], b.overlap_ratio[l]),
                ] {
                    assert_eq!(x.to_bits(), y.to_bits(), "{what}: lane {l}, component {k}");
                }
            }
        }
    }

    /// The batched kernel computes the same contact as the scalar composition (to round-off), in
    /// sticking and sliding, approaching and separating contacts, with and without clipping.
    #[test]
    fn batch_matches_scalar_composition() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        let m = Material::paper_bulk();
        let p = PairParams::mix(&m, &m);
        for mode in [NormalForceMode::Unclipped, NormalForceMode::ClipAttractive] {
            let (mut slides, mut sticks) = (0, 0);
            for _ in 0..50 {
                let mut b = ContactBatch::default();
                let mut lanes = ParamLanes::default();
                let mut want = Vec::new();
                for l in 0..LANES {
                    let ri = rng.gen_range(0.5e-3..0.65e-3);
                    let rj = rng.gen_range(0.5e-3..0.65e-3);
                    let dist = (ri + rj) * rng.gen_range(0.95..0.9999);
                    let dir: [f64; 3] = [
                        rng.gen_range(-1.0..1.0),
                        rng.gen_range(-1.0..1.0),
                        rng.gen_range(-1.0..1.0),
                    ];
                    let nd = crate::vec3::norm(dir);
                    let d = dir.map(|c| c / nd * dist);
                    let mi = 6000.0 * 4.19 * ri.powi(3);
                    let mj = 6000.0 * 4.19 * rj.powi(3);
                    let vr: [f64; 3] = [0, 1, 2].map(|_| rng.gen_range(-0.5..0.5));
                    let wi: [f64; 3] = [0, 1, 2].map(|_| rng.gen_range(-300.0..300.0));
                    let wj: [f64; 3] = [0, 1, 2].map(|_| rng.gen_range(-300.0..300.0));
                    let h: [f64; 3] = [0, 1, 2].map(|_| rng.gen_range(-2e-6..2e-6));
                    for k in 0..3 {
                        b.d[k][l] = d[k];
                        b.v_rel[k][l] = vr[k];
                        b.w_i[k][l] = wi[k];
                        b.w_j[k][l] = wj[k];
                        b.history[k][l] = h[k];
                    }
                    b.r_i[l] = ri;
                    b.r_j[l] = rj;
                    b.m_i[l] = mi;
                    b.m_j[l] = mj;
                    lanes.set(l, &p);
                    // scalar reference
                    let delta = ri + rj - dist;
                    let en = d.map(|c| c / dist);
                    let g = ContactGeometry {
                        en,
                        delta,
                        r_star: ri * rj / (ri + rj),
                        m_star: mi * mj / (mi + mj),
                    };
                    let (cri, crj) = (ri - 0.5 * delta, rj - 0.5 * delta);
                    let w_rel = [0, 1, 2].map(|k| cri * wi[k] + crj * wj[k]);
                    let mut hs = h;
                    let cf = hertz_mindlin(&p, &g, vr, w_rel, &mut hs, 1.5e-5, mode);
                    let ft = crate::vec3::sub(cf.force, crate::vec3::scale(en, cf.f_n));
                    if (crate::vec3::norm(ft) - p.friction * cf.f_n.abs()).abs()
                        < 1e-9 * cf.f_n.abs()
                    {
                        slides += 1;
                    } else {
                        sticks += 1;
                    }
                    let ti = cf.n_cross_ft.map(|c| -cri * c);
                    let tj = cf.n_cross_ft.map(|c| -crj * c);
                    want.push((cf.force, ti, tj, hs));
                }
                let mut uniform = b;
                let mut portable = b;
                hertz_mindlin_batch(&mut b, &lanes, 1.5e-5, mode);
                // the dispatched version (AVX-512 where the CPU has it) = the AVX2 one, bit for bit
                batch_lanes(&mut portable, &lanes, 1.5e-5, mode);
                assert_same_bits(&b, &portable, "AVX-512 vs AVX2");
                // one PairParams for all lanes gives the same bits as the lanes filled with it
                hertz_mindlin_batch(&mut uniform, &p, 1.5e-5, mode);
                assert_same_bits(&b, &uniform, "lanes vs one PairParams");
                for (l, (f, ti, tj, h)) in want.iter().enumerate() {
                    let close = |a: f64, b: f64, s: f64| (a - b).abs() <= 1e-11 * s;
                    let fs = crate::vec3::norm(*f).max(1e-12);
                    let hs = crate::vec3::norm(*h).max(1e-15);
                    let ts = crate::vec3::norm(*ti).max(1e-18);
                    for k in 0..3 {
                        assert!(
                            close(b.force[k][l], f[k], fs),
                            "force {k}: {} vs {}",
                            b.force[k][l],
                            f[k]
                        );
                        assert!(close(b.history[k][l], h[k], hs), "history {k}");
                        assert!(close(b.torque_i[k][l], ti[k], ts), "torque_i {k}");
                        assert!(close(b.torque_j[k][l], tj[k], ts), "torque_j {k}");
                    }
                }
            }
            assert!(
                slides > 20 && sticks > 20,
                "slides {slides}, sticks {sticks}: both branches must be exercised"
            );
        }
    }
}
