//! The HTTP service: the v1 wire contract (docs/model.md §17) over axum.
//!
//! One module per resource ([`plan`], [`batch`], [`potential`],
//! [`robustness`], [`calibrate`], [`scenarios`], [`health`], [`metrics`],
//! the motor [`bridge`]), plus the plumbing every route
//! shares:
//! - [`error`]: the one place that maps an [`ErrorCode`](crate::error::ErrorCode)
//!   to an HTTP status, and the catch-all that turns any non-JSON error
//!   response (axum's 404/405, tower-http's 408/413) into the error object;
//! - [`json`]: the request-body extractor (415 / 413 / 400 / 422 with the
//!   field path, never axum's plain-text rejections);
//! - [`pool`]: the bounded blocking worker pool — CPU work never runs on the
//!   async runtime; a full queue answers 503 with `Retry-After`, a slow
//!   computation 504;
//! - [`openapi`]: the OpenAPI 3.1 document (`/openapi.json`, committed as
//!   `openapi.yaml`) and the embedded Swagger UI at `/docs`;
//! - [`error_catalogue`]: every route's documented errors, built from the
//!   errors the routes really return;
//! - [`tls`]: the TLS listener of `--tls-cert/--tls-key` (HTTPS, `wss://`).

pub mod batch;
pub mod bridge;
pub mod calibrate;
pub mod error;
pub mod error_catalogue;
pub mod health;
pub mod json;
pub mod metrics;
pub mod openapi;
pub mod plan;
pub mod plot;
pub mod pool;
pub mod potential;
pub mod robustness;
pub mod scenarios;
pub mod tls;
pub mod ui;

use std::future::Future;
use std::net::SocketAddr;
use std::num::NonZeroUsize;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

use axum::Router;
use axum::extract::DefaultBodyLimit;
use axum::http::{HeaderName, Method, Request, StatusCode};
use tokio::net::TcpListener;
use tower::ServiceBuilder;
use tower_http::catch_panic::CatchPanicLayer;
use tower_http::compression::{CompressionLayer, CompressionLevel};
use tower_http::cors::{Any, CorsLayer};
use tower_http::limit::RequestBodyLimitLayer;
use tower_http::request_id::{MakeRequestUuid, PropagateRequestIdLayer, SetRequestIdLayer};
use tower_http::timeout::TimeoutLayer;
use tower_http::trace::{DefaultOnFailure, DefaultOnResponse, TraceLayer};
use tracing::Level;

pub use pool::{Pool, PoolError, PoolStats};

/// Header carrying the request id (set when absent, echoed in the response).
pub const REQUEST_ID: HeaderName = HeaderName::from_static("x-request-id");

/// Time a client gets, beyond the compute limit, to send its body and read
/// the answer before the connection-level timeout (408) fires. The compute
/// limit itself answers 504 from the pool.
const TRANSFER_SLACK: Duration = Duration::from_secs(10);

/// Log output format.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, clap::ValueEnum)]
pub enum LogFormat {
    /// Human-readable lines.
    #[default]
    Text,
    /// One JSON object per line (for log shippers).
    Json,
}

/// `musculoplan serve`: flags, each with an environment fallback.
#[derive(Debug, Clone, clap::Args)]
pub struct ServeArgs {
    /// Address to listen on.
    #[arg(long, env = "MUSCULOPLAN_LISTEN", default_value = "127.0.0.1:8080")]
    pub listen: SocketAddr,
    /// Compute workers (concurrent plans); default: the number of cores + 1.
    #[arg(long, env = "MUSCULOPLAN_WORKERS")]
    pub workers: Option<NonZeroUsize>,
    /// Requests that may wait for a worker before the server answers 503.
    #[arg(long, env = "MUSCULOPLAN_QUEUE", default_value_t = Config::DEFAULT_QUEUE)]
    pub queue: usize,
    /// Compute time limit per request, queueing included (504 beyond it), in ms.
    #[arg(long = "timeout-ms", env = "MUSCULOPLAN_TIMEOUT_MS", default_value_t = 30_000,
          value_parser = clap::value_parser!(u64).range(1..))]
    pub timeout_ms: u64,
    /// Largest accepted request body (413 beyond it), in bytes.
    #[arg(long, env = "MUSCULOPLAN_BODY_LIMIT", default_value_t = Config::DEFAULT_BODY_LIMIT)]
    pub body_limit: usize,
    /// Log format (the filter is `RUST_LOG`, default `info`).
    #[arg(long, env = "MUSCULOPLAN_LOG_FORMAT", value_enum, default_value_t = LogFormat::Text)]
    pub log_format: LogFormat,
    /// The motor bridge's shared bearer token, one credential with every
    /// role: read from `MUSCULOPLAN_BRIDGE_TOKEN` only (≥ 16 bytes), never
    /// a flag, so that it does not show in `ps`.
    #[arg(skip = shared_token_from_env())]
    pub bridge_token: Option<crate::bridge::token::Token>,
    /// Operator and rig credentials of the motor bridge (TOML, token hashes
    /// only; docs/bridge.md); re-read on SIGHUP. With neither this nor
    /// MUSCULOPLAN_BRIDGE_TOKEN the bridge endpoints answer 503 (disabled,
    /// never open).
    #[arg(long, env = "MUSCULOPLAN_BRIDGE_CREDENTIALS")]
    pub credentials: Option<std::path::PathBuf>,
    /// Most rig sessions one bridge credential may hold at once.
    #[arg(long, env = "MUSCULOPLAN_BRIDGE_SESSIONS_PER_CREDENTIAL",
          default_value_t = NonZeroUsize::new(crate::bridge::hub::MAX_SESSIONS_PER_CREDENTIAL)
              .unwrap_or(NonZeroUsize::MIN))]
    pub bridge_sessions_per_credential: NonZeroUsize,
    /// TLS certificate chain (PEM, leaf first): serve HTTPS and `wss://`.
    #[arg(long, env = "MUSCULOPLAN_TLS_CERT", requires = "tls_key")]
    pub tls_cert: Option<std::path::PathBuf>,
    /// TLS private key (PEM) of `--tls-cert`.
    #[arg(long, env = "MUSCULOPLAN_TLS_KEY", requires = "tls_cert")]
    pub tls_key: Option<std::path::PathBuf>,
    /// Execution journal (SQLite) of the motor bridge; default
    /// `$XDG_STATE_HOME/musculoplan/journal.sqlite3` (else
    /// `~/.local/state/musculoplan/journal.sqlite3`), never the working
    /// directory, so a server run from a checkout leaves nothing in it.
    #[arg(long, env = "MUSCULOPLAN_JOURNAL")]
    pub journal: Option<std::path::PathBuf>,
    /// Highest tension the bridge ever streams, whatever a rig declares, in N.
    #[arg(long, env = "MUSCULOPLAN_BRIDGE_MAX_TENSION", default_value_t = 1000.0)]
    pub bridge_max_tension: f64,
    /// Fastest slew the bridge ever streams, whatever a rig declares [N/s].
    #[arg(long, env = "MUSCULOPLAN_BRIDGE_MAX_SLEW", default_value_t = 5000.0)]
    pub bridge_max_slew: f64,
    /// Heartbeat interval of bridge sessions, both ways, in ms (10..=5000).
    #[arg(long, env = "MUSCULOPLAN_BRIDGE_HEARTBEAT_MS", default_value_t = 100)]
    pub bridge_heartbeat_ms: u64,
    /// Silence after which a controller PC is given up and its execution
    /// aborted, in ms (at least two heartbeats, at most 60000).
    #[arg(long, env = "MUSCULOPLAN_BRIDGE_SILENCE_MS", default_value_t = 500)]
    pub bridge_silence_ms: u64,
    /// Time a new bridge connection has to say hello, in ms (100..=60000).
    #[arg(long, env = "MUSCULOPLAN_BRIDGE_HELLO_MS", default_value_t = 2000)]
    pub bridge_hello_ms: u64,
    /// Journal retention by age: finished executions older than this are
    /// deleted (`30d`, `36h`; units s, m, h, d; at least 1 h; `off`).
    #[arg(long, env = "MUSCULOPLAN_JOURNAL_MAX_AGE", default_value = "30d",
          value_parser = crate::bridge::retention::parse_age)]
    pub journal_max_age: ::std::option::Option<Duration>,
    /// Journal retention by size: beyond this the oldest finished
    /// executions' frames are deleted (`1GiB`, `500MB`; at least 1 MiB; `off`).
    #[arg(long, env = "MUSCULOPLAN_JOURNAL_MAX_BYTES", default_value = "1GiB",
          value_parser = crate::bridge::retention::parse_bytes)]
    pub journal_max_bytes: ::std::option::Option<u64>,
}

/// `MUSCULOPLAN_BRIDGE_TOKEN`, if set and not empty.
fn shared_token_from_env() -> Option<crate::bridge::token::Token> {
    std::env::var("MUSCULOPLAN_BRIDGE_TOKEN")
        .ok()
        .filter(|t| !t.is_empty())
        .map(Into::into)
}

impl ServeArgs {
    /// The journal file: `--journal`, else the user's state directory
    /// (`$XDG_STATE_HOME`, else `$HOME/.local/state`) under `musculoplan/`.
    /// `None` when neither variable is set and no path was given.
    pub fn journal_path(&self) -> Option<std::path::PathBuf> {
        if let Some(p) = &self.journal {
            return Some(p.clone());
        }
        let state = std::env::var_os("XDG_STATE_HOME")
            .filter(|v| !v.is_empty())
            .map(std::path::PathBuf::from)
            .or_else(|| {
                std::env::var_os("HOME")
                    .filter(|v| !v.is_empty())
                    .map(|h| std::path::PathBuf::from(h).join(".local/state"))
            })?;
        Some(state.join("musculoplan").join("journal.sqlite3"))
    }

    /// The bridge's configuration, if a token or a credentials file is
    /// set (the file is read here); an error when the file is unusable or
    /// the journal has no place to go.
    pub fn bridge_config(&self) -> std::io::Result<Option<crate::bridge::hub::HubConfig>> {
        let token = self.bridge_token.clone().filter(|t| !t.expose().is_empty());
        let credentials = match &self.credentials {
            Some(path) => Some(
                bridge::reload::read(path)
                    .map_err(|e| std::io::Error::other(format!("motor bridge: {e}")))?,
            ),
            None => None,
        };
        if token.is_none() && credentials.is_none() {
            return Ok(None);
        }
        let journal = self.journal_path().ok_or_else(|| {
            std::io::Error::other(
                "motor bridge: no journal path (set --journal / MUSCULOPLAN_JOURNAL, or \
                 XDG_STATE_HOME or HOME for the default)",
            )
        })?;
        if let Some(dir) = journal.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir).map_err(|e| {
                std::io::Error::other(format!(
                    "motor bridge: journal directory {}: {e}",
                    dir.display()
                ))
            })?;
        }
        let mut config = crate::bridge::hub::HubConfig {
            token,
            credentials,
            max_sessions_per_credential: self.bridge_sessions_per_credential.get(),
            journal: crate::bridge::journal::JournalPath::File(journal),
            ..Default::default()
        };
        config.caps.v_max = [self.bridge_max_tension; 6];
        config.caps.slew = self.bridge_max_slew;
        config.heartbeat = Duration::from_millis(self.bridge_heartbeat_ms);
        config.timeout = Duration::from_millis(self.bridge_silence_ms);
        config.hello_timeout = Duration::from_millis(self.bridge_hello_ms);
        config.retention = crate::bridge::retention::Retention {
            max_age: self.journal_max_age,
            max_bytes: self.journal_max_bytes,
        };
        config
            .check_timing()
            .map_err(|e| std::io::Error::other(format!("motor bridge: {e}")))?;
        Ok(Some(config))
    }
}

/// Service limits, independent of how they were configured.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Config {
    /// Compute workers (≥ 1).
    pub workers: usize,
    /// Waiting slots behind the workers (0 = none: a busy pool answers 503).
    pub queue: usize,
    /// Compute limit per request, queueing included.
    pub compute_timeout: Duration,
    /// Largest request body, in bytes.
    pub body_limit: usize,
}

impl Config {
    /// Default queue length: enough for a lab's burst of scripted requests.
    pub const DEFAULT_QUEUE: usize = 64;
    /// Default body limit: a 64-request batch with custom arms fits easily.
    pub const DEFAULT_BODY_LIMIT: usize = 1 << 20;
}

impl Default for Config {
    fn default() -> Self {
        Config {
            workers: default_workers(),
            queue: Self::DEFAULT_QUEUE,
            compute_timeout: Duration::from_secs(30),
            body_limit: Self::DEFAULT_BODY_LIMIT,
        }
    }
}

impl From<&ServeArgs> for Config {
    fn from(args: &ServeArgs) -> Self {
        Config {
            workers: args.workers.map_or_else(default_workers, NonZeroUsize::get),
            queue: args.queue,
            compute_timeout: Duration::from_millis(args.timeout_ms),
            body_limit: args.body_limit,
        }
    }
}

/// One worker more than there are cores. A worker's permit is held from
/// the moment its job is handed to a blocking thread until the job ends, so
/// with `workers = cores` each hand-off (semaphore wake-up on the runtime,
/// then the blocking thread's wake-up) leaves a core idle: under the issue-8
/// load only 1.65 of 2 cores were busy (2,110 req/s). The extra worker keeps
/// a job ready to fill that gap (2,535 req/s, p99 19.2 → 16.2 ms;
/// docs/benchmarks.md), at the price of at most one job's worth of time
/// slicing.
fn default_workers() -> usize {
    std::thread::available_parallelism().map_or(1, NonZeroUsize::get) + 1
}

/// Shared state of every handler: cheap to clone.
#[derive(Clone)]
pub struct AppState {
    inner: Arc<StateInner>,
}

struct StateInner {
    config: Config,
    pool: Pool,
    draining: AtomicBool,
    bridge: Option<crate::bridge::hub::Hub>,
}

impl AppState {
    /// A fresh service state (its own worker pool) for `config`, with the
    /// motor bridge disabled.
    pub fn new(config: Config) -> Self {
        Self::with_bridge(config, None)
    }

    /// A fresh service state with a motor bridge (`None`: disabled).
    pub fn with_bridge(config: Config, bridge: Option<crate::bridge::hub::Hub>) -> Self {
        // Install the recorder first so the pool's gauges are recorded.
        metrics::handle();
        let pool = Pool::new(config.workers, config.queue, config.compute_timeout);
        AppState {
            inner: Arc::new(StateInner {
                config,
                pool,
                draining: AtomicBool::new(false),
                bridge,
            }),
        }
    }

    /// The motor bridge, if configured.
    pub fn bridge(&self) -> Option<&crate::bridge::hub::Hub> {
        self.inner.bridge.as_ref()
    }

    /// The limits in force.
    pub fn config(&self) -> &Config {
        &self.inner.config
    }

    /// The compute pool (tests occupy it to provoke 503/504 deterministically).
    pub fn pool(&self) -> &Pool {
        &self.inner.pool
    }

    /// Mark the service as shutting down: `/readyz` answers 503 from now on
    /// so that a load balancer stops sending work while in-flight requests finish.
    pub fn start_draining(&self) {
        self.inner.draining.store(true, Ordering::SeqCst);
    }

    /// Whether [`AppState::start_draining`] was called.
    pub fn is_draining(&self) -> bool {
        self.inner.draining.load(Ordering::SeqCst)
    }
}

/// The service: every route of [`openapi::routes`], the embedded docs, a
/// JSON 404 fallback, and the middleware stack of [`with_middleware`].
pub fn app(state: AppState) -> Router {
    let (api_routes, _) = openapi::routes().split_for_parts();
    // The document is served by `openapi::openapi_json` (documented like
    // every route); the UI, embedded in the binary, only points at it.
    let docs = utoipa_swagger_ui::SwaggerUi::new("/docs")
        .config(utoipa_swagger_ui::Config::from("/openapi.json"));
    let routes = api_routes
        .merge(docs)
        .merge(ui::routes())
        .fallback(error::not_found);
    with_middleware(routes, state.config()).with_state(state)
}

/// Wrap `routes` in the middleware every response passes through
/// (outermost first): request id → trace → metrics → CORS → gzip → JSON
/// errors → panic guard → transfer timeout → body limit.
pub fn with_middleware<S: Clone + Send + Sync + 'static>(
    routes: Router<S>,
    config: &Config,
) -> Router<S> {
    let limit = config.body_limit;
    let transfer_timeout = config.compute_timeout + TRANSFER_SLACK;
    let middleware = ServiceBuilder::new()
        .layer(SetRequestIdLayer::new(REQUEST_ID, MakeRequestUuid))
        .layer(
            TraceLayer::new_for_http()
                .make_span_with(|req: &Request<_>| {
                    let id = req
                        .headers()
                        .get(REQUEST_ID)
                        .and_then(|v| v.to_str().ok())
                        .unwrap_or("-");
                    tracing::info_span!("request", method = %req.method(), uri = %req.uri(), request_id = %id)
                })
                .on_response(DefaultOnResponse::new().level(Level::INFO))
                // A 503 (pool full) or 504 is expected under load, not a
                // fault: WARN. Real faults log their own ERROR line
                // (`ApiError::internal`, the panic handler).
                .on_failure(DefaultOnFailure::new().level(Level::WARN)),
        )
        .layer(PropagateRequestIdLayer::new(REQUEST_ID))
        .layer(axum::middleware::from_fn(metrics::track))
        .layer(
            CorsLayer::new()
                .allow_origin(Any)
                .allow_methods([Method::GET, Method::POST])
                .allow_headers(Any)
                .expose_headers([REQUEST_ID, axum::http::header::RETRY_AFTER]),
        )
        // Compression runs on the async runtime: the fastest level keeps it
        // cheap (a 5 s simulation, 448 kB of JSON: 159 kB in ~10 ms, against
        // 154 kB in ~120 ms at the default level).
        .layer(CompressionLayer::new().quality(CompressionLevel::Fastest))
        .layer(axum::middleware::from_fn_with_state(
            limit,
            error::json_errors,
        ))
        .layer(CatchPanicLayer::custom(error::panic_response))
        .layer(TimeoutLayer::with_status_code(
            StatusCode::REQUEST_TIMEOUT,
            transfer_timeout,
        ))
        .layer(RequestBodyLimitLayer::new(limit))
        .layer(DefaultBodyLimit::max(limit))
        .layer(axum::Extension(json::BodyLimit(limit)));
    routes.layer(middleware)
}

/// Run the service on `listener` until `shutdown` resolves, then stop
/// accepting, let in-flight requests finish, and return.
pub async fn run(
    listener: TcpListener,
    state: AppState,
    shutdown: impl Future<Output = ()> + Send + 'static,
) -> std::io::Result<()> {
    // Small responses and the bridge's set-point frames must not wait for
    // Nagle's algorithm (with delayed ACKs, tens of ms per frame).
    let listener = axum::serve::ListenerExt::tap_io(listener, |tcp| {
        if let Err(e) = tcp.set_nodelay(true) {
            tracing::debug!("TCP_NODELAY: {e}");
        }
    });
    serve_on(listener, state, shutdown).await
}

/// [`run`] over TLS with `config`: HTTPS, and `wss://` for the bridge.
pub async fn run_tls(
    listener: TcpListener,
    config: Arc<rustls::ServerConfig>,
    state: AppState,
    shutdown: impl Future<Output = ()> + Send + 'static,
) -> std::io::Result<()> {
    serve_on(tls::TlsListener::new(listener, config)?, state, shutdown).await
}

async fn serve_on<L>(
    listener: L,
    state: AppState,
    shutdown: impl Future<Output = ()> + Send + 'static,
) -> std::io::Result<()>
where
    L: axum::serve::Listener,
    L::Addr: std::fmt::Debug,
{
    let upkeep = tokio::spawn(metrics::upkeep());
    let router = app(state.clone());
    let drain = state.clone();
    let result = axum::serve(listener, router)
        .with_graceful_shutdown(async move {
            shutdown.await;
            drain.start_draining();
            tracing::info!("shutting down: finishing in-flight requests");
            // Bridge sessions are upgraded connections, which axum does not
            // wait for (axum#3003): abort their executions, send Close
            // frames and wait for them here.
            if let Some(hub) = drain.bridge() {
                hub.shutdown().await;
            }
        })
        .await;
    upkeep.abort();
    result
}

/// `musculoplan serve`: log setup, bind, serve until SIGINT/SIGTERM.
pub async fn serve(args: ServeArgs) -> std::io::Result<()> {
    init_tracing(args.log_format);
    let config = Config::from(&args);
    let tls = match (&args.tls_cert, &args.tls_key) {
        (Some(cert), Some(key)) => Some(
            crate::tls::server_config(cert, key)
                .map_err(|e| std::io::Error::other(format!("TLS: {e}")))?,
        ),
        _ => None,
    };
    let listener = TcpListener::bind(args.listen).await?;
    tracing::info!(
        addr = %listener.local_addr()?,
        tls = tls.is_some(),
        workers = config.workers,
        queue = config.queue,
        timeout_ms = config.compute_timeout.as_millis() as u64,
        body_limit = config.body_limit,
        "musculoplan listening (docs at /docs)"
    );
    if tls.is_none() && !args.listen.ip().is_loopback() {
        tracing::warn!(
            addr = %args.listen,
            "serving plain HTTP on a non-loopback address: bearer tokens and set-points \
             cross the network in clear (give --tls-cert and --tls-key)"
        );
    }
    let bridge = match args.bridge_config()? {
        Some(bridge) => {
            let journal = match &bridge.journal {
                crate::bridge::journal::JournalPath::File(p) => p.display().to_string(),
                crate::bridge::journal::JournalPath::Memory => "memory".to_string(),
            };
            let shared = bridge.token.is_some();
            let hub = crate::bridge::hub::Hub::new(bridge)
                .await
                .map_err(|e| std::io::Error::other(format!("motor bridge: {e}")))?;
            if shared {
                tracing::warn!(
                    credential = crate::bridge::credentials::SHARED_ID,
                    "MUSCULOPLAN_BRIDGE_TOKEN is one credential with every role: whoever holds \
                     it may open any rig's session and start executions; give rigs and operators \
                     their own tokens in a --credentials file"
                );
            }
            if let Some(path) = &args.credentials {
                self::bridge::reload::on_sighup(hub.clone(), path.clone())?;
                tracing::info!(path = %path.display(), "bridge credentials loaded (SIGHUP reloads them)");
            }
            tracing::info!(%journal, "motor bridge enabled at /v1/bridge");
            Some(hub)
        }
        None => {
            tracing::info!(
                "motor bridge disabled (no --credentials file and no MUSCULOPLAN_BRIDGE_TOKEN)"
            );
            None
        }
    };
    let state = AppState::with_bridge(config, bridge);
    match tls {
        Some(tls) => run_tls(listener, tls, state, shutdown_signal()).await,
        None => run(listener, state, shutdown_signal()).await,
    }
}

fn init_tracing(format: LogFormat) {
    use tracing_subscriber::EnvFilter;
    let filter = EnvFilter::try_from_default_env().unwrap_or_else(|_| EnvFilter::new("info"));
    use std::io::IsTerminal;
    let builder = tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(std::io::stderr)
        // Colour codes only for a human at a terminal, not in files or log shippers.
        .with_ansi(std::io::stderr().is_terminal());
    // `try_init`: a second server in the same process (tests) keeps the first subscriber.
    let _ = match format {
        LogFormat::Text => builder.try_init(),
        LogFormat::Json => builder.json().try_init(),
    };
}

/// Resolves on SIGINT (Ctrl-C) or, on Unix, SIGTERM (`docker stop`).
async fn shutdown_signal() {
    let ctrl_c = async {
        if tokio::signal::ctrl_c().await.is_err() {
            // No SIGINT handler available: rely on SIGTERM alone.
            std::future::pending::<()>().await;
        }
    };
    #[cfg(unix)]
    let term = async {
        match tokio::signal::unix::signal(tokio::signal::unix::SignalKind::terminate()) {
            Ok(mut sig) => {
                sig.recv().await;
            }
            Err(_) => std::future::pending::<()>().await,
        }
    };
    #[cfg(not(unix))]
    let term = std::future::pending::<()>();
    tokio::select! {
        () = ctrl_c => {},
        () = term => {},
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use axum::body::{Body, to_bytes};
    use axum::routing::get;
    use tower::ServiceExt;

    async fn call(router: Router, uri: &str) -> (StatusCode, axum::http::HeaderMap, String) {
        let response = router
            .oneshot(Request::get(uri).body(Body::empty()).unwrap())
            .await
            .unwrap();
        let (parts, body) = response.into_parts();
        let bytes = to_bytes(body, usize::MAX).await.unwrap();
        (
            parts.status,
            parts.headers,
            String::from_utf8(bytes.to_vec()).unwrap(),
        )
    }

    #[tokio::test]
    async fn a_panic_is_a_bare_json_500() {
        let routes: Router = Router::new().route(
            "/boom",
            get(|| async {
                if std::hint::black_box(true) {
                    panic!("secret internal detail");
                }
            }),
        );
        let (status, headers, body) =
            call(with_middleware(routes, &Config::default()), "/boom").await;
        assert_eq!(status, StatusCode::INTERNAL_SERVER_ERROR);
        assert_eq!(headers["content-type"], "application/json");
        let v: serde_json::Value = serde_json::from_str(&body).unwrap();
        assert_eq!(
            v,
            serde_json::json!({"error": {"code": "internal", "message": "internal server error"}})
        );
        assert!(!body.contains("secret"));
        assert!(headers.contains_key(REQUEST_ID));
    }

    #[tokio::test]
    async fn a_plain_text_error_of_an_inner_service_becomes_json() {
        let routes: Router = Router::new().route(
            "/teapot",
            get(|| async { (StatusCode::IM_A_TEAPOT, "short and stout") }),
        );
        let (status, headers, body) =
            call(with_middleware(routes, &Config::default()), "/teapot").await;
        assert_eq!(status, StatusCode::IM_A_TEAPOT);
        assert_eq!(headers["content-type"], "application/json");
        let v: serde_json::Value = serde_json::from_str(&body).unwrap();
        assert_eq!(v["error"]["code"], "invalid_request");
    }

    #[test]
    fn serve_flags_parse_into_the_config() {
        use clap::Parser;
        #[derive(Parser)]
        struct Cli {
            #[command(flatten)]
            serve: ServeArgs,
        }
        let cli = Cli::try_parse_from(["x"]).unwrap();
        assert_eq!(cli.serve.listen, "127.0.0.1:8080".parse().unwrap());
        let c = Config::from(&cli.serve);
        assert_eq!(c.queue, Config::DEFAULT_QUEUE);
        assert_eq!(c.compute_timeout, Duration::from_secs(30));
        assert_eq!(c.workers, default_workers());
        let cli = Cli::try_parse_from([
            "x",
            "--listen",
            "0.0.0.0:9000",
            "--workers",
            "3",
            "--queue",
            "0",
            "--timeout-ms",
            "250",
            "--body-limit",
            "4096",
            "--log-format",
            "json",
        ])
        .unwrap();
        let c = Config::from(&cli.serve);
        assert_eq!(
            c,
            Config {
                workers: 3,
                queue: 0,
                compute_timeout: Duration::from_millis(250),
                body_limit: 4096
            }
        );
        assert_eq!(cli.serve.log_format, LogFormat::Json);
        assert!(Cli::try_parse_from(["x", "--workers", "0"]).is_err());
        assert!(Cli::try_parse_from(["x", "--timeout-ms", "0"]).is_err());
        // The bridge token reaches the hub, but never a `{:?}` of the flags.
        let secret = "a-token-of-at-least-16-bytes";
        let dir = std::env::temp_dir().join(format!("musculoplan-flags-{}", std::process::id()));
        let journal = dir.join("state").join("j.sqlite3");
        let mut cli = Cli::try_parse_from(["x", "--journal", journal.to_str().unwrap()]).unwrap();
        // No flag takes a token: it would show in `ps`.
        assert!(Cli::try_parse_from(["x", "--bridge-token", secret]).is_err());
        cli.serve.bridge_token = Some(secret.into());
        let hub = cli
            .serve
            .bridge_config()
            .unwrap()
            .expect("a token enables the bridge");
        assert_eq!(hub.token.as_ref().map(|t| t.expose()), Some(secret));
        // The journal's directory is made, so the hub can open the file.
        assert!(journal.parent().unwrap().is_dir());
        let shown = format!("{:?} {hub:?}", cli.serve);
        assert!(!shown.contains(secret), "{shown}");
        std::fs::remove_dir_all(&dir).unwrap();
        // Without --journal the default is the user's state directory,
        // never the working directory.
        let cli = Cli::try_parse_from(["x"]).unwrap();
        if let Some(default) = cli.serve.journal_path() {
            assert!(
                default.ends_with("musculoplan/journal.sqlite3"),
                "{default:?}"
            );
            assert!(default.is_absolute(), "{default:?}");
        }
    }

    #[test]
    fn bridge_timeouts_and_journal_retention_are_serve_flags() {
        use clap::Parser;
        #[derive(Parser)]
        struct Cli {
            #[command(flatten)]
            serve: ServeArgs,
        }
        let dir = std::env::temp_dir().join(format!("musculoplan-timeouts-{}", std::process::id()));
        let journal = dir.join("j.sqlite3");
        let config = |extra: &[&str]| {
            let mut args = vec!["x", "--journal", journal.to_str().unwrap()];
            args.extend(extra);
            // The token comes from the environment only; set as if it had.
            Cli::try_parse_from(args).map(|mut cli| {
                cli.serve.bridge_token = Some("a-token-of-at-least-16-bytes".into());
                cli.serve.bridge_config()
            })
        };
        // The documented defaults.
        let hub = config(&[]).unwrap().unwrap().unwrap();
        assert_eq!(
            (hub.heartbeat, hub.timeout, hub.hello_timeout),
            (
                Duration::from_millis(100),
                Duration::from_millis(500),
                Duration::from_secs(2)
            )
        );
        assert_eq!(
            hub.retention,
            crate::bridge::retention::Retention::default()
        );
        let hub = config(&[
            "--bridge-heartbeat-ms",
            "50",
            "--bridge-silence-ms",
            "150",
            "--bridge-hello-ms",
            "500",
            "--journal-max-age",
            "7d",
            "--journal-max-bytes",
            "off",
        ])
        .unwrap()
        .unwrap()
        .unwrap();
        assert_eq!(
            (hub.heartbeat, hub.timeout, hub.hello_timeout),
            (
                Duration::from_millis(50),
                Duration::from_millis(150),
                Duration::from_millis(500)
            )
        );
        assert_eq!(hub.retention.max_age, Some(Duration::from_secs(7 * 86_400)));
        assert_eq!(hub.retention.max_bytes, None);
        // Nonsense is refused, naming the flag and the bound.
        for (extra, message) in [
            (
                &["--bridge-heartbeat-ms", "0"][..],
                "--bridge-heartbeat-ms 0: the heartbeat interval must be 10..=5000 ms",
            ),
            (
                &[
                    "--bridge-heartbeat-ms",
                    "10000",
                    "--bridge-silence-ms",
                    "30000",
                ],
                "--bridge-heartbeat-ms 10000",
            ),
            (
                &["--bridge-silence-ms", "150"],
                "--bridge-silence-ms 150: the silence timeout must be at least two heartbeats (200 ms)",
            ),
            (&["--bridge-silence-ms", "600000"], "at most 60000 ms"),
            (
                &["--bridge-hello-ms", "5"],
                "--bridge-hello-ms 5: the hello timeout must be 100..=60000 ms",
            ),
        ] {
            let e = config(extra).unwrap().unwrap_err().to_string();
            assert!(e.contains(message), "{extra:?}: {e}");
        }
        for (extra, message) in [
            (&["--journal-max-age", "10m"][..], "1 h minimum"),
            (&["--journal-max-bytes", "12 parsecs"], "unknown unit"),
            (&["--bridge-hello-ms", "soon"], "--bridge-hello-ms"),
        ] {
            let Err(e) = config(extra) else {
                panic!("{extra:?} accepted")
            };
            assert!(e.to_string().contains(message), "{extra:?}: {e}");
        }
        let _ = std::fs::remove_dir_all(&dir);
    }
}
