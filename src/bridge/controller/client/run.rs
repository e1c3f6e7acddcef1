//! The async loop of `musculoplan bridge`: connect to the server's
//! `/v1/bridge`, say hello, then feed every server message, heartbeat,
//! watchdog deadline and catch-up tick to the [`ClientCore`] and its
//! set-points to the sink's runner (which re-times them on its own
//! thread); reconnect with [`Backoff`] when the link is lost;
//! report what happened as event lines on standard error.

use std::time::Duration;

use futures_util::{SinkExt, StreamExt};
use musculoplan_api::bridge::{
    ClientMessage, Hello, PROTOCOL_VERSION, ServerMessage, Telemetry, Welcome,
};
use serde_json::json;
use tokio::time::Instant;
use tokio_tungstenite::tungstenite::{self, Message, client::IntoClientRequest};
use tokio_util::sync::CancellationToken;

use super::args::{ClientError, Config};
use super::core::ClientCore;
use crate::bridge::controller::sink::{RunnerConfig, SinkRunner};

/// How often a lagging bridge moves on towards the last frame's set-point.
pub const CATCH_UP_EVERY: Duration = Duration::from_millis(2);
/// How long to wait for the server's `welcome`.
pub const WELCOME_TIMEOUT: Duration = Duration::from_secs(3);
/// How long a connection attempt may take.
pub const CONNECT_TIMEOUT: Duration = Duration::from_secs(5);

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
    pub sink: crate::bridge::controller::sink::SinkStats,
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
    let runner = SinkRunner::spawn(
        sink,
        RunnerConfig {
            write_timeout: config.watchdog,
            jitter_frames: config.jitter_frames,
            priority: config.sink_priority,
            spin: config.sink_spin,
        },
    )?;
    let mut core = ClientCore::new(config.limits, config.watchdog, Instant::now());
    runner.submit(core.startup(Instant::now()));
    event(
        "start",
        json!({"rig": config.rig, "sink": runner.kind(), "url": config.url,
               "watchdog_ms": config.watchdog.as_millis() as u64,
               "jitter_frames": config.jitter_frames, "sink_priority": config.sink_priority,
               "sink_spin_us": config.sink_spin.as_micros() as u64,
               "limits": config.limits.raw()}),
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
    let tls = config
        .tls
        .clone()
        .map_or(tokio_tungstenite::Connector::Plain, |c| {
            tokio_tungstenite::Connector::Rustls(c)
        });
    // TCP_NODELAY: heartbeats must not wait for Nagle's algorithm.
    match tokio_tungstenite::connect_async_tls_with_config(req, None, true, Some(tls)).await {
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
            // Starts the sink's write timing afresh for a new execution;
            // reports it (the writes so far: the buffer's last frames are
            // still to come) when one ends.
            let writes = runner.take_write_timing();
            let mut fields = json!({"id": n.id, "state": n.state, "reason": n.reason});
            if let Some(r) = receipt {
                fields["frames"] =
                    json!({"applied": r.applied, "dropped": r.dropped, "limited": r.limited});
                fields["arrival"] = json!(r.timing());
                fields["sink_writes"] = json!(writes);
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

    fn ms(n: u64) -> Duration {
        Duration::from_millis(n)
    }

    #[test]
    fn backoff_doubles_to_the_cap_and_resets() {
        let mut b = Backoff::new(ms(100), ms(500));
        let d: Vec<_> = (0..5).map(|_| b.next_delay()).collect();
        assert_eq!(d, [ms(100), ms(200), ms(400), ms(500), ms(500)]);
        b.reset();
        assert_eq!(b.next_delay(), ms(100));
    }
}
