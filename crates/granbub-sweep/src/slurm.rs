//! `granbub sweep slurm`: an sbatch job-array script, one array index per point (the manifest's
//! index), logs per index in `DIR/logs/%A_%a.out`, each task calling
//! `granbub sweep run-one DIR --index $SLURM_ARRAY_TASK_ID` with the absolute path of the granbub
//! binary; `--only-failed` writes the array with just the failed/interrupted indices.

use crate::exec::{point_state, PointState, CACHE_DIR};
use crate::plan::Manifest;
use crate::{write_if_changed, SweepError};
use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

/// The job-array script.
pub const SBATCH_FILE: &str = "sweep.sbatch";
/// Folder of the Slurm logs.
pub const LOG_DIR: &str = "logs";

/// Options of the job array.
#[derive(Debug, Clone, Default)]
pub struct SlurmOptions {
    /// `--partition`.
    pub partition: Option<String>,
    /// `--time` (e.g. `01:00:00`).
    pub time: Option<String>,
    /// `--cpus-per-task` (also passed to each run as `--threads-per-run`).
    pub cpus_per_task: Option<usize>,
    /// Most array tasks running at once (`%K`).
    pub throttle: Option<usize>,
    /// Only the points that failed before.
    pub only_failed: bool,
    /// The granbub executable (made absolute).
    pub exe: PathBuf,
}

/// `0-3,7,9-10` from sorted indices.
pub fn compress(indices: &[usize]) -> String {
    let mut parts = Vec::new();
    let mut i = 0;
    while i < indices.len() {
        let mut j = i;
        while j + 1 < indices.len() && indices[j + 1] == indices[j] + 1 {
            j += 1;
        }
        parts.push(if j == i {
            indices[i].to_string()
        } else {
            format!("{}-{}", indices[i], indices[j])
        });
        i = j + 1;
    }
    parts.join(",")
}

fn quote(s: &str) -> String {
    format!("'{}'", s.replace('\'', "'\\''"))
}

fn abs(p: &Path) -> Result<PathBuf, SweepError> {
    std::fs::canonicalize(p).map_err(|e| SweepError(format!("{}: {e}", p.display())))
}

fn slurm_field(s: &str, what: &str) -> Result<(), SweepError> {
    if s.is_empty()
        || s.chars()
            .any(|c| c.is_whitespace() || c == '\'' || c == '"')
    {
        return Err(SweepError(format!("--{what} {s:?}: must be one word")));
    }
    Ok(())
}

/// Writes `DIR/sweep.sbatch`; returns its path and the array indices.
pub fn write_sbatch(dir: &Path, o: &SlurmOptions) -> Result<(PathBuf, Vec<usize>), SweepError> {
    let m = Manifest::load(dir)?;
    let dir = abs(dir)?;
    let exe = abs(&o.exe)?;
    let indices: Vec<usize> = m
        .points
        .iter()
        .filter(|p| {
            let s = point_state(&dir, p);
            if o.only_failed {
                matches!(s, PointState::Failed(_) | PointState::Interrupted)
            } else {
                !matches!(s, PointState::Invalid(_))
            }
        })
        .map(|p| p.index)
        .collect();
    if indices.is_empty() {
        return Err(SweepError(if o.only_failed {
            "--only-failed: no failed or interrupted points".into()
        } else {
            "no valid points to submit".into()
        }));
    }
    let mut array = compress(&indices);
    if let Some(k) = o.throttle {
        if k == 0 {
            return Err(SweepError("--throttle 0: must be >= 1".into()));
        }
        array.push_str(&format!("%{k}"));
    }
    let logs = dir.join(LOG_DIR);
    std::fs::create_dir_all(&logs).map_err(|e| SweepError(format!("{}: {e}", logs.display())))?;
    let job: String = m
        .name
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || "-_.".contains(c) {
                c
            } else {
                '_'
            }
        })
        .collect();
    let mut s = String::from("#!/bin/bash\n");
    s.push_str(&format!(
        "# granbub sweep `{}`: {} of {} points{} (written by `granbub sweep slurm`)\n",
        m.name,
        indices.len(),
        m.points.len(),
        if o.only_failed { ", failed only" } else { "" }
    ));
    s.push_str(&format!("#SBATCH --job-name=granbub-{job}\n"));
    s.push_str(&format!("#SBATCH --array={array}\n"));
    s.push_str(&format!("#SBATCH --output={}/%A_%a.out\n", logs.display()));
    s.push_str(&format!("#SBATCH --error={}/%A_%a.out\n", logs.display()));
    s.push_str("#SBATCH --ntasks=1\n");
    if let Some(c) = o.cpus_per_task {
        s.push_str(&format!("#SBATCH --cpus-per-task={c}\n"));
    }
    if let Some(p) = &o.partition {
        slurm_field(p, "partition")?;
        s.push_str(&format!("#SBATCH --partition={p}\n"));
    }
    if let Some(t) = &o.time {
        slurm_field(t, "time")?;
        s.push_str(&format!("#SBATCH --time={t}\n"));
    }
    s.push_str("set -euo pipefail\n");
    s.push_str(&format!(
        "export GRANBUB_CACHE=\"${{GRANBUB_CACHE:-{}}}\"\n",
        dir.join(CACHE_DIR).display()
    ));
    let threads = o
        .cpus_per_task
        .map(|c| format!(" --threads-per-run {c}"))
        .unwrap_or_default();
    s.push_str(&format!(
        "exec {} sweep run-one {} --index \"$SLURM_ARRAY_TASK_ID\"{threads}\n",
        quote(&exe.display().to_string()),
        quote(&dir.display().to_string())
    ));
    let path = dir.join(SBATCH_FILE);
    write_if_changed(&path, &s)?;
    Ok((path, indices))
}

/// Submits `script` with `sbatch --parsable` (and `--wait`); returns the job id. `on_id` is
/// called as soon as the id is known (before the wait).
pub fn submit(script: &Path, wait: bool, on_id: &dyn Fn(&str)) -> Result<String, SweepError> {
    let mut cmd = Command::new("sbatch");
    cmd.arg("--parsable");
    if wait {
        cmd.arg("--wait");
    }
    cmd.arg(script)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped());
    let mut child = cmd
        .spawn()
        .map_err(|e| SweepError(format!("sbatch: {e} (is Slurm installed and on PATH?)")))?;
    let mut out = BufReader::new(child.stdout.take().expect("piped"));
    let mut line = String::new();
    let _ = out.read_line(&mut line);
    let id = line.trim().split(';').next().unwrap_or("").to_string();
    if !id.is_empty() {
        on_id(&id);
    }
    let mut rest = String::new();
    let _ = std::io::Read::read_to_string(&mut out, &mut rest);
    let status = child
        .wait_with_output()
        .map_err(|e| SweepError(format!("sbatch: {e}")))?;
    let err = String::from_utf8_lossy(&status.stderr).trim().to_string();
    if id.is_empty() {
        return Err(SweepError(format!("sbatch failed: {err}")));
    }
    if !status.status.success() {
        return Err(SweepError(format!(
            "job {id}: sbatch --wait reports failure ({}){}",
            status.status,
            if err.is_empty() {
                String::new()
            } else {
                format!(": {err}")
            }
        )));
    }
    Ok(id)
}
