//! The gas force on a case's settled bulk bed, row of gas cells by row, with the particles held
//! fixed: how much of each row's weight the gas carries, and the pressure drop against the gas
//! force on all particles. Shows what the bottom row of cells gets from the coupling (its drag
//! and pressure force act through the first interior face, the inlet face being fixed;
//! docs/physics.md §4).
//!
//! `cargo run --release -p granbub-sim --example bottom_row -- CASE.toml [GAS_STEPS]`
//! (the bulk bed comes from `$GRANBUB_CACHE` or is settled and cached first).

use granbub_cfd::coupling::CfdDem;
use granbub_cfd::validate;
use granbub_dem::system::DemSystem;
use granbub_sim::{prepare, run, Case};

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let path = args
        .first()
        .expect("usage: bottom_row CASE.toml [GAS_STEPS]");
    let steps: usize = args.get(1).map_or(400, |s| s.parse().expect("GAS_STEPS"));
    let text = std::fs::read_to_string(path).expect("the case file");
    let case = Case::from_toml_str(&text, &[]).expect("a valid case");
    let cache = std::env::var_os("GRANBUB_CACHE")
        .map(std::path::PathBuf::from)
        .unwrap_or_else(prepare::default_cache_dir);
    let (bulk, height, hit, _) =
        prepare::settled_bulk_bed(&case, &cache, None, &mut |s| eprintln!("{s}")).expect("bed");
    eprintln!(
        "bulk bed: {} particles, {:.1} mm high (cache {})",
        bulk.len(),
        height * 1e3,
        if hit { "hit" } else { "built" }
    );
    let dem = DemSystem::new(
        bulk,
        prepare::materials(&case).expect("materials"),
        prepare::container(&case),
        run::run_dem_config(&case, None),
    )
    .expect("the DEM system");
    let mut s = CfdDem::new(dem, run::coupling_config(&case)).expect("the coupling");
    for _ in 0..steps {
        s.step_fixed().expect("a gas step");
    }
    let g = s.grid.clone();
    let p = &s.dem.particles;
    let gravity = 9.81;
    let rho_g = case.gas.density;
    let rows = g.n[1];
    let (mut force, mut weight) = (vec![0.0; rows], vec![0.0; rows]);
    for j in 0..p.len() {
        let row = g.locate(p.position[j])[1];
        let vp = granbub_dem::particles::sphere_volume(p.radius[j]);
        // at rest: drag C_d u_f plus the pressure-gradient (and correction) force
        force[row] += p.drag_coefficient[j] * p.fluid_velocity[j][1] + p.external_force[j][1];
        weight[row] += (p.mass[j] - rho_g * vp) * gravity;
    }
    let area = g.inlet_area();
    let p0 = validate::row_pressure(&s, 0);
    let p_out = s.solver.bc.outlet_pressure;
    let dp_extrapolated = validate::inlet_pressure(&s) - p_out - rho_g * gravity * g.height();
    let total_force: f64 = force.iter().sum();
    let total_weight: f64 = weight.iter().sum();
    println!(
        "{}: {} particles, {} rows of {} mm, U = {} m/s, {steps} gas steps, particles fixed",
        case.name,
        p.len(),
        rows,
        g.h * 1e3,
        case.gas.inlet_velocity
    );
    println!(
        "gas force / bed weight {:.4}; extrapolated Δp A / gas force {:.4}; (p_0 − p_out) A / gas force {:.4}",
        total_force / total_weight,
        dp_extrapolated * area / total_force,
        (p0 - p_out) * area / total_force
    );
    println!("row,gas_force_over_weight,weight_share");
    for r in 0..rows {
        if weight[r] > 0.0 {
            println!(
                "{r},{:.4},{:.4}",
                force[r] / weight[r],
                weight[r] / total_weight
            );
        }
    }
}
