//! `granbub bench dem`: DEM throughput on the shared benchmark bed (particle-steps per second);
//! `granbub bench scaling`: how the cost per particle-step grows with N (two beds timed in turns);
//! `granbub bench bed`: builds, settles and writes a benchmark bed as a LAMMPS data file.

use crate::error::{CliError, CliResult};
use clap::{Args, Subcommand, ValueEnum};
use granbub_dem::benchmark::{
    bed_from_data, bed_to_data, build_bed, time_interleaved, time_steps, width_for, BenchReport,
};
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
    /// How the cost per particle-step grows with N: a small and a large bed timed in turns in one
    /// process, so that both see the same machine speed (separate runs on a shared machine differ
    /// by ±10 % from minute to minute). Each turn runs --block steps of the large bed and
    /// --block × N_large/N_small steps of the small one (about the same wall time).
    ///
    /// Example (the 20 000 → 400 000 target):
    /// `granbub bench scaling --small bed_20k.data --large bed_100k.data --large-tile 4 --json`.
    /// Prints both reports and `cost_growth_percent` = 100·(throughput small / throughput large − 1).
    Scaling(ScalingArgs),
    /// Time the coupled CFD-DEM step on the same bed with gas at U (box-frame vibration), and the
    /// DEM alone on that bed: same keys as `dem`, plus `dem_alone_*` and `coupling_overhead`.
    CfdDem(crate::cmd::bench_cfd::CfdDemBenchArgs),
    /// Thread scaling of a run's step: the newest checkpoint of a run folder continued on 1 and
    /// on 2 threads in turns (one process, nothing written to the folder), the wall time of each
    /// part of the step on each, and an estimate for 4-64 threads: the force pass by the
    /// schedule of its blocks, the other parts by Amdahl's law with their parallel share from
    /// 1 to 2 threads (an upper bound: shared memory bandwidth is not in it; docs/performance.md).
    ///
    /// Example: `granbub bench threads ~/granbub-runs/fig5-paper/points/d_star=2*/run --intervals 10 --rounds 3`.
    Threads(ThreadsArgs),
    /// The machine's limits for a DEM step (a roofline): the STREAM triad's memory bandwidth
    /// and the throughput of vector multiplies and adds (in the vectors the kernels run with),
    /// on 1 and on --threads threads, and the operations of one contact of the law, counted
    /// (docs/performance.md, "The physical limit").
    Machine(MachineArgs),
    /// Build and settle the benchmark bed of `dem` and write it as a LAMMPS data file (atom style
    /// sphere: id type diameter density x y z, then velocities; z up, SI units; types 1, 2, 3 =
    /// d_b, 0.9 d_b, 1.1 d_b), the input that LIGGGHTS, LAMMPS (`bench/peers`) and
    /// `bench dem --bed` read. The box is the container plus the peer inputs' margins (1 mm on the
    /// sides, 2 mm below).
    ///
    /// Example: `granbub bench bed --particles 100000 --out bench/data/bed_100k.data`.
    Bed(BedArgs),
}

#[derive(Debug, Args)]
struct MachineArgs {
    /// Threads of the second measurement (default: all cores).
    #[arg(long)]
    threads: Option<usize>,
    /// MiB per array of the triad (three arrays; far above the last-level cache).
    #[arg(long, default_value_t = 256)]
    mib: usize,
    /// Timed passes of each measurement (the best counts).
    #[arg(long, default_value_t = 5)]
    repeats: usize,
    /// Print the report as JSON.
    #[arg(long)]
    json: bool,
}

#[derive(Debug, Args)]
struct ThreadsArgs {
    /// A run folder with a checkpoint (`granbub run` writes one every `output.checkpoint_interval`).
    run: PathBuf,
    /// Coupling intervals per turn.
    #[arg(long, default_value_t = 10)]
    intervals: u64,
    /// Turns per thread count (1, 2, 2, 1, ...).
    #[arg(long, default_value_t = 3)]
    rounds: usize,
    /// Print the report as JSON.
    #[arg(long)]
    json: bool,
}

#[derive(Debug, Args)]
struct BedArgs {
    /// Number of particles.
    #[arg(long, default_value_t = 20_000)]
    particles: usize,
    /// The data file to write (written atomically; its folder must exist).
    #[arg(long)]
    out: PathBuf,
    /// Worker threads for the settling (default: all cores).
    #[arg(long)]
    threads: Option<usize>,
    /// Seed of the bed builder.
    #[arg(long, default_value_t = 2024)]
    seed: u64,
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
    /// x y z, z up) instead of building a bed, e.g. one written by `granbub bench bed` or
    /// `bench/peers/data/bed_20k.data.gz` (gunzip it first). The container is the data box less
    /// the peer inputs' margins.
    #[arg(long)]
    bed: Option<PathBuf>,
    /// With --bed: place this many copies of the bed side by side (e.g. 4 × bed_100k = 400 000
    /// particles) to measure how the cost per particle-step scales.
    #[arg(long, default_value_t = 1)]
    tile: usize,
    /// Re-sort the particles by cell every this many neighbour-list builds (0 = never).
    #[arg(long, default_value_t = 4)]
    resort_every: u64,
    /// Instruction set of the pair pass and the contact kernel: `auto` (AVX-512 where the CPU has
    /// it, else the AVX2 build) or `avx2` (the AVX2 build even on an AVX-512 CPU, to time it as on
    /// a CPU without AVX-512). Both give the same bits.
    #[arg(long, value_enum, default_value_t = Kernels::Auto)]
    kernels: Kernels,
    /// Seed of the bed builder.
    #[arg(long, default_value_t = 2024)]
    seed: u64,
    /// Print one JSON object instead of a table.
    #[arg(long)]
    json: bool,
}

#[derive(Debug, Args)]
struct ScalingArgs {
    /// The small bed: a LAMMPS/LIGGGHTS data file (as `bench dem --bed`).
    #[arg(long)]
    small: PathBuf,
    /// The large bed: a LAMMPS/LIGGGHTS data file.
    #[arg(long)]
    large: PathBuf,
    /// Copies of the small bed side by side.
    #[arg(long, default_value_t = 1)]
    small_tile: usize,
    /// Copies of the large bed side by side (4 × bed_100k = 400 000 particles).
    #[arg(long, default_value_t = 1)]
    large_tile: usize,
    /// Turns (rounds of small bed, large bed).
    #[arg(long, default_value_t = 12)]
    turns: u64,
    /// Steps of the large bed per turn.
    #[arg(long, default_value_t = 50)]
    block: u64,
    /// Warm-up steps per bed before timing.
    #[arg(long, default_value_t = 200)]
    warm: u64,
    /// Worker threads (default: all cores).
    #[arg(long)]
    threads: Option<usize>,
    /// Print one JSON object instead of a table.
    #[arg(long)]
    json: bool,
}

pub fn run(args: BenchArgs) -> CliResult {
    match args.what {
        BenchWhat::Dem(a) => dem(a),
        BenchWhat::Scaling(a) => scaling(a),
        BenchWhat::CfdDem(a) => crate::cmd::bench_cfd::run(a),
        BenchWhat::Bed(a) => bed(a),
        BenchWhat::Threads(a) => threads(a),
        BenchWhat::Machine(a) => machine(a),
    }
}

/// `bench machine`.
fn machine(a: MachineArgs) -> CliResult {
    use granbub_dem::roofline::{add_mul_throughput, pair_contact_ops, triad_bandwidth};
    let t = resolve_threads(a.threads)?;
    if a.mib == 0 || a.repeats == 0 {
        return Err(CliError::usage("--mib and --repeats must be at least 1"));
    }
    let ops = pair_contact_ops();
    let bw1 = triad_bandwidth(1, a.mib, a.repeats);
    let bwt = triad_bandwidth(t, a.mib, a.repeats);
    let f1 = add_mul_throughput(1, a.repeats);
    let ft = add_mul_throughput(t, a.repeats);
    let kernels = granbub_dem::simd::kernel_set();
    if a.json {
        let v = serde_json::json!({
            "threads": t,
            "kernels": kernels,
            "triad_gb_per_s_1": bw1,
            "triad_gb_per_s": bwt,
            "add_mul_gflops_1": f1,
            "add_mul_gflops": ft,
            "pair_contact_ops": {
                "add": ops.add, "mul": ops.mul, "div": ops.div, "sqrt": ops.sqrt,
                "compare": ops.compare, "neg": ops.neg, "flops": ops.flops(),
            },
        });
        println!("{v}");
    } else {
        println!("memory bandwidth (STREAM triad, 3 x {} MiB): {bw1:.1} GB/s on 1 thread, {bwt:.1} GB/s on {t}", a.mib);
        println!("vector multiplies and adds ({kernels}): {f1:.1} GFLOP/s on 1 thread, {ft:.1} GFLOP/s on {t}");
        println!(
            "one contact of the law: {} flops ({} add/sub, {} mul, {} div, {} sqrt, {} compare/min/max/select; {} sign changes)",
            ops.flops(), ops.add, ops.mul, ops.div, ops.sqrt, ops.compare, ops.neg
        );
    }
    Ok(())
}

/// `bench threads`.
fn threads(a: ThreadsArgs) -> CliResult {
    use granbub_sim::error::SimError;
    let mut log = |m: &str| eprintln!("{m}");
    let r = granbub_sim::scaling::measure(&a.run, a.intervals, a.rounds, &mut log).map_err(
        |e| match e {
            SimError::Input(m) => CliError::usage(m),
            e => CliError::failure(e.to_string()),
        },
    )?;
    if a.json {
        println!(
            "{}",
            serde_json::to_string_pretty(&r).expect("report serialises")
        );
        return Ok(());
    }
    println!(
        "{} particles, {} steps per turn, {} turns per thread count; per particle {:.2} candidates, {:.2} contacts, {:.0} bytes of state",
        r.particles,
        r.steps_per_turn,
        r.rounds,
        r.candidates_per_particle,
        r.contacts_per_particle,
        r.bytes_per_particle
    );
    for (m, (t, rate)) in r.measured.iter().zip(&r.particle_steps_per_second) {
        println!(
            "{t} thread(s): {rate:.3e} particle-steps/s; {}",
            m.shares_line()
        );
    }
    println!(
        "force pass: {} blocks of {} rows, work per block {:.0} / {:.0} / {:.0} (min / mean / max); 1 -> 2 threads {:.2}x measured, {:.2}x by the block schedule",
        r.blocks,
        r.block_rows,
        r.block_work_min_mean_max[0],
        r.block_work_min_mean_max[1],
        r.block_work_min_mean_max[2],
        r.force_pass_speedup_2_measured,
        r.force_pass_speedup_2_model
    );
    println!(
        "parallel share of the other parts (1 -> 2 threads): {}",
        r.parallel_share
            .iter()
            .map(|(n, f)| format!("{n} {f:.2}"))
            .collect::<Vec<_>>()
            .join(", ")
    );
    println!("threads  force pass  whole step  other parts' share");
    for e in &r.estimate {
        println!(
            "{:7}  {:9.2}x  {:9.2}x  {:5.1} %",
            e.threads,
            e.force_pass,
            e.step,
            100.0 * e.other_share
        );
    }
    Ok(())
}

fn bed(a: BedArgs) -> CliResult {
    let threads = resolve_threads(a.threads)?;
    if a.particles < 10 {
        return Err(CliError::usage(format!(
            "--particles {}: must be >= 10",
            a.particles
        )));
    }
    check_particles_memory(a.particles)?;
    let dir = match a.out.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    };
    if !dir.is_dir() {
        return Err(CliError::usage(format!(
            "--out {}: folder {} does not exist; create it first",
            a.out.display(),
            dir.display()
        )));
    }
    eprintln!(
        "building and settling {} particles in a {:.1} mm x 10 mm box...",
        a.particles,
        1e3 * width_for(a.particles)
    );
    let (sys, rep) =
        build_bed(a.particles, threads, a.seed).map_err(|e| CliError::failure(e.to_string()))?;
    bed_to_data(&sys)
        .write(&a.out)
        .map_err(|e| CliError::usage(format!("--out {}: cannot write: {e}", a.out.display())))?;
    eprintln!(
        "{} particles settled in {} steps (packed height {:.1} mm, solid fraction {:.3}) -> {}",
        sys.particles.len(),
        rep.steps,
        1e3 * rep.packed_height,
        rep.solid_fraction,
        a.out.display()
    );
    Ok(())
}

/// --threads, default all cores; 0 refused.
fn resolve_threads(threads: Option<usize>) -> Result<usize, CliError> {
    let threads = threads.unwrap_or_else(|| {
        std::thread::available_parallelism()
            .map(|n| n.get())
            .unwrap_or(1)
    });
    if threads == 0 {
        return Err(CliError::usage("--threads 0: must be >= 1"));
    }
    granbub_sim::resources::check_threads("--threads", Some(threads)).map_err(CliError::usage)?;
    Ok(threads)
}

/// Refuses a bed of `n` particles that would not fit in the available memory.
fn check_particles_memory(n: usize) -> CliResult {
    granbub_sim::resources::check_memory(
        n as f64 * granbub_sim::resources::BYTES_PER_BENCH_PARTICLE,
        &format!("--particles {n}"),
        "give fewer particles",
    )
    .map_err(CliError::usage)
}

/// A benchmark system from a LAMMPS/LIGGGHTS data file given by option `flag`.
fn load_bed(
    flag: &str,
    path: &std::path::Path,
    threads: usize,
    tile: usize,
) -> Result<granbub_dem::system::DemSystem, CliError> {
    if path.extension().is_some_and(|e| e == "gz") {
        return Err(CliError::usage(format!(
            "{flag} {}: compressed data files are not read; run `gzip -dk {}` and pass the .data file",
            path.display(),
            path.display()
        )));
    }
    if tile == 0 {
        return Err(CliError::usage(format!(
            "{flag}: a tile count of 0: must be >= 1"
        )));
    }
    let data = LammpsData::read(path)
        .map_err(|e| CliError::usage(format!("{flag} {}: {e}", path.display())))?;
    bed_from_data(&data, threads, tile)
        .map_err(|e| CliError::usage(format!("{flag} {}: {e}", path.display())))
}

fn scaling(a: ScalingArgs) -> CliResult {
    let threads = resolve_threads(a.threads)?;
    if a.turns == 0 {
        return Err(CliError::usage("--turns 0: must be >= 1"));
    }
    if a.block == 0 {
        return Err(CliError::usage("--block 0: must be >= 1"));
    }
    let small = load_bed("--small", &a.small, threads, a.small_tile)?;
    let large = load_bed("--large", &a.large, threads, a.large_tile)?;
    let (ns, nl) = (small.particles.len(), large.particles.len());
    let small_block = ((a.block as f64 * nl as f64 / ns.max(1) as f64).round() as u64).max(1);
    eprintln!(
        "timing {ns} and {nl} particles in {} turns of {small_block} and {} steps...",
        a.turns, a.block
    );
    let mut systems = vec![small, large];
    let r = time_interleaved(&mut systems, a.warm, a.turns, &[small_block, a.block], true)
        .map_err(|e| CliError::failure(e.to_string()))?;
    let growth = 100.0 * (r[0].particle_steps_per_second / r[1].particle_steps_per_second - 1.0);
    if a.json {
        let v = serde_json::json!({
            "small": report_json(&r[0]),
            "large": report_json(&r[1]),
            "turns": a.turns,
            "cost_growth_percent": growth,
        });
        println!("{v}");
    } else {
        for (name, rep) in [("small", &r[0]), ("large", &r[1])] {
            println!(
                "{name:5} {:>8} particles  {:.3e} particle-steps/s  {:.0} bytes/particle",
                rep.particles, rep.particle_steps_per_second, rep.bytes_per_particle
            );
        }
        println!("cost per particle-step grows by {growth:.1} % from small to large");
    }
    Ok(())
}

/// `bench dem --kernels`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
enum Kernels {
    Auto,
    Avx2,
}

fn dem(a: DemBenchArgs) -> CliResult {
    let threads = resolve_threads(a.threads)?;
    granbub_dem::simd::force_baseline(a.kernels == Kernels::Avx2);
    if a.steps == 0 {
        return Err(CliError::usage("--steps 0: must be >= 1"));
    }
    let mut sys = match &a.bed {
        Some(path) => load_bed("--bed", path, threads, a.tile)?,
        None => {
            if a.particles < 10 {
                return Err(CliError::usage(format!(
                    "--particles {}: must be >= 10",
                    a.particles
                )));
            }
            check_particles_memory(a.particles)?;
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

fn report_json(r: &BenchReport) -> serde_json::Value {
    serde_json::json!({
        "particles": r.particles,
        "steps": r.steps,
        "threads": r.threads,
        "wall_seconds": r.wall_seconds,
        "cpu_seconds": r.cpu_seconds,
        "particle_steps_per_cpu_second": r.cpu_seconds.map(|c| r.particles as f64 * r.steps as f64 / c),
        "particle_steps_per_second": r.particle_steps_per_second,
        "neighbours_per_particle": r.neighbours_per_particle,
        "contacts_per_particle": r.contacts_per_particle,
        "bytes_per_particle": r.bytes_per_particle,
        "neighbour_builds": r.neighbour_builds,
        "vibrated": r.vibrated,
        "kernels": granbub_dem::simd::kernel_set(),
    })
}

fn print_report(r: &BenchReport, json: bool) {
    if json {
        println!("{}", report_json(r));
    } else {
        println!("particles                 {}", r.particles);
        println!("steps                     {}", r.steps);
        println!("threads                   {}", r.threads);
        println!("vibrated                  {}", r.vibrated);
        println!(
            "kernels                   {}",
            granbub_dem::simd::kernel_set()
        );
        println!("wall seconds              {:.3}", r.wall_seconds);
        if let Some(c) = r.cpu_seconds {
            println!(
                "cpu seconds               {c:.3} ({:.0} % of threads x wall: the rest waited or was taken by the host)",
                100.0 * c / (r.threads as f64 * r.wall_seconds)
            );
        }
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
