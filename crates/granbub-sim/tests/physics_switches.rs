//! The physics switches of a case file reach the solver: each choice of `gas.drag`,
//! `gas.void_fraction`, `gas.inlet_frame` and `contact.normal_force` gives a measurably different
//! coupled state from the default on the same small bed, and the default choices are bitwise the
//! configuration of a case that does not name them.

use granbub_cfd::coupling::{CfdDem, InletFrame};
use granbub_dem::system::DemSystem;
use granbub_sim::case::Case;
use granbub_sim::prepare;
use granbub_sim::run::{coupling_config, run_dem_config, set_vibration};
use std::sync::OnceLock;

/// A 30 mm x 20 mm bed (about 2 000 bulk particles) of the demo's materials, the gas coupled.
fn tiny(sets: &[&str]) -> Case {
    let mut all: Vec<String> = [
        "geometry.width=0.03",
        "geometry.fill_height=0.02",
        "geometry.freeboard=0.01",
        "cluster.width=0.01",
        "cluster.bottom_offset=0.005",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    all.extend(sets.iter().map(|s| s.to_string()));
    Case::builtin_with("demo", &all).unwrap()
}

/// The default tiny case's prepared bed (settled bulk, cluster inserted), made once.
fn prepared() -> &'static DemSystem {
    static BED: OnceLock<DemSystem> = OnceLock::new();
    BED.get_or_init(|| {
        let cache = std::env::temp_dir().join(format!("granbub-switches-{}", std::process::id()));
        let (sys, _) = prepare::prepare(&tiny(&[]), &cache, Some(1), &mut |_| {}).unwrap();
        let _ = std::fs::remove_dir_all(&cache);
        sys
    })
}

/// The coupled system of `case` on the prepared bed, after `intervals` coupling intervals.
fn coupled(case: &Case, intervals: u64) -> CfdDem {
    let bed = prepared();
    let mut dem = DemSystem::new(
        bed.particles.clone(),
        bed.materials.clone(),
        bed.container.clone(),
        run_dem_config(case, Some(1)),
    )
    .unwrap();
    set_vibration(case, &mut dem);
    let mut c = CfdDem::new(dem, coupling_config(case)).unwrap();
    c.run(intervals * case.gas.dem_steps_per_gas_step).unwrap();
    c
}

fn hashes(c: &CfdDem) -> (u64, u64) {
    (c.dem.state_hash(), c.gas_state_hash())
}

#[test]
fn defaults_are_the_case_without_the_keys() {
    let c = tiny(&[]);
    assert_eq!(c.gas.drag, "koch_hill");
    assert_eq!(c.gas.void_fraction, "divided");
    assert_eq!(c.gas.inlet_frame, "box");
    assert_eq!(c.contact.normal_force, "liggghts");
    let named = tiny(&[
        "gas.drag=koch_hill",
        "gas.void_fraction=divided",
        "gas.inlet_frame=box",
        "contact.normal_force=liggghts",
    ]);
    assert_eq!(c, named);
    // An older case file without the keys reads with the defaults.
    let text = c.to_toml();
    let old: String = text
        .lines()
        .filter(|l| {
            !(l.starts_with("drag")
                || l.starts_with("void_fraction")
                || l.starts_with("inlet_frame"))
        })
        .filter(|l| !(l.starts_with("[contact]") || l.starts_with("normal_force")))
        .map(|l| format!("{l}\n"))
        .collect();
    assert_ne!(old, text);
    assert_eq!(Case::from_toml_str(&old, &[]).unwrap(), c);
}

#[test]
fn drag_law_reaches_the_gas_and_the_particles() {
    let base = coupled(&tiny(&[]), 2);
    let cd = |c: &CfdDem| c.dem.particles.drag_coefficient.iter().sum::<f64>();
    for law in ["di_felice", "beetstra", "gidaspow", "wen_yu"] {
        let case = tiny(&[&format!("gas.drag={law}")]);
        assert_eq!(
            coupling_config(&case).drag.law().name().replace('-', "_"),
            law
        );
        let c = coupled(&case, 2);
        let rel = (cd(&c) - cd(&base)).abs() / cd(&base);
        assert!(rel > 1e-3, "{law}: Σ C_d differs by only {rel:e}");
        assert_ne!(hashes(&c), hashes(&base), "{law}");
    }
}

#[test]
fn void_fraction_scheme_reaches_the_gas() {
    let a = coupled(&tiny(&[]), 1);
    let b = coupled(&tiny(&["gas.void_fraction=centre"]), 1);
    let diff = a
        .fields
        .eps
        .iter()
        .zip(&b.fields.eps)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max);
    assert!(diff > 1e-3, "largest ε difference {diff:e}");
    // Both schemes hold the same solid volume (to the floor's count).
    let solid = |c: &CfdDem| c.fields.eps.iter().map(|e| 1.0 - e).sum::<f64>();
    assert!((solid(&a) - solid(&b)).abs() / solid(&a) < 1e-9);
}

#[test]
fn lab_inlet_blows_u_minus_the_box_velocity() {
    let case = tiny(&["gas.inlet_frame=lab"]);
    assert_eq!(coupling_config(&case).inlet_frame, InletFrame::Lab);
    let c = coupled(&case, 3);
    let a = case.vibration.amplitude * 2.0 * std::f64::consts::PI * case.vibration.frequency;
    let u = case.gas.inlet_velocity;
    // y_box = A sin(2πft): at t = 0 the box moves up at A 2πf, so the inlet blows U − A 2πf.
    assert!((c.inlet_velocity(0.0) - (u - a)).abs() < 1e-12);
    let quarter = 0.25 / case.vibration.frequency;
    assert!((c.inlet_velocity(quarter) - u).abs() < 1e-9);
    assert!((c.inlet_velocity(2.0 * quarter) - (u + a)).abs() < 1e-9);
    // The solver used it: the last gas step's inflow is U − ẏ_box at its mid-time.
    let t_mid = c.time - 0.5 * c.gas_dt();
    let area = c.grid.inlet_area();
    assert!((c.last.gas.inflow / area - c.inlet_velocity(t_mid)).abs() < 1e-12);
    assert!((c.inlet_velocity(t_mid) - u).abs() > 1e-3);
    // In the box frame the inlet is U at every step.
    let b = coupled(&tiny(&[]), 3);
    assert!((b.last.gas.inflow / area - u).abs() < 1e-12);
    assert_ne!(hashes(&c), hashes(&b));
}

#[test]
fn normal_force_mode_reaches_the_dem() {
    let clip = tiny(&["contact.normal_force=clip_attractive"]);
    assert_eq!(
        run_dem_config(&clip, None).normal_mode,
        granbub_dem::contact::NormalForceMode::ClipAttractive
    );
    // The vibrated bed's contacts open and close, and near separation the two laws differ
    // (LIGGGHTS keeps the attractive damping force).
    let a = coupled(&tiny(&[]), 6);
    let b = coupled(&clip, 6);
    assert_ne!(a.dem.state_hash(), b.dem.state_hash());
    // A bed settled with the other law is another bed: another cache key.
    assert_ne!(
        prepare::bulk_cache_key(&tiny(&[])),
        prepare::bulk_cache_key(&clip)
    );
    assert_eq!(
        prepare::bulk_cache_key(&tiny(&[])),
        prepare::bulk_cache_key(&tiny(&["gas.drag=wen_yu"]))
    );
}

#[test]
fn bad_choices_name_the_key_and_the_allowed_values() {
    for (set, allowed) in [
        (
            "gas.drag=koch",
            "koch_hill, di_felice, beetstra, gidaspow, wen_yu",
        ),
        ("gas.void_fraction=center", "divided, centre"),
        ("gas.inlet_frame=moving", "box, lab"),
        ("contact.normal_force=hooke", "liggghts, clip_attractive"),
    ] {
        let e = Case::builtin_with("demo", &[set.to_string()])
            .unwrap_err()
            .0;
        let key = set.split('=').next().unwrap();
        assert!(e.starts_with(key), "{e}");
        assert!(e.contains(allowed), "{e}");
    }
    let e = Case::builtin_with("demo", &["gas.drag=koch".into()])
        .unwrap_err()
        .0;
    assert!(e.contains("did you mean `koch_hill`"), "{e}");
}
