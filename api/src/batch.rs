//! `POST /v1/batch`: several plan requests in one body, answered in order.

use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

use crate::{ErrorBody, PlanRequest, PlanResponse};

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
