//! HTTP and WebSocket endpoints of the motor bridge (all authenticated with
//! `Authorization: Bearer TOKEN`, a credential of the role the route needs;
//! without a configured credential every one of them answers 503
//! `bridge_disabled`):
//!
//! - `GET /v1/bridge?rig=ID` — the controller PC's WebSocket ([`socket`]);
//! - `GET /v1/bridge/status`, `POST /v1/bridge/estop`,
//!   `POST /v1/bridge/estop/reset` ([`control`]);
//! - `POST /v1/executions`, `GET /v1/executions`, `GET /v1/executions/{id}`,
//!   `GET /v1/executions/{id}/frames`, `POST /v1/executions/{id}/stop`
//!   ([`executions`]);
//! - `POST /v1/calibrations`, `GET /v1/calibrations`,
//!   `GET /v1/calibrations/{id}`, `POST /v1/calibrations/{id}/stop`
//!   ([`calibrations`]).
//!
//! Every route takes the [`Operator`] or [`Authenticated`] extractor
//! ([`auth`]: the credential and its role), reads its
//! query through [`BridgeQuery`] ([`query`]), and answers errors as
//! [`ApiError`](crate::http::error::ApiError): the hub's refusals carry an
//! [`ErrorCode`](crate::error::ErrorCode) that `crate::http::error::status_of`
//! maps to the status, like every other error of the service.
//! [`error_catalogue`](crate::http::error_catalogue) documents those errors
//! in the OpenAPI document.

pub mod auth;
pub mod calibrations;
pub mod control;
pub mod executions;
pub mod query;
pub mod reload;
pub mod socket;

use utoipa_axum::router::OpenApiRouter;
use utoipa_axum::routes;

use super::AppState;
pub use auth::{Authenticated, Operator};
pub use control::{bridge_status, estop, estop_reset};
pub use executions::{
    create_execution, execution_frames, get_execution, list_executions, stop_execution,
};
pub use query::{BridgeQuery, LIST_DEFAULT, LIST_MAX};
pub use socket::bridge_socket;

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
        .routes(routes!(socket::bridge_socket))
        .routes(routes!(control::bridge_status))
        .routes(routes!(control::estop))
        .routes(routes!(control::estop_reset))
        .routes(routes!(
            executions::create_execution,
            executions::list_executions
        ))
        .routes(routes!(executions::get_execution))
        .routes(routes!(executions::execution_frames))
        .routes(routes!(executions::stop_execution))
        .routes(routes!(
            calibrations::create_calibration,
            calibrations::list_calibrations
        ))
        .routes(routes!(calibrations::get_calibration))
        .routes(routes!(calibrations::stop_calibration))
}
