//! Saving and restoring the complete dynamic state (checkpoint section `dem`).

use super::particle::ContactSum;
use super::{DemConfig, DemSystem, StepStats};
use crate::checkpoint::{CheckpointError, Decoder, Encoder};
use crate::container::BoxContainer;
use crate::material::MaterialTable;
use crate::neighbour::{NeighbourList, TOUCHING};
use crate::particles::Particles;
use crate::timestep::{self, TimeStep};
use crate::vec3::Vec3;

/// The skin of every list in a checkpoint that does not record it \[m\]: before the skin was a
/// setting, all lists had 0.3 mm (a fact of the past, kept apart from the default, which may move).
const LEGACY_SKIN: f64 = 0.3e-3;

impl DemSystem {
    /// The complete dynamic state as a checkpoint section (`dem`): particles (all arrays), contact
    /// history and neighbour lists, wall history, step counter. Restoring it into a system built
    /// from the same case continues bit for bit.
    pub fn save_state(&self) -> Vec<u8> {
        let p = &self.particles;
        let nl = &self.neighbours;
        let mut e = Encoder::default();
        e.u64(p.len() as u64);
        e.u64(self.step);
        e.f64(self.dt);
        e.u64(nl.builds);
        e.u64(u64::from(self.initialized));
        for a in [
            &p.position,
            &p.velocity,
            &p.omega,
            &p.force,
            &p.torque,
            &p.external_force,
            &p.fluid_velocity,
            &p.drag_impulse,
        ] {
            e.vec3s(a);
        }
        for a in [
            &p.drag_coefficient,
            &p.radius,
            &p.mass,
            &p.inv_mass,
            &p.inv_inertia,
        ] {
            e.f64s(a);
        }
        e.u8s(&p.material);
        e.u8s(&p.phase);
        e.u32s(&p.id);
        let wh: Vec<Vec3> = self
            .wall_history
            .iter()
            .flat_map(|s| s.iter().copied())
            .collect();
        e.vec3s(&wh);
        e.u32s(&nl.row_start);
        e.u32s(&nl.partner.iter().map(|p| p & !TOUCHING).collect::<Vec<_>>());
        e.u32s(
            &nl.partner
                .iter()
                .map(|p| u32::from(p & TOUCHING != 0))
                .collect::<Vec<_>>(),
        );
        e.vec3s(&nl.history);
        e.vec3s(&nl.x_build);
        e.vec3s(&self.wall_load);
        e.f64(self.stats.max_overlap_ratio);
        e.u64(self.stats.contacts as u64);
        e.f64(nl.built_skin);
        e.0
    }

    /// The simulated time t = step · dt of a `dem` section written by [`Self::save_state`] \[s\],
    /// read from its head alone.
    pub fn saved_time(data: &[u8]) -> Result<f64, CheckpointError> {
        let mut head = Decoder::new("dem", data);
        let _n = head.u64()?;
        let step = head.u64()?;
        let dt = head.f64()?;
        Ok(step as f64 * dt)
    }

    /// Builds a system from a state written by [`DemSystem::save_state`] alone (no bed needed):
    /// the particles come from the state, materials, container and configuration from the case.
    pub fn restore(
        materials: MaterialTable,
        container: BoxContainer,
        config: DemConfig,
        data: &[u8],
    ) -> Result<Self, CheckpointError> {
        let mut head = Decoder::new("dem", data);
        let n = head.u64()? as usize;
        let _step = head.u64()?;
        let dt = head.f64()?;
        // placeholders of the right count, inside the box; load_state overwrites every array
        if n.checked_mul(Particles::bytes_per_particle())
            .is_none_or(|b| b > data.len())
        {
            return Err(CheckpointError::Mismatch {
                section: "dem".into(),
                what: format!("{n} particles do not fit in {} bytes", data.len()),
            });
        }
        let mut p = Particles::new();
        let centre = [0, 1, 2].map(|k| 0.5 * (container.lo[k] + container.hi[k]));
        let r = 0.25
            * (0..3)
                .map(|k| container.hi[k] - container.lo[k])
                .fold(f64::INFINITY, f64::min);
        for _ in 0..n {
            p.push(centre, r, 1.0, 0, 0);
        }
        let mismatch = |what: String| CheckpointError::Mismatch {
            section: "dem".into(),
            what,
        };
        let wanted = config.time_step;
        let fixed = DemConfig {
            time_step: TimeStep::Fixed(dt),
            ..config
        };
        let mut s =
            DemSystem::new(p, materials, container, fixed).map_err(|e| mismatch(e.to_string()))?;
        s.load_state(data)?;
        // the case's own time step, resolved with the restored particles, must be the saved one
        let t_r = Self::smallest_rayleigh_time(&s.particles, &s.materials);
        let own = timestep::resolve(wanted, t_r).map_err(|e| mismatch(e.to_string()))?;
        if own.to_bits() != dt.to_bits() {
            return Err(mismatch(format!(
                "dt = {dt:e} s, the case gives {own:e} s (a checkpoint of another case?)"
            )));
        }
        s.config.time_step = wanted;
        Ok(s)
    }

    /// Restores a state written by [`DemSystem::save_state`] into a system built from the same case.
    pub fn load_state(&mut self, data: &[u8]) -> Result<(), CheckpointError> {
        let mut d = Decoder::new("dem", data);
        let mismatch = |what: String| CheckpointError::Mismatch {
            section: "dem".into(),
            what,
        };
        let n = d.u64()? as usize;
        if n != self.particles.len() {
            return Err(mismatch(format!(
                "{n} particles, the case has {} (a checkpoint of another case?)",
                self.particles.len()
            )));
        }
        let step = d.u64()?;
        let dt = d.f64()?;
        if dt.to_bits() != self.dt.to_bits() {
            return Err(mismatch(format!(
                "dt = {dt:e} s, the case has {:e} s",
                self.dt
            )));
        }
        let builds = d.u64()?;
        let initialized = d.u64()? != 0;
        let mut v3 = Vec::new();
        for _ in 0..8 {
            v3.push(d.vec3s()?);
        }
        let mut f = Vec::new();
        for _ in 0..5 {
            f.push(d.f64s()?);
        }
        let material = d.u8s()?;
        let phase = d.u8s()?;
        let id = d.u32s()?;
        let wh = d.vec3s()?;
        let row_start = d.u32s()?;
        let js = d.u32s()?;
        let touching = d.u32s()?;
        let hist = d.vec3s()?;
        let x_build = d.vec3s()?;
        let wall_load = d.vec3s()?;
        let max_ov = d.f64()?;
        let contacts = d.u64()? as usize;
        // checkpoints before the skin was a setting end here; their lists all had 0.3 mm
        let built_skin = if d.at_end() { LEGACY_SKIN } else { d.f64()? };
        d.finish()?;
        if !(built_skin.is_finite() && built_skin > 0.0) {
            return Err(mismatch(format!("neighbour skin {built_skin:e} m")));
        }
        let per_particle_ok = v3.iter().all(|a| a.len() == n)
            && f.iter().all(|a| a.len() == n)
            && material.len() == n
            && phase.len() == n
            && id.len() == n
            && wh.len() == 3 * n;
        let np = js.len();
        let lists_ok = touching.len() == np
            && hist.len() == np
            && (row_start.is_empty() || row_start.len() == n + 1)
            && row_start.last().is_none_or(|&l| l as usize == np)
            && js.iter().all(|&j| (j as usize) < n)
            && wall_load.len() == 6;
        if !per_particle_ok || !lists_ok {
            return Err(mismatch("inconsistent array lengths or indices".into()));
        }
        // The lists are checked before anything of the system is replaced.
        let mut lists = NeighbourList::new(self.neighbours.skin);
        lists.row_start = row_start;
        if js.iter().any(|&j| j & TOUCHING != 0) || touching.iter().any(|&t| t > 1) {
            return Err(mismatch("a neighbour-list entry out of range".into()));
        }
        lists.partner = js
            .iter()
            .zip(&touching)
            .map(|(&j, &t)| if t != 0 { j | TOUCHING } else { j })
            .collect();
        lists.history = hist;
        if !lists.rows_are_valid(n) {
            return Err(mismatch(
                "a neighbour row is not a half list (i < j < N)".into(),
            ));
        }
        lists.block = lists.block_for_rows(n);
        let p = &mut self.particles;
        let mut it = v3.into_iter();
        p.position = it.next().unwrap();
        p.velocity = it.next().unwrap();
        p.omega = it.next().unwrap();
        p.force = it.next().unwrap();
        p.torque = it.next().unwrap();
        p.external_force = it.next().unwrap();
        p.fluid_velocity = it.next().unwrap();
        p.drag_impulse = it.next().unwrap();
        let mut it = f.into_iter();
        p.drag_coefficient = it.next().unwrap();
        p.radius = it.next().unwrap();
        p.mass = it.next().unwrap();
        p.inv_mass = it.next().unwrap();
        p.inv_inertia = it.next().unwrap();
        p.material = material;
        p.phase = phase;
        p.id = id;
        self.wall_history = wh.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect();
        self.wall_contact = self
            .wall_history
            .iter()
            .map(|h| (0..3).map(|a| u8::from(h[a] != [0.0; 3]) << a).sum())
            .collect();
        let nl = &mut self.neighbours;
        nl.row_start = lists.row_start;
        nl.partner = lists.partner;
        nl.history = lists.history;
        nl.block = lists.block;
        nl.x_build = x_build;
        nl.builds = builds;
        nl.built_skin = built_skin;
        self.contact_sum = vec![ContactSum::default(); n];
        self.wall_load.copy_from_slice(&wall_load);
        self.stats = StepStats {
            max_overlap_ratio: max_ov,
            contacts,
        };
        self.step = step;
        self.initialized = initialized;
        Ok(())
    }
}
