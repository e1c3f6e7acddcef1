//! The controller PC's WebSocket, `GET /v1/bridge?rig=ID`: the upgrade
//! (the rig's own credential, one session per rig) and the server's session loop that owns the
//! connection.
//!
//! The loop feeds a [`SessionCore`] with client messages, execution ticks
//! (a tokio interval at `rate_hz`, `MissedTickBehavior::Burst`: after a
//! stall the ticks it delayed are served at once, each with the set-point
//! of its own time, up to [`CATCH_UP`](crate::bridge::server::hub::CATCH_UP) late), heartbeats and
//! hub commands, and sends what it returns; a reader task receives and
//! timestamps the client's messages, so that a send held up by a slow
//! client never looks like the client's silence. Sessions are tracked by
//! the hub's `TaskTracker` and end with a Close frame at shutdown (axum's
//! graceful shutdown does not wait for upgraded connections, axum#3003).

use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Duration;

use axum::extract::ws::{
    CloseFrame, Message, WebSocket, WebSocketUpgrade, rejection::WebSocketUpgradeRejection,
};
use axum::response::{IntoResponse, Response};
use futures_util::{SinkExt, StreamExt};
use musculoplan_api::bridge::{ClientMessage, ServerMessage};
use tokio::sync::mpsc;
use tokio::time::{Instant, MissedTickBehavior};

use super::auth::Authenticated;
use super::query::{BridgeParams, BridgeQuery};
use crate::bridge::server::hub::{Hub, HubError, Replies, Reservation, SessionCore};
use crate::error::{Error, ErrorCode};
use crate::http::error::ApiError;
use crate::http::error_catalogue::SocketErrors;

/// The query of the WebSocket upgrade.
#[derive(Debug, serde::Deserialize)]
pub struct SocketQuery {
    /// Rig id.
    rig: Option<String>,
}

impl BridgeParams for SocketQuery {
    fn rejection(detail: &str) -> Error {
        rig_error(detail)
    }
}

/// A missing or invalid rig id.
pub(crate) fn rig_error(message: impl Into<String>) -> Error {
    Error::field(ErrorCode::InvalidRig, "rig", message)
}

/// A request to the socket route that is not a WebSocket upgrade.
pub(crate) fn missing_upgrade(detail: impl std::fmt::Display) -> Error {
    Error {
        code: ErrorCode::UpgradeRequired,
        field: None,
        message: format!("not a WebSocket upgrade: {detail}"),
    }
}

/// The controller PC's WebSocket (one per rig).
///
/// Upgrade with `Authorization: Bearer TOKEN`, the rig's own credential
/// (an operator's, or another rig's, is 403). Protocol (JSON text messages
/// tagged by `type`, `musculoplan_api::bridge`): the client sends `hello`
/// (protocol 1, its limits `{v_min[6], v_max[6], slew, safe[6]}`, current
/// set-point, watchdog), the server answers `welcome` (session, heartbeat
/// interval, timeout, effective limits); then both send `heartbeat` every
/// `heartbeat_ms`. While an execution runs the server streams frames
/// `{"type":"frame","seq":N,"t":s,"tension":[6 × N],"phase":"ramp"|"hold"|"release"|"safe"}`
/// at its `rate_hz`, `seq` +1 per frame within the session, every tension
/// within the rig's limits and slew-limited; `execution` messages announce
/// starts and ends, `estop` means "safe set-point now". A client silent for
/// `timeout_ms` is disconnected and its execution aborted.
#[utoipa::path(
    get,
    path = "/v1/bridge",
    tag = "bridge",
    params(("rig" = String, Query, description = "Rig id: 1–64 of A–Z a–z 0–9 . _ -")),
    responses(
        (status = 101, description = "WebSocket upgrade"),
        SocketErrors,
    ),
    security(("bridge_token" = []))
)]
pub async fn bridge_socket(
    Authenticated { hub, credential }: Authenticated,
    BridgeQuery(query): BridgeQuery<SocketQuery>,
    ws: Result<WebSocketUpgrade, WebSocketUpgradeRejection>,
) -> Result<Response, ApiError> {
    let rig = query
        .rig
        .ok_or_else(|| rig_error("query parameter ?rig=ID is required"))?;
    let ws = ws.map_err(missing_upgrade)?;
    let reservation = hub.reserve(&rig, &credential).map_err(|e| match e {
        // A rig id the hub cannot take is a malformed request line.
        HubError::Invalid { message, .. } => ApiError(rig_error(message)),
        other => other.into(),
    })?;
    let tracker = hub.tracker().clone();
    Ok(ws
        .max_message_size(64 * 1024)
        .on_upgrade(move |socket| tracker.track_future(session(socket, hub, reservation)))
        .into_response())
}

type WsTx = futures_util::stream::SplitSink<WebSocket, Message>;

async fn send(tx: &mut WsTx, m: &ServerMessage, timeout: Duration) -> Result<(), String> {
    let text = serde_json::to_string(m).map_err(|e| e.to_string())?;
    match tokio::time::timeout(timeout, tx.send(Message::Text(text.into()))).await {
        Ok(Ok(())) => Ok(()),
        Ok(Err(e)) => Err(format!("send failed: {e}")),
        Err(_) => Err(format!(
            "send blocked for more than {} ms",
            timeout.as_millis()
        )),
    }
}

async fn close(tx: &mut WsTx, code: u16, reason: &str, timeout: Duration) {
    let frame = CloseFrame {
        code,
        reason: reason.chars().take(120).collect::<String>().into(),
    };
    let _ = tokio::time::timeout(timeout, tx.send(Message::Close(Some(frame)))).await;
}

/// Sends replies; `Err` ends the session.
async fn deliver(
    tx: &mut WsTx,
    core: &mut SessionCore,
    r: Replies,
    timeout: Duration,
) -> Result<(), ()> {
    for m in &r.messages {
        if let Err(reason) = send(tx, m, timeout).await {
            tracing::warn!(rig = core.rig(), "{reason}");
            core.on_disconnect(&reason);
            return Err(());
        }
    }
    if let Some(reason) = r.close {
        close(tx, 1000, &reason, timeout).await;
        core.on_disconnect(&reason);
        return Err(());
    }
    Ok(())
}

/// What the reader task forwards to the session loop.
enum Incoming {
    Text(String, Instant),
    Gone(String),
}

/// Aborts the reader task when the session ends.
struct AbortOnDrop(tokio::task::JoinHandle<()>);

impl Drop for AbortOnDrop {
    fn drop(&mut self) {
        self.0.abort();
    }
}

/// Reads the client's messages in its own task and timestamps every
/// arrival in `heard` (ns since `base`): a session loop held up by a
/// slow send must not mistake its own delay for the client's silence.
fn spawn_reader(
    mut rx: futures_util::stream::SplitStream<WebSocket>,
    heard: Arc<AtomicU64>,
    base: Instant,
) -> (mpsc::Receiver<Incoming>, AbortOnDrop) {
    let (tx, incoming) = mpsc::channel(64);
    let task = tokio::spawn(async move {
        let gone = loop {
            let msg = rx.next().await;
            let now = Instant::now();
            heard.store(
                now.saturating_duration_since(base).as_nanos() as u64,
                Ordering::Relaxed,
            );
            match msg {
                Some(Ok(Message::Text(t))) => {
                    if tx.send(Incoming::Text(t.to_string(), now)).await.is_err() {
                        return;
                    }
                }
                Some(Ok(Message::Close(c))) => {
                    break format!(
                        "closed by client {}",
                        c.map(|c| c.reason.to_string()).unwrap_or_default()
                    );
                }
                Some(Ok(_)) => {}
                Some(Err(e)) => break e.to_string(),
                None => break "connection lost".to_string(),
            }
        };
        let _ = tx.send(Incoming::Gone(gone)).await;
    });
    (incoming, AbortOnDrop(task))
}

async fn next_tick(ticker: &mut Option<tokio::time::Interval>) -> Instant {
    match ticker {
        Some(t) => t.tick().await,
        None => std::future::pending().await,
    }
}

async fn wait_hello(socket: &mut WebSocket) -> Result<musculoplan_api::bridge::Hello, String> {
    while let Some(msg) = socket.recv().await {
        match msg.map_err(|e| e.to_string())? {
            Message::Text(t) => {
                return match serde_json::from_str::<ClientMessage>(t.as_str()) {
                    Ok(ClientMessage::Hello(h)) => Ok(h),
                    Ok(_) => Err("the first message must be hello".into()),
                    Err(e) => Err(format!("invalid hello: {e}")),
                };
            }
            Message::Close(_) => return Err("closed before hello".into()),
            _ => {}
        }
    }
    Err("closed before hello".into())
}

async fn session(mut socket: WebSocket, hub: Hub, reservation: Reservation) {
    let config = hub.config().clone();
    let send_timeout = config.timeout;
    let hello = tokio::select! {
        h = tokio::time::timeout(config.hello_timeout, wait_hello(&mut socket)) => match h {
            Ok(h) => h,
            Err(_) => Err(format!("no hello within {} ms", config.hello_timeout.as_millis())),
        },
        _ = hub.cancelled() => Err("server shutting down".into()),
    };
    let activated = hello.and_then(|h| reservation.activate(&h));
    let (mut core, mut commands, welcome) = match activated {
        Ok(x) => x,
        Err(reason) => {
            tracing::warn!("bridge connection refused: {reason}");
            let frame = CloseFrame {
                code: 1008,
                reason: reason.chars().take(120).collect::<String>().into(),
            };
            let _ =
                tokio::time::timeout(send_timeout, socket.send(Message::Close(Some(frame)))).await;
            return;
        }
    };
    tracing::info!(rig = core.rig(), session = welcome.session, "rig connected");
    let (mut tx, rx) = socket.split();
    if send(&mut tx, &ServerMessage::Welcome(welcome), send_timeout)
        .await
        .is_err()
    {
        core.on_disconnect("welcome not delivered");
        return;
    }
    let base = Instant::now();
    let heard = Arc::new(AtomicU64::new(0));
    let (mut incoming, _reader) = spawn_reader(rx, heard.clone(), base);
    let mut heartbeat = tokio::time::interval(config.heartbeat);
    heartbeat.set_missed_tick_behavior(MissedTickBehavior::Delay);
    let mut ticker: Option<tokio::time::Interval> = None;
    loop {
        let replies = tokio::select! {
            biased;
            _ = hub.cancelled() => {
                let r = core.on_shutdown();
                let _ = deliver(&mut tx, &mut core, Replies { close: None, ..r }, send_timeout).await;
                close(&mut tx, 1001, "server shutting down", send_timeout).await;
                core.on_disconnect("server shutting down");
                return;
            }
            cmd = commands.recv() => match cmd {
                Some(cmd) => core.on_command(cmd, Instant::now()),
                None => {
                    core.on_disconnect("hub dropped the session");
                    return;
                }
            },
            // Heartbeats (10 Hz) and client messages before the stream, so
            // that a busy stream cannot starve them.
            _ = heartbeat.tick() => {
                core.on_client_activity(base + Duration::from_nanos(heard.load(Ordering::Relaxed)));
                core.on_heartbeat_due(Instant::now())
            }
            msg = incoming.recv() => match msg {
                Some(Incoming::Text(t, at)) => core.on_client_text(&t, at),
                Some(Incoming::Gone(why)) => {
                    core.on_disconnect(&why);
                    return;
                }
                None => {
                    core.on_disconnect("reader stopped");
                    return;
                }
            },
            deadline = next_tick(&mut ticker) => core.on_tick(deadline, Instant::now()),
        };
        if deliver(&mut tx, &mut core, replies, send_timeout)
            .await
            .is_err()
        {
            return;
        }
        // Start or stop the execution clock.
        match (core.tick_period(), ticker.is_some()) {
            (Some(period), false) => {
                let mut t = tokio::time::interval_at(Instant::now(), period);
                t.set_missed_tick_behavior(MissedTickBehavior::Burst);
                ticker = Some(t);
            }
            (None, true) => ticker = None,
            _ => {}
        }
    }
}
