//! Query strings of the bridge routes: [`BridgeQuery`] is axum's
//! [`Query`] with the rejection each query documents (its code, field and
//! message), instead of axum's plain-text 400, so that a malformed query
//! answers the same error object as a well-formed one that fails
//! validation.

use axum::extract::{FromRequestParts, Query};
use axum::http::request::Parts;
use serde::de::DeserializeOwned;

use crate::error::Error;
use crate::http::error::ApiError;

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
