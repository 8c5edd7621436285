//! Times the DEM step on a settled bed and prints the throughput and the state hash, for
//! comparing two builds of the engine run in turns (the state hash says whether they give the
//! same bits).
//!
//! ```sh
//! cargo run --release -p granbub-dem --example step_rate -- BED.data STEPS THREADS
//! ```
use granbub_dem::benchmark::{bed_from_data, time_steps};
use granbub_dem::io::lammps_data::LammpsData;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    if args.len() != 4 {
        eprintln!("usage: step_rate BED.data STEPS THREADS");
        std::process::exit(2);
    }
    let steps: u64 = args[2].parse().expect("STEPS: a whole number");
    let threads: usize = args[3].parse().expect("THREADS: a whole number");
    let data = LammpsData::read(&args[1]).expect("BED.data: a LAMMPS data file");
    let mut sys = bed_from_data(&data, threads, 1).expect("a valid bed");
    let r = time_steps(&mut sys, 300, steps, true).expect("the run");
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
