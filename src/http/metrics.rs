//! `GET /metrics`: Prometheus text exposition.
//!
//! Series: `http_requests_total{method,route,status}`,
//! `http_request_duration_seconds{method,route}` (histogram), and the pools'
//! `musculoplan_pool_{workers,queue_capacity,busy,queued}{lane}` gauges (one
//! series per lane, `small` and `study`) and
//! `musculoplan_pool_{rejections,timeouts}_total` counters (both lanes).
//!
//! The `metrics` facade has one global recorder per process. It is
//! installed at most once ([`OnceLock`]) and shared by every server the
//! process starts (integration tests start several), so series are
//! process-wide.

use std::sync::OnceLock;
use std::time::{Duration, Instant};

use axum::extract::{MatchedPath, Request};
use axum::http::{HeaderValue, header};
use axum::middleware::Next;
use axum::response::{IntoResponse, Response};
use metrics_exporter_prometheus::{Matcher, PrometheusBuilder, PrometheusHandle};

/// Latency buckets [s]: a conventional plan takes milliseconds, a shaped
/// plan with a long simulation or a dense grid up to seconds.
const BUCKETS: [f64; 12] = [
    0.001, 0.0025, 0.005, 0.01, 0.025, 0.05, 0.1, 0.25, 0.5, 1.0, 2.5, 10.0,
];

/// The process-wide recorder's handle, installing the recorder on first use.
pub fn handle() -> &'static PrometheusHandle {
    static HANDLE: OnceLock<PrometheusHandle> = OnceLock::new();
    HANDLE.get_or_init(|| {
        let builder = PrometheusBuilder::new()
            .set_buckets_for_metric(
                Matcher::Full("http_request_duration_seconds".into()),
                &BUCKETS,
            )
            .expect("BUCKETS is a non-empty constant");
        let recorder = builder.build_recorder();
        let handle = recorder.handle();
        if metrics::set_global_recorder(recorder).is_err() {
            // Someone else installed a recorder first: ours renders nothing
            // new, which is visible, not fatal.
            tracing::warn!("a metrics recorder was already installed; /metrics stays empty");
        }
        describe();
        handle
    })
}

fn describe() {
    metrics::describe_counter!("http_requests_total", "HTTP requests answered");
    metrics::describe_histogram!(
        "http_request_duration_seconds",
        metrics::Unit::Seconds,
        "Time from request to response head"
    );
    metrics::describe_gauge!("musculoplan_pool_workers", "Compute workers");
    metrics::describe_gauge!("musculoplan_pool_queue_capacity", "Compute queue slots");
    metrics::describe_gauge!("musculoplan_pool_busy", "Workers computing");
    metrics::describe_gauge!("musculoplan_pool_queued", "Jobs waiting for a worker");
    metrics::describe_counter!(
        "musculoplan_pool_rejections_total",
        "Jobs refused because the pool and its queue were full (503)"
    );
    metrics::describe_counter!(
        "musculoplan_pool_timeouts_total",
        "Jobs that exceeded the compute limit (504)"
    );
}

/// Periodic upkeep (drains histogram samples into their buckets); runs
/// until the server stops.
pub async fn upkeep() {
    let mut tick = tokio::time::interval(Duration::from_secs(5));
    loop {
        tick.tick().await;
        handle().run_upkeep();
    }
}

/// Middleware: count and time every request under its route template
/// (`/v1/scenarios/{name}`, not the raw path, so cardinality stays bounded).
pub async fn track(request: Request, next: Next) -> Response {
    // Touch the handle so the recorder exists before the first sample.
    let _ = handle();
    let method = request.method().as_str().to_owned();
    let route = request
        .extensions()
        .get::<MatchedPath>()
        .map_or_else(|| "unmatched".to_owned(), |p| p.as_str().to_owned());
    let start = Instant::now();
    let response = next.run(request).await;
    let status = response.status().as_u16().to_string();
    metrics::counter!("http_requests_total", "method" => method.clone(), "route" => route.clone(), "status" => status)
        .increment(1);
    metrics::histogram!("http_request_duration_seconds", "method" => method, "route" => route)
        .record(start.elapsed().as_secs_f64());
    response
}

/// Prometheus metrics: request counts and latencies per route, pool
/// occupancy, rejections (503) and timeouts (504).
#[utoipa::path(
    get,
    path = "/metrics",
    tag = "operations",
    responses(
        (status = 200, description = "Prometheus text exposition format 0.0.4",
         content_type = "text/plain; version=0.0.4", body = String,
         example = "# TYPE http_requests_total counter\nhttp_requests_total{method=\"POST\",route=\"/v1/plan\",status=\"200\"} 3\n"),
    )
)]
pub async fn metrics() -> Response {
    let h = handle();
    h.run_upkeep();
    let mut response = h.render().into_response();
    response.headers_mut().insert(
        header::CONTENT_TYPE,
        HeaderValue::from_static("text/plain; version=0.0.4; charset=utf-8"),
    );
    response
}
