//! DEM engine (being written).
