//! A typed async client of the v1 HTTP API (feature `client`).
//!
//! One method per route, taking and returning this crate's wire types;
//! every failure is a [`ClientError`]. The methods are grouped by resource,
//! one file with its own `impl Client` block each, as the server's routes
//! are: planning (plan, batch, potential, plot, robustness), presets
//! (defaults, scenarios), calibration (calibrate, experiment), the
//! bridge (status, e-stop, executions) and calibration runs on a rig. A route of the bridge passes
//! `Auth::Bearer`, so the token goes with it and nowhere else.
//!
//! The client is built on reqwest without a TLS backend (a loopback or lab
//! network server speaks plain HTTP); see [`ClientBuilder::http_client`]
//! for `https`.
//!
//! ```no_run
//! use musculoplan_api::client::{Client, ClientError};
//! use musculoplan_api::{ErrorCode, PlanRequest};
//!
//! async fn fig4() -> Result<(), ClientError> {
//!     let client = Client::new("http://127.0.0.1:8080")?;
//!     let request = client.scenario("fig4").await?;
//!     let plan = client.plan(&request).await?;
//!     println!("tension {:?} N", plan.tension);
//!     // A refusal carries the server's error object.
//!     match client.plan(&PlanRequest::new([0.2, 0.4], [0.9, 0.0])).await {
//!         Err(e) => assert_eq!(
//!             (e.code(), e.field()),
//!             (Some(ErrorCode::Unreachable), Some("goal"))
//!         ),
//!         Ok(_) => unreachable!("0.9 m is out of reach"),
//!     }
//!     Ok(())
//! }
//! ```

mod bridge;
mod builder;
mod calibration;
mod calibrations;
mod error;
mod planning;
mod presets;

use std::time::Duration;

use reqwest::header::RETRY_AFTER;
use reqwest::{RequestBuilder, Response, Url};
use serde::Serialize;
use serde::de::DeserializeOwned;

pub use builder::ClientBuilder;
pub use error::ClientError;
pub use planning::Figure;

/// A client of one musculoplan server. Cheap to clone (the connection pool
/// is shared).
#[derive(Debug, Clone)]
pub struct Client {
    http: reqwest::Client,
    /// Without a trailing slash; routes are appended as segments.
    base: Url,
    token: Option<String>,
    timeout: Option<Duration>,
}

/// Whether a route needs the bridge's bearer token.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Auth {
    None,
    Bearer,
}

impl Client {
    /// A client of the server at `base_url` (`http://127.0.0.1:8080`), with
    /// no token and no timeout.
    pub fn new(base_url: impl Into<String>) -> Result<Client, ClientError> {
        Client::builder(base_url).build()
    }

    /// Configure a client of the server at `base_url`.
    pub fn builder(base_url: impl Into<String>) -> ClientBuilder {
        ClientBuilder::new(base_url)
    }

    /// The base URL routes are resolved against.
    pub fn base_url(&self) -> &Url {
        &self.base
    }

    /// The URL of the route made of `segments` (each percent-encoded).
    fn url(&self, segments: &[&str]) -> Url {
        let mut url = self.base.clone();
        if let Ok(mut path) = url.path_segments_mut() {
            // `build` checked that the base can take segments.
            path.extend(segments);
        }
        url
    }

    fn request(&self, method: reqwest::Method, url: Url, auth: Auth) -> RequestBuilder {
        let mut request = self.http.request(method, url);
        if let Some(timeout) = self.timeout {
            request = request.timeout(timeout);
        }
        match (&self.token, auth) {
            (Some(token), Auth::Bearer) => request.bearer_auth(token),
            _ => request,
        }
    }

    /// `GET` the route, decoding its JSON answer.
    async fn get<T: DeserializeOwned>(&self, url: Url, auth: Auth) -> Result<T, ClientError> {
        decode(
            self.send(self.request(reqwest::Method::GET, url, auth))
                .await?,
        )
        .await
    }

    /// `POST` `body` as JSON (or nothing), decoding the JSON answer.
    async fn post<B: Serialize + ?Sized, T: DeserializeOwned>(
        &self,
        url: Url,
        auth: Auth,
        body: Option<&B>,
    ) -> Result<T, ClientError> {
        decode(self.send(self.post_request(url, auth, body)).await?).await
    }

    fn post_request<B: Serialize + ?Sized>(
        &self,
        url: Url,
        auth: Auth,
        body: Option<&B>,
    ) -> RequestBuilder {
        let request = self.request(reqwest::Method::POST, url, auth);
        match body {
            Some(body) => request.json(body),
            None => request,
        }
    }

    /// Send, and turn an error status into [`ClientError::Api`] (or
    /// [`ClientError::UnknownCode`]).
    async fn send(&self, request: RequestBuilder) -> Result<Response, ClientError> {
        let response = request.send().await.map_err(ClientError::Transport)?;
        let status = response.status();
        if status.is_success() {
            return Ok(response);
        }
        let retry_after = response
            .headers()
            .get(RETRY_AFTER)
            .and_then(|v| v.to_str().ok())
            .and_then(|v| v.trim().parse::<u64>().ok())
            .map(Duration::from_secs);
        let bytes = response.bytes().await.map_err(ClientError::Transport)?;
        Err(ClientError::refusal(status, retry_after, &bytes))
    }
}

/// The JSON body of a successful answer as `T`.
async fn decode<T: DeserializeOwned>(response: Response) -> Result<T, ClientError> {
    let status = response.status();
    let bytes = response.bytes().await.map_err(ClientError::Transport)?;
    serde_json::from_slice(&bytes).map_err(|source| ClientError::Decode { status, source })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn routes_are_segments_below_the_base_path() {
        let c = Client::new("http://127.0.0.1:8080").unwrap();
        assert_eq!(
            c.url(&["v1", "plan"]).as_str(),
            "http://127.0.0.1:8080/v1/plan"
        );
        let c = Client::new("http://lab.example/musculoplan/").unwrap();
        assert_eq!(
            c.url(&["v1", "scenarios", "table3-a"]).as_str(),
            "http://lab.example/musculoplan/v1/scenarios/table3-a"
        );
        // A name is one segment, whatever it holds.
        assert_eq!(
            c.url(&["v1", "scenarios", "a/b?c"]).as_str(),
            "http://lab.example/musculoplan/v1/scenarios/a%2Fb%3Fc"
        );
    }

    #[test]
    fn a_base_url_must_be_absolute_http() {
        for bad in [
            "127.0.0.1:8080",
            "ftp://host/",
            "mailto:a@b",
            "http://h/?q=1",
            "",
        ] {
            let e = Client::new(bad).unwrap_err();
            assert!(
                matches!(e, ClientError::InvalidBaseUrl { ref url, .. } if url == bad),
                "{bad}: {e}"
            );
            assert_eq!(e.status(), None);
        }
    }
}
