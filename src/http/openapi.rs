//! The OpenAPI 3.1 document, generated from the handlers themselves
//! (utoipa-axum registers a route and its documentation in one call, so the
//! two cannot drift), served at `/openapi.json` and committed as
//! `openapi.yaml` (`cargo run -- openapi > openapi.yaml` regenerates it;
//! a test fails when the committed file is stale).

use std::sync::OnceLock;

use axum::http::header;
use axum::response::IntoResponse;
use musculoplan_api::ErrorBody;
use utoipa::OpenApi;
use utoipa_axum::router::OpenApiRouter;
use utoipa_axum::routes;

use super::AppState;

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
    let mut doc = routes().split_for_parts().1;
    per_muscle_arrays(&mut doc);
    doc
}

/// States the length of the per-muscle alternative of the unions `Bound`
/// (`v_max`, `v_min`) and `Terminal` (a `k_e`): six numbers, m1..m6, as
/// their decoders require. utoipa writes `[f64; 6]` as an array of any
/// length and takes no length on an enum variant's field.
fn per_muscle_arrays(doc: &mut utoipa::openapi::OpenApi) {
    use utoipa::openapi::RefOr;
    use utoipa::openapi::schema::Schema;
    let Some(components) = doc.components.as_mut() else {
        return;
    };
    for name in ["Bound", "Terminal"] {
        let Some(RefOr::T(Schema::OneOf(union))) = components.schemas.get_mut(name) else {
            continue;
        };
        for form in &mut union.items {
            if let RefOr::T(Schema::Array(six)) = form {
                six.min_items = Some(6);
                six.max_items = Some(6);
            }
        }
    }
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
