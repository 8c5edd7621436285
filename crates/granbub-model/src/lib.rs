//! Analytic model (placeholder, being written).
