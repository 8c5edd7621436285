//! How the JSON files of a run (summary.json) read back what serde_json writes for numbers that
//! are not finite.

use serde::{Deserialize, Deserializer};

/// Reads a number that may be written as `null` (NaN, ±inf) as NaN.
pub(crate) fn f64_or_nan<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    Option::<f64>::deserialize(d).map(|v| v.unwrap_or(f64::NAN))
}
