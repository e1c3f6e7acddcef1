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

/// Found by schemathesis (stateful phase): an execution id beyond `u64`
/// answered 400, a status the OpenAPI document did not list for the route.
/// The answer is the JSON error object, and the document now lists it.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn an_unparsable_execution_id_is_a_documented_json_400() {
    let server = Server::start(Some(TOKEN)).await;
    let api = server.api();
    let doc: serde_json::Value =
        serde_json::to_value(musculoplan::http::openapi::openapi()).unwrap();
    for (method, route, path) in [
        (
            "get",
            "/v1/executions/{id}",
            "/v1/executions/1278493198226452421541888",
        ),
        (
            "get",
            "/v1/executions/{id}/frames",
            "/v1/executions/x/frames",
        ),
        ("post", "/v1/executions/{id}/stop", "/v1/executions/-1/stop"),
    ] {
        let (status, body) = if method == "get" {
            api.get(path).await
        } else {
            api.post(path, None).await
        };
        assert_eq!(status, 400, "{path}: {body}");
        assert_eq!(body["error"]["code"], "bad_request", "{path}: {body}");
        let documented = &doc["paths"][route][method]["responses"]["400"];
        assert_eq!(
            documented["content"]["application/json"]["schema"]["$ref"],
            "#/components/schemas/ErrorBody",
            "{route}"
        );
    }
    server.stop().await;
}

/// Found by the `bridge_codec` fuzz target (not a safety bug; pinned
/// here): the serial line writes tensions to 3 decimals *toward zero* of the
/// f64, and the f64 of `16429.136` lies just below 16429.136, so it is sent
/// as `16429.135`; a decode → encode relay drops up to 1 mN per round. The
/// property that matters holds: no round ever raises a set-point, and each
/// loses less than 1 mN.
#[test]
fn the_line_format_never_rounds_a_tension_up() {
    use musculoplan::bridge::codec::{decode_line, encode_line};
    use musculoplan_api::bridge::{FrameSource, Phase, SinkFrame};
    let mut f = SinkFrame {
        seq: 723_401_728_380_766_730,
        server_seq: 1_083_689_698_570_406_410,
        t: -0.0,
        tension: [16429.136, 0.0, 56.313, 0.0, 38.052, 38.71],
        phase: Phase::Ramp,
        limited: false,
        source: FrameSource::Server,
    };
    assert!(encode_line(&f).contains(",16429.135,0.000,56.313,"));
    for _ in 0..5 {
        let g = decode_line(&encode_line(&f)).unwrap();
        for (a, b) in f.tension.iter().zip(&g.tension) {
            // < 1 mN of the real value, plus the parse back to the f64 below it.
            assert!(b <= a && a - b < 1e-3 + 1e-9, "{a} → {b}");
        }
        f = g;
    }
    // Five rounds: at most 5 mN lower, never higher.
    assert!(f.tension[0] > 16429.136 - 5e-3 - 1e-9 && f.tension[0] < 16429.136);
}
