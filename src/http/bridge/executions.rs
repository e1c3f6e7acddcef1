//! The execution routes: `POST /v1/executions` (plan, or take a tension or
//! a tracking command, and stream it to a rig), `GET /v1/executions` (the journal, newest first),
//! `GET /v1/executions/{id}`, `GET /v1/executions/{id}/frames` and
//! `POST /v1/executions/{id}/stop`.

use axum::Json;
use axum::extract::{Path, State};
use axum::http::{StatusCode, header};
use axum::response::{IntoResponse, Response};
use musculoplan_api::bridge::{ExecutionList, ExecutionRequest, ExecutionStatus, Frame};

use super::auth::Operator;
use super::query::{BridgeQuery, ListQuery};
use crate::bridge::server::hub::HubError;
use crate::bridge::shared::command;
use crate::bridge::shared::profile::Target;
use crate::error::{Error, ErrorCode};
use crate::http::error::ApiError;
use crate::http::error_catalogue::{ExecutionErrors, ListErrors, LookupErrors};
use crate::http::json::ApiJson;
use crate::http::lane::Work;
use crate::http::{AppState, budget};
use crate::tracking::TensionCommand;

/// Run a tension command on a rig: ramp from the rig's current set-point,
/// hold (or follow a tracking command, then hold its terminal tension),
/// release to its safe set-point, streamed at `rate_hz`.
///
/// Give `tension` (a plan response's), `plan` (a plan request, planned
/// first; a tracking plan's `command` is streamed) or `command` (a tracking
/// plan response's). A target or command outside the rig's limits, or a
/// command faster than its slew limit, is refused (422), never clamped or
/// smoothed.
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
    Operator { hub, credential }: Operator,
    ApiJson(req): ApiJson<ExecutionRequest>,
) -> Result<Response, ApiError> {
    let target: Target = match (&req.tension, &req.plan, &req.command) {
        (Some(t), None, None) => Target::Constant(*t),
        (None, Some(plan), None) => {
            let plan = plan.clone();
            let cost = crate::cost::plan(&plan).under("plan.");
            let pool = state.pool_for(Work::Plan(&plan));
            let resp = budget::run(&state, pool, 1, cost, move |_| crate::planner::plan(&plan))
                .await?
                .map_err(|mut e| {
                    e.field = Some(match e.field.take() {
                        Some(f) => format!("plan.{f}"),
                        None => "plan".into(),
                    });
                    e
                })?;
            match resp.command {
                Some(c) => TensionCommand::from_arrays(&c.t, &c.tension, &c.terminal).into(),
                None => Target::Constant(resp.tension),
            }
        }
        (None, None, Some(command)) => command::from_wire(command).map_err(HubError::from)?.into(),
        _ => {
            return Err(ApiError(Error::field(
                ErrorCode::InvalidRequest,
                "tension",
                "give exactly one of `tension`, `plan` and `command`",
            )));
        }
    };
    // The journal keeps the request as accepted, defaults filled in.
    let raw = serde_json::to_string(&req).unwrap_or_default();
    let status = hub
        .executions()
        .start(&req, target, raw, &credential)
        .await?;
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
    Operator { hub, .. }: Operator,
    BridgeQuery(query): BridgeQuery<ListQuery>,
) -> Result<Json<ExecutionList>, ApiError> {
    let limit = query.limit()?;
    Ok(Json(ExecutionList {
        executions: hub.executions().list(query.rig, limit).await?,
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
    // The id is parsed before the token is checked: a malformed request
    // line is 400 whoever sends it.
    Path(id): Path<u64>,
    Operator { hub, .. }: Operator,
) -> Result<Json<ExecutionStatus>, ApiError> {
    Ok(Json(hub.executions().get(id).await?))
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
    Path(id): Path<u64>,
    Operator { hub, .. }: Operator,
) -> Result<Json<Vec<Frame>>, ApiError> {
    hub.executions().get(id).await?;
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
    Path(id): Path<u64>,
    Operator { hub, credential }: Operator,
) -> Result<(StatusCode, Json<ExecutionStatus>), ApiError> {
    Ok((
        StatusCode::ACCEPTED,
        Json(hub.executions().stop(id, &credential).await?),
    ))
}
