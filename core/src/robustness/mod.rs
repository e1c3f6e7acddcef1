//! Robustness: what a constant tension planned on a model does on the rig,
//! whose arrangement and inertias differ from the model's.
//!
//! - [`sampling`]: the seeded generator, random plants and percentiles.

pub mod sampling;
