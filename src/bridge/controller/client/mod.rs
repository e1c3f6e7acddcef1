//! The controller-PC side: `musculoplan bridge --server wss://HOST:PORT
//! --rig ID --sink SINK` (`ws://` without TLS; `--ca FILE` to trust a CA
//! other than the system's roots).
//!
//! It connects to `GET /v1/bridge?rig=ID` with `Authorization: Bearer
//! TOKEN` (the rig's token, from `MUSCULOPLAN_BRIDGE_TOKEN`), says `hello` with the rig's limits, and forwards every valid
//! frame to the sink. It trusts nothing it receives:
//! - frames must arrive with increasing `seq` (duplicates and out-of-order
//!   frames are dropped) and be finite;
//! - every set-point passes the bridge's own
//!   [`SlewBudget`](crate::bridge::shared::safety::SlewBudget) (clamp into the
//!   rig's limits, slew limit against wall-clock time as a token bucket of
//!   [`MAX_FRAME_DT`], so that jitter does not make the rig lag and a burst
//!   after a pause cannot step);
//! - a watchdog puts the sink to the safe set-point when no valid frame
//!   arrives for `--watchdog-ms` (default 50) while the rig is away from
//!   it, and so does an e-stop, the loss of the link, and shutdown;
//! - after a watchdog trip or an e-stop the bridge is *latched*: it ignores
//!   frames until the server announces a new execution.
//!
//! Lost connections are retried with exponential backoff. Machine-readable
//! events (one JSON object per line, `{"event": ...}`) go to standard
//! error, so that standard output stays free for the `stdout` sink.
//!
//! One file per part:
//! - `args`: the command line and its validation into a [`Config`];
//! - `core`: [`ClientCore`], every decision about a frame, the
//!   watchdog and the latch, free of I/O (time is passed in);
//! - `run`: the async loop — connection, reconnection with
//!   [`Backoff`], heartbeats, the event lines — that feeds the core and the
//!   sink.

mod args;
mod core;
mod run;

pub use self::args::{BridgeArgs, ClientError, Config};
pub use self::core::{ClientCore, DropReason, ExecutionReceipt, MAX_FRAME_DT};
pub use self::run::{
    Backoff, CATCH_UP_EVERY, CONNECT_TIMEOUT, Summary, WELCOME_TIMEOUT, event, run,
};
