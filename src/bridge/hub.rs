//! Server-side state of the bridge: connected rigs, executions, the e-stop
//! latch and the journal. Transport-free: the WebSocket loop
//! (`crate::http::bridge`) feeds a [`SessionCore`] with client messages,
//! ticks and commands, and sends what it returns.
//!
//! Safety rules enforced here:
//! - without a configured token the bridge is disabled (every call fails
//!   with [`HubError::Disabled`]); the token is compared in constant time;
//! - one session per rig; one execution per rig at a time;
//! - a target outside the rig's limits is refused, never clamped (clamping
//!   would move the equilibrium the plan computed), and every set-point
//!   passes the profile's limiter ([`Profile`]);
//! - an execution is streamed at a steady rate fast enough to feed the
//!   client's watchdog at least twice per timeout;
//! - a silent or vanished client, a watchdog trip reported by the client,
//!   an e-stop and shutdown abort the execution;
//! - the e-stop latches: new executions are refused until it is reset.

use std::collections::HashMap;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, SystemTime, UNIX_EPOCH};

use musculoplan_api::bridge::{
    BridgeStatus, ClientMessage, EstopNotice, EstopResponse, ExecutionNotice, ExecutionRequest,
    ExecutionState, ExecutionStatus, Frame, Hello, LinkState, PROTOCOL_VERSION, RigLimits,
    RigStatus, ServerHeartbeat, ServerMessage, Telemetry, Welcome,
};
use subtle::ConstantTimeEq;
use tokio::sync::mpsc;
use tokio::time::Instant;
use tokio_util::sync::CancellationToken;
use tokio_util::task::TaskTracker;

use super::client::valid_rig_id;
use super::journal::{self, FRAME_BATCH, Journal, JournalError, JournalPath};
use super::profile::{Profile, ProfileSpec};
use super::safety::Limits;
use super::timing::IntervalStats;
use super::token::Token;

/// Shortest accepted token \[bytes\]: a guessable token is no protection.
pub const MIN_TOKEN_LEN: usize = 16;
/// Frames per client watchdog timeout the stream must at least deliver.
pub const FRAMES_PER_WATCHDOG: f64 = 2.0;
/// Fraction of the rig's slew limit the server's profiles use, leaving the
/// controller PC's own slew budget room to absorb arrival jitter.
pub const SLEW_HEADROOM: f64 = 0.9;
/// Finished executions kept in memory (older ones are read from the journal).
pub const KEEP_FINISHED: usize = 256;

/// A request the bridge refuses.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum HubError {
    /// No token is configured.
    #[error("the motor bridge is disabled: no bridge token is configured on the server")]
    Disabled,
    /// Missing or wrong credentials.
    #[error("{reason}")]
    Unauthorized {
        /// What was wrong.
        reason: &'static str,
    },
    /// The rig already has a session.
    #[error("rig {rig:?} is already connected (one controller per rig)")]
    RigConnected {
        /// Rig id.
        rig: String,
    },
    /// Every rig slot of the server is taken.
    #[error("the bridge already serves {max} rigs, its limit: disconnect one first")]
    TooManyRigs {
        /// [`HubConfig::max_rigs`].
        max: usize,
    },
    /// The rig has no session.
    #[error("rig {rig:?} is not connected")]
    RigNotConnected {
        /// Rig id.
        rig: String,
    },
    /// The rig is running another execution.
    #[error("rig {rig:?} is busy{}", execution.map(|e| format!(" with execution {e}")).unwrap_or_default())]
    RigBusy {
        /// Rig id.
        rig: String,
        /// The running execution.
        execution: Option<u64>,
    },
    /// The e-stop is latched.
    #[error(
        "the e-stop is latched: reset it (POST /v1/bridge/estop/reset) before starting executions"
    )]
    Estopped,
    /// No such execution.
    #[error("no execution {id}")]
    NotFound {
        /// The id asked for.
        id: u64,
    },
    /// A field is invalid.
    #[error("{field}: {message}")]
    Invalid {
        /// Request field.
        field: String,
        /// What is wrong.
        message: String,
    },
    /// The journal failed.
    #[error(transparent)]
    Journal(#[from] JournalError),
}

/// Wire codes of the bridge's own errors (beyond the service's
/// `ErrorCode`s) with their HTTP status.
pub const BRIDGE_CODES: [(&str, u16); 9] = [
    ("bridge_disabled", 503),
    ("too_many_rigs", 503),
    ("unauthorized", 401),
    ("rig_connected", 409),
    ("rig_not_connected", 409),
    ("rig_busy", 409),
    ("estop_latched", 409),
    ("invalid_rig", 400),
    ("upgrade_required", 426),
];

/// The status of one of [`BRIDGE_CODES`].
pub fn bridge_code_status(code: &str) -> Option<u16> {
    BRIDGE_CODES
        .iter()
        .find(|(c, _)| *c == code)
        .map(|&(_, s)| s)
}

impl HubError {
    /// HTTP status of the error.
    pub fn status(&self) -> u16 {
        match self {
            HubError::Disabled | HubError::TooManyRigs { .. } => 503,
            HubError::Unauthorized { .. } => 401,
            HubError::RigConnected { .. }
            | HubError::RigNotConnected { .. }
            | HubError::RigBusy { .. }
            | HubError::Estopped => 409,
            HubError::NotFound { .. } => 404,
            HubError::Invalid { .. } => 422,
            HubError::Journal(_) => 500,
        }
    }

    /// `error.code` of the error body.
    pub fn code(&self) -> &'static str {
        match self {
            HubError::Disabled => "bridge_disabled",
            HubError::TooManyRigs { .. } => "too_many_rigs",
            HubError::Unauthorized { .. } => "unauthorized",
            HubError::RigConnected { .. } => "rig_connected",
            HubError::RigNotConnected { .. } => "rig_not_connected",
            HubError::RigBusy { .. } => "rig_busy",
            HubError::Estopped => "estop_latched",
            HubError::NotFound { .. } => "not_found",
            HubError::Invalid { .. } => "out_of_range",
            HubError::Journal(_) => "internal",
        }
    }

    /// The request field at fault.
    pub fn field(&self) -> Option<&str> {
        match self {
            HubError::Invalid { field, .. } => Some(field),
            HubError::RigConnected { .. }
            | HubError::RigNotConnected { .. }
            | HubError::RigBusy { .. }
            | HubError::TooManyRigs { .. } => Some("rig"),
            _ => None,
        }
    }

    fn invalid(field: impl Into<String>, message: impl ToString) -> HubError {
        HubError::Invalid {
            field: field.into(),
            message: message.to_string(),
        }
    }
}

/// Default of [`HubConfig::max_rigs`]: a lab's rigs, with room to spare.
pub const MAX_RIGS: usize = 32;

/// Bridge configuration.
#[derive(Debug, Clone)]
pub struct HubConfig {
    /// Bearer token; `None` disables the bridge.
    pub token: Option<Token>,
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

/// A hub that cannot start.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum HubStartError {
    /// The token is too short.
    #[error("the bridge token must have at least {MIN_TOKEN_LEN} bytes")]
    WeakToken,
    /// The caps are invalid.
    #[error("bridge caps: {0}")]
    Caps(#[from] super::safety::LimitError),
    /// Heartbeat and timeout are inconsistent.
    #[error("bridge timeout must exceed twice the heartbeat interval")]
    Timing,
    /// The journal cannot be opened.
    #[error(transparent)]
    Journal(#[from] JournalError),
}

/// Commands to a rig's session.
#[derive(Debug)]
pub enum Command {
    /// Start streaming an execution.
    Start(Box<Profile>, Arc<ExecShared>),
    /// Release an execution smoothly.
    Stop(u64),
    /// Drop to safe at once.
    Estop(String),
}

/// Live record of one execution, shared by the hub and the session.
#[derive(Debug)]
pub struct ExecShared {
    status: Mutex<ExecutionStatus>,
}

impl ExecShared {
    /// A snapshot of the status.
    pub fn status(&self) -> ExecutionStatus {
        lock(&self.status).clone()
    }

    fn update<T>(&self, f: impl FnOnce(&mut ExecutionStatus) -> T) -> T {
        f(&mut lock(&self.status))
    }
}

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

#[derive(Debug)]
struct RigInfo {
    session: u64,
    connected: f64,
    limits: Limits,
    sink: String,
    watchdog_ms: u64,
    setpoint: [f64; 6],
    state: LinkState,
    telemetry: Option<Telemetry>,
    busy: bool,
    execution: Option<u64>,
}

#[derive(Debug)]
enum Slot {
    Reserved,
    Connected {
        info: Arc<Mutex<RigInfo>>,
        commands: mpsc::UnboundedSender<Command>,
    },
}

struct Inner {
    config: HubConfig,
    caps: Limits,
    token: Option<Vec<u8>>,
    rigs: Mutex<HashMap<String, Slot>>,
    executions: Mutex<HashMap<u64, Arc<ExecShared>>>,
    estop: AtomicBool,
    sessions: AtomicU64,
    journal: Journal,
    tracker: TaskTracker,
    cancel: CancellationToken,
}

/// The bridge's shared state (cheap to clone).
#[derive(Clone)]
pub struct Hub {
    inner: Arc<Inner>,
}

impl std::fmt::Debug for Hub {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Hub")
            .field("enabled", &self.enabled())
            .finish_non_exhaustive()
    }
}

impl Hub {
    /// Validates the configuration and opens the journal.
    pub async fn new(config: HubConfig) -> Result<Hub, HubStartError> {
        if config
            .token
            .as_ref()
            .is_some_and(|t| t.expose().len() < MIN_TOKEN_LEN)
        {
            return Err(HubStartError::WeakToken);
        }
        if config.timeout < config.heartbeat * 2 || config.heartbeat.is_zero() {
            return Err(HubStartError::Timing);
        }
        // The caps' own safe set-point is unused; v_min is always valid.
        let caps = Limits::new(RigLimits {
            safe: config.caps.v_min,
            ..config.caps
        })?;
        let journal = Journal::open(config.journal.clone()).await?;
        Ok(Hub {
            inner: Arc::new(Inner {
                token: config
                    .token
                    .as_ref()
                    .map(|t| t.expose().as_bytes().to_vec()),
                caps,
                config,
                rigs: Mutex::new(HashMap::new()),
                executions: Mutex::new(HashMap::new()),
                estop: AtomicBool::new(false),
                sessions: AtomicU64::new(0),
                journal,
                tracker: TaskTracker::new(),
                cancel: CancellationToken::new(),
            }),
        })
    }

    /// Whether a token is configured.
    pub fn enabled(&self) -> bool {
        self.inner.token.is_some()
    }

    /// The configuration.
    pub fn config(&self) -> &HubConfig {
        &self.inner.config
    }

    /// The journal.
    pub fn journal(&self) -> &Journal {
        &self.inner.journal
    }

    /// Tracks the sessions, so that shutdown waits for them (axum's graceful
    /// shutdown does not wait for upgraded connections, axum#3003).
    pub fn tracker(&self) -> &TaskTracker {
        &self.inner.tracker
    }

    /// Cancelled when the server shuts down.
    pub fn cancelled(&self) -> tokio_util::sync::WaitForCancellationFuture<'_> {
        self.inner.cancel.cancelled()
    }

    /// Checks an `Authorization` header value (`Bearer TOKEN`) in constant
    /// time (in the token's content; lengths may differ in time).
    pub fn authorize(&self, header: Option<&[u8]>) -> Result<(), HubError> {
        let Some(token) = &self.inner.token else {
            return Err(HubError::Disabled);
        };
        let Some(value) = header else {
            return Err(HubError::Unauthorized {
                reason: "missing Authorization: Bearer token",
            });
        };
        let given = value
            .strip_prefix(b"Bearer ")
            .or_else(|| value.strip_prefix(b"bearer "))
            .ok_or(HubError::Unauthorized {
                reason: "the Authorization header must be `Bearer TOKEN`",
            })?;
        if bool::from(given.ct_eq(token)) {
            Ok(())
        } else {
            Err(HubError::Unauthorized {
                reason: "invalid bridge token",
            })
        }
    }

    /// Whether the e-stop is latched.
    pub fn estopped(&self) -> bool {
        self.inner.estop.load(Ordering::SeqCst)
    }

    /// Reserves the rig's slot for a connecting controller.
    pub fn reserve(&self, rig: &str) -> Result<Reservation, HubError> {
        if !valid_rig_id(rig) {
            return Err(HubError::invalid(
                "rig",
                format!("{rig:?} is not 1–64 of A–Z a–z 0–9 . _ -"),
            ));
        }
        let mut rigs = lock(&self.inner.rigs);
        if rigs.contains_key(rig) {
            return Err(HubError::RigConnected { rig: rig.into() });
        }
        if rigs.len() >= self.inner.config.max_rigs {
            return Err(HubError::TooManyRigs {
                max: self.inner.config.max_rigs,
            });
        }
        rigs.insert(rig.to_string(), Slot::Reserved);
        Ok(Reservation {
            hub: self.clone(),
            rig: rig.to_string(),
            active: false,
        })
    }

    fn rig(&self, rig: &str) -> Option<(Arc<Mutex<RigInfo>>, mpsc::UnboundedSender<Command>)> {
        match lock(&self.inner.rigs).get(rig) {
            Some(Slot::Connected { info, commands }) => Some((info.clone(), commands.clone())),
            _ => None,
        }
    }

    /// Starts an execution of `target` on the rig of `req`. `request` is
    /// the request body as the client sent it (for the journal).
    pub async fn start(
        &self,
        req: &ExecutionRequest,
        target: [f64; 6],
        request: String,
    ) -> Result<ExecutionStatus, HubError> {
        if self.estopped() {
            return Err(HubError::Estopped);
        }
        let (info, commands) = self
            .rig(&req.rig)
            .ok_or_else(|| HubError::RigNotConnected {
                rig: req.rig.clone(),
            })?;
        // Validate and reserve the rig under one lock, so that two requests
        // cannot both start.
        let (profile, status) = {
            let mut i = lock(&info);
            if i.busy {
                return Err(HubError::RigBusy {
                    rig: req.rig.clone(),
                    execution: i.execution,
                });
            }
            let headroom = i.limits.slew() * SLEW_HEADROOM;
            let limits = i
                .limits
                .narrow(
                    req.v_min.map(|b| b.per_muscle()).as_ref(),
                    req.v_max.map(|b| b.per_muscle()).as_ref(),
                    Some(req.slew.map_or(headroom, |s| s.min(headroom))),
                )
                .map_err(|e| HubError::invalid("v_min/v_max/slew", e))?;
            let min_rate = (FRAMES_PER_WATCHDOG * 1000.0 / i.watchdog_ms as f64).max(1.0);
            if req.rate_hz.is_nan() || req.rate_hz < min_rate {
                return Err(HubError::invalid(
                    "rate_hz",
                    format!(
                        "{} Hz is below {min_rate:.1} Hz: the rig's {} ms watchdog needs a frame at least every {:.1} ms",
                        req.rate_hz,
                        i.watchdog_ms,
                        i.watchdog_ms as f64 / FRAMES_PER_WATCHDOG
                    ),
                ));
            }
            let spec = ProfileSpec {
                start: i.setpoint,
                target,
                ramp: req.ramp,
                hold: req.hold,
                release: req.release.unwrap_or(req.ramp),
                rate_hz: req.rate_hz,
            };
            let profile = Profile::new(limits, &spec).map_err(|e| {
                let field = match &e {
                    super::profile::ProfileError::NotFinite { what }
                    | super::profile::ProfileError::OutOfRange { what, .. } => (*what).to_string(),
                    super::profile::ProfileError::Limit(l) => match l {
                        super::safety::LimitError::OutOfRange { what: "target", .. } => {
                            if req.plan.is_some() {
                                "plan".into()
                            } else {
                                "tension".into()
                            }
                        }
                        _ => "rig".into(),
                    },
                };
                HubError::invalid(field, e)
            })?;
            i.busy = true;
            let status = ExecutionStatus {
                id: 0,
                rig: req.rig.clone(),
                state: ExecutionState::Pending,
                reason: None,
                created: unix_now(),
                started: None,
                ended: None,
                frames_sent: 0,
                first_seq: None,
                last_seq: None,
                phase: None,
                target,
                start_setpoint: Some(spec.start),
                last_setpoint: None,
                limits: *limits.raw(),
                rate_hz: req.rate_hz,
                ramp: profile.ramp(),
                hold: profile.hold(),
                release: profile.release(),
                timing: None,
            };
            (profile, status)
        };
        let unbusy = || lock(&info).busy = false;
        let id = match self.inner.journal.create(request, &status).await {
            Ok(id) => id,
            Err(e) => {
                unbusy();
                return Err(e.into());
            }
        };
        let status = ExecutionStatus { id, ..status };
        let shared = Arc::new(ExecShared {
            status: Mutex::new(status.clone()),
        });
        lock(&info).execution = Some(id);
        self.remember(id, shared.clone());
        if commands
            .send(Command::Start(Box::new(profile), shared.clone()))
            .is_err()
        {
            let s = shared.update(|s| {
                s.state = ExecutionState::Aborted;
                s.reason = Some("rig disconnected before the start".into());
                s.ended = Some(unix_now());
                s.clone()
            });
            self.inner.journal.update(&s);
            return Err(HubError::RigNotConnected {
                rig: req.rig.clone(),
            });
        }
        Ok(shared.status())
    }

    fn remember(&self, id: u64, shared: Arc<ExecShared>) {
        let mut map = lock(&self.inner.executions);
        map.insert(id, shared);
        if map.len() > KEEP_FINISHED {
            let mut finished: Vec<u64> = map
                .iter()
                .filter(|(_, e)| e.status().state.is_terminal())
                .map(|(&id, _)| id)
                .collect();
            finished.sort_unstable();
            let excess = map.len().saturating_sub(KEEP_FINISHED);
            for id in finished.into_iter().take(excess) {
                map.remove(&id);
            }
        }
    }

    fn live(&self, id: u64) -> Option<Arc<ExecShared>> {
        lock(&self.inner.executions).get(&id).cloned()
    }

    /// An execution's status (live, else from the journal).
    pub async fn get(&self, id: u64) -> Result<ExecutionStatus, HubError> {
        if let Some(e) = self.live(id) {
            return Ok(e.status());
        }
        self.inner
            .journal
            .get(id)
            .await?
            .ok_or(HubError::NotFound { id })
    }

    /// Executions, newest first (journal, overlaid with live state).
    pub async fn list(
        &self,
        rig: Option<String>,
        limit: usize,
    ) -> Result<Vec<ExecutionStatus>, HubError> {
        let mut rows = self.inner.journal.list(rig, limit).await?;
        for row in &mut rows {
            if let Some(e) = self.live(row.id) {
                *row = e.status();
            }
        }
        Ok(rows)
    }

    /// Asks the session to release the execution smoothly.
    pub async fn stop(&self, id: u64) -> Result<ExecutionStatus, HubError> {
        let Some(exec) = self.live(id) else {
            // Finished long ago (or never existed).
            return self.get(id).await;
        };
        let status = exec.status();
        if status.state.is_terminal() {
            return Ok(status);
        }
        if let Some((_, commands)) = self.rig(&status.rig) {
            let _ = commands.send(Command::Stop(id));
        }
        Ok(exec.status())
    }

    /// E-stop: latch, and tell every rig to drop to safe at once.
    pub fn estop(&self, reason: &str) -> EstopResponse {
        self.inner.estop.store(true, Ordering::SeqCst);
        let mut rigs = Vec::new();
        let mut aborted = Vec::new();
        for (rig, slot) in lock(&self.inner.rigs).iter() {
            if let Slot::Connected { info, commands } = slot {
                if let Some(id) = lock(info).execution {
                    aborted.push(id);
                }
                if commands.send(Command::Estop(reason.to_string())).is_ok() {
                    rigs.push(rig.clone());
                }
            }
        }
        rigs.sort();
        aborted.sort_unstable();
        tracing::warn!(?rigs, ?aborted, "E-STOP: {reason}");
        EstopResponse {
            estop: true,
            rigs,
            aborted,
        }
    }

    /// Releases the e-stop latch.
    pub fn reset_estop(&self) {
        self.inner.estop.store(false, Ordering::SeqCst);
        tracing::warn!("e-stop reset");
    }

    /// Rigs and the latch.
    pub fn status(&self) -> BridgeStatus {
        let mut rigs: Vec<RigStatus> = lock(&self.inner.rigs)
            .iter()
            .filter_map(|(rig, slot)| match slot {
                Slot::Connected { info, .. } => {
                    let i = lock(info);
                    Some(RigStatus {
                        rig: rig.clone(),
                        session: i.session,
                        connected: i.connected,
                        limits: *i.limits.raw(),
                        sink: i.sink.clone(),
                        setpoint: i.setpoint,
                        state: i.state,
                        execution: i.execution,
                        telemetry: i.telemetry,
                    })
                }
                Slot::Reserved => None,
            })
            .collect();
        rigs.sort_by(|a, b| a.rig.cmp(&b.rig));
        BridgeStatus {
            estop: self.estopped(),
            rigs,
        }
    }

    /// Shutdown: sessions abort their executions and close; waits for them
    /// (at most 5 s), then for the journal's queue.
    pub async fn shutdown(&self) {
        self.inner.cancel.cancel();
        self.inner.tracker.close();
        if tokio::time::timeout(Duration::from_secs(5), self.inner.tracker.wait())
            .await
            .is_err()
        {
            tracing::error!("bridge sessions did not end within 5 s of shutdown");
        }
        if let Err(e) = self.inner.journal.flush().await {
            tracing::error!("journal flush at shutdown failed: {e}");
        }
    }
}

/// A reserved rig slot; released on drop unless activated.
#[derive(Debug)]
pub struct Reservation {
    hub: Hub,
    rig: String,
    active: bool,
}

impl Reservation {
    /// The rig id.
    pub fn rig(&self) -> &str {
        &self.rig
    }

    /// Validates the hello and turns the reservation into a session.
    /// On error the slot is released (when the reservation drops).
    pub fn activate(
        mut self,
        hello: &Hello,
    ) -> Result<(SessionCore, mpsc::UnboundedReceiver<Command>, Welcome), String> {
        if hello.protocol != PROTOCOL_VERSION {
            return Err(format!(
                "protocol {} not supported (server speaks {PROTOCOL_VERSION})",
                hello.protocol
            ));
        }
        let limits = self
            .hub
            .inner
            .caps
            .intersect(&hello.limits)
            .map_err(|e| format!("invalid limits: {e}"))?;
        if !(1..=60_000).contains(&hello.watchdog_ms) {
            return Err(format!(
                "watchdog_ms {} is outside 1..60000",
                hello.watchdog_ms
            ));
        }
        let setpoint = limits
            .check("setpoint", &hello.setpoint)
            .map(|()| hello.setpoint)
            .map_err(|e| e.to_string())?;
        let session = self.hub.inner.sessions.fetch_add(1, Ordering::SeqCst) + 1;
        let info = Arc::new(Mutex::new(RigInfo {
            session,
            connected: unix_now(),
            limits,
            sink: hello.sink.chars().take(32).collect(),
            watchdog_ms: hello.watchdog_ms,
            setpoint,
            state: LinkState::Idle,
            telemetry: None,
            busy: false,
            execution: None,
        }));
        let (tx, rx) = mpsc::unbounded_channel();
        lock(&self.hub.inner.rigs).insert(
            self.rig.clone(),
            Slot::Connected {
                info: info.clone(),
                commands: tx,
            },
        );
        self.active = true;
        let config = &self.hub.inner.config;
        let welcome = Welcome {
            protocol: PROTOCOL_VERSION,
            rig: self.rig.clone(),
            session,
            heartbeat_ms: config.heartbeat.as_millis() as u64,
            timeout_ms: config.timeout.as_millis() as u64,
            limits: *limits.raw(),
        };
        let core = SessionCore {
            hub: self.hub.clone(),
            rig: std::mem::take(&mut self.rig),
            session,
            info,
            seq: 0,
            current: None,
            started: Instant::now(),
            last_heard: Instant::now(),
            closed: false,
        };
        Ok((core, rx, welcome))
    }
}

impl Drop for Reservation {
    fn drop(&mut self) {
        if !self.active {
            let mut rigs = lock(&self.hub.inner.rigs);
            if matches!(rigs.get(&self.rig), Some(Slot::Reserved)) {
                rigs.remove(&self.rig);
            }
        }
    }
}

#[derive(Debug)]
struct Running {
    shared: Arc<ExecShared>,
    id: u64,
    profile: Profile,
    start: Option<Instant>,
    first_seq: u64,
    last_k: Option<u64>,
    skipped: u64,
    sends: IntervalStats,
    batch: Vec<u8>,
    batch_first: u64,
    batch_count: usize,
    stopping: bool,
}

/// What a session sends in reply to one event (at most a frame and a notice).
#[derive(Debug, Default, PartialEq)]
pub struct Replies {
    /// Messages to send, in order.
    pub messages: Vec<ServerMessage>,
    /// Close the connection with this reason after sending.
    pub close: Option<String>,
}

impl Replies {
    fn one(m: ServerMessage) -> Replies {
        Replies {
            messages: vec![m],
            close: None,
        }
    }
}

/// One rig's session logic, free of I/O.
#[derive(Debug)]
pub struct SessionCore {
    hub: Hub,
    rig: String,
    session: u64,
    info: Arc<Mutex<RigInfo>>,
    seq: u64,
    current: Option<Running>,
    started: Instant,
    last_heard: Instant,
    closed: bool,
}

impl SessionCore {
    /// Rig id.
    pub fn rig(&self) -> &str {
        &self.rig
    }

    /// The tick period of the running execution, if any.
    pub fn tick_period(&self) -> Option<Duration> {
        self.current
            .as_ref()
            .map(|r| Duration::from_secs_f64(1.0 / r.profile.rate_hz()))
    }

    /// Whether an execution runs.
    pub fn running(&self) -> Option<u64> {
        self.current.as_ref().map(|r| r.id)
    }

    fn notice(id: u64, state: ExecutionState, reason: Option<String>) -> ServerMessage {
        ServerMessage::Execution(ExecutionNotice { id, state, reason })
    }

    fn finish(&mut self, state: ExecutionState, reason: Option<String>) -> Option<ServerMessage> {
        let mut run = self.current.take()?;
        let journal = self.hub.journal();
        if run.batch_count > 0 {
            journal.frames(
                run.id,
                run.batch_first,
                run.batch_count,
                std::mem::take(&mut run.batch),
            );
        }
        let status = run.shared.update(|s| {
            s.state = state;
            s.reason = reason.clone();
            s.ended = Some(unix_now());
            s.hold = run.profile.hold();
            s.release = run.profile.release();
            s.timing = run.sends.summary(run.skipped);
            s.clone()
        });
        if state == ExecutionState::Aborted {
            journal.event(
                run.id,
                unix_now(),
                "abort",
                reason.clone().unwrap_or_default(),
            );
        }
        journal.update(&status);
        {
            let mut i = lock(&self.info);
            i.busy = false;
            i.execution = None;
        }
        tracing::info!(rig = %self.rig, id = run.id, state = state.as_str(), ?reason, frames = status.frames_sent, "execution ended");
        Some(Self::notice(run.id, state, reason))
    }

    /// A command from the hub.
    pub fn on_command(&mut self, cmd: Command, now: Instant) -> Replies {
        match cmd {
            Command::Start(profile, shared) => {
                let id = shared.status().id;
                if self.hub.estopped() || self.current.is_some() {
                    let reason = if self.hub.estopped() {
                        "e-stop latched"
                    } else {
                        "rig busy"
                    };
                    let s = shared.update(|s| {
                        s.state = ExecutionState::Aborted;
                        s.reason = Some(reason.into());
                        s.ended = Some(unix_now());
                        s.clone()
                    });
                    self.hub.journal().update(&s);
                    if self.current.is_none() {
                        let mut i = lock(&self.info);
                        i.busy = false;
                        i.execution = None;
                    }
                    return Replies::default();
                }
                let s = shared.update(|s| {
                    s.state = ExecutionState::Running;
                    s.clone()
                });
                self.hub.journal().update(&s);
                self.current = Some(Running {
                    shared,
                    id,
                    profile: *profile,
                    start: None,
                    first_seq: self.seq + 1,
                    last_k: None,
                    skipped: 0,
                    sends: IntervalStats::default(),
                    batch: Vec::with_capacity(FRAME_BATCH * journal::FRAME_RECORD),
                    batch_first: self.seq + 1,
                    batch_count: 0,
                    stopping: false,
                });
                let _ = now;
                Replies::one(Self::notice(id, ExecutionState::Running, None))
            }
            Command::Stop(id) => {
                if let Some(run) = self.current.as_mut().filter(|r| r.id == id) {
                    let release = run.profile.release();
                    run.stopping = true;
                    if run.profile.stop(release) {
                        self.hub.journal().event(
                            id,
                            unix_now(),
                            "stop",
                            format!("release over {:.3} s", run.profile.release()),
                        );
                    }
                }
                Replies::default()
            }
            Command::Estop(reason) => {
                let mut r = Replies::one(ServerMessage::Estop(EstopNotice {
                    reason: reason.clone(),
                }));
                if let Some(n) =
                    self.finish(ExecutionState::Aborted, Some(format!("e-stop: {reason}")))
                {
                    r.messages.push(n);
                }
                let mut i = lock(&self.info);
                i.setpoint = *i.limits.safe();
                drop(i);
                r
            }
        }
    }

    /// A tick of the execution's clock, scheduled at `deadline` (actual
    /// time `now`): the frame of that tick, and the end notice after the
    /// final frame.
    pub fn on_tick(&mut self, deadline: Instant, now: Instant) -> Replies {
        let Some(run) = self.current.as_mut() else {
            return Replies::default();
        };
        let start = *run.start.get_or_insert(deadline);
        let rate = run.profile.rate_hz();
        let k = (deadline.saturating_duration_since(start).as_secs_f64() * rate).round() as u64;
        if let Some(last) = run.last_k {
            // Ticks past the final one hold no set-point: not skipped.
            run.skipped += k.min(run.profile.final_tick()).saturating_sub(last + 1);
        }
        let Some(sp) = run.profile.next(k) else {
            return Replies::default();
        };
        run.last_k = Some(sp.k);
        self.seq += 1;
        let frame = Frame {
            seq: self.seq,
            t: sp.t,
            tension: sp.tension,
            phase: sp.phase,
        };
        run.sends
            .record(now.saturating_duration_since(self.started).as_secs_f64());
        journal::encode_frame(&mut run.batch, &frame);
        run.batch_count += 1;
        if run.batch_count >= FRAME_BATCH {
            self.hub.journal().frames(
                run.id,
                run.batch_first,
                run.batch_count,
                std::mem::replace(
                    &mut run.batch,
                    Vec::with_capacity(FRAME_BATCH * journal::FRAME_RECORD),
                ),
            );
            run.batch_first = self.seq + 1;
            run.batch_count = 0;
        }
        let first = run.first_seq;
        let started = run.shared.update(|s| {
            let first_frame = s.started.is_none();
            if first_frame {
                s.started = Some(unix_now());
                s.first_seq = Some(first);
            }
            s.frames_sent += 1;
            s.last_seq = Some(frame.seq);
            s.phase = Some(frame.phase);
            s.last_setpoint = Some(frame.tension);
            first_frame.then(|| s.clone())
        });
        if let Some(s) = started {
            self.hub.journal().update(&s);
        }
        lock(&self.info).setpoint = frame.tension;
        let mut r = Replies::one(ServerMessage::Frame(frame));
        if run.profile.is_finished() {
            let state = if run.stopping {
                ExecutionState::Stopped
            } else {
                ExecutionState::Completed
            };
            let reason = run.stopping.then(|| "stopped on request".to_string());
            if let Some(n) = self.finish(state, reason) {
                r.messages.push(n);
            }
        }
        r
    }

    /// A text message from the client.
    pub fn on_client_text(&mut self, text: &str, now: Instant) -> Replies {
        self.last_heard = now;
        match serde_json::from_str::<ClientMessage>(text) {
            Ok(ClientMessage::Heartbeat(hb)) => {
                {
                    let mut i = lock(&self.info);
                    i.state = hb.state;
                    i.telemetry = hb.telemetry;
                    if self.current.is_none() && i.limits.check("setpoint", &hb.setpoint).is_ok() {
                        i.setpoint = hb.setpoint;
                    }
                }
                // A client that tripped its watchdog (or saw an e-stop)
                // during this execution will not follow it any more.
                let tripped = matches!(hb.state, LinkState::Watchdog | LinkState::Estop)
                    && self
                        .current
                        .as_ref()
                        .is_some_and(|r| hb.last_seq.is_some_and(|s| s >= r.first_seq));
                if tripped {
                    let why = format!("the client reported {:?}", hb.state).to_lowercase();
                    let mut r = Replies::default();
                    if let Some(n) = self.finish(ExecutionState::Aborted, Some(why)) {
                        r.messages.push(n);
                    }
                    return r;
                }
                Replies::default()
            }
            Ok(ClientMessage::Hello(_)) => Replies::default(),
            Err(e) => {
                tracing::warn!(rig = %self.rig, "unreadable client message: {e}");
                Replies::default()
            }
        }
    }

    /// Any other sign of life from the client (ping, pong, binary).
    pub fn on_client_activity(&mut self, now: Instant) {
        self.last_heard = now;
    }

    /// The heartbeat tick: the server's heartbeat, or — if the client has
    /// been silent for the timeout — the abort and a close.
    pub fn on_heartbeat_due(&mut self, now: Instant) -> Replies {
        let timeout = self.hub.config().timeout;
        if now.saturating_duration_since(self.last_heard) > timeout {
            let reason = format!("client silent for more than {} ms", timeout.as_millis());
            let mut r = Replies::default();
            if let Some(n) = self.finish(ExecutionState::Aborted, Some(reason.clone())) {
                r.messages.push(n);
            }
            r.close = Some(reason);
            return r;
        }
        Replies::one(ServerMessage::Heartbeat(ServerHeartbeat {
            time: now.saturating_duration_since(self.started).as_secs_f64(),
            last_seq: self.seq,
        }))
    }

    /// Server shutdown: abort and close.
    pub fn on_shutdown(&mut self) -> Replies {
        let mut r = Replies::default();
        if let Some(n) = self.finish(ExecutionState::Aborted, Some("server shutting down".into())) {
            r.messages.push(n);
        }
        r.close = Some("server shutting down".into());
        r
    }

    /// The connection is gone (or is being closed): abort the execution and
    /// free the rig's slot. Idempotent.
    pub fn on_disconnect(&mut self, reason: &str) {
        self.finish(
            ExecutionState::Aborted,
            Some(format!("client disconnected: {reason}")),
        );
        if !self.closed {
            self.closed = true;
            let mut rigs = lock(&self.hub.inner.rigs);
            let ours = matches!(rigs.get(&self.rig), Some(Slot::Connected { info, .. }) if lock(info).session == self.session);
            if ours {
                rigs.remove(&self.rig);
            }
        }
    }
}

impl Drop for SessionCore {
    fn drop(&mut self) {
        self.on_disconnect("session ended");
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use musculoplan_api::bridge::Phase;

    const TOKEN: &str = "0123456789abcdef-test";

    async fn hub() -> Hub {
        Hub::new(HubConfig {
            token: Some(TOKEN.into()),
            ..HubConfig::default()
        })
        .await
        .unwrap()
    }

    fn hello() -> Hello {
        Hello {
            protocol: PROTOCOL_VERSION,
            limits: RigLimits {
                v_min: [0.0; 6],
                v_max: [200.0; 6],
                slew: 2000.0,
                safe: [0.0; 6],
            },
            setpoint: [0.0; 6],
            watchdog_ms: 50,
            sink: "sim".into(),
            agent: "test".into(),
        }
    }

    fn request(rig: &str) -> ExecutionRequest {
        ExecutionRequest {
            ramp: 0.2,
            hold: 0.3,
            release: Some(0.1),
            rate_hz: 100.0,
            ..ExecutionRequest::with_tension(rig, [10.0, 150.0, 0.0, 5.0, 60.0, 200.0])
        }
    }

    async fn connected(h: &Hub, rig: &str) -> (SessionCore, mpsc::UnboundedReceiver<Command>) {
        let (core, rx, welcome) = h.reserve(rig).unwrap().activate(&hello()).unwrap();
        assert_eq!(welcome.rig, rig);
        assert_eq!(welcome.limits.v_max, [200.0; 6]);
        (core, rx)
    }

    /// Runs the session's ticks on an exact clock until the execution ends.
    fn stream(
        core: &mut SessionCore,
        t0: Instant,
        from_tick: u32,
    ) -> (Vec<Frame>, Option<ExecutionNotice>) {
        let period = core.tick_period().unwrap();
        let mut frames = Vec::new();
        for n in from_tick.. {
            let at = t0 + period * n;
            for m in core.on_tick(at, at).messages {
                match m {
                    ServerMessage::Frame(f) => frames.push(f),
                    ServerMessage::Execution(e) => return (frames, Some(e)),
                    other => panic!("unexpected {other:?}"),
                }
            }
            assert!(n < 100_000);
        }
        unreachable!()
    }

    #[tokio::test]
    async fn rig_slots_are_bounded_and_freed_on_disconnect() {
        let h = Hub::new(HubConfig {
            token: Some(TOKEN.into()),
            max_rigs: 2,
            ..HubConfig::default()
        })
        .await
        .unwrap();
        let (mut first, _rx) = connected(&h, "rig-a").await;
        let pending = h.reserve("rig-b").unwrap();
        // Connected or still connecting, both slots are taken.
        let Err(err) = h.reserve("rig-c") else {
            panic!("a third rig must be refused")
        };
        assert!(matches!(err, HubError::TooManyRigs { max: 2 }), "{err:?}");
        assert_eq!(
            (err.status(), err.code(), err.field()),
            (503, "too_many_rigs", Some("rig"))
        );
        assert_eq!(bridge_code_status("too_many_rigs"), Some(503));
        // A reservation that never says hello gives its slot back ...
        drop(pending);
        let (_second, _rx2) = connected(&h, "rig-c").await;
        assert!(matches!(
            h.reserve("rig-d"),
            Err(HubError::TooManyRigs { .. })
        ));
        // ... and so does a session that ends.
        first.on_disconnect("test");
        assert!(h.reserve("rig-d").is_ok());
    }

    #[tokio::test]
    async fn authorization_is_required_and_checked() {
        let disabled = Hub::new(HubConfig::default()).await.unwrap();
        assert!(matches!(
            disabled.authorize(Some(b"Bearer x")),
            Err(HubError::Disabled)
        ));
        assert!(!disabled.enabled());
        let h = hub().await;
        assert!(matches!(
            h.authorize(None),
            Err(HubError::Unauthorized { .. })
        ));
        assert!(matches!(
            h.authorize(Some(b"Bearer wrong-token-000000")),
            Err(HubError::Unauthorized { .. })
        ));
        assert!(matches!(
            h.authorize(Some(format!("Basic {TOKEN}").as_bytes())),
            Err(HubError::Unauthorized { .. })
        ));
        assert!(matches!(
            h.authorize(Some(format!("Bearer {TOKEN}x").as_bytes())),
            Err(HubError::Unauthorized { .. })
        ));
        assert!(
            h.authorize(Some(format!("Bearer {TOKEN}").as_bytes()))
                .is_ok()
        );
        assert!(matches!(
            Hub::new(HubConfig {
                token: Some("short".into()),
                ..HubConfig::default()
            })
            .await,
            Err(HubStartError::WeakToken)
        ));
    }

    #[tokio::test]
    async fn one_session_per_rig_and_bad_hellos_free_the_slot() {
        let h = hub().await;
        let r = h.reserve("rig-1").unwrap();
        assert!(matches!(
            h.reserve("rig-1"),
            Err(HubError::RigConnected { .. })
        ));
        drop(r);
        let mut bad = hello();
        bad.protocol = 99;
        assert!(h.reserve("rig-1").unwrap().activate(&bad).is_err());
        let mut bad = hello();
        bad.setpoint[0] = 300.0;
        assert!(
            h.reserve("rig-1")
                .unwrap()
                .activate(&bad)
                .unwrap_err()
                .contains("setpoint")
        );
        let mut bad = hello();
        bad.limits.v_min[1] = 300.0;
        assert!(h.reserve("rig-1").unwrap().activate(&bad).is_err());
        let (mut core, _rx) = connected(&h, "rig-1").await;
        assert!(matches!(
            h.reserve("rig-1"),
            Err(HubError::RigConnected { .. })
        ));
        assert_eq!(h.status().rigs.len(), 1);
        core.on_disconnect("test");
        assert!(h.reserve("rig-1").is_ok());
        assert!(matches!(
            h.reserve("bad id!"),
            Err(HubError::Invalid { .. })
        ));
    }

    #[tokio::test]
    async fn invalid_executions_are_refused_with_the_field() {
        let h = hub().await;
        assert!(matches!(
            h.start(&request("ghost"), [0.0; 6], "{}".into()).await,
            Err(HubError::RigNotConnected { .. })
        ));
        let (_core, _rx) = connected(&h, "r").await;
        let mut too_big = [10.0; 6];
        too_big[3] = 200.5;
        let e = h
            .start(&request("r"), too_big, "{}".into())
            .await
            .unwrap_err();
        assert_eq!((e.status(), e.field()), (422, Some("tension")));
        assert!(e.to_string().contains("m4"), "{e}");
        let e = h
            .start(&request("r"), [f64::NAN; 6], "{}".into())
            .await
            .unwrap_err();
        assert_eq!(e.field(), Some("tension"));
        let mut slow = request("r");
        slow.rate_hz = 30.0; // < 2 frames per 50 ms watchdog
        let e = h.start(&slow, [1.0; 6], "{}".into()).await.unwrap_err();
        assert_eq!(e.field(), Some("rate_hz"));
        let mut fast = request("r");
        fast.rate_hz = 1001.0;
        assert_eq!(
            h.start(&fast, [1.0; 6], "{}".into())
                .await
                .unwrap_err()
                .field(),
            Some("rate_hz")
        );
        let mut narrow = request("r");
        narrow.v_max = Some(musculoplan_api::Bound::Scalar(100.0));
        assert_eq!(
            h.start(&narrow, [150.0; 6], "{}".into())
                .await
                .unwrap_err()
                .field(),
            Some("tension")
        );
        // Nothing was reserved by the refusals.
        assert!(h.start(&request("r"), [1.0; 6], "{}".into()).await.is_ok());
        let e = h
            .start(&request("r"), [1.0; 6], "{}".into())
            .await
            .unwrap_err();
        assert!(matches!(
            e,
            HubError::RigBusy {
                execution: Some(_),
                ..
            }
        ));
    }

    #[tokio::test]
    async fn an_execution_streams_every_frame_in_order_and_is_journalled() {
        let h = hub().await;
        let (mut core, mut rx) = connected(&h, "r").await;
        let target = [10.0, 150.0, 0.0, 5.0, 60.0, 200.0];
        let st = h
            .start(&request("r"), target, "{\"x\":1}".into())
            .await
            .unwrap();
        assert_eq!(st.state, ExecutionState::Pending);
        let t0 = Instant::now();
        let cmd = rx.try_recv().unwrap();
        let r = core.on_command(cmd, t0);
        assert_eq!(
            r.messages,
            vec![SessionCore::notice(st.id, ExecutionState::Running, None)]
        );
        let expected = {
            let limits = Limits::new(hello().limits)
                .unwrap()
                .narrow(None, None, Some(2000.0 * SLEW_HEADROOM))
                .unwrap();
            Profile::new(
                limits,
                &ProfileSpec {
                    start: [0.0; 6],
                    target,
                    ramp: 0.2,
                    hold: 0.3,
                    release: 0.1,
                    rate_hz: 100.0,
                },
            )
            .unwrap()
        };
        let (frames, end) = stream(&mut core, t0, 0);
        assert_eq!(end.unwrap().state, ExecutionState::Completed);
        assert_eq!(frames.len() as u64, expected.frame_count());
        assert!(frames.iter().zip(1..).all(|(f, seq)| f.seq == seq));
        assert_eq!(frames.last().unwrap().phase, Phase::Safe);
        assert!(
            frames
                .iter()
                .any(|f| f.phase == Phase::Hold && f.tension == target)
        );
        let s = h.get(st.id).await.unwrap();
        assert_eq!(
            (s.state, s.frames_sent, s.first_seq, s.last_seq),
            (
                ExecutionState::Completed,
                frames.len() as u64,
                Some(1),
                Some(frames.len() as u64)
            )
        );
        let timing = s.timing.unwrap();
        assert_eq!(timing.skipped, 0);
        assert!((timing.mean_ms - 10.0).abs() < 1e-6 && timing.std_ms < 1e-6);
        h.journal().flush().await.unwrap();
        assert_eq!(h.journal().frames_of(st.id).await.unwrap(), frames);
        assert_eq!(h.journal().get(st.id).await.unwrap().unwrap(), s);
        assert_eq!(h.list(Some("r".into()), 10).await.unwrap()[0].id, st.id);
        // The rig is free again, back at its safe set-point.
        let st2 = h.start(&request("r"), target, "{}".into()).await.unwrap();
        assert_eq!(st2.start_setpoint, Some([0.0; 6]));
    }

    #[tokio::test]
    async fn stop_releases_smoothly_and_ends_stopped() {
        let h = hub().await;
        let (mut core, mut rx) = connected(&h, "r").await;
        let mut req = request("r");
        req.hold = 10.0;
        let st = h.start(&req, [100.0; 6], "{}".into()).await.unwrap();
        let t0 = Instant::now();
        core.on_command(rx.try_recv().unwrap(), t0);
        let period = core.tick_period().unwrap();
        for n in 0..50 {
            core.on_tick(t0 + period * n, t0 + period * n);
        }
        h.stop(st.id).await.unwrap();
        assert!(
            core.on_command(rx.try_recv().unwrap(), t0)
                .messages
                .is_empty()
        );
        let (frames, end) = stream(&mut core, t0, 50);
        let end = end.unwrap();
        assert_eq!(end.state, ExecutionState::Stopped);
        assert!(
            frames[..frames.len() - 1]
                .iter()
                .all(|f| f.phase == Phase::Release)
        );
        assert_eq!(frames.last().unwrap().tension, [0.0; 6]);
        // Slew: 2000 N/s at 100 Hz ⇒ ≤ 20 N per frame.
        assert!(
            frames
                .windows(2)
                .all(|w| (0..6).all(|j| (w[1].tension[j] - w[0].tension[j]).abs() <= 20.0 + 1e-9))
        );
        assert_eq!(h.get(st.id).await.unwrap().state, ExecutionState::Stopped);
    }

    #[tokio::test]
    async fn estop_aborts_everything_latches_and_resets() {
        let h = hub().await;
        let (mut a, mut rx_a) = connected(&h, "a").await;
        let (mut b, mut rx_b) = connected(&h, "b").await;
        let st = h
            .start(&request("a"), [50.0; 6], "{}".into())
            .await
            .unwrap();
        let t0 = Instant::now();
        a.on_command(rx_a.try_recv().unwrap(), t0);
        a.on_tick(t0, t0);
        let resp = h.estop("operator");
        assert_eq!(
            (resp.rigs.clone(), resp.aborted.clone()),
            (vec!["a".to_string(), "b".to_string()], vec![st.id])
        );
        let ra = a.on_command(rx_a.try_recv().unwrap(), t0);
        assert!(matches!(&ra.messages[0], ServerMessage::Estop(e) if e.reason == "operator"));
        assert!(
            matches!(&ra.messages[1], ServerMessage::Execution(n) if n.state == ExecutionState::Aborted)
        );
        let rb = b.on_command(rx_b.try_recv().unwrap(), t0);
        assert_eq!(rb.messages.len(), 1, "idle rig gets the e-stop only");
        assert_eq!(h.get(st.id).await.unwrap().state, ExecutionState::Aborted);
        assert!(matches!(
            h.start(&request("a"), [1.0; 6], "{}".into()).await,
            Err(HubError::Estopped)
        ));
        h.reset_estop();
        assert!(h.start(&request("a"), [1.0; 6], "{}".into()).await.is_ok());
    }

    #[tokio::test]
    async fn silence_disconnection_and_a_client_watchdog_abort() {
        let h = hub().await;
        // Silence.
        let (mut core, mut rx) = connected(&h, "r").await;
        let st = h
            .start(&request("r"), [50.0; 6], "{}".into())
            .await
            .unwrap();
        let t0 = Instant::now();
        core.on_command(rx.try_recv().unwrap(), t0);
        core.on_tick(t0, t0);
        core.on_client_text(
            r#"{"type":"heartbeat","last_seq":1,"setpoint":[0,0,0,0,0,0],"state":"streaming"}"#,
            t0,
        );
        assert!(matches!(
            core.on_heartbeat_due(t0 + Duration::from_millis(400))
                .messages[0],
            ServerMessage::Heartbeat(_)
        ));
        let r = core.on_heartbeat_due(t0 + Duration::from_millis(501));
        assert!(r.close.unwrap().contains("silent"));
        let s = h.get(st.id).await.unwrap();
        assert_eq!(s.state, ExecutionState::Aborted);
        assert!(s.reason.unwrap().contains("silent"));
        // Disconnection.
        let st = h
            .start(&request("r"), [50.0; 6], "{}".into())
            .await
            .unwrap();
        core.on_command(rx.try_recv().unwrap(), t0);
        core.on_tick(t0, t0);
        core.on_disconnect("reset by peer");
        let s = h.get(st.id).await.unwrap();
        assert_eq!(s.state, ExecutionState::Aborted);
        assert!(s.reason.unwrap().contains("disconnected"));
        assert!(h.status().rigs.is_empty());
        // A client that tripped its watchdog during this execution.
        let (mut core, mut rx) = connected(&h, "r").await;
        let st = h
            .start(&request("r"), [50.0; 6], "{}".into())
            .await
            .unwrap();
        core.on_command(rx.try_recv().unwrap(), t0);
        let f = core.on_tick(t0, t0);
        let ServerMessage::Frame(first) = &f.messages[0] else {
            panic!()
        };
        // A stale report from before this execution does not abort it.
        let stale = format!(
            r#"{{"type":"heartbeat","last_seq":{},"setpoint":[0,0,0,0,0,0],"state":"watchdog"}}"#,
            first.seq - 1
        );
        assert!(core.on_client_text(&stale, t0).messages.is_empty());
        assert_eq!(core.running(), Some(st.id));
        let hb = format!(
            r#"{{"type":"heartbeat","last_seq":{},"setpoint":[0,0,0,0,0,0],"state":"watchdog"}}"#,
            first.seq
        );
        let r = core.on_client_text(&hb, t0);
        assert!(
            matches!(&r.messages[0], ServerMessage::Execution(n) if n.state == ExecutionState::Aborted)
        );
        assert!(
            h.get(st.id)
                .await
                .unwrap()
                .reason
                .unwrap()
                .contains("watchdog")
        );
    }
}
