//! The deployed shape: `MUSCULOPLAN_BRIDGE_TOKEN=… musculoplan serve` and
//! `musculoplan bridge …` as two processes; the journal is a file that
//! survives the server; SIGTERM on the server closes the bridge session
//! cleanly and the rig is left at its safe set-point.

mod bridge_common;

use std::process::Stdio;
use std::time::Duration;

use bridge_common::{Api, Bridge, TOKEN, UdpProbe, free_port};
use musculoplan_api::bridge::{ExecutionStatus, FrameSource, Phase};
use serde_json::json;

const SECS: Duration = Duration::from_secs(15);

fn serve(port: u16, token: &str, journal: &std::path::Path) -> tokio::process::Child {
    tokio::process::Command::new(env!("CARGO_BIN_EXE_musculoplan"))
        .args(["serve", "--listen", &format!("127.0.0.1:{port}")])
        .arg("--journal")
        .arg(journal)
        .env("MUSCULOPLAN_BRIDGE_TOKEN", token)
        .env_remove("MUSCULOPLAN_BRIDGE_CREDENTIALS")
        .env("RUST_LOG", "warn")
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .kill_on_drop(true)
        .spawn()
        .unwrap()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn serve_and_bridge_processes_stream_journal_and_shut_down_cleanly() {
    let _serial = bridge_common::serial().await;
    let dir = std::env::temp_dir().join(format!("musculoplan-serve-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let journal = dir.join("journal.sqlite3");
    let _ = std::fs::remove_file(&journal);

    // A weak token is refused at startup: the bridge never runs half-protected.
    let mut weak = serve(free_port(), "short", &journal);
    let status = tokio::time::timeout(SECS, weak.wait())
        .await
        .unwrap()
        .unwrap();
    assert!(!status.success());

    let port = free_port();
    let mut server = serve(port, TOKEN, &journal);
    let api = Api {
        base: format!("http://127.0.0.1:{port}"),
        client: reqwest::Client::new(),
        token: Some(TOKEN.into()),
    };
    // Wait for the listener.
    let deadline = tokio::time::Instant::now() + SECS;
    while reqwest::get(format!("{}/healthz", api.base)).await.is_err() {
        assert!(
            tokio::time::Instant::now() < deadline,
            "server did not start"
        );
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
    let probe = UdpProbe::bind().await;
    let mut bridge = Bridge::spawn(
        &format!("ws://127.0.0.1:{port}"),
        "proc",
        &probe.url(),
        &["--watchdog-ms", "1000"],
    );
    bridge.event("connected", SECS).await;
    let (code, st) = api
        .post("/v1/executions", Some(json!({"rig": "proc", "tension": [40.0, 0.0, 25.0, 0.0, 10.0, 5.0], "ramp": 0.2, "hold": 0.2, "rate_hz": 200})))
        .await;
    assert_eq!(code, 201, "{st}");
    let id = st["id"].as_u64().unwrap();
    probe
        .until(SECS, |f| {
            f.source == FrameSource::Server && f.phase == Phase::Safe
        })
        .await;
    assert_eq!(api.wait_terminal(id, SECS).await["state"], "completed");
    // A long one, interrupted by SIGTERM on the server.
    let (_, st) = api
        .post("/v1/executions", Some(json!({"rig": "proc", "tension": vec![30.0; 6], "ramp": 0.1, "hold": 60.0, "rate_hz": 200})))
        .await;
    let interrupted = st["id"].as_u64().unwrap();
    probe.until(SECS, |f| f.phase == Phase::Hold).await;
    let pid = server.id().unwrap().to_string();
    assert!(
        std::process::Command::new("kill")
            .args(["-TERM", &pid])
            .status()
            .unwrap()
            .success()
    );
    let tail = probe.until(SECS, |f| f.phase == Phase::Safe).await;
    let safe = tail.last().unwrap().1;
    assert_eq!(
        (safe.source, safe.tension),
        (FrameSource::LinkLost, [0.0; 6])
    );
    let e = bridge.event("disconnected", SECS).await;
    assert!(
        e["reason"].as_str().unwrap().contains("shutting down"),
        "{e}"
    );
    let status = tokio::time::timeout(SECS, server.wait())
        .await
        .expect("server exits on SIGTERM")
        .unwrap();
    assert!(status.success(), "{status:?}");
    bridge.terminate().await;

    // The journal file holds both executions and every frame.
    let j = musculoplan::bridge::server::journal::Journal::open(
        musculoplan::bridge::server::journal::JournalPath::File(journal.clone()),
    )
    .await
    .unwrap();
    let done: ExecutionStatus = j.get(id).await.unwrap().unwrap();
    assert_eq!(done.state.as_str(), "completed");
    assert_eq!(
        j.frames_of(id).await.unwrap().len() as u64,
        done.frames_sent
    );
    let cut: ExecutionStatus = j.get(interrupted).await.unwrap().unwrap();
    assert_eq!(cut.state.as_str(), "aborted");
    assert_eq!(cut.reason.as_deref(), Some("server shutting down"));
    assert_eq!(
        j.frames_of(interrupted).await.unwrap().len() as u64,
        cut.frames_sent
    );
    drop(j);
    let _ = std::fs::remove_dir_all(&dir);
}
