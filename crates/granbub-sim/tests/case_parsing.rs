//! Case files: built-in cases round-trip; unknown keys, out-of-range values and `--set` type
//! errors name the key path.

use granbub_sim::case::{Case, BUILTIN};

fn err(text: &str, sets: &[&str]) -> String {
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    Case::from_toml_str(text, &sets).unwrap_err().to_string()
}

#[test]
fn builtin_cases_round_trip() {
    for name in BUILTIN {
        let c = Case::builtin_with(name, &[]).unwrap();
        let text = c.to_toml();
        let back = Case::from_toml_str(&text, &[]).unwrap();
        assert_eq!(back, c, "{name}:\n{text}");
        assert_eq!(back.to_toml(), text);
    }
}

#[test]
fn paper_defaults_are_the_papers() {
    let c = Case::paper();
    let d = c.derived();
    assert_eq!(c.geometry.width, 0.2);
    assert_eq!(c.geometry.fill_height, 0.25);
    assert_eq!(c.gas.inlet_velocity, 1.13);
    assert!((d.w_star - 0.15).abs() < 1e-12);
    assert!((d.d_star - 1.45 / 1.16).abs() < 1e-12);
    assert!((d.drho_star - 0.5).abs() < 1e-3);
    assert!((d.gamma - 0.4025).abs() < 1e-3, "{}", d.gamma);
    assert!((d.re_b_model - 88.75).abs() < 0.01);
    assert!((d.ar_b_model - 3.402e5).abs() / 3.402e5 < 1e-3);
    // ~3.7e5 particles at paper scale (docs/physics.md §1).
    assert!(
        d.particles > 330_000 && d.particles < 400_000,
        "{}",
        d.particles
    );
    // the paper gives no time step; 0.2 T_R is the largest that holds the four-seed rule
    // (docs/timestep.md, section 2)
    assert!((d.dt_over_rayleigh - 0.2).abs() < 1e-12);
    assert_eq!(d.cells_xyz, [40, 60, 2]);
}

#[test]
fn partial_file_merges_over_base() {
    let c = Case::from_toml_str("[cluster]\nd_star = 2\ndrho_star = 0.9\n", &[]).unwrap();
    assert_eq!(c.cluster.d_star, Some(2.0));
    assert_eq!(c.cluster.diameter, None, "d_star replaces diameter");
    assert_eq!(c.cluster.density, None);
    assert_eq!(c.geometry.width, 0.2);
    let d = Case::from_toml_str("base = \"demo\"\nname = \"mine\"\n", &[]).unwrap();
    assert_eq!(d.geometry.width, Case::demo().geometry.width);
    assert_eq!(d.name, "mine");
}

#[test]
fn unknown_keys_name_path_and_nearest() {
    let e = err("[cluster]\nd_sta = 2\n", &[]);
    assert!(
        e.contains("cluster.d_sta") && e.contains("did you mean `d_star`"),
        "{e}"
    );
    let e = err("[geometri]\nwidth = 0.1\n", &[]);
    assert!(e.contains("geometri") && e.contains("`geometry`"), "{e}");
    let e = err("", &["gas.inlet_velocty=1.2"]);
    assert!(
        e.contains("gas.inlet_velocty") && e.contains("`inlet_velocity`"),
        "{e}"
    );
}

#[test]
fn out_of_range_values_name_path_value_and_range() {
    let e = err("[cluster]\nd_star = -1\n", &[]);
    assert_eq!(e, "cluster.d_star = -1: must be > 0");
    let e = err("", &["material.poisson_ratio=0.7"]);
    assert_eq!(e, "material.poisson_ratio = 0.7: must be in (-1, 0.5)");
    let e = err("", &["time.rayleigh_fraction=0.5"]);
    assert!(
        e.starts_with("time.rayleigh_fraction = 0.5: must be in (0, 0.3]"),
        "{e}"
    );
    let e = err("", &["time.dt=1e-3"]);
    assert!(e.starts_with("time.dt = 0.001: must be <= 0.3 T_R"), "{e}");
    let e = err("", &["geometry.width=0.203"]);
    assert!(
        e.contains("geometry.width = 0.203") && e.contains("gas cells"),
        "{e}"
    );
    let e = err("", &["cluster.width=0.3"]);
    assert!(
        e.contains("cluster.width = 0.3: must be < geometry.width"),
        "{e}"
    );
}

#[test]
fn set_overrides_and_type_errors() {
    let sets = [
        "cluster.d_star=2".to_string(),
        "cluster.drho_star=0.9".to_string(),
    ];
    let c = Case::builtin_with("paper", &sets).unwrap();
    assert!((c.d_star() - 2.0).abs() < 1e-12 && (c.drho_star() - 0.9).abs() < 1e-12);
    let c = Case::builtin_with("demo", &["seed=7".into(), "gas.enabled=false".into()]).unwrap();
    assert_eq!(c.seed, 7);
    assert!(!c.gas.enabled);
    let e = err("", &["cluster.d_star=abc"]);
    assert!(
        e.contains("cluster.d_star") && e.contains("expected a number, got a string"),
        "{e}"
    );
    let e = err("", &["seed=1.5"]);
    assert!(
        e.contains("seed") && e.contains("expected an integer"),
        "{e}"
    );
    let e = err("", &["gas.enabled=1"]);
    assert!(
        e.contains("gas.enabled") && e.contains("expected true or false"),
        "{e}"
    );
    let e = err("", &["cluster"]);
    assert!(e.contains("expected key=value"), "{e}");
    let e = err("", &["cluster=1"]);
    assert!(e.contains("is a table"), "{e}");
    let e = Case::builtin_with("papr", &[]).unwrap_err().to_string();
    assert!(e.contains("did you mean `paper`"), "{e}");
}

#[test]
fn syntax_errors_are_one_line() {
    let e = err("[cluster\nd_star = 2\n", &[]);
    assert!(e.starts_with("case file:") && !e.contains('\n'), "{e}");
}

#[test]
fn key_path_errors_name_the_path_in_set_and_in_sweep_keys() {
    use granbub_sim::case::check_key;
    let set = |s: &str| {
        Case::builtin_with("paper", &[s.to_string()])
            .unwrap_err()
            .to_string()
    };
    let e = set("cluster=1");
    assert!(
        e.contains("--set cluster: `cluster` is a table; set one of its keys, e.g. cluster."),
        "{e}"
    );
    let e = set("seed.x=1");
    assert!(
        e.contains("--set seed.x: `seed` is a value, not a table"),
        "{e}"
    );
    let e = set("clustr.d_star=1");
    assert!(
        e.contains(
            "--set clustr.d_star: unknown key `clustr` (did you mean `cluster`?); valid keys: "
        ),
        "{e}"
    );
    let e = check_key("cluster").unwrap_err().to_string();
    assert_eq!(e, "cluster: is a table of the case; give one of its keys");
    let e = check_key("seed.x").unwrap_err().to_string();
    assert_eq!(e, "seed.x: `seed` is a value, not a table");
    let e = check_key("cluster.dstar").unwrap_err().to_string();
    assert!(
        e.starts_with("cluster.dstar: unknown case key `cluster.dstar`")
            && e.contains("valid keys in cluster: "),
        "{e}"
    );
    assert!(check_key("cluster.d_star").is_ok() && check_key("output.gas_window_end").is_ok());
}

#[test]
fn a_dotted_key_is_read_from_the_case() {
    let text = "base = \"paper\"\nseed = 3\n[time]\nrayleigh_fraction = 0.25\nend_time = 1.0\n[gas]\ndrag = \"koch_hill\"\n";
    let case = Case::from_toml_str(text, &[]).unwrap();
    assert_eq!(case.value_text("time.rayleigh_fraction").unwrap(), "0.25");
    assert_eq!(case.value_text("seed").unwrap(), "3");
    assert_eq!(case.value_text("gas.drag").unwrap(), "koch_hill");
    // an absent optional key, a key under a value and a table are errors naming the path
    let e = case.value_text("time.dt").unwrap_err().to_string();
    assert!(e.starts_with("time.dt: unknown case key `time.dt`"), "{e}");
    let e = case.value_text("seed.x").unwrap_err().to_string();
    assert!(e.contains("`seed` is a value, not a table"), "{e}");
    let e = case.value_text("time").unwrap_err().to_string();
    assert!(e.contains("is a table of the case"), "{e}");
}

#[test]
fn the_neighbour_skin_is_a_setting_written_only_when_not_the_default() {
    use granbub_sim::run::run_dem_config;
    let paper = Case::paper();
    assert_eq!(paper.neighbour.skin, granbub_dem::neighbour::DEFAULT_SKIN);
    assert!(
        !paper.to_toml().contains("[neighbour]"),
        "default not written"
    );
    assert_eq!(run_dem_config(&paper, Some(1)).skin, paper.neighbour.skin);
    let c = Case::from_toml_str("[neighbour]\nskin = 0.1e-3\n", &[]).unwrap();
    assert_eq!(c.neighbour.skin, 0.1e-3);
    assert_eq!(run_dem_config(&c, Some(1)).skin, 0.1e-3);
    let text = c.to_toml();
    assert!(text.contains("[neighbour]"), "{text}");
    assert_eq!(Case::from_toml_str(&text, &[]).unwrap(), c);
    let set = Case::from_toml_str("", &["neighbour.skin=2e-4".to_string()]).unwrap();
    assert_eq!(set.neighbour.skin, 2e-4);
    let e = err("", &["neighbour.skin=0"]);
    assert!(
        e.starts_with("neighbour.skin = 0: must be in (0, bulk.diameter = 0.00116 m]"),
        "{e}"
    );
    let e = err("", &["neighbour.skin=0.002"]);
    assert!(e.starts_with("neighbour.skin = 0.002: must be in"), "{e}");
    let e = err("[neighbour]\nskn = 1e-4\n", &[]);
    assert!(e.contains("neighbour.skn") && e.contains("skin"), "{e}");
}

#[test]
fn cluster_minimum_fluidization_follows_the_cluster_particles() {
    // a cluster of the bulk's own particles has the bulk's U_mf; smaller or lighter ones less
    let same = Case::builtin_with(
        "paper",
        &["cluster.d_star=1".into(), "cluster.drho_star=1".into()],
    )
    .unwrap();
    for eps in [0.38, 0.4, 0.45] {
        let (c, b) = (same.u_mf_cluster_drag(eps), same.u_mf_drag(eps));
        assert!((c / b - 1.0).abs() < 1e-9, "{eps}: {c} vs {b}");
    }
    let small = Case::builtin_with(
        "paper",
        &[
            "cluster.d_star=0.75".into(),
            "cluster.drho_star=1.15".into(),
        ],
    )
    .unwrap();
    let light = Case::builtin_with(
        "paper",
        &["cluster.d_star=1".into(), "cluster.drho_star=0.5".into()],
    )
    .unwrap();
    let b = same.u_mf_drag(0.4);
    assert!(small.u_mf_cluster_drag(0.4) < b && light.u_mf_cluster_drag(0.4) < b);
    // a looser packing needs more gas
    assert!(small.u_mf_cluster_drag(0.42) > small.u_mf_cluster_drag(0.4));
    // the fluidization number: U U_c* / U_mf,c
    let n = granbub_sim::output::cluster_fluidization_number(&small, Some(0.9), Some(0.4)).unwrap();
    let want = small.gas.inlet_velocity * 0.9 / small.u_mf_cluster_drag(0.4);
    assert_eq!(n, want);
    assert!(granbub_sim::output::cluster_fluidization_number(&small, None, Some(0.4)).is_none());
    assert!(
        granbub_sim::output::cluster_fluidization_number(&small, Some(0.9), Some(1.0)).is_none()
    );
}
