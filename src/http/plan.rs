//! `POST /v1/plan`: one plan, the v1 wire contract (docs/model.md §17).

use axum::extract::State;
use musculoplan_api::{PlanRequest, PlanResponse};

use super::error::ApiError;
use super::error_catalogue::JsonBodyErrors;
use super::json::{ApiJson, JsonBody};
use super::lane::Work;
use super::{AppState, budget};

/// Plan a motion: the tension `v` that makes `goal` a stable equilibrium
/// (Eqs. 10–14) and, for `method: shaped`, shapes the path towards the
/// cubic desired path (Eqs. 15–26); optionally simulated and with a
/// potential grid.
#[utoipa::path(
    post,
    path = "/v1/plan",
    tag = "planning",
    request_body(
        content = PlanRequest,
        description = "Only `start` and `goal` are required; every other field has the paper's default.",
        examples(
            ("fig4" = (summary = "Fig. 4 of the paper, shaped", value = json!({
                "start": [0.2, 0.4], "goal": [-0.2, 0.2], "method": "shaped",
                "arrival_time": 0.5, "samples": 4, "v_max": 500.0,
                "simulate": {"duration": 3.0, "dt": 0.01}}))),
            ("conventional" = (summary = "Conventional PTP control, k_e = 50·1 (Eq. 28), no simulation", value = json!({
                "start": [0.2, 0.4], "goal": [-0.2, 0.2], "method": "conventional", "simulate": false})))
        )
    ),
    responses(
        (status = 200, description = "The plan", body = PlanResponse),
        JsonBodyErrors,
    )
)]
pub async fn plan(
    State(state): State<AppState>,
    ApiJson(request): ApiJson<PlanRequest>,
) -> Result<JsonBody, ApiError> {
    let cost = crate::cost::plan(&request);
    budget::run(
        &state,
        state.pool_for(Work::Plan(&request)),
        1,
        cost,
        move |_| JsonBody::encode(&crate::planner::plan(&request)?),
    )
    .await?
}
