//! The server's side of the bridge, behind the `server` feature; its
//! endpoints are `crate::http::bridge`.
//!
//! - [`hub`]: connected rigs, executions and calibration runs, the e-stop
//!   latch, and each rig session's streaming logic;
//! - [`journal`]: the SQLite journal of every execution and calibration
//!   run, and its retention (how long it keeps what);
//! - [`credentials`]: who may do what (operator and rig credentials, the
//!   shared token), looked up from a token's hash.

pub mod credentials;
pub mod hub;
pub mod journal;
