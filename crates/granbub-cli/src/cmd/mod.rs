//! Subcommands, one module each (`granbub <module> ...`).

pub mod analyze;
pub mod bench;
pub mod bench_cfd;
pub mod check;
pub mod compare;
pub mod demo;
pub mod map;
pub mod model;
pub mod plot;
pub mod render;
pub mod reproduce;
pub mod resume;
pub mod run;
pub mod sweep;
pub mod validate;
