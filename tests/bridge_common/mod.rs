//! Shared harness of the bridge tests: an in-process server on loopback
//! (plain or TLS), the `musculoplan serve` and `musculoplan bridge`
//! binaries as child processes, a tiny HTTP client, a WebSocket handshake
//! probe, and credentials files.

#![allow(dead_code)] // each test file uses part of the harness

use std::net::SocketAddr;
use std::process::Stdio;
use std::sync::{Arc, Mutex};
use std::time::Duration;

use musculoplan::bridge::server::hub::{Hub, HubConfig};
use serde_json::Value;
use tokio::io::{AsyncBufReadExt, BufReader};
use tokio::sync::{mpsc, oneshot};

pub const TOKEN: &str = "test-token-0123456789abcdef";

static SERIAL: tokio::sync::Mutex<()> = tokio::sync::Mutex::const_new(());

/// Real-time tests of one file run one at a time: each spawns a bridge
/// process and streams at hundreds of hertz on two shared cores.
pub async fn serial() -> tokio::sync::MutexGuard<'static, ()> {
    SERIAL.lock().await
}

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
                token: token.map(Into::into),
                // Shared CI cores stall processes for hundreds of ms; the
                // silence tests set their own timeout.
                timeout: Duration::from_secs(2),
                ..HubConfig::default()
            },
        )
        .await
    }

    pub async fn start_with(addr: SocketAddr, config: HubConfig) -> Server {
        Server::start_tls(addr, config, None).await
    }

    /// The whole service (middleware included), as `musculoplan serve`
    /// runs it: over TLS with `tls`, else plain.
    pub async fn start_tls(
        addr: SocketAddr,
        config: HubConfig,
        tls: Option<Arc<rustls::ServerConfig>>,
    ) -> Server {
        let hub = Hub::new(config).await.unwrap();
        let listener = tokio::net::TcpListener::bind(addr).await.unwrap();
        let addr = listener.local_addr().unwrap();
        let (tx, rx) = oneshot::channel::<()>();
        let state = musculoplan::http::AppState::with_bridge(
            musculoplan::http::Config {
                // Stop at once: no bridge test probes the drain's grace.
                drain_grace: std::time::Duration::ZERO,
                ..musculoplan::http::Config::default()
            },
            Some(hub.clone()),
        );
        let task = tokio::spawn(async move {
            let shutdown = async move {
                let _ = rx.await;
            };
            match tls {
                Some(tls) => musculoplan::http::run_tls(listener, tls, state, shutdown).await,
                None => musculoplan::http::run(listener, state, shutdown).await,
            }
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

    /// A `musculoplan bridge --sink sim` as rig "sim-1", at Fig. 4's start,
    /// connected and seen by the server. Its watchdog is generous: these
    /// tests are about motion and streams on shared CI cores (the 50 ms
    /// default is exercised in tests/bridge_failures.rs).
    pub async fn sim_rig(&self) -> Bridge {
        let mut bridge = Bridge::spawn(
            &self.ws(),
            "sim-1",
            "sim?start=0.2,0.4",
            &["--watchdog-ms", "1000"],
        );
        bridge.event("connected", Duration::from_secs(10)).await;
        self.api().wait_rig("sim-1", Duration::from_secs(5)).await;
        bridge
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

    /// Polls until the rig is no longer connected.
    pub async fn wait_rig_gone(&self, rig: &str, within: Duration) -> bool {
        let deadline = tokio::time::Instant::now() + within;
        while tokio::time::Instant::now() < deadline {
            let (_, s) = self.get("/v1/bridge/status").await;
            if !s["rigs"]
                .as_array()
                .is_some_and(|rs| rs.iter().any(|r| r["rig"] == rig))
            {
                return true;
            }
            tokio::time::sleep(Duration::from_millis(20)).await;
        }
        false
    }

    /// Polls the bridge status until `pred` holds for the rig.
    pub async fn wait_rig_state(&self, rig: &str, state: &str, within: Duration) {
        let deadline = tokio::time::Instant::now() + within;
        loop {
            let (_, s) = self.get("/v1/bridge/status").await;
            if s["rigs"]
                .as_array()
                .is_some_and(|rs| rs.iter().any(|r| r["rig"] == rig && r["state"] == state))
            {
                return;
            }
            assert!(
                tokio::time::Instant::now() < deadline,
                "rig {rig} never {state}: {s}"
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
        Bridge::spawn_with_env(
            server,
            rig,
            sink,
            extra,
            &[("MUSCULOPLAN_BRIDGE_TOKEN", token)],
        )
    }

    /// The bridge with the environment `env` (its token included).
    pub fn spawn_with_env(
        server: &str,
        rig: &str,
        sink: &str,
        extra: &[&str],
        env: &[(&str, &str)],
    ) -> Bridge {
        let mut child = tokio::process::Command::new(env!("CARGO_BIN_EXE_musculoplan"))
            .args(["bridge", "--server", server, "--rig", rig, "--sink", sink])
            .args(["--backoff-min-ms", "50", "--backoff-max-ms", "400"])
            .args(extra)
            .envs(env.iter().copied())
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

/// A WebSocket handshake with an optional Authorization header: the HTTP
/// status and JSON body of a refusal, or 101.
pub async fn handshake(url: &str, auth: Option<&str>) -> (u16, Value) {
    use tokio_tungstenite::tungstenite::{self, client::IntoClientRequest};
    let mut req = url.into_client_request().unwrap();
    if let Some(a) = auth {
        req.headers_mut()
            .insert("authorization", a.parse().unwrap());
    }
    match tokio_tungstenite::connect_async(req).await {
        Ok((_ws, resp)) => (resp.status().as_u16(), Value::Null),
        Err(tungstenite::Error::Http(resp)) => {
            let body = resp.body().clone().unwrap_or_default();
            (
                resp.status().as_u16(),
                serde_json::from_slice(&body).unwrap_or(Value::Null),
            )
        }
        Err(e) => panic!("handshake failed: {e}"),
    }
}

/// The hex SHA-256 of a token, as a credentials file holds it.
pub fn sha256_hex(token: &str) -> String {
    use sha2::Digest;
    sha2::Sha256::digest(token.as_bytes())
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect()
}

/// A credentials file's text: `(kind, id, token)` with kind `operator` or `rig`.
pub fn credentials_file(entries: &[(&str, &str, &str)]) -> String {
    entries
        .iter()
        .map(|(kind, id, token)| {
            format!(
                "[[{kind}]]\nid = \"{id}\"\ntoken_sha256 = \"{}\"\n\n",
                sha256_hex(token)
            )
        })
        .collect()
}

/// A self-signed certificate named `name` for `localhost` and 127.0.0.1:
/// (cert, key) PEM.
pub fn self_signed(name: &str) -> (String, String) {
    let mut params =
        rcgen::CertificateParams::new(vec!["localhost".into(), "127.0.0.1".into()]).unwrap();
    params
        .distinguished_name
        .push(rcgen::DnType::CommonName, name);
    let key = rcgen::KeyPair::generate().unwrap();
    let cert = params.self_signed(&key).unwrap();
    (cert.pem(), key.serialize_pem())
}

/// [`self_signed`] written to `dir` as `cert.pem` and `key.pem`: their paths.
pub fn write_self_signed(dir: &std::path::Path) -> (std::path::PathBuf, std::path::PathBuf) {
    let (cert, key) = self_signed("musculoplan test server");
    let (cert_pem, key_pem) = (dir.join("cert.pem"), dir.join("key.pem"));
    std::fs::write(&cert_pem, cert).unwrap();
    std::fs::write(&key_pem, key).unwrap();
    (cert_pem, key_pem)
}

/// A fresh directory for one test's files.
pub fn scratch(name: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("musculoplan-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// `musculoplan serve` as a child process; its standard error lines are
/// collected.
pub struct ServeProcess {
    pub child: tokio::process::Child,
    pub log: Arc<Mutex<Vec<String>>>,
}

impl ServeProcess {
    /// `musculoplan serve ARGS` with the environment `env` (nothing else
    /// of the bridge's is inherited).
    pub fn spawn(args: &[&str], env: &[(&str, &str)], rust_log: &str) -> ServeProcess {
        let mut child = tokio::process::Command::new(env!("CARGO_BIN_EXE_musculoplan"))
            .arg("serve")
            .args(args)
            .env_remove("MUSCULOPLAN_BRIDGE_TOKEN")
            .env_remove("MUSCULOPLAN_BRIDGE_CREDENTIALS")
            .envs(env.iter().copied())
            .env("RUST_LOG", rust_log)
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .kill_on_drop(true)
            .spawn()
            .expect("spawn musculoplan serve");
        let log = Arc::new(Mutex::new(Vec::new()));
        let stderr = child.stderr.take().unwrap();
        let l = log.clone();
        tokio::spawn(async move {
            let mut lines = BufReader::new(stderr).lines();
            while let Ok(Some(line)) = lines.next_line().await {
                l.lock().unwrap().push(line);
            }
        });
        ServeProcess { child, log }
    }

    pub fn log(&self) -> String {
        self.log.lock().unwrap().join("\n")
    }

    /// Waits until `n` log lines contain `needle`; returns the last such line.
    pub async fn wait_line(&self, needle: &str, n: usize, within: Duration) -> String {
        let deadline = tokio::time::Instant::now() + within;
        loop {
            let found: Vec<String> = self
                .log
                .lock()
                .unwrap()
                .iter()
                .filter(|l| l.contains(needle))
                .cloned()
                .collect();
            if found.len() >= n {
                return found.last().cloned().unwrap_or_default();
            }
            assert!(
                tokio::time::Instant::now() < deadline,
                "no {needle:?} in the server's log:\n{}",
                self.log()
            );
            tokio::time::sleep(Duration::from_millis(20)).await;
        }
    }

    /// The `addr` the server logged it listens on.
    pub async fn addr(&self, within: Duration) -> SocketAddr {
        let line = self.wait_line("musculoplan listening", 1, within).await;
        let at = line.find("addr=").expect("addr field") + 5;
        line[at..]
            .split_whitespace()
            .next()
            .unwrap()
            .parse()
            .unwrap()
    }

    /// Sends a signal (`HUP`, `TERM`) to the server.
    pub fn signal(&self, name: &str) {
        let pid = self.child.id().expect("running").to_string();
        let ok = std::process::Command::new("kill")
            .args([&format!("-{name}"), &pid])
            .status()
            .unwrap();
        assert!(ok.success());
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

/// A UDP socket standing in for a rig board: decodes the binary layout.
pub struct UdpProbe {
    pub socket: tokio::net::UdpSocket,
}

impl UdpProbe {
    pub async fn bind() -> UdpProbe {
        UdpProbe {
            socket: tokio::net::UdpSocket::bind("127.0.0.1:0").await.unwrap(),
        }
    }

    pub fn url(&self) -> String {
        format!("udp://{}", self.socket.local_addr().unwrap())
    }

    /// The next datagram, decoded (a malformed one fails the test).
    pub async fn recv(
        &self,
        within: Duration,
    ) -> Option<(tokio::time::Instant, musculoplan_api::bridge::SinkFrame)> {
        let mut buf = [0u8; 2048];
        let n = tokio::time::timeout(within, self.socket.recv(&mut buf))
            .await
            .ok()?
            .unwrap();
        let at = tokio::time::Instant::now();
        Some((
            at,
            musculoplan::bridge::shared::codec::decode_binary(&buf[..n]).expect("valid datagram"),
        ))
    }

    /// Datagrams until `stop` holds for one (included), within `within`.
    pub async fn until(
        &self,
        within: Duration,
        stop: impl Fn(&musculoplan_api::bridge::SinkFrame) -> bool,
    ) -> Vec<(tokio::time::Instant, musculoplan_api::bridge::SinkFrame)> {
        let deadline = tokio::time::Instant::now() + within;
        let mut out = Vec::new();
        loop {
            let left = deadline.saturating_duration_since(tokio::time::Instant::now());
            let Some((at, f)) = self.recv(left).await else {
                panic!(
                    "condition not met within {within:?}; got {} datagrams, last {:?}",
                    out.len(),
                    out.last()
                );
            };
            let done = stop(&f);
            out.push((at, f));
            if done {
                return out;
            }
        }
    }
}

/// A scripted server speaking the bridge protocol (for hostile or silent
/// servers the real one never is).
pub struct FakeServer {
    pub addr: SocketAddr,
    conns: mpsc::UnboundedReceiver<FakeConn>,
}

pub struct FakeConn {
    pub ws: tokio_tungstenite::WebSocketStream<tokio::net::TcpStream>,
    pub hello: musculoplan_api::bridge::Hello,
}

impl FakeServer {
    pub async fn start() -> FakeServer {
        let listener = tokio::net::TcpListener::bind("127.0.0.1:0").await.unwrap();
        let addr = listener.local_addr().unwrap();
        let (tx, conns) = mpsc::unbounded_channel();
        tokio::spawn(async move {
            while let Ok((tcp, _)) = listener.accept().await {
                let tx = tx.clone();
                tokio::spawn(async move {
                    use futures_util::StreamExt;
                    let Ok(mut ws) = tokio_tungstenite::accept_async(tcp).await else {
                        return;
                    };
                    while let Some(Ok(m)) = ws.next().await {
                        if let tokio_tungstenite::tungstenite::Message::Text(t) = m
                            && let Ok(musculoplan_api::bridge::ClientMessage::Hello(hello)) =
                                serde_json::from_str(t.as_str())
                        {
                            let _ = tx.send(FakeConn { ws, hello });
                            return;
                        }
                    }
                });
            }
        });
        FakeServer { addr, conns }
    }

    pub fn ws(&self) -> String {
        format!("ws://{}", self.addr)
    }

    /// The next client that said hello, welcomed with a long timeout.
    pub async fn accept(&mut self) -> FakeConn {
        let mut c = tokio::time::timeout(Duration::from_secs(10), self.conns.recv())
            .await
            .expect("no client")
            .unwrap();
        let limits = c.hello.limits;
        c.send(&musculoplan_api::bridge::ServerMessage::Welcome(
            musculoplan_api::bridge::Welcome {
                protocol: musculoplan_api::bridge::PROTOCOL_VERSION,
                rig: "fake".into(),
                session: 1,
                heartbeat_ms: 100,
                timeout_ms: 30_000,
                limits,
            },
        ))
        .await;
        c
    }
}

impl FakeConn {
    pub async fn send(&mut self, m: &musculoplan_api::bridge::ServerMessage) {
        use futures_util::SinkExt;
        self.ws
            .send(tokio_tungstenite::tungstenite::Message::Text(
                serde_json::to_string(m).unwrap().into(),
            ))
            .await
            .unwrap();
    }

    pub async fn frame(
        &mut self,
        seq: u64,
        t: f64,
        tension: [f64; 6],
        phase: musculoplan_api::bridge::Phase,
    ) {
        self.send(&musculoplan_api::bridge::ServerMessage::Frame(
            musculoplan_api::bridge::Frame {
                seq,
                t,
                tension,
                phase,
            },
        ))
        .await;
    }
}

/// A loopback port free at the time of asking, for a server started as its own process.
pub fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port()
}
