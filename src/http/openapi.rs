//! The OpenAPI 3.1 document, generated from the handlers themselves
//! (utoipa-axum registers a route and its documentation in one call, so the
//! two cannot drift), served at `/openapi.json` and committed as
//! `openapi.yaml` (`cargo run -- openapi > openapi.yaml` regenerates it;
//! a test fails when the committed file is stale).

use std::collections::BTreeMap;
use std::sync::OnceLock;

use axum::http::header;
use axum::response::IntoResponse;
use musculoplan_api::ErrorBody;
use serde_json::json;
use utoipa::openapi::response::{Response, ResponseBuilder};
use utoipa::openapi::{ContentBuilder, Ref, RefOr};
use utoipa::{IntoResponses, OpenApi, ToSchema};
use utoipa_axum::router::OpenApiRouter;
use utoipa_axum::routes;

use super::AppState;
use super::error::status_of;
use crate::error::ErrorCode;

#[derive(OpenApi)]
#[openapi(
    info(
        title = "musculoplan",
        description = "Sensor-less trajectory shaping for musculoskeletal arms by muscular internal force \
feedforward (Matsutani, Tahara, Kino). Units are SI (m, rad, s, N, N m). Every error is the JSON object \
`{\"error\": {\"code\", \"field\", \"message\"}}`.",
    ),
    tags(
        (name = "planning", description = "Plans, batches and potential grids (CPU work, bounded pool)"),
        (name = "calibration", description = "The muscle arrangement fitted to measured rest poses, and the tensions to measure them with"),
        (name = "presets", description = "The default arm and the paper's scenarios"),
        (name = "operations", description = "Health, readiness, metrics, this document"),
        (name = "bridge", description = "Motor bridge: a controller PC's WebSocket per rig, executions \
streaming a plan's tension as set-point frames `{\"seq\", \"t\", \"tension\": [6], \"phase\": \"ramp\"|\"hold\"|\"release\"|\"safe\"}`, \
e-stop, and the execution journal. Every bridge route needs `Authorization: Bearer TOKEN` of a credential \
of its role (a rig's own credential for its socket, an operator's for the rest; any for the e-stop; 403 `forbidden` \
otherwise); without a configured credential they answer 503 `bridge_disabled`."),
    ),
    components(schemas(ErrorBody)),
    modifiers(&BridgeSecurity)
)]
struct ApiDoc;

/// Declares the bridge's bearer-token scheme (`bridge_token`).
struct BridgeSecurity;

impl utoipa::Modify for BridgeSecurity {
    fn modify(&self, openapi: &mut utoipa::openapi::OpenApi) {
        use utoipa::openapi::security::{HttpAuthScheme, HttpBuilder, SecurityScheme};
        let components = openapi.components.get_or_insert_with(Default::default);
        components.add_security_scheme(
            "bridge_token",
            SecurityScheme::Http(
                HttpBuilder::new()
                    .scheme(HttpAuthScheme::Bearer)
                    .description(Some(
                        "A token of the server's credentials file (an operator's or a rig's), or its MUSCULOPLAN_BRIDGE_TOKEN",
                    ))
                    .build(),
            ),
        );
    }
}

/// Every documented route, with its handler.
pub fn routes() -> OpenApiRouter<AppState> {
    OpenApiRouter::with_openapi(ApiDoc::openapi())
        .routes(routes!(super::plan::plan))
        .routes(routes!(super::robustness::robustness))
        .routes(routes!(super::calibrate::calibrate))
        .routes(routes!(super::calibrate::experiment))
        .routes(routes!(super::batch::batch))
        .routes(routes!(super::potential::potential))
        .routes(routes!(super::plot::plot))
        .routes(routes!(super::scenarios::defaults))
        .routes(routes!(super::scenarios::list))
        .routes(routes!(super::scenarios::get))
        .routes(routes!(super::health::healthz))
        .routes(routes!(super::health::readyz))
        .routes(routes!(super::metrics::metrics))
        .routes(routes!(openapi_json))
        .merge(super::bridge::routes())
}

/// The document.
pub fn openapi() -> utoipa::openapi::OpenApi {
    routes().split_for_parts().1
}

/// The document as YAML: the content of the committed `openapi.yaml`.
pub fn yaml() -> String {
    // Serialising a document built from static types cannot fail; an empty
    // string would make the sync test fail loudly.
    openapi().to_yaml().unwrap_or_default()
}

/// This OpenAPI 3.1 document (also what `/docs` renders).
#[utoipa::path(
    get,
    path = "/openapi.json",
    tag = "operations",
    responses((status = 200, description = "OpenAPI 3.1 document", content_type = "application/json", body = Object))
)]
pub async fn openapi_json() -> impl IntoResponse {
    static JSON: OnceLock<String> = OnceLock::new();
    let body = JSON.get_or_init(|| openapi().to_json().unwrap_or_default());
    ([(header::CONTENT_TYPE, "application/json")], body.as_str())
}

/// One documented error response: status from [`status_of`], the
/// [`ErrorBody`] schema, and a realistic example.
fn error_response(
    responses: &mut BTreeMap<String, RefOr<Response>>,
    description: &str,
    examples: &[(ErrorCode, Option<&str>, &str)],
) {
    let Some(&(first, ..)) = examples.first() else {
        return;
    };
    let status = status_of(first);
    let mut content =
        ContentBuilder::new().schema(Some(Ref::from_schema_name(ErrorBody::name().as_ref())));
    let bodies: Vec<_> = examples
        .iter()
        .map(|&(code, field, message)| {
            let mut detail = json!({"code": code.as_str(), "message": message});
            if let Some(f) = field {
                detail["field"] = json!(f);
            }
            // Examples are keyed by name: a second example of one code is
            // told apart by its field.
            let name = match field {
                Some(f) if examples.iter().filter(|e| e.0 == code).count() > 1 => {
                    format!("{}_{f}", code.as_str())
                }
                _ => code.as_str().to_owned(),
            };
            (name, json!({ "error": detail }))
        })
        .collect();
    if let [(_, only)] = bodies.as_slice() {
        content = content.example(Some(only.clone()));
    } else {
        content = content.examples_from_iter(bodies.into_iter().map(|(name, value)| {
            (
                name,
                utoipa::openapi::example::ExampleBuilder::new()
                    .value(Some(value))
                    .build(),
            )
        }));
    }
    let mut response = ResponseBuilder::new()
        .description(description)
        .content("application/json", content.build());
    if first == ErrorCode::Overloaded {
        response = response.header(
            "Retry-After",
            utoipa::openapi::HeaderBuilder::new()
                .schema(Some(
                    utoipa::openapi::ObjectBuilder::new()
                        .schema_type(utoipa::openapi::Type::Integer),
                ))
                .description(Some("Seconds to wait before retrying"))
                .build(),
        );
    }
    responses.insert(status.as_u16().to_string(), response.build().into());
}

/// The errors of every route that takes a JSON body and computes.
pub struct JsonBodyErrors;

impl IntoResponses for JsonBodyErrors {
    fn responses() -> BTreeMap<String, RefOr<Response>> {
        let mut r = BTreeMap::new();
        error_response(
            &mut r,
            "Malformed JSON",
            &[(
                ErrorCode::InvalidJson,
                None,
                "EOF while parsing an object at line 1 column 19",
            )],
        );
        error_response(
            &mut r,
            "Body larger than the server's limit (`--body-limit`)",
            &[(
                ErrorCode::PayloadTooLarge,
                None,
                "request body exceeds the limit of 1048576 bytes",
            )],
        );
        error_response(
            &mut r,
            "Missing or non-JSON Content-Type, or a Content-Encoding other than gzip",
            &[
                (
                    ErrorCode::UnsupportedMediaType,
                    None,
                    "expected a body with Content-Type: application/json",
                ),
                (
                    ErrorCode::UnsupportedMediaType,
                    Some("Content-Encoding"),
                    "Content-Encoding \"br\" is not supported; send the body uncompressed or as gzip",
                ),
            ],
        );
        error_response(
            &mut r,
            "The body did not arrive in time (a client that stalls half-way)",
            &[(
                ErrorCode::RequestTimeout,
                None,
                "the request was not completed in time",
            )],
        );
        error_response(
            &mut r,
            "Well-formed but invalid or infeasible: `field` names the culprit",
            &[
                (
                    ErrorCode::InvalidRequest,
                    Some("sample"),
                    "unknown field `sample`, expected one of `arm`, `start`, `goal`, ...",
                ),
                (
                    ErrorCode::Unreachable,
                    Some("goal"),
                    "point [0.9, 0] is at distance 0.9000 m from the shoulder; reachable (non-singular) distances are 0.0820..0.5480 m",
                ),
                (
                    ErrorCode::OutOfRange,
                    Some("arrival_time"),
                    "arrival_time must be in 0.001..=60 s",
                ),
                (
                    ErrorCode::NotFinite,
                    Some("goal[0]"),
                    "number out of range at line 1 column 37",
                ),
                (
                    ErrorCode::Infeasible,
                    Some("v_max"),
                    "no tension satisfies v_min ≤ v ≤ v_max",
                ),
            ],
        );
        error_response(
            &mut r,
            "A requested feature is not available in this build",
            &[(
                ErrorCode::NotImplemented,
                Some("solver"),
                "this solver is not available",
            )],
        );
        error_response(
            &mut r,
            "Compute pool and queue full: retry after `Retry-After` seconds",
            &[(
                ErrorCode::Overloaded,
                None,
                "all 2 workers are busy and the queue of 64 is full; retry later",
            )],
        );
        error_response(
            &mut r,
            "The computation exceeded the server's limit (`--timeout-ms`)",
            &[(
                ErrorCode::Timeout,
                None,
                "the computation did not finish within 30000 ms",
            )],
        );
        error_response(
            &mut r,
            "Server fault (details are in the server log, never in the response)",
            &[(ErrorCode::Internal, None, "internal server error")],
        );
        r
    }
}

/// The error of `POST /v1/plot/{kind}` for a kind that does not exist.
pub struct UnknownPlotKind;

impl IntoResponses for UnknownPlotKind {
    fn responses() -> BTreeMap<String, RefOr<Response>> {
        let mut r = BTreeMap::new();
        error_response(
            &mut r,
            "No such figure",
            &[(
                ErrorCode::NotFound,
                Some("kind"),
                "unknown plot kind `fig7`; expected one of path, timeseries, tension, potential, robustness",
            )],
        );
        r
    }
}

/// The error of a lookup by name.
pub struct NotFoundError;

impl IntoResponses for NotFoundError {
    fn responses() -> BTreeMap<String, RefOr<Response>> {
        let mut r = BTreeMap::new();
        error_response(
            &mut r,
            "No such preset",
            &[(
                ErrorCode::NotFound,
                Some("name"),
                "no scenario `fig5`; known: fig4, table3-a, ...",
            )],
        );
        r
    }
}
