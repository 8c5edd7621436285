//! The DEM throughput benchmark bed (`bench/peers/README.md`): the paper's bulk material and
//! size distribution in a box 10 mm deep (W = 60 mm for 20 000 particles, 134 mm for 100 000, i.e.
//! W = 60 mm · sqrt(N/20 000)), open top, settled, then the whole box vibrated at A = 1 mm,
//! f = 10 Hz as moving walls (like LIGGGHTS's `move/mesh wiggle` and LAMMPS's moving region),
//! dt = 0.1/6500 s, skin 0.3 mm, neighbour check every step.

use crate::bed::{insert_lattice, settle, BedSpec, Fill, SettleOptions, SettleReport};
use crate::container::{BoxContainer, Vibration, VibrationFrame};
use crate::distribution::SizeDistribution;
use crate::error::DemError;
use crate::io::lammps_data::LammpsData;
use crate::material::{Material, MaterialTable};
use crate::particles::Particles;
use crate::system::{DemConfig, DemSystem};
use crate::timestep::TimeStep;
use granbub_model::paper;
use std::time::Instant;

/// Benchmark time step: one 10 Hz period is exactly 6500 steps (15.1 % of the smallest T_R).
pub const DT: f64 = 0.1 / 6500.0;
/// Box depth \[m\].
pub const DEPTH: f64 = 0.010;

/// Box width for `n` particles: 60 mm for 20 000, scaled with sqrt(N) (134 mm for 100 000).
pub fn width_for(n: usize) -> f64 {
    0.060 * (n as f64 / 20_000.0).sqrt()
}

fn config(threads: usize) -> DemConfig {
    DemConfig {
        time_step: TimeStep::Fixed(DT),
        skin: crate::neighbour::DEFAULT_SKIN,
        threads: Some(threads),
        ..Default::default()
    }
}

/// The benchmark container for `n` particles: W = [`width_for`]`(n)` (rounded to whole cells of
/// edge `cell` if given, for a gas grid), 10 mm deep, twice the expected bed height plus 20 mm high.
pub fn bed_container(n: usize, cell: Option<f64>) -> BoxContainer {
    let round = |x: f64| match cell {
        Some(h) => (x / h).ceil().max(2.0) * h,
        None => x,
    };
    let w = match cell {
        Some(h) => (width_for(n) / h).round().max(2.0) * h,
        None => width_for(n),
    };
    let est_h =
        1.3 * n as f64 * SizeDistribution::paper(paper::D_B).mean_volume() / (0.6 * w * DEPTH);
    BoxContainer::open_top(w, round(2.0 * est_h + 0.02), DEPTH, 0)
}

/// Builds and settles the benchmark bed of `n` particles (seeded) in [`bed_container`]`(n, None)`.
pub fn build_bed(
    n: usize,
    threads: usize,
    seed: u64,
) -> Result<(DemSystem, SettleReport), DemError> {
    build_bed_in(bed_container(n, None), n, threads, seed)
}

/// Builds and settles the benchmark bed of `n` particles in `container`; the time restarts at 0.
pub fn build_bed_in(
    container: BoxContainer,
    n: usize,
    threads: usize,
    seed: u64,
) -> Result<(DemSystem, SettleReport), DemError> {
    let spec = BedSpec {
        fill: Fill::Count(n),
        distribution: SizeDistribution::paper(paper::D_B),
        density: paper::RHO_B,
        material: 0,
        phase: 0,
        seed,
        initial_speed: 0.05,
    };
    let p = insert_lattice(&spec, &container)?;
    let mats = MaterialTable::new(vec![Material::paper_bulk()])?;
    let mut sys = DemSystem::new(p, mats, container, config(threads))?;
    let rep = settle(&mut sys, &SettleOptions::default())?;
    // like LAMMPS's `reset_timestep 0` after settling: the vibration starts at phase 0
    // (y_box = 0, no jump of the walls)
    sys.step = 0;
    Ok((sys, rep))
}

/// A bed from a LAMMPS/LIGGGHTS data file (the shared benchmark beds): the container is the data
/// box less the margins that `in.settle.lmp` adds (1 mm on the sides, 2 mm below), i.e. the region
/// `block 0 W 0 T 0 zhi` of the peer inputs; LAMMPS z up is our y.
///
/// `tile` > 1 places that many copies of the bed side by side along x (a bed `tile` times wider,
/// for scaling runs: 4 × the 100 000-particle bed = 400 000 particles).
pub fn bed_from_data(
    data: &LammpsData,
    threads: usize,
    tile: usize,
) -> Result<DemSystem, DemError> {
    if tile == 0 {
        return Err(DemError::invalid("tile", 0, "must be >= 1"));
    }
    let lo = [
        data.box_lo[0] + 0.001,
        data.box_lo[1] + 0.002,
        data.box_lo[2] + 0.001,
    ];
    let mut hi = [
        data.box_hi[0] - 0.001,
        data.box_hi[1],
        data.box_hi[2] - 0.001,
    ];
    let w = hi[0] - lo[0];
    hi[0] = lo[0] + tile as f64 * w;
    let mut c = BoxContainer::open_top(hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2], 0);
    c.lo = lo;
    c.hi = hi;
    let mut p = Particles::new();
    let id_stride = data.id.iter().copied().max().unwrap_or(0);
    for t in 0..tile {
        for k in 0..data.len() {
            let mut x = data.position[k];
            x[0] += t as f64 * w;
            let i = p.push(x, 0.5 * data.diameter[k], data.density[k], 0, 0);
            p.id[i] = data.id[k] + t as u32 * id_stride;
            p.velocity[i] = data.velocity[k];
            p.omega[i] = data.omega[k];
        }
    }
    let mats = MaterialTable::new(vec![Material::paper_bulk()])?;
    DemSystem::new(p, mats, c, config(threads))
}

/// The inverse of [`bed_from_data`] (with `tile` = 1): a system's particles and container as a
/// LAMMPS data file, the box widened by the margins the peer inputs expect (1 mm on the sides,
/// 2 mm below), atoms sorted by id (granbub's id + 1: LAMMPS ids start at 1), atom types 1, 2, 3
/// for the size classes d_b, 0.9 d_b and 1.1 d_b of the benchmark bed (the peers give each type
/// its material constants), velocities and spins included. This is how `granbub bench bed`
/// writes the beds that `bench/compare.sh` gives to LIGGGHTS, LAMMPS and `granbub bench dem --bed`.
pub fn bed_to_data(sys: &DemSystem) -> LammpsData {
    let p = &sys.particles;
    let c = &sys.container;
    let mut order: Vec<usize> = (0..p.len()).collect();
    order.sort_by_key(|&i| p.id[i]);
    let d_b = paper::D_B;
    let size_type = |d: f64| {
        if d < 0.95 * d_b {
            2
        } else if d > 1.05 * d_b {
            3
        } else {
            1
        }
    };
    let diameter: Vec<f64> = order.iter().map(|&i| 2.0 * p.radius[i]).collect();
    LammpsData {
        title: "granbub bench bed: settled benchmark bed (LAMMPS data, z up, SI units)".into(),
        n_atom_types: 3,
        box_lo: [c.lo[0] - 0.001, c.lo[1] - 0.002, c.lo[2] - 0.001],
        box_hi: [c.hi[0] + 0.001, c.hi[1], c.hi[2] + 0.001],
        id: order.iter().map(|&i| p.id[i] + 1).collect(),
        atom_type: diameter.iter().map(|&d| size_type(d)).collect(),
        density: order
            .iter()
            .map(|&i| {
                let r = p.radius[i];
                p.mass[i] / (4.0 / 3.0 * std::f64::consts::PI * r * r * r)
            })
            .collect(),
        diameter,
        position: order.iter().map(|&i| p.position[i]).collect(),
        image: vec![[0; 3]; p.len()],
        velocity: order.iter().map(|&i| p.velocity[i]).collect(),
        omega: order.iter().map(|&i| p.omega[i]).collect(),
        has_velocities: true,
    }
}

/// Result of a timed run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BenchReport {
    /// Particles of the bed.
    pub particles: usize,
    /// Timed steps.
    pub steps: u64,
    /// Worker threads.
    pub threads: usize,
    /// Wall-clock time of the timed steps \[s\].
    pub wall_seconds: f64,
    /// CPU time of the process (all threads, user + system) over the timed steps, where
    /// `/proc/self/stat` exists: on a virtual machine whose host takes CPU time away ("steal"),
    /// `cpu_seconds / threads` below `wall_seconds` shows how much.
    pub cpu_seconds: Option<f64>,
    /// Throughput: particles × steps / wall seconds.
    pub particle_steps_per_second: f64,
    /// Mean neighbour-list partners per particle (full count).
    pub neighbours_per_particle: f64,
    /// Mean contacts per particle (full count) at the end.
    pub contacts_per_particle: f64,
    /// Memory per particle \[bytes\] ([`crate::system::DemSystem::bytes_per_particle`]).
    pub bytes_per_particle: f64,
    /// Neighbour-list builds during the timed steps.
    pub neighbour_builds: u64,
    /// Whether the box was vibrated.
    pub vibrated: bool,
}

/// Times `steps` steps after `warm` warm-up steps; `vibrate` moves the walls (lab frame).
pub fn time_steps(
    sys: &mut DemSystem,
    warm: u64,
    steps: u64,
    vibrate: bool,
) -> Result<BenchReport, DemError> {
    set_vibration(sys, vibrate);
    sys.run(warm)?;
    let b0 = sys.neighbours.builds;
    let cpu0 = process_cpu_seconds();
    let t = Instant::now();
    sys.run(steps)?;
    let wall = t.elapsed().as_secs_f64();
    let cpu = cpu0.zip(process_cpu_seconds()).map(|(a, b)| b - a);
    Ok(report(sys, steps, wall, cpu, b0))
}

/// CPU time of this process so far (user + system, all threads) from `/proc/self/stat`, in
/// seconds (Linux reports it in ticks of 1/100 s); `None` elsewhere.
pub fn process_cpu_seconds() -> Option<f64> {
    let stat = std::fs::read_to_string("/proc/self/stat").ok()?;
    // fields after the command name (which may contain spaces) in parentheses
    let rest = &stat[stat.rfind(')')? + 1..];
    let f: Vec<&str> = rest.split_whitespace().collect();
    // utime and stime are fields 14 and 15 of the line, i.e. 12th and 13th after the name
    let ticks: u64 = f.get(11)?.parse::<u64>().ok()? + f.get(12)?.parse::<u64>().ok()?;
    Some(ticks as f64 / 100.0)
}

/// Times several systems in turns: `turns` rounds, in each of which system k runs `blocks[k]`
/// steps, after `warm` warm-up steps each. On a shared machine whose speed drifts by ±10 % within
/// minutes, separate runs cannot resolve a cost difference of that size; systems timed in turns
/// see the same machine, so the ratio of their throughputs is meaningful (best with blocks that
/// take about the same wall time, i.e. inversely proportional to N).
pub fn time_interleaved(
    systems: &mut [DemSystem],
    warm: u64,
    turns: u64,
    blocks: &[u64],
    vibrate: bool,
) -> Result<Vec<BenchReport>, DemError> {
    for sys in systems.iter_mut() {
        set_vibration(sys, vibrate);
    }
    time_interleaved_as_set(systems, warm, turns, blocks)
}

/// [`time_interleaved`] with each system's container as the caller set it (vibration and its
/// frame, e.g. the box frame of the coupled runs).
pub fn time_interleaved_as_set(
    systems: &mut [DemSystem],
    warm: u64,
    turns: u64,
    blocks: &[u64],
) -> Result<Vec<BenchReport>, DemError> {
    assert_eq!(blocks.len(), systems.len(), "one block size per system");
    let mut builds = Vec::with_capacity(systems.len());
    for sys in systems.iter_mut() {
        sys.run(warm)?;
        builds.push(sys.neighbours.builds);
    }
    let mut wall = vec![0.0f64; systems.len()];
    let mut cpu = vec![Some(0.0f64); systems.len()];
    for _ in 0..turns {
        for (((sys, w), c), &k) in systems.iter_mut().zip(&mut wall).zip(&mut cpu).zip(blocks) {
            let c0 = process_cpu_seconds();
            let t = Instant::now();
            sys.run(k)?;
            *w += t.elapsed().as_secs_f64();
            *c = c
                .zip(c0.zip(process_cpu_seconds()))
                .map(|(c, (a, b))| c + b - a);
        }
    }
    Ok(systems
        .iter()
        .zip(wall)
        .zip(cpu)
        .zip(builds)
        .zip(blocks)
        .map(|((((sys, w), c), b0), &k)| report(sys, turns * k, w, c, b0))
        .collect())
}

fn set_vibration(sys: &mut DemSystem, vibrate: bool) {
    if vibrate {
        sys.container.vibration = Some(Vibration::paper());
        sys.container.frame = VibrationFrame::Lab;
    } else {
        sys.container.vibration = None;
    }
}

fn report(
    sys: &DemSystem,
    steps: u64,
    wall: f64,
    cpu: Option<f64>,
    builds_before: u64,
) -> BenchReport {
    let n = sys.particles.len();
    BenchReport {
        particles: n,
        steps,
        threads: sys
            .config
            .threads
            .unwrap_or_else(rayon::current_num_threads),
        wall_seconds: wall,
        cpu_seconds: cpu,
        particle_steps_per_second: n as f64 * steps as f64 / wall,
        neighbours_per_particle: sys.neighbours_per_particle(),
        contacts_per_particle: 2.0 * sys.stats.contacts as f64 / n.max(1) as f64,
        bytes_per_particle: sys.bytes_per_particle(),
        neighbour_builds: sys.neighbours.builds - builds_before,
        vibrated: sys.container.vibration.is_some(),
    }
}
