//! The paper's figures: regime map (Fig. 4), gas shift (Fig. 3a), neutral buoyancy (Fig. 3b).

use std::path::Path;

use granbub_model::{gas_shift, neutral_buoyancy, ConeBand, ModelInputs, Regime, RegimeMap};
use plotters::coord::Shift;
use plotters::element::DashedPathElement;
use plotters::prelude::*;

use crate::data::{MapPoint, Source};
use crate::font::FAMILY;
use crate::render::{msg, render, Figure, PlotError};
use crate::style::{draw_marker, marker_colour, region_colour, SERIES};

/// d* range of the figures (the paper's axes).
pub const D_STAR_RANGE: (f64, f64) = (0.5, 3.0);
/// Δρ* range of the regime map.
pub const DELTA_RHO_RANGE: (f64, f64) = (0.0, 2.0);
/// The cluster widths of Fig. 3.
pub const FIG3_W_STARS: [f64; 6] = [0.0, 0.1, 0.15, 0.3, 0.4, 1.0];

const SAMPLES: usize = 600;
const LABEL: u32 = 28;
const DESC: u32 = 32;

fn linspace(a: f64, b: f64, n: usize) -> impl Iterator<Item = f64> + Clone {
    (0..n).map(move |i| a + (b - a) * i as f64 / (n - 1) as f64)
}

/// U_c* for plotting; W* = 1 (the cluster fills the bed) means no gas shift, U_c* = 1 (section 3).
fn u_c(inputs: &ModelInputs, d: f64, w: f64) -> f64 {
    if w >= 1.0 {
        1.0
    } else {
        gas_shift::solve(d, w, inputs.re_b(), inputs.eps()).u_c_star
    }
}

/// Δρ*_NB for plotting, W* = 1 included (U_c* = 1).
fn nb(inputs: &ModelInputs, d: f64, w: f64) -> f64 {
    neutral_buoyancy::delta_rho_nb_from_u_c(
        d,
        u_c(inputs, d, w),
        inputs.re_b(),
        inputs.ar_b(),
        inputs.eps(),
    )
}

/// Splits a polyline into the pieces with y ≤ `ymax`, interpolating the crossings.
fn clip_top(points: &[(f64, f64)], ymax: f64) -> Vec<Vec<(f64, f64)>> {
    let mut out = Vec::new();
    let mut cur: Vec<(f64, f64)> = Vec::new();
    for w in points.windows(2) {
        let (a, b) = (w[0], w[1]);
        let cross = |p: (f64, f64), q: (f64, f64)| {
            let t = (ymax - p.1) / (q.1 - p.1);
            (p.0 + t * (q.0 - p.0), ymax)
        };
        match (a.1 <= ymax, b.1 <= ymax) {
            (true, true) => {
                if cur.is_empty() {
                    cur.push(a);
                }
                cur.push(b);
            }
            (true, false) => {
                if cur.is_empty() {
                    cur.push(a);
                }
                cur.push(cross(a, b));
                out.push(std::mem::take(&mut cur));
            }
            (false, true) => {
                cur.push(cross(a, b));
                cur.push(b);
            }
            (false, false) => {}
        }
    }
    if cur.len() > 1 {
        out.push(cur);
    }
    out
}

fn params_line(inputs: &ModelInputs) -> String {
    // values far from the paper's (Re_b = 88.75, Ar_b = 3.4×10⁵) in exponent form, not 309 digits
    let (re, ar) = (inputs.re_b(), inputs.ar_b());
    let re = if (1e-2..1e6).contains(&re) {
        format!("{re:.2}")
    } else {
        format!("{re:.3e}")
    };
    let ar = if (1e-2..1e11).contains(&ar) {
        format!("{:.3}×10⁵", ar / 1e5)
    } else {
        format!("{ar:.3e}")
    };
    format!("Re_b = {re},  Ar_b = {ar},  ε = {}", inputs.eps())
}

fn w_label(w: f64) -> String {
    if w >= 1.0 {
        "W* = 1 (no gas shift)".to_string()
    } else if w == 0.0 {
        "W* → 0".to_string()
    } else {
        format!("W* = {w}")
    }
}

/// A model curve computed outside the figure, e.g. the 2-D finite-cluster model
/// (`granbub_model::finite_cluster`), which is a numerical solve per point: drawn as a thick
/// dotted line over the paper's curves, with its label in the legend.
#[derive(Debug, Clone, PartialEq)]
pub struct ExtraCurve {
    /// The legend's label.
    pub label: String,
    /// (d*, value) in increasing d*.
    pub points: Vec<(f64, f64)>,
    /// Drawn in the colour of the figure's curve of this index (the model's curve of the same
    /// W* in Fig. 3); `None`: the extra curves' own colours in turn.
    pub like_series: Option<usize>,
}

impl ExtraCurve {
    fn colour(&self, i: usize) -> RGBColor {
        match self.like_series {
            Some(k) => SERIES[k % SERIES.len()],
            None => EXTRA_COLOURS[i % EXTRA_COLOURS.len()],
        }
    }
}

const EXTRA_COLOURS: [RGBColor; 3] = [
    RGBColor(20, 20, 20),
    RGBColor(200, 30, 30),
    RGBColor(30, 120, 200),
];

/// Fig. 4: the regime map with its analytic regions, neutral buoyancy lines and observed points.
pub struct RegimeMapFigure<'a> {
    /// Model inputs, W* and optional cone band.
    pub map: &'a RegimeMap,
    /// Observed points to overlay (may be empty).
    pub points: &'a [MapPoint],
    /// Simulated points whose regime the classifier could not decide: (d*, Δρ*), drawn as
    /// hollow grey circles.
    pub unclassified: &'a [(f64, f64)],
    /// Further neutral-buoyancy limits (the 2-D finite-cluster model's), dotted.
    pub extra: &'a [ExtraCurve],
}

fn cone_polygon(band: &ConeBand) -> Option<Vec<(f64, f64)>> {
    let (x0, x1) = D_STAR_RANGE;
    let (_, ymax) = DELTA_RHO_RANGE;
    let pts = band.points();
    let lo = pts[0].0.max(1.0).max(x0);
    let hi = pts[pts.len() - 1].0.min(x1);
    if hi <= lo {
        return None;
    }
    let mut xs: Vec<f64> = linspace(lo, hi, SAMPLES).collect();
    xs.extend(pts.iter().map(|p| p.0).filter(|&d| d > lo && d < hi));
    xs.sort_by(f64::total_cmp);
    let mut poly: Vec<(f64, f64)> = xs
        .iter()
        .filter_map(|&d| band.upper(d).map(|u| (d, u.min(ymax))))
        .collect();
    poly.push((hi, 1.0));
    poly.push((lo, 1.0));
    Some(poly)
}

impl Figure for RegimeMapFigure<'_> {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String> {
        let map = self.map;
        let inputs = map.inputs();
        let w = map.w_star();
        let (x0, x1) = D_STAR_RANGE;
        let (y0, y1) = DELTA_RHO_RANGE;
        root.fill(&WHITE).map_err(msg)?;
        let (left, right) = root.split_horizontally(850);
        let mut chart = ChartBuilder::on(&left)
            .margin_top(40)
            .margin_left(20)
            .margin_right(30)
            .margin_bottom(20)
            .x_label_area_size(95)
            .y_label_area_size(115)
            .build_cartesian_2d(x0..x1, y0..y1)
            .map_err(msg)?;

        // Regions: blue (sinking droplet) everywhere, the others painted on top.
        let nb_at = |d: f64| nb(inputs, d, w);
        let xs_small: Vec<f64> = linspace(x0, 1.0, SAMPLES / 2).collect();
        let xs_large: Vec<f64> = linspace(1.0, x1, SAMPLES).collect();
        let area = |poly: Vec<(f64, f64)>, r: Regime| Polygon::new(poly, region_colour(r).filled());
        chart
            .draw_series(std::iter::once(area(
                vec![(x0, y0), (x1, y0), (x1, y1), (x0, y1)],
                Regime::SinkingDroplet,
            )))
            .map_err(msg)?;
        // Rising bubble: below min(1, NB).
        let mut rb = vec![(x0, y0)];
        rb.extend(
            xs_small
                .iter()
                .chain(xs_large.iter().skip(1))
                .map(|&d| (d, nb_at(d).min(1.0).clamp(y0, y1))),
        );
        rb.push((x1, y0));
        chart
            .draw_series(std::iter::once(area(rb, Regime::RisingBubble)))
            .map_err(msg)?;
        // Rising finger: d* > 1, NB ≤ Δρ* < 1.
        let mut rf: Vec<(f64, f64)> = xs_large
            .iter()
            .map(|&d| (d, nb_at(d).clamp(y0, 1.0)))
            .collect();
        rf.push((x1, 1.0));
        rf.push((1.0, 1.0));
        chart
            .draw_series(std::iter::once(area(rf, Regime::RisingFinger)))
            .map_err(msg)?;
        // Disintegrating bubble: d* < 1, 1 ≤ Δρ* < NB.
        let mut db: Vec<(f64, f64)> = xs_small
            .iter()
            .map(|&d| (d, nb_at(d).clamp(1.0, y1)))
            .collect();
        db.push((1.0, 1.0));
        db.push((x0, 1.0));
        chart
            .draw_series(std::iter::once(area(db, Regime::DisintegratingBubble)))
            .map_err(msg)?;
        // Stagnant cone, only where a band is given.
        let cone = map.cone().and_then(cone_polygon);
        if let Some(poly) = cone.clone() {
            chart
                .draw_series(std::iter::once(area(poly, Regime::StagnantCone)))
                .map_err(msg)?;
        }

        // Neutral buoyancy limits: W* solid, W* → 0 (Δρ* = 1) dashed.
        chart
            .draw_series(DashedLineSeries::new(
                vec![(x0, 1.0), (x1, 1.0)],
                18,
                10,
                BLACK.stroke_width(3),
            ))
            .map_err(msg)?;
        let line: Vec<(f64, f64)> = xs_small
            .iter()
            .chain(xs_large.iter().skip(1))
            .map(|&d| (d, nb_at(d)))
            .collect();
        for piece in clip_top(&line, y1) {
            chart
                .draw_series(LineSeries::new(piece, BLACK.stroke_width(4)))
                .map_err(msg)?;
        }
        for (i, c) in self.extra.iter().enumerate() {
            let colour = c.colour(i);
            for piece in clip_top(&c.points, y1) {
                chart
                    .draw_series(DashedLineSeries::new(piece, 5, 7, colour.stroke_width(5)))
                    .map_err(msg)?;
            }
        }

        // Frame and axes.
        chart
            .draw_series(std::iter::once(Rectangle::new(
                [(x0, y0), (x1, y1)],
                BLACK.stroke_width(3),
            )))
            .map_err(msg)?;
        chart
            .configure_mesh()
            .disable_mesh()
            .x_desc("d* = d_c / d_b")
            .y_desc("Δρ* = (ρ_c − ρ_g) / (ρ_b − ρ_g)")
            .x_labels(6)
            .y_labels(5)
            .x_label_formatter(&|v| format!("{v:.1}"))
            .y_label_formatter(&|v| format!("{v:.1}"))
            .label_style((FAMILY, LABEL))
            .axis_desc_style((FAMILY, DESC))
            .axis_style(BLACK.stroke_width(2))
            .set_all_tick_mark_size(10)
            .draw()
            .map_err(msg)?;

        // Observed points, drawn in absolute pixel coordinates on the root area.
        for p in self.points {
            if !(p.d_star >= x0 && p.d_star <= x1 && p.delta_rho >= y0 && p.delta_rho <= y1) {
                continue;
            }
            let at = chart.backend_coord(&(p.d_star, p.delta_rho));
            let fill = match p.source {
                Source::Sim => marker_colour(p.regime),
                Source::Exp => BLACK,
            };
            draw_marker(root, at, p.regime, 13.0, fill)?;
        }
        for &(d, r) in self.unclassified {
            if !(d >= x0 && d <= x1 && r >= y0 && r <= y1) {
                continue;
            }
            draw_unclassified(root, chart.backend_coord(&(d, r)), 11)?;
        }

        // Legend panel on the right.
        draw_map_legend(&right, root, w, inputs, cone.is_some(), self)
    }
}

fn draw_map_legend<DB: DrawingBackend>(
    panel: &DrawingArea<DB, Shift>,
    root: &DrawingArea<DB, Shift>,
    w: f64,
    inputs: &ModelInputs,
    with_cone: bool,
    fig: &RegimeMapFigure<'_>,
) -> Result<(), String> {
    let (points, with_unclassified, extra) = (fig.points, !fig.unclassified.is_empty(), fig.extra);
    let (ox, oy) = panel.get_base_pixel();
    let text = |s: &str, x: i32, y: i32, size: u32| {
        panel
            .draw(&Text::new(
                s.to_string(),
                (x, y),
                (FAMILY, size).into_font().color(&BLACK),
            ))
            .map_err(msg)
    };
    let mut y = 50;
    text("Regime", 10, y, 30)?;
    y += 50;
    let regimes: Vec<Regime> = [
        Regime::SinkingDroplet,
        Regime::StagnantCone,
        Regime::RisingFinger,
        Regime::RisingBubble,
        Regime::DisintegratingBubble,
    ]
    .into_iter()
    .filter(|&r| r != Regime::StagnantCone || with_cone || points.iter().any(|p| p.regime == r))
    .collect();
    for r in regimes {
        panel
            .draw(&Rectangle::new(
                [(10, y - 4), (62, y + 32)],
                region_colour(r).filled(),
            ))
            .map_err(msg)?;
        panel
            .draw(&Rectangle::new(
                [(10, y - 4), (62, y + 32)],
                BLACK.stroke_width(1),
            ))
            .map_err(msg)?;
        draw_marker(root, (ox + 36, oy + y + 14), r, 11.0, marker_colour(r))?;
        let label = if r == Regime::StagnantCone && with_cone {
            "stagnant cone (band from simulations)"
        } else {
            r.label()
        };
        text(label, 76, y + 2, 26)?;
        y += 52;
    }
    y += 20;
    text("Neutral buoyancy", 10, y, 30)?;
    y += 50;
    panel
        .draw(&PathElement::new(
            vec![(10, y + 14), (62, y + 14)],
            BLACK.stroke_width(4),
        ))
        .map_err(msg)?;
    text(&format!("W* = {w}"), 76, y + 2, 26)?;
    y += 46;
    panel
        .draw(&DashedPathElement::new(
            vec![(10, y + 14), (62, y + 14)],
            12,
            7,
            BLACK.stroke_width(3),
        ))
        .map_err(msg)?;
    text("W* → 0 (Δρ* = 1)", 76, y + 2, 26)?;
    y += 46;
    for (i, c) in extra.iter().enumerate() {
        let colour = c.colour(i);
        panel
            .draw(&DashedPathElement::new(
                vec![(10, y + 14), (62, y + 14)],
                5,
                7,
                colour.stroke_width(5),
            ))
            .map_err(msg)?;
        text(&c.label, 76, y + 2, 22)?;
        y += 46;
    }
    let has = |src: Source| points.iter().find(|p| p.source == src);
    if !points.is_empty() || with_unclassified {
        y += 20;
        text("Symbols", 10, y, 30)?;
        y += 50;
        if let Some(p) = has(Source::Sim) {
            draw_marker(
                root,
                (ox + 36, oy + y + 14),
                p.regime,
                11.0,
                marker_colour(p.regime),
            )?;
            text("simulation", 76, y + 2, 26)?;
            y += 46;
        }
        if let Some(p) = has(Source::Exp) {
            draw_marker(root, (ox + 36, oy + y + 14), p.regime, 11.0, BLACK)?;
            text("experiment", 76, y + 2, 26)?;
            y += 46;
        }
        if with_unclassified {
            draw_unclassified(root, (ox + 36, oy + y + 14), 10)?;
            text("simulation, ambiguous", 76, y + 2, 26)?;
            y += 46;
        }
    }
    let _ = y;
    text(&params_line(inputs), 10, 860, 18)?;
    Ok(())
}

/// A hollow grey circle: a simulated point the classifier called ambiguous.
fn draw_unclassified<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    at: (i32, i32),
    r: i32,
) -> Result<(), String> {
    root.draw(&Circle::new(at, r, WHITE.filled()))
        .map_err(msg)?;
    root.draw(&Circle::new(at, r, RGBColor(110, 110, 110).stroke_width(3)))
        .map_err(msg)
}

/// Draws the regime map (Fig. 4) for `map` (inputs, W*, optional cone band) with the observed
/// `points` overlaid, to `out` (.png or .svg), atomically.
pub fn regime_map(out: &Path, map: &RegimeMap, points: &[MapPoint]) -> Result<(), PlotError> {
    regime_map_with_unclassified(out, map, points, &[])
}

/// [`regime_map`] plus simulated points of no decided regime (hollow grey circles).
pub fn regime_map_with_unclassified(
    out: &Path,
    map: &RegimeMap,
    points: &[MapPoint],
    unclassified: &[(f64, f64)],
) -> Result<(), PlotError> {
    regime_map_with(out, map, points, unclassified, &[])
}

/// [`regime_map_with_unclassified`] plus further neutral-buoyancy limits (dotted), e.g. the 2-D
/// finite-cluster model's.
pub fn regime_map_with(
    out: &Path,
    map: &RegimeMap,
    points: &[MapPoint],
    unclassified: &[(f64, f64)],
    extra: &[ExtraCurve],
) -> Result<(), PlotError> {
    render(
        out,
        &RegimeMapFigure {
            map,
            points,
            unclassified,
            extra,
        },
    )
}

/// Which curve family of Fig. 3.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Fig3 {
    /// (a) gas shift U_c*(d*).
    GasShift,
    /// (b) neutral buoyancy limit Δρ*_NB(d*).
    NeutralBuoyancy,
}

/// Fig. 3 (a) or (b): one curve per W*, W* = 0 dashed.
pub struct Fig3Figure<'a> {
    /// Which panel.
    pub kind: Fig3,
    /// Model inputs (Re_b, Ar_b, ε).
    pub inputs: &'a ModelInputs,
    /// Cluster widths, each in [0, 1] (1 = no gas shift).
    pub w_stars: &'a [f64],
    /// Simulated values drawn over the curves (empty: the model alone).
    pub points: &'a [Fig3Point],
    /// Further model curves (the 2-D finite-cluster model's), dotted.
    pub extra: &'a [ExtraCurve],
}

/// How a simulated value of Fig. 3 was measured (its marker).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Fig3Measure {
    /// The paper's definition (centre line through the cluster, whole vibration periods): a
    /// filled triangle, as the paper's Fig. 3a.
    CentreLine,
    /// The mean over the cluster's gas cells: an open circle.
    VolumeMean,
}

/// A simulated point drawn over Fig. 3's curves.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Fig3Point {
    /// d* of the run.
    pub d_star: f64,
    /// The simulated value (U_c* for panel a, Δρ* for panel b).
    pub value: f64,
    /// How it was measured.
    pub measure: Fig3Measure,
}

impl Figure for Fig3Figure<'_> {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String> {
        let inputs = self.inputs;
        let (x0, x1) = D_STAR_RANGE;
        let f = |d: f64, w: f64| match self.kind {
            Fig3::GasShift => u_c(inputs, d, w),
            Fig3::NeutralBuoyancy => nb(inputs, d, w),
        };
        let curves: Vec<(f64, Vec<(f64, f64)>)> = self
            .w_stars
            .iter()
            .map(|&w| (w, linspace(x0, x1, SAMPLES).map(|d| (d, f(d, w))).collect()))
            .collect();
        let ymax_data = curves
            .iter()
            .flat_map(|(_, c)| c.iter().map(|p| p.1))
            .chain(self.extra.iter().flat_map(|c| c.points.iter().map(|p| p.1)))
            .chain(
                self.points
                    .iter()
                    .map(|p| p.value)
                    .filter(|v| v.is_finite()),
            )
            .fold(1.0f64, f64::max);
        let ymax = ((ymax_data * 1.08) / 0.5).ceil() * 0.5;
        let (y_desc, pos) = match self.kind {
            Fig3::GasShift => ("gas shift U_c* = u_c / U", SeriesLabelPosition::UpperLeft),
            Fig3::NeutralBuoyancy => (
                "neutral buoyancy limit Δρ*_NB",
                SeriesLabelPosition::UpperRight,
            ),
        };
        root.fill(&WHITE).map_err(msg)?;
        let mut chart = ChartBuilder::on(root)
            .margin_top(40)
            .margin_left(20)
            .margin_right(50)
            .margin_bottom(20)
            .x_label_area_size(95)
            .y_label_area_size(115)
            .build_cartesian_2d(x0..x1, 0.0..ymax)
            .map_err(msg)?;
        chart
            .configure_mesh()
            .disable_x_mesh()
            .disable_y_mesh()
            .x_desc("d* = d_c / d_b")
            .y_desc(y_desc)
            .x_labels(6)
            .y_labels(((ymax / 0.5) as usize + 1).min(12))
            .x_label_formatter(&|v| format!("{v:.1}"))
            .y_label_formatter(&|v| format!("{v:.1}"))
            .label_style((FAMILY, LABEL))
            .axis_desc_style((FAMILY, DESC))
            .axis_style(BLACK.stroke_width(2))
            .set_all_tick_mark_size(10)
            .draw()
            .map_err(msg)?;
        // Reference lines: no shift / equal density (y = 1) and equal size (d* = 1).
        let grey = RGBColor(170, 170, 170);
        chart
            .draw_series(LineSeries::new(
                vec![(x0, 1.0), (x1, 1.0)],
                grey.stroke_width(1),
            ))
            .map_err(msg)?;
        chart
            .draw_series(LineSeries::new(
                vec![(1.0, 0.0), (1.0, ymax)],
                grey.stroke_width(1),
            ))
            .map_err(msg)?;
        for (i, (w, curve)) in curves.into_iter().enumerate() {
            let colour = SERIES[i % SERIES.len()];
            let label = w_label(w);
            if w == 0.0 {
                chart
                    .draw_series(DashedLineSeries::new(curve, 16, 9, colour.stroke_width(4)))
                    .map_err(msg)?
                    .label(label)
                    .legend(move |(x, y)| {
                        DashedPathElement::new(
                            vec![(x, y), (x + 44, y)],
                            12,
                            6,
                            colour.stroke_width(4),
                        )
                    });
            } else {
                chart
                    .draw_series(LineSeries::new(curve, colour.stroke_width(4)))
                    .map_err(msg)?
                    .label(label)
                    .legend(move |(x, y)| {
                        PathElement::new(vec![(x, y), (x + 44, y)], colour.stroke_width(4))
                    });
            }
        }
        for (i, c) in self.extra.iter().enumerate() {
            let colour = c.colour(i);
            chart
                .draw_series(DashedLineSeries::new(
                    c.points.clone(),
                    5,
                    7,
                    colour.stroke_width(5),
                ))
                .map_err(msg)?
                .label(c.label.clone())
                .legend(move |(x, y)| {
                    DashedPathElement::new(vec![(x, y), (x + 44, y)], 5, 6, colour.stroke_width(5))
                });
        }
        let sim = |measure: Fig3Measure| -> Vec<(f64, f64)> {
            self.points
                .iter()
                .filter(|p| p.measure == measure && p.value.is_finite())
                .filter(|p| (x0..=x1).contains(&p.d_star))
                .map(|p| (p.d_star, p.value))
                .collect()
        };
        let line = sim(Fig3Measure::CentreLine);
        if !line.is_empty() {
            chart
                .draw_series(line.into_iter().map(|c| {
                    EmptyElement::at(c)
                        + Polygon::new(vec![(0, -14), (-14, 11), (14, 11)], BLACK.filled())
                }))
                .map_err(msg)?
                .label("simulation (centre line)")
                .legend(|(x, y)| {
                    EmptyElement::at((x + 22, y))
                        + Polygon::new(vec![(0, -12), (-12, 9), (12, 9)], BLACK.filled())
                });
        }
        let volume = sim(Fig3Measure::VolumeMean);
        if !volume.is_empty() {
            chart
                .draw_series(
                    volume
                        .into_iter()
                        .map(|c| Circle::new(c, 10, BLACK.stroke_width(3))),
                )
                .map_err(msg)?
                .label("simulation (cluster cells)")
                .legend(|(x, y)| Circle::new((x + 22, y), 9, BLACK.stroke_width(3)));
        }
        chart
            .draw_series(std::iter::once(Rectangle::new(
                [(x0, 0.0), (x1, ymax)],
                BLACK.stroke_width(3),
            )))
            .map_err(msg)?;
        chart
            .configure_series_labels()
            .position(pos)
            .margin(20)
            .legend_area_size(60)
            .label_font((FAMILY, 26))
            .background_style(WHITE.mix(0.9))
            .border_style(BLACK)
            .draw()
            .map_err(msg)?;
        root.draw(&Text::new(
            params_line(inputs),
            (140, 8),
            (FAMILY, 22).into_font().color(&BLACK),
        ))
        .map_err(msg)?;
        Ok(())
    }
}

fn check_w_stars(w_stars: &[f64]) -> Result<(), PlotError> {
    for &w in w_stars {
        if w != 1.0 {
            granbub_model::error::check_w_star(w)?;
        }
    }
    Ok(())
}

/// Fig. 3(a): gas shift U_c* vs d* for each W* (W* = 1 allowed: no shift), to `out` atomically.
pub fn gas_shift_figure(
    out: &Path,
    inputs: &ModelInputs,
    w_stars: &[f64],
) -> Result<(), PlotError> {
    gas_shift_figure_with_points(out, inputs, w_stars, &[])
}

/// Fig. 3(a) with simulated U_c* drawn over the model's curves (triangles: centre line as the
/// paper measures it; open circles: mean over the cluster's cells), to `out` atomically.
pub fn gas_shift_figure_with_points(
    out: &Path,
    inputs: &ModelInputs,
    w_stars: &[f64],
    points: &[Fig3Point],
) -> Result<(), PlotError> {
    gas_shift_figure_with(out, inputs, w_stars, points, &[])
}

/// [`gas_shift_figure_with_points`] plus further model curves (dotted), e.g. the 2-D
/// finite-cluster model's.
pub fn gas_shift_figure_with(
    out: &Path,
    inputs: &ModelInputs,
    w_stars: &[f64],
    points: &[Fig3Point],
    extra: &[ExtraCurve],
) -> Result<(), PlotError> {
    check_w_stars(w_stars)?;
    render(
        out,
        &Fig3Figure {
            kind: Fig3::GasShift,
            inputs,
            w_stars,
            points,
            extra,
        },
    )
}

/// Fig. 3(b): neutral buoyancy limit Δρ*_NB vs d* for each W* (W* = 0 dashed), to `out` atomically.
pub fn neutral_buoyancy_figure(
    out: &Path,
    inputs: &ModelInputs,
    w_stars: &[f64],
) -> Result<(), PlotError> {
    neutral_buoyancy_figure_with(out, inputs, w_stars, &[])
}

/// [`neutral_buoyancy_figure`] plus further limits (dotted), e.g. the 2-D finite-cluster model's.
pub fn neutral_buoyancy_figure_with(
    out: &Path,
    inputs: &ModelInputs,
    w_stars: &[f64],
    extra: &[ExtraCurve],
) -> Result<(), PlotError> {
    check_w_stars(w_stars)?;
    render(
        out,
        &Fig3Figure {
            kind: Fig3::NeutralBuoyancy,
            inputs,
            w_stars,
            points: &[],
            extra,
        },
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn clip_top_splits_at_the_border() {
        let line = [(0.0, 3.0), (1.0, 1.0), (2.0, 1.0), (3.0, 3.0)];
        let pieces = clip_top(&line, 2.0);
        assert_eq!(pieces.len(), 1);
        assert_eq!(pieces[0].first(), Some(&(0.5, 2.0)));
        assert_eq!(pieces[0].last(), Some(&(2.5, 2.0)));
        assert!(clip_top(&[(0.0, 3.0), (1.0, 4.0)], 2.0).is_empty());
    }

    #[test]
    fn w_star_one_means_no_shift() {
        let p = ModelInputs::paper();
        assert_eq!(u_c(&p, 2.0, 1.0), 1.0);
        assert!(nb(&p, 2.0, 1.0) < nb(&p, 2.0, 0.4));
        assert!((nb(&p, 2.0, 0.0) - 1.0).abs() < 1e-12);
    }
}
