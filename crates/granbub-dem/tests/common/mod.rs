//! Shared set-ups for the DEM physics tests.
#![allow(dead_code)]

use granbub_dem::container::BoxContainer;
use granbub_dem::material::{Material, MaterialTable};
use granbub_dem::particles::Particles;
use granbub_dem::system::{DemConfig, DemSystem};
use granbub_dem::timestep::TimeStep;

pub const R: f64 = 0.58e-3;
pub const RHO: f64 = 6000.0;

pub fn material(e: f64, mu: f64) -> Material {
    Material {
        youngs_modulus: 5e6,
        poisson_ratio: 0.45,
        restitution: e,
        friction: mu,
        density: RHO,
    }
}

/// A system without gravity at fixed dt; the box is large (walls far away) unless the sphere starts
/// near the bottom.
pub fn system(p: Particles, e: f64, mu: f64, dt: f64, lo: [f64; 3], hi: [f64; 3]) -> DemSystem {
    let mats = MaterialTable::new(vec![material(e, mu)]).unwrap();
    let mut c = BoxContainer::open_top(1.0, 1.0, 1.0, 0);
    c.lo = lo;
    c.hi = hi;
    let cfg = DemConfig {
        gravity: [0.0; 3],
        time_step: TimeStep::Fixed(dt),
        threads: Some(1),
        ..Default::default()
    };
    DemSystem::new(p, mats, c, cfg).unwrap()
}

/// Runs until the contact has begun and ended; returns the number of steps whose force evaluation was
/// nonzero (LIGGGHTS's contact-duration definition).
pub fn run_impact(sys: &mut DemSystem, max_steps: u64) -> u64 {
    let mut in_contact = 0;
    let mut started = false;
    for _ in 0..max_steps {
        sys.step().unwrap();
        let f = sys
            .particles
            .force
            .iter()
            .any(|f| f.iter().any(|x| *x != 0.0));
        if f {
            in_contact += 1;
            started = true;
        } else if started {
            return in_contact;
        }
    }
    panic!("impact did not end within {max_steps} steps");
}

/// A settling, vibrated, polydisperse bed of `n` paper particles in a 20 x 8 mm box (lattice
/// insertion with random velocities, re-sorted every 2 list builds).
pub fn vibrated_bed(n: usize, seed: u64, threads: usize) -> DemSystem {
    use granbub_dem::bed::{insert_lattice, BedSpec, Fill};
    use granbub_dem::container::Vibration;
    use granbub_dem::distribution::SizeDistribution;
    let mut c = BoxContainer::open_top(0.02, 0.05, 0.008, 0);
    c.vibration = Some(Vibration::paper());
    let spec = BedSpec {
        fill: Fill::Count(n),
        distribution: SizeDistribution::paper(1.16e-3),
        density: RHO,
        material: 0,
        phase: 0,
        seed,
        initial_speed: 0.05,
    };
    let p = insert_lattice(&spec, &c).unwrap();
    let cfg = DemConfig {
        threads: Some(threads),
        resort_every: 2,
        ..Default::default()
    };
    DemSystem::new(
        p,
        MaterialTable::new(vec![Material::paper_bulk()]).unwrap(),
        c,
        cfg,
    )
    .unwrap()
}
