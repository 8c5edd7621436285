//! Single impacts, sphere-wall and sphere-sphere, normal and oblique (stick and slide), against
//! LIGGGHTS 3.8.0 `gran model hertz tangential history` on the same inputs (fixtures made by
//! `tests/fixtures/liggghts/run_impacts.py`): rebound velocity, spin and contact time within 1 %.

mod common;
use common::*;
use granbub_dem::particles::Particles;
use serde_json::Value;

/// LIGGGHTS frame (z up) → granbub (y up), a proper rotation: (x, y, z)_L → (x_L, z_L, −y_L).
fn to_granbub(v: &Value) -> [f64; 3] {
    let a: Vec<f64> = v
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    [a[0], a[2], -a[1]]
}

fn norm(a: [f64; 3]) -> f64 {
    (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt()
}

fn rel_err(got: [f64; 3], want: [f64; 3], scale: f64) -> f64 {
    norm([got[0] - want[0], got[1] - want[1], got[2] - want[2]]) / scale
}

#[test]
fn impacts_match_liggghts_within_one_percent() {
    let text = include_str!("fixtures/liggghts/impacts.json");
    let doc: Value = serde_json::from_str(text).unwrap();
    let cases = doc["cases"].as_array().unwrap();
    assert!(cases.len() >= 24, "fixture has {} cases", cases.len());
    let mut worst: (f64, String) = (0.0, String::new());
    for c in cases {
        let name = c["name"].as_str().unwrap();
        let inp = &c["inputs"];
        let (e, mu, dt) = (
            inp["e"].as_f64().unwrap(),
            inp["mu"].as_f64().unwrap(),
            inp["dt"].as_f64().unwrap(),
        );
        let steps = inp["steps"].as_u64().unwrap();
        let mut p = Particles::new();
        for a in c["initial"].as_array().unwrap() {
            let i = p.push(
                to_granbub(&a["x"]),
                a["radius"].as_f64().unwrap(),
                inp["density"].as_f64().unwrap(),
                0,
                0,
            );
            p.velocity[i] = to_granbub(&a["v"]);
            p.omega[i] = to_granbub(&a["omega"]);
            assert!((p.mass[i] - a["mass"].as_f64().unwrap()).abs() < 1e-18);
        }
        let wall = c["kind"].as_str().unwrap() == "wall";
        let (lo, hi) = if wall {
            ([-0.05, 0.0, -0.05], [0.05, 0.05, 0.05])
        } else {
            ([-0.05, -0.05, -0.05], [0.05, 0.05, 0.05])
        };
        let mut sys = system(p, e, mu, dt, lo, hi);
        let mut contact_steps = 0u64;
        for _ in 0..steps {
            sys.step().unwrap();
            if sys
                .particles
                .force
                .iter()
                .any(|f| f.iter().any(|x| *x != 0.0))
            {
                contact_steps += 1;
            }
        }
        let want_steps = c["contact"]["steps"].as_u64().unwrap();
        let err_t = (contact_steps as f64 - want_steps as f64).abs() / want_steps as f64;
        assert!(
            err_t < 0.01,
            "{name}: contact steps {contact_steps} vs LIGGGHTS {want_steps}"
        );
        // velocity scale: the impact speed; spin scale: impact speed / R
        let v0 = norm(to_granbub(
            &c["initial"].as_array().unwrap().last().unwrap()["v"],
        ));
        for f in c["final"].as_array().unwrap() {
            let id = f["id"].as_u64().unwrap() as u32 - 1;
            let i = sys.particles.id.iter().position(|&x| x == id).unwrap();
            let want_v = to_granbub(&f["v"]);
            let want_w = to_granbub(&f["omega"]);
            let got_v = sys.particles.velocity[i];
            let got_w = sys.particles.omega[i];
            // 1 % of the rebound value itself, or of the impact scale where the rebound is ~0
            let sv = norm(want_v).max(0.05 * v0);
            let sw = norm(want_w).max(0.05 * v0 / R);
            let ev = rel_err(got_v, want_v, sv);
            let ew = rel_err(got_w, want_w, sw);
            assert!(
                ev < 0.01,
                "{name} atom {id}: v {got_v:?} vs LIGGGHTS {want_v:?} ({:.3} %)",
                100.0 * ev
            );
            assert!(
                ew < 0.01,
                "{name} atom {id}: omega {got_w:?} vs LIGGGHTS {want_w:?} ({:.3} %)",
                100.0 * ew
            );
            for (x, s) in [(ev, "v"), (ew, "omega"), (err_t, "contact time")] {
                if x > worst.0 {
                    worst = (x, format!("{name} {s}"));
                }
            }
        }
    }
    eprintln!(
        "largest relative difference to LIGGGHTS: {:.2e} ({})",
        worst.0, worst.1
    );
}

#[test]
fn sliding_wall_impact_exceeds_coulomb_bound_like_liggghts() {
    // docs/physics.md §3: e = 0.3, mu = 0.15, v_n = 0.5, v_t = 2 -> v_t after = 1.856 m/s
    // (not 2 - 0.0975)
    let mut p = Particles::new();
    p.push([0.0, R + 1.0005e-6, 0.0], R, RHO, 0, 0);
    p.velocity[0] = [2.0, -0.5, 0.0];
    let mut sys = system(p, 0.3, 0.15, 2e-8, [-0.05, 0.0, -0.05], [0.05, 0.05, 0.05]);
    run_impact(&mut sys, 1_000_000);
    let vt = sys.particles.velocity[0][0];
    assert!((vt - 1.856).abs() < 0.002, "v_t after = {vt}");
}
