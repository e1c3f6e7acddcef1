//! Regression cases found by the hardening runs (fuzzing, schemathesis, the
//! load and fault scripts; docs/reliability.md), each reproducing the
//! original failure.

mod bridge_common;

use std::process::Stdio;
use std::time::Duration;

use bridge_common::{Server, TOKEN};
use tokio::io::{AsyncBufReadExt, BufReader};

/// The bridge's standard error from its start to its `connected` event
/// (`extra`: more flags).
async fn bridge_log(url: &str, rig: &str, rust_log: &str, token: &str, extra: &[&str]) -> String {
    let mut child = tokio::process::Command::new(env!("CARGO_BIN_EXE_musculoplan"))
        .args(["bridge", "--server", url, "--rig", rig])
        .args(["--sink", "sim"])
        .args(extra)
        .env("MUSCULOPLAN_BRIDGE_TOKEN", token)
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
    let everything = bridge_log(&server.ws(), "trace-all", "trace", TOKEN, &[]).await;
    // Not vacuous: trace logging was on, tungstenite's included.
    assert!(everything.contains("TRACE"), "{everything}");
    assert!(everything.contains("tungstenite"), "{everything}");
    assert!(!everything.contains(TOKEN), "the token is in the log");
    // Asking for exactly the module that logs the request does not help.
    let targeted = bridge_log(
        &server.ws(),
        "trace-one",
        "warn,tungstenite::handshake::client=trace",
        TOKEN,
        &[],
    )
    .await;
    assert!(!targeted.contains(TOKEN), "the token is in the log");
    server.stop().await;

    // A rig's own credential over wss:// (TLS handshake, then the upgrade).
    const RIG: &str = "trace-rig-token-0123456789";
    let dir = bridge_common::scratch("trace-tls");
    let (cert_pem, key_pem) = bridge_common::write_self_signed(&dir);
    let tls = Server::start_tls(
        "127.0.0.1:0".parse().unwrap(),
        musculoplan::bridge::server::hub::HubConfig {
            credentials: Some(
                musculoplan::bridge::server::credentials::CredentialSet::parse(
                    &bridge_common::credentials_file(&[("rig", "trace-tls", RIG)]),
                )
                .unwrap(),
            ),
            ..Default::default()
        },
        Some(musculoplan::tls::server_config(&cert_pem, &key_pem).unwrap()),
    )
    .await;
    let url = format!("wss://localhost:{}", tls.addr.port());
    let ca = ["--ca", cert_pem.to_str().unwrap()];
    let secure = bridge_log(&url, "trace-tls", "trace", RIG, &ca).await;
    assert!(secure.contains("TRACE"), "{secure}");
    assert!(!secure.contains(RIG), "the rig's token is in the log");
    tls.stop().await;
    let _ = std::fs::remove_dir_all(&dir);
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
    use musculoplan::bridge::shared::codec::{decode_line, encode_line};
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

/// Every number of a plan's JSON, with its path, that is `null` where the
/// contract wants a number (serde_json writes NaN and ∞ as `null`). The
/// sensitivity's `null`s are the contract's for an unstable goal; callers
/// check that they come only with one.
fn nulls(v: &serde_json::Value, path: &str, out: &mut Vec<String>) {
    match v {
        serde_json::Value::Null
            if !(path.starts_with("potential.values")
                || path == "metrics.settling_time"
                || path == "sensitivity.drift_per_mm"
                || path == "sensitivity.certified_per_mm"
                || path == "sensitivity.muscles") =>
        {
            out.push(path.to_string())
        }
        serde_json::Value::Array(a) => a.iter().for_each(|x| nulls(x, path, out)),
        serde_json::Value::Object(o) => o.iter().for_each(|(k, x)| {
            let p = if path.is_empty() {
                k.clone()
            } else {
                format!("{path}.{k}")
            };
            nulls(x, &p, out)
        }),
        _ => {}
    }
}

/// Found by the `plan_request` fuzz target (600 s run): an arrival time of
/// 5.01e-104 s — accepted, although the OpenAPI document says minimum
/// 0.001 — made the computed torques of Eq. (26) (∝ 1/T²) overflow;
/// Nelder–Mead returned a non-finite objective, and the 200 response carried
/// `"objective": null`, which the response schema does not allow. Arrival
/// times below 1 ms are now refused (422 naming `arrival_time`), as
/// documented; at exactly 1 ms every number of the plan is finite.
#[test]
fn arrival_times_below_one_millisecond_are_refused_and_the_minimum_plans_finitely() {
    use musculoplan::error::ErrorCode;
    use musculoplan::planner;
    use musculoplan_api::PlanRequest;
    use musculoplan_api::decode::decode_json;
    let crash = br#"{"start": [-0.2, 0.3], "goal": [-0.2, 0.45], "arrival_time": 5.01e-0104, "solver": "nelder_mead", "min_stiffness": null, "simulate": false}"#;
    let req: PlanRequest = decode_json(crash).unwrap();
    let e = planner::plan(&req).unwrap_err();
    assert_eq!(
        (e.code, e.field.as_deref()),
        (ErrorCode::OutOfRange, Some("arrival_time")),
        "{e:?}"
    );
    for solver in ["socp", "nelder_mead"] {
        for method in ["shaped", "conventional"] {
            for t in [1e-300, 1e-9, 9.99e-4] {
                let body = format!(
                    r#"{{"start":[-0.2,0.3],"goal":[-0.2,0.45],"arrival_time":{t:e},"solver":"{solver}","method":"{method}","min_stiffness":null,"simulate":false}}"#
                );
                let e = planner::plan(&decode_json(body.as_bytes()).unwrap()).unwrap_err();
                assert_eq!(e.field.as_deref(), Some("arrival_time"), "{body}: {e:?}");
            }
            let body = format!(
                r#"{{"start":[-0.2,0.3],"goal":[-0.2,0.45],"arrival_time":0.001,"solver":"{solver}","method":"{method}","min_stiffness":null,"simulate":{{"duration":0.2,"dt":0.01}}}}"#
            );
            match planner::plan(&decode_json(body.as_bytes()).unwrap()) {
                Ok(resp) => {
                    let mut bad = Vec::new();
                    nulls(&serde_json::to_value(&resp).unwrap(), "", &mut bad);
                    assert!(bad.is_empty(), "{body}: null at {bad:?}");
                    // No drift is reported exactly when the goal is unstable.
                    assert_eq!(
                        resp.sensitivity.drift_per_mm.is_none(),
                        !resp.stability.stable,
                        "{body}"
                    );
                    assert_eq!(
                        resp.sensitivity.muscles.is_none(),
                        resp.sensitivity.drift_per_mm.is_none()
                    );
                    assert_eq!(
                        resp.sensitivity.certified_per_mm.is_none(),
                        resp.sensitivity.drift_per_mm.is_none()
                    );
                }
                // Refusing is fine; a 200 with a null where a number belongs is not.
                Err(e) => assert_ne!(e.code, ErrorCode::Internal, "{body}: {e:?}"),
            }
        }
    }
}
