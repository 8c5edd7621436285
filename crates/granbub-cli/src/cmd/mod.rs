//! Subcommands, one module each (`granbub <module> ...`).

pub mod bench;
pub mod bench_cfd;
pub mod map;
pub mod model;
pub mod plot;
pub mod sweep;
pub mod validate;
