//! The granular contact law, composed of small sub-models like LAMMPS's `granular_model` with its
//! `gran_sub_mod_*`: a [`normal`] elastic model (Hertz), a [`damping`] model (viscoelastic, from the
//! restitution coefficient), a [`tangential`] model (Mindlin-type history with Coulomb cap); they are
//! combined in [`hertz_mindlin()`], which is LIGGGHTS's `gran model hertz tangential history`
//! (docs/physics.md §3) for particle-particle and particle-wall contacts.

pub mod damping;
pub mod hertz_mindlin;
pub mod normal;
pub mod tangential;

pub use hertz_mindlin::{hertz_mindlin, ContactForce, ContactGeometry, NormalForceMode};
