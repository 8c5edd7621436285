//! The 2-D finite-cluster model's flags (`--finite-cluster` of `model`, `model curve`,
//! `plot gas-shift` and `map`), shared by those commands.

use clap::Args;
use granbub_model::finite_cluster::{
    FiniteCluster, FiniteClusterError, FiniteClusterShift, Resistance,
};
use granbub_model::ModelInputs;
use rayon::prelude::*;

use crate::error::{CliError, CliResult};

/// The finite cluster: the bed's steady gas flow solved in 2-D round a W_c × H_c cluster
/// (granbub_model::finite_cluster, docs/physics.md).
#[derive(Debug, Clone, Args)]
pub struct FiniteClusterArgs {
    /// Also solve the 2-D finite-cluster model: the gas flow through the bed seen face on, round
    /// a W_c × H_c cluster whose lower edge is --cluster-bottom above the inlet, instead of the
    /// paper's two columns as tall as the bed. Adds U_c_star_2d (centre line), U_b_star_2d and
    /// drho_nb_2d (the neutral-buoyancy limit at that shift).
    #[arg(long, help_heading = "Finite cluster (2-D model)")]
    pub finite_cluster: bool,

    /// The drag law whose resistance the gas sees in the 2-D model: ergun (the paper's model,
    /// Eq. 3.2) or koch-hill (the paper's simulations).
    #[arg(long, default_value = "ergun", value_parser = ["ergun", "koch-hill"], help_heading = "Finite cluster (2-D model)")]
    pub drag: String,

    /// H_c/W_c, the cluster's height over its width (1: the paper's square; larger: a finger).
    #[arg(
        long,
        default_value_t = 1.0,
        allow_negative_numbers = true,
        help_heading = "Finite cluster (2-D model)"
    )]
    pub cluster_aspect: f64,

    /// H/W, the bed's fill height over its width (the paper's: 250 mm / 200 mm).
    #[arg(
        long,
        default_value_t = 1.25,
        allow_negative_numbers = true,
        help_heading = "Finite cluster (2-D model)"
    )]
    pub bed_aspect: f64,

    /// y_0/W, the height of the cluster's lower edge over the bed width (the paper's: 30 mm / 200 mm).
    #[arg(
        long,
        default_value_t = 0.15,
        allow_negative_numbers = true,
        help_heading = "Finite cluster (2-D model)"
    )]
    pub cluster_bottom: f64,

    /// ε_b, the bulk's void fraction in the 2-D model (default: --eps).
    #[arg(
        long,
        allow_negative_numbers = true,
        help_heading = "Finite cluster (2-D model)"
    )]
    pub eps_b: Option<f64>,

    /// ε_c, the cluster's void fraction in the 2-D model (default: --eps).
    #[arg(
        long,
        allow_negative_numbers = true,
        help_heading = "Finite cluster (2-D model)"
    )]
    pub eps_c: Option<f64>,
}

/// One 2-D solve and the neutral-buoyancy limit at its shift.
#[derive(Debug, Clone)]
pub struct Solved {
    /// The solve.
    pub shift: FiniteClusterShift,
    /// Δρ*_NB at the 2-D shift.
    pub drho_nb: f64,
}

impl FiniteClusterArgs {
    /// The model of a cluster (d*, W*) under `inputs`.
    pub fn model(&self, d_star: f64, w_star: f64, inputs: &ModelInputs) -> FiniteCluster {
        FiniteCluster {
            eps_b: self.eps_b.unwrap_or(inputs.eps()),
            eps_c: self.eps_c.unwrap_or(inputs.eps()),
            drag: Resistance::parse(&self.drag).unwrap_or_default(),
            bed_aspect: self.bed_aspect,
            cluster_aspect: self.cluster_aspect,
            cluster_bottom: self.cluster_bottom,
            ..FiniteCluster::new(d_star, w_star, inputs.re_b(), inputs.eps())
        }
    }

    /// Checks the flags once (for a cluster of width `w_star`) before any solve.
    pub fn validate(&self, w_star: f64, inputs: &ModelInputs) -> CliResult {
        self.model(1.0, w_star, inputs).validate().map_err(fc_error)
    }

    /// Solves the 2-D model for each d* (in parallel), in order.
    pub fn solve_all(
        &self,
        d_stars: &[f64],
        w_star: f64,
        inputs: &ModelInputs,
    ) -> CliResult<Vec<Solved>> {
        self.validate(w_star, inputs)?;
        d_stars
            .par_iter()
            .map(|&d| {
                let m = self.model(d, w_star, inputs);
                let shift = m.solve().map_err(fc_error)?;
                let drho_nb = m.delta_rho_nb(shift.u_c_star, inputs.ar_b());
                Ok(Solved { shift, drho_nb })
            })
            .collect()
    }

    /// The legend's label of a 2-D curve.
    pub fn label(&self, w_star: f64) -> String {
        format!("2-D finite cluster, W* = {w_star} ({})", self.drag)
    }
}

/// A finite-cluster error as the CLI reports it: bad input exit 2 naming the flag, no
/// convergence a failure.
pub fn fc_error(e: FiniteClusterError) -> CliError {
    match e {
        FiniteClusterError::Input(m) => m.into(),
        e @ FiniteClusterError::ClusterAboveBed { .. } => CliError::usage(format!(
            "invalid --cluster-bottom/--cluster-aspect/--bed-aspect: {e}"
        )),
        e @ FiniteClusterError::NotConverged { .. } => CliError::failure(e.to_string()),
    }
}
