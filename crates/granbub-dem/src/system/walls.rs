//! The wall contacts of one particle: the box's plane walls through the system's contact law.

use super::particle::{ParticlePass, PassStats};
use super::Law;
use crate::contact::{ContactGeometry, ContactLaw, ContactParams};
use crate::vec3::Vec3;

impl ParticlePass<'_> {
    /// The wall contacts of particle `i` with position, velocity and spin `(x, v, w)`: of each
    /// axis the nearer wall (a particle touches at most one wall per axis, with one slot of
    /// history per axis in `slots`: history and the bit "may be nonzero"); the force and torque go
    /// to `(f, t)`, the reaction to the wall's load and the overlap ratio δ/R to `stats`.
    ///
    /// Wall geometry: n = ±e_axis into the box, δ = R − gap, R* = R, m* = m,
    /// v_rel = v − v_wall, w_rel = (R − δ/2) ω, T = −(R − δ/2)(n × F_t). A particle off a wall
    /// drops that slot's history. With `KICK` the history advances.
    #[inline(always)]
    pub(super) fn walls<const KICK: bool>(
        &self,
        i: usize,
        (x, v, w): (Vec3, Vec3, Vec3),
        (wh, wc): (&mut [Vec3; 3], &mut u8),
        (f, tq): (&mut Vec3, &mut Vec3),
        stats: &mut PassStats,
    ) {
        let (ri, mi, wall_pos, v_wall) = (self.radius[i], self.mass[i], self.wall_pos, self.v_wall);
        for axis in 0..3 {
            let lo_gap = x[axis] - wall_pos[2 * axis];
            let hi_gap = wall_pos[2 * axis + 1] - x[axis];
            let (wall, gap, sign) = if lo_gap <= hi_gap {
                (2 * axis, lo_gap, 1.0)
            } else {
                (2 * axis + 1, hi_gap, -1.0)
            };
            let bit = 1u8 << axis;
            if gap >= ri {
                if *wc & bit != 0 {
                    wh[axis] = [0.0; 3];
                    *wc &= !bit;
                }
                continue;
            }
            let delta = ri - gap;
            let mut en = [0.0; 3];
            en[axis] = sign;
            let g = ContactGeometry {
                en,
                delta,
                r_star: ri,
                m_star: mi,
            };
            let cri = ri - 0.5 * delta;
            let v_rel = [v[0] - v_wall[0], v[1] - v_wall[1], v[2] - v_wall[2]];
            let w_rel = [cri * w[0], cri * w[1], cri * w[2]];
            let pp = self.mats.pair(self.material[i], self.wall_material[wall]);
            let mut h = wh[axis];
            let cf = Law::contact(
                &ContactParams::splat(pp),
                &g,
                v_rel,
                w_rel,
                &mut h,
                self.dt,
                self.mode,
            );
            if KICK {
                wh[axis] = h;
                *wc |= bit;
            }
            for d in 0..3 {
                f[d] += cf.force[d];
                tq[d] -= cri * cf.n_cross_ft[d];
                stats.loads[wall][d] -= cf.force[d];
            }
            let ov = delta / ri;
            if ov > stats.max_overlap_ratio {
                stats.max_overlap_ratio = ov;
            }
        }
    }
}
