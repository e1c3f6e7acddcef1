//! `POST /v1/plot/{kind}`: one of the paper's figures for a plan request,
//! as SVG (the [`crate::plot`] renderers, run on the compute pool).

use axum::extract::{Path, State};
use axum::http::header;
use axum::response::{IntoResponse, Response};
use musculoplan_api::PlanRequest;

use super::error::ApiError;
use super::error_catalogue::{JsonBodyErrors, UnknownPlotKind};
use super::json::ApiJson;
use super::lane::Work;
use super::{AppState, budget};
use crate::error::{Error, ErrorCode};
use crate::plot::{self, PlotKind};

/// Response header naming the methods missing from a figure, and why.
pub const OMITTED_METHOD: &str = musculoplan_api::OMITTED_METHOD_HEADER;

/// Draw a figure: the request is planned with every method (shaped,
/// conventional with `k_e` as given or `50·1`, and tracking) and drawn as
/// `path` (end-point paths with the arm and its muscles, Figs. 4/8),
/// `timeseries` (x and y against time with the 5% band, Figs. 5/9),
/// `tension` (the constant tensions against `v_min`/`v_max`, Figs. 6/10,
/// and the tracking command `α(t)` per muscle with its terminal hold) or
/// `potential` (the potential field of Eq. 14 with the paths, Figs. 7/11).
/// The request's `method` must plan (or the answer is its error); another
/// method that cannot is left out, the figure says why, and the
/// `musculoplan-omitted-method` header names it with its error code. The
/// simulation is run even if the request turns it off; the potential figure
/// uses the request's grid (capped at 120 points per axis) or a default box
/// around start and goal.
/// `robustness` runs the request's `robustness` study exactly as
/// `POST /v1/robustness` does (same validation, bounds and seeded plants,
/// taking every worker of the pool) and draws each plant's end point around
/// the goal with the linearised drift circle, and the distribution of the
/// final error with its p50 and p90.
#[utoipa::path(
    post,
    path = "/v1/plot/{kind}",
    tag = "planning",
    params(("kind" = inline(PlotKind), Path, description = "Which figure", example = "path")),
    request_body(
        content = PlanRequest,
        description = "The same body as `POST /v1/plan`; its `method` must plan, and every other method that plans is drawn beside it. Kind `robustness` takes the body of `POST /v1/robustness` (its `robustness` object, all fields defaulted, and no `plant`); the other kinds refuse a `robustness` object, as a plan does.",
        example = json!({"start": [0.2, 0.4], "goal": [-0.2, 0.2], "arrival_time": 0.5, "samples": 4, "v_max": 500.0})
    ),
    responses(
        (status = 200, description = "The figure: SVG 1.1, text in sans-serif, no raster images", content_type = "image/svg+xml", body = String),
        UnknownPlotKind,
        JsonBodyErrors,
    )
)]
pub async fn plot(
    State(state): State<AppState>,
    Path(kind): Path<String>,
    ApiJson(request): ApiJson<PlanRequest>,
) -> Result<Response, ApiError> {
    let kind = parse_kind(&kind)?;
    // A study simulates its plants in parallel: like `/v1/robustness`, it
    // takes every worker of its lane, so a busy lane answers 503 rather
    // than stalling.
    let (weight, work) = match kind {
        PlotKind::Robustness => (usize::MAX, Work::Study),
        _ => (1, Work::Figure(&request)),
    };
    let cost = plot::cost(kind, &request);
    let figure = budget::run(&state, state.pool_for(work), weight, cost, move |_| {
        plot::render(kind, &request)
    })
    .await?
    .map_err(|e| match e.code {
        // A drawing fault is ours: log it, do not send internals.
        ErrorCode::Internal => ApiError::internal(e),
        _ => ApiError(e),
    })?;
    let mut response = ([(header::CONTENT_TYPE, "image/svg+xml")], figure.svg).into_response();
    if let Some(omitted) = figure.omitted {
        // `conventional: infeasible`: ASCII by construction (a method name
        // and an error code); the full reason is written on the figure.
        if let Ok(value) = header::HeaderValue::from_str(&omitted) {
            response.headers_mut().insert(OMITTED_METHOD, value);
        }
    }
    Ok(response)
}

/// The figure a path names, or the 404 naming `kind`.
pub fn parse_kind(kind: &str) -> Result<PlotKind, Error> {
    kind.parse()
        .map_err(|e: plot::PlotError| Error::field(ErrorCode::NotFound, "kind", e.to_string()))
}
