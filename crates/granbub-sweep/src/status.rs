//! The files and folders of a sweep point on disk, and its record `status.json`: what the plan
//! writes for an invalid point and the pool writes for every attempt. The plan and the pool both
//! read them; this module reads neither.

use crate::{write_if_changed, SweepError};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// Status file of a point.
pub const STATUS_JSON: &str = "status.json";
/// Run folder of a point.
pub const RUN_DIR: &str = "run";
/// Log of a point's run.
pub const RUN_LOG: &str = "run.log";
/// Summary of a finished run (in its run folder).
pub const SUMMARY_JSON: &str = "summary.json";
/// Settled-bed cache of a sweep.
pub const CACHE_DIR: &str = "bed-cache";
/// Lock folder of a sweep.
pub const LOCK_DIR: &str = "locks";

/// `status.json` of a point.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Status {
    /// running, done, failed, interrupted, invalid.
    pub state: String,
    /// The error of a failed or invalid point.
    pub error: Option<String>,
    /// Exit code of the run.
    pub exit_code: Option<i32>,
    /// Unix seconds.
    pub started: Option<f64>,
    /// Unix seconds at the end.
    pub finished: Option<f64>,
    /// Wall seconds of the attempt.
    pub wall_seconds: Option<f64>,
    /// Attempts so far.
    pub attempts: u32,
    /// Host that ran it.
    pub host: Option<String>,
    /// `JOBID_INDEX` under Slurm.
    pub slurm_task: Option<String>,
}

impl Status {
    /// The status of an invalid point.
    pub fn invalid(error: String) -> Self {
        Status {
            state: "invalid".into(),
            error: Some(error),
            ..Default::default()
        }
    }
    /// The status as JSON (pretty, newline-terminated).
    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).expect("status serialises") + "\n"
    }
    /// Reads `POINT/status.json` (None if missing or unreadable).
    pub fn load(point_dir: &Path) -> Option<Self> {
        let t = std::fs::read_to_string(point_dir.join(STATUS_JSON)).ok()?;
        serde_json::from_str(&t).ok()
    }
    pub(crate) fn save(&self, point_dir: &Path) -> Result<(), SweepError> {
        write_if_changed(&point_dir.join(STATUS_JSON), &self.to_json()).map(|_| ())
    }
}
