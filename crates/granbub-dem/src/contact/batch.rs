//! The particle-particle contact kernel: eight contacts at a time in lane-major
//! (structure-of-arrays) form, through the [`ContactLaw`]'s one definition over [`F64x8`].

use super::{ContactGeometry, ContactLaw, ContactParams, NormalForceMode, Vec3T};
use crate::material::PairParams;
use crate::simd::{F64x8, F64xN, Real};

pub use crate::simd::LANES;

/// A batch of particle-particle contacts in lane-major (structure-of-arrays) form, so that
/// [`contact_batch`] compiles to SIMD code. Inputs are filled per lane; after the call the
/// output fields hold the results.
#[derive(Debug, Clone, Copy, Default)]
pub struct ContactBatch {
    // inputs
    /// x_i − x_j.
    pub d: [[f64; LANES]; 3],
    /// Radius of i.
    pub r_i: [f64; LANES],
    /// Radius of j.
    pub r_j: [f64; LANES],
    /// Mass of i.
    pub m_i: [f64; LANES],
    /// Mass of j.
    pub m_j: [f64; LANES],
    /// v_i − v_j.
    pub v_rel: [[f64; LANES]; 3],
    /// Angular velocity of i.
    pub w_i: [[f64; LANES]; 3],
    /// Angular velocity of j.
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
    /// The constants of the eight lanes.
    fn lanes(&self) -> ContactParams<F64x8>;
}

impl LaneParams for PairParams {
    #[inline(always)]
    fn lanes(&self) -> ContactParams<F64x8> {
        ContactParams::splat(self)
    }
}

/// Pair constants lane by lane (a batch mixing material pairs), filled with
/// [`ContactParams::set`].
pub type ParamLanes = ContactParams<F64x8>;

impl LaneParams for ParamLanes {
    #[inline(always)]
    fn lanes(&self) -> ContactParams<F64x8> {
        *self
    }
}

/// What one particle-particle contact gives ([`pair_contact`]).
#[derive(Debug, Clone, Copy)]
pub struct PairContact<T> {
    /// Force on i.
    pub force: Vec3T<T>,
    /// Torque on i: −(R_i − δ/2)(n × F_t).
    pub torque_i: Vec3T<T>,
    /// Torque on j: −(R_j − δ/2)(n × F_t).
    pub torque_j: Vec3T<T>,
    /// δ / min(R_i, R_j).
    pub overlap_ratio: T,
}

/// One touching particle pair (overlap > 0) through the law `L`: the pair geometry, then
/// [`ContactLaw::contact`], then the torques.
///
/// From d = x_i − x_j: n = d/|d|, δ = R_i + R_j − |d|, R* = R_i R_j/(R_i + R_j),
/// m* = m_i m_j/(m_i + m_j) (both through the one reciprocal 1/((R_i + R_j)(m_i + m_j))),
/// lever arms R_i − δ/2, R_j − δ/2, w_rel = (R_i − δ/2) ω_i + (R_j − δ/2) ω_j;
/// T_i = −(R_i − δ/2)(n × F_t), T_j = −(R_j − δ/2)(n × F_t).
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub fn pair_contact<L: ContactLaw, T: Real>(
    p: &ContactParams<T>,
    d: Vec3T<T>,
    (r_i, r_j): (T, T),
    (m_i, m_j): (T, T),
    v_rel: Vec3T<T>,
    (w_i, w_j): (Vec3T<T>, Vec3T<T>),
    history: &mut Vec3T<T>,
    dt: T,
    mode: NormalForceMode,
) -> PairContact<T> {
    let one = T::splat(1.0);
    let dist = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
    let inv = one / dist;
    let rsum = r_i + r_j;
    let delta = rsum - dist;
    let en = [d[0] * inv, d[1] * inv, d[2] * inv];
    let msum = m_i + m_j;
    let x = one / (rsum * msum);
    let g = ContactGeometry {
        en,
        delta,
        r_star: r_i * r_j * msum * x,
        m_star: m_i * m_j * rsum * x,
    };
    let hd = T::splat(0.5) * delta;
    let (cri, crj) = (r_i - hd, r_j - hd);
    let w_rel = [
        cri * w_i[0] + crj * w_j[0],
        cri * w_i[1] + crj * w_j[1],
        cri * w_i[2] + crj * w_j[2],
    ];
    let cf = L::contact(p, &g, v_rel, w_rel, history, dt, mode);
    let nt = cf.n_cross_ft;
    PairContact {
        force: cf.force,
        torque_i: [-cri * nt[0], -cri * nt[1], -cri * nt[2]],
        torque_j: [-crj * nt[0], -crj * nt[1], -crj * nt[2]],
        overlap_ratio: delta / r_i.min(r_j),
    }
}

/// The law `L` for a batch of touching particle pairs (every lane must have overlap > 0):
/// [`pair_contact`] over lane vectors, branch-free so that it vectorises. The same IEEE operations
/// on the same values whichever [`LaneParams`] supplies the constants, whichever vector width runs
/// it, and the same as [`pair_contact`] over `f64` lane by lane, so all give identical bits (unit
/// tests check it).
///
/// On a CPU with AVX-512 the batch runs as one [`F64x8`] (chosen at run time, [`crate::simd`]),
/// else as two [`crate::simd::F64x4`] halves, one AVX2 vector each: the same correctly rounded
/// operations lane by lane (no fused multiply-add either way), so the results are the same bits
/// on both.
#[inline(never)]
pub fn contact_batch<L: ContactLaw, P: LaneParams>(
    b: &mut ContactBatch,
    p: &P,
    dt: f64,
    mode: NormalForceMode,
) {
    #[cfg(target_arch = "x86_64")]
    if crate::simd::avx512() {
        // SAFETY: the CPU has AVX-512F (checked just above).
        unsafe { batch_avx512::<L, P>(b, p, dt, mode) };
        return;
    }
    batch_lanes::<L, P, 4>(b, p, dt, mode)
}

/// [`batch_lanes`] compiled for AVX-512F, eight lanes at once.
///
/// # Safety
/// The CPU must support AVX-512F.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
unsafe fn batch_avx512<L: ContactLaw, P: LaneParams>(
    b: &mut ContactBatch,
    p: &P,
    dt: f64,
    mode: NormalForceMode,
) {
    batch_lanes::<L, P, LANES>(b, p, dt, mode)
}

/// Lanes `start .. start + W` of a three-component batch field.
#[inline(always)]
fn part3<const W: usize>(a: &[[f64; LANES]; 3], start: usize) -> Vec3T<F64xN<W>> {
    [
        F64xN::load(&a[0], start),
        F64xN::load(&a[1], start),
        F64xN::load(&a[2], start),
    ]
}

/// The kernel of [`contact_batch`], inlined into each instruction-set version: the batch's lanes
/// in parts of `W` lanes (`W` divides [`LANES`]), each through [`pair_contact`] over
/// [`F64xN<W>`](F64xN). Plain functions, no closures: a closure is compiled apart from the
/// `#[target_feature]` function that calls it and was not inlined there.
#[inline(always)]
fn batch_lanes<L: ContactLaw, P: LaneParams, const W: usize>(
    b: &mut ContactBatch,
    p: &P,
    dt: f64,
    mode: NormalForceMode,
) {
    let params = p.lanes();
    for part in 0..LANES / W {
        let start = part * W;
        let mut history = part3::<W>(&b.history, start);
        let c = pair_contact::<L, F64xN<W>>(
            &params.part::<W>(start),
            part3(&b.d, start),
            (F64xN::load(&b.r_i, start), F64xN::load(&b.r_j, start)),
            (F64xN::load(&b.m_i, start), F64xN::load(&b.m_j, start)),
            part3(&b.v_rel, start),
            (part3(&b.w_i, start), part3(&b.w_j, start)),
            &mut history,
            F64xN::splat(dt),
            mode,
        );
        for (k, h) in history.iter().enumerate() {
            h.store(&mut b.history[k], start);
            c.force[k].store(&mut b.force[k], start);
            c.torque_i[k].store(&mut b.torque_i[k], start);
            c.torque_j[k].store(&mut b.torque_j[k], start);
        }
        c.overlap_ratio.store(&mut b.overlap_ratio, start);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::contact::{hertz_mindlin, HertzMindlin};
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

    /// The batch's lanes, each computed alone through [`pair_contact`] over `f64`.
    fn scalar_lanes(
        b: &ContactBatch,
        p: &PairParams,
        dt: f64,
        mode: NormalForceMode,
    ) -> ContactBatch {
        let mut out = *b;
        for l in 0..LANES {
            let at = |a: &[[f64; LANES]; 3]| [a[0][l], a[1][l], a[2][l]];
            let mut h = at(&b.history);
            let c = pair_contact::<HertzMindlin, f64>(
                &ContactParams::splat(p),
                at(&b.d),
                (b.r_i[l], b.r_j[l]),
                (b.m_i[l], b.m_j[l]),
                at(&b.v_rel),
                (at(&b.w_i), at(&b.w_j)),
                &mut h,
                dt,
                mode,
            );
            for (k, hk) in h.iter().enumerate() {
                out.history[k][l] = *hk;
                out.force[k][l] = c.force[k];
                out.torque_i[k][l] = c.torque_i[k];
                out.torque_j[k][l] = c.torque_j[k];
            }
            out.overlap_ratio[l] = c.overlap_ratio;
        }
        out
    }

    /// The batched kernel computes the same contact as the scalar composition (to round-off: the
    /// geometry is formed differently), in sticking and sliding, approaching and separating
    /// contacts, with and without clipping; and the same bits as the one definition over `f64`.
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
                    let mi = 6000.0 * 4.19 * (ri * ri * ri);
                    let mj = 6000.0 * 4.19 * (rj * rj * rj);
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
                let scalar = scalar_lanes(&b, &p, 1.5e-5, mode);
                let mut uniform = b;
                let mut halves = b;
                let mut whole = b;
                contact_batch::<HertzMindlin, _>(&mut b, &lanes, 1.5e-5, mode);
                // the dispatched version (AVX-512 where the CPU has it) = two 4-lane halves =
                // eight lanes at once, bit for bit
                batch_lanes::<HertzMindlin, _, 4>(&mut halves, &lanes, 1.5e-5, mode);
                assert_same_bits(&b, &halves, "dispatched vs 2 x F64x4");
                batch_lanes::<HertzMindlin, _, 8>(&mut whole, &lanes, 1.5e-5, mode);
                assert_same_bits(&b, &whole, "dispatched vs F64x8");
                // one PairParams for all lanes gives the same bits as the lanes filled with it
                contact_batch::<HertzMindlin, _>(&mut uniform, &p, 1.5e-5, mode);
                assert_same_bits(&b, &uniform, "lanes vs one PairParams");
                // eight lanes at once = each lane alone through the same definition over f64
                assert_same_bits(&b, &scalar, "lanes vs f64");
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
