//! `granbub bench cfd-dem`: coupled CFD-DEM throughput on the benchmark bed with gas at U, and
//! the same bed timed without the gas (DEM alone), same keys as `bench dem`.

use crate::error::{CliError, CliResult};
use clap::Args;
use granbub_cfd::benchmark::{build, time};

#[derive(Debug, Args)]
pub struct CfdDemBenchArgs {
    /// Number of particles of the bed to build and settle.
    #[arg(long, default_value_t = 20_000)]
    particles: usize,
    /// Timed gas steps (30 DEM steps each; default 217 ≈ one 10 Hz period).
    #[arg(long, default_value_t = 217)]
    gas_steps: u64,
    /// Warm-up gas steps before timing.
    #[arg(long, default_value_t = 10)]
    warm: u64,
    /// Superficial inlet velocity U [m/s].
    #[arg(long, default_value_t = granbub_model::paper::INLET_VELOCITY)]
    u: f64,
    /// Worker threads (default: all cores).
    #[arg(long)]
    threads: Option<usize>,
    /// Seed of the bed builder.
    #[arg(long, default_value_t = 2024)]
    seed: u64,
    /// Print one JSON object instead of a table.
    #[arg(long)]
    json: bool,
}

pub fn run(a: CfdDemBenchArgs) -> CliResult {
    let threads = a.threads.unwrap_or_else(|| {
        std::thread::available_parallelism()
            .map(|n| n.get())
            .unwrap_or(1)
    });
    if threads == 0 || a.gas_steps == 0 || a.particles < 10 {
        return Err(CliError::usage(
            "--threads and --gas-steps must be >= 1, --particles >= 10",
        ));
    }
    eprintln!(
        "building, settling and coupling {} particles...",
        a.particles
    );
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| CliError::failure(e.to_string()))?;
    let (s, (c, d)) = pool
        .install(|| -> Result<_, granbub_cfd::CfdError> {
            let mut s = build(a.particles, threads, a.seed, a.u)?;
            let r = time(&mut s, a.warm, a.gas_steps)?;
            Ok((s, r))
        })
        .map_err(|e| CliError::failure(e.to_string()))?;
    let n = s.dem.particles.len();
    let grid = s.grid.n;
    let overhead = d.particle_steps_per_second / c.particle_steps_per_second - 1.0;
    let v = serde_json::json!({
        "particles": n,
        "steps": c.steps,
        "threads": threads,
        "wall_seconds": c.wall_seconds,
        "particle_steps_per_second": c.particle_steps_per_second,
        "neighbours_per_particle": s.dem.neighbours_per_particle(),
        "contacts_per_particle": 2.0 * s.dem.stats.contacts as f64 / n.max(1) as f64,
        "bytes_per_particle": s.dem.bytes_per_particle(),
        "neighbour_builds": c.neighbour_builds,
        "vibrated": true,
        "gas_cells": grid,
        "gas_steps": a.gas_steps,
        "dem_steps_per_gas_step": s.config.dem_steps_per_gas_step,
        "inlet_velocity": a.u,
        "dem_alone_wall_seconds": d.wall_seconds,
        "dem_alone_particle_steps_per_second": d.particle_steps_per_second,
        "coupling_overhead": overhead,
        "coupled_dem_seconds": s.wall_dem,
        "coupled_coupling_seconds": s.wall_coupling,
        "coupling_work_over_dem": s.wall_coupling / s.wall_dem,
    });
    if a.json {
        println!("{v}");
    } else {
        for (k, x) in v.as_object().into_iter().flatten() {
            println!("{k:<38} {x}");
        }
    }
    Ok(())
}
