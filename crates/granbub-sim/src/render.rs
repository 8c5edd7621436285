//! Figures of a run folder (`granbub render DIR`), PNG, written atomically:
//! - `time_strip.png`: the central cut-out 0.375 W wide and the bed height, cluster white, bulk
//!   black, at the strip times (like Figs. 1b and 5), times labelled;
//! - `centroid_height.png`: cluster centroid, 5 %/95 % height quantiles and the bed surface vs t;
//! - `u_star_profile.png`: U* = |ε u|/U along the horizontal line through the cluster centre,
//!   averaged over the first part of the run, with the model's U_c* and U_b* levels (Fig. 2d);
//! - `gas_map.png`: |U*| per gas cell (depth-averaged, first part of the run) with streamlines of
//!   the superficial gas velocity (Fig. 2a-b);
//! - `gas_parts.png`: the fluidization numbers u/U_mf of the cluster's leading part and of the
//!   bulk beneath it vs t (`gas_parts.csv`; the paper's section 5), with the line u/U_mf = 1;
//! - `regime_map.png`: the analytic regime map (Fig. 4) with this run's point
//!   (granbub-plot's `regime_map`; no point when the classifier said "ambiguous").

use crate::analysis::{from_csv, FrameMetrics};
use crate::case::Case;
use crate::output::{self, read_snapshot, Snapshot};
use granbub_model::{Regime, RegimeMap};
use granbub_plot::font::FAMILY;
use granbub_plot::render::{render, Figure};
use granbub_plot::{MapPoint, Source};
use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::{Path, PathBuf};

pub(crate) fn msg<E: std::fmt::Display>(e: E) -> String {
    e.to_string()
}

/// Draws every figure of a run folder; returns the files written. A run that has not written
/// its cluster.csv yet (running, or stopped with a checkpoint) is drawn from the frames of its
/// newest valid checkpoint and the strip snapshots so far.
pub fn render_dir(dir: &Path) -> Result<Vec<PathBuf>, String> {
    let case_text = std::fs::read_to_string(dir.join(output::CASE_FILE))
        .map_err(|e| format!("{}: {e}", dir.join(output::CASE_FILE).display()))?;
    let case = Case::from_toml_str(&case_text, &[]).map_err(|e| format!("case.toml: {e}"))?;
    let csv = dir.join(output::CLUSTER_CSV);
    let frames = match std::fs::read_to_string(&csv) {
        Ok(text) => from_csv(&text)?,
        Err(e) => match crate::restart::load_of_case(dir, &case).0 {
            Ok(r) => {
                for w in crate::restart::skipped_warnings(&r.skipped) {
                    eprintln!("{w}");
                }
                r.state.frames
            }
            Err(_) => return Err(format!("{}: {e}", csv.display())),
        },
    };
    let mut written = Vec::new();
    // Time strip.
    let mut snaps: Vec<Snapshot> = Vec::new();
    if let Ok(rd) = std::fs::read_dir(dir.join(output::STRIP_DIR)) {
        let mut files: Vec<PathBuf> = rd
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.extension().is_some_and(|x| x == "bin"))
            .collect();
        files.sort();
        for f in files {
            snaps.push(read_snapshot(&f)?);
        }
    }
    if !snaps.is_empty() {
        let pick = pick_evenly(snaps.len(), 6);
        let chosen: Vec<&Snapshot> = pick.iter().map(|&k| &snaps[k]).collect();
        let path = dir.join("time_strip.png");
        time_strip(&path, &case, &chosen)?;
        written.push(path);
    }
    let path = dir.join("centroid_height.png");
    render(
        &path,
        &HeightFigure {
            frames: &frames,
            case: &case,
        },
    )
    .map_err(msg)?;
    written.push(path);
    if let Some(rows) = output::read_table::<7>(&dir.join(output::PARTS_CSV)) {
        let rows: Vec<(f64, f64, f64)> = rows.iter().map(|r| (r[0], r[3], r[6])).collect();
        if !rows.is_empty() {
            let path = dir.join("gas_parts.png");
            render(
                &path,
                &PartsFigure {
                    rows: &rows,
                    case: &case,
                },
            )
            .map_err(msg)?;
            written.push(path);
        }
    }
    if let Some(rows) = output::read_table::<3>(&dir.join(output::PROFILE_CSV)) {
        let path = dir.join("u_star_profile.png");
        let model = case
            .model_inputs()
            .and_then(|i| i.gas_shift(case.d_star(), case.w_star()))
            .ok();
        let w = case.geometry.width;
        let profile = granbub_plot::Profile {
            label: format!("d* = {:.2}", case.d_star()),
            points: rows.iter().map(|r| (r[0] / w, r[1])).collect(),
            u_c_model: model.map(|g| g.u_c_star),
            u_b_model: model.map(|g| g.u_b_star),
        };
        granbub_plot::profiles_figure(
            &path,
            &[profile],
            case.w_star(),
            &format!(
                "U* through the cluster centre, d* = {:.2}, W* = {:.2}",
                case.d_star(),
                case.w_star()
            ),
        )
        .map_err(msg)?;
        written.push(path);
    }
    if let Some(cells) = output::read_table::<4>(&dir.join(output::GAS_MAP_CSV)) {
        let path = dir.join("gas_map.png");
        render(
            &path,
            &GasMapFigure {
                cells: &cells,
                case: &case,
            },
        )
        .map_err(msg)?;
        written.push(path);
    }
    let inputs = case.model_inputs().map_err(msg)?;
    let map = RegimeMap::new(inputs, case.w_star(), None).map_err(msg)?;
    let summary: Option<serde_json::Value> =
        std::fs::read_to_string(dir.join(output::SUMMARY_JSON))
            .ok()
            .and_then(|s| serde_json::from_str(&s).ok());
    let regime: Option<Regime> = summary
        .as_ref()
        .and_then(|s| s.get("regime"))
        .and_then(|r| r.as_str())
        .and_then(|r| r.parse().ok());
    let points: Vec<MapPoint> = regime
        .map(|r| MapPoint {
            d_star: case.d_star(),
            delta_rho: case.drho_star(),
            regime: r,
            source: Source::Sim,
        })
        .into_iter()
        .collect();
    // a finished run the classifier called ambiguous is drawn as such
    let ambiguous: Vec<(f64, f64)> = match (&summary, regime) {
        (Some(_), None) => vec![(case.d_star(), case.drho_star())],
        _ => Vec::new(),
    };
    let path = dir.join("regime_map.png");
    granbub_plot::regime_map_with_unclassified(&path, &map, &points, &ambiguous).map_err(msg)?;
    written.push(path);
    Ok(written)
}

/// `k` indices spread evenly over 0..n (first and last included).
pub fn pick_evenly(n: usize, k: usize) -> Vec<usize> {
    if n <= k {
        return (0..n).collect();
    }
    let mut v: Vec<usize> = (0..k)
        .map(|i| ((i as f64) * (n - 1) as f64 / (k - 1) as f64).round() as usize)
        .collect();
    v.dedup();
    v
}

/// The time strip: one panel per snapshot, the cut-out |x − W/2| ≤ 0.1875 W, 0 ≤ y ≤ H + freeboard.
fn time_strip(path: &Path, case: &Case, snaps: &[&Snapshot]) -> Result<(), String> {
    granbub_plot::font::register();
    let w = case.geometry.width;
    let half = 0.5 * output::STRIP_FRACTION * w;
    let x0 = 0.5 * w - half;
    let ymax = case.geometry.fill_height + 0.5 * case.geometry.freeboard;
    let panel_w: u32 = 260;
    let scale = panel_w as f64 / (2.0 * half);
    let panel_h = (ymax * scale).round() as u32;
    let label_h = 60u32;
    let gap = 16u32;
    let n = snaps.len() as u32;
    let size = (n * panel_w + (n + 1) * gap, panel_h + label_h + 2 * gap);
    granbub_plot::render::write_png(path, size, |root| {
        root.fill(&WHITE).map_err(msg)?;
        for (k, s) in snaps.iter().enumerate() {
            let ox = gap + k as u32 * (panel_w + gap);
            let oy = gap;
            root.draw(&Rectangle::new(
                [
                    (ox as i32, oy as i32),
                    ((ox + panel_w) as i32, (oy + panel_h) as i32),
                ],
                RGBColor(120, 120, 120).filled(),
            ))
            .map_err(msg)?;
            // Bulk first, cluster on top.
            for pass in [0u8, 1u8] {
                for &(x, y, r, ph) in &s.particles {
                    if (ph == 1) != (pass == 1) {
                        continue;
                    }
                    let px = ox as f64 + (x as f64 - x0) * scale;
                    let py = oy as f64 + (ymax - y as f64) * scale;
                    if px < ox as f64 || px > (ox + panel_w) as f64 || py < oy as f64 {
                        continue;
                    }
                    let rad = ((r as f64) * scale).max(1.0);
                    let colour = if ph == 1 { WHITE } else { BLACK };
                    root.draw(&Circle::new(
                        (px.round() as i32, py.round() as i32),
                        rad.round() as i32,
                        colour.filled(),
                    ))
                    .map_err(msg)?;
                }
            }
            root.draw(&Text::new(
                format!("t = {:.2} s", s.time),
                (ox as i32 + 40, (oy + panel_h + 14) as i32),
                (FAMILY, 30).into_font().color(&BLACK),
            ))
            .map_err(msg)?;
        }
        Ok(())
    })
    .map_err(|e| e.to_string())
}

/// (label, colour, value of a frame).
type Series = (&'static str, RGBColor, fn(&FrameMetrics) -> f64);

/// `gas_parts.png`: u/U_mf of the leading part (vs U_mf,c) and of the bulk beneath (vs U_mf,b).
struct PartsFigure<'a> {
    /// (t, u/U_mf of the leading part, u/U_mf of the bulk beneath), NaN where a part had no cells.
    rows: &'a [(f64, f64, f64)],
    case: &'a Case,
}

impl Figure for PartsFigure<'_> {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String> {
        root.fill(&WHITE).map_err(msg)?;
        let t1 = self.rows.last().map_or(1.0, |r| r.0).max(1e-3);
        let top = self
            .rows
            .iter()
            .flat_map(|r| [r.1, r.2])
            .filter(|v| v.is_finite())
            .fold(1.2f64, f64::max)
            * 1.05;
        let caption = format!(
            "{}: gas through the leading part and the bulk beneath",
            self.case.name
        );
        let mut chart = time_chart(root, caption, t1, top, "u / U_mf")?;
        labelled_line(
            &mut chart,
            vec![(0.0, 1.0), (t1, 1.0)],
            RGBColor(150, 150, 150),
            "u = U_mf",
        )?;
        let lead: Vec<(f64, f64)> = self.rows.iter().map(|r| (r.0, r.1)).collect();
        let below: Vec<(f64, f64)> = self.rows.iter().map(|r| (r.0, r.2)).collect();
        for (name, colour, pts) in [
            ("leading part (U_mf,c)", RGBColor(200, 30, 30), lead),
            ("bulk beneath (U_mf,b)", RGBColor(30, 90, 200), below),
        ] {
            let pts = pts.into_iter().filter(|p| p.1.is_finite()).collect();
            labelled_line(&mut chart, pts, colour, name)?;
        }
        draw_legend(&mut chart, SeriesLabelPosition::LowerRight, 24)
    }
}

struct HeightFigure<'a> {
    frames: &'a [FrameMetrics],
    case: &'a Case,
}

impl Figure for HeightFigure<'_> {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String> {
        root.fill(&WHITE).map_err(msg)?;
        let t1 = self.frames.last().map_or(1.0, |f| f.time).max(1e-3);
        let ymax = 1e3 * (self.case.geometry.fill_height + self.case.geometry.freeboard);
        let caption = format!(
            "{}: d* = {:.2}, Δρ* = {:.2}, W* = {:.2}",
            self.case.name,
            self.case.d_star(),
            self.case.drho_star(),
            self.case.w_star()
        );
        let mut chart = time_chart(root, caption, t1, ymax, "height [mm]")?;
        let series: [Series; 4] = [
            ("centroid", RGBColor(200, 30, 30), |f| f.centroid_y),
            ("95 % height", RGBColor(30, 90, 200), |f| f.y_top),
            ("5 % height", RGBColor(30, 160, 60), |f| f.y_bottom),
            ("bed surface", BLACK, |f| f.bed_surface),
        ];
        for (name, colour, get) in series {
            let pts: Vec<(f64, f64)> = self
                .frames
                .iter()
                .filter(|f| get(f).is_finite())
                .map(|f| (f.time, 1e3 * get(f)))
                .collect();
            labelled_line(&mut chart, pts, colour, name)?;
        }
        // the legend where the lines end up not: lower right under a cluster that rose, in the
        // middle beside one that stayed low or sank
        let low = self
            .frames
            .last()
            .is_some_and(|f| 1e3 * f.centroid_y < 0.4 * ymax);
        let position = if low {
            SeriesLabelPosition::MiddleRight
        } else {
            SeriesLabelPosition::LowerRight
        };
        draw_legend(&mut chart, position, 24)
    }
}

/// A chart of two f64 axes.
pub(crate) type LineChart<'a, DB> =
    ChartContext<'a, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

/// The axes of a quantity against time, 0..`t1` s by 0..`y_max`, with the run's caption.
fn time_chart<'a, DB: DrawingBackend + 'a>(
    root: &'a DrawingArea<DB, Shift>,
    caption: String,
    t1: f64,
    y_max: f64,
    y_desc: &str,
) -> Result<LineChart<'a, DB>, String> {
    let mut chart = ChartBuilder::on(root)
        .caption(caption, (FAMILY, 32))
        .margin(30)
        .x_label_area_size(80)
        .y_label_area_size(100)
        .build_cartesian_2d(0.0..t1, 0.0..y_max)
        .map_err(msg)?;
    chart
        .configure_mesh()
        .disable_mesh()
        .x_desc("t [s]")
        .y_desc(y_desc)
        .label_style((FAMILY, 24))
        .axis_desc_style((FAMILY, 28))
        .draw()
        .map_err(msg)?;
    Ok(chart)
}

/// One line of a line figure, 3 px wide, with its legend entry.
pub(crate) fn labelled_line<'a, DB: DrawingBackend + 'a>(
    chart: &mut LineChart<'a, DB>,
    points: Vec<(f64, f64)>,
    colour: RGBColor,
    label: impl Into<String>,
) -> Result<(), String> {
    chart
        .draw_series(LineSeries::new(points, colour.stroke_width(3)))
        .map_err(msg)?
        .label(label)
        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 30, y)], colour.stroke_width(3)));
    Ok(())
}

/// The legend of a line figure: white box, black border, at `position`.
pub(crate) fn draw_legend<'a, DB: DrawingBackend + 'a>(
    chart: &mut LineChart<'a, DB>,
    position: SeriesLabelPosition,
    font_size: u32,
) -> Result<(), String> {
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .label_font((FAMILY, font_size))
        .position(position)
        .draw()
        .map_err(msg)
}

struct GasMapFigure<'a> {
    /// x, y, U*_x, U*_y per cell (row-major, x fastest).
    cells: &'a [[f64; 4]],
    case: &'a Case,
}

/// Blue (0) → green → yellow (1) colour scale.
fn colour_scale(f: f64) -> RGBColor {
    let f = f.clamp(0.0, 1.0);
    let stops = [
        (20.0, 30.0, 110.0),
        (30.0, 150.0, 140.0),
        (250.0, 230.0, 60.0),
    ];
    let (a, b, t) = if f < 0.5 {
        (stops[0], stops[1], f / 0.5)
    } else {
        (stops[1], stops[2], (f - 0.5) / 0.5)
    };
    let m = |x: f64, y: f64| (x + (y - x) * t).round() as u8;
    RGBColor(m(a.0, b.0), m(a.1, b.1), m(a.2, b.2))
}

impl Figure for GasMapFigure<'_> {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String> {
        root.fill(&WHITE).map_err(msg)?;
        let h = self.case.gas.cell_size;
        let w = self.case.geometry.width;
        let ht = self.case.geometry.fill_height + self.case.geometry.freeboard;
        let nx = (w / h).round() as usize;
        let ny = (ht / h).round() as usize;
        if self.cells.len() != nx * ny {
            return Err(format!(
                "gas_map.csv: {} cells, expected {nx} x {ny}",
                self.cells.len()
            ));
        }
        let mag = |c: &[f64; 4]| (c[2] * c[2] + c[3] * c[3]).sqrt();
        let umax = self.cells.iter().map(mag).fold(1e-9, f64::max).min(4.0);
        let umin = self
            .cells
            .iter()
            .map(mag)
            .fold(f64::INFINITY, f64::min)
            .min(umax - 1e-9);
        let mut chart = ChartBuilder::on(root)
            .caption(
                format!(
                    "gas speed U* = |ε u|/U (blue {umin:.2} … yellow {umax:.2}) and streamlines, d* = {:.2}",
                    self.case.d_star()
                ),
                (FAMILY, 28),
            )
            .margin(30)
            .x_label_area_size(70)
            .y_label_area_size(90)
            .build_cartesian_2d(0.0..1e3 * w, 0.0..1e3 * ht)
            .map_err(msg)?;
        chart
            .configure_mesh()
            .disable_mesh()
            .x_desc("x [mm]")
            .y_desc("y [mm]")
            .label_style((FAMILY, 22))
            .axis_desc_style((FAMILY, 26))
            .draw()
            .map_err(msg)?;
        chart
            .draw_series(self.cells.iter().map(|c| {
                let (x0, y0) = (1e3 * (c[0] - 0.5 * h), 1e3 * (c[1] - 0.5 * h));
                Rectangle::new(
                    [(x0, y0), (x0 + 1e3 * h, y0 + 1e3 * h)],
                    colour_scale((mag(c) - umin) / (umax - umin)).filled(),
                )
            }))
            .map_err(msg)?;
        // Streamlines: RK2 through the bilinear field of cell-centre velocities.
        let at = |x: f64, y: f64| -> [f64; 2] {
            let fx = (x / h - 0.5).clamp(0.0, (nx - 1) as f64);
            let fy = (y / h - 0.5).clamp(0.0, (ny - 1) as f64);
            let (i, j) = (
                (fx.floor() as usize).min(nx.saturating_sub(2)),
                (fy.floor() as usize).min(ny.saturating_sub(2)),
            );
            let (tx, ty) = (fx - i as f64, fy - j as f64);
            let v = |i: usize, j: usize| {
                let c = &self.cells[i.min(nx - 1) + nx * j.min(ny - 1)];
                [c[2], c[3]]
            };
            let (a, b, c, d) = (v(i, j), v(i + 1, j), v(i, j + 1), v(i + 1, j + 1));
            [0, 1].map(|k| {
                (1.0 - ty) * ((1.0 - tx) * a[k] + tx * b[k]) + ty * ((1.0 - tx) * c[k] + tx * d[k])
            })
        };
        let seeds = 16;
        for s in 0..seeds {
            let mut p = [(s as f64 + 0.5) * w / seeds as f64, 0.5 * h];
            let mut line = vec![(1e3 * p[0], 1e3 * p[1])];
            for _ in 0..2000 {
                let v = at(p[0], p[1]);
                let sp = (v[0] * v[0] + v[1] * v[1]).sqrt();
                if sp < 1e-6 {
                    break;
                }
                let ds = 0.25 * h;
                let mid = [p[0] + 0.5 * ds * v[0] / sp, p[1] + 0.5 * ds * v[1] / sp];
                let vm = at(mid[0], mid[1]);
                let sm = (vm[0] * vm[0] + vm[1] * vm[1]).sqrt().max(1e-9);
                p = [p[0] + ds * vm[0] / sm, p[1] + ds * vm[1] / sm];
                if p[0] < 0.0 || p[0] > w || p[1] < 0.0 || p[1] > ht {
                    break;
                }
                line.push((1e3 * p[0], 1e3 * p[1]));
            }
            chart
                .draw_series(LineSeries::new(line, BLACK.stroke_width(2)))
                .map_err(msg)?;
        }
        Ok(())
    }
}
