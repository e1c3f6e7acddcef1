//! HTTP and WebSocket endpoints of the motor bridge (all authenticated with
//! `Authorization: Bearer TOKEN`; without a configured token every one of
//! them answers 503 `bridge_disabled`):
//!
//! - `GET /v1/bridge?rig=ID` — the controller PC's WebSocket;
//! - `GET /v1/bridge/status` — connected rigs and the e-stop latch;
//! - `POST /v1/bridge/estop`, `POST /v1/bridge/estop/reset`;
//! - `POST /v1/executions`, `GET /v1/executions`, `GET /v1/executions/{id}`,
//!   `GET /v1/executions/{id}/frames`, `POST /v1/executions/{id}/stop`.
//!
//! The server's session loop owns each WebSocket: it feeds a
//! [`SessionCore`] with client messages, execution ticks (a tokio interval
//! at `rate_hz`, `MissedTickBehavior::Skip`: a late tick sends the set-point
//! of its own time, never a backlog), heartbeats and hub commands, and
//! sends what it returns; a reader task receives and timestamps the
//! client's messages, so that a send held up by a slow client never looks
//! like the client's silence. Sessions are tracked by the hub's `TaskTracker`
//! and end with a Close frame at shutdown (axum's graceful shutdown does not
//! wait for upgraded connections, axum#3003).

use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Duration;

use axum::Json;
use axum::extract::ws::{
    CloseFrame, Message, WebSocket, WebSocketUpgrade, rejection::WebSocketUpgradeRejection,
};
use axum::extract::{Path, RawQuery, State};
use axum::http::{HeaderMap, StatusCode, header};
use axum::response::{IntoResponse, Response};
use futures_util::{SinkExt, StreamExt};
use musculoplan_api::bridge::{
    BridgeStatus, ClientMessage, EstopResponse, ExecutionList, ExecutionRequest, ExecutionStatus,
    Frame, ServerMessage,
};
use musculoplan_api::{ErrorBody, ErrorDetail};
use std::collections::BTreeMap;
use tokio::sync::mpsc;
use tokio::time::{Instant, MissedTickBehavior};
use utoipa::openapi::example::ExampleBuilder;
use utoipa::openapi::response::{Response as DocResponse, ResponseBuilder};
use utoipa::openapi::{ContentBuilder, Ref, RefOr};
use utoipa::{IntoResponses, ToSchema};
use utoipa_axum::router::OpenApiRouter;
use utoipa_axum::routes;

use super::AppState;
use super::error::ApiError;
use super::json::ApiJson;
use crate::bridge::hub::{Hub, HubError, Replies, Reservation, SessionCore};

/// Default and largest page of `GET /v1/executions`.
pub const LIST_DEFAULT: usize = 100;
/// Largest page of `GET /v1/executions`.
pub const LIST_MAX: usize = 1000;

/// An error of a bridge endpoint: the JSON error object.
#[derive(Debug)]
pub enum BridgeApiError {
    /// Refused by the bridge.
    Hub(HubError),
    /// Any other error of the service (body, planner, pool).
    Api(ApiError),
    /// A malformed request the hub never sees.
    Request {
        /// Status.
        status: StatusCode,
        /// Error code.
        code: &'static str,
        /// Field at fault.
        field: Option<&'static str>,
        /// Reason.
        message: String,
    },
}

impl BridgeApiError {
    fn new(
        status: StatusCode,
        code: &'static str,
        field: Option<&'static str>,
        message: impl Into<String>,
    ) -> Self {
        BridgeApiError::Request {
            status,
            code,
            field,
            message: message.into(),
        }
    }
}

impl From<HubError> for BridgeApiError {
    fn from(e: HubError) -> Self {
        BridgeApiError::Hub(e)
    }
}

impl From<ApiError> for BridgeApiError {
    fn from(e: ApiError) -> Self {
        BridgeApiError::Api(e)
    }
}

impl From<crate::error::Error> for BridgeApiError {
    fn from(e: crate::error::Error) -> Self {
        BridgeApiError::Api(ApiError(e))
    }
}

impl From<super::pool::PoolError> for BridgeApiError {
    fn from(e: super::pool::PoolError) -> Self {
        BridgeApiError::Api(e.into())
    }
}

fn body(code: &str, field: Option<&str>, message: String) -> Json<ErrorBody> {
    Json(ErrorBody {
        error: ErrorDetail {
            code: code.to_string(),
            field: field.map(str::to_string),
            message,
        },
    })
}

impl IntoResponse for BridgeApiError {
    fn into_response(self) -> Response {
        match self {
            BridgeApiError::Api(e) => e.into_response(),
            BridgeApiError::Request {
                status,
                code,
                field,
                message,
            } => (status, body(code, field, message)).into_response(),
            BridgeApiError::Hub(HubError::Journal(j)) => {
                ApiError::internal(format_args!("bridge journal: {j}")).into_response()
            }
            BridgeApiError::Hub(e) => {
                let status =
                    StatusCode::from_u16(e.status()).unwrap_or(StatusCode::INTERNAL_SERVER_ERROR);
                let mut r = (status, body(e.code(), e.field(), e.to_string())).into_response();
                if status == StatusCode::UNAUTHORIZED {
                    r.headers_mut().insert(
                        header::WWW_AUTHENTICATE,
                        header::HeaderValue::from_static("Bearer realm=\"musculoplan-bridge\""),
                    );
                }
                r
            }
        }
    }
}

/// The hub, if the bridge is configured, after checking the bearer token.
fn authorize<'a>(state: &'a AppState, headers: &HeaderMap) -> Result<&'a Hub, BridgeApiError> {
    let hub = state.bridge().ok_or(HubError::Disabled)?;
    hub.authorize(headers.get(header::AUTHORIZATION).map(|v| v.as_bytes()))?;
    Ok(hub)
}

fn query_param<'a>(query: &'a Option<String>, key: &str) -> Option<&'a str> {
    query
        .as_deref()?
        .split('&')
        .filter_map(|p| p.split_once('='))
        .find(|(k, _)| *k == key)
        .map(|(_, v)| v)
}

/// Adds error examples to the documented response of `status` (creating
/// it, or merging into one another group of errors already documents).
fn document(
    responses: &mut BTreeMap<String, RefOr<DocResponse>>,
    status: u16,
    description: &str,
    examples: &[(&str, Option<&str>, String)],
) {
    let key = status.to_string();
    let entry = responses.entry(key).or_insert_with(|| {
        ResponseBuilder::new()
            .description(description)
            .content(
                "application/json",
                ContentBuilder::new()
                    .schema(Some(Ref::from_schema_name(ErrorBody::name().as_ref())))
                    .build(),
            )
            .build()
            .into()
    });
    let RefOr::T(response) = entry else { return };
    if !response.description.contains(description) {
        response.description = format!("{}; {description}", response.description);
    }
    let Some(RefOr::T(content)) = response.content.get_mut("application/json") else {
        return;
    };
    if let Some(single) = content.example.take() {
        let name = single["error"]["code"]
            .as_str()
            .unwrap_or("example")
            .to_string();
        content.examples.insert(
            name,
            ExampleBuilder::new().value(Some(single)).build().into(),
        );
    }
    for (code, field, message) in examples {
        let mut detail = serde_json::json!({"code": code, "message": message});
        if let Some(f) = field {
            detail["field"] = serde_json::json!(f);
        }
        let value = serde_json::json!({ "error": detail });
        content.examples.insert(
            code.to_string(),
            ExampleBuilder::new().value(Some(value)).build().into(),
        );
    }
    if content.examples.len() == 1
        && let Some((_, RefOr::T(only))) = content.examples.pop_first()
    {
        content.example = only.value;
    }
}

fn hub_example(e: HubError) -> (u16, &'static str, Option<String>, String) {
    (
        e.status(),
        e.code(),
        e.field().map(str::to_string),
        e.to_string(),
    )
}

fn document_hub(
    responses: &mut BTreeMap<String, RefOr<DocResponse>>,
    description: &str,
    errors: Vec<HubError>,
) {
    for e in errors {
        let (status, code, field, message) = hub_example(e);
        document(
            responses,
            status,
            description,
            &[(code, field.as_deref(), message)],
        );
    }
}

fn auth_errors(r: &mut BTreeMap<String, RefOr<DocResponse>>) {
    document_hub(
        r,
        "Missing or wrong bearer token",
        vec![HubError::Unauthorized {
            reason: "invalid bridge token",
        }],
    );
    document_hub(
        r,
        "Bridge disabled: no token configured on the server",
        vec![HubError::Disabled],
    );
}

/// Errors of every authenticated bridge route.
pub struct AuthErrors;

impl IntoResponses for AuthErrors {
    fn responses() -> BTreeMap<String, RefOr<DocResponse>> {
        let mut r = BTreeMap::new();
        auth_errors(&mut r);
        r
    }
}

/// Errors of `GET /v1/executions`.
pub struct ListErrors;

impl IntoResponses for ListErrors {
    fn responses() -> BTreeMap<String, RefOr<DocResponse>> {
        let mut r = AuthErrors::responses();
        document(
            &mut r,
            422,
            "Invalid query",
            &[(
                "out_of_range",
                Some("limit"),
                format!("limit must be 1..{LIST_MAX}"),
            )],
        );
        r
    }
}

/// Errors of the WebSocket upgrade.
pub struct SocketErrors;

impl IntoResponses for SocketErrors {
    fn responses() -> BTreeMap<String, RefOr<DocResponse>> {
        let mut r = AuthErrors::responses();
        document(
            &mut r,
            400,
            "Missing or invalid rig id",
            &[(
                "invalid_rig",
                Some("rig"),
                "\"lab arm\" is not 1–64 of A–Z a–z 0–9 . _ -".into(),
            )],
        );
        document(
            &mut r,
            426,
            "Not a WebSocket upgrade",
            &[(
                "upgrade_required",
                None,
                "not a WebSocket upgrade: Connection header did not include 'upgrade'".into(),
            )],
        );
        document_hub(
            &mut r,
            "The rig already has a controller connected",
            vec![HubError::RigConnected {
                rig: "lab-arm-1".into(),
            }],
        );
        document_hub(
            &mut r,
            "Every rig slot of the server is taken",
            vec![HubError::TooManyRigs {
                max: crate::bridge::hub::MAX_RIGS,
            }],
        );
        r
    }
}

/// Errors of routes naming one execution.
pub struct LookupErrors;

impl IntoResponses for LookupErrors {
    fn responses() -> BTreeMap<String, RefOr<DocResponse>> {
        let mut r = AuthErrors::responses();
        // axum's `Path<u64>` rejection (a JSON body via `json_errors`).
        document(
            &mut r,
            400,
            "The execution id is not an integer in 0..2⁶⁴",
            &[(
                "bad_request",
                None,
                "the request line or a path parameter is malformed".into(),
            )],
        );
        document_hub(
            &mut r,
            "No such execution",
            vec![HubError::NotFound { id: 42 }],
        );
        r
    }
}

/// Errors of `POST /v1/executions`: the JSON body's and the planner's (a
/// `plan` is planned first, on the worker pool), and the bridge's.
pub struct ExecutionErrors;

impl IntoResponses for ExecutionErrors {
    fn responses() -> BTreeMap<String, RefOr<DocResponse>> {
        let mut r = super::openapi::JsonBodyErrors::responses();
        auth_errors(&mut r);
        document_hub(
            &mut r,
            "Rig not connected, busy, or e-stop latched",
            vec![
                HubError::RigNotConnected {
                    rig: "lab-arm-1".into(),
                },
                HubError::RigBusy {
                    rig: "lab-arm-1".into(),
                    execution: Some(7),
                },
                HubError::Estopped,
            ],
        );
        document_hub(
            &mut r,
            "Target outside the rig's limits (refused, never clamped), or an invalid rate or duration",
            vec![HubError::Invalid {
                field: "tension".into(),
                message: crate::bridge::safety::LimitError::OutOfRange {
                    what: "target",
                    muscle: 2,
                    value: 604.3,
                    v_min: 0.0,
                    v_max: 500.0,
                }
                .to_string(),
            }],
        );
        r
    }
}

/// The WebSocket messages and the rig's frame, which no route body
/// references, documented as components.
#[derive(utoipa::OpenApi)]
#[openapi(components(schemas(
    musculoplan_api::bridge::ClientMessage,
    musculoplan_api::bridge::ServerMessage,
    musculoplan_api::bridge::SinkFrame
)))]
struct BridgeDoc;

/// Every bridge route with its documentation.
pub fn routes() -> OpenApiRouter<AppState> {
    OpenApiRouter::with_openapi(<BridgeDoc as utoipa::OpenApi>::openapi())
        .routes(routes!(bridge_socket))
        .routes(routes!(bridge_status))
        .routes(routes!(estop))
        .routes(routes!(estop_reset))
        .routes(routes!(create_execution, list_executions))
        .routes(routes!(get_execution))
        .routes(routes!(execution_frames))
        .routes(routes!(stop_execution))
}

/// The controller PC's WebSocket (one per rig).
///
/// Upgrade with `Authorization: Bearer TOKEN`. Protocol (JSON text messages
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
    State(state): State<AppState>,
    headers: HeaderMap,
    RawQuery(query): RawQuery,
    ws: Result<WebSocketUpgrade, WebSocketUpgradeRejection>,
) -> Result<Response, BridgeApiError> {
    let hub = authorize(&state, &headers)?;
    let rig = query_param(&query, "rig").ok_or_else(|| {
        BridgeApiError::new(
            StatusCode::BAD_REQUEST,
            "invalid_rig",
            Some("rig"),
            "query parameter ?rig=ID is required",
        )
    })?;
    let ws = ws.map_err(|r| {
        BridgeApiError::new(
            StatusCode::UPGRADE_REQUIRED,
            "upgrade_required",
            None,
            format!("not a WebSocket upgrade: {r}"),
        )
    })?;
    let reservation = hub.reserve(rig).map_err(|e| match e {
        HubError::Invalid { message, .. } => {
            BridgeApiError::new(StatusCode::BAD_REQUEST, "invalid_rig", Some("rig"), message)
        }
        other => other.into(),
    })?;
    let hub = hub.clone();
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
                t.set_missed_tick_behavior(MissedTickBehavior::Skip);
                ticker = Some(t);
            }
            (None, true) => ticker = None,
            _ => {}
        }
    }
}

/// Connected rigs (limits, set-point, link state, telemetry) and the e-stop latch.
#[utoipa::path(
    get,
    path = "/v1/bridge/status",
    tag = "bridge",
    responses(
        (status = 200, description = "Bridge state", body = BridgeStatus),
        AuthErrors,
    ),
    security(("bridge_token" = []))
)]
pub async fn bridge_status(
    State(state): State<AppState>,
    headers: HeaderMap,
) -> Result<Json<BridgeStatus>, BridgeApiError> {
    let hub = authorize(&state, &headers)?;
    Ok(Json(hub.status()))
}

/// Emergency stop: every connected rig drops to its safe set-point at once
/// (no ramp), every running execution is aborted, and the latch refuses new
/// executions until `POST /v1/bridge/estop/reset`.
#[utoipa::path(
    post,
    path = "/v1/bridge/estop",
    tag = "bridge",
    responses(
        (status = 200, description = "E-stop sent", body = EstopResponse),
        AuthErrors,
    ),
    security(("bridge_token" = []))
)]
pub async fn estop(
    State(state): State<AppState>,
    headers: HeaderMap,
) -> Result<Json<EstopResponse>, BridgeApiError> {
    let hub = authorize(&state, &headers)?;
    Ok(Json(hub.estop("POST /v1/bridge/estop")))
}

/// Releases the e-stop latch (rigs stay at their safe set-points).
#[utoipa::path(
    post,
    path = "/v1/bridge/estop/reset",
    tag = "bridge",
    responses(
        (status = 200, description = "Latch released", body = BridgeStatus),
        AuthErrors,
    ),
    security(("bridge_token" = []))
)]
pub async fn estop_reset(
    State(state): State<AppState>,
    headers: HeaderMap,
) -> Result<Json<BridgeStatus>, BridgeApiError> {
    let hub = authorize(&state, &headers)?;
    hub.reset_estop();
    Ok(Json(hub.status()))
}

/// Run a tension command on a rig: ramp from the rig's current set-point,
/// hold, release to its safe set-point, streamed at `rate_hz`.
///
/// Give `tension` (a plan response's) or `plan` (a plan request, planned
/// first). A target outside the rig's limits is refused (422), not clamped.
#[utoipa::path(
    post,
    path = "/v1/executions",
    tag = "bridge",
    request_body = ExecutionRequest,
    responses(
        (status = 201, description = "Accepted; streaming starts at once", body = ExecutionStatus),
        ExecutionErrors,
    ),
    security(("bridge_token" = []))
)]
pub async fn create_execution(
    State(state): State<AppState>,
    headers: HeaderMap,
    ApiJson(req): ApiJson<ExecutionRequest>,
) -> Result<Response, BridgeApiError> {
    let hub = authorize(&state, &headers)?;
    let target = match (&req.tension, &req.plan) {
        (Some(t), None) => *t,
        (None, Some(plan)) => {
            let plan = plan.clone();
            let resp = state
                .pool()
                .run(1, move || crate::planner::plan(&plan))
                .await?
                .map_err(|mut e| {
                    e.field = Some(match e.field.take() {
                        Some(f) => format!("plan.{f}"),
                        None => "plan".into(),
                    });
                    e
                })?;
            resp.tension
        }
        _ => {
            return Err(BridgeApiError::new(
                StatusCode::UNPROCESSABLE_ENTITY,
                "invalid_request",
                Some("tension"),
                "give exactly one of `tension` and `plan`",
            ));
        }
    };
    // The journal keeps the request as accepted, defaults filled in.
    let raw = serde_json::to_string(&req).unwrap_or_default();
    let status = hub.start(&req, target, raw).await?;
    let location = format!("/v1/executions/{}", status.id);
    Ok((
        StatusCode::CREATED,
        [(header::LOCATION, location)],
        Json(status),
    )
        .into_response())
}

/// Executions, newest first, from the journal (`?rig=ID`, `?limit=N` ≤ 1000).
#[utoipa::path(
    get,
    path = "/v1/executions",
    tag = "bridge",
    params(
        ("rig" = Option<String>, Query, description = "Only this rig"),
        ("limit" = Option<usize>, Query, description = "At most this many (default 100, max 1000)"),
    ),
    responses(
        (status = 200, description = "Executions", body = ExecutionList),
        ListErrors,
    ),
    security(("bridge_token" = []))
)]
pub async fn list_executions(
    State(state): State<AppState>,
    headers: HeaderMap,
    RawQuery(query): RawQuery,
) -> Result<Json<ExecutionList>, BridgeApiError> {
    let hub = authorize(&state, &headers)?;
    let limit = match query_param(&query, "limit") {
        None => LIST_DEFAULT,
        Some(l) => l
            .parse::<usize>()
            .ok()
            .filter(|&l| (1..=LIST_MAX).contains(&l))
            .ok_or_else(|| {
                BridgeApiError::new(
                    StatusCode::UNPROCESSABLE_ENTITY,
                    "out_of_range",
                    Some("limit"),
                    format!("limit must be 1..{LIST_MAX}"),
                )
            })?,
    };
    let rig = query_param(&query, "rig").map(str::to_string);
    Ok(Json(ExecutionList {
        executions: hub.list(rig, limit).await?,
    }))
}

/// One execution: state, frames sent, timing, reason.
#[utoipa::path(
    get,
    path = "/v1/executions/{id}",
    tag = "bridge",
    params(("id" = u64, Path, description = "Execution id")),
    responses(
        (status = 200, description = "The execution", body = ExecutionStatus),
        LookupErrors,
    ),
    security(("bridge_token" = []))
)]
pub async fn get_execution(
    State(state): State<AppState>,
    headers: HeaderMap,
    Path(id): Path<u64>,
) -> Result<Json<ExecutionStatus>, BridgeApiError> {
    let hub = authorize(&state, &headers)?;
    Ok(Json(hub.get(id).await?))
}

/// Every frame the server sent for an execution, from the journal (what
/// the motors were told, before the controller PC's own limits).
#[utoipa::path(
    get,
    path = "/v1/executions/{id}/frames",
    tag = "bridge",
    params(("id" = u64, Path, description = "Execution id")),
    responses(
        (status = 200, description = "Frames in order", body = Vec<Frame>),
        LookupErrors,
    ),
    security(("bridge_token" = []))
)]
pub async fn execution_frames(
    State(state): State<AppState>,
    headers: HeaderMap,
    Path(id): Path<u64>,
) -> Result<Json<Vec<Frame>>, BridgeApiError> {
    let hub = authorize(&state, &headers)?;
    hub.get(id).await?;
    hub.journal().flush().await.map_err(HubError::from)?;
    Ok(Json(
        hub.journal().frames_of(id).await.map_err(HubError::from)?,
    ))
}

/// Stop an execution: release smoothly from where it is to the safe
/// set-point (state `stopped` once released).
#[utoipa::path(
    post,
    path = "/v1/executions/{id}/stop",
    tag = "bridge",
    params(("id" = u64, Path, description = "Execution id")),
    responses(
        (status = 202, description = "Stop requested (or already ended)", body = ExecutionStatus),
        LookupErrors,
    ),
    security(("bridge_token" = []))
)]
pub async fn stop_execution(
    State(state): State<AppState>,
    headers: HeaderMap,
    Path(id): Path<u64>,
) -> Result<(StatusCode, Json<ExecutionStatus>), BridgeApiError> {
    let hub = authorize(&state, &headers)?;
    Ok((StatusCode::ACCEPTED, Json(hub.stop(id).await?)))
}
