//! Failure paths of the motor bridge, each of which must end with the rig at
//! its safe set-point or the request refused: authentication, one
//! controller per rig, a killed client, a stopped or silent server, e-stop,
//! and out-of-range set-points.

mod bridge_common;

use std::time::Duration;

use bridge_common::{Bridge, FakeServer, Server, TOKEN, UdpProbe, handshake};
use musculoplan::bridge::server::hub::HubConfig;
use musculoplan::bridge::server::journal::JournalPath;
use musculoplan_api::bridge::{
    ExecutionNotice, ExecutionState, FrameSource, Phase, ServerMessage, SinkFrame,
};
use serde_json::json;

const SECS: Duration = Duration::from_secs(10);

fn long_hold(rig: &str, tension: f64) -> serde_json::Value {
    json!({"rig": rig, "tension": vec![tension; 6], "ramp": 0.2, "hold": 60.0, "release": 0.2, "rate_hz": 200})
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn wrong_or_missing_tokens_are_refused_and_no_token_means_disabled() {
    let _serial = bridge_common::serial().await;
    let server = Server::start(Some(TOKEN)).await;
    let url = format!("{}/v1/bridge?rig=r1", server.ws());
    let (code, body) = handshake(&url, None).await;
    assert_eq!(
        (code, body["error"]["code"].as_str()),
        (401, Some("unauthorized")),
        "{body}"
    );
    let (code, _) = handshake(&url, Some("Bearer not-the-token-000000")).await;
    assert_eq!(code, 401);
    let (code, _) = handshake(&url, Some(&format!("Basic {TOKEN}"))).await;
    assert_eq!(code, 401);
    let (code, _) = handshake(&url, Some(&format!("Bearer {TOKEN}"))).await;
    assert_eq!(code, 101);

    let api = server.api();
    // Authenticated but not a WebSocket upgrade.
    let (code, body) = api.get("/v1/bridge?rig=r1").await;
    assert_eq!(
        (code, body["error"]["code"].as_str()),
        (426, Some("upgrade_required")),
        "{body}"
    );
    for token in [None, Some("wrong-token-wrong-token")] {
        let bad = api.with_token(token);
        let (code, body) = bad.get("/v1/executions").await;
        assert_eq!(
            (code, body["error"]["code"].as_str()),
            (401, Some("unauthorized"))
        );
        let (code, _) = bad.post("/v1/bridge/estop", None).await;
        assert_eq!(code, 401);
        let (code, _) = bad
            .post(
                "/v1/executions",
                Some(json!({"rig": "r1", "tension": vec![1.0; 6]})),
            )
            .await;
        assert_eq!(code, 401);
    }
    assert!(
        !server.hub.estopped(),
        "an unauthenticated e-stop did nothing"
    );
    let r = reqwest::Client::new()
        .get(format!("{}/v1/bridge/status", api.base))
        .send()
        .await
        .unwrap();
    assert_eq!(
        r.headers()["www-authenticate"],
        "Bearer realm=\"musculoplan-bridge\""
    );

    // A bridge with the wrong token never connects and never drives its sink.
    let mut bad =
        Bridge::spawn_with_token(&server.ws(), "r2", "stdout", &[], "wrong-token-wrong-token");
    let e = bad.event("connect_failed", SECS).await;
    assert!(e["reason"].as_str().unwrap().contains("HTTP 401"), "{e}");
    let summary = bad.terminate().await;
    assert_eq!(summary["sessions"], 0);
    server.stop().await;

    // No token configured: disabled, not open — with or without a token.
    let server = Server::start(None).await;
    let url = format!("{}/v1/bridge?rig=r1", server.ws());
    let (code, body) = handshake(&url, Some(&format!("Bearer {TOKEN}"))).await;
    assert_eq!(
        (code, body["error"]["code"].as_str()),
        (503, Some("bridge_disabled")),
        "{body}"
    );
    let (code, body) = server
        .api()
        .post(
            "/v1/executions",
            Some(json!({"rig": "r1", "tension": vec![1.0; 6]})),
        )
        .await;
    assert_eq!(
        (code, body["error"]["code"].as_str()),
        (503, Some("bridge_disabled"))
    );
    let (code, _) = server.api().with_token(None).get("/v1/bridge/status").await;
    assert_eq!(code, 503);
    server.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_second_controller_for_the_same_rig_is_refused_with_a_reason() {
    let _serial = bridge_common::serial().await;
    let server = Server::start(Some(TOKEN)).await;
    let mut first = Bridge::spawn(&server.ws(), "twin", "sim", &[]);
    first.event("connected", SECS).await;
    let url = format!("{}/v1/bridge?rig=twin", server.ws());
    let (code, body) = handshake(&url, Some(&format!("Bearer {TOKEN}"))).await;
    assert_eq!(code, 409);
    assert_eq!(body["error"]["code"], "rig_connected");
    assert!(
        body["error"]["message"]
            .as_str()
            .unwrap()
            .contains("already connected"),
        "{body}"
    );
    // A second bridge process for the same rig keeps being refused.
    let mut second = Bridge::spawn(&server.ws(), "twin", "sim", &[]);
    let e = second.event("connect_failed", SECS).await;
    assert!(e["reason"].as_str().unwrap().contains("409"), "{e}");
    // Another rig id is fine.
    let (code, _) = handshake(
        &format!("{}/v1/bridge?rig=other", server.ws()),
        Some(&format!("Bearer {TOKEN}")),
    )
    .await;
    assert_eq!(code, 101);
    let (code, _) = handshake(
        &format!("{}/v1/bridge?rig=bad%20id", server.ws()),
        Some(&format!("Bearer {TOKEN}")),
    )
    .await;
    assert_eq!(code, 400);
    drop(second);
    first.terminate().await;
    server.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_client_killed_mid_execution_is_marked_aborted() {
    let _serial = bridge_common::serial().await;
    let server = Server::start(Some(TOKEN)).await;
    let api = server.api();
    let mut bridge = Bridge::spawn(&server.ws(), "k", "sim", &[]);
    bridge.event("connected", SECS).await;
    let (code, st) = api.post("/v1/executions", Some(long_hold("k", 50.0))).await;
    assert_eq!(code, 201, "{st}");
    let id = st["id"].as_u64().unwrap();
    // Streaming for real before the kill (bounded: a stalled machine must
    // fail the test, not hang it).
    let deadline = tokio::time::Instant::now() + SECS;
    loop {
        let (_, s) = api.get(&format!("/v1/executions/{id}")).await;
        if s["frames_sent"].as_u64().unwrap_or(0) > 20 {
            assert_eq!(s["state"], "running", "{s}");
            break;
        }
        assert!(
            s["state"] == "running" || s["state"] == "pending",
            "execution ended before the kill: {s}"
        );
        assert!(
            tokio::time::Instant::now() < deadline,
            "never streamed: {s}"
        );
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
    bridge.child.start_kill().unwrap(); // SIGKILL: no goodbye
    let s = api.wait_terminal(id, SECS).await;
    assert_eq!(s["state"], "aborted");
    let reason = s["reason"].as_str().unwrap();
    assert!(
        reason.contains("disconnected") || reason.contains("silent"),
        "{reason}"
    );
    assert!(api.wait_rig_gone("k", SECS).await);
    // The journal recorded the abort.
    let (_, list) = api.get("/v1/executions?rig=k").await;
    assert_eq!(list["executions"][0]["state"], "aborted");
    server.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_stopped_server_leaves_the_rig_safe_within_the_timeout_and_the_client_reconnects() {
    let _serial = bridge_common::serial().await;
    let dir =
        std::env::temp_dir().join(format!("musculoplan-bridge-restart-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let journal = dir.join("journal.sqlite3");
    let _ = std::fs::remove_file(&journal);
    let config = || HubConfig {
        token: Some(TOKEN.into()),
        journal: JournalPath::File(journal.clone()),
        timeout: Duration::from_secs(2),
        ..HubConfig::default()
    };
    let server = Server::start_with("127.0.0.1:0".parse().unwrap(), config()).await;
    let addr = server.addr;
    let probe = UdpProbe::bind().await;
    // 300 ms: long enough that a stall of the shared CI cores does not trip
    // it before the stop (the 50 ms default is timed in the silent-server test).
    let mut bridge = Bridge::spawn(&server.ws(), "rs", &probe.url(), &["--watchdog-ms", "300"]);
    bridge.event("connected", SECS).await;
    let (code, st) = server
        .api()
        .post("/v1/executions", Some(long_hold("rs", 80.0)))
        .await;
    assert_eq!(code, 201, "{st}");
    let id = st["id"].as_u64().unwrap();
    let streamed = probe.until(SECS, |f| f.phase == Phase::Hold).await;
    assert_eq!(streamed[0].1.source, FrameSource::Startup);

    let stopping = tokio::time::Instant::now();
    server.stop().await;
    // The next datagram is the safe set-point, sent by the bridge itself
    // (on the Close frame, or by the watchdog if the link just went quiet).
    let tail = probe.until(SECS, |f| f.phase == Phase::Safe).await;
    let (at_safe, safe) = tail.last().unwrap();
    let gap = at_safe.duration_since(stopping);
    assert!(
        matches!(safe.source, FrameSource::LinkLost | FrameSource::Watchdog),
        "{safe:?}"
    );
    assert_eq!(safe.tension, [0.0; 6]);
    eprintln!(
        "server stopped: safe set-point ({:?}) {:.1} ms after the stop began",
        safe.source,
        gap.as_secs_f64() * 1e3
    );
    // Coarse bound (watchdog 300 ms; loaded CI cores).
    assert!(gap < Duration::from_secs(1), "safe only after {gap:?}");
    assert!(
        tail.iter()
            .all(|(_, f)| f.tension.iter().all(|&x| x <= 80.0))
    );

    // The server comes back on the same address: the bridge reconnects by
    // itself, and the interrupted execution is on record as aborted.
    let server = Server::start_with(addr, config()).await;
    let lost = bridge.event("disconnected", SECS).await;
    assert!(!lost["reason"].as_str().unwrap().is_empty());
    bridge.event("connected", SECS).await;
    let api = server.api();
    api.wait_rig("rs", SECS).await;
    let (_, old) = api.get(&format!("/v1/executions/{id}")).await;
    assert_eq!(old["state"], "aborted", "{old}");
    assert!(
        old["reason"].as_str().unwrap().contains("shutting down"),
        "{old}"
    );
    // And it streams again.
    let (code, st) = api.post("/v1/executions", Some(json!({"rig": "rs", "tension": vec![20.0; 6], "ramp": 0.1, "hold": 0.2, "rate_hz": 200}))).await;
    assert_eq!(code, 201, "{st}");
    probe
        .until(SECS, |f| {
            f.source == FrameSource::Server && f.phase == Phase::Hold && f.tension == [20.0; 6]
        })
        .await;
    let end = api.wait_terminal(st["id"].as_u64().unwrap(), SECS).await;
    // Completed — unless a stall of the shared CI cores tripped the
    // watchdog, which the server then reports as the abort reason.
    assert!(
        end["state"] == "completed"
            || end["reason"]
                .as_str()
                .is_some_and(|r| r.contains("watchdog")),
        "{end}"
    );
    bridge.terminate().await;
    server.stop().await;
    let _ = std::fs::remove_dir_all(&dir);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_silent_server_trips_the_watchdog_which_latches() {
    let _serial = bridge_common::serial().await;
    let mut fake = FakeServer::start().await;
    let probe = UdpProbe::bind().await;
    // A 250 ms watchdog, not the default 50 ms: with 50 ms, a scheduling
    // stall of the bridge process on a loaded 2-core machine tripped the
    // watchdog in the middle of the 5 ms stream (rightly: no frame had come
    // for 50 ms), and the timing below failed 1 run in 20. The timing of the
    // trip itself is tested exactly, without sleeping, in the client core.
    let mut bridge = Bridge::spawn(&fake.ws(), "quiet", &probe.url(), &["--watchdog-ms", "250"]);
    let mut conn = fake.accept().await;
    assert_eq!(conn.hello.watchdog_ms, 250);
    probe
        .until(SECS, |f| f.source == FrameSource::Startup)
        .await;
    let mut last_sent = tokio::time::Instant::now();
    for seq in 1..=20 {
        conn.frame(seq, seq as f64 * 0.005, [seq as f64; 6], Phase::Ramp)
            .await;
        last_sent = tokio::time::Instant::now();
        tokio::time::sleep(Duration::from_millis(5)).await;
    }
    // Then nothing — but the connection stays open.
    let tail = probe.until(SECS, |f| f.phase == Phase::Safe).await;
    let (at_safe, safe) = tail.last().unwrap();
    assert_eq!(
        (safe.source, safe.tension),
        (FrameSource::Watchdog, [0.0; 6])
    );
    assert!(tail.iter().any(|(_, f)| f.source == FrameSource::Server));
    // The watchdog measures arrivals, and the last frame arrived after it
    // was sent; the sink wrote it up to the jitter buffer's delay later,
    // so the gap is taken from the send, not from the sink's write.
    let gap = at_safe.duration_since(last_sent);
    eprintln!(
        "silent server: watchdog safe set-point {:.1} ms after the last frame was sent (timeout 250 ms)",
        gap.as_secs_f64() * 1e3
    );
    assert!(
        gap >= Duration::from_millis(250) && gap < Duration::from_secs(2),
        "{gap:?}"
    );
    bridge.event("watchdog", SECS).await;
    // Late frames of the same execution are ignored: the rig stays safe.
    for seq in 21..=30 {
        conn.frame(seq, 0.1, [30.0; 6], Phase::Hold).await;
    }
    assert!(
        probe.recv(Duration::from_millis(300)).await.is_none(),
        "a latched bridge forwarded a frame"
    );
    // A new execution unlatches.
    conn.send(&ServerMessage::Execution(ExecutionNotice {
        id: 2,
        state: ExecutionState::Running,
        reason: None,
    }))
    .await;
    conn.frame(31, 0.0, [1.0; 6], Phase::Ramp).await;
    let (_, f) = probe.recv(SECS).await.unwrap();
    assert_eq!(
        (f.source, f.server_seq, f.tension),
        (FrameSource::Server, 31, [1.0; 6])
    );
    let summary = bridge.terminate().await;
    assert_eq!(summary["watchdog_trips"], 1);
}

/// A real server and a connected `musculoplan bridge` whose sink is a UDP
/// probe, held for one test at a time.
struct UdpRig {
    server: Server,
    api: bridge_common::Api,
    probe: UdpProbe,
    bridge: Bridge,
    _serial: tokio::sync::MutexGuard<'static, ()>,
}

impl UdpRig {
    /// Rig `rig`, the bridge started with `extra` flags.
    async fn start(rig: &str, extra: &[&str]) -> UdpRig {
        let serial = bridge_common::serial().await;
        let server = Server::start(Some(TOKEN)).await;
        let probe = UdpProbe::bind().await;
        let mut bridge = Bridge::spawn(&server.ws(), rig, &probe.url(), extra);
        bridge.event("connected", SECS).await;
        UdpRig {
            api: server.api(),
            server,
            probe,
            bridge,
            _serial: serial,
        }
    }

    /// Stops the bridge (its summary returned), then the server.
    async fn stop(self) -> serde_json::Value {
        let summary = self.bridge.terminate().await;
        self.server.stop().await;
        summary
    }
}

/// Starts `execution` on rig `es` behind a UDP probe, pulls the e-stop
/// once a frame the rig received satisfies `streaming`, and checks that the
/// sink got the safe set-point at once (no ramp down before it, at most
/// frames already in flight, all of the hold), nothing after, and that the
/// execution ended aborted by the e-stop. Returns the frames from the
/// e-stop's pull to the safe one, the safe one last.
async fn estop_mid_stream(
    rig: &mut UdpRig,
    execution: serde_json::Value,
    streaming: impl Fn(&SinkFrame) -> bool,
) -> Vec<SinkFrame> {
    let (api, probe) = (&rig.api, &rig.probe);
    let (code, st) = api.post("/v1/executions", Some(execution)).await;
    assert_eq!(code, 201, "{st}");
    let id = st["id"].as_u64().unwrap();
    probe.until(SECS, streaming).await;
    let (code, resp) = api.post("/v1/bridge/estop", None).await;
    assert_eq!(code, 200, "{resp}");
    assert_eq!(resp["rigs"], json!(["es"]));
    assert_eq!(resp["aborted"], json!([id]));
    let tail: Vec<SinkFrame> = probe
        .until(SECS, |f| f.phase == Phase::Safe)
        .await
        .into_iter()
        .map(|(_, f)| f)
        .collect();
    let safe = tail.last().unwrap();
    assert_eq!((safe.source, safe.tension), (FrameSource::Estop, [0.0; 6]));
    assert!(
        tail[..tail.len() - 1]
            .iter()
            .all(|f| f.phase == Phase::Hold && f.source == FrameSource::Server),
        "{tail:?}"
    );
    assert!(
        probe.recv(Duration::from_millis(300)).await.is_none(),
        "nothing after the e-stop"
    );
    rig.bridge.event("estop", SECS).await;
    let s = rig.api.wait_terminal(id, SECS).await;
    assert_eq!(s["state"], "aborted");
    assert!(s["reason"].as_str().unwrap().starts_with("e-stop"), "{s}");
    tail
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_estop_reaches_the_sink_at_once_and_latches() {
    // The e-stop is not the watchdog: a generous watchdog keeps a loaded CI
    // machine's stalls from tripping it during the rest of the test.
    let mut rig = UdpRig::start("es", &["--watchdog-ms", "1000"]).await;
    let tail = estop_mid_stream(&mut rig, long_hold("es", 120.0), |f| f.phase == Phase::Hold).await;
    let (api, probe) = (&rig.api, &rig.probe);
    assert!(
        tail[..tail.len() - 1]
            .iter()
            .all(|f| f.tension == [120.0; 6])
    );
    // Latched until reset.
    let (code, body) = api
        .post("/v1/executions", Some(long_hold("es", 10.0)))
        .await;
    assert_eq!(
        (code, body["error"]["code"].as_str()),
        (409, Some("estop_latched"))
    );
    let (_, status) = api.get("/v1/bridge/status").await;
    assert_eq!(status["estop"], true);
    api.wait_rig_state("es", "estop", SECS).await;
    let (code, status) = api.post("/v1/bridge/estop/reset", None).await;
    assert_eq!((code, status["estop"].as_bool()), (200, Some(false)));
    let (code, st) = api.post("/v1/executions", Some(json!({"rig": "es", "tension": vec![5.0; 6], "ramp": 0.1, "hold": 0.1, "rate_hz": 200}))).await;
    assert_eq!(code, 201, "{st}");
    let after = probe
        .until(SECS, |f| {
            f.source == FrameSource::Server && f.phase == Phase::Safe
        })
        .await;
    assert!(
        after.iter().any(|(_, f)| f.tension == [5.0; 6]),
        "the bridge unlatched for the new execution"
    );
    rig.stop().await;
}

/// A slow tracking command: every muscle from 10 N up to 110 N over 20 s
/// (5 N/s), linear between instants 1 s apart, then held at 110 N.
fn slow_command() -> serde_json::Value {
    let t: Vec<f64> = (0..=20).map(f64::from).collect();
    let tension: Vec<[f64; 6]> = t.iter().map(|&t| [10.0 + 5.0 * t; 6]).collect();
    json!({"t": t, "tension": tension, "hold": "linear", "terminal": vec![110.0; 6]})
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_estop_during_a_tracking_command_reaches_the_safe_setpoint_at_once() {
    let mut rig = UdpRig::start("es", &["--watchdog-ms", "1000"]).await;
    let execution = json!({"rig": "es", "command": slow_command(), "ramp": 0.1, "hold": 5.0, "release": 0.2, "rate_hz": 200});
    // Into the command: past its first value, well before its end.
    let tail = estop_mid_stream(&mut rig, execution, |f| {
        f.phase == Phase::Hold && f.tension[0] > 10.5
    })
    .await;
    // The frames before the safe one were on the command, mid-way.
    assert!(
        tail[..tail.len() - 1]
            .iter()
            .all(|f| f.tension.iter().all(|&x| (10.0..110.0).contains(&x))),
        "{tail:?}"
    );
    let (code, body) = rig
        .api
        .post(
            "/v1/executions",
            Some(json!({"rig": "es", "command": slow_command()})),
        )
        .await;
    assert_eq!(
        (code, body["error"]["code"].as_str()),
        (409, Some("estop_latched"))
    );
    let summary = rig.stop().await;
    assert_eq!(summary["setpoint"], json!(vec![0.0; 6]));
}

/// Fig. 4 planned with the tracking method (`simulate` off).
fn fig4_tracking(path: &str, arrival_time: f64) -> serde_json::Value {
    json!({
        "start": [0.2, 0.4], "goal": [-0.2, 0.2], "method": "tracking",
        "path": path, "arrival_time": arrival_time, "simulate": false,
    })
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn tracking_commands_the_rig_cannot_follow_are_refused_and_never_reach_a_sink() {
    // The defaults: 0..500 N, 2 000 N/s, streamed at 90 % of it.
    let rig = UdpRig::start("trk", &[]).await;
    let (api, probe) = (&rig.api, &rig.probe);
    probe.recv(SECS).await.unwrap(); // startup
    let refused = |body: serde_json::Value| async move {
        let (code, body) = api.post("/v1/executions", Some(body)).await;
        let e = &body["error"];
        (
            code,
            e["code"].as_str().unwrap_or_default().to_string(),
            e["field"].as_str().unwrap_or_default().to_string(),
            e["message"].as_str().unwrap_or_default().to_string(),
        )
    };
    // Planned commands too fast for the slew limit: Fig. 4's cubic path
    // over 0.5 s steps by 103 N at T (within one frame); the quintic over
    // 0.5 s needs 1 830 N/s between instants. Refused, not smoothed.
    for (path, culprit) in [
        ("cubic", "command.terminal"),
        ("quintic", "command.tension["),
    ] {
        let (code, error, field, message) = refused(json!({
            "rig": "trk", "plan": fig4_tracking(path, 0.5), "rate_hz": 500,
        }))
        .await;
        assert_eq!(
            (code, error.as_str(), field.as_str()),
            (422, "out_of_range", "plan"),
            "{message}"
        );
        assert!(
            message.starts_with(&format!("the planned {culprit}"))
                && message.contains("above the execution's slew limit of 1800.0 N/s"),
            "{message}"
        );
    }
    // A command given as it is: each refusal names its field.
    let with = |edit: &dyn Fn(&mut serde_json::Value)| {
        let mut c = slow_command();
        edit(&mut c);
        json!({"rig": "trk", "command": c})
    };
    let cases = [
        // m4 up by 390 N within 0.1 s: 3 900 N/s.
        (
            with(&|c| {
                c["t"][1] = json!(0.1);
                c["tension"][1] = json!([10.0, 10.0, 10.0, 400.0, 10.0, 10.0]);
            }),
            "out_of_range",
            "command.tension[1]",
        ),
        (
            with(&|c| c["tension"][3] = json!([10.0, 10.0, 10.0, 10.0, 500.5, 10.0])),
            "out_of_range",
            "command.tension[3]",
        ),
        (
            with(&|c| c["terminal"] = json!([110.0, 110.0, 110.0, 110.0, 110.0, 600.0])),
            "out_of_range",
            "command.terminal",
        ),
        // A 20 N step at T, within one 2 ms frame.
        (
            with(&|c| c["terminal"] = json!([110.0, 110.0, 110.0, 110.0, 110.0, 130.0])),
            "out_of_range",
            "command.terminal",
        ),
        (
            with(&|c| c["t"][5] = json!(4.0)),
            "invalid_request",
            "command.t[5]",
        ),
        (
            with(&|c| c["t"][0] = json!(0.5)),
            "invalid_request",
            "command.t[0]",
        ),
        (
            with(&|c| c["t"] = json!([0.0, 1.0])),
            "invalid_request",
            "command.tension",
        ),
        (
            with(&|c| c["residual"] = json!([0.0, 0.0])),
            "invalid_request",
            "command.residual",
        ),
        (
            with(&|c| c["t"][20] = json!(61.0)),
            "out_of_range",
            "command.t[20]",
        ),
    ];
    for (body, code_word, want) in cases {
        let (code, error, field, message) = refused(body).await;
        assert_eq!(
            (code, error.as_str(), field.as_str()),
            (422, code_word, want),
            "{message}"
        );
    }
    // Malformed JSON shapes are the body's errors, as for every request.
    for body in [
        with(&|c| c["hold"] = json!("cubic")),
        with(&|c| c["dt"] = json!(0.01)),
    ] {
        let (code, error, field, message) = refused(body).await;
        assert_eq!(
            (code, error.as_str()),
            (422, "invalid_request"),
            "{message}"
        );
        assert!(field.starts_with("command"), "{field}: {message}");
    }
    // Exactly one of tension, plan and command.
    let mut both = with(&|_| ());
    both["tension"] = json!(vec![1.0; 6]);
    let (code, error, _, message) = refused(both).await;
    assert_eq!(
        (code, error.as_str()),
        (422, "invalid_request"),
        "{message}"
    );
    assert!(
        probe.recv(Duration::from_millis(300)).await.is_none(),
        "nothing reached the sink"
    );
    // The rig was never reserved by the refusals: the command as it is runs.
    let (code, st) = api
        .post(
            "/v1/executions",
            Some(json!({"rig": "trk", "command": slow_command(), "ramp": 0.1})),
        )
        .await;
    assert_eq!(code, 201, "{st}");
    assert_eq!(
        (st["command_duration"].as_f64(), st["target"].clone()),
        (Some(20.0), json!(vec![110.0; 6]))
    );
    let (code, _) = api
        .post(&format!("/v1/executions/{}/stop", st["id"]), None)
        .await;
    assert_eq!(code, 202);
    let s = api.wait_terminal(st["id"].as_u64().unwrap(), SECS).await;
    assert_eq!(s["state"], "stopped", "{s}");
    rig.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn out_of_range_tensions_never_reach_a_sink() {
    let _serial = bridge_common::serial().await;
    // 1. The server refuses a target outside the rig's limits (not clamped).
    let server = Server::start(Some(TOKEN)).await;
    let api = server.api();
    let probe = UdpProbe::bind().await;
    let mut bridge = Bridge::spawn(
        &server.ws(),
        "lim",
        &probe.url(),
        &[
            "--v-max",
            "100",
            "--v-min",
            "0,0,2,0,0,0",
            "--safe-tension",
            "0,0,2,0,0,0",
        ],
    );
    bridge.event("connected", SECS).await;
    let (_, startup) = probe.recv(SECS).await.unwrap();
    assert_eq!(
        (startup.source, startup.tension),
        (FrameSource::Startup, [0.0, 0.0, 2.0, 0.0, 0.0, 0.0])
    );
    for tension in [
        json!([10, 10, 10, 100.5, 10, 10]),
        json!([10, 10, 1, 10, 10, 10]),
        json!([10, 10, 10, -1, 10, 10]),
    ] {
        let (code, body) = api
            .post(
                "/v1/executions",
                Some(json!({"rig": "lim", "tension": tension})),
            )
            .await;
        assert_eq!(code, 422, "{body}");
        assert_eq!(body["error"]["field"], "tension");
    }
    // A plan whose tension exceeds the rig's 100 N (Fig. 4 shaped: 204 N on m3).
    let (code, body) = api
        .post(
            "/v1/executions",
            Some(bridge_common::fig4_request("lim", 1.0, 200.0)),
        )
        .await;
    assert_eq!(
        (code, body["error"]["field"].as_str()),
        (422, Some("plan")),
        "{body}"
    );
    assert!(
        body["error"]["message"].as_str().unwrap().contains("m3"),
        "{body}"
    );
    assert!(
        probe.recv(Duration::from_millis(300)).await.is_none(),
        "nothing reached the sink"
    );
    bridge.terminate().await;
    server.stop().await;

    // 2. A hostile server: the bridge clamps, slew-limits, drops non-finite,
    //    duplicate and out-of-order frames.
    let mut fake = FakeServer::start().await;
    let probe = UdpProbe::bind().await;
    let bridge = Bridge::spawn(
        &fake.ws(),
        "lim",
        &probe.url(),
        &["--v-max", "100", "--slew", "1000", "--watchdog-ms", "2000"],
    );
    let mut conn = fake.accept().await;
    probe.recv(SECS).await.unwrap(); // startup
    // (seq, tension): NaN and ∞ travel as JSON null and make the frame
    // unreadable; seq must increase.
    let hostile: [(u64, [f64; 6]); 8] = [
        (1, [1e6, -50.0, 1e300, 100.0, 99.0, 0.0]), // applied, clamped and slew-limited
        (2, [f64::NAN, 0.0, 0.0, 0.0, 0.0, 0.0]),   // dropped: not finite
        (3, [f64::INFINITY; 6]),                    // dropped: not finite
        (3, [200.0; 6]),                            // applied (3 > 1), clamped to 100
        (3, [300.0; 6]),                            // dropped: duplicate
        (2, [400.0; 6]),                            // dropped: out of order
        (4, [-1e9; 6]),                             // applied, clamped to 0
        (5, [150.0; 6]),                            // applied, clamped
    ];
    for (seq, tension) in hostile {
        conn.frame(seq, seq as f64 * 0.01, tension, Phase::Hold)
            .await;
        tokio::time::sleep(Duration::from_millis(10)).await;
    }
    let mut got: Vec<SinkFrame> = Vec::new();
    while let Some((_, f)) = probe.recv(Duration::from_millis(500)).await {
        got.push(f);
    }
    // Catch-up frames repeat the server seq they are heading for.
    let mut applied: Vec<u64> = got.iter().map(|f| f.server_seq).collect();
    applied.dedup();
    assert_eq!(
        applied,
        [1, 3, 4, 5],
        "only valid, in-order frames were forwarded"
    );
    for f in &got {
        assert!(f.limited, "{f:?}");
        for &x in &f.tension {
            assert!(x.is_finite() && (0.0..=100.0).contains(&x), "{f:?}");
        }
    }
    // Slew: 1000 N/s with a 20 ms burst ⇒ never more than 20 N + 1 N/ms of the gap.
    assert!(
        got[0].tension.iter().all(|&x| x <= 20.0 + 1e-3),
        "{:?}",
        got[0].tension
    );
    let summary = bridge.terminate().await;
    assert!(
        summary["setpoint"]
            .as_array()
            .unwrap()
            .iter()
            .all(|x| x.as_f64() == Some(0.0))
    );
}
