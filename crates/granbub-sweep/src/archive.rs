//! The small results of a sweep's finished points, copied out of the sweep's folder and back in.
//!
//! - [`export_points`] copies, for each finished point, `POINT/case.toml` (the point's resolved
//!   case) and the run's summary.json, cluster.csv, gas_profile.csv and time strip to
//!   `ROOT/points/NAME/` (e.g. `docs/reproduction/fig4-reduced/`, to ship them with a
//!   repository); never checkpoints, settled beds, logs or VTK.
//! - [`seed`] puts such an export back into a freshly planned folder of the same sweep: a new
//!   machine, or a clean clone of the repository, then counts those points as finished and runs
//!   only the others. A point is seeded only when the export holds its own resolved case and that
//!   case is the planned one in every key but `name` and `time.end_time`, and when its run did
//!   not stop at an end time short of the plan's (an export holds no checkpoint to continue
//!   from: such a point runs again from the start). A point with a run folder here is left
//!   alone: the local run wins. The seeded run folder gets the exported case as its
//!   `case.toml`, so that it is a run folder `granbub analyze` and `render` read.

use crate::exec::{planned_end_time, RUN_DIR, SUMMARY_JSON};
use crate::plan::{Manifest, POINTS_DIR};
use crate::SweepError;
use std::path::Path;

/// The point's resolved case in its folder and in an export.
pub const POINT_CASE: &str = "case.toml";

/// The files of a finished run that an export holds (those that exist).
pub const RUN_FILES: [&str; 5] = [
    SUMMARY_JSON,
    granbub_sim::output::CLUSTER_CSV,
    granbub_sim::output::PROFILE_CSV,
    granbub_sim::output::PARTS_CSV,
    "time_strip.png",
];

/// Written into the run folder of a seeded point: where its files came from.
pub const SEEDED_FROM: &str = "seeded_from.txt";

/// Copies `from` to `to` (atomically, creating the folder) unless `to` already holds the same
/// bytes.
pub fn copy_if_changed(from: &Path, to: &Path) -> Result<(), SweepError> {
    let bytes = std::fs::read(from).map_err(|e| SweepError(format!("{}: {e}", from.display())))?;
    if std::fs::read(to).ok().as_deref() == Some(bytes.as_slice()) {
        return Ok(());
    }
    let io = |e: std::io::Error| SweepError(format!("{}: {e}", to.display()));
    if let Some(d) = to.parent() {
        std::fs::create_dir_all(d).map_err(io)?;
    }
    granbub_dem::io::write_atomic_bytes(to, &bytes).map_err(io)
}

/// Copies the small files of every finished point of the sweep in `dir` to `root/points/NAME/`;
/// returns the number of files.
pub fn export_points(dir: &Path, m: &Manifest, root: &Path) -> Result<usize, SweepError> {
    let mut n = 0;
    for p in &m.points {
        let pdir = Manifest::point_dir(dir, p);
        let run = pdir.join(RUN_DIR);
        if !run.join(SUMMARY_JSON).exists() {
            continue;
        }
        let to = root.join(POINTS_DIR).join(&p.name);
        let files = std::iter::once(pdir.join(POINT_CASE))
            .chain(RUN_FILES.iter().map(|f| run.join(f)))
            .filter(|f| f.is_file());
        for f in files {
            copy_if_changed(&f, &to.join(f.file_name().expect("a file name")))?;
            n += 1;
        }
    }
    Ok(n)
}

/// What [`seed`] did.
#[derive(Debug, Default, Clone, PartialEq)]
pub struct Seeded {
    /// The points seeded now.
    pub seeded: Vec<String>,
    /// The points of the export not seeded, each with the reason.
    pub skipped: Vec<(String, String)>,
}

/// Seeds the finished points of the export `root` (written by [`export_points`]) into the
/// sweep in `dir` (see the module's rules).
pub fn seed(dir: &Path, m: &Manifest, root: &Path) -> Result<Seeded, SweepError> {
    let mut out = Seeded::default();
    for p in m.points.iter().filter(|p| p.valid) {
        let src = root.join(POINTS_DIR).join(&p.name);
        if !src.join(SUMMARY_JSON).is_file() {
            continue;
        }
        let pdir = Manifest::point_dir(dir, p);
        let run = pdir.join(RUN_DIR);
        if run.join(SUMMARY_JSON).exists() {
            continue; // finished here, or seeded before
        }
        let mut skip = |why: String| out.skipped.push((p.name.clone(), why));
        if run.exists() {
            skip("a run of it is here already (kept; it continues from its checkpoint)".into());
            continue;
        }
        let exported = src.join(POINT_CASE);
        if !exported.is_file() {
            skip(format!(
                "the export holds no {POINT_CASE} of the point (an export of an older granbub); it runs here"
            ));
            continue;
        }
        let planned = pdir.join(POINT_CASE);
        if let Some(key) = differing_key(&exported, &planned)? {
            skip(format!(
                "the exported run is of another case (`{key}` differs from {}); it runs here",
                planned.display()
            ));
            continue;
        }
        let summary = granbub_sim::output::Summary::read(&src.join(SUMMARY_JSON))
            .map_err(|e| SweepError(format!("{}: {e}", src.join(SUMMARY_JSON).display())))?
            .summary;
        let end_time = planned_end_time(&pdir)
            .ok_or_else(|| SweepError(format!("{}: not a valid case file", planned.display())))?;
        if summary.ended_short_of(end_time) {
            skip(format!(
                "its run ended at {:.3} s of the planned {end_time} s and an export holds no checkpoint to continue from; it runs here from the start",
                summary.simulated_time
            ));
            continue;
        }
        for f in RUN_FILES
            .iter()
            .map(|f| src.join(f))
            .filter(|f| f.is_file())
        {
            copy_if_changed(&f, &run.join(f.file_name().expect("a file name")))?;
        }
        // the case the run was made with, as a run folder holds it (`granbub analyze` reads it)
        copy_if_changed(&exported, &run.join(POINT_CASE))?;
        crate::write_if_changed(&run.join(SEEDED_FROM), &format!("{}\n", src.display()))?;
        out.seeded.push(p.name.clone());
    }
    Ok(out)
}

fn read(p: &Path) -> Result<String, SweepError> {
    std::fs::read_to_string(p).map_err(|e| SweepError(format!("{}: {e}", p.display())))
}

/// The first key (dotted) in which the case files `a` and `b` differ, `name` and
/// `time.end_time` left out; None when they are the same case.
fn differing_key(a: &Path, b: &Path) -> Result<Option<String>, SweepError> {
    let table = |p: &Path| -> Result<Vec<(String, String)>, SweepError> {
        let t: toml::Table = read(p)?
            .parse()
            .map_err(|e| SweepError(format!("{}: {e}", p.display())))?;
        let mut flat = Vec::new();
        flatten("", &toml::Value::Table(t), &mut flat);
        flat.retain(|(k, _)| k != "name" && k != "time.end_time");
        flat.sort();
        Ok(flat)
    };
    let (ta, tb) = (table(a)?, table(b)?);
    let mut keys: Vec<&String> = ta.iter().chain(&tb).map(|(k, _)| k).collect();
    keys.sort();
    keys.dedup();
    let value =
        |t: &[(String, String)], k: &str| t.iter().find(|(kk, _)| kk == k).map(|(_, v)| v.clone());
    Ok(keys
        .into_iter()
        .find(|k| value(&ta, k) != value(&tb, k))
        .cloned())
}

/// The leaves of a TOML value as (dotted key, value as TOML text).
fn flatten(prefix: &str, v: &toml::Value, out: &mut Vec<(String, String)>) {
    match v {
        toml::Value::Table(t) => {
            for (k, v) in t {
                let key = if prefix.is_empty() {
                    k.clone()
                } else {
                    format!("{prefix}.{k}")
                };
                flatten(&key, v, out);
            }
        }
        leaf => out.push((prefix.to_string(), leaf.to_string())),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn write(dir: &Path, name: &str, text: &str) -> std::path::PathBuf {
        let p = dir.join(name);
        std::fs::write(&p, text).unwrap();
        p
    }

    #[test]
    fn cases_that_differ_only_in_name_and_end_time_are_the_same_case() {
        let tmp = tempfile::tempdir().unwrap();
        let a = write(
            tmp.path(),
            "a.toml",
            "name = \"x__end_time=2\"\nseed = 1\n[time]\nend_time = 2.0\ndt_factor = 0.15\n[cluster]\nd_star = 1.5\n",
        );
        let b = write(
            tmp.path(),
            "b.toml",
            "name = \"x__end_time=8\"\nseed = 1\n[cluster]\nd_star = 1.5\n[time]\ndt_factor = 0.15\nend_time = 8.0\n",
        );
        assert_eq!(differing_key(&a, &b).unwrap(), None);
        let c = write(
            tmp.path(),
            "c.toml",
            "name = \"x\"\nseed = 1\n[cluster]\nd_star = 1.25\n[time]\ndt_factor = 0.15\n",
        );
        assert_eq!(
            differing_key(&a, &c).unwrap().as_deref(),
            Some("cluster.d_star")
        );
        // a key only one of them has
        let d = write(
            tmp.path(),
            "d.toml",
            "seed = 1\n[cluster]\nd_star = 1.5\n[time]\ndt_factor = 0.15\n[gas]\nenabled = false\n",
        );
        assert_eq!(
            differing_key(&a, &d).unwrap().as_deref(),
            Some("gas.enabled")
        );
    }
}
