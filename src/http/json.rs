//! Request bodies: [`ApiJson`], the JSON extractor every POST route uses.
//!
//! It replaces axum's `Json`, whose rejections are plain text, with the
//! error object of design.md §7:
//! - no or wrong `Content-Type` → 415 `unsupported_media_type`;
//! - body over the limit → 413 `payload_too_large`;
//! - not JSON (syntax, truncated, trailing bytes) → 400 `invalid_json`;
//! - JSON of the wrong shape (unknown field, wrong type, missing field) →
//!   422 `invalid_request` with the path of the field (`arm.muscles[2].at`);
//! - a number too large for `f64` (`1e999`, JSON's only way to spell an
//!   infinity) → 422 `not_finite` with its path.

use axum::body::Bytes;
use axum::extract::{FromRequest, Request};
use axum::http::{StatusCode, header};
use serde::de::DeserializeOwned;

use super::error::ApiError;
use crate::error::{Error, ErrorCode};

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
        Ok(ApiJson(decode(&bytes)?))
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
    let essence = ct.split(';').next().unwrap_or("").trim().to_ascii_lowercase();
    essence == "application/json"
        || (essence.starts_with("application/") && essence.ends_with("+json"))
}

/// Decode one JSON document into `T`, classifying failures as the wire
/// contract demands (see the module docs). Shared by every JSON entry point
/// so that the CLI and HTTP report the same error for the same bytes.
pub fn decode<T: DeserializeOwned>(bytes: &[u8]) -> Result<T, Error> {
    let mut de = serde_json::Deserializer::from_slice(bytes);
    let value = serde_path_to_error::deserialize(&mut de).map_err(|e| {
        let path = e.path().to_string();
        classify(e.into_inner(), &path)
    })?;
    de.end().map_err(|e| classify(e, "."))?;
    Ok(value)
}

fn classify(e: serde_json::Error, path: &str) -> Error {
    use serde_json::error::Category;
    let message = e.to_string();
    let field = field_path(path, &message);
    let code = match e.classify() {
        // serde_json reports an out-of-range number as a syntax error, but
        // the document is well-formed: the value is what is wrong.
        Category::Syntax if message.starts_with("number out of range") => ErrorCode::NotFinite,
        Category::Syntax | Category::Eof | Category::Io => ErrorCode::InvalidJson,
        Category::Data => ErrorCode::InvalidRequest,
    };
    let field = match code {
        ErrorCode::InvalidJson => None,
        _ => field,
    };
    Error {
        code,
        field,
        message,
    }
}

/// The request field an error is about: serde_path_to_error's path (`.` at
/// the root), completed by the field name serde puts in the message of a
/// missing field, which the path cannot contain yet.
fn field_path(path: &str, message: &str) -> Option<String> {
    let base = if path == "." { "" } else { path };
    let named = message
        .strip_prefix("missing field `")
        .and_then(|rest| rest.split('`').next());
    match (base, named) {
        ("", None) => None,
        ("", Some(name)) => Some(name.to_owned()),
        (base, Some(name)) => Some(format!("{base}.{name}")),
        (base, None) => Some(base.to_owned()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use musculoplan_api::PlanRequest;

    fn err(body: &str) -> Error {
        decode::<PlanRequest>(body.as_bytes()).unwrap_err()
    }

    #[test]
    fn a_valid_body_decodes_like_serde_json() {
        let body = r#"{"start":[0.2,0.4],"goal":[-0.2,0.2],"samples":8}"#;
        let ours: PlanRequest = decode(body.as_bytes()).unwrap();
        let theirs: PlanRequest = serde_json::from_str(body).unwrap();
        assert_eq!(ours, theirs);
    }

    #[test]
    fn syntax_errors_are_invalid_json_without_a_field() {
        for body in [
            r#"{"start":[0.2,0.4],"#,
            r#"{"start": NaN}"#,
            "",
            r#"{"start":[0.2,0.4],"goal":[0,0.3]} trailing"#,
        ] {
            let e = err(body);
            assert_eq!(e.code, ErrorCode::InvalidJson, "{body}: {e}");
            assert_eq!(e.field, None, "{body}");
        }
    }

    #[test]
    fn shape_errors_name_the_field() {
        let cases = [
            (r#"{"start":[0.2,0.4],"goal":[0,0.3],"sample":4}"#, "sample"),
            (r#"{"start":[0.2,0.4],"goal":[0,"x"]}"#, "goal[1]"),
            (r#"{"start":[0.2,0.4]}"#, "goal"),
            (r#"{"start":[0.2,0.4],"goal":[0,0.3],"samples":-1}"#, "samples"),
            (
                r#"{"start":[0.2,0.4],"goal":[0,0.3],"arm":{"links":[{"mass":1}]}}"#,
                "arm.links[0].length",
            ),
            (
                r#"{"start":[0.2,0.4],"goal":[0,0.3],"arm":{"muscles":[{"name":"m1","origin":{"body":0,"at":[0,0]},"insertion":{"body":1}}]}}"#,
                "arm.muscles[0].insertion.at",
            ),
            (r#"{"start":[0.2,0.4],"goal":[0,0.3],"method":"fast"}"#, "method"),
            (r#"{"start":[0.2,0.4],"goal":[0,0.3],"v_max":[1,2]}"#, "v_max"),
        ];
        for (body, field) in cases {
            let e = err(body);
            assert_eq!(e.code, ErrorCode::InvalidRequest, "{body}: {e}");
            assert_eq!(e.field.as_deref(), Some(field), "{body}: {e}");
        }
    }

    #[test]
    fn an_infinite_number_is_not_finite_at_its_path() {
        let e = err(r#"{"start":[0.2,0.4],"goal":[1e999,0.3]}"#);
        assert_eq!(e.code, ErrorCode::NotFinite, "{e}");
        assert_eq!(e.field.as_deref(), Some("goal[0]"));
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
