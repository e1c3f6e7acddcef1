//! `POST /v1/plot/{kind}` and the planner page at `/` over real HTTP: the
//! figures are exactly the library's, errors are the JSON error object,
//! the work runs on the bounded pool, and the page and its assets reference
//! nothing outside the server. Figures come through the typed client;
//! malformed bodies and the page's headers over raw HTTP.

mod support;

use std::sync::mpsc;
use std::time::Duration;

use musculoplan::http::Lane;
use musculoplan::plot::{self, PlotKind};
use musculoplan::scenarios;
use musculoplan_api::client::ClientError;
use musculoplan_api::{ErrorCode, PlanRequest};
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

/// A request as the typed client sends it.
fn typed(body: Value) -> PlanRequest {
    serde_json::from_value(body).unwrap()
}

fn quick_fig4() -> Value {
    let mut req = as_json(&scenarios::get("fig4").unwrap());
    req["simulate"] = json!({"duration": 4.0, "dt": 0.002});
    req
}

/// [`quick_fig4`] as a study: 24 seeded plants with 0.5 mm attachment
/// error (the sample records are not asked for: the figure needs no flag).
fn quick_study() -> Value {
    let mut req = quick_fig4();
    req["robustness"] = json!({"samples": 24, "seed": 7, "perturbation": {"attachment": 0.0005}});
    req
}

#[tokio::test]
async fn every_kind_is_the_library_figure_as_image_svg_xml() {
    let server = Server::start(config(2, 8)).await;
    let api = server.api();
    for kind in PlotKind::ALL {
        let body = match kind {
            PlotKind::Robustness => quick_study(),
            _ => quick_fig4(),
        };
        let req = typed(body);
        let figure = api.plot(&kind.to_string(), &req).await.unwrap();
        assert_eq!(figure.content_type, "image/svg+xml");
        assert_eq!(
            figure.omitted_method, None,
            "{kind}: every method plans for Fig. 4"
        );
        let svg = String::from_utf8(figure.bytes).unwrap();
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
    let api = server.api();
    let e = api.plot("fig7", &typed(quick_fig4())).await.unwrap_err();
    assert_eq!(e.status(), Some(StatusCode::NOT_FOUND));
    assert_eq!(
        (e.code(), e.field()),
        (Some(ErrorCode::NotFound), Some("kind"))
    );
    assert!(e.detail().unwrap().message.contains("timeseries"), "{e}");

    let unreachable = PlanRequest::new([0.2, 0.4], [0.9, 0.2]);
    let e = api.plot("path", &unreachable).await.unwrap_err();
    assert_eq!(e.status(), Some(StatusCode::UNPROCESSABLE_ENTITY));
    assert_eq!(
        (e.code(), e.field()),
        (Some(ErrorCode::Unreachable), Some("goal"))
    );

    // What the typed client cannot send: an unknown field, no content type.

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
async fn the_omitted_method_header_names_every_method_left_out() {
    let server = Server::start(config(2, 8)).await;
    let quick = json!({"duration": 2.0, "dt": 0.002});
    // The shaped comparison cannot hold the negative elbow branch stiff
    // with the default arrangement, and tracking ends on the shaped
    // tension: two methods left out, both named, both explained.
    let two = json!({"start": [0.2, 0.4], "goal": [0.0, 0.3], "method": "conventional",
                     "arm": {"elbow": "negative"}, "simulate": quick});
    // Only tracking: its default 10 ms command step needs T ≥ 20 ms.
    let mut one = quick_fig4();
    one["arrival_time"] = json!(0.015);
    for (body, header, shown) in [
        (
            &two,
            "shaped: infeasible, tracking: infeasible",
            &["conventional"][..],
        ),
        (
            &one,
            "tracking: out_of_range",
            &["shaped", "conventional"][..],
        ),
    ] {
        let body = typed(body.clone());
        for kind in ["path", "timeseries", "tension", "potential"] {
            let figure = server.api().plot(kind, &body).await.unwrap();
            assert_eq!(figure.omitted_method.as_deref(), Some(header), "{kind}");
            let svg = String::from_utf8(figure.bytes).unwrap();
            let doc = roxmltree::Document::parse(&svg).unwrap();
            let shown_text = texts(&doc);
            for omitted in header.split(", ") {
                let (method, _) = omitted.split_once(": ").unwrap();
                let note = format!("{method} method not shown: ");
                assert!(
                    shown_text.iter().any(|t| t.starts_with(&note)),
                    "{kind}: {note} in {shown_text:?}"
                );
            }
            // The methods that planned are drawn.
            if kind == "path" {
                for method in shown {
                    assert!(
                        shown_text
                            .iter()
                            .any(|t| t.starts_with(&format!("{method}: max deviation"))),
                        "{kind}: {method}"
                    );
                }
            }
        }
    }
    server.stop().await;
}

/// The `<text>` contents of an SVG document.
fn texts(doc: &roxmltree::Document<'_>) -> Vec<String> {
    doc.descendants()
        .filter(|n| n.has_tag_name("text"))
        .filter_map(|n| n.text().map(|t| t.trim().to_string()))
        .collect()
}

#[tokio::test]
async fn the_robustness_figure_draws_every_plant_and_the_studys_percentiles() {
    let server = Server::start(config(2, 8)).await;
    let api = server.api();
    let body = typed(quick_study());
    let figure = api.plot("robustness", &body).await.unwrap();
    assert_eq!(figure.content_type, "image/svg+xml");
    assert_eq!(figure.omitted_method, None);
    let svg = String::from_utf8(figure.bytes).unwrap();
    let report = api.robustness(&body).await.unwrap();
    assert!(report.plants.is_none(), "the caller did not ask for them");
    let report = as_json(&report);

    let doc = roxmltree::Document::parse(&svg).unwrap();
    let class = |n: &roxmltree::Node<'_, '_>, c: &str| n.attribute("class") == Some(c);
    let shown = texts(&doc);
    assert!(
        shown
            .iter()
            .any(|t| t.contains("24 random plants (seed 7): σ attachment 0.5 mm")),
        "{shown:?}"
    );
    for method in ["shaped", "conventional"] {
        let study = &report["methods"][method];
        assert_eq!(study["failed"], json!([]), "{method}");
        // One marker per plant.
        let markers = doc
            .descendants()
            .filter(|n| class(n, "end-points") && n.attribute("data-method") == Some(method))
            .flat_map(|g| g.children().filter(|n| class(n, "end-point")))
            .count();
        assert_eq!(markers, 24, "{method}");
        // The p50 and p90 written on the figure are the report's.
        let label = shown
            .iter()
            .find_map(|t| t.strip_prefix(&format!("{method}: p50 = ")))
            .unwrap_or_else(|| panic!("no {method} p50 label in {shown:?}"));
        let (p50, rest) = label.split_once(" mm · p90 = ").unwrap();
        let p90 = rest.split(" mm").next().unwrap();
        for (shown, key) in [(p50, "p50"), (p90, "p90")] {
            let want = study["final_error"][key].as_f64().unwrap() * 1e3;
            assert_eq!(shown, format!("{want:.3}"), "{method} {key}");
        }
        // The linearised circle: drift per mm × σ in mm.
        let drift = study["drift_per_mm"].as_f64().unwrap() * 1e3;
        let radius = format!("= {:.2} mm", drift * 0.5);
        assert!(
            shown
                .iter()
                .any(|t| t.starts_with(&format!("{method}: linearised")) && t.contains(&radius)),
            "{method}: {radius}"
        );
    }
    assert_eq!(
        doc.descendants().filter(|n| class(n, "goal")).count(),
        1,
        "one goal marker"
    );
    server.stop().await;
}

#[tokio::test]
async fn a_bad_study_is_refused_naming_the_field_as_by_v1_robustness() {
    let server = Server::start(config(2, 8)).await;
    let with = |path: &[&str], value: Value| {
        let mut body = quick_study();
        let mut at = &mut body;
        for key in &path[..path.len() - 1] {
            at = &mut at[*key];
        }
        at[path[path.len() - 1]] = value;
        body
    };
    let cases = [
        (
            with(&["robustness", "samples"], json!(0)),
            "out_of_range",
            "robustness.samples",
        ),
        (
            with(&["robustness", "samples"], json!(5001)),
            "out_of_range",
            "robustness.samples",
        ),
        (
            with(&["robustness", "perturbation", "attachment"], json!(-0.001)),
            "out_of_range",
            "robustness.perturbation.attachment",
        ),
        (
            with(&["robustness", "perturbation", "mass"], json!("NaN")),
            "invalid_request",
            "robustness.perturbation.mass",
        ),
        (
            with(&["robustness", "methods"], json!([])),
            "invalid_request",
            "robustness.methods",
        ),
        (
            with(&["robustness", "seeds"], json!(1)),
            "invalid_request",
            "robustness.seeds",
        ),
        (
            with(
                &["plant"],
                as_json(
                    &musculoplan::planner::Model::from_spec(None)
                        .unwrap()
                        .to_spec(),
                ),
            ),
            "invalid_request",
            "plant",
        ),
        (
            with(&["simulate"], json!(false)),
            "invalid_request",
            "simulate",
        ),
    ];
    for (body, code, field) in cases {
        let figure = post(&server, "/v1/plot/robustness", &body).await;
        assert_eq!(figure.status(), StatusCode::UNPROCESSABLE_ENTITY, "{field}");
        let figure: Value = figure.json().await.unwrap();
        assert_eq!(
            (
                figure["error"]["code"].as_str(),
                figure["error"]["field"].as_str()
            ),
            (Some(code), Some(field)),
            "{figure}"
        );
        // The same error as the study's own route.
        let study: Value = post(&server, "/v1/robustness", &body)
            .await
            .json()
            .await
            .unwrap();
        assert_eq!(figure, study);
    }
    // The other kinds refuse a study, as a plan does.
    for kind in ["path", "timeseries", "tension", "potential"] {
        let r = post(&server, &format!("/v1/plot/{kind}"), &quick_study()).await;
        assert_eq!(r.status(), StatusCode::UNPROCESSABLE_ENTITY, "{kind}");
        let e: Value = r.json().await.unwrap();
        assert_eq!(e["error"]["field"], "robustness", "{kind}");
    }
    server.stop().await;
}

/// Holds one worker of the server's `lane` until the sender is dropped.
async fn occupy_one_worker(
    server: &Server,
    lane: Lane,
) -> (
    mpsc::Sender<()>,
    tokio::task::JoinHandle<Result<(), musculoplan::http::PoolError>>,
) {
    let (tx, rx) = mpsc::channel::<()>();
    let pool = server.state.lane(lane).clone();
    let held = pool.clone();
    let job = tokio::spawn(async move {
        held.run(1, move |_| {
            let _ = rx.recv();
        })
        .await
    });
    while pool.stats().busy != 1 {
        tokio::time::sleep(Duration::from_millis(2)).await;
    }
    (tx, job)
}

#[tokio::test]
async fn the_robustness_figure_takes_every_worker() {
    // Two workers per lane, no queue, one study worker busy: a plan figure
    // still fits, the study (which simulates its plants in parallel) is refused.
    let server = Server::start(config(2, 0)).await;
    let api = server.api();
    let (study, fig4) = (typed(quick_study()), typed(quick_fig4()));
    let (tx, job) = occupy_one_worker(&server, Lane::Study).await;
    let e = api.plot("robustness", &study).await.unwrap_err();
    assert_eq!(e.status(), Some(StatusCode::SERVICE_UNAVAILABLE));
    api.plot("tension", &fig4).await.unwrap();
    drop(tx);
    job.await.unwrap().unwrap();
    api.plot("robustness", &study).await.unwrap();
    server.stop().await;
}

#[tokio::test]
async fn figures_run_on_the_bounded_pool() {
    // One worker, no queue: while a job holds the worker, a figure is refused
    // with 503 (not computed on the async runtime); once released it is drawn.
    let server = Server::start(config(1, 0)).await;
    let api = server.api();
    let (tx, job) = occupy_one_worker(&server, Lane::Small).await;
    let body = typed(quick_fig4());
    match api.plot("tension", &body).await {
        Err(ClientError::Api {
            status,
            body,
            retry_after,
        }) => {
            assert_eq!(status, StatusCode::SERVICE_UNAVAILABLE);
            assert_eq!(retry_after, Some(Duration::from_secs(1)));
            assert_eq!(body.error.code, ErrorCode::Overloaded);
        }
        other => panic!("{other:?}"),
    }
    drop(tx);
    job.await.unwrap().unwrap();
    api.plot("tension", &body).await.unwrap();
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
    for asset in ["/app.js", "/arm.js", "/dom.js", "/app.css"] {
        assert!(refs.contains(&asset.to_string()), "{asset}");
    }
    for u in &refs {
        // Same-origin paths or inline data, never another host.
        assert!(
            (u.starts_with('/') && !u.starts_with("//")) || u.starts_with("data:"),
            "{u}"
        );
    }
    for (path, ty) in [
        ("/app.js", "text/javascript; charset=utf-8"),
        ("/arm.js", "text/javascript; charset=utf-8"),
        ("/dom.js", "text/javascript; charset=utf-8"),
        ("/calibration.js", "text/javascript; charset=utf-8"),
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
    // Each script calls this server's API, by path.
    let scripts = [
        (
            "/app.js",
            &[
                "\"/v1/scenarios\"",
                "\"/v1/plan\"",
                "\"/v1/plot/\"",
                "\"/v1/robustness?figure=true\"",
                "\"/v1/defaults\"",
            ][..],
        ),
        (
            "/calibration.js",
            &[
                "\"/v1/calibrate\"",
                "\"/v1/calibrate/experiment\"",
                "\"/v1/calibrations",
                "\"/v1/defaults\"",
            ][..],
        ),
    ];
    let mut js = String::new();
    for (path, calls) in scripts {
        js = client()
            .get(server.url(path))
            .send()
            .await
            .unwrap()
            .text()
            .await
            .unwrap();
        for call in calls {
            assert!(js.contains(call), "{path}: {call}");
        }
    }
    // The calibration panel's script names no other origin.
    assert!(!js.contains("http://") && !js.contains("https://"));
    server.stop().await;
}
