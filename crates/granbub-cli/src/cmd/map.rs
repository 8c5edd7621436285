//! `granbub map`: the regime map (paper Fig. 4) as a figure.

use std::path::{Path, PathBuf};

use clap::Args;
use granbub_model::error::check_w_star;
use granbub_model::RegimeMap;
use granbub_plot::{parse_cone_csv, parse_points_csv, ImageFormat};

use super::finite::FiniteClusterArgs;
use super::model::PhysicsArgs;
use crate::error::{CliError, CliResult};

/// `granbub map`.
#[derive(Debug, Args)]
pub struct MapArgs {
    /// Output image; the format follows the extension: .png (1200×900 px) or .svg.
    #[arg(long, short)]
    pub out: PathBuf,

    /// Relative cluster width W* = W_c / W, in [0, 1); the solid neutral buoyancy line and the
    /// region borders are for this width; the default is the paper's.
    #[arg(long, default_value_t = 0.15, allow_negative_numbers = true)]
    pub w_star: f64,

    /// Observed clusters to overlay: CSV with header d_star,drho,regime,source, where regime is
    /// one of rising_bubble, rising_finger, disintegrating_bubble, sinking_droplet, stagnant_cone
    /// and source is sim (symbol in the regime's colour) or exp (black symbol).
    #[arg(long)]
    pub points: Option<PathBuf>,

    /// Upper limit of the stagnant cone regime (purple; the paper has no formula for it), as
    /// estimated from classified simulations: the `cone_band.csv` that `granbub sweep collect`
    /// writes (header d_star,drho_upper, rows with increasing d* and drho_upper >= 1, linearly
    /// interpolated). Without it no cone band is drawn.
    #[arg(long)]
    pub cone: Option<PathBuf>,

    #[command(flatten)]
    pub physics: PhysicsArgs,

    /// With --finite-cluster: the neutral-buoyancy limit of the 2-D model at this W* (dotted),
    /// beside the paper's.
    #[command(flatten)]
    pub finite: FiniteClusterArgs,
}

/// Reads an input file named by `flag`; a missing/unreadable file is a usage error.
pub fn read_input(flag: &str, path: &Path) -> CliResult<String> {
    std::fs::read_to_string(path)
        .map_err(|e| CliError::usage(format!("cannot read {flag} '{}': {e}", path.display())))
}

/// Runs `granbub map`.
pub fn run(args: MapArgs) -> CliResult {
    ImageFormat::from_path(&args.out)?;
    check_w_star(args.w_star)?;
    let resolved = args.physics.resolve()?;
    let points = match &args.points {
        Some(p) => parse_points_csv(&read_input("--points", p)?)
            .map_err(|e| CliError::usage(format!("invalid --points '{}': {e}", p.display())))?,
        None => Vec::new(),
    };
    let cone = match &args.cone {
        Some(p) => Some(
            parse_cone_csv(&read_input("--cone", p)?)
                .map_err(|e| CliError::usage(format!("invalid --cone '{}': {e}", p.display())))?,
        ),
        None => None,
    };
    let (x0, x1) = granbub_plot::figures::D_STAR_RANGE;
    let (y0, y1) = granbub_plot::figures::DELTA_RHO_RANGE;
    let outside = points
        .iter()
        .filter(|p| !(p.d_star >= x0 && p.d_star <= x1 && p.delta_rho >= y0 && p.delta_rho <= y1))
        .count();
    if outside > 0 {
        eprintln!(
            "warning: {outside} of {} points lie outside the map ({x0} <= d* <= {x1}, {y0} <= Δρ* <= {y1}) and are not drawn",
            points.len()
        );
    }
    // the map's borders come from the model: refuse inputs where it gives no finite numbers
    let gs = resolved.inputs.gas_shift(1.5, args.w_star)?;
    let nb = resolved.inputs.delta_rho_nb(1.5, args.w_star)?;
    super::model::check_results(1.5, gs.u_c_star, gs.u_b_star, nb, &resolved.inputs)?;
    let map = RegimeMap::new(resolved.inputs, args.w_star, cone)?;
    crate::error::check_out_file(&args.out)?;
    let extra = if args.w_star > 0.0 {
        super::plot::finite_curves(&args.finite, &resolved.inputs, &[args.w_star], true, true)?
    } else {
        Vec::new()
    };
    granbub_plot::regime_map_with(&args.out, &map, &points, &[], &extra)
        .map_err(|e| super::plot::out_error(&args.out, e.into()))?;
    eprintln!("wrote {}", args.out.display());
    Ok(())
}
