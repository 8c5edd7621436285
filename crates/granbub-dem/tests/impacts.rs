//! Single impacts against analytic results (restitution, Hertz contact time).

mod common;
use common::*;
use granbub_dem::particles::Particles;
use granbub_dem::timestep::hertz_contact_time;

fn wall_impact(e: f64, v: f64, dt: f64) -> (f64, u64) {
    let mut p = Particles::new();
    let gap = 1.0005e-6;
    p.push([0.0, R + gap, 0.0], R, RHO, 0, 0);
    p.velocity[0] = [0.0, -v, 0.0];
    let mut sys = system(p, e, 0.15, dt, [-0.01, 0.0, -0.01], [0.01, 0.02, 0.01]);
    let steps = run_impact(&mut sys, 2_000_000);
    (sys.particles.velocity[0][1] / v, steps)
}

fn pair_impact(e: f64, v: f64, dt: f64) -> (f64, u64) {
    let mut p = Particles::new();
    let gap = 1.0005e-6;
    p.push([0.0, 0.0, 0.0], R, RHO, 0, 0);
    p.push([0.0, 2.0 * R + gap, 0.0], R, RHO, 0, 0);
    p.velocity[1] = [0.0, -v, 0.0];
    let mut sys = system(p, e, 0.15, dt, [-0.01, -0.01, -0.01], [0.01, 0.01, 0.01]);
    let steps = run_impact(&mut sys, 2_000_000);
    let id1 = sys.particles.id.iter().position(|&i| i == 1).unwrap();
    let id0 = 1 - id1;
    let vrel = sys.particles.velocity[id1][1] - sys.particles.velocity[id0][1];
    (vrel / v, steps)
}

#[test]
fn restitution_is_e_at_every_speed_wall_and_pair() {
    let dt = 1e-7; // a contact lasts ~2.5e-4 s: > 2000 steps
    for &e in &[0.3, 0.5, 0.9] {
        for &v in &[0.05, 0.1, 0.2, 0.5, 1.0] {
            let (ew, _) = wall_impact(e, v, dt);
            assert!((ew - e).abs() / e < 0.01, "wall e={e} v={v}: measured {ew}");
            let (ep, _) = pair_impact(e, v, dt);
            assert!((ep - e).abs() / e < 0.01, "pair e={e} v={v}: measured {ep}");
        }
    }
}

#[test]
fn contact_time_matches_hertz_for_elastic_impact() {
    let m = RHO * 4.0 / 3.0 * std::f64::consts::PI * R.powi(3);
    let nu: f64 = 0.45;
    let e_star_wall = 5e6 / (2.0 * (1.0 - nu * nu));
    let dt = 1e-7;
    for &v in &[0.05, 0.5, 1.0] {
        let (_, steps) = wall_impact(1.0, v, dt);
        let t = steps as f64 * dt;
        let th = hertz_contact_time(m, R, e_star_wall, v);
        assert!((t - th).abs() / th < 0.03, "wall v={v}: {t} vs Hertz {th}");
        let (_, steps) = pair_impact(1.0, v, dt);
        let t = steps as f64 * dt;
        let th = hertz_contact_time(0.5 * m, 0.5 * R, e_star_wall, v);
        assert!((t - th).abs() / th < 0.03, "pair v={v}: {t} vs Hertz {th}");
    }
}
