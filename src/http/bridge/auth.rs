//! The bridge's authentication as an extractor: a handler that takes a
//! [`BearerAuth`] runs only for a request carrying the bridge's bearer
//! token, and gets the hub with it. Without a configured token the bridge
//! is disabled and every route answers 503 `bridge_disabled`; a missing or
//! wrong token is 401 `unauthorized` with a `WWW-Authenticate` challenge.

use axum::extract::FromRequestParts;
use axum::http::header;
use axum::http::request::Parts;

use crate::bridge::hub::{Hub, HubError};
use crate::http::AppState;
use crate::http::error::ApiError;

/// A request that carried the bridge's bearer token; holds the hub.
#[derive(Debug, Clone)]
pub struct BearerAuth(pub Hub);

impl FromRequestParts<AppState> for BearerAuth {
    type Rejection = ApiError;

    async fn from_request_parts(parts: &mut Parts, state: &AppState) -> Result<Self, ApiError> {
        let hub = state.bridge().ok_or(HubError::Disabled)?;
        hub.authorize(
            parts
                .headers
                .get(header::AUTHORIZATION)
                .map(|v| v.as_bytes()),
        )?;
        Ok(BearerAuth(hub.clone()))
    }
}
