//! # musculoplan
//!
//! Sensor-less motion planning for musculoskeletal (wire-driven) arms by
//! *muscular internal force feedforward control* with end-point trajectory
//! shaping (Matsutani, Tahara, Kino, "End-point trajectory shaping based on an
//! arbitrary vector for feedforward control of muscular internal forces";
//! the model is in `docs/model.md`). A constant tension
//! `v = (I − W(θd)⁺W(θd)) k_e` makes the goal a stable equilibrium of a
//! potential field; choosing `k_e` well shapes the path taken to it.
//!
//! ## A tour of the layout
//! The workspace has three crates:
//! - `musculoplan-api` (`api/`): the v1 wire types, serde + utoipa only, for
//!   clients;
//! - `musculoplan-core` (`core/`): the numerics, with no I/O and no web
//!   stack, one module per concept of the paper — [`arm`] (Eqs. 6–9),
//!   [`muscles`] (Eqs. 1–3), [`internal_force`] (Eqs. 4–5, 10–12),
//!   [`potential`] (Eq. 14), [`trajectory`] (Eqs. 22–26), [`optimizer`]
//!   (Eqs. 15–21: a dense interior point with Clarabel as its fallback, and
//!   the paper's Nelder–Mead), [`simulation`] (Eqs. 9–11 on generic
//!   Dormand–Prince / RK4 integrators), [`path_metrics`], [`tracking`] (a
//!   tension command that varies along the desired path, docs/model.md
//!   §22); then [`planner`]
//!   (request → response, validation naming the field), [`robustness`]
//!   (the Monte Carlo study over random plants), [`calibration`] (the
//!   arrangement fitted to measured rest poses), [`scenarios`] (the
//!   paper's presets), [`cancel`] (the token every long loop checks),
//!   [`cost`] (a request's predicted work, in integrator steps),
//!   [`answer_size`] (the size of its answer) and
//!   [`error`] (model errors with structured fields, and
//!   the one client-facing error with its wire code). They are re-exported
//!   here under the same names;
//! - `musculoplan` (this crate, `src/`): the service around them.
//!
//! In this crate:
//! - [`http`]: axum routes for the v1 contract, one module per resource
//!   (`plan`, `batch`, `potential`, `robustness`, `calibrate`, `plot`,
//!   `scenarios`, `health`, `metrics`, `bridge`, the page at `/`). CPU work
//!   runs on a bounded blocking pool ([`http::pool`]: 503 + `Retry-After`
//!   when full, 504 past the compute limit); every error, axum's own
//!   rejections included, is the JSON error object, and [`http::error`]
//!   maps each [`error::ErrorCode`] to its status in one exhaustive match;
//! - [`plot`]: the paper's figures as SVG (plotters), and the robustness
//!   study's (end points around the goal, distribution of the final error);
//! - [`bridge`]: the motor bridge, in three parts: `bridge::shared`, the
//!   sans-IO logic both ends use (safety clamps and slew limit, set-point
//!   profile, the checks of a tracking command, codecs, rest-pose
//!   detection), tested without sockets; `bridge::server`, the hub, the
//!   SQLite journal and the credentials; `bridge::controller`, the
//!   controller PC's client, jitter buffer, sinks and simulated rig;
//! - [`tls`]: the rustls configurations of the `wss://` client and the
//!   server's `--tls-cert/--tls-key`.
//!
//! [`http`], [`plot`] and the bridge's server side need the `server` feature
//! (default). Without it (`cargo build --no-default-features`) the crate is
//! the numerics, the planner CLI and the controller PC's `musculoplan bridge`
//! client, free of the web stack, SQLite and plotting.
#![warn(missing_docs)]

pub use musculoplan_core::{
    answer_size, arm, calibration, cancel, cost, equilibrium, error, internal_force, muscles,
    optimizer, path_metrics, planner, potential, robustness, scenarios, simulation, tracking,
    trajectory,
};

pub mod bridge;
#[cfg(feature = "server")]
pub mod http;
#[cfg(feature = "server")]
pub mod plot;
pub mod tls;
