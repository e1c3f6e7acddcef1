//! Request bodies: [`ApiJson`], the JSON extractor every POST route uses.
//!
//! It replaces axum's `Json`, whose rejections are plain text, with the
//! error object of docs/model.md §17:
//! - no or wrong `Content-Type` → 415 `unsupported_media_type`;
//! - body over the limit → 413 `payload_too_large`;
//! - then [`decode_json`], shared with the CLI so that the same bytes give
//!   the same error: not JSON (syntax, truncated, trailing bytes, a number
//!   beyond `f64`) → 400 `invalid_json`; JSON of the wrong shape (unknown
//!   field, wrong type, missing field) → 422 `invalid_request` with the path
//!   of the field (`arm.muscles[2].origin.body`).

use axum::body::Bytes;
use axum::extract::{FromRequest, Request};
use axum::http::{HeaderValue, StatusCode, header};
use axum::response::{IntoResponse, Response};
use serde::Serialize;
use serde::de::DeserializeOwned;

use super::error::ApiError;
use crate::error::{ErrorCode, decode_json};

/// A JSON request body decoded into `T`, or an [`ApiError`].
#[derive(Debug, Clone, Copy, Default)]
pub struct ApiJson<T>(pub T);

impl<S, T> FromRequest<S> for ApiJson<T>
where
    S: Send + Sync,
    T: DeserializeOwned,
{
    type Rejection = ApiError;

    async fn from_request(request: Request, state: &S) -> Result<Self, ApiError> {
        if !is_json(request.headers()) {
            return Err(ApiError::new(
                ErrorCode::UnsupportedMediaType,
                "expected a body with Content-Type: application/json",
            ));
        }
        let bytes = Bytes::from_request(request, state)
            .await
            .map_err(|rejection| {
                if rejection.status() == StatusCode::PAYLOAD_TOO_LARGE {
                    ApiError::new(
                        ErrorCode::PayloadTooLarge,
                        "request body exceeds the server's limit",
                    )
                } else {
                    ApiError::new(
                        ErrorCode::InvalidJson,
                        format!("could not read the request body: {rejection}"),
                    )
                }
            })?;
        Ok(ApiJson(decode_json(&bytes)?))
    }
}

/// A response body already serialised to JSON. Handlers build it inside
/// the compute job, so that encoding a large answer (a 10⁶-cell grid is
/// 16 MB of JSON) happens on a worker, not on the async runtime.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct JsonBody(Vec<u8>);

impl JsonBody {
    /// Serialise `value`; a failure is a server fault (logged, not shown).
    pub fn encode<T: Serialize>(value: &T) -> Result<Self, ApiError> {
        serde_json::to_vec(value)
            .map(JsonBody)
            .map_err(|e| ApiError::internal(format_args!("cannot encode the response: {e}")))
    }
}

impl IntoResponse for JsonBody {
    fn into_response(self) -> Response {
        (
            [(
                header::CONTENT_TYPE,
                HeaderValue::from_static("application/json"),
            )],
            self.0,
        )
            .into_response()
    }
}

/// `application/json` or any `application/*+json`, parameters (charset) allowed.
fn is_json(headers: &axum::http::HeaderMap) -> bool {
    let Some(ct) = headers
        .get(header::CONTENT_TYPE)
        .and_then(|v| v.to_str().ok())
    else {
        return false;
    };
    let essence = ct
        .split(';')
        .next()
        .unwrap_or("")
        .trim()
        .to_ascii_lowercase();
    essence == "application/json"
        || (essence.starts_with("application/") && essence.ends_with("+json"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn content_types() {
        let mut h = axum::http::HeaderMap::new();
        assert!(!is_json(&h));
        for (ct, ok) in [
            ("application/json", true),
            ("application/json; charset=utf-8", true),
            ("Application/JSON", true),
            ("application/problem+json", true),
            ("text/plain", false),
            ("application/x-www-form-urlencoded", false),
            ("application/jsonx", false),
        ] {
            h.insert(header::CONTENT_TYPE, ct.parse().unwrap());
            assert_eq!(is_json(&h), ok, "{ct}");
        }
    }
}
