//! The calibration-run routes: `POST /v1/calibrations` (run a calibration
//! experiment on a connected rig and fit it), `GET /v1/calibrations`,
//! `GET /v1/calibrations/{id}` and `POST /v1/calibrations/{id}/stop`.

use axum::Json;
use axum::extract::{Path, State};
use axum::http::{StatusCode, header};
use axum::response::{IntoResponse, Response};
use std::sync::Arc;
use std::time::Duration;

use musculoplan_api::calibration::{CalibrateRequest, CalibrateResponse, ExperimentRequest};
use musculoplan_api::calibration_run::{
    CalibrationList, CalibrationRunRequest, CalibrationRunStatus,
};

use super::auth::Operator;
use super::query::{BridgeQuery, ListQuery};
use crate::bridge::server::hub::Fitter;
use crate::error::Error;
use crate::http::error::ApiError;
use crate::http::error_catalogue::{CalibrationErrors, CalibrationLookupErrors, ListErrors};
use crate::http::json::ApiJson;
use crate::http::lane::Work;
use crate::http::pool::{Pool, PoolError};
use crate::http::{AppState, budget};

/// Run a calibration on a rig: for each tension (given, or designed from
/// `experiment` on the request's `arm`), ramp to it, hold it until the
/// rig's reported joint speed stays below `rest_speed` (or `settle`
/// elapses), average `samples_per_pose` readings of its pose, release it;
/// then fit the poses at rest as `POST /v1/calibrate` does. Every pose is
/// an execution (journalled, limits and e-stop as ever); the rig takes no
/// other execution until the run ends. Poll `GET /v1/calibrations/{id}`
/// for its progress and, once `completed`, the fitted `arm`.
#[utoipa::path(
    post,
    path = "/v1/calibrations",
    tag = "bridge",
    request_body = CalibrationRunRequest,
    responses(
        (status = 201, description = "Accepted; the first pose starts at once", body = CalibrationRunStatus),
        CalibrationErrors,
    ),
    security(("bridge_token" = []))
)]
pub async fn create_calibration(
    State(state): State<AppState>,
    Operator { hub, credential }: Operator,
    ApiJson(req): ApiJson<CalibrationRunRequest>,
) -> Result<Response, ApiError> {
    crate::calibration::check_run(&req)?;
    let (tensions, field) = match (&req.experiment, &req.tensions) {
        (Some(experiment), _) => {
            let experiment = ExperimentRequest {
                arm: experiment.arm.clone().or_else(|| req.arm.clone()),
                ..experiment.clone()
            };
            let in_experiment = |mut e: Error| {
                e.field = Some(match e.field.take() {
                    Some(f) => format!("experiment.{f}"),
                    None => "experiment".into(),
                });
                e
            };
            // Over the cost bound, the 422 names the experiment's field.
            let cost = crate::cost::experiment(&experiment);
            let design = budget::run(&state, state.pool_for(Work::Study), 1, cost, move |_| {
                crate::calibration::design_experiment(&experiment)
            })
            .await
            .map_err(|e| match e.0.field {
                Some(_) => ApiError(in_experiment(e.0)),
                None => e,
            })?
            .map_err(in_experiment)?;
            (design.tensions, "experiment")
        }
        (None, tensions) => (tensions.clone().unwrap_or_default(), "tensions"),
    };
    let pool = state.pool_for(Work::Study).clone();
    let fitter: Fitter = Box::new(move |fit| Box::pin(fit_on(pool, fit)));
    let raw = serde_json::to_string(&req).unwrap_or_default();
    let status = hub
        .calibrations()
        .start(&req, tensions, field, raw, &credential, fitter)
        .await?;
    let location = format!("/v1/calibrations/{}", status.id);
    Ok((
        StatusCode::CREATED,
        [(header::LOCATION, location)],
        Json(status),
    )
        .into_response())
}

/// Tries of a fit the pool is too busy to take, a second apart: the poses
/// took minutes of rig time, so a momentarily full pool is waited out.
const FIT_TRIES: u32 = 30;

async fn fit_on(pool: Pool, fit: CalibrateRequest) -> Result<CalibrateResponse, Error> {
    let fit = Arc::new(fit);
    let mut tries = 0;
    loop {
        let job = fit.clone();
        match pool
            .run(1, move |_| crate::calibration::calibrate(&job))
            .await
        {
            Ok(result) => return result,
            Err(PoolError::Overloaded { .. }) if tries + 1 < FIT_TRIES => {
                tries += 1;
                tokio::time::sleep(Duration::from_secs(1)).await;
            }
            Err(e) => return Err(ApiError::from(e).0),
        }
    }
}

/// Calibration runs, newest first, from the journal (`?rig=ID`,
/// `?limit=N` ≤ 1000).
#[utoipa::path(
    get,
    path = "/v1/calibrations",
    tag = "bridge",
    params(
        ("rig" = Option<String>, Query, description = "Only this rig"),
        ("limit" = Option<usize>, Query, description = "At most this many (default 100, max 1000)"),
    ),
    responses(
        (status = 200, description = "Calibration runs", body = CalibrationList),
        ListErrors,
    ),
    security(("bridge_token" = []))
)]
pub async fn list_calibrations(
    Operator { hub, .. }: Operator,
    BridgeQuery(query): BridgeQuery<ListQuery>,
) -> Result<Json<CalibrationList>, ApiError> {
    let limit = query.limit()?;
    Ok(Json(CalibrationList {
        calibrations: hub.calibrations().list(query.rig, limit).await?,
    }))
}

/// One calibration run: its state, the poses measured so far and, once
/// completed, the fit.
#[utoipa::path(
    get,
    path = "/v1/calibrations/{id}",
    tag = "bridge",
    params(("id" = u64, Path, description = "Calibration id")),
    responses(
        (status = 200, description = "The calibration run", body = CalibrationRunStatus),
        CalibrationLookupErrors,
    ),
    security(("bridge_token" = []))
)]
pub async fn get_calibration(
    Path(id): Path<u64>,
    Operator { hub, .. }: Operator,
) -> Result<Json<CalibrationRunStatus>, ApiError> {
    Ok(Json(hub.calibrations().get(id).await?))
}

/// Stop a calibration run: the current pose is released smoothly and the
/// run ends `stopped`, without a fit (its poses stay in its status).
#[utoipa::path(
    post,
    path = "/v1/calibrations/{id}/stop",
    tag = "bridge",
    params(("id" = u64, Path, description = "Calibration id")),
    responses(
        (status = 202, description = "Stop requested (or already ended)", body = CalibrationRunStatus),
        CalibrationLookupErrors,
    ),
    security(("bridge_token" = []))
)]
pub async fn stop_calibration(
    Path(id): Path<u64>,
    Operator { hub, credential }: Operator,
) -> Result<(StatusCode, Json<CalibrationRunStatus>), ApiError> {
    Ok((
        StatusCode::ACCEPTED,
        Json(hub.calibrations().stop(id, &credential).await?),
    ))
}
