//! `POST /v1/batch`: several plans in one request, answered in order.
//!
//! The wire types live here, beside the only route that speaks them.

use axum::extract::State;
use musculoplan_api::{ErrorBody, PlanRequest, PlanResponse};
use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

use super::AppState;
use super::error::ApiError;
use super::json::{ApiJson, JsonBody};
use super::openapi::JsonBodyErrors;
use crate::error::{Error, ErrorCode};

/// Most plan requests one batch may hold.
pub const MAX_BATCH: usize = 64;

/// A list of plan requests.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct BatchRequest {
    /// 1 to 64 plan requests, each exactly what `POST /v1/plan` accepts.
    #[schema(min_items = 1, max_items = 64)]
    pub requests: Vec<PlanRequest>,
}

/// One answer per request, in request order.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct BatchResponse {
    /// `results[i]` answers `requests[i]`: the body `POST /v1/plan` would
    /// return for it, a plan or an error object.
    pub results: Vec<BatchResult>,
}

/// The outcome of one request of a batch.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(untagged)]
pub enum BatchResult {
    /// The plan.
    Plan(Box<PlanResponse>),
    /// Why this request failed (the others are unaffected).
    Error(ErrorBody),
}

impl From<Result<PlanResponse, Error>> for BatchResult {
    fn from(r: Result<PlanResponse, Error>) -> Self {
        match r {
            Ok(plan) => BatchResult::Plan(Box::new(plan)),
            Err(e) => BatchResult::Error(e.to_body()),
        }
    }
}

/// Plan every request of the list (in parallel) and answer them in order.
/// A request that fails yields its error object in its slot; the batch as
/// a whole fails only when it is malformed, too long, or the server is busy.
#[utoipa::path(
    post,
    path = "/v1/batch",
    tag = "planning",
    request_body(
        content = BatchRequest,
        example = json!({"requests": [
            {"start": [0.2, 0.4], "goal": [-0.2, 0.2], "method": "conventional", "simulate": false},
            {"start": [-0.2, 0.3], "goal": [-0.094, 0.406], "arrival_time": 1.0, "simulate": false},
            {"start": [-0.2, 0.3], "goal": [0.9, 0.0], "simulate": false}
        ]})
    ),
    responses(
        (status = 200, description = "One result per request, in order", body = BatchResponse),
        JsonBodyErrors,
    )
)]
pub async fn batch(
    State(state): State<AppState>,
    ApiJson(batch): ApiJson<BatchRequest>,
) -> Result<JsonBody, ApiError> {
    let n = batch.requests.len();
    if !(1..=MAX_BATCH).contains(&n) {
        return Err(Error::field(
            ErrorCode::OutOfRange,
            "requests",
            format!("a batch holds 1 to {MAX_BATCH} requests, not {n}"),
        )
        .into());
    }
    // The planner spreads a batch over the cores: it occupies up to `n` workers.
    state
        .pool()
        .run(n, move || {
            let results = crate::planner::batch(&batch.requests);
            JsonBody::encode(&BatchResponse {
                results: results.into_iter().map(BatchResult::from).collect(),
            })
        })
        .await?
}
