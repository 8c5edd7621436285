//! `granbub plot`: the model curves of paper Fig. 3.

use std::path::PathBuf;

use clap::{Args, Subcommand};
use granbub_plot::{
    gas_shift_figure_with, neutral_buoyancy_figure_with, ExtraCurve, ImageFormat, FIG3_W_STARS,
};

use super::finite::FiniteClusterArgs;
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

    /// With --finite-cluster: the 2-D model's curve (dotted) for each W* strictly between 0 and
    /// 1, from d* = 0.5 to 3 in steps of 0.1.
    #[command(flatten)]
    pub finite: FiniteClusterArgs,
}

/// d* of the 2-D model's curves in the figures.
pub fn finite_d_stars() -> Vec<f64> {
    (0..=25).map(|i| 0.5 + 0.1 * i as f64).collect()
}

/// The 2-D model's curves (U_c* or Δρ*_NB) for each W* in (0, 1), or none without
/// --finite-cluster. In a Fig. 3 panel (`alone` false) each is drawn in the colour of the
/// model's curve of the same W*; on the map (`alone`: one W*, the model's line black) in the
/// extra curves' own colour, with a label that fits its legend.
pub fn finite_curves(
    fc: &FiniteClusterArgs,
    inputs: &granbub_model::ModelInputs,
    w_stars: &[f64],
    limit: bool,
    alone: bool,
) -> CliResult<Vec<ExtraCurve>> {
    if !fc.finite_cluster {
        return Ok(Vec::new());
    }
    let ds = finite_d_stars();
    let mut out = Vec::new();
    for (k, &w) in w_stars.iter().enumerate() {
        if !(w > 0.0 && w < 1.0) {
            continue;
        }
        let solved = fc.solve_all(&ds, w, inputs)?;
        out.push(ExtraCurve {
            label: if alone {
                format!("2-D finite cluster ({})", fc.drag)
            } else {
                fc.label(w)
            },
            points: ds
                .iter()
                .zip(&solved)
                .map(|(&d, s)| (d, if limit { s.drho_nb } else { s.shift.u_c_star }))
                .collect(),
            like_series: (!alone).then_some(k),
        });
    }
    Ok(out)
}

/// Runs `granbub plot`.
pub fn run(args: PlotArgs) -> CliResult {
    let (f, gas) = match &args.figure {
        Figure::GasShift(f) => (f, true),
        Figure::NeutralBuoyancy(f) => (f, false),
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
    let extra = finite_curves(&f.finite, &resolved, &f.w_stars, !gas, false)?;
    let drawn = if gas {
        gas_shift_figure_with(&f.out, &resolved, &f.w_stars, &[], &extra)
    } else {
        neutral_buoyancy_figure_with(&f.out, &resolved, &f.w_stars, &extra)
    };
    drawn.map_err(|e| out_error(&f.out, e.into()))?;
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
