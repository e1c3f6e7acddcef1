//! The operator's view and the emergency stop: `GET /v1/bridge/status`,
//! `POST /v1/bridge/estop`, `POST /v1/bridge/estop/reset`.

use axum::Json;
use musculoplan_api::bridge::{BridgeStatus, EstopResponse};

use super::auth::{Authenticated, Operator};
use crate::http::error::ApiError;
use crate::http::error_catalogue::{AuthErrors, OperatorErrors};

/// Connected rigs (limits, set-point, link state, telemetry) and the
/// e-stop latch (operator credential).
#[utoipa::path(
    get,
    path = "/v1/bridge/status",
    tag = "bridge",
    responses(
        (status = 200, description = "Bridge state", body = BridgeStatus),
        OperatorErrors,
    ),
    security(("bridge_token" = []))
)]
pub async fn bridge_status(Operator { hub, .. }: Operator) -> Result<Json<BridgeStatus>, ApiError> {
    Ok(Json(hub.status()))
}

/// Emergency stop: every connected rig drops to its safe set-point at once
/// (no ramp), every running execution is aborted, and the latch refuses new
/// executions until `POST /v1/bridge/estop/reset`. Any valid credential
/// may press it, a rig's included.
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
    Authenticated { hub, credential }: Authenticated,
) -> Result<Json<EstopResponse>, ApiError> {
    Ok(Json(hub.estop("POST /v1/bridge/estop", &credential)))
}

/// Releases the e-stop latch (rigs stay at their safe set-points;
/// operator credential).
#[utoipa::path(
    post,
    path = "/v1/bridge/estop/reset",
    tag = "bridge",
    responses(
        (status = 200, description = "Latch released", body = BridgeStatus),
        OperatorErrors,
    ),
    security(("bridge_token" = []))
)]
pub async fn estop_reset(
    Operator { hub, credential }: Operator,
) -> Result<Json<BridgeStatus>, ApiError> {
    hub.reset_estop(&credential);
    Ok(Json(hub.status()))
}
