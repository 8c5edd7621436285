//! Step (1), the half kick and drift, and step (2), the neighbour-list rebuild.

use super::particle::ContactSum;
use super::DemSystem;
use crate::parallel::{chunk_range, map_chunks, SharedMut};
use crate::vec3::Vec3;

impl DemSystem {
    /// (1) Half kick and drift; returns the largest squared displacement since the last build.
    pub(super) fn initial_integrate(&mut self) -> f64 {
        let dt = self.dt;
        let half = 0.5 * dt;
        let n = self.particles.len();
        let p = &mut self.particles;
        let xb = &self.neighbours.x_build;
        let have_xb = xb.len() == n;
        let pos = SharedMut::new(&mut p.position);
        let vel = SharedMut::new(&mut p.velocity);
        let om = SharedMut::new(&mut p.omega);
        let (force, torque, inv_m, inv_i) = (&p.force, &p.torque, &p.inv_mass, &p.inv_inertia);
        map_chunks(n, |c| {
            let r = chunk_range(c, n);
            // SAFETY: chunks are disjoint ranges of the particle arrays.
            let (x, v, w) = unsafe {
                (
                    pos.slice(r.clone()),
                    vel.slice(r.clone()),
                    om.slice(r.clone()),
                )
            };
            let mut m2 = 0.0f64;
            for (k, i) in r.enumerate() {
                let a = half * inv_m[i];
                let b = half * inv_i[i];
                for d in 0..3 {
                    v[k][d] += a * force[i][d];
                    w[k][d] += b * torque[i][d];
                    x[k][d] += dt * v[k][d];
                }
                if have_xb {
                    let dx = [x[k][0] - xb[i][0], x[k][1] - xb[i][1], x[k][2] - xb[i][2]];
                    let d2 = dx[0] * dx[0] + dx[1] * dx[1] + dx[2] * dx[2];
                    if d2 > m2 || d2.is_nan() {
                        m2 = if d2.is_nan() { f64::INFINITY } else { d2 };
                    }
                }
            }
            m2
        })
        .into_iter()
        .fold(0.0, f64::max)
    }

    /// (2) Rebuilds the neighbour list, re-sorting the particles by cell every `resort_every` builds.
    pub(super) fn rebuild(&mut self) {
        let rmax = self.particles.max_radius();
        let resort = self.config.resort_every > 0
            && self
                .neighbours
                .builds
                .is_multiple_of(self.config.resort_every);
        if resort {
            let order = self.neighbours.cell_order(&self.particles.position, rmax);
            self.particles.permute(&order);
            let wh: Vec<[Vec3; 3]> = order
                .iter()
                .map(|&o| self.wall_history[o as usize])
                .collect();
            self.wall_history = wh;
            self.wall_contact = order
                .iter()
                .map(|&o| self.wall_contact[o as usize])
                .collect();
            self.neighbours.build(
                &self.particles.position,
                &self.particles.radius,
                rmax,
                Some(&order),
            );
        } else {
            self.neighbours
                .build(&self.particles.position, &self.particles.radius, rmax, None);
        }
        // the sums are all zero between force evaluations: nothing to re-sort
        self.contact_sum
            .resize(self.particles.len(), ContactSum::default());
    }
}
