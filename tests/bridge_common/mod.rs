//! Shared harness of the bridge tests: an in-process server on loopback,
//! the `musculoplan bridge` binary as a child process, and a tiny HTTP
//! client.

#![allow(dead_code)] // each test file uses part of the harness

use std::net::SocketAddr;
use std::process::Stdio;
use std::sync::{Arc, Mutex};
use std::time::Duration;

use musculoplan::bridge::hub::{Hub, HubConfig};
use serde_json::Value;
use tokio::io::{AsyncBufReadExt, BufReader};
use tokio::sync::{mpsc, oneshot};

pub const TOKEN: &str = "test-token-0123456789abcdef";

pub struct Server {
    pub addr: SocketAddr,
    pub hub: Hub,
    stop: Option<oneshot::Sender<()>>,
    task: tokio::task::JoinHandle<()>,
}

impl Server {
    pub async fn start(token: Option<&str>) -> Server {
        Server::start_with(
            "127.0.0.1:0".parse().unwrap(),
            HubConfig {
                token: token.map(str::to_string),
                // Shared CI cores stall processes for hundreds of ms; the
                // silence tests set their own timeout.
                timeout: Duration::from_secs(2),
                ..HubConfig::default()
            },
        )
        .await
    }

    pub async fn start_with(addr: SocketAddr, config: HubConfig) -> Server {
        // The whole service (middleware included), as `musculoplan serve` runs it.
        let hub = Hub::new(config).await.unwrap();
        let listener = tokio::net::TcpListener::bind(addr).await.unwrap();
        let addr = listener.local_addr().unwrap();
        let (tx, rx) = oneshot::channel::<()>();
        let state = musculoplan::http::AppState::with_bridge(
            musculoplan::http::Config::default(),
            Some(hub.clone()),
        );
        let task = tokio::spawn(async move {
            musculoplan::http::run(listener, state, async move {
                let _ = rx.await;
            })
            .await
            .unwrap();
        });
        Server {
            addr,
            hub,
            stop: Some(tx),
            task,
        }
    }

    pub fn ws(&self) -> String {
        format!("ws://{}", self.addr)
    }

    pub fn api(&self) -> Api {
        Api {
            base: format!("http://{}", self.addr),
            client: reqwest::Client::new(),
            token: Some(TOKEN.to_string()),
        }
    }

    /// Graceful stop: sessions get their Close frames, then the listener closes.
    pub async fn stop(mut self) {
        if let Some(tx) = self.stop.take() {
            let _ = tx.send(());
        }
        let _ = (&mut self.task).await;
    }
}

pub struct Api {
    pub base: String,
    pub client: reqwest::Client,
    pub token: Option<String>,
}

impl Api {
    pub fn with_token(&self, token: Option<&str>) -> Api {
        Api {
            base: self.base.clone(),
            client: self.client.clone(),
            token: token.map(str::to_string),
        }
    }

    fn auth(&self, r: reqwest::RequestBuilder) -> reqwest::RequestBuilder {
        match &self.token {
            Some(t) => r.header("authorization", format!("Bearer {t}")),
            None => r,
        }
    }

    pub async fn get(&self, path: &str) -> (u16, Value) {
        let r = self
            .auth(self.client.get(format!("{}{path}", self.base)))
            .send()
            .await
            .unwrap();
        let status = r.status().as_u16();
        (status, r.json().await.unwrap_or(Value::Null))
    }

    pub async fn post(&self, path: &str, body: Option<Value>) -> (u16, Value) {
        let mut r = self.auth(self.client.post(format!("{}{path}", self.base)));
        if let Some(b) = body {
            r = r.json(&b);
        }
        let r = r.send().await.unwrap();
        let status = r.status().as_u16();
        (status, r.json().await.unwrap_or(Value::Null))
    }

    /// Polls an execution until it is terminal.
    pub async fn wait_terminal(&self, id: u64, within: Duration) -> Value {
        let deadline = tokio::time::Instant::now() + within;
        loop {
            let (code, s) = self.get(&format!("/v1/executions/{id}")).await;
            assert_eq!(code, 200, "{s}");
            if ["completed", "stopped", "aborted"].contains(&s["state"].as_str().unwrap_or("")) {
                return s;
            }
            assert!(
                tokio::time::Instant::now() < deadline,
                "execution {id} still {s}"
            );
            tokio::time::sleep(Duration::from_millis(20)).await;
        }
    }

    /// Polls until the rig is connected.
    pub async fn wait_rig(&self, rig: &str, within: Duration) -> Value {
        let deadline = tokio::time::Instant::now() + within;
        loop {
            let (code, s) = self.get("/v1/bridge/status").await;
            assert_eq!(code, 200, "{s}");
            if let Some(r) = s["rigs"]
                .as_array()
                .and_then(|rs| rs.iter().find(|r| r["rig"] == rig))
            {
                return r.clone();
            }
            assert!(
                tokio::time::Instant::now() < deadline,
                "rig {rig} never connected: {s}"
            );
            tokio::time::sleep(Duration::from_millis(20)).await;
        }
    }
}

/// The bridge binary as a child process; its NDJSON events (stderr) and
/// standard output lines are collected.
pub struct Bridge {
    pub child: tokio::process::Child,
    events: mpsc::UnboundedReceiver<Value>,
    pub stdout: mpsc::UnboundedReceiver<String>,
    pub log: Arc<Mutex<Vec<String>>>,
}

impl Bridge {
    pub fn spawn(server: &str, rig: &str, sink: &str, extra: &[&str]) -> Bridge {
        Bridge::spawn_with_token(server, rig, sink, extra, TOKEN)
    }

    pub fn spawn_with_token(
        server: &str,
        rig: &str,
        sink: &str,
        extra: &[&str],
        token: &str,
    ) -> Bridge {
        let mut child = tokio::process::Command::new(env!("CARGO_BIN_EXE_musculoplan"))
            .args(["bridge", "--server", server, "--rig", rig, "--sink", sink])
            .args(["--backoff-min-ms", "50", "--backoff-max-ms", "400"])
            .args(extra)
            .env("MUSCULOPLAN_BRIDGE_TOKEN", token)
            .env("RUST_LOG", "warn")
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .kill_on_drop(true)
            .spawn()
            .expect("spawn musculoplan bridge");
        let (etx, events) = mpsc::unbounded_channel();
        let log = Arc::new(Mutex::new(Vec::new()));
        let stderr = child.stderr.take().unwrap();
        let l = log.clone();
        tokio::spawn(async move {
            let mut lines = BufReader::new(stderr).lines();
            while let Ok(Some(line)) = lines.next_line().await {
                l.lock().unwrap().push(line.clone());
                if let Ok(v) = serde_json::from_str::<Value>(&line)
                    && v.get("event").is_some()
                {
                    let _ = etx.send(v);
                }
            }
        });
        let (otx, stdout) = mpsc::unbounded_channel();
        let out = child.stdout.take().unwrap();
        tokio::spawn(async move {
            let mut lines = BufReader::new(out).lines();
            while let Ok(Some(line)) = lines.next_line().await {
                let _ = otx.send(line);
            }
        });
        Bridge {
            child,
            events,
            stdout,
            log,
        }
    }

    /// The next event of `kind` (earlier events of other kinds are skipped).
    pub async fn event(&mut self, kind: &str, within: Duration) -> Value {
        let deadline = tokio::time::Instant::now() + within;
        loop {
            match tokio::time::timeout_at(deadline, self.events.recv()).await {
                Ok(Some(v)) if v["event"] == kind => return v,
                Ok(Some(_)) => {}
                Ok(None) => panic!("bridge exited waiting for {kind}; log:\n{}", self.log()),
                Err(_) => panic!("no {kind} event within {within:?}; log:\n{}", self.log()),
            }
        }
    }

    pub fn log(&self) -> String {
        self.log.lock().unwrap().join("\n")
    }

    /// SIGTERM, then the summary event.
    pub async fn terminate(mut self) -> Value {
        let pid = self.child.id().expect("running").to_string();
        let ok = std::process::Command::new("kill")
            .args(["-TERM", &pid])
            .status()
            .unwrap();
        assert!(ok.success());
        let summary = self.event("summary", Duration::from_secs(10)).await;
        let status = self.child.wait().await.unwrap();
        assert!(status.success(), "bridge exit {status:?}");
        summary
    }
}

/// A Fig. 4 execution request (shaped plan planned by the server).
pub fn fig4_request(rig: &str, hold: f64, rate_hz: f64) -> Value {
    serde_json::json!({
        "rig": rig,
        "plan": {"start": [0.2, 0.4], "goal": [-0.2, 0.2], "method": "shaped", "simulate": false},
        "ramp": 0.3,
        "hold": hold,
        "release": 0.3,
        "rate_hz": rate_hz,
    })
}
