//! Measured throughput on this machine, for wall-time estimates (`granbub check`, sweep plans).
//!
//! Every finished run records its particle-steps per second in `rates.json` in the bed cache
//! folder (the newest replaces the older); when none is recorded, a probe times a small settled
//! benchmark bed. Machines of one kind can differ several-fold from day to day, so the source and
//! age of a rate are always reported with it.

use granbub_dem::io::write_atomic_bytes;
use serde::{Deserialize, Serialize};
use std::path::Path;
use std::time::{SystemTime, UNIX_EPOCH};

/// File in the cache folder.
pub const RATES_FILE: &str = "rates.json";

/// Particles of the probe bed.
pub const PROBE_PARTICLES: usize = 3000;
/// Timed steps of the probe (after 50 warm-up steps).
pub const PROBE_STEPS: u64 = 300;

/// A rate and where it came from.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Measured {
    /// Particle-steps per wall second.
    pub particle_steps_per_second: f64,
    /// "the run `demo` (24500 particles, gas on) 2.1 h ago", "probe ...", "--rate".
    pub source: String,
    /// The rate is a coupled run's (the gas included); false for the DEM probe or a given rate.
    pub coupled: bool,
}

/// What `rates.json` holds.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Record {
    /// Case name of the run.
    pub case: String,
    /// Particles of the run.
    pub particles: usize,
    /// Whether the gas was coupled.
    pub gas: bool,
    /// Particle-steps per wall second of its time loop.
    pub particle_steps_per_second: f64,
    /// Seconds since the Unix epoch when it was recorded.
    pub unix_time: u64,
}

fn now() -> u64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0, |d| d.as_secs())
}

/// The range of particle-steps per second a recorded rate must lie in to be used for an
/// estimate: a run of a few particles or a damaged file gives numbers outside any machine's.
pub const PLAUSIBLE_RATE: (f64, f64) = (1e3, 1e11);

fn plausible(rate: f64) -> bool {
    rate.is_finite() && rate >= PLAUSIBLE_RATE.0 && rate <= PLAUSIBLE_RATE.1
}

/// Records a finished run's rate (best effort: a cache folder that cannot be written is skipped).
pub fn record(cache_dir: &Path, case: &str, particles: usize, gas: bool, rate: f64) {
    if !plausible(rate) {
        return;
    }
    let r = Record {
        case: case.to_string(),
        particles,
        gas,
        particle_steps_per_second: rate,
        unix_time: now(),
    };
    if std::fs::create_dir_all(cache_dir).is_ok() {
        if let Ok(text) = serde_json::to_string_pretty(&r) {
            let _ = write_atomic_bytes(cache_dir.join(RATES_FILE), text.as_bytes());
        }
    }
}

/// The recorded rate, if any (a damaged file counts as none).
pub fn recorded(cache_dir: &Path) -> Option<Measured> {
    let text = std::fs::read_to_string(cache_dir.join(RATES_FILE)).ok()?;
    let r: Record = serde_json::from_str(&text).ok()?;
    if !plausible(r.particle_steps_per_second) {
        return None;
    }
    let age = now().saturating_sub(r.unix_time) as f64;
    let age = if age >= 7200.0 {
        format!("{:.1} h", age / 3600.0)
    } else {
        format!("{:.0} min", age / 60.0)
    };
    Some(Measured {
        particle_steps_per_second: r.particle_steps_per_second,
        source: format!(
            "measured by the run `{}` ({} particles, gas {}) {age} ago, {}",
            r.case,
            r.particles,
            if r.gas { "on" } else { "off" },
            cache_dir.join(RATES_FILE).display()
        ),
        coupled: r.gas,
    })
}

/// Times [`PROBE_STEPS`] steps of a settled, vibrated [`PROBE_PARTICLES`]-particle benchmark bed
/// (DEM alone; the coupled gas adds a few % at the paper's cell size).
pub fn probe(threads: Option<usize>) -> Result<Measured, granbub_dem::DemError> {
    let threads = threads.unwrap_or_else(|| {
        std::thread::available_parallelism()
            .map(|n| n.get())
            .unwrap_or(1)
    });
    let (mut sys, _) = granbub_dem::benchmark::build_bed(PROBE_PARTICLES, threads, 1)?;
    let rep = granbub_dem::benchmark::time_steps(&mut sys, 50, PROBE_STEPS, true)?;
    Ok(Measured {
        particle_steps_per_second: rep.particle_steps_per_second,
        source: format!(
            "probe: {PROBE_STEPS} steps of a settled {PROBE_PARTICLES}-particle bed on this machine, {threads} thread(s), DEM alone"
        ),
        coupled: false,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_recorded_rate_is_read_back_with_its_source() {
        let dir = std::env::temp_dir().join(format!("granbub-rate-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        assert_eq!(recorded(&dir), None);
        record(&dir, "demo", 24631, true, 3.5e6);
        let m = recorded(&dir).unwrap();
        assert_eq!(m.particle_steps_per_second, 3.5e6);
        assert!(m.coupled);
        assert!(
            m.source.contains("`demo`") && m.source.contains("24631"),
            "{}",
            m.source
        );
        // a newer run replaces it; nonsense is not recorded; a damaged file counts as none
        record(&dir, "paper", 370000, true, 2.0e6);
        record(&dir, "x", 1, true, f64::NAN);
        assert_eq!(recorded(&dir).unwrap().particle_steps_per_second, 2.0e6);
        record(&dir, "paper", 370000, false, 2.5e6);
        assert!(!recorded(&dir).unwrap().coupled);
        std::fs::write(dir.join(RATES_FILE), "{").unwrap();
        assert_eq!(recorded(&dir), None);
        let _ = std::fs::remove_dir_all(&dir);
    }
}
