//! # granbub-plot
//!
//! The figures of Metzger et al. (JFM 2022) drawn from the analytic model of
//! [`granbub_model`], with [plotters] and an embedded DejaVu Sans font (no system fonts):
//!
//! * [`regime_map`] — Fig. 4, the regime map, with optional observed points and cone band;
//! * [`gas_shift_figure`] — Fig. 3(a), U_c* vs d*;
//! * [`neutral_buoyancy_figure`] — Fig. 3(b), Δρ*_NB vs d*;
//! * [`profiles_figure`] — Fig. 2(d), simulated U* profiles across the bed with the model's levels.
//!
//! The format follows the file extension (`.png`, 1200×900 px, or `.svg`); files are drawn in
//! memory and written atomically with `granbub_dem::io::write_atomic_bytes` (temp file, fsync,
//! rename), so an error never leaves a partial image.

#![warn(missing_docs)]

pub mod data;
pub mod figures;
pub mod font;
pub mod profiles;
pub mod render;
pub mod style;

pub use data::{parse_cone_csv, parse_points_csv, CsvError, MapPoint, Source};
pub use figures::{
    gas_shift_figure, gas_shift_figure_with, gas_shift_figure_with_points, neutral_buoyancy_figure,
    neutral_buoyancy_figure_with, regime_map, regime_map_with, regime_map_with_unclassified,
    ExtraCurve, Fig3Measure, Fig3Point, FIG3_W_STARS,
};
pub use profiles::{profiles_figure, Profile};
pub use render::{ImageFormat, PlotError};
