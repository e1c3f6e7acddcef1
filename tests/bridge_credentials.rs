//! Credentials by role on the real server: a rig's token opens only its
//! own rig's session and starts nothing, an operator's starts and stops
//! executions but opens no rig session, any valid credential presses the
//! e-stop; a rig id cannot be taken over while its controller is away; the
//! journal records which credential caused each execution and event; a
//! revoked rig credential loses its session; a running `musculoplan
//! serve` re-reads its credentials file on SIGHUP (and
//! keeps the old credentials when the new file is bad); no token reaches
//! the server's log at any level.

mod bridge_common;

use std::time::Duration;

use bridge_common::{Api, Bridge, ServeProcess, Server, credentials_file, handshake, scratch};
use musculoplan::bridge::server::credentials::CredentialSet;
use musculoplan::bridge::server::hub::HubConfig;
use serde_json::{Value, json};

const SECS: Duration = Duration::from_secs(15);
/// Shared CI cores stall processes for tens of ms: a watchdog that does
/// not trip on them, so that each execution ends the way the test ends it.
const SLOW_WATCHDOG: &[&str] = &["--watchdog-ms", "1000"];
const OPERATOR: &str = "operator-token-0123456789";
const ARM_A: &str = "arm-a-token-0123456789";
const ARM_B: &str = "arm-b-token-0123456789";

fn lab() -> String {
    credentials_file(&[
        ("operator", "alice", OPERATOR),
        ("rig", "arm-a", ARM_A),
        ("rig", "arm-b", ARM_B),
    ])
}

async fn lab_server() -> Server {
    Server::start_with(
        "127.0.0.1:0".parse().unwrap(),
        HubConfig {
            credentials: Some(CredentialSet::parse(&lab()).unwrap()),
            timeout: Duration::from_secs(2),
            ..HubConfig::default()
        },
    )
    .await
}

fn bearer(token: &str) -> String {
    format!("Bearer {token}")
}

fn long_hold(rig: &str) -> Value {
    json!({"rig": rig, "tension": vec![20.0; 6], "ramp": 0.1, "hold": 60.0, "release": 0.1, "rate_hz": 100})
}

/// Starts a long hold on `rig` as `operator`; its id once it streams.
async fn start_streaming(operator: &Api, rig: &str) -> u64 {
    let (code, st) = operator.post("/v1/executions", Some(long_hold(rig))).await;
    assert_eq!(code, 201, "{st}");
    operator.wait_rig_state(rig, "streaming", SECS).await;
    st["id"].as_u64().unwrap()
}

fn assert_forbidden(code: u16, body: &Value, message: &str) {
    assert_eq!(code, 403, "{body}");
    assert_eq!(body["error"]["code"], "forbidden", "{body}");
    let got = body["error"]["message"].as_str().unwrap_or_default();
    assert!(got.contains(message), "{got:?} lacks {message:?}");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn each_credential_is_held_to_its_role_and_journalled() {
    let _serial = bridge_common::serial().await;
    let server = lab_server().await;
    let socket = |rig: &str| format!("{}/v1/bridge?rig={rig}", server.ws());
    let operator = server.api().with_token(Some(OPERATOR));
    let rig_a = server.api().with_token(Some(ARM_A));

    // A rig token opening another rig: 403, naming both.
    let (code, body) = handshake(&socket("arm-b"), Some(&bearer(ARM_A))).await;
    assert_forbidden(
        code,
        &body,
        "credential \"arm-a\" may open rig \"arm-a\" only, not \"arm-b\"",
    );
    assert_eq!(body["error"]["field"], "rig");
    // An operator token opening a rig session: 403.
    let (code, body) = handshake(&socket("arm-a"), Some(&bearer(OPERATOR))).await;
    assert_forbidden(code, &body, "is an operator credential");
    // An unknown token is 401, as before.
    let (code, _) = handshake(&socket("arm-a"), Some("Bearer not-a-token-0123456789")).await;
    assert_eq!(code, 401);

    // The rig's own token opens its session.
    let mut bridge = Bridge::spawn_with_token(&server.ws(), "arm-a", "sim", SLOW_WATCHDOG, ARM_A);
    bridge.event("connected", SECS).await;

    // A rig token starting, listing, reading or stopping executions, or
    // reading the status or resetting the e-stop: 403.
    let (code, body) = rig_a.post("/v1/executions", Some(long_hold("arm-a"))).await;
    assert_forbidden(code, &body, "credential \"arm-a\" is a rig credential");
    for path in ["/v1/executions", "/v1/executions/1", "/v1/bridge/status"] {
        let (code, body) = rig_a.get(path).await;
        assert_forbidden(code, &body, "needs an operator credential");
    }
    let (code, body) = rig_a.post("/v1/executions/1/stop", None).await;
    assert_forbidden(code, &body, "needs an operator credential");

    // The operator starts one and stops it.
    let first = start_streaming(&operator, "arm-a").await;
    let (code, _) = operator
        .post(&format!("/v1/executions/{first}/stop"), None)
        .await;
    assert_eq!(code, 202);
    assert_eq!(
        operator.wait_terminal(first, SECS).await["state"],
        "stopped"
    );

    // A second one, ended by the rig's own e-stop (any valid credential).
    let second = start_streaming(&operator, "arm-a").await;
    let (code, estop) = rig_a.post("/v1/bridge/estop", None).await;
    assert_eq!(
        (code, &estop["aborted"]),
        (200, &json!([second])),
        "{estop}"
    );
    assert_eq!(
        operator.wait_terminal(second, SECS).await["state"],
        "aborted"
    );
    let (code, _) = rig_a.post("/v1/bridge/estop/reset", None).await;
    assert_eq!(code, 403);
    let (code, status) = operator.post("/v1/bridge/estop/reset", None).await;
    assert_eq!((code, &status["estop"]), (200, &json!(false)), "{status}");

    // The journal names who caused what.
    let journal = server.hub.journal();
    journal.flush().await.unwrap();
    for id in [first, second] {
        assert_eq!(
            journal.credential_of(id).await.unwrap().as_deref(),
            Some("alice")
        );
    }
    let who = |events: Vec<musculoplan::bridge::server::journal::Event>| {
        events
            .into_iter()
            .map(|(_, kind, _, by)| (kind, by))
            .collect::<Vec<_>>()
    };
    assert_eq!(
        who(journal.events_of(first).await.unwrap()),
        [("stop".to_string(), Some("alice".to_string()))]
    );
    assert_eq!(
        who(journal.events_of(second).await.unwrap()),
        [("abort".to_string(), Some("arm-a".to_string()))]
    );
    bridge.terminate().await;
    server.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_rig_id_cannot_be_taken_over_while_its_controller_is_away() {
    let _serial = bridge_common::serial().await;
    let server = lab_server().await;
    let operator = server.api().with_token(Some(OPERATOR));
    let socket = format!("{}/v1/bridge?rig=arm-a", server.ws());
    let mut bridge = Bridge::spawn_with_token(&server.ws(), "arm-a", "sim", SLOW_WATCHDOG, ARM_A);
    bridge.event("connected", SECS).await;
    let session = operator.wait_rig("arm-a", SECS).await["session"].clone();
    // Connected: another rig's or the operator's token is refused (403,
    // not 409: nothing about the rig is told), its own is one too many.
    for token in [ARM_B, OPERATOR] {
        let (code, body) = handshake(&socket, Some(&bearer(token))).await;
        assert_forbidden(code, &body, "");
    }
    let (code, body) = handshake(&socket, Some(&bearer(ARM_A))).await;
    assert_eq!(
        (code, &body["error"]["code"]),
        (409, &json!("rig_connected"))
    );

    // The controller goes away (killed: it will reconnect when restarted).
    drop(bridge);
    assert!(operator.wait_rig_gone("arm-a", SECS).await);
    for token in [ARM_B, OPERATOR] {
        let (code, body) = handshake(&socket, Some(&bearer(token))).await;
        assert_forbidden(code, &body, "");
        let (_, status) = operator.get("/v1/bridge/status").await;
        assert_eq!(status["rigs"], json!([]), "the slot stays free");
    }
    // Its own controller takes its id back.
    let mut back = Bridge::spawn_with_token(&server.ws(), "arm-a", "sim", SLOW_WATCHDOG, ARM_A);
    back.event("connected", SECS).await;
    let again = operator.wait_rig("arm-a", SECS).await["session"].clone();
    assert_ne!(again, session);
    back.terminate().await;
    server.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn revoking_a_rig_credential_ends_its_session_and_keeps_it_out() {
    let _serial = bridge_common::serial().await;
    let server = lab_server().await;
    let operator = server.api().with_token(Some(OPERATOR));
    let mut a = Bridge::spawn_with_token(&server.ws(), "arm-a", "sim", SLOW_WATCHDOG, ARM_A);
    let mut b = Bridge::spawn_with_token(&server.ws(), "arm-b", "sim", SLOW_WATCHDOG, ARM_B);
    a.event("connected", SECS).await;
    b.event("connected", SECS).await;
    let on_a = start_streaming(&operator, "arm-a").await;
    let on_b = start_streaming(&operator, "arm-b").await;

    // The reloaded file drops arm-a; alice and arm-b stay as they were.
    let kept = credentials_file(&[("operator", "alice", OPERATOR), ("rig", "arm-b", ARM_B)]);
    server
        .hub
        .reload_credentials(CredentialSet::parse(&kept).unwrap())
        .unwrap();
    let done = operator.wait_terminal(on_a, SECS).await;
    assert_eq!(
        (&done["state"], &done["reason"]),
        (&json!("aborted"), &json!("credential \"arm-a\" revoked"))
    );
    // The bridge lost its link and went to the safe set-point; it cannot
    // come back with the revoked token.
    a.event("disconnected", SECS).await;
    let refused = a.event("connect_failed", SECS).await;
    assert!(
        refused["reason"].as_str().unwrap_or("").contains("401"),
        "{refused}"
    );
    assert!(operator.wait_rig_gone("arm-a", SECS).await);
    let (code, body) = handshake(
        &format!("{}/v1/bridge?rig=arm-a", server.ws()),
        Some(&bearer(ARM_A)),
    )
    .await;
    assert_eq!(
        (code, &body["error"]["code"]),
        (401, &json!("unauthorized"))
    );
    // The other rig streams on, untouched.
    let (_, b_now) = operator.get(&format!("/v1/executions/{on_b}")).await;
    assert_eq!(b_now["state"], "running", "{b_now}");
    let (code, _) = operator
        .post(&format!("/v1/executions/{on_b}/stop"), None)
        .await;
    assert_eq!(code, 202);
    assert_eq!(operator.wait_terminal(on_b, SECS).await["state"], "stopped");
    let summary = a.terminate().await;
    assert_eq!(summary["setpoint"], json!(vec![0.0; 6]), "{summary}");
    b.terminate().await;
    server.stop().await;
}

/// A token-free copy of the credentials file at `path`.
fn write(path: &std::path::Path, text: &str) {
    let tmp = path.with_extension("tmp");
    std::fs::write(&tmp, text).unwrap();
    std::fs::rename(&tmp, path).unwrap();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn sighup_reloads_the_credentials_file_and_a_bad_file_keeps_the_old_one() {
    let _serial = bridge_common::serial().await;
    let dir = scratch("sighup");
    let file = dir.join("credentials.toml");
    const FIRST: &str = "first-operator-0123456789";
    const SECOND: &str = "second-operator-0123456789";
    write(&file, &credentials_file(&[("operator", "first", FIRST)]));
    let journal = dir.join("journal.sqlite3");
    let server = ServeProcess::spawn(
        &[
            "--listen",
            "127.0.0.1:0",
            "--journal",
            journal.to_str().unwrap(),
        ],
        &[("MUSCULOPLAN_BRIDGE_CREDENTIALS", file.to_str().unwrap())],
        // Every level: no token may reach the log, whatever is logged.
        "trace",
    );
    let addr = server.addr(SECS).await;
    // The SIGHUP handler is installed before this line is logged.
    server.wait_line("SIGHUP reloads them", 1, SECS).await;
    let api = |token: &str| Api {
        base: format!("http://{addr}"),
        client: reqwest::Client::new(),
        token: Some(token.to_string()),
    };
    let status = |token: &'static str| async move { api(token).get("/v1/executions").await.0 };
    assert_eq!((status(FIRST).await, status(SECOND).await), (200, 401));

    // A good file replaces the credentials.
    write(&file, &credentials_file(&[("operator", "second", SECOND)]));
    server.signal("HUP");
    let line = server
        .wait_line("bridge credentials reloaded", 1, SECS)
        .await;
    assert!(
        line.contains("operators=1") && line.contains("rigs=0"),
        "{line}"
    );
    assert_eq!((status(FIRST).await, status(SECOND).await), (401, 200));

    // A bad one is refused with its reason, at warn; the last good one stays.
    write(&file, "[[operator]]\nid = \"x\"\ntoken_sha256 = \"abc\"\n");
    server.signal("HUP");
    let line = server.wait_line("NOT reloaded", 1, SECS).await;
    assert!(line.contains("WARN"), "{line}");
    assert!(
        line.contains("operator[0].token_sha256: 3 characters"),
        "{line}"
    );
    assert_eq!((status(FIRST).await, status(SECOND).await), (401, 200));
    // So is a file that is gone.
    std::fs::remove_file(&file).unwrap();
    server.signal("HUP");
    let line = server.wait_line("NOT reloaded", 2, SECS).await;
    assert!(line.contains("cannot read"), "{line}");
    assert_eq!(status(SECOND).await, 200);

    // The server kept running through all of it; no token was logged.
    server.signal("TERM");
    let mut child = server.child;
    let exit = tokio::time::timeout(SECS, child.wait())
        .await
        .unwrap()
        .unwrap();
    assert!(exit.success(), "{exit:?}");
    let log = server.log.lock().unwrap().join("\n");
    assert!(log.contains("TRACE"), "trace logging was on");
    for token in [FIRST, SECOND] {
        assert!(!log.contains(token), "a token is in the log");
    }
    let _ = std::fs::remove_dir_all(&dir);
}
