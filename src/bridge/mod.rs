//! The motor bridge: streaming a plan's tension command — the constant
//! tension of Eqs. (10)–(11), or a tracking plan's time-varying command —
//! to a physical rig, safely.
//!
//! Wire types and layouts live in `musculoplan_api::bridge`; `docs/bridge.md`
//! describes the protocol and how to run a controller PC.
//!
//! Three parts, one folder each:
//! - [`shared`]: what both ends of the link use, free of I/O — the frame
//!   codec, the rig limits and slew limiter, the set-point profile, the
//!   tracking-command checks, the rest-pose detector, rig ids, the bearer
//!   token and interval statistics;
//! - [`controller`]: the controller PC's side (`musculoplan bridge`) — the
//!   client loop, the jitter buffer, the sinks and the thread that owns
//!   them, and the simulated rig behind the `sim` sink;
//! - [`server`]: the server's side — the hub (rigs, executions, calibration
//!   runs, e-stop), the SQLite journal with its retention, and the
//!   credentials; its endpoints are `crate::http::bridge`. It needs the
//!   `server` feature: the controller PC's lean build
//!   (`--no-default-features`) has only the other two.
//!
//! `shared` imports neither of the others; `controller` and `server` import
//! `shared` only, never each other.

pub mod controller;
#[cfg(feature = "server")]
pub mod server;
pub mod shared;
