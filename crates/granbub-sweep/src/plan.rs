//! `granbub sweep plan`: one fully resolved case per point, a stable name per point, the manifest.
//!
//! Layout of a sweep folder:
//! - `manifest.json`, `manifest.csv`: every point (index, name, parameters, validity, d*, Δρ*, W*,
//!   analytic regime, bulk-bed key);
//! - `sweep.toml`: the sweep file as planned;
//! - `points/NAME/case.toml`: the point's resolved case (absent for an invalid point, whose
//!   `status.json` says why);
//! - `points/NAME/run/`: the run's outputs (`summary.json` = finished), `points/NAME/run.log`,
//!   `points/NAME/status.json` (state, error, wall time);
//! - `bed-cache/`: the settled bulk beds shared by the points; `logs/`: Slurm logs.
//!
//! **Names** are the swept parameters, `key=value` joined by `__` (`d_star=1.5__drho_star=0.9`),
//! with the last segment of each key when that is unique among the swept keys and the full key
//! otherwise. Values are written in Rust's shortest round-trip form, so distinct values give
//! distinct names. A name gets a suffix `__h` + 8 hex digits of a hash of the full parameters
//! when it is lossy: a value needed characters outside `[A-Za-z0-9.+-]` replaced, or the name
//! was longer than [`MAX_NAME`] and was cut. Names therefore depend only on the point itself (and
//! the set of swept keys), never on the other points, and are stable across re-plans.

use crate::spec::{set_arg, Params, Sweep};
use crate::{write_if_changed, SweepError};
use granbub_sim::Case;
use serde::{Deserialize, Serialize};
use std::collections::{BTreeMap, HashSet};
use std::path::{Path, PathBuf};

/// Longest point name before it is cut and hashed.
pub const MAX_NAME: usize = 120;
/// Manifest file names.
pub const MANIFEST_JSON: &str = "manifest.json";
/// The manifest as a table.
pub const MANIFEST_CSV: &str = "manifest.csv";
/// Folder of the points.
pub const POINTS_DIR: &str = "points";

/// One point of the manifest.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PointEntry {
    /// Index of the point.
    pub index: usize,
    /// Name of the point (its folder).
    pub name: String,
    /// Swept parameters (case key → value as TOML text).
    pub params: BTreeMap<String, String>,
    /// Whether the case resolved and validated.
    pub valid: bool,
    /// Why the case does not resolve or validate.
    pub error: Option<String>,
    /// d* = d_c/d_b.
    pub d_star: Option<f64>,
    /// Δρ* = (ρ_c − ρ_g)/(ρ_b − ρ_g).
    pub drho_star: Option<f64>,
    /// W* = W_c/W.
    pub w_star: Option<f64>,
    /// The model's regime (Fig. 4).
    pub analytic_regime: Option<String>,
    /// The model's U_c* (Eq. 3.3).
    pub u_c_star_model: Option<f64>,
    /// Key of the settled bulk bed (points with equal keys share one bed).
    pub bulk_key: Option<String>,
    /// Particles and estimated wall seconds of the run (`granbub check`'s estimate).
    #[serde(default)]
    pub particles: Option<usize>,
    #[serde(default)]
    /// Estimated wall seconds of the run.
    pub estimated_wall_seconds: Option<f64>,
}

/// `manifest.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Manifest {
    /// Manifest format version.
    pub version: u32,
    /// Name of the sweep.
    pub name: String,
    /// The sweep file (absolute path).
    pub sweep_file: String,
    /// The base case.
    pub base: String,
    /// The swept keys (the parameter columns).
    pub keys: Vec<String>,
    /// Fixed overrides of every point.
    pub set: Vec<String>,
    /// Threads per run from the sweep file's `[run]`.
    pub threads: Option<usize>,
    /// The points.
    pub points: Vec<PointEntry>,
}

impl Manifest {
    /// Reads `DIR/manifest.json`.
    pub fn load(dir: &Path) -> Result<Self, SweepError> {
        let p = dir.join(MANIFEST_JSON);
        let text = std::fs::read_to_string(&p).map_err(|e| {
            SweepError(format!(
                "{}: {e} (is {} a planned sweep? run `granbub sweep plan` first)",
                p.display(),
                dir.display()
            ))
        })?;
        serde_json::from_str(&text).map_err(|e| SweepError(format!("{}: {e}", p.display())))
    }

    /// The folder of a point.
    pub fn point_dir(dir: &Path, p: &PointEntry) -> PathBuf {
        dir.join(POINTS_DIR).join(&p.name)
    }
}

fn fnv(s: &str) -> u64 {
    let mut h: u64 = 0xcbf29ce484222325;
    for b in s.bytes() {
        h ^= b as u64;
        h = h.wrapping_mul(0x100000001b3);
    }
    h
}

fn value_text(v: &toml::Value) -> String {
    match v {
        toml::Value::Float(f) => format!("{f}"),
        toml::Value::Integer(i) => i.to_string(),
        toml::Value::Boolean(b) => b.to_string(),
        toml::Value::String(s) => s.clone(),
        other => other.to_string(),
    }
}

fn short_keys(keys: &[String]) -> BTreeMap<String, String> {
    let last = |k: &str| k.rsplit('.').next().unwrap_or(k).to_string();
    keys.iter()
        .map(|k| {
            let l = last(k);
            let unique = keys.iter().filter(|o| last(o) == l).count() == 1;
            (k.clone(), if unique { l } else { k.clone() })
        })
        .collect()
}

/// The stable name of a point (see the module docs).
pub fn point_name(params: &Params, keys: &[String]) -> String {
    let short = short_keys(keys);
    let mut lossy = false;
    let parts: Vec<String> = params
        .iter()
        .map(|(k, v)| {
            let raw = value_text(v);
            let clean: String = raw
                .chars()
                .map(|c| {
                    if c.is_ascii_alphanumeric() || ".+-".contains(c) {
                        c
                    } else {
                        '_'
                    }
                })
                .collect();
            if clean != raw || clean.is_empty() || clean.starts_with('.') {
                lossy = true;
            }
            format!(
                "{}={clean}",
                short.get(k).map_or(k.as_str(), |s| s.as_str())
            )
        })
        .collect();
    let mut name = parts.join("__");
    if name.len() > MAX_NAME {
        name.truncate(MAX_NAME);
        lossy = true;
    }
    if lossy {
        let canon: String = params.iter().map(|(k, v)| format!("{k}={v};")).collect();
        name = format!("{name}__h{:08x}", fnv(&canon) as u32);
    }
    name
}

/// Resolves the case of a point: base + fixed overrides + the point's values.
pub fn resolve(sweep: &Sweep, base_dir: &Path, params: &Params) -> Result<Case, String> {
    let sets: Vec<String> = sweep
        .fixed
        .iter()
        .chain(params.iter())
        .map(|(k, v)| set_arg(k, v))
        .collect();
    let base = &sweep.file.base;
    let case = if granbub_sim::case::BUILTIN.contains(&base.as_str()) {
        Case::builtin_with(base, &sets)
    } else {
        let path = base_dir.join(base);
        let text = std::fs::read_to_string(&path).map_err(|e| {
            format!(
                "base = {base:?}: not a built-in case ({}) and {}: {e}",
                granbub_sim::case::BUILTIN.join(", "),
                path.display()
            )
        })?;
        Case::from_toml_str(&text, &sets)
    };
    case.map_err(|e| e.0)
}

/// What a plan did.
#[derive(Debug, Clone, Default)]
pub struct PlanReport {
    /// Points planned.
    pub points: usize,
    /// Invalid points.
    pub invalid: usize,
    /// Case files written or changed.
    pub written: usize,
    /// Points whose case changed and whose previous run was moved to `run.old`.
    pub stale: Vec<String>,
    /// Points whose case changed in `time.end_time` alone: their runs are kept (continued to
    /// a later end time, finished at an earlier one).
    pub end_time_changed: Vec<String>,
    /// Point folders moved to a new name because their swept `time.end_time` changed (old, new).
    pub renamed: Vec<(String, String)>,
}

fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

fn opt(x: Option<f64>) -> String {
    x.map(|v| format!("{v}")).unwrap_or_default()
}

/// Refuses to re-plan a sweep while a pool (`granbub sweep run`, `granbub reproduce`) works on
/// it: the plan would move a live point's run aside.
pub fn refuse_while_a_pool_runs(dir: &Path) -> Result<(), SweepError> {
    let locks = dir.join(crate::status::LOCK_DIR);
    if !locks.join(POOL_LOCK).exists() {
        return Ok(());
    }
    match granbub_sim::lock::lock_file(&locks, POOL_LOCK) {
        Err(granbub_sim::lock::LockError::Busy { pid, .. }) => Err(SweepError(format!(
            "{}: a `granbub sweep run` or `granbub reproduce` ({}) works on this sweep now; plan again once it has stopped",
            dir.display(),
            pid.map_or("pid unknown".to_string(), |p| format!("pid {p}"))
        ))),
        _ => Ok(()),
    }
}

/// The pool's lock file in `DIR/locks/`.
pub const POOL_LOCK: &str = "pool.lock";

/// Refuses a folder that holds a run (`granbub run`'s case.toml beside its summary.json,
/// cluster.csv or checkpoints/): planning a sweep there would overwrite the run's case.toml,
/// after which it could not be resumed.
pub fn refuse_run_folder(dir: &Path) -> Result<(), SweepError> {
    use granbub_sim::output;
    let run = dir.join(output::CASE_FILE).is_file()
        && (dir.join(output::SUMMARY_JSON).exists()
            || dir.join(output::CLUSTER_CSV).exists()
            || dir.join(granbub_sim::restart::CHECKPOINT_DIR).exists());
    if run {
        return Err(SweepError(format!(
            "--out {}: holds a run (case.toml with its checkpoints or results), not a sweep; a sweep there would overwrite the run's case.toml: give another folder",
            dir.display()
        )));
    }
    Ok(())
}

/// Plans `sweep_path` into `out` (idempotent: unchanged files are not touched). A folder that
/// holds the plan of another sweep file, or points with runs that the new plan would drop, is
/// refused (see [`plan_with`]).
pub fn plan(sweep_path: &Path, out: &Path) -> Result<(Manifest, PlanReport), SweepError> {
    plan_with(sweep_path, out, false)
}

/// The case key whose change keeps a point's run (the run is continued to the new end time,
/// or stays finished if it already went past it: [`crate::exec::extend_to`]).
pub const END_TIME_KEY: &str = "time.end_time";

/// A point's parameters without its end time.
fn params_but_end_time(p: &PointEntry) -> BTreeMap<&str, &str> {
    p.params
        .iter()
        .filter(|(k, _)| k.as_str() != END_TIME_KEY)
        .map(|(k, v)| (k.as_str(), v.as_str()))
        .collect()
}

/// The points of the old manifest in `out` that the new plan renames only because their swept
/// `time.end_time` changed: (old name, new name), for each new point without a folder that has
/// exactly one such old point with a run folder. Their folders move to the new names, runs
/// included, so a longer end time continues a run instead of starting it anew.
fn end_time_renames(
    old: &Manifest,
    out: &Path,
    abs: &Path,
    new: &[PointEntry],
) -> Vec<(String, String)> {
    if old.sweep_file != abs.display().to_string() {
        return Vec::new();
    }
    let names: HashSet<&str> = new.iter().map(|p| p.name.as_str()).collect();
    let dropped: Vec<&PointEntry> = old
        .points
        .iter()
        .filter(|p| !names.contains(p.name.as_str()))
        .filter(|p| Manifest::point_dir(out, p).join("run").exists())
        .collect();
    let mut renames = Vec::new();
    for e in new.iter().filter(|e| !Manifest::point_dir(out, e).exists()) {
        let key = params_but_end_time(e);
        let same: Vec<&&PointEntry> = dropped
            .iter()
            .filter(|o| params_but_end_time(o) == key)
            .collect();
        if let [o] = same.as_slice() {
            if !renames.iter().any(|(n, _): &(String, String)| n == &o.name) {
                renames.push((o.name.clone(), e.name.clone()));
            }
        }
    }
    renames
}

/// Whether two cases differ in `time.end_time` alone (and in the name, which holds the end
/// time where that is swept).
fn differ_in_end_time_only(old_text: &str, new: &Case) -> bool {
    match Case::from_toml_str(old_text, &[]) {
        Ok(mut old) => {
            old.time.end_time = new.time.end_time;
            old.name.clone_from(&new.name);
            old == *new
        }
        Err(_) => false,
    }
}

/// Refuses to re-plan `out`, whose manifest is `old`, when that comes from another sweep file or
/// when points that have a run (finished or not) would leave the manifest (a point renamed only
/// by a new end time, in `renamed`, keeps its run and does not count).
fn check_replan(
    old: &Manifest,
    out: &Path,
    abs: &Path,
    new: &[PointEntry],
    renamed: &[(String, String)],
) -> Result<(), SweepError> {
    let keep: HashSet<&str> = new
        .iter()
        .map(|p| p.name.as_str())
        .chain(renamed.iter().map(|(o, _)| o.as_str()))
        .collect();
    let with_run = |p: &&PointEntry| Manifest::point_dir(out, p).join("run").exists();
    let dropped: Vec<&PointEntry> = old
        .points
        .iter()
        .filter(|p| !keep.contains(p.name.as_str()))
        .filter(with_run)
        .collect();
    let other_file = old.sweep_file != abs.display().to_string();
    if other_file || !dropped.is_empty() {
        let finished = old
            .points
            .iter()
            .filter(|p| {
                Manifest::point_dir(out, p)
                    .join("run")
                    .join(crate::status::SUMMARY_JSON)
                    .exists()
            })
            .count();
        return Err(SweepError(format!(
            "--out {}: holds the sweep planned from {} ({} points, {finished} finished){}; choose another --out, or pass --force to re-plan it (the old points stay on disk but leave the manifest)",
            out.display(),
            old.sweep_file,
            old.points.len(),
            if dropped.is_empty() {
                String::new()
            } else {
                format!(
                    ", and {} point(s) with a run would leave the manifest (e.g. {})",
                    dropped.len(),
                    dropped[0].name
                )
            }
        )));
    }
    Ok(())
}

/// [`plan`], with `force`: re-plan a folder that holds another sweep's plan.
pub fn plan_with(
    sweep_path: &Path,
    out: &Path,
    force: bool,
) -> Result<(Manifest, PlanReport), SweepError> {
    refuse_run_folder(out)?;
    refuse_while_a_pool_runs(out)?;
    let sweep = Sweep::load(sweep_path)?;
    let abs = std::fs::canonicalize(sweep_path)
        .map_err(|e| SweepError(format!("{}: {e}", sweep_path.display())))?;
    let base_dir = abs.parent().unwrap_or(Path::new(".")).to_path_buf();
    let name = sweep.file.name.clone().unwrap_or_else(|| {
        abs.file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_else(|| "sweep".into())
    });
    let mut entries = Vec::new();
    let mut cases = Vec::new();
    let mut seen = HashSet::new();
    for (index, params) in sweep.points.iter().enumerate() {
        let pname = point_name(params, &sweep.keys);
        if !seen.insert(pname.clone()) {
            return Err(SweepError(format!(
                "point {index} ({pname}) repeats an earlier point"
            )));
        }
        let resolved = resolve(&sweep, &base_dir, params);
        let mut e = PointEntry {
            index,
            name: pname.clone(),
            params: params
                .iter()
                .map(|(k, v)| (k.clone(), v.to_string()))
                .collect(),
            valid: resolved.is_ok(),
            error: resolved.as_ref().err().cloned(),
            d_star: None,
            drho_star: None,
            w_star: None,
            analytic_regime: None,
            u_c_star_model: None,
            bulk_key: None,
            particles: None,
            estimated_wall_seconds: None,
        };
        let case = resolved.ok().map(|mut c| {
            c.name = pname.clone();
            let d = c.derived();
            e.d_star = Some(d.d_star);
            e.drho_star = Some(d.drho_star);
            e.w_star = Some(d.w_star);
            e.analytic_regime = d.analytic_regime.clone();
            e.u_c_star_model = d.u_c_star_model;
            e.particles = Some(d.particles);
            e.estimated_wall_seconds = Some(d.estimated_wall_seconds);
            e.bulk_key = Some(granbub_sim::prepare::bulk_cache_key(&c));
            c
        });
        entries.push(e);
        cases.push(case);
    }
    let manifest = Manifest {
        version: 1,
        name,
        sweep_file: abs.display().to_string(),
        base: sweep.file.base.clone(),
        keys: sweep.keys.clone(),
        set: sweep.fixed.iter().map(|(k, v)| set_arg(k, v)).collect(),
        threads: sweep.file.run.threads,
        points: entries,
    };
    // the plan this one replaces (`force` re-plans as if there were none)
    let replaced = if force || !out.join(MANIFEST_JSON).exists() {
        None
    } else {
        Some(Manifest::load(out)?)
    };
    let renames = replaced.as_ref().map_or_else(Vec::new, |o| {
        end_time_renames(o, out, &abs, &manifest.points)
    });
    if let Some(o) = &replaced {
        check_replan(o, out, &abs, &manifest.points, &renames)?;
    }
    let io = |p: &Path, e: std::io::Error| SweepError(format!("{}: {e}", p.display()));
    std::fs::create_dir_all(out.join(POINTS_DIR)).map_err(|e| io(out, e))?;
    let mut report = PlanReport {
        points: manifest.points.len(),
        ..Default::default()
    };
    for (from, to) in &renames {
        let (a, b) = (
            out.join(POINTS_DIR).join(from),
            out.join(POINTS_DIR).join(to),
        );
        // never under a process that runs the point now: a sweep (the point's lock) or a
        // `granbub resume` of its run folder (the run's lock)
        let busy = |er: granbub_sim::lock::LockError| {
            SweepError(format!(
                "{}: its end time changed ({to}), but it is running now ({er}); plan again once it has stopped",
                a.display()
            ))
        };
        let lock = granbub_sim::lock::lock_dir(&a).map_err(busy)?;
        let run = a.join("run");
        let run_lock = if run.is_dir() {
            Some(granbub_sim::lock::lock_dir(&run).map_err(busy)?)
        } else {
            None
        };
        std::fs::rename(&a, &b).map_err(|er| io(&a, er))?;
        drop((run_lock, lock));
        report.renamed.push((from.clone(), to.clone()));
    }
    for (e, case) in manifest.points.iter().zip(&cases) {
        let pdir = Manifest::point_dir(out, e);
        std::fs::create_dir_all(&pdir).map_err(|er| io(&pdir, er))?;
        match case {
            Some(c) => {
                let path = pdir.join("case.toml");
                let old = std::fs::read_to_string(&path).ok();
                let text = c.to_toml();
                let end_time_only = old
                    .as_deref()
                    .is_some_and(|o| o != text && differ_in_end_time_only(o, c));
                if end_time_only {
                    // the run is kept: continued to a later end time, finished at an earlier one
                    write_if_changed(&path, &text)?;
                    report.written += 1;
                    report.end_time_changed.push(e.name.clone());
                } else if old.as_deref() != Some(text.as_str()) {
                    let run = pdir.join("run");
                    if old.is_some() && run.exists() {
                        let old_run = pdir.join("run.old");
                        let _ = std::fs::remove_dir_all(&old_run);
                        std::fs::rename(&run, &old_run).map_err(|er| io(&run, er))?;
                        report.stale.push(e.name.clone());
                    }
                    let st = pdir.join(crate::status::STATUS_JSON);
                    if st.exists() {
                        std::fs::remove_file(&st).map_err(|er| io(&st, er))?;
                    }
                    write_if_changed(&path, &text)?;
                    report.written += 1;
                }
            }
            None => {
                report.invalid += 1;
                let status = crate::status::Status::invalid(e.error.clone().unwrap_or_default());
                let st = pdir.join(crate::status::STATUS_JSON);
                if write_if_changed(&st, &status.to_json())? {
                    report.written += 1;
                }
                let case = pdir.join("case.toml");
                if case.exists() {
                    std::fs::remove_file(&case).map_err(|er| io(&case, er))?;
                }
            }
        }
    }
    let json = serde_json::to_string_pretty(&manifest).expect("manifest serialises") + "\n";
    write_if_changed(&out.join(MANIFEST_JSON), &json)?;
    let mut csv = String::from("index,name");
    for k in &manifest.keys {
        csv.push(',');
        csv.push_str(&csv_field(k));
    }
    csv.push_str(",valid,d_star,drho_star,w_star,analytic_regime,u_c_star_model,bulk_key,error\n");
    for e in &manifest.points {
        csv.push_str(&format!("{},{}", e.index, csv_field(&e.name)));
        for k in &manifest.keys {
            csv.push(',');
            csv.push_str(&csv_field(e.params.get(k).map_or("", |s| s.as_str())));
        }
        csv.push_str(&format!(
            ",{},{},{},{},{},{},{},{}\n",
            e.valid,
            opt(e.d_star),
            opt(e.drho_star),
            opt(e.w_star),
            e.analytic_regime.as_deref().unwrap_or(""),
            opt(e.u_c_star_model),
            e.bulk_key.as_deref().unwrap_or(""),
            csv_field(e.error.as_deref().unwrap_or(""))
        ));
    }
    write_if_changed(&out.join(MANIFEST_CSV), &csv)?;
    let text = std::fs::read_to_string(sweep_path).map_err(|e| io(sweep_path, e))?;
    write_if_changed(&out.join("sweep.toml"), &text)?;
    Ok((manifest, report))
}
