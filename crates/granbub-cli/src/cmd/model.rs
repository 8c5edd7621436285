//! `granbub model`: the analytic model for one cluster, or a curve over d*.

use std::fmt::Write as _;

use clap::{Args, Subcommand};
use granbub_model::error::{check_d_star, check_delta_rho, check_eps, check_w_star};
use granbub_model::{ergun, fluidization, validity_warning, BedProperties, ModelInputs, RegimeMap};
use serde::Serialize;

use super::finite::FiniteClusterArgs;
use crate::error::{CliError, CliResult};

/// Physical inputs shared by all model commands (defaults: the paper's bed and gas).
#[derive(Debug, Clone, Args)]
pub struct PhysicsArgs {
    /// Void fraction ε of bulk and cluster packings, in (0, 1); the default is the paper's.
    #[arg(
        long,
        default_value_t = 0.4,
        allow_negative_numbers = true,
        help_heading = "Bed and gas"
    )]
    pub eps: f64,

    /// Bulk Reynolds number Re_b = U d_b / ν, > 0. Default: Re_mf,b(Ar_b) from Eq. 4.2, i.e. the
    /// inlet at minimum fluidization of the bulk, as in the paper's model (88.75).
    #[arg(
        long,
        conflicts_with = "u",
        allow_negative_numbers = true,
        help_heading = "Bed and gas"
    )]
    pub re_b: Option<f64>,

    /// Superficial inlet gas velocity U in m/s; sets Re_b = U d_b / ν. The paper's simulations use
    /// U = 1.13 m/s (Re_b = 87.4), its model figures U = U_mf,b (Re_b = 88.75): never mixed silently.
    #[arg(long, allow_negative_numbers = true, help_heading = "Bed and gas")]
    pub u: Option<f64>,

    /// Bulk Archimedes number Ar_b = d_b³(ρ_b − ρ_g) g / (ρ_g ν²), > 0. Default: from --d-b,
    /// --rho-b, --rho-g, --nu, --g (paper: 3.402e5).
    #[arg(long, allow_negative_numbers = true, help_heading = "Bed and gas")]
    pub ar_b: Option<f64>,

    /// Bulk particle diameter d_b in m; the default is the paper's.
    #[arg(
        long,
        default_value_t = granbub_model::paper::D_B,
        allow_negative_numbers = true,
        help_heading = "Bed and gas"
    )]
    pub d_b: f64,

    /// Bulk particle density ρ_b in kg/m³, > ρ_g; the default is the paper's.
    #[arg(
        long,
        default_value_t = granbub_model::paper::RHO_B,
        allow_negative_numbers = true,
        help_heading = "Bed and gas"
    )]
    pub rho_b: f64,

    /// Gas density ρ_g in kg/m³; the default is the paper's (air).
    #[arg(
        long,
        default_value_t = granbub_model::paper::RHO_G,
        allow_negative_numbers = true,
        help_heading = "Bed and gas"
    )]
    pub rho_g: f64,

    /// Kinematic gas viscosity ν in m²/s; the default is the paper's (air).
    #[arg(
        long,
        default_value_t = granbub_model::paper::NU,
        allow_negative_numbers = true,
        help_heading = "Bed and gas"
    )]
    pub nu: f64,

    /// Gravitational acceleration g in m/s².
    #[arg(
        long,
        default_value_t = granbub_model::paper::G,
        allow_negative_numbers = true,
        help_heading = "Bed and gas"
    )]
    pub g: f64,
}

/// The resolved inputs: dimensionless groups plus the bulk's U_mf in m/s.
#[derive(Debug, Clone, Copy)]
pub struct Resolved {
    /// Re_b, Ar_b, ε.
    pub inputs: ModelInputs,
    /// U_mf,b = Re_mf,b(Ar_b) ν / d_b in m/s.
    pub u_mf_b: f64,
}

impl PhysicsArgs {
    /// Validates and resolves the inputs (Re_b = U d_b/ν, Ar_b = d_b³(ρ_b − ρ_g)g/(ρ_g ν²)).
    pub fn resolve(&self) -> CliResult<Resolved> {
        check_eps(self.eps)?;
        let bed = BedProperties {
            d_b: self.d_b,
            rho_b: self.rho_b,
            rho_g: self.rho_g,
            nu: self.nu,
            g: self.g,
        };
        bed.validate()?;
        let ar_b = self.ar_b.unwrap_or_else(|| bed.archimedes());
        let re_b = match (self.re_b, self.u) {
            (Some(re), _) => re,
            (None, Some(u)) => bed.reynolds(u),
            (None, None) => fluidization::re_mf(ar_b, self.eps),
        };
        // A derived group that is out of range is the fault of the inputs it came from.
        let blame = |e: granbub_model::ModelError| -> CliError {
            let (flags, how) = match e.param() {
                granbub_model::Param::ReB if self.re_b.is_none() => match self.u {
                    Some(_) => ("--u".to_string(), "Re_b = U d_b/ν"),
                    None => (self.ar_sources(), "Re_b = Re_mf,b(Ar_b) (Eq. 4.2)"),
                },
                granbub_model::Param::ArB if self.ar_b.is_none() => {
                    (self.ar_sources(), "Ar_b = d_b³(ρ_b−ρ_g)g/(ρ_g ν²)")
                }
                _ => return e.into(),
            };
            CliError::usage(format!("invalid {flags}: gives {how}, and {e}"))
        };
        if let Some(u) = self.u {
            if !(u.is_finite() && u > 0.0) {
                return Err(CliError::usage(format!(
                    "invalid --u: U = {u} m/s is out of range: allowed is U > 0"
                )));
            }
        }
        let inputs = ModelInputs::new(re_b, ar_b, self.eps).map_err(blame)?;
        let u_mf_b = inputs.re_mf_b() * bed.nu / bed.d_b;
        if !(u_mf_b.is_finite() && u_mf_b > 0.0) {
            return Err(CliError::usage(format!(
                "invalid {}: gives U_mf,b = {u_mf_b:e} m/s, not a usable velocity",
                self.ar_sources()
            )));
        }
        Ok(Resolved { inputs, u_mf_b })
    }

    /// The flags that Ar_b was computed from and that differ from the paper's values (all of
    /// them if none does).
    fn ar_sources(&self) -> String {
        if self.ar_b.is_some() {
            return "--ar-b".into();
        }
        let paper = BedProperties::PAPER;
        let given: Vec<&str> = [
            ("--d-b", self.d_b, paper.d_b),
            ("--rho-b", self.rho_b, paper.rho_b),
            ("--rho-g", self.rho_g, paper.rho_g),
            ("--nu", self.nu, paper.nu),
            ("--g", self.g, paper.g),
        ]
        .iter()
        .filter(|(_, v, p)| v != p)
        .map(|(f, _, _)| *f)
        .collect();
        if given.is_empty() {
            "--d-b/--rho-b/--rho-g/--nu/--g".into()
        } else {
            given.join(", ")
        }
    }
}

/// Refuses model results that are not finite (or a vanishing gas velocity): inputs far outside
/// the range where the model's correlations hold.
pub fn check_results(d_star: f64, u_c: f64, u_b: f64, nb: f64, inputs: &ModelInputs) -> CliResult {
    if u_c.is_finite() && u_c > 0.0 && u_b.is_finite() && u_b > 0.0 && nb.is_finite() {
        return Ok(());
    }
    Err(CliError::usage(format!(
        "invalid inputs: the model gives U_c* = {u_c:.4e}, U_b* = {u_b:.4e}, Δρ*_NB = {nb:.4e} (not finite, or zero) for d* = {d_star:.4e} (--d-star), Re_b = {:.4e} (--re-b or --u), Ar_b = {:.4e} (--ar-b or the bed flags): outside the range of its correlations (the paper's: d* 0.4-2.5, Re_b = 88.75, Ar_b = 3.402e5)",
        inputs.re_b(),
        inputs.ar_b()
    )))
}

/// Print a warning on stderr when d* is outside the model's most accurate range (section 5).
pub fn warn_validity(d_star: f64) {
    if let Some(w) = validity_warning(d_star) {
        eprintln!("warning: {}", crate::error::tidy_numbers(&w.to_string()));
    }
}

/// `granbub model`: U_c*, U_b* and Δρ*_NB of one cluster (and its regime with --drho).
#[derive(Debug, Args)]
#[command(args_conflicts_with_subcommands = true, subcommand_negates_reqs = true)]
pub struct ModelArgs {
    #[command(subcommand)]
    pub sub: Option<ModelSub>,

    /// Relative particle diameter d* = d_c / d_b (cluster over bulk), > 0; the model is most
    /// accurate for 0.4 < d* < 2.5 (section 5).
    #[arg(long, required = true, allow_negative_numbers = true)]
    pub d_star: Option<f64>,

    /// Relative cluster width W* = W_c / W (cluster over bed width), in [0, 1); the default is the paper's.
    #[arg(long, default_value_t = 0.15, allow_negative_numbers = true)]
    pub w_star: f64,

    /// Relative density difference Δρ* = (ρ_c − ρ_g)/(ρ_b − ρ_g), ≥ 0; when given, the regime
    /// of the cluster is printed too.
    #[arg(long, allow_negative_numbers = true)]
    pub drho: Option<f64>,

    /// Print one JSON object (keys Ar_b, Re_b, U_mf_b, k, U_c_star, U_b_star, drho_nb, regime;
    /// with --finite-cluster also U_c_star_2d, U_b_star_2d, drho_nb_2d, U_c_star_2d_mean,
    /// pressure_drop_2d, U_c_star_columns, drag_2d).
    #[arg(long)]
    pub json: bool,

    #[command(flatten)]
    pub physics: PhysicsArgs,

    #[command(flatten)]
    pub finite: FiniteClusterArgs,
}

/// Subcommands of `granbub model`.
#[derive(Debug, Subcommand)]
pub enum ModelSub {
    /// U_c*, U_b* and Δρ*_NB over a range of d* (Fig. 3 data).
    Curve(CurveArgs),
}

/// `granbub model curve`.
#[derive(Debug, Args)]
pub struct CurveArgs {
    /// Relative cluster width W* = W_c / W, in [0, 1); the default is the paper's.
    #[arg(long, default_value_t = 0.15, allow_negative_numbers = true)]
    pub w_star: f64,

    /// d* values as START:STOP:STEP, STOP included (within rounding), e.g. 0.4:3:0.01.
    #[arg(long, default_value = "0.5:3:0.05", allow_hyphen_values = true)]
    pub d_star_range: String,

    /// Print CSV (columns d_star,U_c_star,U_b_star,drho_nb; with --finite-cluster also
    /// U_c_star_2d,U_b_star_2d,drho_nb_2d) instead of an aligned table.
    #[arg(long)]
    pub csv: bool,

    #[command(flatten)]
    pub physics: PhysicsArgs,

    #[command(flatten)]
    pub finite: FiniteClusterArgs,
}

#[derive(Debug, Serialize)]
struct ModelJson {
    #[serde(rename = "Ar_b")]
    ar_b: f64,
    #[serde(rename = "Re_b")]
    re_b: f64,
    #[serde(rename = "U_mf_b")]
    u_mf_b: f64,
    k: f64,
    #[serde(rename = "U_c_star")]
    u_c_star: f64,
    #[serde(rename = "U_b_star")]
    u_b_star: f64,
    drho_nb: f64,
    #[serde(skip_serializing_if = "Option::is_none")]
    regime: Option<String>,
    #[serde(flatten, skip_serializing_if = "Option::is_none")]
    finite: Option<FiniteJson>,
}

/// The 2-D model's keys of `granbub model --finite-cluster --json`.
#[derive(Debug, Serialize)]
struct FiniteJson {
    #[serde(rename = "U_c_star_2d")]
    u_c_star_2d: f64,
    #[serde(rename = "U_b_star_2d")]
    u_b_star_2d: f64,
    drho_nb_2d: f64,
    #[serde(rename = "U_c_star_2d_mean")]
    u_c_star_2d_mean: f64,
    pressure_drop_2d: f64,
    #[serde(rename = "U_c_star_columns")]
    u_c_star_columns: f64,
    drag_2d: String,
}

/// Runs `granbub model`.
pub fn run(args: ModelArgs) -> CliResult {
    if let Some(ModelSub::Curve(c)) = args.sub {
        return run_curve(c);
    }
    let d_star = args
        .d_star
        .ok_or_else(|| CliError::usage("--d-star is required"))?;
    check_d_star(d_star)?;
    check_w_star(args.w_star)?;
    if let Some(r) = args.drho {
        check_delta_rho(r)?;
    }
    let Resolved { inputs, u_mf_b } = args.physics.resolve()?;
    warn_validity(d_star);
    let gs = inputs.gas_shift(d_star, args.w_star)?;
    let nb = inputs.delta_rho_nb(d_star, args.w_star)?;
    check_results(d_star, gs.u_c_star, gs.u_b_star, nb, &inputs)?;
    let regime = match args.drho {
        Some(r) => Some(RegimeMap::new(inputs, args.w_star, None)?.classify(d_star, r)?),
        None => None,
    };
    let finite = if args.finite.finite_cluster {
        let s = args.finite.solve_all(&[d_star], args.w_star, &inputs)?;
        s.into_iter().next()
    } else {
        None
    };
    if args.json {
        let j = ModelJson {
            ar_b: inputs.ar_b(),
            re_b: inputs.re_b(),
            u_mf_b,
            k: inputs.k(),
            u_c_star: gs.u_c_star,
            u_b_star: gs.u_b_star,
            drho_nb: nb,
            regime: regime.map(|r| r.to_string()),
            finite: finite.as_ref().map(|f| FiniteJson {
                u_c_star_2d: f.shift.u_c_star,
                u_b_star_2d: f.shift.u_b_star,
                drho_nb_2d: f.drho_nb,
                u_c_star_2d_mean: f.shift.u_c_star_mean,
                pressure_drop_2d: f.shift.pressure_drop,
                u_c_star_columns: f.shift.u_c_star_columns,
                drag_2d: args.finite.drag.clone(),
            }),
        };
        let s = serde_json::to_string_pretty(&j)
            .map_err(|e| CliError::failure(format!("cannot encode JSON: {e}")))?;
        println!("{s}");
        return Ok(());
    }
    let mut out = String::new();
    let row = |out: &mut String, key: &str, val: String, what: &str| {
        let _ = writeln!(out, "  {key:<9} {val:>15}  {what}");
    };
    let _ = writeln!(out, "bed and gas (ε = {})", inputs.eps());
    row(
        &mut out,
        "Ar_b",
        format!("{:.4e}", inputs.ar_b()),
        "bulk Archimedes number d_b³(ρ_b−ρ_g)g/(ρ_g ν²)",
    );
    row(
        &mut out,
        "Re_b",
        format!("{:.3}", inputs.re_b()),
        "bulk Reynolds number U d_b/ν",
    );
    row(
        &mut out,
        "U_mf_b",
        format!("{u_mf_b:.4}"),
        "m/s, minimum fluidization velocity of the bulk (Eq. 4.2)",
    );
    row(
        &mut out,
        "k",
        format!("{:.3}", inputs.k()),
        "Ergun ratio 150(1−ε)/1.75 (Eq. 3.3)",
    );
    let ratio = inputs.fluidization_ratio();
    if (ratio - 1.0).abs() > 1e-9 {
        row(
            &mut out,
            "U/U_mf_b",
            format!("{ratio:.4}"),
            "inlet relative to minimum fluidization (model assumes 1)",
        );
    }
    let _ = writeln!(out, "cluster (d* = {d_star}, W* = {})", args.w_star);
    row(
        &mut out,
        "U_c_star",
        format!("{:.4}", gs.u_c_star),
        "gas velocity in the cluster / U (Eqs. 3.1, 3.3)",
    );
    row(
        &mut out,
        "U_b_star",
        format!("{:.4}", gs.u_b_star),
        "gas velocity in the bulk beside it / U",
    );
    row(
        &mut out,
        "drho_nb",
        format!("{nb:.4}"),
        "neutral buoyancy limit Δρ*_NB (section 4)",
    );
    if let (Some(r), Some(drho)) = (regime, args.drho) {
        row(
            &mut out,
            "regime",
            r.to_string(),
            &format!("at Δρ* = {drho} (section 5, Fig. 4)"),
        );
    }
    if let Some(f) = &finite {
        let m = args.finite.model(d_star, args.w_star, &inputs);
        let _ = writeln!(
            out,
            "finite cluster, 2-D ({} resistance, H_c/W_c = {}, H/W = {}, y_0/W = {}, ε_b = {}, ε_c = {}; {} × {} cells)",
            args.finite.drag, m.cluster_aspect, m.bed_aspect, m.cluster_bottom, m.eps_b, m.eps_c,
            f.shift.cells.0, f.shift.cells.1
        );
        row(
            &mut out,
            "U_c_star_2d",
            format!("{:.4}", f.shift.u_c_star),
            "gas velocity on the cluster's centre line / U",
        );
        row(
            &mut out,
            "U_b_star_2d",
            format!("{:.4}", f.shift.u_b_star),
            "beside the cluster on that line / U",
        );
        row(
            &mut out,
            "drho_nb_2d",
            format!("{:.4}", f.drho_nb),
            "neutral buoyancy limit at the 2-D shift",
        );
        row(
            &mut out,
            "U_c_mean",
            format!("{:.4}", f.shift.u_c_star_mean),
            "mean vertical gas velocity over the cluster / U",
        );
        row(
            &mut out,
            "columns",
            format!("{:.4}", f.shift.u_c_star_columns),
            "U_c* of the columns' model with this drag law and these ε",
        );
        row(
            &mut out,
            "dp_2d",
            format!("{:.5}", f.shift.pressure_drop),
            "bed pressure drop / that without the cluster",
        );
    }
    print!("{out}");
    Ok(())
}

/// Parses START:STOP:STEP (STOP inclusive within rounding) into the d* values.
pub fn parse_range(flag: &str, s: &str) -> CliResult<Vec<f64>> {
    let bad = |why: &str| {
        CliError::usage(format!(
            "invalid {flag} '{s}': {why}; expected START:STOP:STEP with 0 < START <= STOP and STEP > 0, e.g. 0.4:3:0.01"
        ))
    };
    let parts: Vec<&str> = s.split(':').collect();
    if parts.len() != 3 {
        return Err(bad("need three numbers separated by ':'"));
    }
    let mut v = [0.0f64; 3];
    for (slot, p) in v.iter_mut().zip(&parts) {
        *slot = p
            .trim()
            .parse::<f64>()
            .map_err(|_| bad(&format!("'{p}' is not a number")))?;
        if !slot.is_finite() {
            return Err(bad(&format!("'{p}' is not finite")));
        }
    }
    let [start, stop, step] = v;
    if start <= 0.0 {
        return Err(bad("START must be > 0 (d* > 0)"));
    }
    if stop < start {
        return Err(bad("STOP must be >= START"));
    }
    if step <= 0.0 {
        return Err(bad("STEP must be > 0"));
    }
    let n = ((stop - start) / step + 1e-9).floor() + 1.0;
    if n > 1e6 {
        return Err(bad("more than 1,000,000 points"));
    }
    // Round to 12 decimals so 0.4 + 1 × 0.01 prints (and computes) as 0.41.
    Ok((0..n as usize)
        .map(|i| ((start + i as f64 * step) * 1e12).round() / 1e12)
        .collect())
}

fn run_curve(args: CurveArgs) -> CliResult {
    check_w_star(args.w_star)?;
    let ds = parse_range("--d-star-range", &args.d_star_range)?;
    let Resolved { inputs, .. } = args.physics.resolve()?;
    let (first, last) = (ds[0], ds[ds.len() - 1]);
    if validity_warning(first).is_some() || validity_warning(last).is_some() {
        eprintln!(
            "warning: d* range {first}..{last} extends outside 0.4 < d* < 2.5, where the model is \
             most accurate (section 5)"
        );
    }
    let finite = if args.finite.finite_cluster {
        Some(args.finite.solve_all(&ds, args.w_star, &inputs)?)
    } else {
        None
    };
    let mut out = String::new();
    if args.csv {
        out.push_str("d_star,U_c_star,U_b_star,drho_nb");
        if finite.is_some() {
            out.push_str(",U_c_star_2d,U_b_star_2d,drho_nb_2d");
        }
        out.push('\n');
    } else {
        let _ = writeln!(
            out,
            "# W* = {}, Re_b = {:.3}, Ar_b = {:.4e}, ε = {}, k = {:.3}",
            args.w_star,
            inputs.re_b(),
            inputs.ar_b(),
            inputs.eps(),
            ergun::k(inputs.eps())
        );
        if finite.is_some() {
            let _ = writeln!(
                out,
                "# 2-D finite cluster: {} resistance, H_c/W_c = {}, H/W = {}, y_0/W = {}",
                args.finite.drag,
                args.finite.cluster_aspect,
                args.finite.bed_aspect,
                args.finite.cluster_bottom
            );
        }
        let _ = write!(
            out,
            "{:>10} {:>12} {:>12} {:>12}",
            "d_star", "U_c_star", "U_b_star", "drho_nb"
        );
        if finite.is_some() {
            let _ = write!(
                out,
                " {:>12} {:>12} {:>12}",
                "U_c_star_2d", "U_b_star_2d", "drho_nb_2d"
            );
        }
        out.push('\n');
    }
    for (i, &d) in ds.iter().enumerate() {
        let gs = inputs.gas_shift(d, args.w_star)?;
        let nb = inputs.delta_rho_nb(d, args.w_star)?;
        check_results(d, gs.u_c_star, gs.u_b_star, nb, &inputs)?;
        let f = finite.as_ref().map(|f| &f[i]);
        if args.csv {
            let _ = write!(out, "{d},{},{},{}", gs.u_c_star, gs.u_b_star, nb);
            if let Some(f) = f {
                let _ = write!(
                    out,
                    ",{},{},{}",
                    f.shift.u_c_star, f.shift.u_b_star, f.drho_nb
                );
            }
        } else {
            let _ = write!(
                out,
                "{d:>10.4} {:>12.6} {:>12.6} {:>12.6}",
                gs.u_c_star, gs.u_b_star, nb
            );
            if let Some(f) = f {
                let _ = write!(
                    out,
                    " {:>12.6} {:>12.6} {:>12.6}",
                    f.shift.u_c_star, f.shift.u_b_star, f.drho_nb
                );
            }
        }
        out.push('\n');
    }
    print!("{out}");
    Ok(())
}
