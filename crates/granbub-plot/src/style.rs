//! Colours and symbols of the paper's Fig. 4.

use granbub_model::Regime;
use plotters::prelude::*;

/// Region fill colour of a regime (Fig. 4: yellow, red, green, blue, purple), light enough for
/// symbols and lines to stand out.
pub fn region_colour(r: Regime) -> RGBColor {
    match r {
        Regime::RisingBubble => RGBColor(255, 225, 110),
        Regime::RisingFinger => RGBColor(240, 125, 110),
        Regime::DisintegratingBubble => RGBColor(140, 205, 130),
        Regime::SinkingDroplet => RGBColor(135, 170, 225),
        Regime::StagnantCone => RGBColor(180, 135, 210),
    }
}

/// Symbol fill colour of a simulated point of regime `r` (a saturated version of the region).
pub fn marker_colour(r: Regime) -> RGBColor {
    match r {
        Regime::RisingBubble => RGBColor(250, 200, 0),
        Regime::RisingFinger => RGBColor(215, 40, 30),
        Regime::DisintegratingBubble => RGBColor(40, 160, 50),
        Regime::SinkingDroplet => RGBColor(30, 90, 200),
        Regime::StagnantCone => RGBColor(130, 50, 170),
    }
}

/// The paper's symbol of a regime (sinking droplet △, stagnant cone ▽, rising finger ▷,
/// rising bubble ◁, disintegrating bubble ◇), as a closed polygon in pixel offsets of size `s`.
pub fn symbol(r: Regime, s: f64) -> Vec<(i32, i32)> {
    let h = 0.866 * s;
    let pts: Vec<(f64, f64)> = match r {
        Regime::SinkingDroplet => vec![(0.0, -s), (h, 0.5 * s), (-h, 0.5 * s)],
        Regime::StagnantCone => vec![(0.0, s), (h, -0.5 * s), (-h, -0.5 * s)],
        Regime::RisingFinger => vec![(s, 0.0), (-0.5 * s, -h), (-0.5 * s, h)],
        Regime::RisingBubble => vec![(-s, 0.0), (0.5 * s, -h), (0.5 * s, h)],
        Regime::DisintegratingBubble => vec![(0.0, -s), (0.8 * s, 0.0), (0.0, s), (-0.8 * s, 0.0)],
    };
    pts.into_iter()
        .map(|(x, y)| (x.round() as i32, y.round() as i32))
        .collect()
}

/// Draws a symbol at absolute backend coordinate `at` on `area` (an unshifted drawing area):
/// filled with `fill`, with a black edge.
pub fn draw_marker<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    at: (i32, i32),
    r: Regime,
    s: f64,
    fill: RGBColor,
) -> Result<(), String> {
    let shape: Vec<(i32, i32)> = symbol(r, s)
        .into_iter()
        .map(|(x, y)| (at.0 + x, at.1 + y))
        .collect();
    let mut edge = shape.clone();
    edge.push(shape[0]);
    area.draw(&Polygon::new(shape, fill.filled()))
        .map_err(crate::render::msg)?;
    area.draw(&PathElement::new(edge, BLACK.stroke_width(2)))
        .map_err(crate::render::msg)
}

/// Colours of the W* curves of Fig. 3 (W* = 0 is drawn black dashed).
pub const SERIES: [RGBColor; 6] = [
    RGBColor(0, 0, 0),
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
    RGBColor(255, 127, 14),
];

/// An axis tick's label: at most three decimals, trailing zeros dropped, and never "-0" (a tick
/// at 0 computed as −1e-17 otherwise reads "-0.0").
pub fn tick_label(v: &f64) -> String {
    let s = format!("{:.3}", v);
    let s = s.trim_end_matches('0').trim_end_matches('.');
    match s {
        "-0" | "" => "0".to_string(),
        _ => s.to_string(),
    }
}

#[cfg(test)]
mod tests {
    use super::tick_label;

    #[test]
    fn tick_labels_are_short_and_never_negative_zero() {
        assert_eq!(tick_label(&-1e-17), "0");
        assert_eq!(tick_label(&-0.0), "0");
        assert_eq!(tick_label(&0.0), "0");
        assert_eq!(tick_label(&-0.2), "-0.2");
        assert_eq!(tick_label(&1.25), "1.25");
        assert_eq!(tick_label(&10.0), "10");
        assert_eq!(tick_label(&-0.6000000000000001), "-0.6");
    }
}
