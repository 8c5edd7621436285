//! # granbub-plot
//!
//! The figures of Metzger et al. (JFM 2022) drawn from the analytic model of
//! [`granbub_model`], with [plotters] and an embedded DejaVu Sans font (no system fonts):
//!
//! * [`regime_map`] — Fig. 4, the regime map, with optional observed points and cone band;
//! * [`gas_shift_figure`] — Fig. 3(a), U_c* vs d*;
//! * [`neutral_buoyancy_figure`] — Fig. 3(b), Δρ*_NB vs d*.
//!
//! The format follows the file extension (`.png`, 1200×900 px, or `.svg`); files are written
//! atomically (temp file + rename), so an error never leaves a partial image.

#![warn(missing_docs)]

pub mod data;
pub mod figures;
pub mod font;
pub mod render;
pub mod style;

pub use data::{parse_cone_csv, parse_points_csv, CsvError, MapPoint, Source};
pub use figures::{
    gas_shift_figure, neutral_buoyancy_figure, regime_map, regime_map_with_unclassified,
    FIG3_W_STARS,
};
pub use render::{ImageFormat, PlotError};
