//! Runs side by side (`granbub compare DIR...`): one row per run folder with what the paper's
//! results depend on (regime, centroid rise, rise speed, U_c*, ε_b, ε_c) and the cost (dt, steps,
//! wall time), and one figure of the centroid's rise (ȳ(t) − ȳ(0))/W_c of every run. For
//! convergence studies (the time step, a grid, two scales) and seed spreads.

use crate::analysis::{from_csv, FrameMetrics};
use crate::case::Case;
use crate::output::{self, Summary};
use crate::render::{draw_legend, labelled_line, msg};
use granbub_plot::font::FAMILY;
use granbub_plot::render::{render, Figure};
use granbub_plot::style::{tick_label, SERIES};
use plotters::coord::Shift;
use plotters::prelude::*;
use serde::Serialize;
use std::path::{Path, PathBuf};

/// One run of a comparison.
#[derive(Debug, Clone, Serialize)]
pub struct ComparedRun {
    /// The run folder.
    pub dir: PathBuf,
    /// The label: the value of the chosen case key, else the folder's name.
    pub label: String,
    /// d* of the run.
    pub d_star: f64,
    /// Δρ* of the run.
    pub drho_star: f64,
    /// W* of the run.
    pub w_star: f64,
    /// Simulated regime and confidence (empty without a summary).
    pub regime: String,
    /// Confidence of the verdict.
    pub confidence: String,
    /// Simulated time of the last frame \[s\].
    pub end_time: f64,
    /// Centroid rise over the run (ȳ(t_end) − ȳ(0))/W_c.
    pub rise_w_c: f64,
    /// Centroid rise speed (least-squares slope) \[W_c/s\].
    pub rise_speed_w_c_per_s: Option<f64>,
    /// U_c* on the centre line over the gas window.
    pub u_c_star_line: Option<f64>,
    /// Mean ε_c of the cluster cells over the gas window.
    pub eps_cluster: Option<f64>,
    /// Mean ε_b of the bulk cells beside the cluster.
    pub eps_bulk: Option<f64>,
    /// DEM time step \[s\].
    pub dt: f64,
    /// DEM steps from t = 0 (0 without a summary).
    pub steps: u64,
    /// Wall seconds of the run, preparation included (NaN without a summary).
    pub wall_seconds: f64,
    /// The frames (for the figure).
    #[serde(skip)]
    pub frames: Vec<FrameMetrics>,
    /// W_c \[m\].
    #[serde(skip)]
    pub w_c: f64,
}

/// Reads one run folder: its case, frames and (when finished) summary.
/// `label_key`: one or more dotted case keys, comma-separated, whose values label the run.
pub fn read_run(dir: &Path, label_key: Option<&str>) -> Result<ComparedRun, String> {
    let case_path = dir.join(output::CASE_FILE);
    let case_text = std::fs::read_to_string(&case_path)
        .map_err(|e| format!("DIR {}: {e} (not a run folder?)", case_path.display()))?;
    let case = Case::from_toml_str(&case_text, &[])
        .map_err(|e| format!("DIR {}: {e}", case_path.display()))?;
    let csv_path = dir.join(output::CLUSTER_CSV);
    let frames = from_csv(&std::fs::read_to_string(&csv_path).map_err(|e| {
        format!(
            "DIR {}: {e} (the run has written no frame yet)",
            csv_path.display()
        )
    })?)
    .map_err(|e| format!("DIR {}: {e}", csv_path.display()))?;
    let label = match label_key {
        Some(keys) => {
            let mut parts = Vec::new();
            for k in keys.split(',').map(str::trim) {
                let v = case.value_text(k).map_err(|e| {
                    format!(
                        "--label {k}: no such key in {} ({e}; a dotted case key, e.g. time.rayleigh_fraction or seed)",
                        case_path.display()
                    )
                })?;
                parts.push(format!("{k} = {v}"));
            }
            parts.join(", ")
        }
        None => dir
            .file_name()
            .map_or_else(|| dir.display().to_string(), |n| n.to_string_lossy().into()),
    };
    let summary = Summary::read(&dir.join(output::SUMMARY_JSON))
        .ok()
        .map(|r| r.summary);
    let w_c = case.cluster.width;
    let rise_w_c = match (frames.first(), frames.last()) {
        (Some(a), Some(b)) => (b.centroid_y - a.centroid_y) / w_c,
        _ => f64::NAN,
    };
    let m = summary.as_ref().map(|s| s.measured.clone());
    Ok(ComparedRun {
        dir: dir.to_path_buf(),
        label,
        d_star: case.d_star(),
        drho_star: case.drho_star(),
        w_star: case.w_star(),
        regime: summary.as_ref().map_or(String::new(), |s| s.regime.clone()),
        confidence: summary
            .as_ref()
            .map_or(String::new(), |s| s.confidence.clone()),
        end_time: frames.last().map_or(f64::NAN, |f| f.time),
        rise_w_c,
        rise_speed_w_c_per_s: m.as_ref().and_then(|m| m.rise_speed_w_c_per_s),
        u_c_star_line: m.as_ref().and_then(|m| m.u_c_star_line),
        eps_cluster: m.as_ref().and_then(|m| m.eps_cluster),
        eps_bulk: m.as_ref().and_then(|m| m.eps_bulk),
        dt: case.dt(),
        steps: summary.as_ref().map_or(0, |s| s.steps),
        wall_seconds: summary.as_ref().map_or(f64::NAN, |s| s.wall_seconds),
        frames,
        w_c,
    })
}

/// The centroid rise (ȳ(t) − ȳ(0))/W_c of a run at time `t`, linear between frames (NaN outside
/// the run).
pub fn rise_at(r: &ComparedRun, t: f64) -> f64 {
    let Some(first) = r.frames.first() else {
        return f64::NAN;
    };
    let y0 = first.centroid_y;
    for w in r.frames.windows(2) {
        let (a, b) = (&w[0], &w[1]);
        if a.time <= t && t <= b.time {
            let s = if b.time > a.time {
                (t - a.time) / (b.time - a.time)
            } else {
                0.0
            };
            return (a.centroid_y + s * (b.centroid_y - a.centroid_y) - y0) / r.w_c;
        }
    }
    if r.frames.len() == 1 && first.time == t {
        return 0.0;
    }
    f64::NAN
}

/// The latest time all runs reached (where their rises compare).
pub fn common_time(runs: &[ComparedRun]) -> f64 {
    runs.iter()
        .map(|r| r.end_time)
        .fold(f64::INFINITY, f64::min)
}

fn opt(v: Option<f64>, digits: usize) -> String {
    v.map_or_else(|| "-".into(), |x| format!("{x:.digits$}"))
}

/// The comparison as a Markdown table; "rise at t" is the rise at [`common_time`].
pub fn table(runs: &[ComparedRun]) -> String {
    let t = common_time(runs);
    let mut s = format!(
        "| run | d* | Δρ* | regime | confidence | t_end [s] | rise [W_c] | rise at t = {t:.3} s [W_c] | rise speed [W_c/s] | U_c* (centre line) | ε_c | ε_b | dt [s] | steps | wall [s] |\n\
         |---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n",
    );
    for r in runs {
        s.push_str(&format!(
            "| {} | {:.2} | {:.2} | {} | {} | {:.3} | {:+.3} | {:+.3} | {} | {} | {} | {} | {:.3e} | {} | {:.0} |\n",
            r.label,
            r.d_star,
            r.drho_star,
            if r.regime.is_empty() { "-" } else { &r.regime },
            if r.confidence.is_empty() { "-" } else { &r.confidence },
            r.end_time,
            r.rise_w_c,
            rise_at(r, t),
            opt(r.rise_speed_w_c_per_s, 3),
            opt(r.u_c_star_line, 3),
            opt(r.eps_cluster, 3),
            opt(r.eps_bulk, 3),
            r.dt,
            r.steps,
            r.wall_seconds
        ));
    }
    s
}

/// The comparison as CSV (pandas reads it; empty cells where a run has no value).
pub fn csv(runs: &[ComparedRun]) -> String {
    let o = |v: Option<f64>| v.map_or_else(String::new, |x| format!("{x}"));
    let t = common_time(runs);
    let mut s = String::from("dir,label,d_star,drho_star,w_star,regime,confidence,end_time,rise_w_c,common_time,rise_common_w_c,rise_speed_w_c_per_s,u_c_star_line,eps_cluster,eps_bulk,dt,steps,wall_seconds\n");
    for r in runs {
        s.push_str(&format!(
            "{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}\n",
            r.dir.display(),
            r.label.replace(',', ";"),
            r.d_star,
            r.drho_star,
            r.w_star,
            r.regime,
            r.confidence,
            r.end_time,
            r.rise_w_c,
            t,
            rise_at(r, t),
            o(r.rise_speed_w_c_per_s),
            o(r.u_c_star_line),
            o(r.eps_cluster),
            o(r.eps_bulk),
            r.dt,
            r.steps,
            r.wall_seconds
        ));
    }
    s
}

struct RiseFigure<'a> {
    runs: &'a [ComparedRun],
    title: &'a str,
}

impl Figure for RiseFigure<'_> {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String> {
        root.fill(&WHITE).map_err(msg)?;
        let rise = |r: &ComparedRun| -> Vec<(f64, f64)> {
            let y0 = r.frames.first().map_or(0.0, |f| f.centroid_y);
            r.frames
                .iter()
                .filter(|f| f.centroid_y.is_finite())
                .map(|f| (f.time, (f.centroid_y - y0) / r.w_c))
                .collect()
        };
        let all: Vec<Vec<(f64, f64)>> = self.runs.iter().map(rise).collect();
        let t1 = all.iter().flatten().map(|p| p.0).fold(1e-3, f64::max);
        let (mut lo, mut hi) = all
            .iter()
            .flatten()
            .fold((0.0f64, 0.0f64), |(a, b), p| (a.min(p.1), b.max(p.1)));
        let pad = 0.05 * (hi - lo).max(0.1);
        lo -= pad;
        hi += pad;
        let mut chart = ChartBuilder::on(root)
            .caption(self.title, (FAMILY, 32))
            .margin(30)
            .x_label_area_size(80)
            .y_label_area_size(110)
            .build_cartesian_2d(0.0..t1, lo..hi)
            .map_err(msg)?;
        chart
            .configure_mesh()
            .disable_mesh()
            .x_desc("t [s]")
            .y_desc("centroid rise (ȳ − ȳ₀)/W_c")
            .y_label_formatter(&tick_label)
            .label_style((FAMILY, 24))
            .axis_desc_style((FAMILY, 28))
            .draw()
            .map_err(msg)?;
        // d* and Δρ* in the legend only where the runs differ in them
        let same_point = self
            .runs
            .iter()
            .all(|r| r.d_star == self.runs[0].d_star && r.drho_star == self.runs[0].drho_star);
        let sinking = all
            .iter()
            .filter_map(|p| p.last())
            .map(|p| p.1)
            .sum::<f64>()
            < 0.0;
        for (k, (r, pts)) in self.runs.iter().zip(all).enumerate() {
            let colour = SERIES[k % SERIES.len()];
            let label = if same_point {
                r.label.clone()
            } else {
                format!("{} (d* {:.2}, Δρ* {:.2})", r.label, r.d_star, r.drho_star)
            };
            labelled_line(&mut chart, pts, colour, label)?;
        }
        let corner = if sinking {
            SeriesLabelPosition::UpperRight
        } else {
            SeriesLabelPosition::UpperLeft
        };
        draw_legend(&mut chart, corner, 22)
    }
}

/// Draws the centroid rise of every run into `out` (PNG, written atomically).
pub fn rise_figure(out: &Path, runs: &[ComparedRun], title: &str) -> Result<(), String> {
    render(out, &RiseFigure { runs, title }).map_err(|e| e.to_string())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_rise_is_interpolated_between_frames_and_nan_outside() {
        let frame = |t: f64, y: f64| FrameMetrics {
            time: t,
            centroid_y: y,
            ..Default::default()
        };
        let run = ComparedRun {
            dir: PathBuf::new(),
            label: String::new(),
            d_star: 1.0,
            drho_star: 1.0,
            w_star: 0.15,
            regime: String::new(),
            confidence: String::new(),
            end_time: 0.2,
            rise_w_c: 0.0,
            rise_speed_w_c_per_s: None,
            u_c_star_line: None,
            eps_cluster: None,
            eps_bulk: None,
            dt: 1e-5,
            steps: 0,
            wall_seconds: f64::NAN,
            frames: vec![frame(0.0, 0.01), frame(0.1, 0.012), frame(0.2, 0.02)],
            w_c: 0.02,
        };
        assert!((rise_at(&run, 0.05) - 0.05).abs() < 1e-12);
        assert!((rise_at(&run, 0.15) - 0.3).abs() < 1e-12);
        assert!((rise_at(&run, 0.2) - 0.5).abs() < 1e-12);
        assert!(rise_at(&run, 0.25).is_nan());
        let mut other = run.clone();
        other.end_time = 0.1;
        assert_eq!(common_time(&[run, other]), 0.1);
    }
}

/// The quantities the time-step rule compares, in the order of [`StepRule::ratio`].
pub const RULE_QUANTITIES: [&str; 4] = ["rise speed", "U_c*", "ε_b", "ε_c"];

/// The time-step rule at one fraction f of T_R against the reference fraction (docs/timestep.md,
/// section 2): f holds when, for every seed, its regime and confidence are those of the
/// reference with that seed, and for each of [`RULE_QUANTITIES`] the mean over the seeds lies
/// within one standard deviation of the reference's seeds of the reference's mean:
/// |x̄(f) − x̄(ref)| ≤ s(ref). With n seeds the two means' difference has a standard error of
/// about s √(2/n) (0.71 s for n = 4), so the rule lets a difference of 1.4 standard errors pass
/// and catches a shift as large as the seeds' own spread.
#[derive(Debug, Clone)]
pub struct StepRule {
    /// The fraction f of T_R.
    pub fraction: f64,
    /// The seeds run at both f and the reference.
    pub seeds: Vec<u64>,
    /// x̄(f) per quantity.
    pub mean: [f64; 4],
    /// |x̄(f) − x̄(ref)| / s(ref) per quantity (the rule: ≤ 1).
    pub ratio: [f64; 4],
    /// Every seed's regime and confidence those of the reference.
    pub regimes_agree: bool,
}

impl StepRule {
    /// Whether f holds.
    pub fn holds(&self) -> bool {
        self.regimes_agree && self.ratio.iter().all(|r| *r <= 1.0)
    }
}

fn rule_values(r: &ComparedRun) -> [f64; 4] {
    let v = |x: Option<f64>| x.unwrap_or(f64::NAN);
    [
        v(r.rise_speed_w_c_per_s),
        v(r.u_c_star_line),
        v(r.eps_bulk),
        v(r.eps_cluster),
    ]
}

/// Mean and sample standard deviation of `x`.
fn mean_std(x: &[f64]) -> (f64, f64) {
    let n = x.len() as f64;
    let m = x.iter().sum::<f64>() / n;
    let s = (x.iter().map(|v| (v - m).powi(2)).sum::<f64>() / (n - 1.0).max(1.0)).sqrt();
    (m, s)
}

/// The rule for every fraction of `runs` ((fraction, seed, run), one point of the study each)
/// against `reference` (at least two seeds there), smallest fraction first; the reference's own
/// row has ratios 0. Errors name what is missing.
pub fn time_step_rule(
    runs: &[(f64, u64, ComparedRun)],
    reference: f64,
) -> Result<Vec<StepRule>, String> {
    let same = |a: f64, b: f64| (a - b).abs() < 1e-9;
    let at = |f: f64| -> Vec<&(f64, u64, ComparedRun)> {
        let mut v: Vec<_> = runs.iter().filter(|r| same(r.0, f)).collect();
        v.sort_by_key(|r| r.1);
        v
    };
    let refs = at(reference);
    if refs.len() < 2 {
        return Err(format!(
            "the reference fraction {reference} needs at least two seeds ({} found)",
            refs.len()
        ));
    }
    let stats: Vec<(f64, f64)> = (0..4)
        .map(|q| {
            mean_std(
                &refs
                    .iter()
                    .map(|r| rule_values(&r.2)[q])
                    .collect::<Vec<_>>(),
            )
        })
        .collect();
    let mut fractions: Vec<f64> = runs.iter().map(|r| r.0).collect();
    fractions.sort_by(f64::total_cmp);
    fractions.dedup_by(|a, b| same(*a, *b));
    fractions
        .into_iter()
        .map(|f| {
            let rows = at(f);
            let mut regimes_agree = true;
            for r in &rows {
                match refs.iter().find(|x| x.1 == r.1) {
                    Some(x) => {
                        regimes_agree &=
                            x.2.regime == r.2.regime && x.2.confidence == r.2.confidence
                    }
                    None => {
                        return Err(format!(
                        "fraction {f}, seed {}: no run of that seed at the reference {reference}",
                        r.1
                    ))
                    }
                }
            }
            let mut mean = [0.0; 4];
            let mut ratio = [0.0; 4];
            for q in 0..4 {
                let (m, _) = mean_std(
                    &rows
                        .iter()
                        .map(|r| rule_values(&r.2)[q])
                        .collect::<Vec<_>>(),
                );
                mean[q] = m;
                ratio[q] = (m - stats[q].0).abs() / stats[q].1;
            }
            Ok(StepRule {
                fraction: f,
                seeds: rows.iter().map(|r| r.1).collect(),
                mean,
                ratio,
                regimes_agree,
            })
        })
        .collect()
}

/// The runs of a time-step study folder as (fraction of T_R, seed, run): every run folder under
/// `dir/points/` (a sweep folder's `points/NAME/run/` or an export's `points/NAME/`) that has a
/// summary; the fraction is the case's `time.rayleigh_fraction`, the seed its `seed`.
pub fn study_runs(dir: &Path) -> Result<Vec<(f64, u64, ComparedRun)>, String> {
    let points = dir.join("points");
    let entries = std::fs::read_dir(&points)
        .map_err(|e| format!("{}: {e} (a sweep folder or its export)", points.display()))?;
    let mut out = Vec::new();
    let mut names: Vec<PathBuf> = entries.filter_map(|e| e.ok().map(|e| e.path())).collect();
    names.sort();
    for p in names {
        let run = if p.join("run").join(output::SUMMARY_JSON).is_file() {
            p.join("run")
        } else if p.join(output::SUMMARY_JSON).is_file() {
            p
        } else {
            continue;
        };
        let case_text = std::fs::read_to_string(run.join(output::CASE_FILE))
            .map_err(|e| format!("{}: {e}", run.display()))?;
        let case =
            Case::from_toml_str(&case_text, &[]).map_err(|e| format!("{}: {e}", run.display()))?;
        let f = case.time.rayleigh_fraction.ok_or_else(|| {
            format!(
                "{}: the case sets time.dt, not time.rayleigh_fraction",
                run.display()
            )
        })?;
        out.push((f, case.seed, read_run(&run, None)?));
    }
    if out.is_empty() {
        return Err(format!("{}: no finished run", points.display()));
    }
    Ok(out)
}
