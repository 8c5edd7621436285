//! Subcommands, one module each (`granbub <module> ...`).

pub mod bench;
pub mod map;
pub mod model;
pub mod plot;
