//! Times the DEM step on a settled bed and prints the throughput and the state hash, for
//! comparing two builds of the engine run in turns (the state hash says whether they give the
//! same bits).
//!
//! ```sh
//! cargo run --release -p granbub-dem --example step_rate -- BED.data STEPS THREADS
//! ```
use granbub_dem::benchmark::{bed_from_data, time_steps};
use granbub_dem::io::lammps_data::LammpsData;

/// Bad input: one line naming the argument, exit code 2.
fn usage(msg: &str) -> ! {
    eprintln!("error: {msg} (usage: step_rate BED.data STEPS THREADS)");
    std::process::exit(2)
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    if args.len() != 4 {
        usage("expected three arguments");
    }
    let steps: u64 = args[2]
        .parse()
        .unwrap_or_else(|_| usage(&format!("STEPS '{}': a whole number", args[2])));
    let threads: usize = args[3]
        .parse()
        .unwrap_or_else(|_| usage(&format!("THREADS '{}': a whole number", args[3])));
    let data =
        LammpsData::read(&args[1]).unwrap_or_else(|e| usage(&format!("BED.data {}: {e}", args[1])));
    let mut sys = bed_from_data(&data, threads, 1)
        .unwrap_or_else(|e| usage(&format!("BED.data {}: {e}", args[1])));
    let r = time_steps(&mut sys, 300, steps, true).unwrap_or_else(|e| {
        eprintln!("error: the run stopped: {e}");
        std::process::exit(1)
    });
    let per_cpu = r
        .cpu_seconds
        .map_or(f64::NAN, |c| r.particles as f64 * r.steps as f64 / c);
    println!(
        "{:.4e} particle-steps/s  {:.3} s  {:.4e} per CPU-second  hash {:016x}",
        r.particle_steps_per_second,
        r.wall_seconds,
        per_cpu,
        sys.state_hash()
    );
}
