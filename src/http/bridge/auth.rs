//! The bridge's authentication and roles as extractors. A handler that
//! takes one runs only for a request whose bearer token is a valid
//! credential of the role it names, and gets the hub and the
//! [`Credential`] (whose id the journal records) with it:
//!
//! - [`Authenticated`]: any valid credential (the e-stop; the rig socket,
//!   whose rig the hub checks against the credential when it reserves the
//!   slot);
//! - [`Operator`]: an operator credential or the shared token (executions,
//!   calibrations, status, e-stop reset). A route needs the operator role
//!   by taking `Operator { hub, credential }: Operator`.
//!
//! Without a configured credential the bridge is disabled and every route
//! answers 503 `bridge_disabled`; a missing or unknown token is 401
//! `unauthorized` with a `WWW-Authenticate` challenge; a valid token of the
//! wrong role is 403 `forbidden`.

use axum::extract::FromRequestParts;
use axum::http::header;
use axum::http::request::Parts;

use crate::bridge::server::credentials::Credential;
use crate::bridge::server::hub::{Hub, HubError};
use crate::http::AppState;
use crate::http::error::ApiError;

/// A request that carried a valid bridge credential.
#[derive(Debug, Clone)]
pub struct Authenticated {
    /// The hub.
    pub hub: Hub,
    /// Who sent the request.
    pub credential: Credential,
}

impl FromRequestParts<AppState> for Authenticated {
    type Rejection = ApiError;

    async fn from_request_parts(parts: &mut Parts, state: &AppState) -> Result<Self, ApiError> {
        let hub = state.bridge().ok_or(HubError::Disabled)?;
        let credential = hub.authorize(
            parts
                .headers
                .get(header::AUTHORIZATION)
                .map(|v| v.as_bytes()),
        )?;
        Ok(Authenticated {
            hub: hub.clone(),
            credential,
        })
    }
}

/// A request that carried an operator credential (or the shared token).
#[derive(Debug, Clone)]
pub struct Operator {
    /// The hub.
    pub hub: Hub,
    /// The operator.
    pub credential: Credential,
}

impl FromRequestParts<AppState> for Operator {
    type Rejection = ApiError;

    async fn from_request_parts(parts: &mut Parts, state: &AppState) -> Result<Self, ApiError> {
        let Authenticated { hub, credential } =
            Authenticated::from_request_parts(parts, state).await?;
        credential.require_operator().map_err(HubError::from)?;
        Ok(Operator { hub, credential })
    }
}
