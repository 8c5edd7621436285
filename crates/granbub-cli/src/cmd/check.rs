//! `granbub check CASE|--case NAME [--set k=v ...] [--json]`: validates a case and prints the
//! derived numbers without running it (particles per phase, smallest T_R and dt/T_R, U/U_mf,b,
//! Re_b, Ar_b, W*, d_c/W_c, gas cells, particle-steps and the wall time at the benchmark speed).

use crate::error::{CliError, CliResult};
use clap::Args;
use granbub_sim::case::{Case, BENCHMARK_PARTICLE_STEPS_PER_SECOND};
use std::path::PathBuf;

/// Which case: a TOML file or a built-in name, with `--set` overrides.
#[derive(Debug, Args)]
pub struct CaseArgs {
    /// Case file (TOML), merged over the `paper` case (or its `base`).
    pub case_file: Option<PathBuf>,
    /// Built-in case: paper or demo.
    #[arg(long = "case", value_name = "NAME")]
    pub case_name: Option<String>,
    /// Override any field, e.g. --set cluster.d_star=2 (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub sets: Vec<String>,
}

impl CaseArgs {
    /// Loads and validates the case; bad input is a usage error naming the field.
    pub fn load(&self) -> CliResult<Case> {
        let r = match (&self.case_file, &self.case_name) {
            (Some(_), Some(_)) => {
                return Err(CliError::usage("give a case file or --case NAME, not both"))
            }
            (None, None) => {
                return Err(CliError::usage(
                    "no case: give a case file or --case paper|demo",
                ))
            }
            (Some(path), None) => {
                let text = std::fs::read_to_string(path)
                    .map_err(|e| CliError::usage(format!("case file {}: {e}", path.display())))?;
                Case::from_toml_str(&text, &self.sets)
            }
            (None, Some(name)) => Case::builtin_with(name, &self.sets),
        };
        r.map_err(|e| CliError::usage(e.to_string()))
    }
}

#[derive(Debug, Args)]
pub struct CheckArgs {
    #[command(flatten)]
    case: CaseArgs,
    /// Print JSON.
    #[arg(long)]
    json: bool,
}

pub fn run(a: CheckArgs) -> CliResult {
    let case = a.case.load()?;
    let d = case.derived();
    if a.json {
        let mut v = serde_json::to_value(&d).map_err(|e| CliError::failure(e.to_string()))?;
        v["case"] = case.name.clone().into();
        v["gas"] = case.gas.enabled.into();
        println!("{v}");
        return Ok(());
    }
    println!("case {} (valid)", case.name);
    println!(
        "  particles      {} = {} bulk + {} cluster",
        d.particles, d.particles_bulk, d.particles_cluster
    );
    println!(
        "  cluster        d* = {:.3} (d_c = {:.3} mm), Δρ* = {:.3} (ρ_c = {:.0} kg/m³), W* = {:.3}, d_c/W_c = {:.3}",
        d.d_star,
        1e3 * d.d_c,
        d.drho_star,
        d.rho_c,
        d.w_star,
        d.d_c_over_w_c
    );
    println!(
        "  time step      dt = {:.3e} s = {:.3} T_R (smallest T_R = {:.3e} s)",
        d.dt, d.dt_over_rayleigh, d.rayleigh_time
    );
    println!(
        "  gas            {}U = {} m/s, U/U_mf,b = {:.3} (Ergun U_mf,b = {:.3} m/s at ε = {})",
        if case.gas.enabled {
            ""
        } else {
            "OFF (DEM only), "
        },
        case.gas.inlet_velocity,
        d.u_over_umf,
        d.u_mf_b,
        case.model.eps
    );
    println!(
        "  Re_b, Ar_b     simulation {:.2}, {:.4e}; model {:.2}, {:.4e}",
        d.re_b_sim, d.ar_b_sim, d.re_b_model, d.ar_b_model
    );
    println!("  vibration      Γ = {:.3}", d.gamma);
    println!(
        "  gas cells      {} = {} x {} x {}",
        d.cells, d.cells_xyz[0], d.cells_xyz[1], d.cells_xyz[2]
    );
    println!(
        "  cost           {} steps, {:.3e} particle-steps, ~{:.0} s wall at {:.0e} particle-steps/s (DEM alone; the gas adds to it)",
        d.steps, d.particle_steps, d.estimated_wall_seconds, BENCHMARK_PARTICLE_STEPS_PER_SECOND
    );
    if let (Some(u), Some(r)) = (d.u_c_star_model, &d.analytic_regime) {
        println!("  model          U_c* = {u:.4}, analytic regime {r}");
    }
    if let Some(w) = &d.validity_warning {
        println!("  warning        {w}");
    }
    Ok(())
}
