//! `granbub sweep collect`: `results.csv`, the simulated regime map and the agreement table.
//!
//! Every point of the manifest gets a row, whatever state it is in: `done` (summary.json read),
//! `partial` (a run folder without a usable summary.json: the run was killed, is still running
//! or wrote a damaged file — the row says what is missing), `failed`, `interrupted`, `invalid`,
//! `running`, `pending` (never run: no outputs at all).
//!
//! **Map:** one `regime_map.png` per distinct W* (`regime_map_wstar=W.png` when there are
//! several; W* to 4 decimals): the analytic regions and NB lines for that W* with each finished
//! run drawn as the symbol of its simulated regime (runs the classifier called ambiguous as
//! hollow grey circles).
//!
//! **Cone band:** where runs were classified `stagnant_cone`, the band's upper bound at each d*
//! is estimated as the largest Δρ* classified stagnant cone at that d* (runs at d* ≤ 1 or
//! Δρ* < 1 do not count: the model's cone lies at d* > 1, Δρ* ≥ 1). With two or more such d*
//! the piecewise-linear band through them is drawn on the map.

use crate::exec::{point_state, PointState, RUN_DIR, SUMMARY_JSON};
use crate::plan::{Manifest, PointEntry};
use crate::{write_if_changed, SweepError};
use granbub_model::{ConeBand, Regime, RegimeMap};
use granbub_plot::{MapPoint, Source};
use granbub_sim::output::{ReadSummary, Summary};
use serde::Serialize;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// The results table of a sweep.
pub const RESULTS_CSV: &str = "results.csv";
/// The stagnant-cone band estimated from the classified points (`granbub map --cone`).
pub const CONE_BAND_CSV: &str = "cone_band.csv";

/// The runs of one W*: its value, the classified points, the ambiguous (d*, Δρ*).
struct MapGroup(f64, Vec<MapPoint>, Vec<(f64, f64)>);

/// One row of results.csv.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Row {
    /// Index of the point.
    pub index: usize,
    /// Name of the point.
    pub name: String,
    /// Swept parameters (case key → value as TOML text).
    pub params: BTreeMap<String, String>,
    /// d* (the run's, else the plan's).
    pub d_star: Option<f64>,
    /// Δρ* (the run's, else the plan's).
    pub drho_star: Option<f64>,
    /// W* (the run's, else the plan's).
    pub w_star: Option<f64>,
    /// done, partial, failed, interrupted, invalid, running, pending.
    pub status: String,
    /// Simulated regime.
    pub regime: Option<String>,
    /// Confidence of the verdict.
    pub confidence: Option<String>,
    /// The model's regime (Fig. 4).
    pub analytic_regime: Option<String>,
    /// Mean volume-mean U_c* of the run.
    pub u_c_star_sim: Option<f64>,
    /// The model's U_c* (Eq. 3.3).
    pub u_c_star_model: Option<f64>,
    /// U_c* of the run as the paper measures it (centre line, gas-shift window).
    pub u_c_star_line: Option<f64>,
    /// Centroid rise Δȳ of the cluster over the run, in W_c (negative: it sank).
    pub centroid_rise: Option<f64>,
    /// The cluster's fluidization number u_c/U_mf,c (drag law, measured ε_c; summaries without
    /// it: from the point's case and the summary's U_c* and ε_c).
    pub u_c_over_u_mf_c: Option<f64>,
    /// Wall seconds of the run.
    pub wall_seconds: Option<f64>,
    /// The error or what is missing.
    pub note: Option<String>,
}

/// The collected sweep.
#[derive(Debug, Clone, Serialize)]
pub struct Collected {
    /// One row per point.
    pub rows: Vec<Row>,
    /// analytic region → simulated regime → count (finished runs only).
    pub agreement: BTreeMap<String, BTreeMap<String, usize>>,
    /// (d*, largest Δρ* classified stagnant cone).
    pub cone_band: Vec<(f64, f64)>,
    /// The regime maps written.
    pub maps: Vec<PathBuf>,
    /// The results table written.
    pub results_csv: PathBuf,
}

impl Collected {
    /// Indices of the rows in `status`.
    pub fn with_status(&self, status: &str) -> Vec<&Row> {
        self.rows.iter().filter(|r| r.status == status).collect()
    }
}

/// Keys summary.json must have for a row to count as done.
pub const REQUIRED_KEYS: [&str; 4] = Summary::REQUIRED;

/// A number of a summary, `None` where it is missing or not finite.
fn finite(x: f64) -> Option<f64> {
    x.is_finite().then_some(x)
}

/// A text of a summary, `None` where it is missing (empty).
fn text(s: &str) -> Option<String> {
    (!s.is_empty()).then(|| s.to_string())
}

fn row(dir: &Path, p: &PointEntry) -> Row {
    let pdir = Manifest::point_dir(dir, p);
    let mut r = Row {
        index: p.index,
        name: p.name.clone(),
        params: p.params.clone(),
        d_star: p.d_star,
        drho_star: p.drho_star,
        w_star: p.w_star,
        status: String::new(),
        regime: None,
        confidence: None,
        analytic_regime: p.analytic_regime.clone(),
        u_c_star_sim: None,
        u_c_star_model: p.u_c_star_model,
        u_c_star_line: None,
        centroid_rise: None,
        u_c_over_u_mf_c: None,
        wall_seconds: None,
        note: None,
    };
    let summary_path = pdir.join(RUN_DIR).join(SUMMARY_JSON);
    let state = point_state(dir, p);
    if summary_path.exists() {
        // every point read by today's rules and gas window (summary.json as the run wrote it)
        match granbub_sim::output::read_current(&pdir.join(RUN_DIR)) {
            Ok(ReadSummary { summary: v, lacks }) => {
                r.regime = text(&v.regime);
                r.confidence = text(&v.confidence);
                r.d_star = finite(v.d_star).or(r.d_star);
                r.drho_star = finite(v.drho_star).or(r.drho_star);
                r.w_star = finite(v.w_star).or(r.w_star);
                r.u_c_star_sim = v.u_c_star_sim;
                r.u_c_star_model = v.u_c_star_model.or(r.u_c_star_model);
                r.u_c_star_line = v.measured.u_c_star_line;
                r.centroid_rise = v.measured.observables.as_ref().and_then(|o| finite(o.dy));
                r.u_c_over_u_mf_c =
                    v.u_c_over_u_mf_c_or_from(&pdir.join(crate::archive::POINT_CASE));
                r.analytic_regime = v.analytic_regime.or(r.analytic_regime);
                r.wall_seconds = finite(v.wall_seconds);
                if let Some(t) = crate::exec::extend_to(&pdir) {
                    r.status = state.name().into();
                    r.note = Some(format!(
                        "ran to t = {:.3} s; to be continued to the planned {t} s",
                        v.simulated_time
                    ));
                } else if lacks.is_empty() {
                    r.status = "done".into();
                } else {
                    r.status = "partial".into();
                    r.note = Some(format!("summary.json lacks {}", lacks.join(", ")));
                }
            }
            Err(e) => {
                r.status = "partial".into();
                r.note = Some(format!("summary.json unreadable: {e}"));
            }
        }
        return r;
    }
    let status = crate::exec::Status::load(&pdir);
    r.wall_seconds = status.as_ref().and_then(|s| s.wall_seconds);
    r.status = state.name().into();
    match state {
        PointState::Failed(e) | PointState::Invalid(e) => r.note = Some(e),
        PointState::Pending if pdir.join(RUN_DIR).exists() => {
            r.status = "partial".into();
            r.note = Some("run folder without summary.json (no status)".into());
        }
        PointState::Pending => r.note = Some("not run: no outputs".into()),
        PointState::Interrupted | PointState::Running => {
            r.note = Some(if pdir.join(RUN_DIR).exists() {
                "run folder without summary.json".into()
            } else {
                "no outputs".into()
            })
        }
        PointState::Done => {}
    }
    r
}

fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

fn o(x: Option<f64>) -> String {
    x.map(|v| format!("{v}")).unwrap_or_default()
}

/// Cone band estimate from the rows (see the module docs).
pub fn cone_band(rows: &[Row]) -> Vec<(f64, f64)> {
    let mut best: BTreeMap<i64, (f64, f64)> = BTreeMap::new();
    for r in rows {
        if r.status != "done" || r.regime.as_deref() != Some("stagnant_cone") {
            continue;
        }
        let (Some(d), Some(rho)) = (r.d_star, r.drho_star) else {
            continue;
        };
        if d <= 1.0 || rho < 1.0 {
            continue;
        }
        let e = best.entry((d * 1e9).round() as i64).or_insert((d, rho));
        e.1 = e.1.max(rho);
    }
    best.into_values().collect()
}

/// The agreement table as text: rows analytic region, columns simulated regime.
pub fn agreement_table(a: &BTreeMap<String, BTreeMap<String, usize>>) -> String {
    let mut cols: Vec<String> = Vec::new();
    for m in a.values() {
        for k in m.keys() {
            if !cols.contains(k) {
                cols.push(k.clone());
            }
        }
    }
    let order = |c: &String| {
        Regime::ALL
            .iter()
            .position(|r| r.name() == c)
            .unwrap_or(Regime::ALL.len())
    };
    cols.sort_by_key(|c| (order(c), c.clone()));
    let head = "analytic \\ simulated";
    let w0 = a.keys().map(|k| k.len()).max().unwrap_or(0).max(head.len());
    let mut t = format!("{head:<w0$}");
    for c in &cols {
        t.push_str(&format!("  {c:>w$}", w = c.len().max(3)));
    }
    t.push_str("  total  agree\n");
    for (an, m) in a {
        t.push_str(&format!("{an:<w0$}"));
        for c in &cols {
            let n = m.get(c).copied().unwrap_or(0);
            t.push_str(&format!("  {n:>w$}", w = c.len().max(3)));
        }
        let total: usize = m.values().sum();
        let agree = m.get(an).copied().unwrap_or(0);
        t.push_str(&format!("  {total:>5}  {agree:>5}\n"));
    }
    t
}

fn model_inputs(dir: &Path, m: &Manifest) -> granbub_model::ModelInputs {
    m.points
        .iter()
        .filter(|p| p.valid)
        .find_map(|p| {
            granbub_sim::Case::read_file(&Manifest::point_dir(dir, p).join("case.toml"))?
                .model_inputs()
                .ok()
        })
        .unwrap_or_default()
}

/// Collects the sweep in `dir`: writes results.csv and the map(s).
pub fn collect(dir: &Path) -> Result<Collected, SweepError> {
    collect_with(dir, &[])
}

/// A sweep folder as rows and tables name it: its last component (`fig5-reduced`), the whole
/// path where it has none, so that a table copied elsewhere carries no path of the machine that
/// drew it.
pub fn folder_label(dir: &Path) -> String {
    dir.file_name().map_or_else(
        || dir.display().to_string(),
        |f| f.to_string_lossy().into_owned(),
    )
}

/// Collects the sweep in `dir` together with the points of the sweeps in `others` (run on the
/// same case, e.g. a `reproduce fig5` folder beside a `reproduce fig4` one): their rows follow
/// `dir`'s in results.csv (indices continued, names `FOLDER/NAME` and a note "from FOLDER", the
/// folder named by [`folder_label`]), and they count in the map, the agreement table and the cone
/// band like `dir`'s own points. Only `dir` is written to.
pub fn collect_with(dir: &Path, others: &[PathBuf]) -> Result<Collected, SweepError> {
    let m = Manifest::load(dir)?;
    let mut rows: Vec<Row> = m.points.iter().map(|p| row(dir, p)).collect();
    for other in others {
        let om = Manifest::load(other)?;
        let label = folder_label(other);
        for p in &om.points {
            let mut r = row(other, p);
            r.index = rows.len();
            r.name = format!("{label}/{}", r.name);
            let from = format!("from {label}");
            r.note = Some(r.note.map_or(from.clone(), |n| format!("{from}: {n}")));
            rows.push(r);
        }
    }
    // results.csv
    let mut csv = String::from("index,name");
    for k in &m.keys {
        csv.push(',');
        csv.push_str(&csv_field(k));
    }
    csv.push_str(",d_star,drho_star,w_star,status,regime,confidence,analytic_regime,u_c_star_sim,u_c_star_model,u_c_star_line,centroid_rise_w_c,u_c_over_u_mf_c,wall_seconds,note\n");
    for r in &rows {
        csv.push_str(&format!("{},{}", r.index, csv_field(&r.name)));
        for k in &m.keys {
            csv.push(',');
            csv.push_str(&csv_field(r.params.get(k).map_or("", |s| s.as_str())));
        }
        csv.push_str(&format!(
            ",{},{},{},{},{},{},{},{},{},{},{},{},{},{}\n",
            o(r.d_star),
            o(r.drho_star),
            o(r.w_star),
            r.status,
            r.regime.as_deref().unwrap_or(""),
            r.confidence.as_deref().unwrap_or(""),
            r.analytic_regime.as_deref().unwrap_or(""),
            o(r.u_c_star_sim),
            o(r.u_c_star_model),
            o(r.u_c_star_line),
            o(r.centroid_rise),
            o(r.u_c_over_u_mf_c),
            r.wall_seconds
                .map(|w| format!("{w:.2}"))
                .unwrap_or_default(),
            csv_field(r.note.as_deref().unwrap_or(""))
        ));
    }
    let results_csv = dir.join(RESULTS_CSV);
    write_if_changed(&results_csv, &csv)?;
    // Agreement.
    let mut agreement: BTreeMap<String, BTreeMap<String, usize>> = BTreeMap::new();
    for r in rows.iter().filter(|r| r.status == "done") {
        let an = r.analytic_regime.clone().unwrap_or_else(|| "none".into());
        let sim = r.regime.clone().unwrap_or_else(|| "none".into());
        *agreement.entry(an).or_default().entry(sim).or_default() += 1;
    }
    let band = cone_band(&rows);
    if band.len() >= 2 {
        let mut text = String::from(
            "# Upper limit of the stagnant cone regime estimated by `granbub sweep collect` from the\n# highest Δρ* classified stagnant_cone at each d* of this sweep\nd_star,drho_upper\n",
        );
        for (d, up) in &band {
            text.push_str(&format!("{d},{up}\n"));
        }
        write_if_changed(&dir.join(CONE_BAND_CSV), &text)?;
    }
    // Maps, one per W*.
    let inputs = model_inputs(dir, &m);
    let mut groups: BTreeMap<i64, MapGroup> = BTreeMap::new();
    for r in &rows {
        // W* to 4 decimals: 1/3 is drawn (and labelled) as 0.3333.
        let Some(w) = r.w_star.map(|w| (w * 1e4).round() / 1e4) else {
            continue;
        };
        let g = groups
            .entry((w * 1e9).round() as i64)
            .or_insert_with(|| MapGroup(w, Vec::new(), Vec::new()));
        if r.status != "done" {
            continue;
        }
        let (Some(d), Some(rho), Some(reg)) = (r.d_star, r.drho_star, r.regime.as_deref()) else {
            continue;
        };
        match reg.parse::<Regime>() {
            Ok(regime) => g.1.push(MapPoint {
                d_star: d,
                delta_rho: rho,
                regime,
                source: Source::Sim,
            }),
            Err(_) => g.2.push((d, rho)),
        }
    }
    let cone = (band.len() >= 2)
        .then(|| ConeBand::new(band.clone()).ok())
        .flatten();
    let mut maps = Vec::new();
    let several = groups.len() > 1;
    for MapGroup(w, pts, unclassified) in groups.values() {
        let path = if several {
            dir.join(format!("regime_map_wstar={w}.png"))
        } else {
            dir.join("regime_map.png")
        };
        let map = RegimeMap::new(inputs, *w, cone.clone())
            .map_err(|e| SweepError(format!("regime map at W* = {w}: {e}")))?;
        granbub_plot::regime_map_with_unclassified(&path, &map, pts, unclassified)
            .map_err(|e| SweepError(format!("{}: {e}", path.display())))?;
        maps.push(path);
    }
    Ok(Collected {
        rows,
        agreement,
        cone_band: band,
        maps,
        results_csv,
    })
}
