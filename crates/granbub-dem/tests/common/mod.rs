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
