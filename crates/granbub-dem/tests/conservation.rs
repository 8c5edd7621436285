//! No gravity, no walls in reach, e = 1, μ = 0, 1000 particles: momentum conserved to 1e-12
//! (relative to Σ m|v|), total energy (kinetic + Hertz elastic) drifts less than 1e-3 over 10 000 steps.

mod common;
use common::*;
use granbub_dem::material::PairParams;
use granbub_dem::particles::Particles;
use granbub_dem::system::DemSystem;
use rand::{Rng, SeedableRng};

/// Elastic energy stored in the Hertz contacts: U = (8/15) E* sqrt(R*) δ^{5/2} per contact.
fn elastic_energy(sys: &DemSystem) -> f64 {
    let p = &sys.particles;
    let pp: &PairParams = sys.materials.pair(0, 0);
    let mut u = 0.0;
    for i in 0..p.len() {
        for q in sys.neighbours.row(i) {
            let j = sys.neighbours.j(q);
            let d = [0, 1, 2].map(|k| p.position[i][k] - p.position[j][k]);
            let r = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
            let delta = p.radius[i] + p.radius[j] - r;
            if delta > 0.0 {
                let rs = p.radius[i] * p.radius[j] / (p.radius[i] + p.radius[j]);
                u += 8.0 / 15.0 * pp.e_star * rs.sqrt() * delta.powf(2.5);
            }
        }
    }
    u
}

#[test]
fn momentum_and_energy_conserved_in_elastic_frictionless_gas() {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
    let mut p = Particles::new();
    // 10 x 10 x 10 lattice, spacing 1.25 d, polydisperse, random velocities: many collisions
    let a = 1.25 * 1.276e-3;
    for ix in 0..10 {
        for iy in 0..10 {
            for iz in 0..10 {
                let r = [0.9, 1.0, 1.1][rng.gen_range(0..3)] * R;
                let i = p.push([ix as f64 * a, iy as f64 * a, iz as f64 * a], r, RHO, 0, 0);
                p.velocity[i] = [0, 1, 2].map(|_| rng.gen_range(-0.2..0.2));
                p.omega[i] = [0, 1, 2].map(|_| rng.gen_range(-50.0..50.0));
            }
        }
    }
    let mut sys = system(p, 1.0, 0.0, 1e-6, [-1.0, -1.0, -1.0], [1.0, 1.0, 1.0]);
    sys.setup().unwrap();
    let p0 = sys.particles.momentum();
    let scale: f64 = (0..sys.particles.len())
        .map(|i| {
            let v = sys.particles.velocity[i];
            sys.particles.mass[i] * (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()
        })
        .sum();
    let e0 = sys.particles.kinetic_energy() + elastic_energy(&sys);
    let mut max_contacts = 0;
    for _ in 0..10 {
        sys.run(1000).unwrap();
        max_contacts = max_contacts.max(sys.stats.contacts);
    }
    let p1 = sys.particles.momentum();
    for k in 0..3 {
        assert!(
            (p1[k] - p0[k]).abs() / scale < 1e-12,
            "momentum {k}: {} -> {}",
            p0[k],
            p1[k]
        );
    }
    let e1 = sys.particles.kinetic_energy() + elastic_energy(&sys);
    assert!(((e1 - e0) / e0).abs() < 1e-3, "energy {e0} -> {e1}");
    assert!(
        max_contacts > 10,
        "too few collisions to test anything: {max_contacts}"
    );
    assert!(sys.neighbours.builds > 1, "no neighbour rebuild happened");
}
