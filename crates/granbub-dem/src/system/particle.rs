//! The per-particle work of a force evaluation: contact sums, body forces and drag, the walls,
//! the final half kick, and in a fused step the next step's half kick and drift.

use crate::contact::NormalForceMode;
use crate::material::MaterialTable;
use crate::parallel::SharedMut;
use crate::simd::prefetch;
use crate::vec3::Vec3;
use std::ops::Range;

/// Contact force and torque summed on one particle by the pair pass (zero outside
/// [`super::DemSystem::compute_forces`]: the per-particle pass reads and clears it).
#[derive(Debug, Clone, Copy, Default)]
pub(super) struct ContactSum {
    pub(super) f: Vec3,
    pub(super) t: Vec3,
}

/// What the per-particle work of a range of particles reports.
#[derive(Debug, Clone, Copy, Default)]
pub(super) struct PassStats {
    /// Force of the range's particles on each wall.
    pub(super) loads: [Vec3; 6],
    /// Largest wall overlap ratio.
    pub(super) max_overlap_ratio: f64,
    /// Largest squared displacement since the last list build (after the drift of a fused step).
    pub(super) max_d2: f64,
}

impl PassStats {
    /// Adds another range's report (in a fixed order: the loads are sums).
    pub(super) fn merge(&mut self, o: &PassStats) {
        for w in 0..6 {
            for d in 0..3 {
                self.loads[w][d] += o.loads[w][d];
            }
        }
        self.max_overlap_ratio = self.max_overlap_ratio.max(o.max_overlap_ratio);
        self.max_d2 = self.max_d2.max(o.max_d2);
    }
}

/// The per-particle work of a force evaluation: contact sums, walls, body forces, drag, the final
/// half kick (and with `DRIFT` the next step's half kick and drift). Holds the arrays it writes as
/// [`SharedMut`] so that blocks of particles can be finished by different threads.
pub(super) struct ParticlePass<'a> {
    pub(super) sums: SharedMut<ContactSum>,
    pub(super) x: SharedMut<Vec3>,
    pub(super) v: SharedMut<Vec3>,
    pub(super) w: SharedMut<Vec3>,
    pub(super) f_out: SharedMut<Vec3>,
    pub(super) t_out: SharedMut<Vec3>,
    pub(super) wall_history: SharedMut<[Vec3; 3]>,
    pub(super) wall_contact: SharedMut<u8>,
    pub(super) impulse: SharedMut<Vec3>,
    pub(super) radius: &'a [f64],
    pub(super) mass: &'a [f64],
    pub(super) material: &'a [u8],
    pub(super) inv_mass: &'a [f64],
    pub(super) inv_inertia: &'a [f64],
    pub(super) external_force: &'a [Vec3],
    pub(super) drag_coefficient: &'a [f64],
    pub(super) fluid_velocity: &'a [Vec3],
    /// Positions at the last list build (empty before the first build).
    pub(super) x_build: &'a [Vec3],
    /// Wall planes in [`crate::container::WALL_NAMES`] order (an open top at +∞).
    pub(super) wall_pos: [f64; 6],
    pub(super) wall_material: [u8; 6],
    pub(super) v_wall: Vec3,
    pub(super) g_eff: Vec3,
    pub(super) mats: &'a MaterialTable,
    pub(super) dt: f64,
    pub(super) mode: NormalForceMode,
}

impl ParticlePass<'_> {
    /// Finishes the particles of range `r` (their contact sums complete), clearing their sums:
    /// body forces and drag, walls, then with `KICK` the final half kick and with `DRIFT` the next
    /// step's half kick and drift.
    ///
    /// # Safety
    /// No other thread may touch the particles of `r` meanwhile (the
    /// [`crate::parallel::SharedMut`] contract).
    #[inline(always)]
    pub(super) unsafe fn run<const KICK: bool, const DRIFT: bool>(
        &self,
        r: Range<usize>,
    ) -> PassStats {
        let (dt, half) = (self.dt, 0.5 * self.dt);
        // SAFETY: `r` is touched by no other thread (the caller's contract).
        let (sums, x, f_out, t_out, v, w, wh, wc, imp) = unsafe {
            (
                self.sums.slice(r.clone()),
                self.x.slice(r.clone()),
                self.f_out.slice(r.clone()),
                self.t_out.slice(r.clone()),
                self.v.slice(r.clone()),
                self.w.slice(r.clone()),
                self.wall_history.slice(r.clone()),
                self.wall_contact.slice(r.clone()),
                self.impulse.slice(r.clone()),
            )
        };
        let have_xb = !self.x_build.is_empty();
        let mut stats = PassStats::default();
        for (k, i) in r.enumerate() {
            prefetch(wh, k + WALL_HISTORY_PREFETCH);
            // the contact sums of the pair pass, cleared for the next one
            let ContactSum { mut f, t: mut tq } = std::mem::take(&mut sums[k]);
            // position, velocity and spin stay in registers through both kicks and the drift,
            // each stored once: the same operations as updating them in memory, so the same bits,
            // without reloading values just stored (docs/performance.md, 2026-12-20)
            let (mut xk, mut vk, mut wk) = (x[k], v[k], w[k]);
            self.body_forces(i, &mut f);
            self.drag::<KICK>(i, vk, &mut f, &mut imp[k]);
            self.walls::<KICK>(
                i,
                (xk, vk, wk),
                (&mut wh[k], &mut wc[k]),
                (&mut f, &mut tq),
                &mut stats,
            );
            if !DRIFT {
                // (a fused step's forces are used up by the two kicks below and overwritten by
                // the next step before anything reads them; the run's last step stores them)
                f_out[k] = f;
                t_out[k] = tq;
            }
            if KICK {
                let a = half * self.inv_mass[i];
                let b = half * self.inv_inertia[i];
                half_kick(a, b, f, tq, &mut vk, &mut wk);
                if DRIFT {
                    // the next step's (1), exactly as in initial_integrate
                    half_kick(a, b, f, tq, &mut vk, &mut wk);
                    drift(dt, vk, &mut xk);
                    if have_xb {
                        stats.max_d2 = max_displacement2(stats.max_d2, xk, self.x_build[i]);
                    }
                    x[k] = xk;
                }
                v[k] = vk;
                w[k] = wk;
            }
        }
        stats
    }

    /// Adds the external force (the gas pressure-gradient force of the coupling) and the weight
    /// m g_eff to the force `f` of particle `i`.
    #[inline(always)]
    fn body_forces(&self, i: usize, f: &mut Vec3) {
        let (mi, g_eff) = (self.mass[i], self.g_eff);
        for d in 0..3 {
            f[d] += self.external_force[i][d] + mi * g_eff[d];
        }
    }

    /// Adds the gas drag with the current particle velocity `v`, F_d = C_d (u_f − v), to `f`, and
    /// with `KICK` its impulse F_d dt to `impulse`.
    #[inline(always)]
    fn drag<const KICK: bool>(&self, i: usize, v: Vec3, f: &mut Vec3, impulse: &mut Vec3) {
        let cd = self.drag_coefficient[i];
        if cd != 0.0 {
            let uf = self.fluid_velocity[i];
            for d in 0..3 {
                let fd = cd * (uf[d] - v[d]);
                f[d] += fd;
                if KICK {
                    impulse[d] += fd * self.dt;
                }
            }
        }
    }
}

/// Particles ahead whose wall history [`ParticlePass::run`] asks the cache for: the wall
/// contacts read it only for the particles touching a wall, about a quarter of them in no regular
/// pattern, so the hardware prefetcher sees no stream and each read would wait for memory.
const WALL_HISTORY_PREFETCH: usize = 16;

/// Half kick: v += (dt/2)/m F, ω += (dt/2)/I T, with `a` = (dt/2)/m and `b` = (dt/2)/I.
#[inline(always)]
pub(super) fn half_kick(a: f64, b: f64, f: Vec3, t: Vec3, v: &mut Vec3, w: &mut Vec3) {
    for d in 0..3 {
        v[d] += a * f[d];
        w[d] += b * t[d];
    }
}

/// Drift: x += dt v.
#[inline(always)]
pub(super) fn drift(dt: f64, v: Vec3, x: &mut Vec3) {
    for d in 0..3 {
        x[d] += dt * v[d];
    }
}

/// The running maximum `m` of the squared displacement |x − x_build|², a NaN counting as +∞ (so
/// that a non-finite particle forces the guard).
#[inline(always)]
pub(super) fn max_displacement2(m: f64, x: Vec3, x_build: Vec3) -> f64 {
    let dx = [x[0] - x_build[0], x[1] - x_build[1], x[2] - x_build[2]];
    let d2 = dx[0] * dx[0] + dx[1] * dx[1] + dx[2] * dx[2];
    if d2 > m || d2.is_nan() {
        if d2.is_nan() {
            f64::INFINITY
        } else {
            d2
        }
    } else {
        m
    }
}
