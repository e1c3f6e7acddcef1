//! What a new user hits first, over real HTTP: figures that draw the
//! method that planned, fields that are never silently ignored (through the
//! typed client), shapes and encodings refused (or decoded) with a message
//! that says what to do (raw bodies and headers).

// Only part of the shared server helpers is used here.
#[allow(dead_code)]
mod support;

use std::io::Write;

use musculoplan_api::{ErrorCode, PlanRequest};
use reqwest::StatusCode;
use serde_json::{Value, json};
use support::{Server, client, config};

async fn post(
    server: &Server,
    path: &str,
    body: &[u8],
    headers: &[(&str, &str)],
) -> reqwest::Response {
    let mut r = client()
        .post(server.url(path))
        .header("content-type", "application/json");
    for (k, v) in headers {
        r = r.header(*k, *v);
    }
    r.body(body.to_vec()).send().await.unwrap()
}

/// The error object of a refused request: (status, code, field, message).
async fn refusal(r: reqwest::Response) -> (StatusCode, String, Option<String>, String) {
    let status = r.status();
    let body: Value = r.json().await.unwrap();
    let e = &body["error"];
    (
        status,
        e["code"].as_str().unwrap().to_owned(),
        e["field"].as_str().map(str::to_owned),
        e["message"].as_str().unwrap().to_owned(),
    )
}

fn gzip(bytes: &[u8]) -> Vec<u8> {
    let mut enc = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::fast());
    enc.write_all(bytes).unwrap();
    enc.finish().unwrap()
}

/// A request as the typed client sends it.
fn typed(body: Value) -> PlanRequest {
    serde_json::from_value(body).unwrap()
}

#[tokio::test]
async fn a_figure_draws_the_method_that_planned_and_says_why_the_other_is_missing() {
    let server = Server::start(config(2, 8)).await;
    let api = server.api();
    // Shaped (the default) plans; conventional needs m3 = 62.45 N > 60 N.
    let body = typed(json!({"start": [0.2, 0.4], "goal": [-0.2, 0.2], "v_max": 60}));
    let figure = api.plot("path", &body).await.unwrap();
    assert_eq!(
        figure.omitted_method.as_deref(),
        Some("conventional: infeasible")
    );
    let svg = String::from_utf8(figure.bytes).unwrap();
    assert!(svg.contains("conventional method not shown"), "{svg:.300}");
    assert!(svg.contains("62.45"), "the figure gives the reason");
    // The plan itself is fine.
    api.plan(&body).await.unwrap();

    // The reverse: a conventional request whose shaped comparison fails
    // (the default arrangement cannot hold the negative elbow branch stiff).
    let body = typed(
        json!({"start": [0.2, 0.4], "goal": [0.0, 0.3], "method": "conventional",
                            "arm": {"elbow": "negative"}}),
    );
    api.plan(&body).await.unwrap();
    for kind in ["path", "timeseries", "tension", "potential"] {
        let figure = api.plot(kind, &body).await.unwrap();
        let omitted = figure.omitted_method.unwrap_or_default();
        assert!(omitted.starts_with("shaped: "), "{kind}: {omitted}");
        assert!(
            String::from_utf8(figure.bytes)
                .unwrap()
                .contains("shaped method not shown"),
            "{kind}"
        );
    }

    // The requested method failing is still the 422.
    let body = typed(
        json!({"start": [0.2, 0.4], "goal": [-0.2, 0.2], "method": "conventional", "v_max": 60}),
    );
    let e = api.plot("path", &body).await.unwrap_err();
    assert_eq!(
        (e.status(), e.code(), e.field()),
        (
            Some(StatusCode::UNPROCESSABLE_ENTITY),
            Some(ErrorCode::Infeasible),
            Some("k_e")
        )
    );
    server.stop().await;
}

#[tokio::test]
async fn a_k_e_sent_with_the_shaped_method_is_refused_not_ignored() {
    let server = Server::start(config(1, 4)).await;
    let body = typed(json!({"start": [0.2, 0.4], "goal": [-0.2, 0.2], "k_e": [1, 2, 3, 4, 5, 6]}));
    let e = server.api().plan(&body).await.unwrap_err();
    assert_eq!(e.status(), Some(StatusCode::UNPROCESSABLE_ENTITY));
    assert_eq!(
        (e.code(), e.field()),
        (Some(ErrorCode::InvalidRequest), Some("k_e"))
    );
    let message = &e.detail().unwrap().message;
    assert!(message.contains("conventional"), "{message}");
    server.stop().await;
}

#[tokio::test]
async fn well_formed_json_of_the_wrong_shape_is_422_naming_the_field() {
    let server = Server::start(config(1, 4)).await;
    let link = json!({"mass": 1.0, "length": 0.25, "com": 0.1, "inertia": 0.01, "viscosity": 0.0});
    let base = json!({"start": [0.2, 0.4], "goal": [-0.2, 0.2], "simulate": false});
    let with = |k: &str, v: Value| {
        let mut b = base.clone();
        b[k] = v;
        b
    };
    let mut muscles =
        serde_json::to_value(musculoplan::planner::defaults()).unwrap()["muscles"].clone();
    muscles[2]["origin"]["at"] = json!([0.0, 0.01, 0.02]);
    for (body, path, field) in [
        (with("start", json!([0.2, 0.4, 0.0])), "/v1/plan", "start"),
        (
            with("arm", json!({"links": [link, link, link]})),
            "/v1/plan",
            "arm.links",
        ),
        (
            with("arm", json!({"muscles": muscles})),
            "/v1/plan",
            "arm.muscles[2].origin.at",
        ),
        (
            with(
                "potential",
                json!({"x": [-0.4, 0.4], "y": [0.0, 0.5], "resolution": [5, 5, 5]}),
            ),
            "/v1/potential",
            "potential.resolution",
        ),
    ] {
        let (status, code, got, message) =
            refusal(post(&server, path, body.to_string().as_bytes(), &[]).await).await;
        assert_eq!(
            status,
            StatusCode::UNPROCESSABLE_ENTITY,
            "{field}: {message}"
        );
        assert_eq!(
            (code.as_str(), got.as_deref()),
            ("invalid_request", Some(field))
        );
        assert!(message.contains("too many elements"), "{message}");
    }
    server.stop().await;
}

#[tokio::test]
async fn a_request_is_an_object_never_a_positional_array() {
    let server = Server::start(config(1, 4)).await;
    let (status, code, field, message) = refusal(
        post(
            &server,
            "/v1/plan",
            br#"[null, [0.2, 0.4], [-0.2, 0.2]]"#,
            &[],
        )
        .await,
    )
    .await;
    assert_eq!(
        (status, code.as_str(), field),
        (StatusCode::UNPROCESSABLE_ENTITY, "invalid_request", None)
    );
    assert!(
        message.contains("expected an object") && message.contains("/v1/batch"),
        "{message}"
    );
    for body in ["3", "\"plan\"", "null", "true"] {
        let (status, _, _, message) =
            refusal(post(&server, "/v1/plan", body.as_bytes(), &[]).await).await;
        assert_eq!(status, StatusCode::UNPROCESSABLE_ENTITY, "{body}");
        assert!(message.starts_with("expected an object"), "{message}");
    }
    server.stop().await;
}

#[tokio::test]
async fn gzip_bodies_are_decoded_within_the_limit_other_encodings_named() {
    let mut cfg = config(1, 4);
    cfg.body_limit = 64 * 1024;
    let server = Server::start(cfg).await;
    let body = json!({"start": [0.2, 0.4], "goal": [-0.2, 0.2], "method": "conventional", "simulate": false}).to_string();
    let plain: Value = post(&server, "/v1/plan", body.as_bytes(), &[])
        .await
        .json()
        .await
        .unwrap();
    let r = post(
        &server,
        "/v1/plan",
        &gzip(body.as_bytes()),
        &[("content-encoding", "gzip")],
    )
    .await;
    assert_eq!(r.status(), StatusCode::OK);
    let zipped: Value = r.json().await.unwrap();
    assert_eq!(zipped["tension"], plain["tension"]);

    // A UTF-8 byte-order mark is skipped.
    let bom = [b"\xEF\xBB\xBF".as_slice(), body.as_bytes()].concat();
    let r = post(&server, "/v1/plan", &bom, &[]).await;
    assert_eq!(r.status(), StatusCode::OK);

    // A bomb: 8 MB of spaces compress to a few kB, far under the limit,
    // and must stop at the limit once decompressed.
    let bomb = gzip(&vec![b' '; 8 << 20]);
    assert!(bomb.len() < 64 * 1024);
    let (status, code, _, _) =
        refusal(post(&server, "/v1/plan", &bomb, &[("content-encoding", "gzip")]).await).await;
    assert_eq!(
        (status, code.as_str()),
        (StatusCode::PAYLOAD_TOO_LARGE, "payload_too_large")
    );

    let (status, code, field, message) = refusal(
        post(
            &server,
            "/v1/plan",
            body.as_bytes(),
            &[("content-encoding", "br")],
        )
        .await,
    )
    .await;
    assert_eq!(status, StatusCode::UNSUPPORTED_MEDIA_TYPE);
    assert_eq!(
        (code.as_str(), field.as_deref()),
        ("unsupported_media_type", Some("Content-Encoding"))
    );
    assert!(message.contains("\"br\""), "{message}");

    // Claimed gzip that is not: the body is bad, said so.
    let (status, _, field, _) = refusal(
        post(
            &server,
            "/v1/plan",
            body.as_bytes(),
            &[("content-encoding", "gzip")],
        )
        .await,
    )
    .await;
    assert_eq!(
        (status, field.as_deref()),
        (StatusCode::BAD_REQUEST, Some("Content-Encoding"))
    );
    server.stop().await;
}

#[tokio::test]
async fn messages_give_the_valid_range_in_readable_numbers() {
    let server = Server::start(config(1, 4)).await;
    let base = json!({"start": [0.2, 0.4], "goal": [-0.2, 0.2], "simulate": false});
    let with = |k: &str, v: Value| {
        let mut b = base.clone();
        b[k] = v;
        b.to_string()
    };
    let link = |com: f64| json!({"mass": 1.0, "length": 0.25, "com": com, "inertia": 0.01, "viscosity": 0.0});
    let cases = [
        (
            with("arm", json!({"links": [link(0.1), link(0.5)]})),
            "arm.links[1].com",
            "link 2 com = 0.5 is not valid: must satisfy 0 ≤ com ≤ length = 0.25 m",
        ),
        (with("v_max", json!(1e308)), "v_max", "got 1e308"),
        (
            r#"{"start": [0.2, 0.4], "goal": [-0.2, 0.2], "samples": 99999999999999999999999}"#
                .to_owned(),
            "samples",
            "expected an integer from 1 to 1000",
        ),
        // The bound that keeps the goal from being stiff enough is named.
        (
            with("v_max", json!(10)),
            "v_max",
            "raise v_max, or lower min_stiffness",
        ),
    ];
    for (body, field, needle) in cases {
        let (status, _, got, message) =
            refusal(post(&server, "/v1/plan", body.as_bytes(), &[]).await).await;
        assert_eq!(status, StatusCode::UNPROCESSABLE_ENTITY, "{message}");
        assert_eq!(got.as_deref(), Some(field), "{message}");
        assert!(message.contains(needle), "{message:?} lacks {needle:?}");
        assert!(message.len() < 400, "short enough to read: {message}");
    }
    server.stop().await;
}
