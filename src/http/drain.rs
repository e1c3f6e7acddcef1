//! The drain after a shutdown signal, as a load balancer sees it. For the
//! grace period of `--drain-grace-ms` ([`Config::drain_grace`]) the listener
//! still accepts connections, `/readyz` answers 503 `draining`, and
//! [`refuse_new_work`] answers every new computation 503 `overloaded` with
//! `Retry-After`, the error object of any full queue; requests admitted
//! before the signal run to their end. Then the listener closes, in-flight
//! requests finish, and `serve` returns (docs/scaling.md, "Rolling updates").
//!
//! [`Config::drain_grace`]: super::Config::drain_grace

use axum::extract::{Request, State};
use axum::http::{Method, header};
use axum::middleware::Next;
use axum::response::{IntoResponse, Response};

use super::AppState;
use super::error::ApiError;
use crate::error::ErrorCode;

/// While the server drains, refuse what would start work: every `POST`
/// (plans, studies, figures, bridge executions and calibrations) and every
/// connection upgrade (a new bridge session). Reads — probes, metrics, the
/// page, the docs, presets — are still answered: they are cheap, and a
/// probe must see `draining` rather than a refused connection.
pub async fn refuse_new_work(
    State(state): State<AppState>,
    request: Request,
    next: Next,
) -> Response {
    let starts_work =
        request.method() == Method::POST || request.headers().contains_key(header::UPGRADE);
    if state.is_draining() && starts_work {
        return ApiError::new(
            ErrorCode::Overloaded,
            "the server is shutting down; retry the request (another instance will answer)",
        )
        .into_response();
    }
    next.run(request).await
}
