//! # musculoplan
//!
//! Sensor-less motion planning for musculoskeletal (wire-driven) arms by
//! *muscular internal force feedforward control* with end-point trajectory
//! shaping (Matsutani, Tahara, Kino, "End-point trajectory shaping based on an
//! arbitrary vector for feedforward control of muscular internal forces";
//! docs/model.md §1). A constant tension
//! `v = (I − W(θd)⁺W(θd)) k_e` makes the goal a stable equilibrium of a
//! potential field; choosing `k_e` well shapes the path taken to it.
//!
//! ## A tour of the layout
//! Pure numerics, no I/O, one module per concept of the paper:
//! - [`arm`]: two-link kinematics and dynamics (Eqs. 6–9, Table 1);
//! - [`muscles`]: the six wires, lengths `q(θ)` and moment arms `W(θ)`
//!   (Eqs. 1–3, Table 2 as reconstructed in docs/model.md §6);
//! - [`internal_force`]: the null-space projector and `v = N k_e`
//!   (Eqs. 4–5, 10–12);
//! - [`potential`]: the potential field `P(θ)` and its stability (Eq. 14);
//! - [`trajectory`]: the cubic desired path and computed torques (Eqs. 22–26);
//! - [`optimizer`]: the shaping problem (Eqs. 15–21) by a global SOCP
//!   (clarabel) or the paper's augmented-Lagrangian Nelder–Mead;
//! - [`simulation`]: forward dynamics under the step tension input
//!   (Eqs. 9–11), Dormand–Prince 5(4) or RK4;
//! - [`path_metrics`]: settling time, bulge and tracking error of a path
//!   (docs/model.md §15).
//!
//! The request → response pipeline is [`planner`] (validation, then the
//! modules above in the paper's order); [`scenarios`] holds the paper's
//! presets.
//!
//! The HTTP service is [`http`]: axum routes for the v1 contract
//! (`POST /v1/plan`, `/v1/batch`, `/v1/potential`; `GET /v1/defaults`,
//! `/v1/scenarios[/{name}]`, `/healthz`, `/readyz`, `/metrics`,
//! `/openapi.json`, Swagger UI at `/docs`). CPU work runs on a bounded
//! blocking pool ([`http::pool`]: 503 + `Retry-After` when full, 504 past the
//! compute limit); every error, axum's own rejections included, is the JSON
//! error object ([`http::error`] maps [`error::ErrorCode`] to the status).
//!
//! The motor [`bridge`] streams a plan's tension command to a rig: its
//! server side (hub, journal, endpoints) and everything above that serves
//! HTTP or draws need the `server` feature (default). Without it
//! (`cargo build --no-default-features`) the crate is the numerics, the
//! planner and the controller PC's `musculoplan bridge` client, free of the
//! web stack, SQLite and plotting.
//!
//! Errors: [`error`] (model errors with structured fields, and the one
//! client-facing error with its wire code).
#![warn(missing_docs)]

pub use musculoplan_core::{
    arm, error, internal_force, muscles, optimizer, path_metrics, planner, potential, scenarios,
    simulation, trajectory,
};

pub mod bridge;
#[cfg(feature = "server")]
pub mod http;
#[cfg(feature = "server")]
pub mod plot;
