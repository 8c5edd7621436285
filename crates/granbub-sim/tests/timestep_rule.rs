//! The time-step rule (`granbub_sim::compare::time_step_rule`, docs/timestep.md section 2): on
//! synthetic studies whose answer is known, and on the shipped four-seed study, where the default
//! time step must hold it.

use granbub_sim::case::Case;
use granbub_sim::compare::{study_runs, time_step_rule, ComparedRun};
use std::path::PathBuf;

fn run(regime: &str, v: [f64; 4]) -> ComparedRun {
    ComparedRun {
        dir: PathBuf::new(),
        label: String::new(),
        d_star: 1.75,
        drho_star: 0.5,
        w_star: 0.33,
        regime: regime.into(),
        confidence: "high".into(),
        end_time: 1.0,
        rise_w_c: 1.0,
        rise_speed_w_c_per_s: Some(v[0]),
        u_c_star_line: Some(v[1]),
        eps_bulk: Some(v[2]),
        eps_cluster: Some(v[3]),
        dt: 1e-5,
        steps: 1,
        wall_seconds: 1.0,
        frames: Vec::new(),
        w_c: 0.02,
    }
}

/// Four seeds at the reference with a known spread; a fraction whose mean moves by half a
/// standard deviation holds, one that moves by two fails on that quantity only, one with a
/// seed's regime changed fails, and a seed without a reference run is an error.
#[test]
fn the_rule_passes_noise_and_catches_a_shift() {
    let base = [0.9, 1.2, 0.41, 0.41];
    let noise = [-1.5, -0.5, 0.5, 1.5]; // sample standard deviation sqrt(5/3)
    let s = 1.0 / (5.0f64 / 3.0).sqrt();
    let study = |shift: [f64; 4], regime_of_seed_3: &str| {
        let mut v = Vec::new();
        for (k, n) in noise.iter().enumerate() {
            let seed = k as u64 + 1;
            let at = |sh: f64, q: usize| base[q] + 0.01 * (n * s + sh);
            v.push((
                0.1,
                seed,
                run("rising_bubble", [0, 1, 2, 3].map(|q| at(0.0, q))),
            ));
            let r = if seed == 3 {
                regime_of_seed_3
            } else {
                "rising_bubble"
            };
            v.push((0.2, seed, run(r, [0, 1, 2, 3].map(|q| at(shift[q], q)))));
        }
        v
    };
    let rows = time_step_rule(&study([0.5, -0.5, 0.5, 0.0], "rising_bubble"), 0.1).unwrap();
    assert_eq!(rows.len(), 2);
    assert!(rows[0].holds() && rows[0].ratio == [0.0; 4]);
    assert!(rows[1].holds(), "{:?}", rows[1]);
    assert!((rows[1].ratio[0] - 0.5).abs() < 1e-9, "{:?}", rows[1]);
    let rows = time_step_rule(&study([0.0, 2.0, 0.0, 0.0], "rising_bubble"), 0.1).unwrap();
    assert!(!rows[1].holds() && rows[1].ratio[1] > 1.9 && rows[1].ratio[0] < 1e-9);
    let rows = time_step_rule(&study([0.0; 4], "disintegrating_bubble"), 0.1).unwrap();
    assert!(!rows[1].regimes_agree && !rows[1].holds());
    let mut v = study([0.0; 4], "rising_bubble");
    v.retain(|r| !(r.0 == 0.1 && r.1 == 4));
    assert!(time_step_rule(&v, 0.1).unwrap_err().contains("seed 4"));
    v.retain(|r| r.0 != 0.1 || r.1 == 1);
    assert!(time_step_rule(&v, 0.1).is_err());
}

/// The shipped study (docs/data/dt-study-seeds: the demo's rising bubble and sinking droplet at
/// 0.1-0.25 T_R, four seeds each): the default `time.rayleigh_fraction` holds the rule for both.
#[test]
fn the_default_time_step_holds_the_shipped_study() {
    let dir = PathBuf::from(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../docs/data/dt-study-seeds"
    ));
    let runs = study_runs(&dir).unwrap();
    assert_eq!(
        runs.len(),
        32,
        "two clusters x four time steps x four seeds"
    );
    let default = Case::builtin("demo")
        .unwrap()
        .time
        .rayleigh_fraction
        .unwrap();
    for (d, rho) in [(1.75, 0.5), (1.25, 1.75)] {
        let these: Vec<_> = runs
            .iter()
            .filter(|r| (r.2.d_star - d).abs() < 1e-9 && (r.2.drho_star - rho).abs() < 1e-6)
            .cloned()
            .collect();
        assert_eq!(these.len(), 16, "({d}, {rho})");
        let rule = time_step_rule(&these, 0.1).unwrap();
        let at = rule
            .iter()
            .find(|r| (r.fraction - default).abs() < 1e-9)
            .unwrap_or_else(|| panic!("the study has no run at the default {default}"));
        assert_eq!(at.seeds, vec![1, 2, 3, 4]);
        assert!(at.holds(), "({d}, {rho}) at the default {default}: {at:?}");
    }
}
