//! Request bodies: [`ApiJson`], the JSON extractor every POST route uses.
//!
//! It replaces axum's `Json`, whose rejections are plain text, with the
//! error object of docs/model.md §17:
//! - no or wrong `Content-Type` → 415 `unsupported_media_type`;
//! - `Content-Encoding: gzip` is decompressed, bounded by the same body
//!   limit on the decompressed size (a small zip bomb is a 413, not 1 GB of
//!   memory); any other encoding → 415 naming it;
//! - body over the limit → 413 `payload_too_large`;
//! - then [`decode_object`], shared with the CLI so that the same bytes give
//!   the same error: not JSON (syntax, truncated, trailing bytes, a number
//!   beyond `f64`) → 400 `invalid_json`; JSON of the wrong shape (unknown
//!   field, wrong type, missing field) → 422 `invalid_request` with the path
//!   of the field (`arm.muscles[2].origin.body`).

use std::io::Read;

use axum::body::Bytes;
use axum::extract::{FromRequest, Request};
use axum::http::{HeaderValue, StatusCode, header};
use axum::response::{IntoResponse, Response};
use serde::Serialize;
use serde::de::DeserializeOwned;

use super::error::ApiError;
use musculoplan_api::ErrorCode;
use musculoplan_api::decode::decode_object;
use musculoplan_api::finite::non_finite;

use crate::error::Error;

/// The largest request body \[bytes\], compressed or not, as a request
/// extension: the router sets it from the server's configuration, so the
/// decompressed size obeys the same limit as the transferred one.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct BodyLimit(pub usize);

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
            return Err(not_json());
        }
        let gzip = is_gzip(request.headers())?;
        let limit = request.extensions().get::<BodyLimit>().map(|l| l.0);
        let bytes = Bytes::from_request(request, state)
            .await
            .map_err(|rejection| {
                if rejection.status() == StatusCode::PAYLOAD_TOO_LARGE {
                    too_large()
                } else {
                    ApiError::new(
                        ErrorCode::InvalidJson,
                        format!("could not read the request body: {rejection}"),
                    )
                }
            })?;
        let bytes = if gzip {
            gunzip(&bytes, limit.unwrap_or(usize::MAX))?.into()
        } else {
            bytes
        };
        Ok(ApiJson(decode_object(&bytes).map_err(Error::from_detail)?))
    }
}

/// The refusal of a body not declared as JSON.
pub fn not_json() -> ApiError {
    ApiError::new(
        ErrorCode::UnsupportedMediaType,
        "expected a body with Content-Type: application/json",
    )
}

/// The refusal of a body in an encoding the server cannot decode
/// (`encoding` as the `Content-Encoding` header gives it).
pub fn unsupported_encoding(encoding: &str) -> ApiError {
    ApiError(Error::field(
        ErrorCode::UnsupportedMediaType,
        "Content-Encoding",
        format!(
            "Content-Encoding {encoding:?} is not supported; send the body uncompressed or as gzip"
        ),
    ))
}

fn too_large() -> ApiError {
    ApiError::new(
        ErrorCode::PayloadTooLarge,
        "request body exceeds the server's limit",
    )
}

/// Whether the body is gzip-compressed; an encoding the server cannot
/// decode is refused by name rather than read as garbage JSON.
fn is_gzip(headers: &axum::http::HeaderMap) -> Result<bool, ApiError> {
    let Some(value) = headers.get(header::CONTENT_ENCODING) else {
        return Ok(false);
    };
    let encoding = value.to_str().unwrap_or("").trim().to_ascii_lowercase();
    match encoding.as_str() {
        "identity" | "" => Ok(false),
        "gzip" | "x-gzip" => Ok(true),
        _ => Err(unsupported_encoding(value.to_str().unwrap_or("(not text)"))),
    }
}

/// Decompresses a gzip body, reading at most `limit` bytes of output: the
/// limit bounds memory and time whatever the compression ratio.
fn gunzip(bytes: &[u8], limit: usize) -> Result<Vec<u8>, ApiError> {
    let mut out = Vec::new();
    let cap = u64::try_from(limit).unwrap_or(u64::MAX).saturating_add(1);
    flate2::read::GzDecoder::new(bytes)
        .take(cap)
        .read_to_end(&mut out)
        .map_err(|e| {
            ApiError(Error::field(
                ErrorCode::InvalidJson,
                "Content-Encoding",
                format!("the body is not valid gzip: {e}"),
            ))
        })?;
    if out.len() > limit {
        return Err(too_large());
    }
    Ok(out)
}

/// A response body already serialised to JSON. Handlers build it inside
/// the compute job, so that encoding a large answer (a 10⁶-cell grid is
/// 16 MB of JSON) happens on a worker, not on the async runtime.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct JsonBody(Vec<u8>);

impl JsonBody {
    /// Serialise `value`; a failure is a server fault (logged, not shown),
    /// and so is an answer holding a NaN or an infinity ([`finite_answer`]).
    pub fn encode<T: Serialize>(value: &T) -> Result<Self, ApiError> {
        finite_answer(value)?;
        serde_json::to_vec(value)
            .map(JsonBody)
            .map_err(|e| ApiError::internal(format_args!("cannot encode the response: {e}")))
    }
}

/// Checks that `value` holds only finite numbers. serde_json would write a
/// NaN or an infinity as `null`; validation keeps every accepted request's
/// answer finite, so one is a server fault: logged with its path in the
/// answer, and answered 500 `internal`.
pub fn finite_answer<T: Serialize + ?Sized>(value: &T) -> Result<(), ApiError> {
    match non_finite(value) {
        None => Ok(()),
        Some(at) => Err(ApiError::internal(format_args!(
            "the answer has a non-finite number at `{at}`"
        ))),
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
    fn an_answer_with_a_non_finite_number_is_an_internal_error_never_a_null() {
        let answer = serde_json::json!({"std": [0.001, 0.002]});
        assert_eq!(finite_answer(&answer), Ok(()));
        assert!(JsonBody::encode(&answer).is_ok());
        let nan = vec![[0.001, f64::NAN]];
        let e = JsonBody::encode(&nan).unwrap_err();
        assert_eq!(e.0.code, ErrorCode::Internal);
        assert_eq!(e.0.field, None);
        // What serde_json alone would have sent.
        assert_eq!(serde_json::to_string(&nan).unwrap(), "[[0.001,null]]");
        let infinite = (1.0, f64::INFINITY);
        assert_eq!(
            finite_answer(&infinite).unwrap_err().0.code,
            ErrorCode::Internal
        );
    }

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
