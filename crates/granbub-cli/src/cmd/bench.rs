//! `granbub bench dem`: DEM throughput on the shared benchmark bed (particle-steps per second).

use crate::error::{CliError, CliResult};
use clap::{Args, Subcommand};
use granbub_dem::benchmark::{bed_from_data, build_bed, time_steps, width_for, BenchReport};
use granbub_dem::io::lammps_data::LammpsData;
use std::path::PathBuf;

#[derive(Debug, Args)]
pub struct BenchArgs {
    #[command(subcommand)]
    what: BenchWhat,
}

#[derive(Debug, Subcommand)]
enum BenchWhat {
    /// Time the DEM engine on the benchmark bed: the paper's bulk particles (6000 kg/m³,
    /// 60/20/20 % by mass at 1.16/1.044/1.276 mm), Hertz-Mindlin with history (E = 5 MPa,
    /// ν = 0.45, e = 0.3, μ = 0.15), box 10 mm deep and W = 60 mm·sqrt(N/20 000) wide, whole box
    /// vibrated at A = 1 mm, f = 10 Hz, dt = 0.1/6500 s, skin 0.3 mm.
    ///
    /// Compare with LIGGGHTS/LAMMPS on the identical bed with `bench/compare.sh`.
    Dem(DemBenchArgs),
    /// Time the coupled CFD-DEM step on the same bed with gas at U (box-frame vibration), and the
    /// DEM alone on that bed: same keys as `dem`, plus `dem_alone_*` and `coupling_overhead`.
    CfdDem(crate::cmd::bench_cfd::CfdDemBenchArgs),
}

#[derive(Debug, Args)]
struct DemBenchArgs {
    /// Number of particles of the bed to build and settle (ignored with --bed).
    #[arg(long, default_value_t = 20_000)]
    particles: usize,
    /// Timed steps (default: one 10 Hz vibration period).
    #[arg(long, default_value_t = 6500)]
    steps: u64,
    /// Warm-up steps before timing.
    #[arg(long, default_value_t = 500)]
    warm: u64,
    /// Worker threads (default: all cores).
    #[arg(long)]
    threads: Option<usize>,
    /// Static bed: no vibration (gravity only, container at rest).
    #[arg(long = "static")]
    static_bed: bool,
    /// Start from a LAMMPS/LIGGGHTS data file (atom style sphere/granular: id type diameter density
    /// x y z, z up) instead of building a bed, e.g. `../shared/bench/data/bed_20k.data` (gunzip it
    /// first). The container is the data box less the peer inputs' margins.
    #[arg(long)]
    bed: Option<PathBuf>,
    /// With --bed: place this many copies of the bed side by side (e.g. 4 × bed_100k = 400 000
    /// particles) to measure how the cost per particle-step scales.
    #[arg(long, default_value_t = 1)]
    tile: usize,
    /// Re-sort the particles by cell every this many neighbour-list builds (0 = never).
    #[arg(long, default_value_t = 4)]
    resort_every: u64,
    /// Seed of the bed builder.
    #[arg(long, default_value_t = 2024)]
    seed: u64,
    /// Print one JSON object instead of a table.
    #[arg(long)]
    json: bool,
}

pub fn run(args: BenchArgs) -> CliResult {
    match args.what {
        BenchWhat::Dem(a) => dem(a),
        BenchWhat::CfdDem(a) => crate::cmd::bench_cfd::run(a),
    }
}

fn dem(a: DemBenchArgs) -> CliResult {
    let threads = a.threads.unwrap_or_else(|| {
        std::thread::available_parallelism()
            .map(|n| n.get())
            .unwrap_or(1)
    });
    if threads == 0 {
        return Err(CliError::usage("--threads 0: must be >= 1"));
    }
    if a.steps == 0 {
        return Err(CliError::usage("--steps 0: must be >= 1"));
    }
    let mut sys = match &a.bed {
        Some(path) => {
            if path.extension().is_some_and(|e| e == "gz") {
                return Err(CliError::usage(format!(
                    "--bed {}: compressed data files are not read; run `gzip -dk {}` and pass the .data file",
                    path.display(),
                    path.display()
                )));
            }
            let data = LammpsData::read(path)
                .map_err(|e| CliError::usage(format!("--bed {}: {e}", path.display())))?;
            bed_from_data(&data, threads, a.tile)
                .map_err(|e| CliError::usage(format!("--bed {}: {e}", path.display())))?
        }
        None => {
            if a.particles < 10 {
                return Err(CliError::usage(format!(
                    "--particles {}: must be >= 10",
                    a.particles
                )));
            }
            eprintln!(
                "building and settling {} particles in a {:.1} mm x 10 mm box...",
                a.particles,
                1e3 * width_for(a.particles)
            );
            let (sys, rep) = build_bed(a.particles, threads, a.seed)
                .map_err(|e| CliError::failure(e.to_string()))?;
            eprintln!(
                "settled in {} steps: packed height {:.1} mm, solid fraction {:.3}",
                rep.steps,
                1e3 * rep.packed_height,
                rep.solid_fraction
            );
            sys
        }
    };
    sys.config.resort_every = a.resort_every;
    let r = time_steps(&mut sys, a.warm, a.steps, !a.static_bed)
        .map_err(|e| CliError::failure(e.to_string()))?;
    print_report(&r, a.json);
    Ok(())
}

fn print_report(r: &BenchReport, json: bool) {
    if json {
        let v = serde_json::json!({
            "particles": r.particles,
            "steps": r.steps,
            "threads": r.threads,
            "wall_seconds": r.wall_seconds,
            "particle_steps_per_second": r.particle_steps_per_second,
            "neighbours_per_particle": r.neighbours_per_particle,
            "contacts_per_particle": r.contacts_per_particle,
            "bytes_per_particle": r.bytes_per_particle,
            "neighbour_builds": r.neighbour_builds,
            "vibrated": r.vibrated,
        });
        println!("{v}");
    } else {
        println!("particles                 {}", r.particles);
        println!("steps                     {}", r.steps);
        println!("threads                   {}", r.threads);
        println!("vibrated                  {}", r.vibrated);
        println!("wall seconds              {:.3}", r.wall_seconds);
        println!(
            "particle-steps/s          {:.3e}",
            r.particle_steps_per_second
        );
        println!("neighbours per particle   {:.2}", r.neighbours_per_particle);
        println!("contacts per particle     {:.2}", r.contacts_per_particle);
        println!("bytes per particle        {:.0}", r.bytes_per_particle);
        println!("neighbour-list builds     {}", r.neighbour_builds);
    }
}
