//! Query strings of the bridge routes: [`BridgeQuery`] is axum's
//! [`Query`] with the rejection each query documents (its code, field and
//! message), instead of axum's plain-text 400, so that a malformed query
//! answers the same error object as a well-formed one that fails
//! validation. [`ListQuery`] is the query of both list routes,
//! `GET /v1/executions` and `GET /v1/calibrations`.

use axum::extract::{FromRequestParts, Query};
use axum::http::request::Parts;
use serde::de::DeserializeOwned;

use crate::error::{Error, ErrorCode};
use crate::http::error::ApiError;

/// Default page of `GET /v1/executions` and `GET /v1/calibrations`.
pub const LIST_DEFAULT: usize = 100;
/// Largest page of `GET /v1/executions` and `GET /v1/calibrations`.
pub const LIST_MAX: usize = 1000;

/// A query string the bridge reads, with the error of one it cannot.
pub trait BridgeParams: DeserializeOwned {
    /// The error of a query that does not deserialise (`detail`: why).
    fn rejection(detail: &str) -> Error;
}

/// The deserialised query string `T` of a bridge route.
#[derive(Debug)]
pub struct BridgeQuery<T>(pub T);

impl<T: BridgeParams, S: Send + Sync> FromRequestParts<S> for BridgeQuery<T> {
    type Rejection = ApiError;

    async fn from_request_parts(parts: &mut Parts, state: &S) -> Result<Self, ApiError> {
        match Query::<T>::from_request_parts(parts, state).await {
            Ok(Query(params)) => Ok(BridgeQuery(params)),
            Err(rejection) => Err(ApiError(T::rejection(&rejection.body_text()))),
        }
    }
}

/// The query of `GET /v1/executions` and `GET /v1/calibrations`.
#[derive(Debug, serde::Deserialize)]
pub struct ListQuery {
    /// Only this rig.
    pub(super) rig: Option<String>,
    /// At most this many, 1..=[`LIST_MAX`].
    limit: Option<usize>,
}

impl ListQuery {
    /// The page size asked for, [`LIST_DEFAULT`] if none.
    pub(super) fn limit(&self) -> Result<usize, ApiError> {
        match self.limit {
            None => Ok(LIST_DEFAULT),
            Some(l) if (1..=LIST_MAX).contains(&l) => Ok(l),
            Some(_) => Err(ApiError(limit_error())),
        }
    }
}

impl BridgeParams for ListQuery {
    // `limit` is the one parameter whose value can fail to parse.
    fn rejection(_detail: &str) -> Error {
        limit_error()
    }
}

/// A `limit` that is not a whole number in 1..=[`LIST_MAX`].
pub(crate) fn limit_error() -> Error {
    Error::field(
        ErrorCode::OutOfRange,
        "limit",
        format!("limit must be 1..{LIST_MAX}"),
    )
}
