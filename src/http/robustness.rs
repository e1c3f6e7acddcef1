//! `POST /v1/robustness`: a Monte Carlo study of a plan on random plants
//! (the core's `robustness::study`, run on the study lane), optionally with
//! its figure drawn from the same plants (`?figure=true`), so that a page
//! showing both runs the study once.

use axum::extract::{Query, State};
use musculoplan_api::PlanRequest;
use musculoplan_api::robustness::{RobustnessReport, RobustnessSpec};
use serde::{Deserialize, Serialize};
use utoipa::{IntoParams, ToSchema};

use super::error::ApiError;
use super::error_catalogue::JsonBodyErrors;
use super::json::{ApiJson, JsonBody};
use super::lane::Work;
use super::{AppState, budget};
use crate::error::ErrorCode;

/// The query of `POST /v1/robustness`.
#[derive(Debug, Clone, Copy, Default, Deserialize, IntoParams)]
#[into_params(parameter_in = Query)]
pub struct StudyQuery {
    /// Also draw the study's figure (`POST /v1/plot/robustness`'s SVG)
    /// from the same plants, in the response's `figure`.
    #[serde(default)]
    pub figure: bool,
}

/// The study, and with `?figure=true` its figure.
#[derive(Debug, Clone, PartialEq, Serialize, ToSchema)]
pub struct StudyResponse {
    /// The study, exactly as without `figure`.
    #[serde(flatten)]
    pub report: RobustnessReport,
    /// With `?figure=true`: the figure of `POST /v1/plot/robustness` for the
    /// same request (SVG 1.1), drawn from these plants.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub figure: Option<String>,
}

/// Plan once per method on `arm`, draw `robustness.samples` random plants
/// around it (seeded: the same seed gives the same plants), run each
/// method's tension on each plant as `POST /v1/plan` with that `plant`
/// would, and summarise final error, bulge, path error and settling time.
/// With `?figure=true` the response also carries the study's figure, drawn
/// from the same plants (one study, not two requests).
/// The study takes every worker of the study lane at once (it computes its
/// plants in parallel), so a full lane answers 503 rather than stalling;
/// plans on the small lane are not kept waiting.
#[utoipa::path(
    post,
    path = "/v1/robustness",
    tag = "planning",
    params(StudyQuery),
    request_body(
        content = PlanRequest,
        description = "A plan request with a `robustness` object (all of its fields have defaults); `plant` is not allowed (the study draws the plants).",
        example = json!({"start": [0.2, 0.4], "goal": [-0.2, 0.2],
            "robustness": {"samples": 200, "seed": 7, "perturbation": {"attachment": 0.0005}}})
    ),
    responses(
        (status = 200, description = "The study (with `?figure=true`, and its figure)", body = StudyResponse),
        JsonBodyErrors,
    )
)]
pub async fn robustness(
    State(state): State<AppState>,
    Query(query): Query<StudyQuery>,
    ApiJson(request): ApiJson<PlanRequest>,
) -> Result<JsonBody, ApiError> {
    let cost = crate::cost::study(&request);
    // The figure is drawn from the study's own plants: it adds no
    // simulation, so the study's cost is the request's.
    budget::run(
        &state,
        state.pool_for(Work::Study),
        usize::MAX,
        cost,
        move |_| {
            if query.figure {
                JsonBody::encode(&with_figure(&request)?)
            } else {
                JsonBody::encode(&crate::robustness::study(&request)?)
            }
        },
    )
    .await?
}

/// The study of `request` and its figure. The figure needs every plant's
/// end point, so the study keeps its sample records; they are answered only
/// when the request asked for them (`include_samples`).
fn with_figure(request: &PlanRequest) -> Result<StudyResponse, ApiError> {
    let mut req = request.clone();
    let spec = req.robustness.get_or_insert_with(RobustnessSpec::default);
    let include_samples = spec.include_samples;
    spec.include_samples = true;
    let mut report = crate::robustness::study(&req)?;
    let figure = crate::plot::robustness(&req, &report).map_err(|e| {
        match e.into_error() {
            // A drawing fault is ours: log it, do not send internals.
            e if e.code == ErrorCode::Internal => ApiError::internal(e),
            e => ApiError(e),
        }
    })?;
    if !include_samples {
        report.plants = None;
    }
    Ok(StudyResponse {
        report,
        figure: Some(figure),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn request(include_samples: bool) -> PlanRequest {
        let mut r = PlanRequest::new([0.2, 0.4], [-0.2, 0.2]);
        r.robustness = Some(RobustnessSpec {
            samples: 8,
            seed: 3,
            include_samples,
            ..RobustnessSpec::default()
        });
        r
    }

    #[test]
    fn the_figure_is_the_plot_routes_and_the_report_the_plain_study() {
        for include_samples in [false, true] {
            let req = request(include_samples);
            let got = with_figure(&req).unwrap();
            assert_eq!(got.report, crate::robustness::study(&req).unwrap());
            let drawn = crate::plot::render(crate::plot::PlotKind::Robustness, &req).unwrap();
            assert_eq!(got.figure.as_deref(), Some(drawn.svg.as_str()));
        }
    }

    #[test]
    fn without_a_figure_the_body_is_the_report_byte_for_byte() {
        let report = crate::robustness::study(&request(false)).unwrap();
        let plain = serde_json::to_vec(&report).unwrap();
        let wrapped = serde_json::to_vec(&StudyResponse {
            report,
            figure: None,
        })
        .unwrap();
        assert_eq!(plain, wrapped);
    }

    #[test]
    fn study_errors_are_the_studys() {
        let mut req = request(false);
        req.simulate = Some(musculoplan_api::Simulate::Enabled(false));
        let Err(ApiError(e)) = with_figure(&req) else {
            panic!("a study without simulation was accepted")
        };
        assert_eq!(e, crate::robustness::study(&req).unwrap_err());
    }
}
