//! The spread of `validate fluidization`'s estimates over settled beds: runs the case at test
//! size on the beds of seeds FIRST..=LAST and prints, per seed, the plateau ratio, the measured
//! U_mf against the law's, the gas's and the walls' shares of the bed weight, the closure of the
//! particles' momentum balance, and the ramp (U, heave-corrected Δp, heave term, wall support and
//! gas force per area).
//!
//! `cargo run --release -p granbub-cfd --example fluidization_seeds -- 1 12`

use granbub_cfd::validate::{fluidization_of_bed, Size};

fn main() {
    let a: Vec<u64> = std::env::args()
        .skip(1)
        .map(|s| s.parse().expect("seeds: FIRST LAST"))
        .collect();
    let (first, last) = match a.as_slice() {
        [f, l] => (*f, *l),
        _ => (1, 8),
    };
    println!("seed,passed,plateau_ratio,gas_share,wall_share,balance_closure,dp_over_gas_force,u_mf_measured,u_mf_law,ramp (u dp heave wall_support gas_force ...)");
    for seed in first..=last {
        let r = fluidization_of_bed(Size::Test, seed).expect("the case runs");
        let v = &r.values;
        let ramp: Vec<String> = v["ramp"]
            .as_array()
            .unwrap()
            .iter()
            .map(|p| {
                format!(
                    "{:.3} {:.1} {:.1} {:.1} {:.1}",
                    p["u"].as_f64().unwrap(),
                    p["dp"].as_f64().unwrap(),
                    p["heave"].as_f64().unwrap(),
                    p["wall_support"].as_f64().unwrap(),
                    p["gas_force"].as_f64().unwrap()
                )
            })
            .collect();
        let f = |k: &str| v[k].as_f64().unwrap();
        println!(
            "{seed},{},{:.4},{:.4},{:.4},{:.4},{:.4},{:.4},{:.4},{}",
            r.passed(),
            f("plateau_ratio"),
            f("gas_share"),
            f("wall_share"),
            f("balance_closure"),
            f("dp_over_gas_force"),
            f("u_mf_measured"),
            f("u_mf_law"),
            ramp.join(" | ")
        );
    }
}
