//! `GET /healthz` (the process answers) and `GET /readyz` (it can take work).

use axum::Json;
use axum::extract::State;
use axum::http::StatusCode;
use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

use super::AppState;
use super::pool::PoolStats;

/// Liveness.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize, ToSchema)]
pub struct Health {
    /// Always `ok`.
    pub status: String,
    /// Server version.
    pub version: String,
}

/// Readiness and the pool's occupancy.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, ToSchema)]
pub struct Readiness {
    /// `ready`, `saturated` (pool and queue full) or `draining` (shutting down).
    pub status: String,
    /// Occupancy of the compute pool.
    pub pool: PoolStats,
}

/// Liveness: 200 while the process serves HTTP.
#[utoipa::path(
    get,
    path = "/healthz",
    tag = "operations",
    responses((status = 200, description = "Alive", body = Health,
               example = json!({"status": "ok", "version": "0.1.0"})))
)]
pub async fn healthz() -> Json<Health> {
    Json(Health {
        status: "ok".to_owned(),
        version: env!("CARGO_PKG_VERSION").to_owned(),
    })
}

/// Readiness: 200 when a plan would be admitted now; 503 when the pool and
/// its queue are full or the server is shutting down, so that a load
/// balancer routes elsewhere.
#[utoipa::path(
    get,
    path = "/readyz",
    tag = "operations",
    responses(
        (status = 200, description = "Ready", body = Readiness,
         example = json!({"status": "ready", "pool": {"workers": 2, "queue": 64, "busy": 0, "queued": 0}})),
        (status = 503, description = "Saturated or draining", body = Readiness,
         example = json!({"status": "draining", "pool": {"workers": 2, "queue": 64, "busy": 1, "queued": 0}})),
    )
)]
pub async fn readyz(State(state): State<AppState>) -> (StatusCode, Json<Readiness>) {
    let pool = state.pool().stats();
    let (code, status) = if state.is_draining() {
        (StatusCode::SERVICE_UNAVAILABLE, "draining")
    } else if !state.pool().has_capacity() {
        (StatusCode::SERVICE_UNAVAILABLE, "saturated")
    } else {
        (StatusCode::OK, "ready")
    };
    (
        code,
        Json(Readiness {
            status: status.to_owned(),
            pool,
        }),
    )
}
