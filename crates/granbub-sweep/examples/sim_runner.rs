//! A runner for sweeps built on the `granbub-sim` library alone: `sim_runner run CASE --out DIR
//! [--threads T]`, what `granbub run` does for a sweep point (case file in, run folder with
//! summary.json out). Point a sweep at it with `GRANBUB_SWEEP_RUNNER=target/.../sim_runner`
//! (useful while a `granbub` binary without `run` is installed).

use granbub_sim::run::{run_case, RunOptions};
use granbub_sim::Case;
use std::path::PathBuf;
use std::process::ExitCode;

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let mut case = None;
    let mut out = None;
    let mut threads = None;
    let mut it = args.iter();
    if it.next().map(String::as_str) != Some("run") {
        eprintln!("error: usage: sim_runner run CASE --out DIR [--threads T]");
        return ExitCode::from(2);
    }
    while let Some(a) = it.next() {
        match a.as_str() {
            "--out" => out = it.next().map(PathBuf::from),
            "--threads" => threads = it.next().and_then(|t| t.parse().ok()),
            _ => case = Some(PathBuf::from(a)),
        }
    }
    let (Some(case_path), Some(out)) = (case, out) else {
        eprintln!("error: usage: sim_runner run CASE --out DIR [--threads T]");
        return ExitCode::from(2);
    };
    let case = match std::fs::read_to_string(&case_path)
        .map_err(|e| e.to_string())
        .and_then(|t| Case::from_toml_str(&t, &[]).map_err(|e| e.0))
    {
        Ok(c) => c,
        Err(e) => {
            eprintln!("error: {}: {e}", case_path.display());
            return ExitCode::from(2);
        }
    };
    let t0 = std::time::Instant::now();
    let mut log = |m: &str| eprintln!("[{:7.1} s] {m}", t0.elapsed().as_secs_f64());
    let mut progress = |_: &granbub_sim::run::Progress| {};
    let mut opts = RunOptions {
        out,
        cache_dir: granbub_sim::prepare::default_cache_dir(),
        threads,
        force: false,
        log: &mut log,
        progress: &mut progress,
        stop: None,
        after_interval: None,
    };
    match run_case(&case, &mut opts) {
        Ok(s) => {
            println!(
                "{}: {} ({}), {} particles, {:.3} s simulated in {:.1} s",
                s.case, s.regime, s.confidence, s.particles, s.simulated_time, s.wall_seconds
            );
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(1)
        }
    }
}
