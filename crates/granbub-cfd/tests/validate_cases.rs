//! Every `granbub validate` case at test size must pass, with the documented JSON keys.

use granbub_cfd::validate::{run_case, Size, CASES};

fn run(name: &str) -> Vec<serde_json::Value> {
    let reports = run_case(name, Size::Test).unwrap();
    let mut out = Vec::new();
    for r in &reports {
        for c in &r.checks {
            println!(
                "{} | {}: measured {:.6e}, expected {:.6e}, tolerance {:.3e} -> {}",
                r.name, c.what, c.measured, c.expected, c.tolerance, c.pass
            );
        }
        assert!(!r.checks.is_empty());
        assert!(r.passed(), "{} failed: {:#?}", r.name, r.checks);
        out.push(r.to_json());
    }
    out
}

#[test]
fn packed_bed() {
    let v = run("packed-bed");
    assert_eq!(v[0]["random"].as_array().unwrap().len(), 3);
    assert!((v[0]["plateau_eps_0_4"].as_f64().unwrap() - 35_308.9).abs() < 1.0);
}

#[test]
fn fluidization() {
    let v = run("fluidization");
    for key in [
        "u_mf_measured",
        "u_mf_law",
        "plateau_ratio",
        "gas_share",
        "wall_share",
        "balance_closure",
    ] {
        assert!(v[0][key].as_f64().is_some(), "{key}");
    }
    // The pressure drop (inlet extrapolated from the first two cell rows) exceeds the gas force
    // on the particles by 6.4-6.8 % in this four-row bed (12 settled beds, docs/physics.md §4):
    // the bottom row's drag and pressure force act through the first interior face. A change
    // of the bottom row's coupling shows here first.
    let r = v[0]["dp_over_gas_force"].as_f64().unwrap();
    assert!((1.03..1.10).contains(&r), "{r}");
    // every ramp point: the gas and the walls carry the bed (less its change of momentum)
    let w = v[0]["weight_per_area"].as_f64().unwrap();
    for p in v[0]["ramp"].as_array().unwrap() {
        let f = |k: &str| p[k].as_f64().unwrap();
        let c = (f("gas_force") + f("wall_support") - f("heave")) / w;
        assert!((c - 1.0).abs() < 0.01, "{p}");
    }
}

#[test]
fn gas_shift() {
    let v = run("gas-shift");
    assert_eq!(v.len(), 2);
    for (r, d) in v.iter().zip([1.5, 0.5]) {
        assert_eq!(r["d_star"].as_f64(), Some(d));
        assert!(r["u_c_star_sim"].as_f64().is_some() && r["u_c_star_model"].as_f64().is_some());
    }
    // the model's levels
    assert!((v[0]["u_c_star_model"].as_f64().unwrap() - 1.293).abs() < 1e-3);
    assert!((v[1]["u_c_star_model"].as_f64().unwrap() - 0.532).abs() < 1e-3);
    // the shift has the right sign in the simulation
    assert!(v[0]["u_c_star_sim"].as_f64().unwrap() > 1.0);
    assert!(v[1]["u_c_star_sim"].as_f64().unwrap() < 1.0);
    // the square's shift is a fraction of the shift of a cluster column through the bed
    for r in &v {
        let f = r["shift_fraction_square_over_column"].as_f64().unwrap();
        assert!(f > 0.0 && f < 1.0, "{r}");
    }
}

#[test]
fn mass_conservation() {
    run("mass-conservation");
}

#[test]
fn unknown_case_is_an_error() {
    let e = run_case("nope", Size::Test).unwrap_err().to_string();
    for c in CASES {
        assert!(e.contains(c), "{e}");
    }
}
