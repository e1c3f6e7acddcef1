//! Every error status the service can answer, provoked over real HTTP; each
//! body must be the error object of docs/model.md §17 (never plain text).
//! Raw HTTP throughout (malformed bodies, headers, statuses), and the typed
//! client where a well-formed request is refused.

#[path = "support/post.rs"]
mod post;
mod support;

use musculoplan::http::Config;
use musculoplan::planner;
use musculoplan_api::client::ClientError;
use musculoplan_api::{ErrorBody, ErrorCode, PlanRequest};
use post::post_json;
use reqwest::StatusCode;
use serde_json::{Value, json};
use support::{Server, as_json, client, config};
use tokio::io::{AsyncReadExt, AsyncWriteExt};

/// Checks the error object and returns it.
async fn error_of(r: reqwest::Response, status: StatusCode, code: &str) -> Value {
    assert_eq!(r.status(), status);
    assert_eq!(r.headers()["content-type"], "application/json", "{status}");
    let body: Value = r.json().await.unwrap();
    let e = &body["error"];
    assert_eq!(e["code"], code, "{body}");
    assert!(!e["message"].as_str().unwrap().is_empty(), "{body}");
    assert_eq!(body.as_object().unwrap().len(), 1, "only `error`: {body}");
    body
}

#[tokio::test]
async fn malformed_json_is_400() {
    let server = Server::start(config(1, 4)).await;
    for body in [
        "not json",
        r#"{"start": [0.2, 0.4], "goal": ["#,
        r#"{"start": [0.2, 0.4], "goal": [-0.2, 0.2]} extra"#,
        "",
    ] {
        let r = post_json(&server, "/v1/plan", body).await;
        let e = error_of(r, StatusCode::BAD_REQUEST, "invalid_json").await;
        // The same bytes give the same error as the CLI's decoder.
        let want =
            musculoplan_api::decode::decode_json::<PlanRequest>(body.as_bytes()).unwrap_err();
        assert_eq!(e, as_json(&ErrorBody::from(want)), "{body}");
    }
    server.stop().await;
}

#[tokio::test]
async fn invalid_requests_are_422_naming_the_field() {
    let server = Server::start(config(1, 4)).await;
    let base = json!({"start": [0.2, 0.4], "goal": [-0.2, 0.2], "method": "conventional", "simulate": false});
    let with = |patch: Value| {
        let mut b = base.clone();
        for (k, v) in patch.as_object().unwrap() {
            b[k] = v.clone();
        }
        b
    };
    let cases = [
        (with(json!({"sample": 4})), "invalid_request", "sample"),
        (
            with(json!({"goal": [-0.2, "x"]})),
            "invalid_request",
            "goal[1]",
        ),
        (with(json!({"samples": -1})), "invalid_request", "samples"),
        (
            with(json!({"method": "fastest"})),
            "invalid_request",
            "method",
        ),
        (with(json!({"goal": [0.9, 0.0]})), "unreachable", "goal"),
        (with(json!({"start": [0.0, 0.05]})), "unreachable", "start"),
        (with(json!({"samples": 0})), "out_of_range", "samples"),
        (
            with(json!({"arrival_time": -1.0})),
            "out_of_range",
            "arrival_time",
        ),
        (with(json!({"v_min": 600.0})), "out_of_range", "v_min"),
        (
            with(json!({"k_e": [-500, 0, 0, 0, 0, 0]})),
            "infeasible",
            "k_e",
        ),
        (
            with(json!({"arm": {"muscles": []}})),
            "invalid_arrangement",
            "arm.muscles",
        ),
        // The plant is validated exactly like the arm, under its own name.
        (
            with(json!({"plant": {"muscles": []}})),
            "invalid_arrangement",
            "plant.muscles",
        ),
        (
            with(json!({"plant": {"links": [
                {"mass": -1.0, "length": 0.315, "com": 0.1575, "inertia": 0.011, "viscosity": 1.0},
                {"mass": 0.95, "length": 0.234, "com": 0.117, "inertia": 0.004, "viscosity": 1.0}
            ]}})),
            "out_of_range",
            "plant.links[0].mass",
        ),
        // The drift bound: shaped only, one of two forms, a positive value.
        (
            with(json!({"max_sensitivity": {"relative": 1.2}})),
            "invalid_request",
            "max_sensitivity",
        ),
        (
            with(json!({"method": "shaped", "max_sensitivity": {"relative": -1.0}})),
            "out_of_range",
            "max_sensitivity.relative",
        ),
        (
            with(json!({"method": "shaped", "max_sensitivity": {"percent": 20}})),
            "invalid_request",
            "max_sensitivity",
        ),
        (
            with(json!({"method": "shaped", "max_sensitivity": {"absolute": 1e-6}})),
            "infeasible",
            "max_sensitivity",
        ),
        // Tracking: its own fields, refused by the other methods.
        (
            with(json!({"method": "tracking", "command_dt": 0})),
            "out_of_range",
            "command_dt",
        ),
        (
            with(json!({"method": "tracking", "command_dt": 0.3})),
            "out_of_range",
            "command_dt",
        ),
        (
            with(json!({"method": "tracking", "terminal": [-900, 0, 0, 0, 0, 0]})),
            "infeasible",
            "terminal",
        ),
        (
            with(json!({"method": "tracking", "terminal": "fastest"})),
            "invalid_request",
            "terminal",
        ),
        (
            with(json!({"command_dt": 0.01})),
            "invalid_request",
            "command_dt",
        ),
        (with(json!({"path": "spline"})), "invalid_request", "path"),
    ];
    for (body, code, field) in cases {
        let r = post_json(&server, "/v1/plan", &body.to_string()).await;
        let e = error_of(r, StatusCode::UNPROCESSABLE_ENTITY, code).await;
        assert_eq!(e["error"]["field"], field, "{body} → {e}");
        // Planner errors are exactly the library's, and the typed client
        // hands them over as they came.
        if let Ok(req) = serde_json::from_value::<PlanRequest>(body.clone()) {
            let want = planner::plan(&req).unwrap_err().to_body();
            assert_eq!(e, as_json(&want));
            match server.api().plan(&req).await {
                Err(ClientError::Api {
                    status,
                    body,
                    retry_after,
                }) => {
                    assert_eq!(status, StatusCode::UNPROCESSABLE_ENTITY);
                    assert_eq!((body, retry_after), (want, None));
                }
                other => panic!("{field}: {other:?}"),
            }
        }
    }
    // 1e999 is beyond f64: refused as non-finite (as the CLI does) at its
    // path, like any other number no f64 holds.
    let r = post_json(
        &server,
        "/v1/plan",
        r#"{"start":[0.2,0.4],"goal":[1e999,0.2]}"#,
    )
    .await;
    let e = error_of(r, StatusCode::UNPROCESSABLE_ENTITY, "not_finite").await;
    assert_eq!(e["error"]["field"], "goal[0]");

    // /v1/potential without a grid: a missing field, like serde's own.
    let r = post_json(&server, "/v1/potential", &base.to_string()).await;
    let e = error_of(r, StatusCode::UNPROCESSABLE_ENTITY, "invalid_request").await;
    assert_eq!(e["error"]["field"], "potential");
    assert!(
        e["error"]["message"]
            .as_str()
            .unwrap()
            .contains("missing field")
    );
    // Failed computations give their worker back.
    let lanes = server.state.lanes().stats();
    for stats in [lanes.small, lanes.study] {
        assert_eq!((stats.busy, stats.queued), (0, 0));
    }
    server.stop().await;
}

#[tokio::test]
async fn batch_length_is_bounded() {
    let server = Server::start(config(1, 4)).await;
    let one = json!({"start": [0.2, 0.4], "goal": [-0.2, 0.2], "simulate": false});
    for n in [0, musculoplan::http::batch::MAX_BATCH + 1] {
        let body = json!({ "requests": vec![one.clone(); n] });
        let r = post_json(&server, "/v1/batch", &body.to_string()).await;
        let e = error_of(r, StatusCode::UNPROCESSABLE_ENTITY, "out_of_range").await;
        assert_eq!(e["error"]["field"], "requests", "{n}");
    }
    // Answers too large together: 64 plans of 100,001 samples (about
    // 640 MB) are refused before any is planned, naming the first.
    let fine = json!({"start": [0.2, 0.4], "goal": [-0.2, 0.2],
        "simulate": {"duration": 10, "dt": 0.0001}});
    let body = json!({ "requests": vec![fine; musculoplan::http::batch::MAX_BATCH] });
    let r = post_json(&server, "/v1/batch", &body.to_string()).await;
    let e = error_of(r, StatusCode::UNPROCESSABLE_ENTITY, "out_of_range").await;
    assert_eq!(e["error"]["field"], "requests[0].simulate.dt");
    let message = e["error"]["message"].as_str().unwrap();
    assert!(message.contains("about 640 MB"), "{message}");
    // A malformed item names its index.
    let body = json!({"requests": [one, {"start": [0.2, 0.4], "goal": [0, 0.3], "bogus": 1}]});
    let r = post_json(&server, "/v1/batch", &body.to_string()).await;
    let e = error_of(r, StatusCode::UNPROCESSABLE_ENTITY, "invalid_request").await;
    assert_eq!(e["error"]["field"], "requests[1].bogus");
    server.stop().await;
}

#[tokio::test]
async fn wrong_content_type_is_415() {
    let server = Server::start(config(1, 4)).await;
    let body = r#"{"start": [0.2, 0.4], "goal": [-0.2, 0.2]}"#;
    // No Content-Type at all.
    let r = client()
        .post(server.url("/v1/plan"))
        .body(body)
        .send()
        .await
        .unwrap();
    error_of(
        r,
        StatusCode::UNSUPPORTED_MEDIA_TYPE,
        "unsupported_media_type",
    )
    .await;
    for ct in ["text/plain", "application/x-www-form-urlencoded"] {
        let r = client()
            .post(server.url("/v1/batch"))
            .header("content-type", ct)
            .body(body)
            .send()
            .await
            .unwrap();
        error_of(
            r,
            StatusCode::UNSUPPORTED_MEDIA_TYPE,
            "unsupported_media_type",
        )
        .await;
    }
    server.stop().await;
}

#[tokio::test]
async fn bodies_over_the_limit_are_413() {
    let limit = 2048;
    let server = Server::start(Config {
        body_limit: limit,
        ..config(1, 4)
    })
    .await;
    // Valid JSON, padded beyond the limit: the size alone is refused.
    let body = format!(
        r#"{{"start": [0.2, 0.4], "goal": [-0.2, 0.2]{}}}"#,
        " ".repeat(limit)
    );
    let r = post_json(&server, "/v1/plan", &body).await;
    let e = error_of(r, StatusCode::PAYLOAD_TOO_LARGE, "payload_too_large").await;
    assert!(
        e["error"]["message"].as_str().unwrap().contains("2048"),
        "{e}"
    );

    // Without Content-Length (chunked), the limit cuts the stream instead.
    let addr = server.base.trim_start_matches("http://").to_owned();
    let mut tcp = tokio::net::TcpStream::connect(&addr).await.unwrap();
    let head = format!(
        "POST /v1/plan HTTP/1.1\r\nhost: {addr}\r\ncontent-type: application/json\r\ntransfer-encoding: chunked\r\nconnection: close\r\n\r\n"
    );
    tcp.write_all(head.as_bytes()).await.unwrap();
    for _ in 0..4 {
        let chunk = " ".repeat(1000);
        tcp.write_all(format!("{:x}\r\n{chunk}\r\n", chunk.len()).as_bytes())
            .await
            .unwrap();
    }
    let _ = tcp.write_all(b"0\r\n\r\n").await; // the server may already have answered
    let mut raw = Vec::new();
    tcp.read_to_end(&mut raw).await.unwrap();
    let raw = String::from_utf8_lossy(&raw);
    assert!(raw.starts_with("HTTP/1.1 413"), "{raw}");
    assert!(
        raw.to_ascii_lowercase()
            .contains("content-type: application/json"),
        "{raw}"
    );
    let json_body = raw.split("\r\n\r\n").nth(1).unwrap();
    // Chunked or not, the body holds the error object.
    assert!(json_body.contains(r#""code":"payload_too_large""#), "{raw}");
    server.stop().await;
}

#[tokio::test]
async fn unknown_paths_and_methods_are_json_404_405() {
    let server = Server::start(config(1, 4)).await;
    let r = client().get(server.url("/v1/nope")).send().await.unwrap();
    let e = error_of(r, StatusCode::NOT_FOUND, "not_found").await;
    assert!(e["error"]["message"].as_str().unwrap().contains("/v1/nope"));

    let r = client()
        .get(server.url("/v1/scenarios/fig5"))
        .send()
        .await
        .unwrap();
    let e = error_of(r, StatusCode::NOT_FOUND, "not_found").await;
    assert_eq!(e["error"]["field"], "name");
    assert!(
        e["error"]["message"].as_str().unwrap().contains("table3-a"),
        "lists the known names"
    );

    // The typed client's error is the same object.
    let e = server.api().scenario("fig5").await.unwrap_err();
    assert_eq!(e.status(), Some(StatusCode::NOT_FOUND));
    assert_eq!(
        (e.code(), e.field()),
        (Some(ErrorCode::NotFound), Some("name"))
    );
    assert!(e.to_string().contains("table3-a"), "{e}");

    let r = client().get(server.url("/v1/plan")).send().await.unwrap();
    assert_eq!(r.headers()["allow"], "POST");
    error_of(r, StatusCode::METHOD_NOT_ALLOWED, "method_not_allowed").await;
    let r = client()
        .delete(server.url("/healthz"))
        .send()
        .await
        .unwrap();
    error_of(r, StatusCode::METHOD_NOT_ALLOWED, "method_not_allowed").await;
    server.stop().await;
}

#[tokio::test]
async fn a_client_that_never_finishes_its_body_gets_a_json_408() {
    let server = Server::start(Config {
        compute_timeout: std::time::Duration::from_millis(10),
        ..config(1, 1)
    })
    .await;
    let addr = server.base.trim_start_matches("http://").to_owned();
    let mut tcp = tokio::net::TcpStream::connect(&addr).await.unwrap();
    // Announce 100 bytes, send 10, then stall: the transfer timeout
    // (compute limit + slack for slow links) answers for the server.
    let head = format!(
        "POST /v1/plan HTTP/1.1\r\nhost: {addr}\r\ncontent-type: application/json\r\ncontent-length: 100\r\n\r\n{{\"start\":"
    );
    tcp.write_all(head.as_bytes()).await.unwrap();
    // Read until the error object is complete or the server closes.
    let mut raw = Vec::new();
    let mut buf = [0u8; 4096];
    while !String::from_utf8_lossy(&raw).contains("}}") {
        let n = tcp.read(&mut buf).await.unwrap();
        if n == 0 {
            break;
        }
        raw.extend_from_slice(&buf[..n]);
    }
    let raw = String::from_utf8_lossy(&raw);
    assert!(raw.starts_with("HTTP/1.1 408"), "{raw}");
    assert!(
        raw.to_ascii_lowercase()
            .contains("content-type: application/json"),
        "{raw}"
    );
    assert!(raw.contains(r#""code":"request_timeout""#), "{raw}");
    drop(tcp);
    server.stop().await;
}
