//! The hub's configuration ([`HubConfig`]) and the fixed limits every
//! execution and session is held to.

use std::time::Duration;

use musculoplan_api::bridge::RigLimits;

use crate::bridge::credentials::CredentialSet;
use crate::bridge::journal::JournalPath;
use crate::bridge::token::Token;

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

/// Bridge configuration.
#[derive(Debug, Clone)]
pub struct HubConfig {
    /// The shared bearer token: one credential with every role
    /// ([`SHARED_ID`](crate::bridge::credentials::SHARED_ID)).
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
    /// Heartbeat interval, both ways.
    pub heartbeat: Duration,
    /// Silence after which a client is given up (execution aborted).
    pub timeout: Duration,
    /// Time a new connection has to say hello.
    pub hello_timeout: Duration,
    /// Where the journal lives.
    pub journal: JournalPath,
    /// Most rigs connected (or connecting) at once: each holds a session
    /// task, its channels and a slot, so their number is bounded like every
    /// other cost a client can ask for.
    pub max_rigs: usize,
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
        }
    }
}
