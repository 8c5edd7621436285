//! Input/output for the DEM engine: crash-safe file writes, VTK XML output
//! for ParaView, and LAMMPS/LIGGGHTS `write_data` input.
//!
//! Everything here works on plain slices ([`ParticleFields`]) so it does not
//! depend on the engine's particle storage. Coordinates follow granbub's
//! convention: `y` is vertical, `x` is the width and `z` the depth.

pub mod atomic;
pub mod lammps_data;
pub mod vtk;

pub use atomic::{write_atomic, write_atomic_bytes};
pub use lammps_data::{LammpsData, LammpsDataError};
pub use vtk::{
    read_frame_time, write_vti_cell_data, write_vtu, CellField, PvdCollection, PvdEntry,
};

/// Borrowed per-particle arrays, all of the same length (one entry per particle).
#[derive(Debug, Clone, Copy)]
pub struct ParticleFields<'a> {
    /// Centre position (m).
    pub position: &'a [[f64; 3]],
    /// Translational velocity (m/s).
    pub velocity: &'a [[f64; 3]],
    /// Angular velocity (rad/s).
    pub omega: &'a [[f64; 3]],
    /// Radius (m).
    pub radius: &'a [f64],
    /// Phase tag: 0 = bulk, 1 = cluster, ...
    pub phase: &'a [u8],
    /// Stable particle id.
    pub id: &'a [u32],
}

impl ParticleFields<'_> {
    /// Number of particles (length of `position`).
    pub fn len(&self) -> usize {
        self.position.len()
    }

    /// True when there are no particles.
    pub fn is_empty(&self) -> bool {
        self.position.is_empty()
    }

    /// Checks that every slice has the same length as `position`.
    pub fn validate(&self) -> std::io::Result<()> {
        let n = self.len();
        let lens = [
            ("velocity", self.velocity.len()),
            ("omega", self.omega.len()),
            ("radius", self.radius.len()),
            ("phase", self.phase.len()),
            ("id", self.id.len()),
        ];
        for (name, len) in lens {
            if len != n {
                return Err(std::io::Error::new(
                    std::io::ErrorKind::InvalidInput,
                    format!("ParticleFields: `{name}` has {len} entries, `position` has {n}"),
                ));
            }
        }
        Ok(())
    }
}
