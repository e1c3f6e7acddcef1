//! The motor bridge: streaming a plan's tension command — the constant
//! tension of Eqs. (10)–(11), or a tracking plan's time-varying command —
//! to a physical rig, safely.
//!
//! Wire types and layouts live in `musculoplan_api::bridge`; `docs/bridge.md`
//! describes the protocol and how to run a controller PC.
//!
//! Pure logic, no I/O:
//! - [`safety`]: validated rig limits and the slew limiter, applied on both
//!   ends of the link;
//! - [`profile`]: the set-point generator (smooth ramp, hold or a tracking
//!   command, release);
//! - [`command`]: the checks a tracking command passes before it is
//!   streamed (shape, values, the slew of its resampled frames);
//! - [`codec`]: the binary, line and JSON encodings of a rig frame;
//! - [`rig`]: a simulated rig integrating Eq. (9) under the streamed tension;
//! - [`rest`]: when a rig has come to rest under a constant tension, and
//!   its averaged pose (a calibration run's measurement);
//! - [`timing`]: interval statistics (the jitter) of a frame stream;
//! - [`jitter`]: the controller PC's re-timing of set-points on its clock;
//! - [`token`]: the bearer token, which `Debug` never prints;
//! - [`credentials`]: who may do what (operator and rig credentials, the
//!   shared token), looked up from a token's hash (server side).
//!
//! I/O:
//! - [`client`] and [`sink`]: the controller-PC side (`musculoplan bridge`;
//!   `sink::runner` owns the sink on a thread of its own, real-time if asked);
//! - [`hub`], [`journal`] and [`retention`]: the server side (rigs,
//!   executions, e-stop, the SQLite journal and how long it keeps what);
//!   its endpoints are `crate::http::bridge`. Both
//!   need the `server` feature: the controller PC's lean build
//!   (`--no-default-features`) has only the client side and the pure logic.

pub mod client;
pub mod codec;
pub mod command;
#[cfg(feature = "server")]
pub mod credentials;
#[cfg(feature = "server")]
pub mod hub;
pub mod jitter;
#[cfg(feature = "server")]
pub mod journal;
pub mod profile;
#[cfg(feature = "server")]
pub mod rest;
#[cfg(feature = "server")]
pub mod retention;
pub mod rig;
pub mod safety;
pub mod sink;
pub mod timing;
pub mod token;
