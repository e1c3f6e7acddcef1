//! `POST /v1/plot/{kind}` and the planner page at `/` over real HTTP: the
//! figures are exactly the library's, errors are the JSON error object,
//! the work runs on the bounded pool, and the page and its assets reference
//! nothing outside the server.

mod support;

use std::sync::mpsc;
use std::time::Duration;

use musculoplan::plot::{self, PlotKind};
use musculoplan::scenarios;
use reqwest::StatusCode;
use serde_json::{Value, json};
use support::{Server, as_json, client, config};

async fn post(server: &Server, path: &str, body: &Value) -> reqwest::Response {
    client()
        .post(server.url(path))
        .json(body)
        .send()
        .await
        .unwrap()
}

fn quick_fig4() -> Value {
    let mut req = as_json(&scenarios::get("fig4").unwrap());
    req["simulate"] = json!({"duration": 4.0, "dt": 0.002});
    req
}

#[tokio::test]
async fn every_kind_is_the_library_figure_as_image_svg_xml() {
    let server = Server::start(config(2, 8)).await;
    let body = quick_fig4();
    let req: musculoplan_api::PlanRequest = serde_json::from_value(body.clone()).unwrap();
    for kind in PlotKind::ALL {
        let r = post(&server, &format!("/v1/plot/{kind}"), &body).await;
        assert_eq!(r.status(), StatusCode::OK, "{kind}");
        assert_eq!(r.headers()["content-type"], "image/svg+xml");
        let svg = r.text().await.unwrap();
        let doc = roxmltree::Document::parse(&svg).unwrap();
        assert_eq!(doc.root_element().tag_name().name(), "svg");
        // The same renderer on the same request: byte for byte.
        let local = tokio::task::spawn_blocking({
            let req = req.clone();
            move || plot::render(kind, &req).unwrap().svg
        })
        .await
        .unwrap();
        assert!(
            svg == local,
            "{kind}: the endpoint's SVG differs from plot::render"
        );
    }
    server.stop().await;
}

#[tokio::test]
async fn bad_kinds_and_bad_requests_are_json_errors() {
    let server = Server::start(config(1, 4)).await;
    let r = post(&server, "/v1/plot/fig7", &quick_fig4()).await;
    assert_eq!(r.status(), StatusCode::NOT_FOUND);
    let e: Value = r.json().await.unwrap();
    assert_eq!(e["error"]["code"], "not_found");
    assert_eq!(e["error"]["field"], "kind");
    assert!(
        e["error"]["message"]
            .as_str()
            .unwrap()
            .contains("timeseries")
    );

    let r = post(
        &server,
        "/v1/plot/path",
        &json!({"start": [0.2, 0.4], "goal": [0.9, 0.2]}),
    )
    .await;
    assert_eq!(r.status(), StatusCode::UNPROCESSABLE_ENTITY);
    let e: Value = r.json().await.unwrap();
    assert_eq!(
        (e["error"]["code"].as_str(), e["error"]["field"].as_str()),
        (Some("unreachable"), Some("goal"))
    );

    let r = post(
        &server,
        "/v1/plot/tension",
        &json!({"start": [0.2, 0.4], "goal": [-0.2, 0.2], "sample": 4}),
    )
    .await;
    assert_eq!(r.status(), StatusCode::UNPROCESSABLE_ENTITY);
    assert_eq!(r.json::<Value>().await.unwrap()["error"]["field"], "sample");

    let r = client()
        .post(server.url("/v1/plot/tension"))
        .body("{}")
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), StatusCode::UNSUPPORTED_MEDIA_TYPE);
    let r = client()
        .get(server.url("/v1/plot/path"))
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), StatusCode::METHOD_NOT_ALLOWED);
    server.stop().await;
}

#[tokio::test]
async fn figures_run_on_the_bounded_pool() {
    // One worker, no queue: while a job holds the worker, a figure is refused
    // with 503 (not computed on the async runtime); once released it is drawn.
    let server = Server::start(config(1, 0)).await;
    let (tx, rx) = mpsc::channel::<()>();
    let pool = server.state.pool().clone();
    let job = tokio::spawn(async move {
        pool.run(1, move || {
            let _ = rx.recv();
        })
        .await
    });
    while server.state.pool().stats().busy != 1 {
        tokio::time::sleep(Duration::from_millis(2)).await;
    }
    let body = quick_fig4();
    let r = post(&server, "/v1/plot/tension", &body).await;
    assert_eq!(r.status(), StatusCode::SERVICE_UNAVAILABLE);
    assert_eq!(r.headers()["retry-after"], "1");
    assert_eq!(
        r.json::<Value>().await.unwrap()["error"]["code"],
        "overloaded"
    );
    drop(tx);
    job.await.unwrap().unwrap();
    let r = post(&server, "/v1/plot/tension", &body).await;
    assert_eq!(r.status(), StatusCode::OK);
    server.stop().await;
}

/// Every `src`/`href` attribute value in `html`.
fn references(html: &str) -> Vec<String> {
    let mut out = Vec::new();
    for attr in ["src=\"", "href=\""] {
        for part in html.split(attr).skip(1) {
            out.push(part.split('"').next().unwrap().to_string());
        }
    }
    out
}

#[tokio::test]
async fn the_page_and_its_assets_are_served_from_this_origin_only() {
    let server = Server::start(config(1, 4)).await;
    let r = client().get(server.url("/")).send().await.unwrap();
    assert_eq!(r.status(), StatusCode::OK);
    assert_eq!(r.headers()["content-type"], "text/html; charset=utf-8");
    let csp = r.headers()["content-security-policy"]
        .to_str()
        .unwrap()
        .to_string();
    assert!(csp.starts_with("default-src 'self'"), "{csp}");
    assert!(csp.contains("connect-src 'self'") && csp.contains("script-src 'self'"));
    let html = r.text().await.unwrap();
    let refs = references(&html);
    assert!(refs.contains(&"/app.js".to_string()) && refs.contains(&"/app.css".to_string()));
    for u in &refs {
        // Same-origin paths or inline data, never another host.
        assert!(
            (u.starts_with('/') && !u.starts_with("//")) || u.starts_with("data:"),
            "{u}"
        );
    }
    for (path, ty) in [
        ("/app.js", "text/javascript; charset=utf-8"),
        ("/app.css", "text/css; charset=utf-8"),
    ] {
        let r = client().get(server.url(path)).send().await.unwrap();
        assert_eq!(r.status(), StatusCode::OK);
        assert_eq!(r.headers()["content-type"], ty);
        let text = r.text().await.unwrap();
        assert!(
            !text.contains("http://") && !text.contains("https://"),
            "{path} names another origin"
        );
        assert!(
            !text.contains("@import") && !text.contains("import("),
            "{path} loads more code"
        );
    }
    // The script only calls this server's API.
    let js = client()
        .get(server.url("/app.js"))
        .send()
        .await
        .unwrap()
        .text()
        .await
        .unwrap();
    for call in ["\"/v1/scenarios\"", "\"/v1/plan\"", "\"/v1/plot/\""] {
        assert!(js.contains(call), "{call}");
    }
    server.stop().await;
}
