//! Server-side state of the bridge: connected rigs, executions, the e-stop
//! latch and the journal. Transport-free: the WebSocket loop
//! (`crate::http::bridge`) feeds a [`SessionCore`] with client messages,
//! ticks and commands, and sends what it returns.
//!
//! Safety rules enforced here:
//! - without a configured credential the bridge is disabled (every call
//!   fails with [`HubError::Disabled`]); a token is looked up by its hash in
//!   constant time, and its role checked
//!   ([`credentials`](crate::bridge::server::credentials)): only a rig's own
//!   credential opens its session, only an operator's starts or stops
//!   executions; sessions per credential are bounded;
//! - one session per rig; one execution per rig at a time;
//! - a target outside the rig's limits is refused, never clamped (clamping
//!   would move the equilibrium the plan computed), and every set-point
//!   passes the profile's limiter ([`Profile`](crate::bridge::shared::profile::Profile));
//! - an execution is streamed at a steady rate fast enough to feed the
//!   client's watchdog at least twice per timeout;
//! - a silent or vanished client, a watchdog trip reported by the client,
//!   an e-stop and shutdown abort the execution;
//! - the e-stop latches: new executions are refused until it is reset.
//!
//! One file per part of that state:
//! - `config`: the configuration and the fixed limits;
//! - `error`: what the hub refuses, as typed errors whose
//!   [`ErrorCode`](crate::error::ErrorCode) the HTTP layer maps to a status;
//! - `registry`: the [`Hub`] itself — authorisation, the rig slots and
//!   their [`Reservation`]s, the e-stop latch, status, shutdown;
//! - `runs`: [`Runs`], one kind of run (executions or calibration runs)
//!   with one set of methods — `start`, `get`, `list`, `stop` — over its
//!   [`Live`] record and the journal's row;
//! - `execution`: starting and stopping executions;
//! - `calibration`: calibration runs, a sequence of executions whose rest
//!   poses are measured and fitted;
//! - `recent`: the live and recently ended runs of one kind, by id;
//! - `session`: one rig's [`SessionCore`], the streaming logic of a
//!   connection.

mod calibration;
mod config;
mod error;
mod execution;
mod recent;
mod registry;
mod runs;
mod session;
#[cfg(test)]
mod testing;

use std::sync::Mutex;
use std::time::{SystemTime, UNIX_EPOCH};

pub use calibration::{CalibrationShared, Fitter};
pub use config::{
    FRAMES_PER_WATCHDOG, HEARTBEAT_MS, HELLO_MS, HubConfig, KEEP_FINISHED, MAX_RIGS,
    MAX_SESSIONS_PER_CREDENTIAL, MAX_SILENCE_MS, MIN_TOKEN_LEN, SLEW_HEADROOM, TimingError,
};
pub use error::{HubError, HubStartError};
pub use execution::ExecShared;
pub use registry::{Hub, Reservation};
pub use runs::{Live, Runs};
pub use session::{CATCH_UP, Command, Replies, SessionCore};

fn lock<T>(m: &Mutex<T>) -> std::sync::MutexGuard<'_, T> {
    // Every critical section here only assigns plain fields, so a panic
    // elsewhere cannot leave the data inconsistent: take over the lock.
    m.lock().unwrap_or_else(|p| p.into_inner())
}

/// Seconds since the Unix epoch.
pub fn unix_now() -> f64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0.0, |d| d.as_secs_f64())
}
