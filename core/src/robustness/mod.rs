//! Robustness: what a constant tension planned on a model does on the rig,
//! whose arrangement and inertias differ from the model's.
//!
//! - [`sampling`]: the seeded generator, random plants and percentiles;
//! - [`scope`]: what a study reads of its request — the methods it
//!   studies, the fields it refuses, the bounds on each σ;
//! - [`study()`]: the Monte Carlo study of `POST /v1/robustness`.

pub mod sampling;
pub mod scope;
pub mod study;

pub use study::{MAX_SIMULATED_SECONDS, MAX_STUDY_SAMPLES, study};
