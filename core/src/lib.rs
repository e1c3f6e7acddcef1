//! # musculoplan-core
//!
//! The numerics of musculoplan, with no I/O: a planar two-link arm driven
//! by six straight wires, the muscular internal force that makes the goal a
//! stable equilibrium of a potential field, the optimiser that shapes the
//! end-point path by the choice of the arbitrary vector `k_e`, and the
//! simulation that shows what the arm does under the resulting constant
//! tension (Matsutani, Tahara & Kino; the model, its equations and every
//! rule this crate adds are in `docs/model.md`).
//!
//! ## A tour of the layout
//! One module per concept of the paper, in the order the planner uses them:
//! - [`arm`]: two-link kinematics and dynamics (Eqs. 6–9, Table 1);
//! - [`muscles`]: the six wires, lengths `q(θ)` and moment arms `W(θ)`
//!   (Eqs. 1–3; the default arrangement of `docs/model.md` §6);
//! - [`internal_force`]: the null-space projector and `v = N k_e`
//!   (Eqs. 4–5, 10–12);
//! - [`potential`]: the potential field `P(θ)` and its stability (Eq. 14);
//! - [`trajectory`]: the desired path (the paper's cubic, Eq. 22, or the
//!   minimum-jerk quintic) and computed torques (Eqs. 22–26);
//! - [`optimizer`]: the shaping problem (Eqs. 15–21) as a second-order cone
//!   program (a dense interior point, with Clarabel as its fallback; one
//!   file per stage under `optimizer/socp/`) or by the paper's
//!   augmented-Lagrangian Nelder–Mead;
//! - [`simulation`]: forward dynamics under the step tension input
//!   (Eqs. 9–11) or a time-varying
//!   [`TensionCommand`](simulation::TensionCommand), Dormand–Prince 5(4) or
//!   RK4;
//! - [`tracking`]: a tension that follows the desired path instant by
//!   instant, then holds a constant internal force: it produces the
//!   simulation's command;
//! - [`path_metrics`]: settling time, bulge and tracking error of a path;
//! - [`equilibrium`]: where a tension really settles on another arm (the
//!   rig, the `plant`) and the drift of that rest point per attachment error;
//! - [`calibration`]: the arrangement fitted to measured rest poses, and the
//!   choice of tensions to measure them with.
//!
//! [`cancel`] is the token every long loop checks, so that a computation
//! nobody waits for stops; [`cost`] predicts a request's work, in integrator
//! steps, before it runs, and [`answer_size`] the size of its answer.
//!
//! [`planner`] is the request → response pipeline (validation naming the
//! request field, the method's tension, the tracking command, the
//! simulation report, each in a file of its own); [`robustness`] runs a
//! plan on random plants (Monte Carlo); [`scenarios`] holds the paper's
//! presets. [`error`] has the model errors, with structured fields, and
//! the one client-facing error with its wire code.
//!
//! A lab can call the planner from its own Rust code:
//! ```
//! let request = musculoplan_core::scenarios::get("fig4").unwrap();
//! let response = musculoplan_core::planner::plan(&request).unwrap();
//! assert!(response.stability.stable);
//! ```
#![warn(missing_docs)]

pub mod answer_size;
pub mod arm;
pub mod calibration;
pub mod cancel;
pub mod cost;
pub mod equilibrium;
pub mod error;
pub mod internal_force;
pub mod muscles;
pub mod optimizer;
pub mod path_metrics;
pub mod planner;
pub mod potential;
pub mod robustness;
pub mod scenarios;
pub mod simulation;
pub mod tracking;
pub mod trajectory;
