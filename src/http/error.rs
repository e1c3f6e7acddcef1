//! Error responses: the one mapping [`ErrorCode`] → HTTP status, and the
//! guards that keep every error body the JSON object of docs/model.md §17.
//!
//! Server faults (a panic, a worker that died) are logged with their
//! details and answered with a bare `internal` error: internals are never
//! shown to clients.

use std::any::Any;

use axum::Json;
use axum::body::Body;
use axum::extract::{Request, State};
use axum::http::{HeaderValue, StatusCode, header};
use axum::middleware::Next;
use axum::response::{IntoResponse, Response};

use musculoplan_api::ErrorCode;

use crate::error::Error;

/// Seconds a client should wait before retrying an overloaded server.
pub const RETRY_AFTER_SECONDS: u32 = 1;

/// The HTTP status of each error class. Exhaustive on purpose: a new
/// [`ErrorCode`] does not compile until it has a status here.
pub fn status_of(code: ErrorCode) -> StatusCode {
    match code {
        ErrorCode::InvalidJson | ErrorCode::BadRequest => StatusCode::BAD_REQUEST,
        ErrorCode::InvalidRequest
        | ErrorCode::OutOfRange
        | ErrorCode::NotFinite
        | ErrorCode::Unreachable
        | ErrorCode::Singular
        | ErrorCode::InvalidArrangement
        | ErrorCode::Infeasible
        // A solver or integrator failing on a well-formed request is a
        // property of that request (ill-conditioned, too stiff): retrying
        // does not help, so it is the client's 422, not a server fault.
        | ErrorCode::SolverFailed
        | ErrorCode::SimulationFailed => StatusCode::UNPROCESSABLE_ENTITY,
        ErrorCode::NotImplemented => StatusCode::NOT_IMPLEMENTED,
        ErrorCode::PayloadTooLarge => StatusCode::PAYLOAD_TOO_LARGE,
        ErrorCode::UnsupportedMediaType => StatusCode::UNSUPPORTED_MEDIA_TYPE,
        ErrorCode::NotFound => StatusCode::NOT_FOUND,
        ErrorCode::MethodNotAllowed => StatusCode::METHOD_NOT_ALLOWED,
        ErrorCode::RequestTimeout => StatusCode::REQUEST_TIMEOUT,
        ErrorCode::Overloaded => StatusCode::SERVICE_UNAVAILABLE,
        ErrorCode::Timeout => StatusCode::GATEWAY_TIMEOUT,
        ErrorCode::Internal => StatusCode::INTERNAL_SERVER_ERROR,
        // The motor bridge: off without a token, or out of rig slots, is the
        // server's state, not the request's; a rig's own state (connected,
        // busy) or the e-stop latch is a conflict the client can resolve.
        ErrorCode::BridgeDisabled | ErrorCode::TooManyRigs => StatusCode::SERVICE_UNAVAILABLE,
        ErrorCode::Unauthorized => StatusCode::UNAUTHORIZED,
        ErrorCode::Forbidden => StatusCode::FORBIDDEN,
        // The client's own bound, not the server's state.
        ErrorCode::TooManySessions => StatusCode::TOO_MANY_REQUESTS,
        ErrorCode::RigConnected
        | ErrorCode::RigNotConnected
        | ErrorCode::RigBusy
        | ErrorCode::EstopLatched => StatusCode::CONFLICT,
        ErrorCode::InvalidRig => StatusCode::BAD_REQUEST,
        ErrorCode::UpgradeRequired => StatusCode::UPGRADE_REQUIRED,
    }
}

/// An error as an HTTP response.
#[derive(Debug, Clone, PartialEq)]
pub struct ApiError(pub Error);

impl ApiError {
    /// An error without a field.
    pub fn new(code: ErrorCode, message: impl Into<String>) -> Self {
        ApiError(Error {
            code,
            field: None,
            message: message.into(),
        })
    }

    /// A server fault: `detail` goes to the log, the client sees
    /// [`internal_error`].
    pub fn internal(detail: impl std::fmt::Display) -> Self {
        tracing::error!(%detail, "internal error");
        ApiError(internal_error())
    }
}

impl From<Error> for ApiError {
    fn from(e: Error) -> Self {
        ApiError(e)
    }
}

impl From<super::pool::PoolError> for ApiError {
    fn from(e: super::pool::PoolError) -> Self {
        ApiError::new(e.code(), e.to_string())
    }
}

impl From<crate::bridge::server::hub::HubError> for ApiError {
    fn from(e: crate::bridge::server::hub::HubError) -> Self {
        match e.into_error() {
            Ok(e) => ApiError(e),
            Err(fault) => ApiError::internal(format_args!("bridge journal: {fault}")),
        }
    }
}

/// What a client sees of a server fault: no details.
pub fn internal_error() -> Error {
    Error {
        code: ErrorCode::Internal,
        field: None,
        message: "internal server error".to_owned(),
    }
}

/// The challenge of a 401 (RFC 9110 requires one): the bridge's bearer token.
pub const BRIDGE_CHALLENGE: &str = "Bearer realm=\"musculoplan-bridge\"";

impl IntoResponse for ApiError {
    fn into_response(self) -> Response {
        let status = status_of(self.0.code);
        let mut response = (status, Json(self.0.to_body())).into_response();
        match self.0.code {
            ErrorCode::Overloaded => {
                response
                    .headers_mut()
                    .insert(header::RETRY_AFTER, HeaderValue::from(RETRY_AFTER_SECONDS));
            }
            ErrorCode::Unauthorized => {
                response.headers_mut().insert(
                    header::WWW_AUTHENTICATE,
                    HeaderValue::from_static(BRIDGE_CHALLENGE),
                );
            }
            _ => {}
        }
        response
    }
}

/// Fallback for paths no route matches.
pub async fn not_found(request: Request) -> ApiError {
    ApiError::new(
        ErrorCode::NotFound,
        format!("no route for {} {}", request.method(), request.uri().path()),
    )
}

/// [`tower_http::catch_panic`] handler: log the payload, answer a bare 500.
pub fn panic_response(payload: Box<dyn Any + Send + 'static>) -> Response {
    let detail = payload
        .downcast_ref::<String>()
        .map(String::as_str)
        .or_else(|| payload.downcast_ref::<&str>().copied())
        .unwrap_or("non-string panic payload");
    ApiError::internal(format_args!("handler panicked: {detail}")).into_response()
}

/// Middleware: an error response whose body is not JSON (axum's empty 405,
/// tower-http's plain-text 413 or empty 408, ...) is replaced by the error
/// object for its status. Headers such as `Allow` are kept.
pub async fn json_errors(
    State(body_limit): State<usize>,
    request: Request,
    next: Next,
) -> Response {
    let method = request.method().clone();
    let path = request.uri().path().to_owned();
    let response = next.run(request).await;
    let status = response.status();
    let is_json = response
        .headers()
        .get(header::CONTENT_TYPE)
        .and_then(|v| v.to_str().ok())
        .is_some_and(|ct| ct.starts_with("application/json"));
    if !(status.is_client_error() || status.is_server_error()) || is_json {
        return response;
    }
    let body = error_for_status(status, &method, &path, body_limit).to_body();
    let (mut parts, _) = response.into_parts();
    parts.headers.remove(header::CONTENT_LENGTH);
    parts.headers.remove(header::CONTENT_ENCODING);
    parts.headers.insert(
        header::CONTENT_TYPE,
        HeaderValue::from_static("application/json"),
    );
    // `status` stays what the inner layer chose; only the body changes.
    let bytes = serde_json::to_vec(&body).unwrap_or_default();
    Response::from_parts(parts, Body::from(bytes))
}

/// The error object that replaces a non-JSON error response of `status`
/// to `method path` (`body_limit` is the server's, for a 413).
pub fn error_for_status(
    status: StatusCode,
    method: &axum::http::Method,
    path: &str,
    body_limit: usize,
) -> Error {
    let (code, message) = match status {
        StatusCode::NOT_FOUND => (ErrorCode::NotFound, format!("no route for {method} {path}")),
        StatusCode::METHOD_NOT_ALLOWED => (
            ErrorCode::MethodNotAllowed,
            format!("{path} does not accept {method}"),
        ),
        StatusCode::PAYLOAD_TOO_LARGE => (
            ErrorCode::PayloadTooLarge,
            format!("request body exceeds the limit of {body_limit} bytes"),
        ),
        StatusCode::REQUEST_TIMEOUT => (
            ErrorCode::RequestTimeout,
            "the request was not completed in time".to_owned(),
        ),
        StatusCode::UNSUPPORTED_MEDIA_TYPE => return super::json::not_json().0,
        StatusCode::SERVICE_UNAVAILABLE => (
            ErrorCode::Overloaded,
            "the server is busy; retry later".to_owned(),
        ),
        StatusCode::GATEWAY_TIMEOUT => (
            ErrorCode::Timeout,
            "the computation did not finish in time".to_owned(),
        ),
        s if s.is_server_error() => {
            tracing::error!(status = s.as_u16(), "non-JSON server error replaced");
            return internal_error();
        }
        StatusCode::BAD_REQUEST => (
            ErrorCode::BadRequest,
            "the request line or a path parameter is malformed".to_owned(),
        ),
        s => (
            ErrorCode::InvalidRequest,
            s.canonical_reason().unwrap_or("invalid request").to_owned(),
        ),
    };
    ApiError::new(code, message).0
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn overloaded_carries_retry_after_and_the_error_object() {
        let r = ApiError::new(ErrorCode::Overloaded, "busy").into_response();
        assert_eq!(r.status(), StatusCode::SERVICE_UNAVAILABLE);
        assert_eq!(r.headers()[header::RETRY_AFTER], "1");
        assert_eq!(r.headers()[header::CONTENT_TYPE], "application/json");
    }

    #[test]
    fn client_errors_are_4xx_and_faults_5xx() {
        use ErrorCode::*;
        let faults = [
            NotImplemented,
            Overloaded,
            Timeout,
            Internal,
            BridgeDisabled,
            TooManyRigs,
        ];
        for c in ErrorCode::ALL {
            if faults.contains(&c) {
                assert!(status_of(c).is_server_error(), "{c}");
            } else {
                assert!(status_of(c).is_client_error(), "{c}");
            }
        }
    }
}
