//! Regression cases found by the hardening runs (fuzzing, schemathesis, the
//! load and fault scripts; docs/reliability.md), each reproducing the
//! original failure.

mod bridge_common;

use std::process::Stdio;
use std::time::Duration;

use bridge_common::{Server, TOKEN};
use tokio::io::{AsyncBufReadExt, BufReader};

/// The bridge's standard error from its start to its `connected` event.
async fn bridge_log(server: &Server, rig: &str, rust_log: &str) -> String {
    let mut child = tokio::process::Command::new(env!("CARGO_BIN_EXE_musculoplan"))
        .args(["bridge", "--server", &server.ws(), "--rig", rig])
        .args(["--sink", "sim"])
        .env("MUSCULOPLAN_BRIDGE_TOKEN", TOKEN)
        .env("RUST_LOG", rust_log)
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .kill_on_drop(true)
        .spawn()
        .expect("spawn musculoplan bridge");
    let mut lines = BufReader::new(child.stderr.take().unwrap()).lines();
    let mut log = Vec::new();
    // The handshake request is logged before it is sent, `connected`
    // once the server's welcome arrived: the log is complete at that line.
    let read = tokio::time::timeout(Duration::from_secs(20), async {
        while let Ok(Some(line)) = lines.next_line().await {
            let done = line.contains("\"event\":\"connected\"");
            log.push(line);
            if done {
                break;
            }
        }
    })
    .await;
    child.kill().await.unwrap();
    let log = log.join("\n");
    assert!(read.is_ok(), "the bridge did not connect:\n{log}");
    log
}

/// Found by `scripts/faults.sh` (token check with `RUST_LOG=trace`): the
/// bridge printed its bearer token, because tungstenite logs the whole
/// handshake request, `Authorization` header included, at trace level.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_bridge_never_logs_its_token_even_at_trace_level() {
    let _serial = bridge_common::serial().await;
    let server = Server::start(Some(TOKEN)).await;
    let everything = bridge_log(&server, "trace-all", "trace").await;
    // Not vacuous: trace logging was on, tungstenite's included.
    assert!(everything.contains("TRACE"), "{everything}");
    assert!(everything.contains("tungstenite"), "{everything}");
    assert!(!everything.contains(TOKEN), "the token is in the log");
    // Asking for exactly the module that logs the request does not help.
    let targeted = bridge_log(
        &server,
        "trace-one",
        "warn,tungstenite::handshake::client=trace",
    )
    .await;
    assert!(!targeted.contains(TOKEN), "the token is in the log");
    server.stop().await;
}
