//! Steps (3) and (4): the fused force evaluation over the blocks of the half list.

use super::pairs::PairLists;
use super::particle::{ParticlePass, PassStats};
use super::{DemSystem, StepStats};
use crate::parallel::{map_blocks_dataflow, DataflowBlocks, SharedMut};

impl DemSystem {
    /// (3)+(4) Forces at time `t`: pairs, then per particle: contact sums, walls, gravity, external force;
    /// with `KICK` also the final half kick.
    /// With `DRIFT` also the next step's half kick and drift (see [`DemSystem::run`]); returns the
    /// largest squared displacement since the last list build after that drift (0 without).
    ///
    /// The per-particle work of a block runs as soon as its contact sums are complete, while its
    /// particles are still in cache: the sums of block b hold the pairs of blocks b − 1 and b, so
    /// after odd block o the blocks o and o + 1 are complete (and block 0 after block 1).
    /// No block running at the same time reads them (blocks o ± 2 read o ± 2 and o ± 2 + 1), and every
    /// particle goes through the same operations as in a separate pass: the result does not change.
    pub(super) fn compute_forces<const KICK: bool, const DRIFT: bool>(&mut self, t: f64) -> f64 {
        let dt = self.dt;
        let mode = self.config.normal_mode;
        let n = self.particles.len();
        let p = &mut self.particles;
        let nl = &mut self.neighbours;
        let mats = &self.materials;

        let cont = &self.container;
        let wall_off = cont.wall_offset(t);
        let mut wall_pos = [
            cont.lo[0],
            cont.hi[0],
            cont.lo[1] + wall_off,
            cont.hi[1] + wall_off,
            cont.lo[2],
            cont.hi[2],
        ];
        if !cont.lid {
            wall_pos[3] = f64::INFINITY;
        }
        let pass = ParticlePass {
            sums: SharedMut::new(&mut self.contact_sum),
            x: SharedMut::new(&mut p.position),
            v: SharedMut::new(&mut p.velocity),
            w: SharedMut::new(&mut p.omega),
            f_out: SharedMut::new(&mut p.force),
            t_out: SharedMut::new(&mut p.torque),
            wall_history: SharedMut::new(&mut self.wall_history),
            wall_contact: SharedMut::new(&mut self.wall_contact),
            impulse: SharedMut::new(&mut p.drag_impulse),
            radius: &p.radius,
            mass: &p.mass,
            material: &p.material,
            inv_mass: &p.inv_mass,
            inv_inertia: &p.inv_inertia,
            external_force: &p.external_force,
            drag_coefficient: &p.drag_coefficient,
            fluid_velocity: &p.fluid_velocity,
            x_build: if nl.x_build.len() == n {
                &nl.x_build
            } else {
                &[]
            },
            wall_pos,
            wall_material: cont.wall_material,
            v_wall: cont.wall_velocity(t),
            g_eff: cont.effective_gravity(self.config.gravity, t),
            mats,
            dt,
            mode,
        };

        // --- pairs: each once, added to i (running sums) and to j, block by block; then the
        // per-particle work of the blocks whose sums are complete ---
        let blocks = DataflowBlocks::new(n, nl.block);
        let lists = PairLists {
            row_start: &nl.row_start,
            partner: SharedMut::new(&mut nl.partner),
            history: SharedMut::new(&mut nl.history),
            blocks,
        };
        #[cfg(target_arch = "x86_64")]
        let avx512 = crate::simd::avx512();
        let one = |blk: usize| {
            // SAFETY: the task of block blk of map_blocks_dataflow over `lists.blocks`, `pass` and
            // `lists` over the same particles, borrowed mutably here ([`DataflowBlocks`]);
            // AVX-512F checked just above.
            unsafe {
                #[cfg(target_arch = "x86_64")]
                if avx512 {
                    return pass.pair_block_avx512::<KICK, DRIFT>(&lists, blk);
                }
                pass.pair_block::<KICK, DRIFT>(&lists, blk)
            }
        };
        let block_stats: Vec<(f64, usize, PassStats)> = map_blocks_dataflow(blocks.n_blocks, one);

        let mut stats = PassStats::default();
        let mut contacts = 0;
        for (m, c, s) in &block_stats {
            stats.merge(s);
            stats.max_overlap_ratio = stats.max_overlap_ratio.max(*m);
            contacts += c;
        }
        self.wall_load = stats.loads;
        self.stats = StepStats {
            max_overlap_ratio: stats.max_overlap_ratio,
            contacts,
        };
        stats.max_d2
    }
}
