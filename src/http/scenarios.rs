//! `GET /v1/defaults`, `GET /v1/scenarios`, `GET /v1/scenarios/{name}`:
//! what a client needs to build its first request.

use std::collections::BTreeMap;

use axum::Json;
use axum::extract::Path;
use musculoplan_api::{ArmSpec, PlanRequest};

use super::error::ApiError;
use super::error_catalogue::NotFoundError;
use crate::error::{Error, ErrorCode};

/// Every paper preset by name, as `musculoplan scenarios` prints them.
pub type ScenarioMap = BTreeMap<String, PlanRequest>;

/// The default arm (Table 1) and muscle arrangement (docs/model.md §6), exactly
/// as a request's `arm` field would carry them: edit and send back.
#[utoipa::path(
    get,
    path = "/v1/defaults",
    tag = "presets",
    responses((status = 200, description = "The default `arm`", body = ArmSpec))
)]
pub async fn defaults() -> Json<ArmSpec> {
    Json(crate::planner::defaults())
}

/// The paper's scenarios (docs/model.md §16): `fig4` and `table3-a` ..
/// `table3-h`, each a plan request ready to `POST /v1/plan`.
#[utoipa::path(
    get,
    path = "/v1/scenarios",
    tag = "presets",
    responses((status = 200, description = "Preset name → plan request", body = BTreeMap<String, PlanRequest>))
)]
pub async fn list() -> Json<ScenarioMap> {
    Json(crate::scenarios::all().into_iter().collect())
}

/// One scenario's request, ready to `POST /v1/plan`.
#[utoipa::path(
    get,
    path = "/v1/scenarios/{name}",
    tag = "presets",
    params(("name" = String, Path, description = "Preset name", example = "fig4")),
    responses(
        (status = 200, description = "The preset's plan request", body = PlanRequest),
        NotFoundError,
    )
)]
pub async fn get(Path(name): Path<String>) -> Result<Json<PlanRequest>, ApiError> {
    crate::scenarios::get(&name)
        .map(Json)
        .ok_or_else(|| unknown_scenario(&name).into())
}

/// The 404 of a preset `name` that does not exist, naming the known ones.
pub fn unknown_scenario(name: &str) -> Error {
    let known: Vec<String> = crate::scenarios::all()
        .into_iter()
        .map(|(n, _)| n)
        .collect();
    Error::field(
        ErrorCode::NotFound,
        "name",
        format!("no scenario `{name}`; known: {}", known.join(", ")),
    )
}
