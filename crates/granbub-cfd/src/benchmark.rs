//! `granbub bench cfd-dem`: the DEM benchmark bed (`granbub_dem::benchmark`, the paper's bulk in a
//! box 10 mm deep) with gas at U through it. The width W = 60 mm · sqrt(N/20 000) is rounded to a
//! whole number of 5 mm cells and the height up to one; the vibration (A = 1 mm, f = 10 Hz) is
//! applied in the box frame (g_eff(t)), which the coupling requires. The same bed is then timed
//! without the gas (drag and external forces zeroed) for the DEM-alone reference.

use crate::coupling::{CfdDem, CouplingConfig};
use crate::error::CfdError;
use crate::grid::DEFAULT_CELL_SIZE;
use granbub_dem::benchmark::{bed_container, build_bed_in};
use granbub_dem::container::{Vibration, VibrationFrame};
use std::time::Instant;

/// Builds and settles the benchmark bed of `n` particles on a grid of 5 mm cells, couples it.
pub fn build(n: usize, threads: usize, seed: u64, u: f64) -> Result<CfdDem, CfdError> {
    let container = bed_container(n, Some(DEFAULT_CELL_SIZE));
    let (mut dem, _) = build_bed_in(container, n, threads, seed)?;
    dem.container.vibration = Some(Vibration::paper());
    dem.container.frame = VibrationFrame::Box;
    CfdDem::new(
        dem,
        CouplingConfig {
            inlet_velocity: u,
            ..Default::default()
        },
    )
}

/// Timing of one run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Timing {
    /// DEM steps timed.
    pub steps: u64,
    /// Wall-clock time of the timed steps \[s\].
    pub wall_seconds: f64,
    /// N · steps / wall time.
    pub particle_steps_per_second: f64,
    /// Neighbour-list builds during the timed steps.
    pub neighbour_builds: u64,
}

/// Times `gas_steps` coupling intervals (after `warm` intervals) and as many DEM steps alone
/// (the gas forces of the last coupling frozen: no gas steps, no coupling work, but the same
/// particle dynamics, since a bed without its gas would pack and collide differently),
/// interleaved in 3 rounds so that both see the same machine load. Returns (coupled, DEM alone),
/// summed over the rounds.
pub fn time(s: &mut CfdDem, warm: u64, gas_steps: u64) -> Result<(Timing, Timing), CfdError> {
    s.run(warm)?;
    let n = s.dem.particles.len() as f64;
    let rounds = 3u64.min(gas_steps);
    let mut coupled = Timing {
        steps: 0,
        wall_seconds: 0.0,
        particle_steps_per_second: 0.0,
        neighbour_builds: 0,
    };
    let mut alone = coupled;
    for r in 0..rounds {
        let g = gas_steps * (r + 1) / rounds - gas_steps * r / rounds;
        let steps = g * s.config.dem_steps_per_gas_step;
        let b0 = s.dem.neighbours.builds;
        let t = Instant::now();
        if r == 0 {
            s.wall_dem = 0.0;
            s.wall_coupling = 0.0;
        }
        s.run(g)?;
        coupled.wall_seconds += t.elapsed().as_secs_f64();
        coupled.steps += steps;
        coupled.neighbour_builds += s.dem.neighbours.builds - b0;
        let b0 = s.dem.neighbours.builds;
        let t = Instant::now();
        s.dem.run(steps)?;
        alone.wall_seconds += t.elapsed().as_secs_f64();
        alone.steps += steps;
        alone.neighbour_builds += s.dem.neighbours.builds - b0;
        s.resync()?;
    }
    coupled.particle_steps_per_second = n * coupled.steps as f64 / coupled.wall_seconds;
    alone.particle_steps_per_second = n * alone.steps as f64 / alone.wall_seconds;
    Ok((coupled, alone))
}
