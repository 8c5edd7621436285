//! Diagnostics: output fields, memory, energy and the state hash.

use super::particle::ContactSum;
use super::DemSystem;
use crate::particles::Particles;
use crate::vec3::Vec3;

impl DemSystem {
    /// The particle fields for VTK output ([`crate::io::vtk::write_vtu`]).
    pub fn particle_fields(&self) -> crate::io::ParticleFields<'_> {
        let p = &self.particles;
        crate::io::ParticleFields {
            position: &p.position,
            velocity: &p.velocity,
            omega: &p.omega,
            radius: &p.radius,
            phase: &p.phase,
            id: &p.id,
        }
    }

    /// Mean number of neighbour-list partners per particle (full count, i.e. 2 × pairs / N).
    pub fn neighbours_per_particle(&self) -> f64 {
        2.0 * self.neighbours.n_pairs() as f64 / self.particles.len().max(1) as f64
    }

    /// The work of each block of the force pass ([`crate::parallel::DataflowBlocks`] of the
    /// current list): its rows plus its candidate pairs plus its touching pairs, the three
    /// counts the pair pass's time grows with (per row the per-particle work, per candidate
    /// the distance test, per contact the law). The input of the thread-scaling model
    /// [`crate::parallel::dataflow_makespan`].
    pub fn block_work(&self) -> Vec<f64> {
        let nl = &self.neighbours;
        let n = self.particles.len();
        if nl.row_start.len() != n + 1 {
            return Vec::new();
        }
        let blocks = crate::parallel::DataflowBlocks::new(n, nl.block);
        (0..blocks.n_blocks)
            .map(|b| {
                let rows = blocks.rows(b);
                let pairs = nl.row_start[rows.start] as usize..nl.row_start[rows.end] as usize;
                let touching = (pairs.clone()).filter(|&q| nl.touching(q)).count();
                (rows.len() + pairs.len() + touching) as f64
            })
            .collect()
    }

    /// Bytes per particle: particle arrays, lists with history, contact sums, wall history.
    pub fn bytes_per_particle(&self) -> f64 {
        let n = self.particles.len().max(1);
        let total = Particles::bytes_per_particle() * n
            + self.neighbours.bytes()
            + self.contact_sum.capacity() * std::mem::size_of::<ContactSum>()
            + self.wall_history.capacity() * std::mem::size_of::<[Vec3; 3]>()
            + self.wall_contact.capacity();
        total as f64 / n as f64
    }

    /// Mean kinetic energy per particle \[J\] (fixed-order sum).
    pub fn mean_kinetic_energy(&self) -> f64 {
        self.particles.kinetic_energy() / self.particles.len().max(1) as f64
    }

    /// FNV-1a hash of the complete dynamic state (positions, velocities, spins, forces, ids and all
    /// contact history), for bitwise reproducibility checks.
    pub fn state_hash(&self) -> u64 {
        let mut h: u64 = 0xcbf29ce484222325;
        let mut eat = |x: u64| {
            for b in x.to_le_bytes() {
                h ^= b as u64;
                h = h.wrapping_mul(0x100000001b3);
            }
        };
        let p = &self.particles;
        for i in 0..p.len() {
            eat(p.id[i] as u64);
            for a in [
                p.position[i],
                p.velocity[i],
                p.omega[i],
                p.force[i],
                p.torque[i],
            ] {
                for x in a {
                    eat(x.to_bits());
                }
            }
            for s in &self.wall_history[i] {
                for x in s {
                    eat(x.to_bits());
                }
            }
        }
        let nl = &self.neighbours;
        for (q, h) in nl.history.iter().enumerate() {
            eat(nl.j(q) as u64);
            for &x in h {
                eat(x.to_bits());
            }
        }
        eat(self.step);
        h
    }
}
