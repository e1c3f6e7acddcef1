//! Shared by the `http_*` integration tests: a real server on an ephemeral
//! loopback port, called through the typed client where a test only sends
//! and parses, or raw reqwest where it checks headers or malformed bodies
//! (comparison helpers: `compare.rs`).

use std::time::Duration;

use musculoplan::bridge::server::hub::Hub;
use musculoplan::http::{AppState, Config};
use serde_json::Value;
use tokio::sync::oneshot;
use tokio::task::JoinHandle;

/// A running server.
pub struct Server {
    /// `http://127.0.0.1:PORT`
    pub base: String,
    /// Its state (tests occupy its pool to provoke 503/504 deterministically).
    pub state: AppState,
    shutdown: oneshot::Sender<()>,
    task: JoinHandle<std::io::Result<()>>,
}

impl Server {
    /// Start `musculoplan::http::run` with `config` on 127.0.0.1:0.
    pub async fn start(config: Config) -> Server {
        Server::start_with_bridge(config, None).await
    }

    /// [`Server::start`] with a motor bridge (`None`: disabled).
    pub async fn start_with_bridge(config: Config, bridge: Option<Hub>) -> Server {
        let listener = tokio::net::TcpListener::bind("127.0.0.1:0").await.unwrap();
        let base = format!("http://{}", listener.local_addr().unwrap());
        let state = AppState::with_bridge(config, bridge);
        let (shutdown, rx) = oneshot::channel::<()>();
        let task = tokio::spawn(musculoplan::http::run(listener, state.clone(), async {
            let _ = rx.await;
        }));
        Server {
            base,
            state,
            shutdown,
            task,
        }
    }

    /// Absolute URL of `path`.
    pub fn url(&self, path: &str) -> String {
        format!("{}{path}", self.base)
    }

    /// The typed client of this server (no proxy, the tests' timeout).
    #[allow(dead_code)] // not every test file calls the typed client
    pub fn api(&self) -> musculoplan_api::client::Client {
        musculoplan_api::client::Client::builder(&self.base)
            .http_client(client())
            .build()
            .unwrap()
    }

    /// Trigger graceful shutdown and wait until the server has stopped.
    pub async fn stop(self) {
        let _ = self.shutdown.send(());
        self.task.await.unwrap().unwrap();
    }
}

/// A client that ignores any proxy settings of the environment.
pub fn client() -> reqwest::Client {
    reqwest::Client::builder()
        .no_proxy()
        .timeout(Duration::from_secs(600))
        .build()
        .unwrap()
}

/// Config for tests: `workers` and `queue` as given, generous limits.
pub fn config(workers: usize, queue: usize) -> Config {
    Config {
        workers,
        queue,
        ..Config::default()
    }
}

/// `value` as the JSON the server would send: serialising to text and
/// parsing that text back gives exactly the `Value` a client parses from
/// the server's bytes (same printer, same parser), so equality is exact.
pub fn as_json<T: serde::Serialize>(value: &T) -> Value {
    serde_json::from_str(&serde_json::to_string(value).unwrap()).unwrap()
}
