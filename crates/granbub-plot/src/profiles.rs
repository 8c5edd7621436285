//! Fig. 2(d): U* = |ε u|/U along the horizontal line through the cluster centre for several
//! clusters on one chart, each with the model's levels U_c* (inside the cluster) and U_b* (in
//! the bulk beside it) (Metzger et al., JFM 2022, section 3, Eqs. 3.1-3.3).

use std::path::Path;

use plotters::coord::Shift;
use plotters::element::DashedPathElement;
use plotters::prelude::*;

use crate::font::FAMILY;
use crate::render::{msg, render, Figure, PlotError};
use crate::style::SERIES;

/// One simulated profile and the model's levels for its cluster.
#[derive(Debug, Clone, PartialEq)]
pub struct Profile {
    /// Legend text (e.g. "d* = 1.5").
    pub label: String,
    /// (x/W, U*) along the line, x/W in [0, 1].
    pub points: Vec<(f64, f64)>,
    /// The model's U_c* for this cluster (None: the levels are not drawn).
    pub u_c_model: Option<f64>,
    /// The model's U_b* for this cluster (None: the levels are not drawn).
    pub u_b_model: Option<f64>,
}

/// The figure: profiles over x/W, the cluster's initial extent shaded.
pub struct ProfilesFigure<'a> {
    /// The profiles, drawn in the series colours.
    pub profiles: &'a [Profile],
    /// W* = W_c/W of the clusters (the shaded extent |x/W − 0.5| ≤ W*/2).
    pub w_star: f64,
    /// Caption.
    pub title: &'a str,
}

impl Figure for ProfilesFigure<'_> {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String> {
        root.fill(&WHITE).map_err(msg)?;
        let ymax = self
            .profiles
            .iter()
            .flat_map(|p| {
                p.points
                    .iter()
                    .map(|q| q.1)
                    .chain(p.u_c_model)
                    .chain(p.u_b_model)
            })
            .filter(|v| v.is_finite())
            .fold(1.5f64, f64::max)
            .min(5.0)
            * 1.1;
        let mut chart = ChartBuilder::on(root)
            .caption(self.title, (FAMILY, 30))
            .margin(30)
            .x_label_area_size(80)
            .y_label_area_size(100)
            .build_cartesian_2d(0.0..1.0, 0.0..ymax)
            .map_err(msg)?;
        chart
            .configure_mesh()
            .disable_mesh()
            .x_desc("x / W")
            .y_desc("U* = |ε u| / U")
            .label_style((FAMILY, 24))
            .axis_desc_style((FAMILY, 28))
            .draw()
            .map_err(msg)?;
        let (c0, c1) = (0.5 - 0.5 * self.w_star, 0.5 + 0.5 * self.w_star);
        chart
            .draw_series(std::iter::once(Rectangle::new(
                [(c0, 0.0), (c1, ymax)],
                RGBColor(255, 230, 150).mix(0.6).filled(),
            )))
            .map_err(msg)?;
        for (i, p) in self.profiles.iter().enumerate() {
            let colour = SERIES[i % SERIES.len()];
            let pts: Vec<(f64, f64)> = p
                .points
                .iter()
                .copied()
                .filter(|q| q.0.is_finite() && q.1.is_finite())
                .collect();
            chart
                .draw_series(LineSeries::new(pts.clone(), colour.stroke_width(3)))
                .map_err(msg)?
                .label(format!("{} (simulation)", p.label))
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 30, y)], colour.stroke_width(3))
                });
            chart
                .draw_series(pts.iter().map(|&q| Circle::new(q, 5, colour.filled())))
                .map_err(msg)?;
            if let (Some(uc), Some(ub)) = (p.u_c_model, p.u_b_model) {
                let levels = vec![
                    vec![(0.0, ub), (c0, ub)],
                    vec![(c0, uc), (c1, uc)],
                    vec![(c1, ub), (1.0, ub)],
                ];
                for (k, seg) in levels.into_iter().enumerate() {
                    let s = chart
                        .draw_series(DashedLineSeries::new(seg, 12, 8, colour.stroke_width(3)))
                        .map_err(msg)?;
                    if k == 0 {
                        s.label(format!("{}: model U_c* = {uc:.2}, U_b* = {ub:.2}", p.label))
                            .legend(move |(x, y)| {
                                DashedPathElement::new(
                                    vec![(x, y), (x + 30, y)],
                                    8,
                                    5,
                                    colour.stroke_width(3),
                                )
                            });
                    }
                }
            }
        }
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .label_font((FAMILY, 22))
            .position(SeriesLabelPosition::UpperRight)
            .draw()
            .map_err(msg)?;
        Ok(())
    }
}

/// Draws the profiles (Fig. 2d) to `out` (.png or .svg) atomically.
pub fn profiles_figure(
    out: &Path,
    profiles: &[Profile],
    w_star: f64,
    title: &str,
) -> Result<(), PlotError> {
    granbub_model::error::check_w_star(w_star)?;
    render(
        out,
        &ProfilesFigure {
            profiles,
            w_star,
            title,
        },
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn two_profiles_are_drawn_and_a_bad_w_star_refused() {
        let dir = std::env::temp_dir().join(format!("granbub-profiles-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = |label: &str, uc: f64| Profile {
            label: label.into(),
            points: (0..12)
                .map(|i| {
                    let x = (i as f64 + 0.5) / 12.0;
                    (x, if (x - 0.5).abs() < 0.075 { uc } else { 0.95 })
                })
                .collect(),
            u_c_model: Some(uc),
            u_b_model: Some(0.95),
        };
        let out = dir.join("fig2d.png");
        profiles_figure(
            &out,
            &[p("d* = 1.5", 1.29), p("d* = 0.5", 0.53)],
            0.15,
            "U*",
        )
        .unwrap();
        let bytes = std::fs::read(&out).unwrap();
        assert!(bytes.len() > 1000 && bytes.starts_with(b"\x89PNG"));
        assert!(profiles_figure(&dir.join("bad.png"), &[], 1.5, "U*").is_err());
        assert!(!dir.join("bad.png").exists());
        let _ = std::fs::remove_dir_all(&dir);
    }
}
