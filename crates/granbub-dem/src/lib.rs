//! # granbub-dem — discrete element method for granular beds
//!
//! Soft-sphere DEM as used by the paper's CFD-DEM runs (Metzger et al., JFM 2022, section 2):
//! Hertz normal contact with viscoelastic damping and Mindlin-type tangential history
//! (LIGGGHTS `gran model hertz tangential history`, `docs/physics.md` §3),
//! polydisperse spheres with rotation (I = m d²/10), an axis-aligned box of plane walls that can
//! vibrate vertically, Verlet neighbour lists over cell lists, and rayon parallelism with results
//! that are bitwise identical for any thread count.
//!
//! Architecture (one concept per module):
//! - [`material`]: elastic/frictional materials and their pair mixing (E*, G*, β, μ);
//! - [`particles`]: the structure-of-arrays particle store;
//! - [`distribution`]: size distributions by mass fraction;
//! - [`contact`]: the contact law ([`contact::ContactLaw`], [`contact::HertzMindlin`]) composed of
//!   sub-models ([`contact::normal`], [`contact::damping`], [`contact::tangential`]), each one
//!   generic function over [`simd::Real`] run by the walls (`f64`) and by the batched pair kernel
//!   [`contact::contact_batch`] ([`simd::F64x8`]);
//! - [`container`]: the box of walls and its vibration (lab frame or box frame);
//! - [`neighbour`]: cell lists, Verlet lists with skin, history carry-over and re-sorting;
//! - [`timestep`]: Rayleigh and Hertz time scales and the time-step guard;
//! - [`system`]: the time loop (velocity Verlet, `nve/sphere`); [`simd`]: the 8-lane number type
//!   and the run-time choice of AVX-512 or AVX2 versions of the hot loops (same bits);
//! - [`bed`]: building and settling a bed; [`benchmark`]: the throughput benchmark bed;
//! - [`io`]: VTK output and LAMMPS/LIGGGHTS data import; [`checkpoint`]: checkpoints and restart.
//!
//! Axes: x = width, **y = vertical**, z = depth.

#![warn(missing_docs)]

pub mod bed;
pub mod benchmark;
pub mod checkpoint;
pub mod contact;
pub mod container;
pub mod distribution;
pub mod error;
pub mod io;
pub mod material;
pub mod neighbour;
pub mod parallel;
pub mod particles;
pub mod roofline;
pub mod simd;
pub mod system;
pub mod timestep;
pub mod vec3;

pub use error::DemError;
