//! `POST /v1/robustness`: a Monte Carlo study of a plan on random plants
//! (the core's `robustness::study`, run on the compute pool).

use axum::extract::State;
use musculoplan_api::PlanRequest;
use musculoplan_api::robustness::RobustnessReport;

use super::error::ApiError;
use super::error_catalogue::JsonBodyErrors;
use super::json::{ApiJson, JsonBody};
use super::{AppState, budget};

/// Plan once per method on `arm`, draw `robustness.samples` random plants
/// around it (seeded: the same seed gives the same plants), run each
/// method's tension on each plant as `POST /v1/plan` with that `plant`
/// would, and summarise final error, bulge, path error and settling time.
/// The study takes every worker of the pool at once (it computes its plants
/// in parallel), so a full pool answers 503 rather than stalling.
#[utoipa::path(
    post,
    path = "/v1/robustness",
    tag = "planning",
    request_body(
        content = PlanRequest,
        description = "A plan request with a `robustness` object (all of its fields have defaults); `plant` is not allowed (the study draws the plants).",
        example = json!({"start": [0.2, 0.4], "goal": [-0.2, 0.2],
            "robustness": {"samples": 200, "seed": 7, "perturbation": {"attachment": 0.0005}}})
    ),
    responses(
        (status = 200, description = "The study", body = RobustnessReport),
        JsonBodyErrors,
    )
)]
pub async fn robustness(
    State(state): State<AppState>,
    ApiJson(request): ApiJson<PlanRequest>,
) -> Result<JsonBody, ApiError> {
    let cost = crate::cost::study(&request);
    budget::run(&state, state.pool(), usize::MAX, cost, move |_| {
        JsonBody::encode(&crate::robustness::study(&request)?)
    })
    .await?
}
