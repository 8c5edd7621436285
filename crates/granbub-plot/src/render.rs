//! Output format from the file extension and atomic writing (drawn in memory, then written with
//! `granbub_dem::io::write_atomic_bytes`: temp file, fsync, rename).

use std::path::{Path, PathBuf};

use plotters::coord::Shift;
use plotters::prelude::*;

/// Errors of the figure functions.
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    /// The output path does not end in `.png` or `.svg`.
    #[error(
        "cannot write '{0}': unsupported image format, use a file name ending in .png or .svg"
    )]
    UnsupportedFormat(PathBuf),
    /// A model input is invalid (e.g. W* outside [0, 1)).
    #[error(transparent)]
    Model(#[from] granbub_model::ModelError),
    /// Writing the file failed.
    #[error("cannot write '{path}': {source}")]
    Io {
        /// The file that could not be written.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// Drawing failed inside plotters.
    #[error("drawing '{path}' failed: {message}")]
    Draw {
        /// The file being drawn.
        path: PathBuf,
        /// plotters' message.
        message: String,
    },
}

impl PlotError {
    /// True for errors caused by the caller's input (bad extension, invalid parameter) rather than
    /// by the system (I/O, drawing): front ends map these to a usage error.
    pub fn is_input_error(&self) -> bool {
        matches!(self, PlotError::UnsupportedFormat(_) | PlotError::Model(_))
    }
}

/// Image format, chosen from the output file's extension.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ImageFormat {
    /// Raster PNG.
    Png,
    /// Vector SVG.
    Svg,
}

impl ImageFormat {
    /// `.png` → PNG, `.svg` → SVG (case-insensitive); anything else is an error.
    pub fn from_path(path: &Path) -> Result<Self, PlotError> {
        match path
            .extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase)
            .as_deref()
        {
            Some("png") => Ok(ImageFormat::Png),
            Some("svg") => Ok(ImageFormat::Svg),
            _ => Err(PlotError::UnsupportedFormat(path.to_path_buf())),
        }
    }
}

/// Figure size in pixels (PNG) or SVG user units.
pub const SIZE: (u32, u32) = (1200, 900);

/// A figure that can be drawn on any plotters backend.
pub trait Figure {
    /// Draws the figure on `root`; errors are plotters' messages.
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String>;
}

/// Converts a plotters error into a message.
pub(crate) fn msg<E: std::fmt::Display>(e: E) -> String {
    e.to_string()
}

/// Renders `fig` to `out` atomically: the image is drawn in memory and written with
/// [`granbub_dem::io::write_atomic_bytes`] (a temporary file in the same directory, fsynced and
/// renamed over `out`), so on any error no (partial) `out` exists (and an existing `out` is
/// left untouched).
pub fn render<F: Figure>(out: &Path, fig: &F) -> Result<(), PlotError> {
    let format = ImageFormat::from_path(out)?;
    crate::font::register();
    if out.file_name().is_none() {
        return Err(PlotError::UnsupportedFormat(out.to_path_buf()));
    }
    match format {
        ImageFormat::Png => write_png(out, SIZE, |root| fig.draw(root)),
        ImageFormat::Svg => {
            let mut svg = String::new();
            {
                let root = SVGBackend::with_string(&mut svg, SIZE).into_drawing_area();
                fig.draw(&root).map_err(|m| draw_err(out, m))?;
                root.present().map_err(|e| draw_err(out, e.to_string()))?;
            }
            granbub_dem::io::write_atomic_bytes(out, svg.as_bytes()).map_err(|e| io_err(out, e))
        }
    }
}

/// Draws a PNG of `size` pixels with `draw` in memory (RGB, starting black) and writes it to
/// `out` atomically with [`granbub_dem::io::write_atomic_bytes`]; the bytes are those of
/// plotters' `BitMapBackend` writing to a file (`image`'s PNG encoder at its defaults).
pub fn write_png<F>(out: &Path, size: (u32, u32), draw: F) -> Result<(), PlotError>
where
    F: FnOnce(&DrawingArea<BitMapBackend<'_>, Shift>) -> Result<(), String>,
{
    use image::ImageEncoder;
    let mut rgb = vec![0u8; size.0 as usize * size.1 as usize * 3];
    {
        let root = BitMapBackend::with_buffer(&mut rgb, size).into_drawing_area();
        draw(&root).map_err(|m| draw_err(out, m))?;
        root.present().map_err(|e| draw_err(out, e.to_string()))?;
    }
    let mut png = Vec::new();
    image::codecs::png::PngEncoder::new(&mut png)
        .write_image(&rgb, size.0, size.1, image::ColorType::Rgb8)
        .map_err(|e| draw_err(out, e.to_string()))?;
    granbub_dem::io::write_atomic_bytes(out, &png).map_err(|e| io_err(out, e))
}

fn draw_err(out: &Path, message: String) -> PlotError {
    PlotError::Draw {
        path: out.to_path_buf(),
        message,
    }
}

fn io_err(out: &Path, source: std::io::Error) -> PlotError {
    PlotError::Io {
        path: out.to_path_buf(),
        source,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn format_from_extension() {
        assert_eq!(
            ImageFormat::from_path(Path::new("a/b.PNG")).unwrap(),
            ImageFormat::Png
        );
        assert_eq!(
            ImageFormat::from_path(Path::new("b.svg")).unwrap(),
            ImageFormat::Svg
        );
        for bad in ["b.jpg", "b", "b.png.txt"] {
            let e = ImageFormat::from_path(Path::new(bad)).unwrap_err();
            assert!(
                e.is_input_error() && e.to_string().contains(".png or .svg"),
                "{e}"
            );
        }
    }

    #[test]
    fn renders_atomically() {
        let dir = std::env::temp_dir().join(format!("granbub-plot-test-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let map = granbub_model::RegimeMap::paper();
        let png = dir.join("map.png");
        crate::regime_map(&png, &map, &[]).unwrap();
        let bytes = std::fs::read(&png).unwrap();
        assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n");
        let svg = dir.join("map.svg");
        crate::regime_map(&svg, &map, &[]).unwrap();
        assert!(std::fs::read_to_string(&svg).unwrap().starts_with("<svg"));
        let names: Vec<String> = std::fs::read_dir(&dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        assert_eq!(names.len(), 2, "no temp files left: {names:?}");
        let bad = crate::gas_shift_figure(
            &dir.join("gs.svg"),
            &granbub_model::ModelInputs::paper(),
            &[1.5],
        );
        assert!(matches!(bad, Err(PlotError::Model(_))));
        assert!(!dir.join("gs.svg").exists());
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn ambiguous_points_are_drawn_with_a_legend_entry() {
        let dir = std::env::temp_dir().join(format!("granbub-plot-amb-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let map = granbub_model::RegimeMap::paper();
        let (a, b) = (dir.join("a.svg"), dir.join("b.svg"));
        crate::regime_map(&a, &map, &[]).unwrap();
        crate::regime_map_with_unclassified(&b, &map, &[], &[(1.5, 1.1), (9.0, 1.0)]).unwrap();
        let (a, b) = (
            std::fs::read_to_string(&a).unwrap(),
            std::fs::read_to_string(&b).unwrap(),
        );
        assert!(!a.contains("simulation, ambiguous"));
        assert!(b.contains("simulation, ambiguous"), "legend entry");
        // one circle (fill + outline) on the map, the off-range point skipped, one in the legend
        let circles = |s: &str| s.matches("<circle").count();
        assert_eq!(circles(&b) - circles(&a), 4);
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
