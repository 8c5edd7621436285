//! The embedded DejaVu Sans font (no system font lookup), registered with plotters' ab_glyph
//! font table under the family name [`FAMILY`].

use std::sync::Once;

use plotters::style::FontStyle;

/// Family name under which the embedded font is registered.
pub const FAMILY: &str = "sans-serif";

static DEJAVU_SANS: &[u8] = include_bytes!("../assets/DejaVuSans.ttf");
static DEJAVU_SANS_OBLIQUE: &[u8] = include_bytes!("../assets/DejaVuSans-Oblique.ttf");

static REGISTER: Once = Once::new();

/// Registers the embedded fonts once per process (idempotent, thread safe).
pub fn register() {
    REGISTER.call_once(|| {
        // Both files are compiled in and known-good; a failure here is a build defect.
        if plotters::style::register_font(FAMILY, FontStyle::Normal, DEJAVU_SANS).is_err()
            || plotters::style::register_font(FAMILY, FontStyle::Oblique, DEJAVU_SANS_OBLIQUE)
                .is_err()
            || plotters::style::register_font(FAMILY, FontStyle::Italic, DEJAVU_SANS_OBLIQUE)
                .is_err()
        {
            panic!("embedded DejaVu Sans font is not a valid TrueType file");
        }
    });
}
