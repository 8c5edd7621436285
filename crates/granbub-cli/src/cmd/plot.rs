//! `granbub plot`: the model curves of paper Fig. 3.

use std::path::PathBuf;

use clap::{Args, Subcommand};
use granbub_plot::{gas_shift_figure, neutral_buoyancy_figure, ImageFormat, FIG3_W_STARS};

use super::model::PhysicsArgs;
use crate::error::{CliError, CliResult};

/// `granbub plot`.
#[derive(Debug, Args)]
pub struct PlotArgs {
    #[command(subcommand)]
    pub figure: Figure,
}

/// Which figure.
#[derive(Debug, Subcommand)]
pub enum Figure {
    /// Fig. 3(a): gas shift U_c* = u_c/U vs d* for several cluster widths W*.
    GasShift(FigureArgs),
    /// Fig. 3(b): neutral buoyancy limit Δρ*_NB vs d* for several W* (W* → 0 dashed: Δρ* = 1).
    NeutralBuoyancy(FigureArgs),
}

/// Options of a Fig. 3 panel.
#[derive(Debug, Args)]
pub struct FigureArgs {
    /// Output image; the format follows the extension: .png (1200×900 px) or .svg.
    #[arg(long, short)]
    pub out: PathBuf,

    /// Cluster widths W* = W_c/W to draw, comma separated, each in [0, 1]; 1 = the cluster fills
    /// the bed (no gas shift) [paper: 0,0.1,0.15,0.3,0.4,1].
    #[arg(long, value_delimiter = ',', default_values_t = FIG3_W_STARS.to_vec())]
    pub w_stars: Vec<f64>,

    #[command(flatten)]
    pub physics: PhysicsArgs,
}

/// Runs `granbub plot`.
pub fn run(args: PlotArgs) -> CliResult {
    let (f, draw): (&FigureArgs, fn(_, _, _) -> _) = match &args.figure {
        Figure::GasShift(f) => (f, gas_shift_figure),
        Figure::NeutralBuoyancy(f) => (f, neutral_buoyancy_figure),
    };
    ImageFormat::from_path(&f.out)?;
    for &w in &f.w_stars {
        if !(w.is_finite() && (0.0..=1.0).contains(&w)) {
            return Err(CliError::usage(format!(
                "invalid --w-stars: W* = {w} is out of range: allowed is W* in [0, 1]"
            )));
        }
    }
    let resolved = args_inputs(&f.physics)?;
    crate::error::check_out_file(&f.out)?;
    draw(&f.out, &resolved, &f.w_stars).map_err(|e| out_error(&f.out, e.into()))?;
    eprintln!("wrote {}", f.out.display());
    Ok(())
}

fn args_inputs(p: &PhysicsArgs) -> CliResult<granbub_model::ModelInputs> {
    Ok(p.resolve()?.inputs)
}

/// A failure writing the figure is the `--out` path's (exit 2).
pub fn out_error(out: &std::path::Path, e: CliError) -> CliError {
    match e {
        CliError::Failure(m) => CliError::usage(format!("--out {}: {m}", out.display())),
        e => e,
    }
}
