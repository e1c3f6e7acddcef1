//! `GET /healthz` (the process answers) and `GET /readyz` (it can take work).

use axum::Json;
use axum::extract::State;
use axum::http::StatusCode;
use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

use super::AppState;
use super::lane::{Lane, LaneStats};

/// Liveness.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize, ToSchema)]
pub struct Health {
    /// Always `ok`.
    pub status: String,
    /// Server version.
    pub version: String,
}

/// Readiness and the occupancy of both compute lanes.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, ToSchema)]
pub struct Readiness {
    /// `ready`, `saturated` (the small lane's workers and queue are full: a
    /// new plan would be refused) or `draining` (shutting down).
    pub status: String,
    /// Occupancy of each lane (`small`: plans, figures of one plan, coarse
    /// grids; `study`: studies, batches, experiments, calibrations, long
    /// simulations, dense grids).
    pub lanes: LaneStats,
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

/// Readiness: 200 when a small plan would be admitted now; 503 when the
/// small lane's workers and queue are full (`saturated`) or the server is
/// shutting down (`draining`), so that a load balancer routes elsewhere. A
/// full study lane alone leaves the server ready: the small lane still
/// answers at once, and a study is refused with its own 503.
#[utoipa::path(
    get,
    path = "/readyz",
    tag = "operations",
    responses(
        (status = 200, description = "Ready", body = Readiness,
         example = json!({"status": "ready", "lanes": {
             "small": {"workers": 3, "queue": 64, "busy": 0, "queued": 0},
             "study": {"workers": 3, "queue": 64, "busy": 3, "queued": 0}}})),
        (status = 503, description = "Saturated or draining", body = Readiness,
         example = json!({"status": "draining", "lanes": {
             "small": {"workers": 3, "queue": 64, "busy": 1, "queued": 0},
             "study": {"workers": 3, "queue": 64, "busy": 0, "queued": 0}}})),
    )
)]
pub async fn readyz(State(state): State<AppState>) -> (StatusCode, Json<Readiness>) {
    let lanes = state.lanes().stats();
    let (code, status) = if state.is_draining() {
        (StatusCode::SERVICE_UNAVAILABLE, "draining")
    } else if !state.lane(Lane::Small).has_capacity() {
        (StatusCode::SERVICE_UNAVAILABLE, "saturated")
    } else {
        (StatusCode::OK, "ready")
    };
    (
        code,
        Json(Readiness {
            status: status.to_owned(),
            lanes,
        }),
    )
}

/// `musculoplan healthcheck`: `GET /healthz` on `addr` (an unspecified
/// address such as `0.0.0.0` is probed on loopback), for container health
/// checks in images that carry no curl. Blocking, std only.
pub fn probe(addr: std::net::SocketAddr, timeout: std::time::Duration) -> Result<(), String> {
    use std::io::{Read, Write};
    let mut addr = addr;
    if addr.ip().is_unspecified() {
        addr.set_ip(match addr.ip() {
            std::net::IpAddr::V4(_) => std::net::Ipv4Addr::LOCALHOST.into(),
            std::net::IpAddr::V6(_) => std::net::Ipv6Addr::LOCALHOST.into(),
        });
    }
    let mut stream =
        std::net::TcpStream::connect_timeout(&addr, timeout).map_err(|e| format!("{addr}: {e}"))?;
    stream
        .set_read_timeout(Some(timeout))
        .and_then(|()| stream.set_write_timeout(Some(timeout)))
        .map_err(|e| e.to_string())?;
    stream
        .write_all(format!("GET /healthz HTTP/1.0\r\nHost: {addr}\r\n\r\n").as_bytes())
        .map_err(|e| format!("{addr}: {e}"))?;
    let mut head = [0u8; 12];
    stream
        .read_exact(&mut head)
        .map_err(|e| format!("{addr}: {e}"))?;
    // "HTTP/1.x 200"
    if head.starts_with(b"HTTP/1.") && &head[9..12] == b"200" {
        Ok(())
    } else {
        Err(format!(
            "{addr}: unexpected status line {:?}",
            String::from_utf8_lossy(&head)
        ))
    }
}
