//! The one error type of every client call.

use std::time::Duration;

use reqwest::StatusCode;
use serde::Deserialize;

use crate::{ErrorBody, ErrorCode, ErrorDetail};

/// Why a call did not return its typed answer.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ClientError {
    /// The server refused the request: an error status with the service's
    /// error object (`code`, the `field` at fault, `message`). Match on
    /// `body.error.code` (or [`ClientError::code`]) to tell refusals apart.
    #[error("HTTP {status}: {} ({})", .body.error.message, .body.error.code)]
    Api {
        /// The HTTP status (4xx or 5xx).
        status: StatusCode,
        /// The error object, as the server sent it.
        body: ErrorBody,
        /// `Retry-After` of an overloaded server (503 `overloaded`).
        retry_after: Option<Duration>,
    },
    /// The server refused the request with an error object whose code this
    /// version of the crate does not know (a newer server's): the refusal
    /// as sent, with its code as the raw string. Handle it as its status
    /// says, or update the crate.
    #[error("HTTP {status}: {message} ({code})")]
    UnknownCode {
        /// The HTTP status (4xx or 5xx).
        status: StatusCode,
        /// The `error.code` string, as the server sent it.
        code: String,
        /// The request field at fault, if the server named one.
        field: Option<String>,
        /// Human-readable reason.
        message: String,
        /// `Retry-After`, if the server sent one.
        retry_after: Option<Duration>,
    },
    /// No answer: the connection failed, timed out or broke.
    #[error("transport: {0}")]
    Transport(#[source] reqwest::Error),
    /// An answer that is not what the contract says: a success body that
    /// is not the route's type, or an error body that is not the error
    /// object (e.g. a proxy's own error page).
    #[error("HTTP {status}: undecodable body: {source}")]
    Decode {
        /// The HTTP status of the answer.
        status: StatusCode,
        /// Why the body did not decode.
        #[source]
        source: serde_json::Error,
    },
    /// The base URL is not an absolute `http` or `https` URL.
    #[error("invalid base URL {url:?}: {reason}")]
    InvalidBaseUrl {
        /// The URL as given.
        url: String,
        /// What is wrong with it.
        reason: String,
    },
}

/// The error object with its code as a plain string, so that a code this
/// crate does not know still reaches the caller.
#[derive(Deserialize)]
struct RawBody {
    error: RawDetail,
}

#[derive(Deserialize)]
struct RawDetail {
    code: String,
    #[serde(default)]
    field: Option<String>,
    message: String,
}

impl ClientError {
    /// The error of a refusal: `bytes` is the body of an error status.
    pub(super) fn refusal(
        status: StatusCode,
        retry_after: Option<Duration>,
        bytes: &[u8],
    ) -> ClientError {
        let RawDetail {
            code,
            field,
            message,
        } = match serde_json::from_slice::<RawBody>(bytes) {
            Ok(raw) => raw.error,
            Err(source) => return ClientError::Decode { status, source },
        };
        match ErrorCode::from_wire(&code) {
            Some(code) => ClientError::Api {
                status,
                body: ErrorDetail {
                    code,
                    field,
                    message,
                }
                .into(),
                retry_after,
            },
            None => ClientError::UnknownCode {
                status,
                code,
                field,
                message,
                retry_after,
            },
        }
    }

    /// The HTTP status, when the server answered.
    pub fn status(&self) -> Option<StatusCode> {
        match self {
            ClientError::Api { status, .. }
            | ClientError::UnknownCode { status, .. }
            | ClientError::Decode { status, .. } => Some(*status),
            ClientError::Transport(e) => e.status(),
            ClientError::InvalidBaseUrl { .. } => None,
        }
    }

    /// The server's error object, when it refused the request.
    pub fn detail(&self) -> Option<&ErrorDetail> {
        match self {
            ClientError::Api { body, .. } => Some(&body.error),
            _ => None,
        }
    }

    /// The error code (`unreachable`, `out_of_range`, ...), when the server
    /// refused the request with a code this crate knows.
    pub fn code(&self) -> Option<ErrorCode> {
        self.detail().map(|d| d.code)
    }

    /// The `error.code` string as sent, when the server refused the
    /// request: known or not.
    pub fn wire_code(&self) -> Option<&str> {
        match self {
            ClientError::Api { body, .. } => Some(body.error.code.as_str()),
            ClientError::UnknownCode { code, .. } => Some(code),
            _ => None,
        }
    }

    /// The request field at fault (`goal`, `arm.muscles[2]`, ...), if the
    /// server named one.
    pub fn field(&self) -> Option<&str> {
        match self {
            ClientError::Api { body, .. } => body.error.field.as_deref(),
            ClientError::UnknownCode { field, .. } => field.as_deref(),
            _ => None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_known_code_is_typed_and_an_unknown_one_kept_as_sent() {
        let status = StatusCode::CONFLICT;
        let known = br#"{"error":{"code":"rig_busy","field":"rig","message":"busy"}}"#;
        let e = ClientError::refusal(status, None, known);
        assert!(matches!(e, ClientError::Api { .. }), "{e:?}");
        assert_eq!(
            (e.code(), e.wire_code(), e.field()),
            (Some(ErrorCode::RigBusy), Some("rig_busy"), Some("rig"))
        );
        let newer = br#"{"error":{"code":"rig_overheated","message":"cooling down"}}"#;
        let e = ClientError::refusal(status, None, newer);
        assert!(matches!(e, ClientError::UnknownCode { .. }), "{e:?}");
        assert_eq!(
            (e.code(), e.wire_code(), e.field(), e.status()),
            (None, Some("rig_overheated"), None, Some(status))
        );
        let page = b"<html>bad gateway</html>";
        let e = ClientError::refusal(StatusCode::BAD_GATEWAY, None, page);
        assert!(matches!(e, ClientError::Decode { .. }), "{e:?}");
    }
}
