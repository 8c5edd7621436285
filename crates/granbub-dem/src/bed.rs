//! Bed builder (placeholder, being written).
