//! Shared by the `http_*` integration tests: a real server on an ephemeral
//! loopback port, and exact comparison of JSON bodies with library results.

use std::time::Duration;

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
        let listener = tokio::net::TcpListener::bind("127.0.0.1:0").await.unwrap();
        let base = format!("http://{}", listener.local_addr().unwrap());
        let state = AppState::new(config);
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

/// Drop the one field that legitimately differs between two runs of the
/// same plan: the solver's wall time.
pub fn without_timing(mut v: Value) -> Value {
    if let Some(opt) = v.get_mut("optimizer").and_then(Value::as_object_mut) {
        opt.remove("solve_seconds");
    }
    v
}

/// Assert `got == want`, naming the first differing field.
pub fn assert_same(got: &Value, want: &Value, what: &str) {
    if let Some((path, g, w)) = first_difference(got, want, String::new()) {
        panic!("{what}: field `{path}` differs: got {g}, want {w}");
    }
}

fn first_difference(got: &Value, want: &Value, path: String) -> Option<(String, String, String)> {
    match (got, want) {
        (Value::Object(g), Value::Object(w)) => {
            for key in g.keys().chain(w.keys()) {
                let sub = if path.is_empty() { key.clone() } else { format!("{path}.{key}") };
                match (g.get(key), w.get(key)) {
                    (Some(a), Some(b)) => {
                        if let Some(d) = first_difference(a, b, sub) {
                            return Some(d);
                        }
                    }
                    (a, b) => return Some((sub, format!("{a:?}"), format!("{b:?}"))),
                }
            }
            None
        }
        (Value::Array(g), Value::Array(w)) if g.len() == w.len() => g
            .iter()
            .zip(w)
            .enumerate()
            .find_map(|(i, (a, b))| first_difference(a, b, format!("{path}[{i}]"))),
        _ if got == want => None,
        _ => Some((path, short(got), short(want))),
    }
}

fn short(v: &Value) -> String {
    let s = v.to_string();
    match s.char_indices().nth(200) {
        Some((i, _)) => format!("{}… ({} chars)", &s[..i], s.len()),
        None => s,
    }
}
