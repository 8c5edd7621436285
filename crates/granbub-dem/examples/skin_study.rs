//! Times the DEM step at several Verlet skins on one settled bed, all in turns in one process
//! (`benchmark::time_interleaved_as_set`), and prints per skin the candidates and contacts per
//! particle, the list builds and the throughput per CPU-second (docs/performance.md, "The
//! neighbour skin").
//!
//! ```sh
//! cargo run --release -p granbub-dem --example skin_study -- BED.data THREADS TURNS STEPS_PER_TURN RESORT_EVERY box|lab|static SKIN_MM...
//! ```
//! e.g. `... bed_20k.data 1 8 250 4 box 0.3 0.15 0.1`: `box` vibrates the bed in the box frame
//! (walls at rest, as the coupled runs), `lab` moves the walls (as the benchmark), `static`
//! does not vibrate.
use granbub_dem::benchmark::{bed_from_data, time_interleaved_as_set};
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
    let blocks = vec![block; skins.len()];
    let reports = time_interleaved_as_set(&mut systems, 300, turns, &blocks).unwrap_or_else(|e| {
        eprintln!("error: the run stopped: {e}");
        std::process::exit(1)
    });
    for (s, r) in skins.iter().zip(&reports) {
        let per_cpu = r
            .cpu_seconds
            .map_or(f64::NAN, |c| r.particles as f64 * r.steps as f64 / c);
        println!(
            "skin {:.3} mm  candidates/particle {:.2}  contacts/particle {:.2}  builds {}  {:.3e} per CPU-second  {:.3e} per wall second",
            s * 1e3,
            r.neighbours_per_particle,
            r.contacts_per_particle,
            r.neighbour_builds,
            per_cpu,
            r.particle_steps_per_second,
        );
    }
}
