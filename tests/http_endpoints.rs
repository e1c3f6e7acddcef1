//! Every endpoint's happy path over real HTTP, through the typed client,
//! checked against the library's own results for the same input; the
//! headers (content type, request ids, CORS, gzip) over raw HTTP.

#[path = "support/compare.rs"]
mod compare;
mod support;

use compare::{assert_same, without_timing};
use musculoplan::{planner, scenarios};
use musculoplan_api::batch::{BatchRequest, BatchResult};
use musculoplan_api::{ErrorCode, Method, PlanRequest, Simulate, SimulateOptions, Solver};
use reqwest::StatusCode;
use serde_json::{Value, json};
use support::{Server, as_json, client, config};

/// A request that simulates briefly (small bodies, same code paths).
fn request(goal: [f64; 2], method: Method) -> PlanRequest {
    let mut r = PlanRequest::new([0.2, 0.4], goal);
    r.method = method;
    r.simulate = Some(Simulate::Options(SimulateOptions {
        duration: 1.0,
        dt: 0.01,
        ..SimulateOptions::default()
    }));
    r
}

async fn get(server: &Server, path: &str) -> (StatusCode, Value) {
    let r = client().get(server.url(path)).send().await.unwrap();
    (r.status(), r.json().await.unwrap())
}

#[tokio::test]
async fn plan_equals_the_library_for_every_method_and_solver() {
    let server = Server::start(config(2, 8)).await;
    let api = server.api();
    for (method, solver) in [
        (Method::Conventional, Solver::Socp),
        (Method::Shaped, Solver::Socp),
        (Method::Shaped, Solver::NelderMead),
    ] {
        let mut req = request([-0.2, 0.2], method);
        req.solver = solver;
        let got = api.plan(&req).await.unwrap();
        let want = planner::plan(&req).unwrap();
        assert_same(
            &without_timing(as_json(&got)),
            &without_timing(as_json(&want)),
            &format!("{method:?}/{solver:?} plan"),
        );
        // The wire shape of docs/model.md §17, not merely equal to something.
        assert_eq!(got.method, method);
        assert_eq!(got.desired.t.len(), req.samples as usize);
        assert!(got.simulation.as_ref().unwrap().t.len() > 10);
        assert!(got.metrics.as_ref().unwrap().final_error.is_finite());
    }
    server.stop().await;
}

#[tokio::test]
async fn every_scenario_plans_over_http_as_in_the_library() {
    let server = Server::start(config(2, 16)).await;
    let api = server.api();
    let list = api.scenarios().await.unwrap();
    let want: std::collections::BTreeMap<String, PlanRequest> =
        scenarios::all().into_iter().collect();
    assert_same(&as_json(&list), &as_json(&want), "scenario list");
    assert_eq!(want.len(), 9, "fig4 and table3-a..h");
    for (name, req) in &want {
        let one = api.scenario(name).await.unwrap();
        assert_same(&as_json(&one), &as_json(req), name);
        // Ready to POST: the preset plans, conventionally here to keep it short.
        let mut req = one;
        req.method = Method::Conventional;
        req.simulate = Some(Simulate::Enabled(false));
        let plan = api
            .plan(&req)
            .await
            .unwrap_or_else(|e| panic!("{name}: {e}"));
        assert_same(
            &without_timing(as_json(&plan)),
            &without_timing(as_json(&planner::plan(&req).unwrap())),
            name,
        );
    }
    server.stop().await;
}

#[tokio::test]
async fn batch_answers_in_order_with_per_request_errors() {
    let server = Server::start(config(2, 8)).await;
    let requests = vec![
        request([-0.2, 0.2], Method::Conventional),
        request([0.9, 0.0], Method::Conventional), // unreachable
        request([-0.1, 0.3], Method::Shaped),
        request([0.0, 0.35], Method::Conventional),
    ];
    let batch = BatchRequest {
        requests: requests.clone(),
    };
    let results = server.api().batch(&batch).await.unwrap().results;
    assert_eq!(results.len(), requests.len());
    for (i, (got, req)) in results.iter().zip(&requests).enumerate() {
        let want = match planner::plan(req) {
            Ok(plan) => without_timing(as_json(&plan)),
            Err(e) => as_json(&e.to_body()),
        };
        assert_same(
            &without_timing(as_json(got)),
            &want,
            &format!("results[{i}]"),
        );
    }
    let BatchResult::Error(e) = &results[1] else {
        panic!("results[1] planned: {:?}", results[1]);
    };
    assert_eq!(e.error.code, ErrorCode::Unreachable);
    assert_eq!(e.error.field.as_deref(), Some("goal"));
    server.stop().await;
}

#[tokio::test]
async fn potential_grid_equals_the_library() {
    let server = Server::start(config(1, 4)).await;
    let body = json!({"start": [0.2, 0.4], "goal": [-0.2, 0.2], "method": "conventional",
                      "potential": {"x": [-0.6, 0.6], "y": [-0.1, 0.6], "resolution": [25, 15]}});
    let req: PlanRequest = serde_json::from_value(body).unwrap();
    let grid = server.api().potential(&req).await.unwrap();
    assert_same(
        &as_json(&grid),
        &as_json(&planner::potential(&req).unwrap()),
        "grid",
    );
    let rows = &grid.values;
    assert_eq!((rows.len(), rows[0].len()), (15, 25));
    // x = ±0.6 is outside the 0.549 m reach: those cells are null.
    assert!(rows.iter().all(|r| r[0].is_none() && r[24].is_none()));
    assert!(rows.iter().flatten().any(Option::is_some));
    server.stop().await;
}

#[tokio::test]
async fn defaults_health_readiness() {
    let server = Server::start(config(3, 5)).await;
    let api = server.api();
    let defaults = api.defaults().await.unwrap();
    assert_same(
        &as_json(&defaults),
        &as_json(&planner::defaults()),
        "defaults",
    );
    // As a request carries it: plans exactly like the implicit default arm.
    let mut explicit = request([-0.2, 0.2], Method::Conventional);
    explicit.arm = Some(defaults);
    let implicit = request([-0.2, 0.2], Method::Conventional);
    let a = api.plan(&explicit).await.unwrap();
    let b = api.plan(&implicit).await.unwrap();
    assert_same(
        &without_timing(as_json(&a)),
        &without_timing(as_json(&b)),
        "explicit default arm",
    );

    let (status, health) = get(&server, "/healthz").await;
    assert_eq!((status, &health["status"]), (StatusCode::OK, &json!("ok")));
    let (status, ready) = get(&server, "/readyz").await;
    assert_eq!(status, StatusCode::OK);
    assert_eq!(
        ready,
        json!({"status": "ready", "pool": {"workers": 3, "queue": 5, "busy": 0, "queued": 0}})
    );
    assert_eq!(ready["pool"], as_json(&server.state.pool().stats()));

    // The container health check probes the same endpoint without curl.
    let addr: std::net::SocketAddr = server.base.trim_start_matches("http://").parse().unwrap();
    let probe = move || musculoplan::http::health::probe(addr, std::time::Duration::from_secs(5));
    assert_eq!(tokio::task::spawn_blocking(probe).await.unwrap(), Ok(()));
    server.stop().await;
    assert!(tokio::task::spawn_blocking(probe).await.unwrap().is_err());
}

#[tokio::test]
async fn metrics_count_requests_per_route() {
    let server = Server::start(config(1, 4)).await;
    let api = server.api();
    let req = request([-0.2, 0.2], Method::Conventional);
    for _ in 0..3 {
        api.plan(&req).await.unwrap();
    }
    api.scenario("fig4").await.unwrap();
    let r = client().get(server.url("/metrics")).send().await.unwrap();
    assert_eq!(r.status(), StatusCode::OK);
    assert!(
        r.headers()["content-type"]
            .to_str()
            .unwrap()
            .starts_with("text/plain")
    );
    let text = r.text().await.unwrap();
    // Series are process-wide (other tests run concurrently): at least ours.
    let count = |needle: &str| -> f64 {
        text.lines()
            .filter(|l| l.starts_with(needle))
            .filter_map(|l| l.rsplit(' ').next()?.parse::<f64>().ok())
            .sum()
    };
    assert!(
        count(r#"http_requests_total{method="POST",route="/v1/plan",status="200"}"#) >= 3.0,
        "{text}"
    );
    // Templated route, not the raw path: bounded cardinality.
    assert!(text.contains(r#"route="/v1/scenarios/{name}""#), "{text}");
    assert!(!text.contains("route=\"/v1/scenarios/fig4\""));
    assert!(count(r#"http_request_duration_seconds_count{method="POST",route="/v1/plan"}"#) >= 3.0);
    for gauge in [
        "musculoplan_pool_busy",
        "musculoplan_pool_queued",
        "musculoplan_pool_workers",
    ] {
        assert!(text.contains(&format!("# TYPE {gauge} gauge")), "{gauge}");
    }
    server.stop().await;
}

#[tokio::test]
async fn openapi_json_and_offline_docs() {
    let server = Server::start(config(1, 1)).await;
    let (status, doc) = get(&server, "/openapi.json").await;
    assert_eq!(status, StatusCode::OK);
    assert_same(
        &doc,
        &as_json(&musculoplan::http::openapi::openapi()),
        "openapi",
    );
    assert_eq!(doc["openapi"], "3.1.0");

    let page = client().get(server.url("/docs/")).send().await.unwrap();
    assert_eq!(page.status(), StatusCode::OK);
    let html = page.text().await.unwrap();
    assert!(html.contains("swagger-ui"), "{html}");
    // Assets come from the binary, not a CDN: every script the page loads is served here.
    let scripts: Vec<&str> = html
        .split("src=\"")
        .skip(1)
        .filter_map(|s| s.split('"').next())
        .collect();
    assert!(!scripts.is_empty());
    for src in scripts {
        assert!(!src.starts_with("http"), "external asset {src}");
        let url = server.url(&format!("/docs/{}", src.trim_start_matches("./")));
        let r = client().get(&url).send().await.unwrap();
        assert_eq!(r.status(), StatusCode::OK, "{url}");
        let body = r.text().await.unwrap();
        if src.contains("initializer") {
            assert!(body.contains("/openapi.json"), "{body}");
        }
    }
    server.stop().await;
}

#[tokio::test]
async fn request_ids_cors_and_gzip() {
    let server = Server::start(config(1, 2)).await;
    // A request id is generated when absent and echoed when given.
    let r = client().get(server.url("/healthz")).send().await.unwrap();
    let id = r.headers()["x-request-id"].to_str().unwrap().to_owned();
    assert_eq!(id.len(), 36, "a UUID: {id}");
    let r = client()
        .get(server.url("/healthz"))
        .header("x-request-id", "lab-42")
        .send()
        .await
        .unwrap();
    assert_eq!(r.headers()["x-request-id"], "lab-42");

    // CORS preflight from a lab web tool.
    let r = client()
        .request(reqwest::Method::OPTIONS, server.url("/v1/plan"))
        .header("origin", "http://lab.example")
        .header("access-control-request-method", "POST")
        .header("access-control-request-headers", "content-type")
        .send()
        .await
        .unwrap();
    assert!(r.status().is_success(), "{}", r.status());
    assert_eq!(r.headers()["access-control-allow-origin"], "*");
    let methods = r.headers()["access-control-allow-methods"]
        .to_str()
        .unwrap();
    assert!(
        methods.contains("POST") && methods.contains("GET"),
        "{methods}"
    );

    // Every JSON route says so (the typed client does not look).
    let req = as_json(&request([-0.2, 0.2], Method::Conventional));
    let mut with_grid = req.clone();
    with_grid["potential"] = json!({"x": [-0.3, 0.3], "y": [0.1, 0.5], "resolution": [3, 3]});
    for (path, body) in [
        ("/v1/plan", req.clone()),
        ("/v1/batch", json!({"requests": [req.clone()]})),
        ("/v1/potential", with_grid),
    ] {
        let r = client()
            .post(server.url(path))
            .json(&body)
            .send()
            .await
            .unwrap();
        assert_eq!(r.status(), StatusCode::OK, "{path}");
        assert_eq!(r.headers()["content-type"], "application/json", "{path}");
    }

    // gzip when asked for (large bodies such as simulations shrink a lot).
    let r = client()
        .post(server.url("/v1/plan"))
        .header("accept-encoding", "gzip")
        .header("origin", "http://lab.example")
        .json(&req)
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), StatusCode::OK);
    assert_eq!(r.headers()["content-encoding"], "gzip");
    assert_eq!(r.headers()["access-control-allow-origin"], "*");
    let bytes = r.bytes().await.unwrap();
    assert_eq!(&bytes[..2], &[0x1f, 0x8b], "gzip magic");
    server.stop().await;
}
