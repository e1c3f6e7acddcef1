//! `POST /v1/calibrate` and `POST /v1/calibrate/experiment`: the muscle
//! arrangement fitted to measured rest poses, and the tensions to measure
//! them with (the core's `calibration`, run on the compute pool).

use axum::extract::State;
use musculoplan_api::calibration::{
    CalibrateRequest, CalibrateResponse, ExperimentRequest, ExperimentResponse,
};

use super::error::ApiError;
use super::error_catalogue::JsonBodyErrors;
use super::json::{ApiJson, JsonBody};
use super::lane::Work;
use super::{AppState, budget};

/// Fit the 24 attachment coordinates of `arm` so that every measured pose
/// is a rest pose of its tension (the torque balance of Eq. 12, whitened by
/// the measurement noise, with the prior `N(arm, prior_sigma²)`); the links
/// stay as given. Poses that are no stable rest pose of the fitted model
/// are left out and listed in `rejected`; poses whose residual the noise
/// cannot explain are found by a robust fit, left out and listed in
/// `outliers`. The answer's `arm` is ready to send as a plan's `arm` when
/// `status` is `converged`.
#[utoipa::path(
    post,
    path = "/v1/calibrate",
    tag = "calibration",
    request_body(
        content = CalibrateRequest,
        description = "10 to 1,000 rest poses, each a tension and the measured joints or end point, and the noise of each kind given. The example: the ten tensions `POST /v1/calibrate/experiment` chooses for `{\"count\": 10, \"v_min\": 10, \"v_max\": 300, \"seed\": 1}` at their rest poses on the default arm, rounded.",
        example = json!({"prior_sigma": 0.002, "noise": {"joints": 0.0017},
            "measurements": [
                {"tension": [139.6, 215.0, 107.6, 199.9, 67.7, 42.0], "joints": [1.3756, 1.2389]},
                {"tension": [190.0, 98.5, 180.4, 137.3, 19.7, 45.7], "joints": [1.9982, 1.6141]},
                {"tension": [48.6, 177.3, 107.6, 268.3, 76.0, 18.1], "joints": [1.6215, 1.9825]},
                {"tension": [47.1, 23.9, 84.9, 42.8, 170.6, 191.9], "joints": [1.4336, 1.5631]},
                {"tension": [16.5, 48.1, 152.8, 177.1, 16.9, 12.2], "joints": [0.8623, 2.3496]},
                {"tension": [266.9, 11.7, 143.7, 296.3, 128.8, 219.3], "joints": [1.875, 0.7073]},
                {"tension": [14.8, 243.5, 286.6, 231.7, 111.6, 21.8], "joints": [1.2181, 2.566]},
                {"tension": [155.3, 46.9, 226.8, 174.2, 11.9, 55.5], "joints": [1.7554, 0.9317]},
                {"tension": [117.2, 107.7, 107.4, 136.3, 26.1, 24.5], "joints": [1.8357, 0.7154]},
                {"tension": [47.0, 215.1, 189.0, 276.1, 82.6, 62.7], "joints": [0.8033, 1.1737]}
            ]})
    ),
    responses(
        (status = 200, description = "The fitted arm, its posterior σ, observability and residuals", body = CalibrateResponse),
        JsonBodyErrors,
    )
)]
pub async fn calibrate(
    State(state): State<AppState>,
    ApiJson(request): ApiJson<CalibrateRequest>,
) -> Result<JsonBody, ApiError> {
    let cost = crate::cost::calibrate(&request);
    budget::run(&state, state.pool_for(Work::Study), 1, cost, move |_| {
        JsonBody::encode(&crate::calibration::calibrate(&request)?)
    })
    .await?
}

/// Choose `count` tensions whose rest poses on `arm` (reachable in
/// `region`, stable, within the bounds) determine the arrangement best: a
/// greedy D-optimal choice among `candidates` seeded random ones (the same
/// seed gives the same design). Apply each, let the arm come to rest,
/// measure the pose and send the pairs to `POST /v1/calibrate`.
#[utoipa::path(
    post,
    path = "/v1/calibrate/experiment",
    tag = "calibration",
    request_body(
        content = ExperimentRequest,
        description = "How many tensions, their bounds; optionally the region, seed, candidates and the noise the poses will be measured with.",
        example = json!({"count": 24, "v_min": 10.0, "v_max": 300.0, "seed": 1})
    ),
    responses(
        (status = 200, description = "The tensions, most informative first, with their predicted rest poses", body = ExperimentResponse),
        JsonBodyErrors,
    )
)]
pub async fn experiment(
    State(state): State<AppState>,
    ApiJson(request): ApiJson<ExperimentRequest>,
) -> Result<JsonBody, ApiError> {
    let cost = crate::cost::experiment(&request);
    budget::run(&state, state.pool_for(Work::Study), 1, cost, move |_| {
        JsonBody::encode(&crate::calibration::design_experiment(&request)?)
    })
    .await?
}
