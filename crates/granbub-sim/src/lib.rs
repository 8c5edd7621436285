//! # granbub-sim — the paper's experiment end to end
//!
//! Metzger et al. (JFM 2022) sections 2 and 5: a cluster of particles (d_c, ρ_c, width W_c) in a
//! vibrated, aerated bed of bulk particles, run with the DEM of `granbub-dem` coupled to the gas of
//! `granbub-cfd`, tracked frame by frame, classified into the five regimes and drawn.
//!
//! Modules:
//! - [`case`]: TOML case files (`paper`, `demo`), `--set` overrides, validation, derived numbers;
//! - [`prepare`]: bulk bed filled to H and settled (cached on disk), cuboid cut out and filled
//!   with cluster particles, relaxed;
//! - [`contacts`]: sphere pairs within a gap, overlaps, connected groups;
//! - [`analysis`]: cluster metrics per frame and `cluster.csv`;
//! - [`classifier`]: regime from the metric history, with thresholds and a reason;
//! - [`run`]: the run loop (gas coupling, vibration, stop conditions): a driver over the
//!   observers of the module `observe` (metrics, gas profiles, stop rules, VTK, strips,
//!   checkpoints);
//! - [`engine`]: the physical state of a run (DEM alone or coupled to the gas), its interval
//!   step and guards;
//! - [`resources`]: memory and thread bounds of a run, checked before it starts;
//! - [`restart`]: checkpoints of a run (complete state, bit-exact resume);
//! - [`lock`]: exclusive locks of run folders and sweep points (flock, holder's PID);
//! - [`output`]: `case.toml`, VTK series, `cluster.csv`, `summary.json`, snapshots;
//! - [`rate`]: measured particle-steps per second on this machine (wall-time estimates);
//! - [`render`]: time strip, centroid height, U* profile, regime map.
//!
//! Axes: x = width, **y = vertical**, z = depth.

#![warn(missing_docs)]
#![allow(clippy::needless_range_loop)]

pub mod analysis;
pub mod case;
pub mod classifier;
pub mod compare;
pub mod contacts;
pub mod engine;
pub mod error;
mod json;
pub mod lock;
mod observe;
pub mod output;
pub mod prepare;
pub mod rate;
pub mod render;
pub mod replay;
pub mod resources;
pub mod restart;
pub mod run;
pub mod scaling;

pub use case::{Case, CaseError};
