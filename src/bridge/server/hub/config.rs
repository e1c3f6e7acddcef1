//! The hub's configuration ([`HubConfig`]) and the fixed limits every
//! execution and session is held to.

use std::time::Duration;

use musculoplan_api::bridge::RigLimits;

use crate::bridge::server::credentials::CredentialSet;
use crate::bridge::server::journal::JournalPath;
use crate::bridge::server::journal::retention::Retention;
use crate::bridge::shared::token::Token;

/// Shortest accepted token \[bytes\]: a guessable token is no protection.
pub const MIN_TOKEN_LEN: usize = 16;
/// Frames per client watchdog timeout the stream must at least deliver.
pub const FRAMES_PER_WATCHDOG: f64 = 2.0;
/// Fraction of the rig's slew limit the server's profiles use, leaving the
/// controller PC's own slew budget room to absorb arrival jitter.
pub const SLEW_HEADROOM: f64 = 0.9;
/// Finished executions kept in memory (older ones are read from the journal).
pub const KEEP_FINISHED: usize = 256;

/// Default of [`HubConfig::max_rigs`]: a lab's rigs, with room to spare.
pub const MAX_RIGS: usize = 32;

/// Default of [`HubConfig::max_sessions_per_credential`]: a rig credential
/// needs one session; the shared token needs one per rig of a small lab.
pub const MAX_SESSIONS_PER_CREDENTIAL: usize = 8;

/// Accepted heartbeat intervals \[ms\]: the controller PC holds the interval
/// it is told to this range, so a value outside it would not be the one in
/// force.
pub const HEARTBEAT_MS: std::ops::RangeInclusive<u64> = 10..=5_000;
/// Longest accepted client-silence timeout \[ms\] (the controller PC's
/// bound on the silence it waits for as well).
pub const MAX_SILENCE_MS: u64 = 60_000;
/// Accepted hello timeouts \[ms\]: long enough for a slow link, short enough
/// that a connection that never speaks does not hold a rig slot for long.
pub const HELLO_MS: std::ops::RangeInclusive<u64> = 100..=60_000;

/// Inconsistent session timing: which setting (its `serve` flag) and why.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("--{flag} {ms}: {reason}")]
pub struct TimingError {
    /// The flag of the setting at fault.
    pub flag: &'static str,
    /// Its value \[ms\].
    pub ms: u128,
    /// What is wrong.
    pub reason: String,
}

/// Bridge configuration.
#[derive(Debug, Clone)]
pub struct HubConfig {
    /// The shared bearer token: one credential with every role
    /// ([`SHARED_ID`](crate::bridge::server::credentials::SHARED_ID)).
    pub token: Option<Token>,
    /// Operator and rig credentials (a credentials file). With neither
    /// this nor `token` the bridge is disabled.
    pub credentials: Option<CredentialSet>,
    /// Most rig sessions (connected or saying hello) one credential holds
    /// at once.
    pub max_sessions_per_credential: usize,
    /// Server-side caps intersected with every rig's declared limits (their
    /// `safe` is not used: a rig's safe set-point is its own).
    pub caps: RigLimits,
    /// Heartbeat interval, both ways (default 100 ms).
    pub heartbeat: Duration,
    /// Silence after which a client is given up, its execution aborted
    /// (default 500 ms).
    pub timeout: Duration,
    /// Time a new connection has to say hello (default 2 s).
    pub hello_timeout: Duration,
    /// Where the journal lives.
    pub journal: JournalPath,
    /// Most rigs connected (or connecting) at once: each holds a session
    /// task, its channels and a slot, so their number is bounded like every
    /// other cost a client can ask for.
    pub max_rigs: usize,
    /// What the journal keeps, and for how long.
    pub retention: Retention,
}

impl HubConfig {
    /// Checks the heartbeat, silence and hello timeouts (`serve`'s
    /// `--bridge-heartbeat-ms`, `--bridge-silence-ms`, `--bridge-hello-ms`).
    pub fn check_timing(&self) -> Result<(), TimingError> {
        let ms = |d: Duration| d.as_millis();
        let (heartbeat, silence, hello) =
            (ms(self.heartbeat), ms(self.timeout), ms(self.hello_timeout));
        let err = |flag, ms, reason: String| Err(TimingError { flag, ms, reason });
        let range =
            |r: &std::ops::RangeInclusive<u64>| u128::from(*r.start())..=u128::from(*r.end());
        if !range(&HEARTBEAT_MS).contains(&heartbeat) {
            return err(
                "bridge-heartbeat-ms",
                heartbeat,
                format!(
                    "the heartbeat interval must be {}..={} ms",
                    HEARTBEAT_MS.start(),
                    HEARTBEAT_MS.end()
                ),
            );
        }
        if silence < 2 * heartbeat || silence > u128::from(MAX_SILENCE_MS) {
            return err(
                "bridge-silence-ms",
                silence,
                format!(
                    "the silence timeout must be at least two heartbeats ({} ms) and at most {MAX_SILENCE_MS} ms",
                    2 * heartbeat
                ),
            );
        }
        if !range(&HELLO_MS).contains(&hello) {
            return err(
                "bridge-hello-ms",
                hello,
                format!(
                    "the hello timeout must be {}..={} ms",
                    HELLO_MS.start(),
                    HELLO_MS.end()
                ),
            );
        }
        Ok(())
    }
}

impl Default for HubConfig {
    fn default() -> Self {
        HubConfig {
            token: None,
            credentials: None,
            max_sessions_per_credential: MAX_SESSIONS_PER_CREDENTIAL,
            caps: RigLimits {
                v_min: [0.0; 6],
                v_max: [1000.0; 6],
                slew: 5000.0,
                safe: [0.0; 6],
            },
            heartbeat: Duration::from_millis(100),
            timeout: Duration::from_millis(500),
            hello_timeout: Duration::from_secs(2),
            journal: JournalPath::Memory,
            max_rigs: MAX_RIGS,
            retention: Retention::default(),
        }
    }
}
