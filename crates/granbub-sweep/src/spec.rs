//! The sweep file (TOML):
//!
//! ```toml
//! base = "demo"                 # a built-in case (`paper`, `demo`) or a case file (relative to this file)
//! name = "fig4-w025"            # optional, used in job names
//! mode = "grid"                 # "grid" (full grid over [axes], the default) or "points"
//!
//! [set]                         # fixed overrides of every point (like --set)
//! time.end_time = 0.5
//!
//! [axes]                        # each a list or a range {start, stop, step} (stop included)
//! cluster.d_star = [0.5, 1.0, 1.5]
//! cluster.drho_star = { start = 0.5, stop = 1.5, step = 0.25 }
//!
//! # or, with mode = "points":
//! # points = [ { cluster.d_star = 1.75, cluster.drho_star = 0.5 }, ... ]
//!
//! [run]
//! threads = 1                   # threads per run (default: the run's own default)
//! ```
//!
//! Keys are case keys as `--set` takes them; dotted keys may be written bare (nested tables) or
//! quoted (`"cluster.d_star" = [...]`).

use crate::SweepError;
use serde::Deserialize;
use std::path::Path;

/// How the points are formed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Mode {
    /// Every combination of the axes' values (first axis in key order outermost).
    Grid,
    /// The explicit `points` list.
    Points,
}

/// `[run]` of a sweep file.
#[derive(Debug, Clone, Default, PartialEq, Eq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RunSpec {
    /// Threads per run.
    pub threads: Option<usize>,
}

/// A sweep file as written.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SweepFile {
    /// Built-in case name or path of a case file.
    pub base: String,
    /// Optional sweep name.
    #[serde(default)]
    pub name: Option<String>,
    #[serde(default)]
    /// How the points are formed (default: grid with `[axes]`, points with `points`).
    pub mode: Option<Mode>,
    /// Fixed overrides of every point.
    #[serde(default)]
    pub set: toml::Table,
    #[serde(default)]
    /// The axes: case key → list or range of values.
    pub axes: toml::Table,
    #[serde(default)]
    /// Explicit points: case key → value.
    pub points: Vec<toml::Table>,
    #[serde(default)]
    /// The `[run]` section.
    pub run: RunSpec,
}

/// One axis: a case key and its values.
#[derive(Debug, Clone, PartialEq)]
pub struct Axis {
    /// The case key.
    pub key: String,
    /// Its values.
    pub values: Vec<toml::Value>,
}

/// A point: (case key, value) pairs sorted by key.
pub type Params = Vec<(String, toml::Value)>;

/// The sweep with its axes expanded.
#[derive(Debug, Clone)]
pub struct Sweep {
    /// The sweep file.
    pub file: SweepFile,
    /// The swept keys, sorted (the manifest's parameter columns).
    pub keys: Vec<String>,
    /// Fixed overrides, flattened.
    pub fixed: Params,
    /// The points.
    pub points: Vec<Params>,
}

/// Most points a sweep may have.
pub const MAX_POINTS: usize = 100_000;

fn is_range(t: &toml::Table) -> bool {
    t.contains_key("start")
        && t.keys()
            .all(|k| ["start", "stop", "step"].contains(&k.as_str()))
}

fn flatten(t: &toml::Table, prefix: &str, leaf_range: bool, out: &mut Params) {
    for (k, v) in t {
        let key = if prefix.is_empty() {
            k.clone()
        } else {
            format!("{prefix}.{k}")
        };
        match v {
            toml::Value::Table(sub) if !(leaf_range && is_range(sub)) => {
                flatten(sub, &key, leaf_range, out)
            }
            _ => out.push((key, v.clone())),
        }
    }
    out.sort_by(|a, b| a.0.cmp(&b.0));
}

fn num(t: &toml::Table, k: &str, axis: &str) -> Result<f64, SweepError> {
    match t.get(k) {
        Some(toml::Value::Float(f)) => Ok(*f),
        Some(toml::Value::Integer(i)) => Ok(*i as f64),
        Some(v) => Err(SweepError(format!(
            "axes.{axis}.{k} = {v}: expected a number"
        ))),
        None => Err(SweepError(format!(
            "axes.{axis}: a range needs start, stop and step (missing `{k}`)"
        ))),
    }
}

/// Rounds away the float noise of start + i·step (12 significant digits).
fn tidy(x: f64) -> f64 {
    format!("{x:.11e}").parse().unwrap_or(x)
}

fn axis_values(key: &str, v: &toml::Value) -> Result<Vec<toml::Value>, SweepError> {
    match v {
        toml::Value::Array(a) => {
            if a.is_empty() {
                return Err(SweepError(format!("axes.{key}: empty list")));
            }
            Ok(a.clone())
        }
        toml::Value::Table(t) if is_range(t) => {
            let start = num(t, "start", key)?;
            let stop = num(t, "stop", key)?;
            let step = num(t, "step", key)?;
            if !(start.is_finite() && stop.is_finite() && step.is_finite()) {
                return Err(SweepError(format!(
                    "axes.{key}: range values must be finite"
                )));
            }
            if step == 0.0 || (stop - start) * step < 0.0 {
                return Err(SweepError(format!(
                    "axes.{key}: step = {step} does not lead from start = {start} to stop = {stop}"
                )));
            }
            let n = ((stop - start) / step + 1e-9).floor() as usize + 1;
            if n > MAX_POINTS {
                return Err(SweepError(format!(
                    "axes.{key}: {n} values (at most {MAX_POINTS})"
                )));
            }
            let ints = [start, stop, step].iter().all(|x| x.fract() == 0.0)
                && t.values().all(|v| v.is_integer());
            Ok((0..n)
                .map(|i| {
                    let x = tidy(start + i as f64 * step);
                    if ints {
                        toml::Value::Integer(x as i64)
                    } else {
                        toml::Value::Float(x)
                    }
                })
                .collect())
        }
        other => Err(SweepError(format!(
            "axes.{key} = {other}: expected a list [..] or a range {{start, stop, step}}"
        ))),
    }
}

/// Largest sweep file read (they are a few kB; `/dev/zero` is refused, not read forever).
pub const MAX_SWEEP_FILE_BYTES: u64 = 1 << 20;

fn read_capped(path: &Path) -> Result<String, SweepError> {
    use std::io::Read;
    let bad = |why: String| SweepError(format!("{}: {why}", path.display()));
    let f = std::fs::File::open(path).map_err(|e| bad(e.to_string()))?;
    let mut b = Vec::new();
    f.take(MAX_SWEEP_FILE_BYTES + 1)
        .read_to_end(&mut b)
        .map_err(|e| bad(e.to_string()))?;
    if b.len() as u64 > MAX_SWEEP_FILE_BYTES {
        return Err(bad(format!(
            "larger than {} MiB (a sweep file is a few kB): is it the right file?",
            MAX_SWEEP_FILE_BYTES >> 20
        )));
    }
    String::from_utf8(b).map_err(|e| bad(format!("not UTF-8 text ({e})")))
}

impl Sweep {
    /// Reads and expands a sweep file.
    pub fn load(path: &Path) -> Result<Self, SweepError> {
        let text = read_capped(path)?;
        Self::parse(&text).map_err(|e| SweepError(format!("{}: {}", path.display(), e.0)))
    }

    /// Parses and expands a sweep file's text.
    pub fn parse(text: &str) -> Result<Self, SweepError> {
        let file: SweepFile =
            toml::from_str(text).map_err(|e| SweepError(e.message().replace('\n', " ")))?;
        let mut fixed = Params::new();
        flatten(&file.set, "", false, &mut fixed);
        let mode = file.mode.unwrap_or(if file.points.is_empty() {
            Mode::Grid
        } else {
            Mode::Points
        });
        let (keys, points) = match mode {
            Mode::Grid => {
                if !file.points.is_empty() {
                    return Err(SweepError(
                        "mode = \"grid\" takes [axes], not `points` (use mode = \"points\")".into(),
                    ));
                }
                let mut raw = Params::new();
                flatten(&file.axes, "", true, &mut raw);
                if raw.is_empty() {
                    return Err(SweepError(
                        "no axes: give [axes] (a list or {start, stop, step} per case key) or `points`"
                            .into(),
                    ));
                }
                let axes: Vec<Axis> = raw
                    .iter()
                    .map(|(k, v)| {
                        Ok(Axis {
                            key: k.clone(),
                            values: axis_values(k, v)?,
                        })
                    })
                    .collect::<Result<_, SweepError>>()?;
                let total = axes
                    .iter()
                    .try_fold(1usize, |n, a| n.checked_mul(a.values.len()))
                    .filter(|&n| n <= MAX_POINTS)
                    .ok_or_else(|| SweepError(format!("more than {MAX_POINTS} points")))?;
                let mut points = Vec::with_capacity(total);
                for mut i in 0..total {
                    let mut p = vec![(String::new(), toml::Value::Boolean(false)); axes.len()];
                    for (a, axis) in axes.iter().enumerate().rev() {
                        let n = axis.values.len();
                        p[a] = (axis.key.clone(), axis.values[i % n].clone());
                        i /= n;
                    }
                    points.push(p);
                }
                (axes.into_iter().map(|a| a.key).collect::<Vec<_>>(), points)
            }
            Mode::Points => {
                if !file.axes.is_empty() {
                    return Err(SweepError(
                        "mode = \"points\" takes `points`, not [axes]".into(),
                    ));
                }
                if file.points.is_empty() {
                    return Err(SweepError(
                        "mode = \"points\" needs a non-empty `points` list".into(),
                    ));
                }
                let mut keys: Vec<String> = Vec::new();
                let mut points = Vec::new();
                for (i, t) in file.points.iter().enumerate() {
                    let mut p = Params::new();
                    flatten(t, "", false, &mut p);
                    if p.is_empty() {
                        return Err(SweepError(format!("points[{i}]: empty point")));
                    }
                    for (k, _) in &p {
                        if !keys.contains(k) {
                            keys.push(k.clone());
                        }
                    }
                    points.push(p);
                }
                keys.sort();
                (keys, points)
            }
        };
        // a key the case does not know would make every point invalid: an error of the file
        let swept = if mode == Mode::Grid {
            "[axes]"
        } else {
            "points"
        };
        for (k, what) in keys
            .iter()
            .map(|k| (k, swept))
            .chain(fixed.iter().map(|(k, _)| (k, "[set]")))
        {
            granbub_sim::case::check_key(k).map_err(|e| SweepError(format!("{what} {}", e.0)))?;
        }
        for (k, _) in &fixed {
            if keys.contains(k) {
                return Err(SweepError(format!(
                    "`{k}` is both in [set] and swept; give it in one place"
                )));
            }
        }
        Ok(Sweep {
            file,
            keys,
            fixed,
            points,
        })
    }
}

/// `key=value` as `--set` takes it.
pub fn set_arg(key: &str, v: &toml::Value) -> String {
    format!("{key}={v}")
}
