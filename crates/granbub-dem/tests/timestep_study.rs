//! The time step against single impacts: restitution and contact duration at dt = f · T_R, the
//! Rayleigh time of the impacting sphere, for the fractions a case can choose
//! (`time.rayleigh_fraction`), at the impact speeds of the vibrated, aerated bed.

mod common;
use common::*;
use granbub_dem::particles::Particles;
use granbub_dem::timestep::{hertz_contact_time, rayleigh_time};

/// The fractions of the time-step study (docs/timestep.md).
const FRACTIONS: [f64; 5] = [0.1, 0.15, 0.2, 0.25, 0.3];
/// Impact speeds [m/s]: from creeping contacts to the box speed A ω = 63 mm/s and above.
const SPEEDS: [f64; 4] = [0.01, 0.03, 0.1, 0.3];
/// The paper's restitution (section 2).
const E: f64 = granbub_model::paper::RESTITUTION;

fn impact(e: f64, v: f64, dt: f64, pair: bool) -> (f64, f64) {
    let mut p = Particles::new();
    let gap = 1.0005e-6;
    let lo = [-0.01, if pair { -0.01 } else { 0.0 }, -0.01];
    if pair {
        p.push([0.0, 0.0, 0.0], R, RHO, 0, 0);
        p.push([0.0, 2.0 * R + gap, 0.0], R, RHO, 0, 0);
        p.velocity[1] = [0.0, -v, 0.0];
    } else {
        p.push([0.0, R + gap, 0.0], R, RHO, 0, 0);
        p.velocity[0] = [0.0, -v, 0.0];
    }
    let mut sys = system(p, e, 0.5, dt, lo, [0.01, 0.02, 0.01]);
    let steps = run_impact(&mut sys, 10_000_000);
    let vel = &sys.particles.velocity;
    let e_measured = if pair {
        let i1 = sys.particles.id.iter().position(|&i| i == 1).unwrap();
        (vel[i1][1] - vel[1 - i1][1]) / v
    } else {
        vel[0][1] / v
    };
    (e_measured, steps as f64 * dt)
}

/// One row of the study at dt = f · T_R, over the speeds and over wall and pair impacts.
#[derive(Debug, Clone, Copy)]
struct Row {
    f: f64,
    /// Largest and mean |e_measured − e| / e.
    e_max: f64,
    e_mean: f64,
    /// Fewest steps of an elastic contact (the fastest impact, a pair).
    steps_min: f64,
    /// Largest |t_c − t_Hertz| / t_Hertz of the elastic contact time counted in whole steps.
    t_c_max: f64,
}

fn study(f: f64) -> Row {
    let t_r = rayleigh_time(R, &material(E, 0.5));
    let m = RHO * 4.0 / 3.0 * std::f64::consts::PI * R.powi(3);
    let e_star = 5e6 / (2.0 * (1.0 - 0.45f64 * 0.45));
    let mut row = Row {
        f,
        e_max: 0.0,
        e_mean: 0.0,
        steps_min: f64::INFINITY,
        t_c_max: 0.0,
    };
    let mut n = 0.0;
    for &v in &SPEEDS {
        for pair in [false, true] {
            let (e_m, _) = impact(E, v, f * t_r, pair);
            let (_, t_c) = impact(1.0, v, f * t_r, pair);
            let (ms, rs) = if pair { (0.5 * m, 0.5 * R) } else { (m, R) };
            let t_h = hertz_contact_time(ms, rs, e_star, v);
            println!(
                "f = {f:.2}  v = {v:.2} m/s  {}: e = {e_m:.4} (set {E}), elastic contact {:.0} steps, t_c/t_Hertz = {:.4}",
                if pair { "pair" } else { "wall" },
                t_c / (f * t_r),
                t_c / t_h
            );
            let de = (e_m - E).abs() / E;
            row.e_max = row.e_max.max(de);
            row.e_mean += de;
            n += 1.0;
            row.steps_min = row.steps_min.min((t_c / (f * t_r)).round());
            row.t_c_max = row.t_c_max.max((t_c - t_h).abs() / t_h);
        }
    }
    row.e_mean /= n;
    row
}

#[test]
fn restitution_and_contact_time_hold_at_the_studied_time_steps() {
    let rows: Vec<Row> = FRACTIONS.iter().map(|&f| study(f)).collect();
    println!("| dt / T_R | max abs(de)/e | mean abs(de)/e | fewest steps per contact | max abs(dt_c)/t_c |");
    for r in &rows {
        println!(
            "| {:.2} | {:.3} | {:.3} | {:.0} | {:.3} |",
            r.f, r.e_max, r.e_mean, r.steps_min, r.t_c_max
        );
    }
    // the default, 0.15 T_R: e within 5 % (the measured 4.1 %, always below the set value: the
    // damping force of the step that ends the contact; at 0.25-0.3 T_R fast pairs overshoot)
    // and 15 steps in the fastest contact
    let d = rows[1];
    assert!(d.e_max < 0.05 && d.steps_min >= 15.0, "{d:?}");
    // 0.1 T_R halves the error; 0.3 T_R is the worst: the study resolves the step
    assert!(
        rows[0].e_max < 0.03 && rows[4].e_max > rows[0].e_max + 0.02,
        "{rows:?}"
    );
    assert!(rows[4].steps_min < rows[0].steps_min / 2.0, "{rows:?}");
}
