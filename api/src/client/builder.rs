//! [`ClientBuilder`]: where the server is, its bridge token, how long to wait.

use std::time::Duration;

use reqwest::Url;

use super::{Client, ClientError};

/// Configures a [`Client`]; from [`Client::builder`].
#[derive(Debug, Clone)]
pub struct ClientBuilder {
    base_url: String,
    token: Option<String>,
    timeout: Option<Duration>,
    http: Option<reqwest::Client>,
}

impl ClientBuilder {
    pub(super) fn new(base_url: impl Into<String>) -> Self {
        ClientBuilder {
            base_url: base_url.into(),
            token: None,
            timeout: None,
            http: None,
        }
    }

    /// The motor bridge's bearer token (`MUSCULOPLAN_BRIDGE_TOKEN` of the
    /// server), sent with the bridge and execution routes only.
    pub fn bearer_token(mut self, token: impl Into<String>) -> Self {
        self.token = Some(token.into());
        self
    }

    /// The longest a call may take, connection to the last byte; default:
    /// none (the server's own `--timeout-ms` answers 504 first).
    pub fn timeout(mut self, timeout: Duration) -> Self {
        self.timeout = Some(timeout);
        self
    }

    /// The HTTP client to send with, for TLS, proxy or connection-pool
    /// settings of its own (this crate enables no TLS backend: a `https`
    /// base URL needs one of reqwest's TLS features and a client built
    /// with it).
    pub fn http_client(mut self, http: reqwest::Client) -> Self {
        self.http = Some(http);
        self
    }

    /// The client; an error if the base URL is not an absolute `http(s)`
    /// URL. A path in it is kept (`http://host/musculoplan/` behind a
    /// reverse proxy): routes are resolved below it.
    pub fn build(self) -> Result<Client, ClientError> {
        let invalid = |reason: String| ClientError::InvalidBaseUrl {
            url: self.base_url.clone(),
            reason,
        };
        let mut base = Url::parse(&self.base_url).map_err(|e| invalid(e.to_string()))?;
        if !matches!(base.scheme(), "http" | "https") {
            return Err(invalid(format!(
                "scheme `{}` is not http or https",
                base.scheme()
            )));
        }
        if base.query().is_some() || base.fragment().is_some() {
            return Err(invalid("a base URL has no query or fragment".into()));
        }
        // Routes are appended as path segments: drop a trailing empty one.
        base.path_segments_mut()
            .map_err(|()| invalid("not a base URL".into()))?
            .pop_if_empty();
        Ok(Client {
            http: self.http.unwrap_or_default(),
            base,
            token: self.token,
            timeout: self.timeout,
        })
    }
}
