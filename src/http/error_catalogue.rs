//! The catalogue of documented errors: each group of errors a route can
//! answer, as OpenAPI examples built from the very errors the decoders,
//! the planner, the pool, the hub and the handlers return, so that a
//! documented code, status and message cannot drift from the served ones.
//! The status of each example is [`status_of`] its code, as for a served
//! error. Every route's `responses(...)` names one of these groups.

use std::collections::BTreeMap;
use std::sync::LazyLock;

use axum::http::{Method, StatusCode};
use musculoplan_api::decode::decode_object;
use musculoplan_api::{Bound, ErrorBody, PlanRequest};
use utoipa::openapi::example::ExampleBuilder;
use utoipa::openapi::response::{Response as DocResponse, ResponseBuilder};
use utoipa::openapi::{ContentBuilder, Ref, RefOr};
use utoipa::{IntoResponses, ToSchema};

use super::Config;
use super::bridge::query::limit_error;
use super::bridge::socket::{missing_upgrade, rig_error};
use super::error::{ApiError, error_for_status, internal_error, status_of};
use super::json::{not_json, unsupported_encoding};
use super::pool::PoolError;
use crate::bridge::server::credentials::Denied;
use crate::bridge::server::hub::{HubError, MAX_RIGS, MAX_SESSIONS_PER_CREDENTIAL};
use crate::bridge::shared::command::CommandError;
use crate::error::{Error, ErrorCode};

type Responses = BTreeMap<String, RefOr<DocResponse>>;

/// A documented response of `code`'s status, with the [`ErrorBody`] schema
/// and, for an overloaded pool, its `Retry-After` header.
fn new_response(description: &str, code: ErrorCode) -> RefOr<DocResponse> {
    let mut response = ResponseBuilder::new().description(description).content(
        "application/json",
        ContentBuilder::new()
            .schema(Some(Ref::from_schema_name(ErrorBody::name().as_ref())))
            .build(),
    );
    if code == ErrorCode::Overloaded {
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
    response.build().into()
}

/// Adds `errors` as examples to the documented responses of their statuses
/// (creating a response, or merging into one that another group of errors
/// already documents).
fn document(responses: &mut Responses, description: &str, errors: &[Error]) {
    for error in errors {
        let key = status_of(error.code).as_u16().to_string();
        let entry = responses
            .entry(key)
            .or_insert_with(|| new_response(description, error.code));
        let RefOr::T(response) = entry else { continue };
        if !response.description.contains(description) {
            response.description = format!("{}; {description}", response.description);
        }
        let Some(RefOr::T(content)) = response.content.get_mut("application/json") else {
            continue;
        };
        if let Some(single) = content.example.take() {
            let name = single["error"]["code"]
                .as_str()
                .unwrap_or("example")
                .to_string();
            content.examples.insert(
                name,
                ExampleBuilder::new().value(Some(single)).build().into(),
            );
        }
        let code = error.code.as_str();
        let value = serde_json::to_value(error.to_body()).unwrap_or_default();
        // Examples are keyed by name: a second example of one code is told
        // apart by its field.
        let name = match &error.field {
            Some(f) if content.examples.contains_key(code) => format!("{code}_{f}"),
            _ => code.to_string(),
        };
        content.examples.insert(
            name,
            ExampleBuilder::new().value(Some(value)).build().into(),
        );
        if content.examples.len() == 1
            && let Some((_, RefOr::T(only))) = content.examples.pop_first()
        {
            content.example = only.value;
        }
    }
}

/// A plan request's refusal by the planner (`None`, and so no example, if
/// it were answered), as `POST /v1/plan` answers it.
fn refused(request: &PlanRequest) -> Option<Error> {
    crate::planner::plan(request).err()
}

/// A body's refusal by the request decoder (`None` if it decoded).
fn undecodable(body: &str) -> Option<Error> {
    decode_object::<PlanRequest>(body.as_bytes())
        .err()
        .map(Error::from_detail)
}

/// The errors of every route that takes a JSON body and computes, built
/// once (the examples plan requests).
static JSON_BODY_ERRORS: LazyLock<Responses> = LazyLock::new(|| {
    let mut r = BTreeMap::new();
    let plan = PlanRequest::new([0.2, 0.4], [-0.2, 0.2]);
    document(
        &mut r,
        "Malformed JSON",
        undecodable(r#"{"start": [0.2, 0.4], "goal": [-0.2, 0.2]} {"#).as_slice(),
    );
    document(
        &mut r,
        "Body larger than the server's limit (`--body-limit`)",
        &[error_for_status(
            StatusCode::PAYLOAD_TOO_LARGE,
            &Method::POST,
            "/v1/plan",
            Config::DEFAULT_BODY_LIMIT,
        )],
    );
    document(
        &mut r,
        "Missing or non-JSON Content-Type, or a Content-Encoding other than gzip",
        &[not_json().0, unsupported_encoding("br").0],
    );
    document(
        &mut r,
        "The body did not arrive in time (a client that stalls half-way)",
        &[error_for_status(
            StatusCode::REQUEST_TIMEOUT,
            &Method::POST,
            "/v1/plan",
            Config::DEFAULT_BODY_LIMIT,
        )],
    );
    document(
        &mut r,
        "Well-formed but invalid or infeasible: `field` names the culprit",
        &[
            undecodable(r#"{"start": [0.2, 0.4], "goal": [-0.2, 0.2], "sample": 4}"#),
            refused(&PlanRequest::new([0.2, 0.4], [0.9, 0.0])),
            refused(&PlanRequest {
                arrival_time: 0.0,
                ..plan.clone()
            }),
            undecodable(r#"{"start": [0.2, 0.4], "goal": [1e999, 0.2]}"#),
            refused(&PlanRequest {
                v_max: Bound::Scalar(1.0),
                simulate: Some(musculoplan_api::Simulate::Enabled(false)),
                ..plan
            }),
        ]
        .into_iter()
        .flatten()
        .collect::<Vec<_>>(),
    );
    // No route of this build refuses a feature; the code is documented as
    // part of the contract.
    document(
        &mut r,
        "A requested feature is not available in this build",
        &[Error::field(
            ErrorCode::NotImplemented,
            "solver",
            "this solver is not available",
        )],
    );
    document(
        &mut r,
        "Compute pool and queue full: retry after `Retry-After` seconds",
        &[ApiError::from(PoolError::Overloaded {
            workers: 2,
            queue: 64,
        })
        .0],
    );
    document(
        &mut r,
        "The computation exceeded the server's limit (`--timeout-ms`)",
        &[ApiError::from(PoolError::Timeout { limit_ms: 30_000 }).0],
    );
    document(
        &mut r,
        "Server fault (details are in the server log, never in the response)",
        &[internal_error()],
    );
    r
});

/// The errors of every route that takes a JSON body and computes.
pub struct JsonBodyErrors;

impl IntoResponses for JsonBodyErrors {
    fn responses() -> Responses {
        JSON_BODY_ERRORS.clone()
    }
}

/// The error of `POST /v1/plot/{kind}` for a kind that does not exist.
pub struct UnknownPlotKind;

impl IntoResponses for UnknownPlotKind {
    fn responses() -> Responses {
        let mut r = BTreeMap::new();
        let unknown = super::plot::parse_kind("fig7").err();
        document(&mut r, "No such figure", unknown.as_slice());
        r
    }
}

/// The error of a lookup by name.
pub struct NotFoundError;

impl IntoResponses for NotFoundError {
    fn responses() -> Responses {
        let mut r = BTreeMap::new();
        let unknown = super::scenarios::unknown_scenario("fig5");
        document(&mut r, "No such preset", &[unknown]);
        r
    }
}

/// Documents refusals of the hub, as the client receives them.
fn document_hub(responses: &mut Responses, description: &str, errors: Vec<HubError>) {
    // A journal fault is never documented with its details: it is `internal`.
    let errors: Vec<Error> = errors
        .into_iter()
        .filter_map(|e| e.into_error().ok())
        .collect();
    document(responses, description, &errors);
}

fn auth_errors(r: &mut Responses) {
    document_hub(
        r,
        "Missing or wrong bearer token",
        vec![HubError::Unauthorized {
            reason: "invalid bridge token",
        }],
    );
    document_hub(
        r,
        "Bridge disabled: no token configured on the server",
        vec![HubError::Disabled],
    );
}

fn operator_errors(r: &mut Responses) {
    auth_errors(r);
    document_hub(
        r,
        "A rig credential: this route needs an operator credential",
        vec![
            Denied::NotOperator {
                id: "lab-arm-1".into(),
            }
            .into(),
        ],
    );
}

/// Errors of the routes any valid credential may call (the e-stop).
pub struct AuthErrors;

impl IntoResponses for AuthErrors {
    fn responses() -> Responses {
        let mut r = BTreeMap::new();
        auth_errors(&mut r);
        r
    }
}

/// Errors of the routes that need an operator credential.
pub struct OperatorErrors;

impl IntoResponses for OperatorErrors {
    fn responses() -> Responses {
        let mut r = BTreeMap::new();
        operator_errors(&mut r);
        r
    }
}

/// Errors of `GET /v1/executions`.
pub struct ListErrors;

impl IntoResponses for ListErrors {
    fn responses() -> Responses {
        let mut r = OperatorErrors::responses();
        document(&mut r, "Invalid query", &[limit_error()]);
        r
    }
}

/// Errors of the WebSocket upgrade.
pub struct SocketErrors;

impl IntoResponses for SocketErrors {
    fn responses() -> Responses {
        let mut r = AuthErrors::responses();
        document(
            &mut r,
            "Missing or invalid rig id",
            &[rig_error("\"lab arm\" is not 1–64 of A–Z a–z 0–9 . _ -")],
        );
        document(
            &mut r,
            "Not a WebSocket upgrade",
            &[missing_upgrade(
                "Connection header did not include 'upgrade'",
            )],
        );
        document_hub(
            &mut r,
            "Not this rig's credential (another rig's, or an operator's)",
            vec![
                Denied::OtherRig {
                    id: "lab-arm-2".into(),
                    own: "lab-arm-2".into(),
                    rig: "lab-arm-1".into(),
                }
                .into(),
            ],
        );
        document_hub(
            &mut r,
            "The credential already holds its most rig sessions",
            vec![HubError::TooManySessions {
                id: "shared-token".into(),
                max: MAX_SESSIONS_PER_CREDENTIAL,
            }],
        );
        document_hub(
            &mut r,
            "The rig already has a controller connected",
            vec![HubError::RigConnected {
                rig: "lab-arm-1".into(),
            }],
        );
        document_hub(
            &mut r,
            "Every rig slot of the server is taken",
            vec![HubError::TooManyRigs { max: MAX_RIGS }],
        );
        r
    }
}

/// Errors of routes naming one execution.
pub struct LookupErrors;

impl IntoResponses for LookupErrors {
    fn responses() -> Responses {
        lookup_errors("execution", HubError::NotFound { id: 42 })
    }
}

/// Errors of an operator's route naming one `what` by its id.
fn lookup_errors(what: &str, not_found: HubError) -> Responses {
    let mut r = OperatorErrors::responses();
    // axum's `Path<u64>` rejection (a JSON body via `json_errors`).
    document(
        &mut r,
        &format!("The {what} id is not an integer in 0..2⁶⁴"),
        &[error_for_status(
            StatusCode::BAD_REQUEST,
            &Method::GET,
            "/v1/executions/x",
            Config::DEFAULT_BODY_LIMIT,
        )],
    );
    document_hub(&mut r, &format!("No such {what}"), vec![not_found]);
    r
}

/// Errors of `POST /v1/executions`: the JSON body's and the planner's (a
/// `plan` is planned first, on the worker pool), and the bridge's.
pub struct ExecutionErrors;

impl IntoResponses for ExecutionErrors {
    fn responses() -> Responses {
        let mut r = JsonBodyErrors::responses();
        operator_errors(&mut r);
        document_hub(
            &mut r,
            "Rig not connected, busy, or e-stop latched",
            vec![
                HubError::RigNotConnected {
                    rig: "lab-arm-1".into(),
                },
                HubError::RigBusy {
                    rig: "lab-arm-1".into(),
                    execution: Some(7),
                },
                HubError::Estopped,
            ],
        );
        document_hub(
            &mut r,
            "Target outside the rig's limits (refused, never clamped), or an invalid rate or duration",
            vec![HubError::Invalid {
                field: "tension".into(),
                message: crate::bridge::shared::safety::LimitError::OutOfRange {
                    what: "target",
                    muscle: 2,
                    value: 604.3,
                    v_min: 0.0,
                    v_max: 500.0,
                }
                .to_string(),
            }],
        );
        document_hub(
            &mut r,
            "A tracking command the rig cannot follow as it is (malformed, a value outside its limits, or faster than its slew limit between frames): refused, never smoothed",
            vec![
                CommandError::Slew {
                    field: "command.terminal".into(),
                    muscle: 1,
                    need: 51285.1,
                    limit: 1800.0,
                    from: 0.5,
                    to: 0.502,
                    rate_hz: 500.0,
                }
                .into(),
                CommandError::Shape {
                    field: "command.t[3]".into(),
                    reason: "0.02 s does not come after t[2] = 0.02 s: instants must increase"
                        .into(),
                }
                .into(),
            ],
        );
        r
    }
}

/// Errors of routes naming one calibration run.
pub struct CalibrationLookupErrors;

impl IntoResponses for CalibrationLookupErrors {
    fn responses() -> Responses {
        lookup_errors("calibration run", HubError::NoCalibration { id: 42 })
    }
}

/// Errors of `POST /v1/calibrations`: the JSON body's and the design's
/// (an `experiment` is designed first, on the worker pool), and the
/// bridge's.
pub struct CalibrationErrors;

impl IntoResponses for CalibrationErrors {
    fn responses() -> Responses {
        let mut r = JsonBodyErrors::responses();
        operator_errors(&mut r);
        document_hub(
            &mut r,
            "Rig not connected, busy or calibrating, or e-stop latched",
            vec![
                HubError::RigNotConnected {
                    rig: "lab-arm-1".into(),
                },
                HubError::RigCalibrating {
                    rig: "lab-arm-1".into(),
                    calibration: 3,
                },
                HubError::Estopped,
            ],
        );
        document_hub(
            &mut r,
            "A tension outside the rig's limits (refused, never clamped)",
            vec![HubError::Invalid {
                field: "tensions[4]".into(),
                message: format!(
                    "tension 5 of 24: {}",
                    crate::bridge::shared::safety::LimitError::OutOfRange {
                        what: "tension",
                        muscle: 2,
                        value: 604.3,
                        v_min: 0.0,
                        v_max: 500.0,
                    }
                ),
            }],
        );
        r
    }
}
