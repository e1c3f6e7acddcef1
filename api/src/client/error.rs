//! The one error type of every client call.

use std::time::Duration;

use reqwest::StatusCode;

use crate::{ErrorBody, ErrorDetail};

/// Why a call did not return its typed answer.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ClientError {
    /// The server refused the request: an error status with the service's
    /// error object (`code`, the `field` at fault, `message`).
    #[error("HTTP {status}: {} ({})", .body.error.message, .body.error.code)]
    Api {
        /// The HTTP status (4xx or 5xx).
        status: StatusCode,
        /// The error object, as the server sent it.
        body: ErrorBody,
        /// `Retry-After` of an overloaded server (503 `overloaded`).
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

impl ClientError {
    /// The HTTP status, when the server answered.
    pub fn status(&self) -> Option<StatusCode> {
        match self {
            ClientError::Api { status, .. } | ClientError::Decode { status, .. } => Some(*status),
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
    /// refused the request.
    pub fn code(&self) -> Option<&str> {
        self.detail().map(|d| d.code.as_str())
    }

    /// The request field at fault (`goal`, `arm.muscles[2]`, ...), if the
    /// server named one.
    pub fn field(&self) -> Option<&str> {
        self.detail().and_then(|d| d.field.as_deref())
    }
}
