//! What a run needs of the machine, checked before anything is allocated or written: memory
//! (estimated from the particle and gas-cell counts against the memory available to this
//! process) and worker threads (at most [`THREADS_PER_CPU`] × the logical CPUs).

use crate::case::Case;

/// Bytes per particle of a run, preparation included. The DEM state alone (particles, neighbour
/// lists, contact history) measured 630 B per particle (peak RSS of `granbub bench dem` at 20 000
/// and 100 000 particles, 20 steps, 1 thread: 27.9 MB and 78.5 MB); the preparation holds the bulk
/// bed, its copy with the cluster and the overlap pairs at once, and the run loop its metrics:
/// 1500 B leaves room for these.
pub const BYTES_PER_PARTICLE: f64 = 1500.0;
/// Bytes per particle of `granbub bench dem` (the DEM state and the bed builder's copy).
pub const BYTES_PER_BENCH_PARTICLE: f64 = 1000.0;
/// Bytes per gas cell: about 25 f64 fields (ε twice, u, p, K_sl, sources, drag correction,
/// ledger) and the pressure solver's work vectors.
pub const BYTES_PER_GAS_CELL: f64 = 400.0;
/// Most worker threads per logical CPU.
pub const THREADS_PER_CPU: usize = 4;

/// Estimated peak memory of a run of `case` \[bytes\].
pub fn run_memory(case: &Case) -> f64 {
    let d = case.derived();
    let cells = if case.gas.enabled {
        d.cells as f64
    } else {
        0.0
    };
    d.particles as f64 * BYTES_PER_PARTICLE + cells * BYTES_PER_GAS_CELL
}

fn meminfo_available() -> Option<f64> {
    let t = std::fs::read_to_string("/proc/meminfo").ok()?;
    let line = t.lines().find(|l| l.starts_with("MemAvailable:"))?;
    let kb: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024.0)
}

/// Room left under the cgroup (v2) memory limit of this process, if it has one.
fn cgroup_available() -> Option<f64> {
    let cg = std::fs::read_to_string("/proc/self/cgroup").ok()?;
    let rel = cg.lines().find_map(|l| l.strip_prefix("0::"))?.trim();
    let base = std::path::Path::new("/sys/fs/cgroup").join(rel.trim_start_matches('/'));
    let max: f64 = std::fs::read_to_string(base.join("memory.max"))
        .ok()?
        .trim()
        .parse()
        .ok()?;
    let cur: f64 = std::fs::read_to_string(base.join("memory.current"))
        .ok()?
        .trim()
        .parse()
        .ok()?;
    Some((max - cur).max(0.0))
}

/// Memory available to this process \[bytes\]: the smaller of the machine's available memory
/// (`MemAvailable`) and the room under its cgroup limit; None if neither can be read.
pub fn available_memory() -> Option<f64> {
    match (meminfo_available(), cgroup_available()) {
        (Some(a), Some(b)) => Some(a.min(b)),
        (a, b) => a.or(b),
    }
}

/// "12.3 GB".
pub fn gigabytes(b: f64) -> String {
    format!("{:.1} GB", b / 1e9)
}

/// Refuses `need` bytes when more than the available memory; `what` says what needs it and
/// `fix` how to need less.
pub fn check_memory(need: f64, what: &str, fix: &str) -> Result<(), String> {
    match available_memory() {
        Some(avail) if need > avail => Err(format!(
            "{what} needs about {} of memory but {} are available: {fix}",
            gigabytes(need),
            gigabytes(avail)
        )),
        _ => Ok(()),
    }
}

/// Refuses a run of `case` that would not fit in memory (before anything is written).
pub fn check_run_memory(case: &Case) -> Result<(), String> {
    let d = case.derived();
    check_memory(
        run_memory(case),
        &format!(
            "the case ({:.3e} particles, {:.3e} gas cells)",
            d.particles as f64, d.cells as f64
        ),
        "reduce geometry.width, geometry.depth or geometry.fill_height, or raise bulk.diameter (or gas.cell_size)",
    )
}

/// Most worker threads allowed: [`THREADS_PER_CPU`] × the logical CPUs.
pub fn max_threads() -> usize {
    THREADS_PER_CPU
        * std::thread::available_parallelism()
            .map(|n| n.get())
            .unwrap_or(1)
}

/// Checks a thread count given with `flag`: 1 ..= [`max_threads`].
pub fn check_threads(flag: &str, threads: Option<usize>) -> Result<(), String> {
    let Some(t) = threads else { return Ok(()) };
    let max = max_threads();
    if t == 0 || t > max {
        return Err(format!(
            "{flag} {t}: must be in 1..={max} ({THREADS_PER_CPU} x the {} logical CPUs; leave it out to use them all)",
            max / THREADS_PER_CPU
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn threads_are_bounded_and_memory_is_read() {
        assert!(check_threads("--threads", None).is_ok());
        assert!(check_threads("--threads", Some(1)).is_ok());
        let e = check_threads("--threads", Some(100_000)).unwrap_err();
        assert!(e.starts_with("--threads 100000: must be in 1..="), "{e}");
        assert!(check_threads("--threads", Some(0)).is_err());
        let a = available_memory().expect("/proc/meminfo is readable");
        assert!(a > 1e6, "{a}");
        assert!(check_memory(1e18, "x", "y")
            .unwrap_err()
            .contains("1000000000.0 GB"));
    }
}
