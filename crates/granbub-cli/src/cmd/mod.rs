//! Subcommands, one module each (`granbub <module> ...`).

/// `println!` that does not fail: a run's report goes on when stdout is a pipe whose reader has
/// gone (`granbub run ... | tee log` with tee killed); the run's files are what counts.
macro_rules! say {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        let _ = writeln!(std::io::stdout(), $($arg)*);
    }};
}

/// `eprintln!` that does not fail: a run's log and progress lines (see [`say`]).
macro_rules! note {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        let _ = writeln!(std::io::stderr(), $($arg)*);
    }};
}

// (textual scope: every subcommand module below sees `say!` and `note!`)

pub mod analyze;
pub mod bench;
pub mod bench_cfd;
pub mod check;
pub mod compare;
pub mod demo;
pub mod finite;
pub mod map;
pub mod model;
pub mod plot;
pub mod render;
pub mod reproduce;
pub mod resume;
pub mod run;
pub mod sweep;
pub mod validate;
