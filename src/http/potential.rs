//! `POST /v1/potential`: the task-space potential grid alone (Eq. 14).

use axum::extract::State;
use musculoplan_api::{PlanRequest, PotentialGrid};

use super::error::ApiError;
use super::error_catalogue::JsonBodyErrors;
use super::json::{ApiJson, JsonBody};
use super::lane::Work;
use super::{AppState, budget};

/// Evaluate `P(θ) = (q(θ) − q(θd))ᵀ v` (Eq. 14) over a task-space grid, at
/// `θ = IK(x, y)`; unreachable cells are `null`. The request is a plan
/// request whose `potential` field is required; `v` is the tension the
/// plan would command. Nothing is simulated.
#[utoipa::path(
    post,
    path = "/v1/potential",
    tag = "planning",
    request_body(
        content = PlanRequest,
        description = "A plan request with `potential` set (422 naming `potential` otherwise).",
        example = json!({"start": [0.2, 0.4], "goal": [-0.2, 0.2], "method": "conventional",
                         "potential": {"x": [-0.45, 0.45], "y": [0.0, 0.55], "resolution": [91, 56]}})
    ),
    responses(
        (status = 200, description = "The grid: `values[row][col]` = P at (x[col], y[row]) [J]", body = PotentialGrid),
        JsonBodyErrors,
    )
)]
pub async fn potential(
    State(state): State<AppState>,
    ApiJson(request): ApiJson<PlanRequest>,
) -> Result<JsonBody, ApiError> {
    let cost = crate::cost::plan(&request);
    budget::run(
        &state,
        state.pool_for(Work::Potential(&request)),
        1,
        cost,
        move |_| JsonBody::encode(&crate::planner::potential(&request)?),
    )
    .await?
}
