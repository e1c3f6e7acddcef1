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
//!   computation 504 and is cancelled;
//! - [`budget`]: the cost bound in front of it (422 over `--max-cost`) and
//!   the 504 that says what the request cost;
//! - [`lane`]: the two pools (small requests, studies) and the one function
//!   that chooses a request's, so a small plan never queues behind a study;
//! - [`drain`]: new work refused (503 + `Retry-After`) while the server
//!   drains after a shutdown signal;
//! - [`openapi`]: the OpenAPI 3.1 document (`/openapi.json`, committed as
//!   `openapi.yaml`) and the embedded Swagger UI at `/docs`;
//! - [`error_catalogue`]: every route's documented errors, built from the
//!   errors the routes really return;
//! - [`tls`]: the TLS listener of `--tls-cert/--tls-key` (HTTPS, `wss://`).
//!
//! This file assembles them: [`app`] is every route behind the middleware
//! of [`with_middleware`], over the handlers' shared [`AppState`]. Around
//! the app: [`args`], the flags of `musculoplan serve` and the bridge
//! configuration they give; [`config`], the service limits; [`serve`](mod@serve), the
//! listeners (plain and TLS) with their graceful drain; [`logging`], the
//! log format and subscriber.

pub mod args;
pub mod batch;
pub mod bridge;
pub mod budget;
pub mod calibrate;
pub mod config;
pub mod drain;
pub mod error;
pub mod error_catalogue;
pub mod health;
pub mod json;
pub mod lane;
pub mod logging;
pub mod metrics;
pub mod openapi;
pub mod plan;
pub mod plot;
pub mod pool;
pub mod potential;
pub mod robustness;
pub mod scenarios;
pub mod serve;
pub mod tls;
pub mod ui;

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

use axum::Router;
use axum::extract::DefaultBodyLimit;
use axum::http::{HeaderName, Method, Request, StatusCode};
use tower::ServiceBuilder;
use tower_http::catch_panic::CatchPanicLayer;
use tower_http::compression::{CompressionLayer, CompressionLevel};
use tower_http::cors::{Any, CorsLayer};
use tower_http::limit::RequestBodyLimitLayer;
use tower_http::request_id::{MakeRequestUuid, PropagateRequestIdLayer, SetRequestIdLayer};
use tower_http::timeout::TimeoutLayer;
use tower_http::trace::{DefaultOnFailure, DefaultOnResponse, TraceLayer};
use tracing::Level;

pub use args::ServeArgs;
pub use config::Config;
pub use lane::{Lane, Lanes, Work};
pub use logging::LogFormat;
pub use pool::{Pool, PoolError, PoolStats};
pub use serve::{run, run_tls, serve};

/// Header carrying the request id (set when absent, echoed in the response).
pub const REQUEST_ID: HeaderName = HeaderName::from_static("x-request-id");

/// Time a client gets, beyond the compute limit, to send its body and read
/// the answer before the connection-level timeout (408) fires. The compute
/// limit itself answers 504 from the pool.
const TRANSFER_SLACK: Duration = Duration::from_secs(10);

/// Shared state of every handler: cheap to clone.
#[derive(Clone)]
pub struct AppState {
    inner: Arc<StateInner>,
}

struct StateInner {
    config: Config,
    lanes: Lanes,
    draining: AtomicBool,
    bridge: Option<crate::bridge::server::hub::Hub>,
}

impl AppState {
    /// A fresh service state (its own worker pools) for `config`, with the
    /// motor bridge disabled.
    pub fn new(config: Config) -> Self {
        Self::with_bridge(config, None)
    }

    /// A fresh service state with a motor bridge (`None`: disabled).
    pub fn with_bridge(config: Config, bridge: Option<crate::bridge::server::hub::Hub>) -> Self {
        // Install the recorder first so the pool's gauges are recorded.
        metrics::handle();
        let pool = |lane: Lane, workers| {
            Pool::new(lane.name(), workers, config.queue, config.compute_timeout)
        };
        let lanes = Lanes::new(
            pool(Lane::Small, config.workers),
            pool(Lane::Study, config.study_workers),
        );
        AppState {
            inner: Arc::new(StateInner {
                config,
                lanes,
                draining: AtomicBool::new(false),
                bridge,
            }),
        }
    }

    /// The motor bridge, if configured.
    pub fn bridge(&self) -> Option<&crate::bridge::server::hub::Hub> {
        self.inner.bridge.as_ref()
    }

    /// The limits in force.
    pub fn config(&self) -> &Config {
        &self.inner.config
    }

    /// Both compute lanes.
    pub fn lanes(&self) -> &Lanes {
        &self.inner.lanes
    }

    /// The pool of `lane` (tests occupy it to provoke 503/504 deterministically).
    pub fn lane(&self, lane: Lane) -> &Pool {
        self.inner.lanes.pool(lane)
    }

    /// The pool `work` computes on ([`Lane::of`]).
    pub fn pool_for(&self, work: Work<'_>) -> &Pool {
        self.lane(Lane::of(work))
    }

    /// Mark the service as shutting down: from now on `/readyz` answers 503
    /// `draining` and new work 503 ([`drain`]), so that a load balancer stops
    /// sending work while in-flight requests finish.
    pub fn start_draining(&self) {
        self.inner.draining.store(true, Ordering::SeqCst);
    }

    /// Whether [`AppState::start_draining`] was called.
    pub fn is_draining(&self) -> bool {
        self.inner.draining.load(Ordering::SeqCst)
    }
}

/// The service: every route of [`openapi::routes`], the embedded docs, a
/// JSON 404 fallback, the drain guard of [`drain::refuse_new_work`], and the
/// middleware stack of [`with_middleware`].
pub fn app(state: AppState) -> Router {
    let (api_routes, _) = openapi::routes().split_for_parts();
    // The document is served by `openapi::openapi_json` (documented like
    // every route); the UI, embedded in the binary, only points at it.
    let docs = utoipa_swagger_ui::SwaggerUi::new("/docs")
        .config(utoipa_swagger_ui::Config::from("/openapi.json"));
    let routes = api_routes
        .merge(docs)
        .merge(ui::routes())
        .fallback(error::not_found)
        .layer(axum::middleware::from_fn_with_state(
            state.clone(),
            drain::refuse_new_work,
        ));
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
}
