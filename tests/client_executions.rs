//! The typed client's bridge and execution calls against a real server and
//! a `musculoplan bridge --sink stdout` child process: every route answers
//! its typed value, and every refusal (bridge disabled, no or a wrong
//! token, unknown execution, rig not connected, e-stop latched, a bad
//! query) is a `ClientError::Api` with the status and the error object.

// Only part of the shared server helpers is used here.
#[allow(dead_code)]
mod support;

use std::process::Stdio;
use std::time::Duration;

use musculoplan::bridge::server::hub::{Hub, HubConfig};
use musculoplan_api::ErrorCode;
use musculoplan_api::bridge::{ExecutionRequest, ExecutionState, ExecutionStatus, Phase};
use musculoplan_api::client::{Client, ClientError};
use reqwest::StatusCode;
use support::{Server, client, config};

const TOKEN: &str = "client-test-token-0123456789";
const RIG: &str = "client-rig";

/// The refusal's (status, code).
fn refusal<T: std::fmt::Debug>(r: Result<T, ClientError>) -> (StatusCode, String) {
    match r {
        Err(e @ ClientError::Api { .. }) => {
            (e.status().unwrap(), e.wire_code().unwrap().to_owned())
        }
        other => panic!("not a refusal: {other:?}"),
    }
}

fn with_token(server: &Server, token: Option<&str>) -> Client {
    let builder = Client::builder(&server.base).http_client(client());
    match token {
        Some(t) => builder.bearer_token(t).build().unwrap(),
        None => builder.build().unwrap(),
    }
}

async fn bridged_server() -> Server {
    let hub = Hub::new(HubConfig {
        token: Some(TOKEN.into()),
        // Shared CI cores stall processes for hundreds of ms.
        timeout: Duration::from_secs(2),
        ..HubConfig::default()
    })
    .await
    .unwrap();
    Server::start_with_bridge(config(1, 4), Some(hub)).await
}

/// Polls until `done` holds for the execution, within a generous bound.
async fn wait_for(
    api: &Client,
    id: u64,
    done: impl Fn(&ExecutionStatus) -> bool,
) -> ExecutionStatus {
    for _ in 0..1500 {
        let status = api.execution(id).await.unwrap();
        if done(&status) {
            return status;
        }
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
    panic!("execution {id} never reached the state waited for");
}

#[tokio::test]
async fn without_a_token_configured_the_bridge_is_disabled() {
    let server = Server::start(config(1, 1)).await;
    let api = with_token(&server, Some(TOKEN));
    assert_eq!(
        refusal(api.bridge_status().await),
        (StatusCode::SERVICE_UNAVAILABLE, "bridge_disabled".into())
    );
    assert_eq!(
        refusal(api.executions(None, None).await),
        (StatusCode::SERVICE_UNAVAILABLE, "bridge_disabled".into())
    );
    server.stop().await;
}

#[tokio::test]
async fn executions_run_stop_and_are_refused_through_the_typed_client() {
    let server = bridged_server().await;
    // No token, a wrong one: 401, whatever the route.
    for token in [None, Some("not-the-token-at-all-0000")] {
        let api = with_token(&server, token);
        assert_eq!(
            refusal(api.bridge_status().await),
            (StatusCode::UNAUTHORIZED, "unauthorized".into())
        );
        assert_eq!(
            refusal(api.estop().await),
            (StatusCode::UNAUTHORIZED, "unauthorized".into())
        );
    }
    let api = with_token(&server, Some(TOKEN));
    let status = api.bridge_status().await.unwrap();
    assert!(!status.estop && status.rigs.is_empty(), "{status:?}");
    assert!(
        api.executions(None, None)
            .await
            .unwrap()
            .executions
            .is_empty()
    );
    assert_eq!(
        refusal(api.execution(999).await),
        (StatusCode::NOT_FOUND, "not_found".into())
    );
    let e = api.executions(None, Some(0)).await.unwrap_err();
    assert_eq!(
        (e.status(), e.code(), e.field()),
        (
            Some(StatusCode::UNPROCESSABLE_ENTITY),
            Some(ErrorCode::OutOfRange),
            Some("limit")
        )
    );
    let mut request = ExecutionRequest::with_tension(RIG, [2.0, 4.0, 6.0, 8.0, 10.0, 12.0]);
    request.ramp = 0.1;
    request.hold = 0.2;
    request.release = Some(0.1);
    request.rate_hz = 100.0;
    assert_eq!(
        refusal(api.start_execution(&request).await),
        (StatusCode::CONFLICT, "rig_not_connected".into())
    );

    // A controller PC connects.
    let ws = server.base.replacen("http://", "ws://", 1);
    let mut bridge = tokio::process::Command::new(env!("CARGO_BIN_EXE_musculoplan"))
        .args(["bridge", "--server", &ws, "--rig", RIG, "--sink", "stdout"])
        // The default 50 ms watchdog fires when shared CI cores stall the
        // server for longer; a stall is not what this test is about.
        .args(["--watchdog-ms", "1000"])
        .env("MUSCULOPLAN_BRIDGE_TOKEN", TOKEN)
        .env("RUST_LOG", "warn")
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .kill_on_drop(true)
        .spawn()
        .unwrap();
    let mut rig = None;
    for _ in 0..500 {
        let status = api.bridge_status().await.unwrap();
        rig = status.rigs.into_iter().find(|r| r.rig == RIG);
        if rig.is_some() {
            break;
        }
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
    let rig = rig.expect("the rig connects");
    assert_eq!(rig.sink, "stdout");

    // Run to completion: the journal holds every frame, ending at the safe set-point.
    let started = api.start_execution(&request).await.unwrap();
    assert_eq!(started.rig, RIG);
    assert_eq!(started.target, request.tension.unwrap());
    let done = wait_for(&api, started.id, |s| s.state.is_terminal()).await;
    assert_eq!(done.state, ExecutionState::Completed, "{done:?}");
    let frames = api.execution_frames(started.id).await.unwrap();
    assert_eq!(frames.len() as u64, done.frames_sent);
    assert!(frames.windows(2).all(|w| w[1].seq == w[0].seq + 1));
    let last = frames.last().unwrap();
    assert_eq!((last.phase, last.tension), (Phase::Safe, rig.limits.safe));
    let list = api.executions(Some(RIG), Some(10)).await.unwrap();
    assert_eq!(list.executions.len(), 1);
    assert_eq!(list.executions[0].id, started.id);
    assert!(
        api.executions(Some("another-rig"), None)
            .await
            .unwrap()
            .executions
            .is_empty()
    );

    // A long hold, stopped: released to the safe set-point.
    request.hold = 600.0;
    let long = api.start_execution(&request).await.unwrap();
    wait_for(&api, long.id, |s| s.state == ExecutionState::Running).await;
    assert_eq!(
        refusal(api.start_execution(&request).await),
        (StatusCode::CONFLICT, "rig_busy".into())
    );
    api.stop_execution(long.id).await.unwrap();
    let stopped = wait_for(&api, long.id, |s| s.state.is_terminal()).await;
    assert_eq!(stopped.state, ExecutionState::Stopped, "{stopped:?}");

    // The e-stop latches until reset.
    let estop = api.estop().await.unwrap();
    assert!(estop.estop);
    assert_eq!(estop.rigs, [RIG]);
    assert!(api.bridge_status().await.unwrap().estop);
    assert_eq!(
        refusal(api.start_execution(&request).await),
        (StatusCode::CONFLICT, "estop_latched".into())
    );
    assert!(!api.estop_reset().await.unwrap().estop);

    bridge.kill().await.unwrap();
    server.stop().await;
}
