//! The gas around the cluster at each checkpoint of a run (`granbub analyze DIR --checkpoints`):
//! every checkpoint's complete state measured again as a metrics frame, with what cluster.csv
//! does not hold: U* and ε in the cells of the cluster's leading part (the highest
//! [`crate::analysis::LEAD_FRACTION`] of its particles) and the fluidization number of that part,
//! u_lead/U_mf,c = U U*_lead / U_mf,c(ε_lead) under the case's drag law (the paper's section 5:
//! a finger rises where the gas through its leading part fluidizes it), and the same for the
//! bulk beneath the cluster, U U*_below / U_mf,b(ε_below) (a stagnant cone rests on bulk that its
//! load keeps from fluidizing).

use crate::case::Case;
use crate::engine::Engine;
use crate::error::SimError;
use crate::observe::Frame;
use crate::output::{self, cluster_fluidization_number};
use crate::restart;
use crate::run::engine_from_checkpoint;
use std::path::Path;

/// One checkpoint's frame.
#[derive(Debug, Clone, serde::Serialize)]
pub struct CheckpointFrame {
    /// Simulated time \[s\].
    pub time: f64,
    /// Centroid height \[m\].
    pub centroid_y: f64,
    /// Vertical extent (5-95 %) over W_c.
    pub extent_over_w_c: f64,
    /// Lead width over W_c.
    pub lead_width_over_w_c: f64,
    /// Mean U* over the cluster cells.
    pub u_c_star: f64,
    /// Mean ε of the cluster cells.
    pub eps_cluster: f64,
    /// u_c/U_mf,c of the whole cluster (U*_c, ε_c).
    pub fluidization_cluster: Option<f64>,
    /// Mean U* over the cluster cells of the leading part.
    pub u_lead_star: f64,
    /// Mean ε of those cells.
    pub eps_lead: f64,
    /// u_lead/U_mf,c (U*_lead, ε_lead).
    pub fluidization_lead: Option<f64>,
    /// Mean U* over the bulk cells beneath the cluster (one W_c below its base, within its
    /// width).
    pub u_below_star: f64,
    /// Mean ε of those cells.
    pub eps_below: f64,
    /// U U*_below / U_mf,b(ε_below) under the case's drag law: whether the bulk under the
    /// cluster is fluidized (above 1) or holds it (below).
    pub fluidization_below: Option<f64>,
}

/// The frames of every valid checkpoint of the coupled run in `dir` that belongs to its
/// case.toml, oldest first (a damaged or foreign checkpoint is skipped and named in the
/// returned warnings).
pub fn checkpoint_frames(dir: &Path) -> Result<(Vec<CheckpointFrame>, Vec<String>), SimError> {
    let case = crate::run::read_run_case(dir)?;
    if !case.gas.enabled {
        return Err(SimError::Input(format!(
            "{}: gas.enabled = false: a run without gas has no gas to measure",
            dir.join(output::CASE_FILE).display()
        )));
    }
    let cdir = dir.join(restart::CHECKPOINT_DIR);
    // the error names the folder
    let paths = granbub_dem::checkpoint::list(&cdir)
        .map_err(|e| SimError::Input(format!("{e} (the run wrote no checkpoint)")))?;
    let mut frames = Vec::new();
    let mut warnings = Vec::new();
    for path in paths {
        match restart::load_file_of_case(&path, &case) {
            Ok(r) => {
                let engine = engine_from_checkpoint(&case, &r, None)?;
                frames.push(measure(&engine, &case));
            }
            Err(why) => warnings.push(format!("{}: skipped: {why}", path.display())),
        }
    }
    if frames.is_empty() {
        return Err(SimError::Input(format!(
            "{}: no valid checkpoint of this run{}",
            cdir.display(),
            warnings
                .first()
                .map_or(String::new(), |w| format!(" ({w})"))
        )));
    }
    Ok((frames, warnings))
}

fn measure(engine: &Engine, case: &Case) -> CheckpointFrame {
    let f = Frame::measure(engine, &[], case);
    let (m, g) = (&f.metrics, f.gas.as_ref());
    let w_c = case.cluster.width;
    let finite = |x: f64| x.is_finite().then_some(x);
    let (u_lead, eps_lead) = g.map_or((f64::NAN, f64::NAN), |g| (g.u_lead_star, g.eps_lead));
    let (u_below, eps_below) = g.map_or((f64::NAN, f64::NAN), |g| (g.u_below_star, g.eps_below));
    let fluidization_below = output::bulk_fluidization_number(case, u_below, eps_below);
    CheckpointFrame {
        time: m.time,
        centroid_y: m.centroid_y,
        extent_over_w_c: m.extent_y / w_c,
        lead_width_over_w_c: m.lead_width / w_c,
        u_c_star: m.u_c_star,
        eps_cluster: m.eps_cluster,
        fluidization_cluster: cluster_fluidization_number(
            case,
            finite(m.u_c_star),
            finite(m.eps_cluster),
        ),
        u_lead_star: u_lead,
        eps_lead,
        fluidization_lead: cluster_fluidization_number(case, finite(u_lead), finite(eps_lead)),
        u_below_star: u_below,
        eps_below,
        fluidization_below,
    }
}
