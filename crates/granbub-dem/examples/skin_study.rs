//! Times the DEM step at several Verlet skins on one settled bed, all in turns in one process
//! (as `benchmark::time_interleaved`), and prints per skin the candidates and contacts per
//! particle, the list builds and the throughput per CPU-second (docs/performance.md, "The
//! neighbour skin").
//!
//! ```sh
//! cargo run --release -p granbub-dem --example skin_study -- BED.data THREADS TURNS STEPS_PER_TURN RESORT_EVERY box|lab|static SKIN_MM...
//! ```
//! e.g. `... bed_20k.data 1 8 250 4 box 0.3 0.15 0.1`: `box` vibrates the bed in the box frame
//! (walls at rest, as the coupled runs), `lab` moves the walls (as the benchmark), `static`
//! does not vibrate.
use granbub_dem::benchmark::{bed_from_data, process_cpu_seconds};
use granbub_dem::container::{Vibration, VibrationFrame};
use granbub_dem::io::lammps_data::LammpsData;
use granbub_dem::neighbour::NeighbourList;

const USAGE: &str =
    "skin_study BED.data THREADS TURNS STEPS_PER_TURN RESORT_EVERY box|lab|static SKIN_MM...";

/// Bad input: one line naming the argument, exit code 2.
fn usage(msg: &str) -> ! {
    eprintln!("error: {msg} (usage: {USAGE})");
    std::process::exit(2)
}

fn number<T: std::str::FromStr>(name: &str, s: &str) -> T {
    s.parse()
        .unwrap_or_else(|_| usage(&format!("{name} '{s}': not a number of the right kind")))
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    if args.len() < 8 {
        usage("expected at least seven arguments");
    }
    let data =
        LammpsData::read(&args[1]).unwrap_or_else(|e| usage(&format!("BED.data {}: {e}", args[1])));
    let threads: usize = number("THREADS", &args[2]);
    let turns: u64 = number("TURNS", &args[3]);
    let block: u64 = number("STEPS_PER_TURN", &args[4]);
    let resort: u64 = number("RESORT_EVERY", &args[5]);
    let frame = match args[6].as_str() {
        "box" => Some(VibrationFrame::Box),
        "lab" => Some(VibrationFrame::Lab),
        "static" => None,
        other => usage(&format!("frame '{other}': box, lab or static")),
    };
    let skins: Vec<f64> = args[7..]
        .iter()
        .map(|s| {
            let mm: f64 = number("SKIN_MM", s);
            if !(mm > 0.0 && mm.is_finite()) {
                usage(&format!("SKIN_MM '{s}': must be > 0"));
            }
            mm * 1e-3
        })
        .collect();
    let mut systems = Vec::new();
    for &s in &skins {
        let mut sys = bed_from_data(&data, threads, 1)
            .unwrap_or_else(|e| usage(&format!("BED.data {}: {e}", args[1])));
        sys.neighbours = NeighbourList::new(s);
        sys.config.skin = s;
        sys.config.resort_every = resort;
        sys.container.vibration = frame.map(|_| Vibration::paper());
        sys.container.frame = frame.unwrap_or_default();
        systems.push(sys);
    }
    let stopped = |e: granbub_dem::error::DemError| -> ! {
        eprintln!("error: the run stopped: {e}");
        std::process::exit(1)
    };
    for sys in systems.iter_mut() {
        sys.run(300).unwrap_or_else(|e| stopped(e));
    }
    let builds0: Vec<u64> = systems.iter().map(|s| s.neighbours.builds).collect();
    let mut cpu = vec![0.0; systems.len()];
    let mut wall = vec![0.0; systems.len()];
    for _ in 0..turns {
        for (k, sys) in systems.iter_mut().enumerate() {
            let c0 = process_cpu_seconds().unwrap_or(f64::NAN);
            let t0 = std::time::Instant::now();
            sys.run(block).unwrap_or_else(|e| stopped(e));
            wall[k] += t0.elapsed().as_secs_f64();
            cpu[k] += process_cpu_seconds().unwrap_or(f64::NAN) - c0;
        }
    }
    for (k, (s, sys)) in skins.iter().zip(&systems).enumerate() {
        let work = sys.particles.len() as f64 * (turns * block) as f64;
        println!(
            "skin {:.3} mm  candidates/particle {:.2}  contacts/particle {:.2}  builds {}  {:.3e} per CPU-second  {:.3e} per wall second",
            s * 1e3,
            sys.neighbours_per_particle(),
            2.0 * sys.stats.contacts as f64 / sys.particles.len() as f64,
            sys.neighbours.builds - builds0[k],
            work / cpu[k],
            work / wall[k],
        );
    }
}
