//! The controller-PC side: `musculoplan bridge --server ws://HOST:PORT
//! --rig ID --sink SINK`.
//!
//! It connects to `GET /v1/bridge?rig=ID` with `Authorization: Bearer
//! TOKEN`, says `hello` with the rig's limits, and forwards every valid
//! frame to the sink. It trusts nothing it receives:
//! - frames must arrive with increasing `seq` (duplicates and out-of-order
//!   frames are dropped) and be finite;
//! - every set-point passes the bridge's own [`SlewBudget`] (clamp into the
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

use std::time::Duration;

use super::token::Token;
use futures_util::{SinkExt, StreamExt};
use musculoplan_api::bridge::{
    ClientHeartbeat, ClientMessage, ExecutionNotice, ExecutionState, Frame, FrameSource, Hello,
    LinkState, PROTOCOL_VERSION, Phase, RigLimits, ServerMessage, SinkFrame, Telemetry,
    TimingStats, Welcome,
};
use serde_json::json;
use tokio::time::Instant;
use tokio_tungstenite::tungstenite::{self, Message, client::IntoClientRequest};
use tokio_util::sync::CancellationToken;

use super::safety::{LimitError, Limits, SlewBudget};
use super::sink::{SinkError, SinkRunner, SinkSpec};
use super::timing::IntervalStats;

/// Burst of the bridge's slew budget ([`SlewBudget`]): the arrival jitter
/// a well-formed stream may have without being limited, and the most a
/// set-point can move at once after a pause, `slew · MAX_FRAME_DT`.
pub const MAX_FRAME_DT: Duration = Duration::from_millis(20);
/// How often a lagging bridge moves on towards the last frame's set-point.
pub const CATCH_UP_EVERY: Duration = Duration::from_millis(2);
/// How long to wait for the server's `welcome`.
pub const WELCOME_TIMEOUT: Duration = Duration::from_secs(3);
/// How long a connection attempt may take.
pub const CONNECT_TIMEOUT: Duration = Duration::from_secs(5);
/// Rig ids: 1–64 of `A–Z a–z 0–9 . _ -` (they travel in a URL and a log).
pub const MAX_RIG_ID: usize = 64;

/// Command-line arguments of `musculoplan bridge`.
#[derive(Debug, Clone, clap::Args)]
pub struct BridgeArgs {
    /// Server base URL, e.g. `ws://10.0.0.2:8080` (`/v1/bridge` is appended
    /// when the URL has no path).
    #[arg(long)]
    pub server: String,
    /// Rig id (`A–Z a–z 0–9 . _ -`, at most 64).
    #[arg(long)]
    pub rig: String,
    /// Sink: `udp://HOST:PORT[?format=json]`, `serial:///dev/…[?baud=N][&format=json]`,
    /// `stdout` or `sim[?start=X,Y]`.
    #[arg(long)]
    pub sink: String,
    /// Bearer token (prefer the environment variable: command lines are
    /// visible to other users).
    #[arg(long, env = "MUSCULOPLAN_BRIDGE_TOKEN", hide_env_values = true)]
    pub token: Token,
    /// Watchdog in ms: no frame for this long → the sink gets the safe set-point.
    #[arg(long, default_value_t = 50)]
    pub watchdog_ms: u64,
    /// Safe set-point in N: one value for all muscles or six, comma-separated.
    #[arg(
        long,
        value_delimiter = ',',
        default_value = "0",
        allow_negative_numbers = true
    )]
    pub safe_tension: Vec<f64>,
    /// Lowest tension in N: one value or six.
    #[arg(
        long,
        value_delimiter = ',',
        default_value = "0",
        allow_negative_numbers = true
    )]
    pub v_min: Vec<f64>,
    /// Highest tension in N: one value or six.
    #[arg(
        long,
        value_delimiter = ',',
        default_value = "500",
        allow_negative_numbers = true
    )]
    pub v_max: Vec<f64>,
    /// Slew limit in N/s.
    #[arg(long, default_value_t = 2000.0)]
    pub slew: f64,
    /// First reconnection delay in ms; doubles per failure.
    #[arg(long, default_value_t = 100)]
    pub backoff_min_ms: u64,
    /// Longest reconnection delay in ms.
    #[arg(long, default_value_t = 5000)]
    pub backoff_max_ms: u64,
}

/// A bridge that cannot start.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ClientError {
    /// An argument is invalid.
    #[error("--{arg}: {reason}")]
    Arg {
        /// The argument.
        arg: &'static str,
        /// What is wrong.
        reason: String,
    },
    /// The limits are inconsistent.
    #[error(transparent)]
    Limit(#[from] LimitError),
    /// The sink cannot be opened.
    #[error(transparent)]
    Sink(#[from] SinkError),
}

/// Checks a rig id.
pub fn valid_rig_id(id: &str) -> bool {
    !id.is_empty()
        && id.len() <= MAX_RIG_ID
        && id
            .bytes()
            .all(|b| b.is_ascii_alphanumeric() || b == b'.' || b == b'_' || b == b'-')
}

fn six(arg: &'static str, v: &[f64]) -> Result<[f64; 6], ClientError> {
    match *v {
        [x] => Ok([x; 6]),
        [a, b, c, d, e, f] => Ok([a, b, c, d, e, f]),
        _ => Err(ClientError::Arg {
            arg,
            reason: format!("give 1 or 6 values, not {}", v.len()),
        }),
    }
}

/// The validated configuration of a bridge.
#[derive(Debug, Clone)]
pub struct Config {
    /// WebSocket URL including `?rig=`.
    pub url: String,
    /// Bearer token.
    pub token: Token,
    /// Rig id.
    pub rig: String,
    /// The rig's limits.
    pub limits: Limits,
    /// Watchdog timeout.
    pub watchdog: Duration,
    /// Sink.
    pub sink: SinkSpec,
    /// Backoff bounds.
    pub backoff: (Duration, Duration),
}

impl Config {
    /// Validates the arguments.
    pub fn from_args(args: &BridgeArgs) -> Result<Config, ClientError> {
        if !valid_rig_id(&args.rig) {
            return Err(ClientError::Arg {
                arg: "rig",
                reason: format!("{:?} is not 1–64 of A–Z a–z 0–9 . _ -", args.rig),
            });
        }
        if args.token.expose().trim().is_empty() {
            return Err(ClientError::Arg {
                arg: "token",
                reason: "empty".into(),
            });
        }
        let base = args.server.trim_end_matches('/');
        let Some(rest) = base.strip_prefix("ws://") else {
            return Err(ClientError::Arg {
                arg: "server",
                reason: format!(
                    "{base:?} must start with ws:// (TLS is not built in: tunnel or proxy it)"
                ),
            });
        };
        if rest.is_empty() || rest.contains('?') {
            return Err(ClientError::Arg {
                arg: "server",
                reason: format!("{base:?} needs HOST:PORT and no query"),
            });
        }
        let url = if rest.contains('/') {
            format!("{base}?rig={}", args.rig)
        } else {
            format!("{base}/v1/bridge?rig={}", args.rig)
        };
        if !(1..=60_000).contains(&args.watchdog_ms) {
            return Err(ClientError::Arg {
                arg: "watchdog-ms",
                reason: format!("{} is outside 1..60000", args.watchdog_ms),
            });
        }
        if args.backoff_min_ms == 0 || args.backoff_min_ms > args.backoff_max_ms {
            return Err(ClientError::Arg {
                arg: "backoff-min-ms",
                reason: "need 0 < backoff-min-ms ≤ backoff-max-ms".into(),
            });
        }
        let limits = Limits::new(RigLimits {
            v_min: six("v-min", &args.v_min)?,
            v_max: six("v-max", &args.v_max)?,
            slew: args.slew,
            safe: six("safe-tension", &args.safe_tension)?,
        })?;
        Ok(Config {
            url,
            token: args.token.clone(),
            rig: args.rig.clone(),
            limits,
            watchdog: Duration::from_millis(args.watchdog_ms),
            sink: args.sink.parse()?,
            backoff: (
                Duration::from_millis(args.backoff_min_ms),
                Duration::from_millis(args.backoff_max_ms),
            ),
        })
    }
}

/// Why a frame was not forwarded.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DropReason {
    /// Latched after a watchdog trip or e-stop.
    Latched,
    /// `seq` not above the last applied one.
    OutOfOrder {
        /// The frame's seq.
        seq: u64,
        /// The last applied seq.
        last: u64,
    },
    /// A time or tension is not finite.
    NotFinite,
}

/// Per-execution receive statistics.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ExecutionReceipt {
    /// Execution id, if announced.
    pub id: Option<u64>,
    /// Frames applied.
    pub applied: u64,
    /// Frames dropped.
    pub dropped: u64,
    /// Frames whose set-point the bridge had to limit.
    pub limited: u64,
    /// Arrival intervals of applied frames.
    pub arrivals: IntervalStats,
}

impl ExecutionReceipt {
    /// The arrival timing.
    pub fn timing(&self) -> Option<TimingStats> {
        self.arrivals.summary(0)
    }
}

/// The bridge's decisions, free of I/O: time is passed in, so that the
/// watchdog's timing is tested exactly, without sleeping.
#[derive(Debug, Clone)]
pub struct ClientCore {
    limiter: SlewBudget,
    watchdog: Duration,
    epoch: Instant,
    last_applied_at: Option<Instant>,
    last_frame_at: Option<Instant>,
    armed: bool,
    latched: Option<LinkState>,
    state: LinkState,
    last_seq: Option<u64>,
    last_server_seq: u64,
    last_t: f64,
    applied: u64,
    dropped: u64,
    receipt: ExecutionReceipt,
    /// The last server frame and its clamped set-point, while the slew
    /// budget still holds the sink short of it.
    pending: Option<(Frame, [f64; 6])>,
}

impl ClientCore {
    /// A bridge whose rig is (to be) at its safe set-point.
    pub fn new(limits: Limits, watchdog: Duration, now: Instant) -> ClientCore {
        ClientCore {
            limiter: SlewBudget::new(limits, limits.safe(), MAX_FRAME_DT.as_secs_f64()),
            watchdog,
            epoch: now,
            last_applied_at: None,
            last_frame_at: None,
            armed: false,
            latched: None,
            state: LinkState::Idle,
            last_seq: None,
            last_server_seq: 0,
            last_t: 0.0,
            applied: 0,
            dropped: 0,
            receipt: ExecutionReceipt::default(),
            pending: None,
        }
    }

    /// The rig's limits.
    pub fn limits(&self) -> &Limits {
        self.limiter.limits()
    }

    /// Set-point the sink was last given.
    pub fn setpoint(&self) -> &[f64; 6] {
        self.limiter.current()
    }

    /// Link state.
    pub fn state(&self) -> LinkState {
        self.state
    }

    /// The current execution's statistics.
    pub fn receipt(&self) -> &ExecutionReceipt {
        &self.receipt
    }

    /// A new WebSocket session: sequence numbers restart.
    pub fn new_session(&mut self) {
        self.last_seq = None;
        self.applied = 0;
        self.dropped = 0;
    }

    fn local(&mut self, source: FrameSource, now: Instant) -> SinkFrame {
        let tension = self.limiter.to_safe();
        self.armed = false;
        self.pending = None;
        self.last_applied_at = Some(now);
        SinkFrame {
            seq: 0,
            server_seq: self.last_server_seq,
            t: self.last_t,
            tension,
            phase: Phase::Safe,
            limited: false,
            source,
        }
    }

    /// The safe set-point at startup, before any connection.
    pub fn startup(&mut self, now: Instant) -> SinkFrame {
        self.local(FrameSource::Startup, now)
    }

    /// Validates and limits a server frame.
    pub fn on_frame(&mut self, f: &Frame, now: Instant) -> Result<SinkFrame, DropReason> {
        let verdict = if self.latched.is_some() {
            Err(DropReason::Latched)
        } else if let Some(last) = self.last_seq.filter(|&last| f.seq <= last) {
            Err(DropReason::OutOfOrder { seq: f.seq, last })
        } else if !f.t.is_finite() || !f.tension.iter().all(|x| x.is_finite()) {
            Err(DropReason::NotFinite)
        } else {
            Ok(())
        };
        if let Err(reason) = verdict {
            self.dropped += 1;
            self.receipt.dropped += 1;
            return Err(reason);
        }
        let elapsed = self
            .last_applied_at
            .map_or(Duration::ZERO, |at| now.saturating_duration_since(at));
        let (clamped, _) = self
            .limiter
            .limits()
            .clamp(&f.tension, self.limiter.current());
        let out = self.limiter.step(&f.tension, elapsed.as_secs_f64());
        let at_safe = out.value == *self.limiter.limits().safe();
        // A "safe" frame the bridge could not follow all the way is still
        // on its way there.
        let phase = match f.phase {
            Phase::Safe if !at_safe => Phase::Release,
            p => p,
        };
        self.pending = (out.value != clamped).then_some((*f, clamped));
        // After the server's final (safe) frame nothing more is coming: the
        // catch-up, not the watchdog, finishes the way to safe.
        self.armed = f.phase != Phase::Safe;
        self.state = if self.armed || self.pending.is_some() {
            LinkState::Streaming
        } else {
            LinkState::Idle
        };
        self.last_applied_at = Some(now);
        self.last_frame_at = Some(now);
        self.last_seq = Some(f.seq);
        self.last_server_seq = f.seq;
        self.last_t = f.t;
        self.applied += 1;
        self.receipt.applied += 1;
        self.receipt.limited += u64::from(out.limited);
        self.receipt
            .arrivals
            .record(now.saturating_duration_since(self.epoch).as_secs_f64());
        Ok(SinkFrame {
            seq: 0,
            server_seq: f.seq,
            t: f.t,
            tension: out.value,
            phase,
            limited: out.limited,
            source: FrameSource::Server,
        })
    }

    /// Whether the slew budget holds the sink short of the last frame.
    pub fn lagging(&self) -> bool {
        self.pending.is_some()
    }

    /// Moves on towards the last frame's set-point after its slew budget
    /// held the sink short of it (a stall, then a burst of frames, or the
    /// stream's last frame): repeats that frame with the then-allowed
    /// set-point. `None` when not lagging. Does not feed the watchdog.
    pub fn catch_up(&mut self, now: Instant) -> Option<SinkFrame> {
        let (f, clamped) = self.pending?;
        let elapsed = self
            .last_applied_at
            .map_or(Duration::ZERO, |at| now.saturating_duration_since(at));
        let out = self.limiter.step(&clamped, elapsed.as_secs_f64());
        self.last_applied_at = Some(now);
        let reached = out.value == clamped;
        let at_safe = out.value == *self.limiter.limits().safe();
        let phase = match f.phase {
            Phase::Safe if !at_safe => Phase::Release,
            p => p,
        };
        if reached {
            self.pending = None;
            if !self.armed {
                self.state = LinkState::Idle;
            }
        }
        Some(SinkFrame {
            seq: 0,
            server_seq: f.seq,
            t: f.t,
            tension: out.value,
            phase,
            limited: out.value != f.tension,
            source: FrameSource::Server,
        })
    }

    /// When the watchdog fires if no frame arrives (armed while a stream is
    /// running, until its final, safe frame).
    pub fn watchdog_deadline(&self) -> Option<Instant> {
        self.last_frame_at
            .filter(|_| self.armed)
            .map(|at| at + self.watchdog)
    }

    /// The watchdog's safe frame, if it is due at `now`; latches.
    pub fn on_watchdog(&mut self, now: Instant) -> Option<SinkFrame> {
        let due = self.watchdog_deadline().is_some_and(|d| now >= d);
        due.then(|| {
            self.latched = Some(LinkState::Watchdog);
            self.state = LinkState::Watchdog;
            self.local(FrameSource::Watchdog, now)
        })
    }

    /// An e-stop: the safe set-point at once; latches.
    pub fn on_estop(&mut self, now: Instant) -> SinkFrame {
        self.latched = Some(LinkState::Estop);
        self.state = LinkState::Estop;
        self.local(FrameSource::Estop, now)
    }

    /// The link is gone: the safe set-point at once. The next session
    /// starts unlatched only if nothing latched this one.
    pub fn on_link_lost(&mut self, now: Instant) -> SinkFrame {
        if self.latched.is_none() {
            self.state = LinkState::Idle;
        }
        self.local(FrameSource::LinkLost, now)
    }

    /// Shutting down: the safe set-point.
    pub fn on_shutdown(&mut self, now: Instant) -> SinkFrame {
        self.local(FrameSource::Shutdown, now)
    }

    /// An execution notice. A new execution clears the latch and starts a
    /// new receipt; a terminal one returns the finished receipt.
    pub fn on_execution(&mut self, n: &ExecutionNotice) -> Option<ExecutionReceipt> {
        match n.state {
            ExecutionState::Running | ExecutionState::Pending => {
                self.latched = None;
                if self.state != LinkState::Streaming {
                    self.state = LinkState::Idle;
                }
                self.receipt = ExecutionReceipt {
                    id: Some(n.id),
                    ..ExecutionReceipt::default()
                };
                None
            }
            _ => Some(std::mem::take(&mut self.receipt)),
        }
    }

    /// The heartbeat to send.
    pub fn heartbeat(&self, telemetry: Option<Telemetry>, sink_errors: u64) -> ClientHeartbeat {
        ClientHeartbeat {
            last_seq: self.last_seq,
            setpoint: *self.setpoint(),
            state: self.state,
            applied: self.applied,
            dropped: self.dropped,
            sink_errors,
            telemetry,
        }
    }
}

/// Exponential reconnection delays: `min, 2·min, 4·min, …` up to `max`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Backoff {
    min: Duration,
    max: Duration,
    next: Duration,
}

impl Backoff {
    /// Delays from `min` doubling to `max`.
    pub fn new(min: Duration, max: Duration) -> Backoff {
        Backoff {
            min,
            max,
            next: min,
        }
    }

    /// The next delay.
    pub fn next_delay(&mut self) -> Duration {
        let d = self.next;
        self.next = (self.next * 2).min(self.max);
        d
    }

    /// After a successful session.
    pub fn reset(&mut self) {
        self.next = self.min;
    }
}

/// Writes one machine-readable event line to standard error.
pub fn event(kind: &str, mut fields: serde_json::Value) {
    if let Some(map) = fields.as_object_mut() {
        map.insert("event".into(), kind.into());
    }
    eprintln!("{fields}");
}

/// What the bridge did, returned at shutdown.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Summary {
    /// Sessions that reached `welcome`.
    pub sessions: u64,
    /// Connection attempts that failed.
    pub failed_connects: u64,
    /// Watchdog trips.
    pub watchdog_trips: u64,
    /// E-stops received.
    pub estops: u64,
    /// Sink counters.
    pub sink: super::sink::SinkStats,
    /// Final telemetry (simulated rig).
    pub telemetry: Option<Telemetry>,
    /// Final set-point \[N\].
    pub setpoint: [f64; 6],
}

enum SessionEnd {
    Shutdown,
    Lost { welcomed: bool, reason: String },
}

/// Runs the bridge until `shutdown` is cancelled.
pub async fn run(config: Config, shutdown: CancellationToken) -> Result<Summary, ClientError> {
    let sink = config.sink.open().await?;
    let runner = SinkRunner::spawn(sink, config.watchdog);
    let mut core = ClientCore::new(config.limits, config.watchdog, Instant::now());
    runner.submit(core.startup(Instant::now()));
    event(
        "start",
        json!({"rig": config.rig, "sink": runner.kind(), "url": config.url,
               "watchdog_ms": config.watchdog.as_millis() as u64, "limits": config.limits.raw()}),
    );
    let mut backoff = Backoff::new(config.backoff.0, config.backoff.1);
    let mut summary = Summary {
        sessions: 0,
        failed_connects: 0,
        watchdog_trips: 0,
        estops: 0,
        sink: runner.stats(),
        telemetry: None,
        setpoint: *core.setpoint(),
    };
    while !shutdown.is_cancelled() {
        let end = tokio::select! {
            _ = shutdown.cancelled() => SessionEnd::Shutdown,
            r = tokio::time::timeout(CONNECT_TIMEOUT, connect(&config)) => match r {
                Ok(Ok(ws)) => {
                    core.new_session();
                    session(ws, &config, &mut core, &runner, &shutdown, &mut summary).await
                }
                Ok(Err(reason)) => SessionEnd::Lost { welcomed: false, reason },
                Err(_) => SessionEnd::Lost { welcomed: false, reason: "connect timed out".into() },
            },
        };
        match end {
            SessionEnd::Shutdown => break,
            SessionEnd::Lost { welcomed, reason } => {
                if welcomed {
                    backoff.reset();
                    let f = core.on_link_lost(Instant::now());
                    runner.submit(f);
                    event("disconnected", json!({"reason": reason}));
                } else {
                    summary.failed_connects += 1;
                    event("connect_failed", json!({"reason": reason}));
                }
                let delay = backoff.next_delay();
                tokio::select! {
                    _ = shutdown.cancelled() => break,
                    _ = tokio::time::sleep(delay) => {}
                }
            }
        }
    }
    runner.submit(core.on_shutdown(Instant::now()));
    let (sink, telemetry) = runner.close().await;
    summary.sink = sink;
    summary.telemetry = telemetry;
    summary.setpoint = *core.setpoint();
    Ok(summary)
}

type Ws =
    tokio_tungstenite::WebSocketStream<tokio_tungstenite::MaybeTlsStream<tokio::net::TcpStream>>;

async fn connect(config: &Config) -> Result<Ws, String> {
    let mut req = config
        .url
        .as_str()
        .into_client_request()
        .map_err(|e| e.to_string())?;
    let value = format!("Bearer {}", config.token.expose())
        .parse()
        .map_err(|_| "the token is not a valid header value".to_string())?;
    req.headers_mut().insert("authorization", value);
    // TCP_NODELAY: heartbeats must not wait for Nagle's algorithm.
    match tokio_tungstenite::connect_async_with_config(req, None, true).await {
        Ok((ws, _)) => Ok(ws),
        Err(tungstenite::Error::Http(resp)) => {
            let body = resp
                .body()
                .as_deref()
                .map(|b| String::from_utf8_lossy(b).into_owned())
                .unwrap_or_default();
            Err(format!("HTTP {}: {body}", resp.status().as_u16()))
        }
        Err(e) => Err(e.to_string()),
    }
}

fn text(msg: &impl serde::Serialize) -> Message {
    // Serialising these plain structs cannot fail.
    Message::Text(serde_json::to_string(msg).unwrap_or_default().into())
}

async fn session(
    ws: Ws,
    config: &Config,
    core: &mut ClientCore,
    runner: &SinkRunner,
    shutdown: &CancellationToken,
    summary: &mut Summary,
) -> SessionEnd {
    let (mut tx, mut rx) = ws.split();
    let hello = ClientMessage::Hello(Hello {
        protocol: PROTOCOL_VERSION,
        limits: *config.limits.raw(),
        setpoint: *core.setpoint(),
        watchdog_ms: config.watchdog.as_millis() as u64,
        sink: runner.kind().to_string(),
        agent: concat!("musculoplan-bridge/", env!("CARGO_PKG_VERSION")).to_string(),
    });
    if let Err(e) = tx.send(text(&hello)).await {
        return SessionEnd::Lost {
            welcomed: false,
            reason: e.to_string(),
        };
    }
    let welcome = match tokio::time::timeout(WELCOME_TIMEOUT, wait_welcome(&mut rx)).await {
        Ok(Ok(w)) => w,
        Ok(Err(reason)) => {
            return SessionEnd::Lost {
                welcomed: false,
                reason,
            };
        }
        Err(_) => {
            return SessionEnd::Lost {
                welcomed: false,
                reason: "no welcome".into(),
            };
        }
    };
    summary.sessions += 1;
    event(
        "connected",
        json!({"session": welcome.session, "heartbeat_ms": welcome.heartbeat_ms,
               "timeout_ms": welcome.timeout_ms, "limits": welcome.limits}),
    );
    let hb_every = Duration::from_millis(welcome.heartbeat_ms.clamp(10, 5_000));
    let silence = Duration::from_millis(welcome.timeout_ms.clamp(50, 60_000));
    let mut heartbeat = tokio::time::interval(hb_every);
    heartbeat.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Delay);
    let mut catch_up = tokio::time::interval(CATCH_UP_EVERY);
    catch_up.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Skip);
    let mut last_heard = Instant::now();
    let far = || Instant::now() + Duration::from_secs(3600);
    let watchdog = tokio::time::sleep_until(core.watchdog_deadline().unwrap_or_else(far));
    tokio::pin!(watchdog);
    loop {
        let deadline = core.watchdog_deadline();
        watchdog.as_mut().reset(deadline.unwrap_or_else(far));
        tokio::select! {
            biased;
            _ = shutdown.cancelled() => {
                let _ = tx.send(Message::Close(None)).await;
                return SessionEnd::Shutdown;
            }
            _ = &mut watchdog, if deadline.is_some() => {
                if let Some(f) = core.on_watchdog(Instant::now()) {
                    runner.submit(f);
                    summary.watchdog_trips += 1;
                    event("watchdog", json!({"timeout_ms": config.watchdog.as_millis() as u64,
                                              "last_seq": f.server_seq, "setpoint": f.tension}));
                }
            }
            _ = catch_up.tick(), if core.lagging() => {
                if let Some(f) = core.catch_up(Instant::now()) {
                    runner.submit(f);
                }
            }
            // Before messages: a backlog of frames must not starve the
            // heartbeat (the server would take the silence for a dead client).
            _ = heartbeat.tick() => {
                if last_heard.elapsed() > silence {
                    return SessionEnd::Lost { welcomed: true, reason: format!("server silent for {} ms", silence.as_millis()) };
                }
                let hb = ClientMessage::Heartbeat(core.heartbeat(runner.telemetry(), runner.stats().errors));
                if let Err(e) = tx.send(text(&hb)).await {
                    return SessionEnd::Lost { welcomed: true, reason: e.to_string() };
                }
            }
            msg = rx.next() => {
                let msg = match msg {
                    Some(Ok(m)) => m,
                    Some(Err(e)) => return SessionEnd::Lost { welcomed: true, reason: e.to_string() },
                    None => return SessionEnd::Lost { welcomed: true, reason: "connection closed".into() },
                };
                last_heard = Instant::now();
                match msg {
                    Message::Text(t) => handle(t.as_str(), core, runner, summary),
                    Message::Close(c) => {
                        let reason = c.map(|c| c.reason.to_string()).unwrap_or_default();
                        return SessionEnd::Lost { welcomed: true, reason: format!("closed by server: {reason}") };
                    }
                    _ => {}
                }
            }
        }
    }
}

async fn wait_welcome(rx: &mut futures_util::stream::SplitStream<Ws>) -> Result<Welcome, String> {
    while let Some(msg) = rx.next().await {
        match msg.map_err(|e| e.to_string())? {
            Message::Text(t) => {
                if let Ok(ServerMessage::Welcome(w)) = serde_json::from_str(t.as_str()) {
                    if w.protocol != PROTOCOL_VERSION {
                        return Err(format!("server speaks protocol {}", w.protocol));
                    }
                    return Ok(w);
                }
            }
            Message::Close(c) => {
                return Err(format!(
                    "closed by server: {}",
                    c.map(|c| c.reason.to_string()).unwrap_or_default()
                ));
            }
            _ => {}
        }
    }
    Err("connection closed before welcome".into())
}

fn handle(text: &str, core: &mut ClientCore, runner: &SinkRunner, summary: &mut Summary) {
    let now = Instant::now();
    match serde_json::from_str::<ServerMessage>(text) {
        Ok(ServerMessage::Frame(f)) => match core.on_frame(&f, now) {
            Ok(out) => runner.submit(out),
            Err(reason) => tracing::debug!(seq = f.seq, ?reason, "frame dropped"),
        },
        Ok(ServerMessage::Estop(e)) => {
            runner.submit(core.on_estop(now));
            summary.estops += 1;
            event("estop", json!({"reason": e.reason}));
        }
        Ok(ServerMessage::Execution(n)) => {
            let receipt = core.on_execution(&n);
            let mut fields = json!({"id": n.id, "state": n.state, "reason": n.reason});
            if let Some(r) = receipt {
                fields["frames"] =
                    json!({"applied": r.applied, "dropped": r.dropped, "limited": r.limited});
                fields["arrival"] = json!(r.timing());
                fields["telemetry"] = json!(runner.telemetry());
                fields["setpoint"] = json!(core.setpoint());
            }
            event("execution", fields);
        }
        Ok(ServerMessage::Heartbeat(_)) | Ok(ServerMessage::Welcome(_)) => {}
        Err(e) => {
            tracing::warn!("unreadable server message: {e}");
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn limits() -> Limits {
        Limits::new(RigLimits {
            v_min: [0.0; 6],
            v_max: [100.0; 6],
            slew: 1000.0,
            safe: [0.0; 6],
        })
        .unwrap()
    }

    fn frame(seq: u64, tension: [f64; 6], phase: Phase) -> Frame {
        Frame {
            seq,
            t: seq as f64 * 0.001,
            tension,
            phase,
        }
    }

    fn core() -> (ClientCore, Instant) {
        let t0 = Instant::now();
        (ClientCore::new(limits(), Duration::from_millis(50), t0), t0)
    }

    fn ms(n: u64) -> Duration {
        Duration::from_millis(n)
    }

    #[test]
    fn watchdog_fires_exactly_at_the_timeout_and_latches() {
        let (mut c, t0) = core();
        assert_eq!(
            c.watchdog_deadline(),
            None,
            "idle at safe: nothing to guard"
        );
        c.on_frame(&frame(1, [0.5; 6], Phase::Ramp), t0).unwrap();
        let last = t0 + ms(1);
        c.on_frame(&frame(2, [1.0; 6], Phase::Ramp), last).unwrap();
        assert_eq!(c.watchdog_deadline(), Some(last + ms(50)));
        assert_eq!(c.on_watchdog(last + ms(49)), None);
        let f = c.on_watchdog(last + ms(50)).unwrap();
        assert_eq!(
            (f.phase, f.source, f.tension),
            (Phase::Safe, FrameSource::Watchdog, [0.0; 6])
        );
        assert_eq!(c.state(), LinkState::Watchdog);
        assert_eq!(c.on_watchdog(last + ms(200)), None, "fires once");
        // Latched: late frames of the same execution do not restart motion.
        assert_eq!(
            c.on_frame(&frame(3, [1.0; 6], Phase::Hold), last + ms(60)),
            Err(DropReason::Latched)
        );
        // A new execution unlatches.
        c.on_execution(&ExecutionNotice {
            id: 2,
            state: ExecutionState::Running,
            reason: None,
        });
        assert!(
            c.on_frame(&frame(4, [0.0; 6], Phase::Ramp), last + ms(70))
                .is_ok()
        );
    }

    #[test]
    fn watchdog_is_disarmed_at_the_safe_setpoint() {
        let (mut c, t0) = core();
        c.on_frame(&frame(1, [0.5; 6], Phase::Release), t0).unwrap();
        assert!(c.watchdog_deadline().is_some());
        let f = c
            .on_frame(&frame(2, [0.0; 6], Phase::Safe), t0 + ms(1))
            .unwrap();
        assert_eq!(f.phase, Phase::Safe);
        assert_eq!(c.watchdog_deadline(), None);
        assert_eq!(c.state(), LinkState::Idle);
    }

    #[test]
    fn out_of_order_duplicate_and_non_finite_frames_are_dropped() {
        let (mut c, t0) = core();
        c.on_frame(&frame(5, [0.0; 6], Phase::Ramp), t0).unwrap();
        assert_eq!(
            c.on_frame(&frame(5, [0.0; 6], Phase::Ramp), t0 + ms(1)),
            Err(DropReason::OutOfOrder { seq: 5, last: 5 })
        );
        assert_eq!(
            c.on_frame(&frame(3, [0.0; 6], Phase::Ramp), t0 + ms(2)),
            Err(DropReason::OutOfOrder { seq: 3, last: 5 })
        );
        let mut nan = frame(6, [0.0; 6], Phase::Ramp);
        nan.tension[2] = f64::NAN;
        assert_eq!(c.on_frame(&nan, t0 + ms(3)), Err(DropReason::NotFinite));
        let mut bad_t = frame(6, [0.0; 6], Phase::Ramp);
        bad_t.t = f64::INFINITY;
        assert_eq!(c.on_frame(&bad_t, t0 + ms(3)), Err(DropReason::NotFinite));
        assert_eq!(c.heartbeat(None, 0).dropped, 4);
        // Dropped frames do not feed the watchdog.
        assert_eq!(c.watchdog_deadline(), Some(t0 + ms(50)));
        // A new session restarts the numbering.
        c.new_session();
        assert!(
            c.on_frame(&frame(1, [0.0; 6], Phase::Ramp), t0 + ms(4))
                .is_ok()
        );
    }

    #[test]
    fn hostile_setpoints_are_clamped_and_slew_limited_by_wall_clock() {
        let (mut c, t0) = core();
        // A step to 10× v_max after a long pause: the credit is capped at
        // MAX_FRAME_DT, so the sink moves at most slew · 20 ms = 20 N.
        c.on_frame(&frame(1, [0.0; 6], Phase::Ramp), t0).unwrap();
        let f = c
            .on_frame(&frame(2, [1000.0; 6], Phase::Hold), t0 + ms(5000))
            .unwrap();
        assert!(f.limited);
        assert!(
            f.tension.iter().all(|&x| (x - 20.0).abs() < 1e-9),
            "{:?}",
            f.tension
        );
        // 1 ms later: 1 N more, never above v_max however long it goes on.
        let f = c
            .on_frame(&frame(3, [1000.0; 6], Phase::Hold), t0 + ms(5001))
            .unwrap();
        assert!(f.tension.iter().all(|&x| (x - 21.0).abs() < 1e-9));
        let mut t = t0 + ms(5001);
        for seq in 4..400 {
            t += ms(1);
            let f = c
                .on_frame(&frame(seq, [1000.0; 6], Phase::Hold), t)
                .unwrap();
            assert!(f.tension.iter().all(|&x| x <= 100.0));
        }
        assert_eq!(c.setpoint(), &[100.0; 6]);
        // A "safe" frame the limiter cannot reach at once is reported as
        // release, and the bridge catches up on its own (the stream is over:
        // no watchdog): a full 20 N bucket at once, then 1 N per ms.
        let f = c
            .on_frame(&frame(400, [0.0; 6], Phase::Safe), t + ms(1))
            .unwrap();
        assert_eq!(f.phase, Phase::Release);
        assert_eq!(f.tension, [80.0; 6]);
        assert_eq!(c.watchdog_deadline(), None);
        assert_eq!(c.receipt().limited, c.receipt().applied - 1);
        let mut steps = Vec::new();
        let mut at = t + ms(1);
        while c.lagging() {
            at += ms(2);
            steps.push(c.catch_up(at).unwrap());
        }
        assert_eq!(steps.len(), 40);
        assert!(
            steps[..39]
                .iter()
                .all(|s| s.phase == Phase::Release && s.server_seq == 400)
        );
        assert!(
            steps
                .windows(2)
                .all(|w| (w[0].tension[0] - w[1].tension[0] - 2.0).abs() < 1e-9)
        );
        let last = steps.last().unwrap();
        assert_eq!(
            (last.phase, last.tension, last.limited),
            (Phase::Safe, [0.0; 6], false)
        );
        assert_eq!(c.state(), LinkState::Idle);
        assert_eq!(c.catch_up(at + ms(2)), None);
    }

    #[test]
    fn estop_and_link_loss_go_to_safe_at_once() {
        let (mut c, t0) = core();
        let mut t = t0;
        for seq in 1..100 {
            t += ms(1);
            c.on_frame(&frame(seq, [100.0; 6], Phase::Ramp), t).unwrap();
        }
        // A full 20 N bucket, then 1 N per ms: at v_max long before frame 99.
        assert_eq!(c.setpoint(), &[100.0; 6]);
        let f = c.on_estop(t);
        assert_eq!(
            (f.tension, f.phase, f.source),
            ([0.0; 6], Phase::Safe, FrameSource::Estop)
        );
        assert_eq!(c.watchdog_deadline(), None);
        assert_eq!(
            c.on_frame(&frame(100, [1.0; 6], Phase::Ramp), t),
            Err(DropReason::Latched)
        );
        let f = c.on_link_lost(t);
        assert_eq!((f.tension, f.source), ([0.0; 6], FrameSource::LinkLost));
        assert_eq!(
            c.state(),
            LinkState::Estop,
            "the latch survives reconnection"
        );
    }

    #[test]
    fn backoff_doubles_to_the_cap_and_resets() {
        let mut b = Backoff::new(ms(100), ms(500));
        let d: Vec<_> = (0..5).map(|_| b.next_delay()).collect();
        assert_eq!(d, [ms(100), ms(200), ms(400), ms(500), ms(500)]);
        b.reset();
        assert_eq!(b.next_delay(), ms(100));
    }

    fn args() -> BridgeArgs {
        BridgeArgs {
            server: "ws://127.0.0.1:8080".into(),
            rig: "lab-1".into(),
            sink: "stdout".into(),
            token: "x".repeat(20).into(),
            watchdog_ms: 50,
            safe_tension: vec![0.0],
            v_min: vec![0.0],
            v_max: vec![500.0],
            slew: 2000.0,
            backoff_min_ms: 100,
            backoff_max_ms: 5000,
        }
    }

    #[test]
    fn arguments_are_validated() {
        let c = Config::from_args(&args()).unwrap();
        assert_eq!(c.url, "ws://127.0.0.1:8080/v1/bridge?rig=lab-1");
        let mut a = args();
        a.server = "ws://h:1/custom/".into();
        assert_eq!(
            Config::from_args(&a).unwrap().url,
            "ws://h:1/custom?rig=lab-1"
        );
        for tweak in [
            (|a: &mut BridgeArgs| a.rig = "lab 1".into()) as fn(&mut BridgeArgs),
            |a| a.rig = String::new(),
            |a| a.server = "http://h:1".into(),
            |a| a.server = "wss://h:1".into(),
            |a| a.token = " ".into(),
            |a| a.v_max = vec![1.0, 2.0],
            |a| a.safe_tension = vec![600.0],
            |a| a.v_min = vec![-1.0],
            |a| a.slew = 0.0,
            |a| a.watchdog_ms = 0,
            |a| a.backoff_min_ms = 10_000,
            |a| a.sink = "can://can0".into(),
        ] {
            let mut a = args();
            tweak(&mut a);
            assert!(Config::from_args(&a).is_err(), "{a:?}");
        }
    }
}
