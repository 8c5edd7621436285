//! `granbub check CASE|--case NAME [--set k=v ...] [--json]`: validates a case and prints the
//! derived numbers without running it (particles per phase, smallest T_R and dt/T_R, U/U_mf,b,
//! Re_b, Ar_b, W*, d_c/W_c, gas cells, particle-steps and the wall time at a rate measured on
//! this machine).
//!
//! U/U_mf,b is given twice: with Ergun's U_mf (Eq. 4.2, the paper's model) and with the homogeneous
//! U_mf of the drag law the gas phase uses (`gas.drag`, Koch-Hill by default), at the model's ε (or
//! `--eps`, e.g. a bed's measured ε_b) and ±0.02 around it, because the bulk sits near minimum
//! fluidization and U_mf moves fast with ε.
//!
//! The wall-time estimate uses, in this order: `--rate`; the rate the last run on this machine
//! recorded in the bed cache (`rates.json`); a probe (a small settled benchmark bed timed for a few
//! hundred steps with the case's thread count).

use crate::error::{CliError, CliResult};
use clap::Args;
use granbub_sim::case::Case;
use granbub_sim::rate;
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
                let text = crate::error::read_capped("case file", path)?;
                // the file's errors name it: "case file PATH: line 3, column 1: ..."
                return Case::from_toml_str(&text, &self.sets).map_err(|e| {
                    CliError::usage(match e.0.strip_prefix("case file:") {
                        Some(rest) => format!("case file {}:{rest}", path.display()),
                        // a --set error is the flag's, not the file's
                        None if e.0.starts_with("--set") => e.0.clone(),
                        None => format!("case file {}: {e}", path.display()),
                    })
                });
            }
            (None, Some(name)) => {
                let looks_like_a_file = name.ends_with(".toml")
                    || name.contains('/')
                    || std::path::Path::new(name).is_file();
                if looks_like_a_file && !granbub_sim::case::BUILTIN.contains(&name.as_str()) {
                    return Err(CliError::usage(format!(
                        "--case {name}: --case names a built-in case (paper, demo); a case file is the first argument: `granbub ... {name}`"
                    )));
                }
                Case::builtin_with(name, &self.sets)
            }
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
    /// Void fraction ε at which U/U_mf,b is evaluated (default: the model's, `model.eps`).
    #[arg(long, value_name = "EPS")]
    eps: Option<f64>,
    /// Particle-steps per second for the wall-time estimate (skips the recorded rate and the probe).
    #[arg(long, value_name = "PARTICLE_STEPS_PER_S")]
    rate: Option<f64>,
    /// Do not probe the machine when no rate is recorded (the estimate is then left out).
    #[arg(long)]
    no_probe: bool,
    /// Threads of the probe (default: all cores), as the run would use.
    #[arg(long)]
    threads: Option<usize>,
    /// Cache folder holding `rates.json` (default $GRANBUB_CACHE or .granbub-cache).
    #[arg(long, value_name = "DIR")]
    cache: Option<PathBuf>,
}

pub fn run(a: CheckArgs) -> CliResult {
    let case = a.case.load()?;
    let d = case.derived_with_gas_grid();
    let eps = a.eps.unwrap_or(case.model.eps);
    if !(eps.is_finite() && eps > 0.2 && eps < 0.9) {
        return Err(CliError::usage(format!(
            "--eps {eps}: must be a void fraction in (0.2, 0.9) (a packed bed has about 0.4)"
        )));
    }
    if let Some(r) = a.rate {
        if !(r.is_finite() && r > 0.0) {
            return Err(CliError::usage(format!(
                "--rate {r}: must be > 0 particle-steps per second"
            )));
        }
    }
    let fluid: Vec<FluidizationRow> = [eps - 0.02, eps, eps + 0.02]
        .into_iter()
        .map(|e| {
            let ergun = case.bed_properties().u_mf(e);
            let drag = case.u_mf_drag(e);
            FluidizationRow {
                eps: e,
                u_mf_ergun: ergun,
                u_mf_drag: drag,
                u_over_umf_ergun: case.gas.inlet_velocity / ergun,
                u_over_umf_drag: case.gas.inlet_velocity / drag,
            }
        })
        .collect();
    let cache = a
        .cache
        .clone()
        .unwrap_or_else(granbub_sim::prepare::default_cache_dir);
    let measured = match a.rate {
        Some(r) => Some(rate::Measured {
            particle_steps_per_second: r,
            source: "--rate".into(),
            coupled: false,
        }),
        None => match rate::recorded(&cache) {
            Some(m) => Some(m),
            None if a.no_probe => None,
            None => Some(
                rate::probe(a.threads)
                    .map_err(|e| CliError::failure(format!("rate probe: {e}")))?,
            ),
        },
    };
    let wall = measured
        .as_ref()
        .map(|m| d.particle_steps / m.particle_steps_per_second);
    if a.json {
        let mut v = serde_json::to_value(&d).map_err(|e| CliError::failure(e.to_string()))?;
        v["case"] = case.name.clone().into();
        v["gas"] = case.gas.enabled.into();
        v["fluidization"] =
            serde_json::to_value(&fluid).map_err(|e| CliError::failure(e.to_string()))?;
        v["estimated_wall_seconds"] = wall.into();
        v["rate"] =
            serde_json::to_value(&measured).map_err(|e| CliError::failure(e.to_string()))?;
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
        "  gas            {}U = {} m/s, drag {}, void fraction {}, inlet fixed to the {}",
        if case.gas.enabled {
            ""
        } else {
            "OFF (DEM only), "
        },
        case.gas.inlet_velocity,
        case.gas.drag,
        case.gas.void_fraction,
        case.gas.inlet_frame
    );
    for r in &fluid {
        println!(
            "  U/U_mf,b       ε = {:.3}: Ergun {:.3} (U_mf,b = {:.3} m/s), {} {:.3} (U_mf,b = {:.3} m/s){}",
            r.eps,
            r.u_over_umf_ergun,
            r.u_mf_ergun,
            case.gas.drag,
            r.u_over_umf_drag,
            r.u_mf_drag,
            if (r.eps - eps).abs() < 1e-12 {
                if a.eps.is_some() { "  (--eps)" } else { "  (model.eps)" }
            } else {
                ""
            }
        );
    }
    println!(
        "  Re_b, Ar_b     simulation {:.2}, {:.4e}; model {:.2}, {:.4e}",
        d.re_b_sim, d.ar_b_sim, d.re_b_model, d.ar_b_model
    );
    println!("  vibration      Γ = {:.3}", d.gamma);
    println!(
        "  gas cells      {} = {} x {} x {}",
        d.cells, d.cells_xyz[0], d.cells_xyz[1], d.cells_xyz[2]
    );
    match (&measured, wall) {
        (Some(m), Some(w)) => println!(
            "  cost           {} steps, {:.3e} particle-steps, ~{} wall at {:.3e} particle-steps/s ({})",
            d.steps,
            d.particle_steps,
            human_seconds(w),
            m.particle_steps_per_second,
            m.source
        ),
        _ => println!(
            "  cost           {} steps, {:.3e} particle-steps (no rate measured on this machine: run `granbub check` without --no-probe, or give --rate)",
            d.steps, d.particle_steps
        ),
    }
    if let (Some(u), Some(r)) = (d.u_c_star_model, &d.analytic_regime) {
        println!("  model          U_c* = {u:.4}, analytic regime {r}");
    }
    if let (Some(c), Some(g), Some(e)) = (
        d.u_c_star_2d,
        d.u_c_star_2d_gas_grid,
        d.gas_grid_shift_error,
    ) {
        println!(
            "  2-D model      U_c* = {c:.4} converged, {g:.4} on this gas grid ({:+.1} %: the grid's own error of the gas shift)",
            100.0 * e
        );
    }
    if let Some(w) = &d.validity_warning {
        println!("  warning        {w}");
    }
    if let Some(w) = &d.gas_grid_warning {
        println!("  warning        {w}");
    }
    Ok(())
}

/// U/U_mf,b at one void fraction, both laws.
#[derive(Debug, serde::Serialize)]
struct FluidizationRow {
    eps: f64,
    u_mf_ergun: f64,
    u_mf_drag: f64,
    u_over_umf_ergun: f64,
    u_over_umf_drag: f64,
}

/// "3.2 h", "12 min", "45 s".
pub(crate) fn human_seconds(s: f64) -> String {
    if s >= 7200.0 {
        format!("{:.1} h", s / 3600.0)
    } else if s >= 120.0 {
        format!("{:.0} min", s / 60.0)
    } else {
        format!("{s:.0} s")
    }
}
