//! The planner page in a real browser: headless Chromium (Debian's
//! `chromium`) loads `/?scenario=fig4&method=tracking&command_dt=0.02&robustness`
//! from a server on a loopback port; the page plans the three methods
//! (tracking asked for, with a 20 ms command step), draws the four figures,
//! then runs its robustness panel with the panel's defaults (σ = 0.25 mm,
//! 200 plants, seed 1); the test reads the DOM Chromium dumps and checks
//! that the k_e, tensions, tracking metrics and study numbers shown are the
//! API's, that the figures draw every method (the tension figure the
//! tracking command), that the study figure has a marker per plant, that
//! the page reported no error (it writes
//! every failure into `#errors`) and logged nothing to the console, and,
//! from Chromium's network log, that the page requested nothing outside the
//! server. A screenshot lands in `target/planner.png`.
//!
//! Runs when `/usr/bin/chromium` exists (`.ci/run` installs it); with
//! `MUSCULOPLAN_REQUIRE_BROWSER=1` a missing browser is a failure instead.

// Only part of the shared server helpers is used here.
#[allow(dead_code)]
mod support;

use std::path::{Path, PathBuf};
use std::time::Duration;

use serde_json::{Value, json};
use support::{Server, client, config};

const CHROMIUM: &str = "/usr/bin/chromium";

/// The page as the test loads it: Fig. 4 asking for the tracking method
/// with a 20 ms command step, then the study.
const PAGE: &str = "/?scenario=fig4&method=tracking&command_dt=0.02&robustness";

/// The tracking command step the page is given [s].
const COMMAND_DT: f64 = 0.02;

/// The `data-value` of the element with `id` in the dumped DOM.
fn data_value(dom: &str, id: &str) -> String {
    let tag = dom
        .split(&format!("id=\"{id}\""))
        .nth(1)
        .unwrap_or_else(|| panic!("no element #{id} in the page"));
    let tag = &tag[..tag.find('>').unwrap()];
    tag.split("data-value=\"")
        .nth(1)
        .and_then(|v| v.split('"').next())
        .unwrap_or_else(|| panic!("#{id} has no data-value"))
        .to_string()
}

/// Whether the element with `id` has a data-value (cells without a number
/// have none).
fn has_data_value(dom: &str, id: &str) -> bool {
    let tag = dom.split(&format!("id=\"{id}\"")).nth(1).unwrap();
    tag[..tag.find('>').unwrap()].contains("data-value=")
}

/// The text of the element with `id` (up to its first child tag).
fn text_of(dom: &str, id: &str) -> String {
    let rest = dom.split(&format!("id=\"{id}\"")).nth(1).unwrap();
    let rest = &rest[rest.find('>').unwrap() + 1..];
    rest[..rest.find('<').unwrap()].to_string()
}

/// Every URL Chromium's network stack started a job for, with the origin
/// that initiated it (`"not an origin"` for the browser's own machinery,
/// and for the top-level navigation).
fn requests(net_log: &Path) -> Vec<(String, String, String)> {
    let log: Value = serde_json::from_str(&std::fs::read_to_string(net_log).unwrap()).unwrap();
    let start_job = &log["constants"]["logEventTypes"]["URL_REQUEST_START_JOB"];
    log["events"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|e| &e["type"] == start_job && e["params"]["url"].is_string())
        .map(|e| {
            let p = &e["params"];
            let s = |k: &str| p[k].as_str().unwrap_or("").to_string();
            (s("url"), s("initiator"), s("request_type"))
        })
        .collect()
}

fn target_dir() -> PathBuf {
    std::env::var_os("CARGO_TARGET_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| Path::new(env!("CARGO_MANIFEST_DIR")).join("target"))
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_planner_page_runs_fig4_and_shows_the_apis_numbers() {
    if !Path::new(CHROMIUM).exists() {
        assert!(
            std::env::var_os("MUSCULOPLAN_REQUIRE_BROWSER").is_none(),
            "MUSCULOPLAN_REQUIRE_BROWSER is set but {CHROMIUM} is missing (apt-get install -y chromium)"
        );
        eprintln!("skipped: {CHROMIUM} is not installed");
        return;
    }
    let server = Server::start(config(2, 16)).await;
    let profile = std::env::temp_dir().join(format!("musculoplan-chromium-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&profile);
    std::fs::create_dir_all(&profile).unwrap();
    let net_log = profile.join("net-log.json");
    let screenshot = target_dir().join("planner.png");
    let _ = std::fs::remove_file(&screenshot);

    let child = tokio::process::Command::new(CHROMIUM)
        .args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
            "--disable-default-apps",
            "--disable-extensions",
            "--disable-features=AutofillServerCommunication,Translate,OptimizationHints,MediaRouter",
            "--no-first-run",
            "--no-default-browser-check",
            "--enable-logging=stderr",
            "--v=0",
            // Virtual time stands still while requests are in flight, so the
            // dump waits for every plan and figure, however slow the machine.
            "--virtual-time-budget=120000",
            "--window-size=1280,900",
        ])
        .arg(format!("--user-data-dir={}", profile.display()))
        .arg(format!("--log-net-log={}", net_log.display()))
        .arg(format!("--screenshot={}", screenshot.display()))
        .arg("--dump-dom")
        .arg(server.url(PAGE))
        .kill_on_drop(true)
        .output();
    // A guard against a hung browser, not a performance assertion.
    let out = tokio::time::timeout(Duration::from_secs(600), child)
        .await
        .expect("chromium did not exit")
        .expect("chromium runs");
    let dom = String::from_utf8_lossy(&out.stdout).to_string();
    let log = String::from_utf8_lossy(&out.stderr).to_string();
    assert!(out.status.success(), "chromium failed: {log}");

    // The page finished and reported no error; nothing reached the console.
    assert!(
        dom.contains(r#"<ul id="errors" aria-live="assertive"></ul>"#),
        "the page reported errors: {dom}"
    );
    assert_eq!(
        data_state(&dom, "status"),
        "done",
        "{}",
        text_of(&dom, "status")
    );
    assert_eq!(
        data_state(&dom, "study-status"),
        "done",
        "{}",
        text_of(&dom, "study-status")
    );
    let console: Vec<&str> = log.lines().filter(|l| l.contains(":CONSOLE")).collect();
    assert!(console.is_empty(), "console output: {console:#?}");

    // The four figures are in the page, inline.
    for kind in ["path", "timeseries", "tension", "potential"] {
        let at = dom.find(&format!("id=\"plot-{kind}\"")).unwrap();
        assert!(
            dom[at..]
                .trim_start_matches(|c| c != '>')
                .starts_with("><svg"),
            "figure {kind} missing"
        );
    }

    assert_eq!(
        text_of(&dom, "status"),
        "Done: all three methods planned, four figures drawn."
    );
    // The command step is shown with the tracking method.
    let fields = dom.split("id=\"tracking-fields\"").nth(1).unwrap();
    assert!(
        !fields[..fields.find('>').unwrap()].contains("hidden"),
        "the command step field is shown for tracking"
    );

    // The figures draw every method; the tension figure, the tracking
    // command at its 26 instants (0.5 s in steps of 20 ms).
    let figure = |kind: &str| {
        let at = dom.find(&format!("id=\"plot-{kind}\"")).unwrap();
        let svg = &dom[at..];
        &svg[..svg.find("</svg>").unwrap()]
    };
    for method in ["shaped", "conventional", "tracking"] {
        assert!(
            figure("path").contains(&format!("{method}: max deviation")),
            "path: {method}"
        );
        assert!(
            figure("timeseries").contains(&format!("{method}, settles")),
            "timeseries: {method}"
        );
    }
    assert!(figure("tension").contains("(b) tracking α_j(t): 26 instants, Δ = 0.02 s"));
    assert!(figure("potential").contains("(c) tracking: "));

    // The numbers shown are the API's, for every method.
    let fig4 = client()
        .get(server.url("/v1/scenarios/fig4"))
        .send()
        .await
        .unwrap()
        .json::<Value>()
        .await
        .unwrap();
    for method in ["shaped", "conventional", "tracking"] {
        let mut req = fig4.clone();
        req["method"] = json!(method);
        if method == "tracking" {
            req["command_dt"] = json!(COMMAND_DT);
        }
        let plan = post_json(&server, "/v1/plan", &req).await;
        for field in ["k_e", "tension"] {
            for j in 0..6 {
                let id = format!("{method}-{field}-{j}");
                let api = plan[field][j].as_f64().unwrap();
                let shown: f64 = data_value(&dom, &id).parse().unwrap();
                assert_eq!(shown, api, "{id}");
                assert_eq!(text_of(&dom, &id), format!("{api:.2}"), "{id} text");
            }
        }
        let dev: f64 = data_value(&dom, &format!("{method}-max-deviation"))
            .parse()
            .unwrap();
        assert_eq!(dev, plan["metrics"]["max_deviation"].as_f64().unwrap());
        let obj: f64 = data_value(&dom, &format!("{method}-objective"))
            .parse()
            .unwrap();
        assert_eq!(obj, plan["optimizer"]["objective"].as_f64().unwrap());
        let drift: f64 = data_value(&dom, &format!("{method}-drift"))
            .parse()
            .unwrap();
        assert_eq!(drift, plan["sensitivity"]["drift_per_mm"].as_f64().unwrap());
        // The tracking metrics, and the command's peak per muscle; the
        // constant tensions have neither.
        let residual = format!("{method}-max-torque-residual");
        let saturated = format!("{method}-saturated-fraction");
        if method != "tracking" {
            for id in [&residual, &saturated] {
                assert!(!has_data_value(&dom, id), "{id}");
                assert_eq!(text_of(&dom, id), "—", "{id}");
            }
            continue;
        }
        let metrics = &plan["metrics"];
        let api = metrics["max_torque_residual"].as_f64().unwrap();
        assert_eq!(data_value(&dom, &residual).parse::<f64>().unwrap(), api);
        assert_eq!(text_of(&dom, &residual), format!("{api:.3}"));
        let api = metrics["saturated_fraction"].as_f64().unwrap();
        assert_eq!(data_value(&dom, &saturated).parse::<f64>().unwrap(), api);
        assert_eq!(text_of(&dom, &saturated), format!("{:.1}", api * 100.0));
        let command = plan["command"]["tension"].as_array().unwrap();
        assert_eq!(command.len(), 26);
        for j in 0..6 {
            let peak = command
                .iter()
                .map(|a| a[j].as_f64().unwrap())
                .fold(f64::NEG_INFINITY, f64::max);
            let id = format!("tracking-peak-{j}");
            assert_eq!(data_value(&dom, &id).parse::<f64>().unwrap(), peak, "{id}");
        }
    }

    // The study panel: the figure has a marker per plant and method, and
    // the table shows the API's numbers for the same study.
    let mut study = fig4.clone();
    study["robustness"] =
        json!({"samples": 200, "seed": 1, "perturbation": {"attachment": 0.00025}});
    let report = post_json(&server, "/v1/robustness", &study).await;
    let figure = dom
        .split("id=\"plot-robustness\"")
        .nth(1)
        .expect("the robustness figure's container");
    let figure = &figure[..figure.find("</svg>").expect("the robustness figure")];
    for method in ["shaped", "conventional"] {
        let s = &report["methods"][method];
        let group = figure
            .split(&format!("data-method=\"{method}\""))
            .nth(1)
            .unwrap_or_else(|| panic!("no {method} end points in the figure"));
        let group = &group[..group.find("</g>").unwrap()];
        let failed = s["failed"].as_array().unwrap().len();
        assert_eq!(
            group.matches("class=\"end-point\"").count(),
            200 - failed,
            "{method} markers"
        );
        for (id, want) in [
            ("p50", &s["final_error"]["p50"]),
            ("p90", &s["final_error"]["p90"]),
            ("drift", &s["drift_per_mm"]),
            ("measured", &s["final_error_rms_per_mm"]),
        ] {
            let id = format!("study-{method}-{id}");
            let shown: f64 = data_value(&dom, &id).parse().unwrap();
            let want = want.as_f64().unwrap();
            assert_eq!(shown, want, "{id}");
            let digits = if id.ends_with("p50") || id.ends_with("p90") {
                2
            } else {
                1
            };
            assert_eq!(
                text_of(&dom, &id),
                format!("{:.digits$}", want * 1e3),
                "{id} text"
            );
        }
    }

    // No request outside this server: everything the page (or its
    // navigation) asked for went to the server's origin. Requests Chromium
    // makes for itself carry no initiating origin and are not the page's.
    let origin = server.base.clone();
    let reqs = requests(&net_log);
    let page: Vec<_> = reqs
        .iter()
        .filter(|(_, initiator, ty)| initiator == &origin || ty == "main frame")
        .collect();
    assert!(page.len() >= 11, "page requests: {page:#?}");
    for (url, _, _) in &page {
        assert!(
            url.starts_with(&format!("{origin}/")),
            "the page requested {url}"
        );
    }
    for (url, initiator, _) in &reqs {
        assert!(
            initiator == "not an origin" || initiator == &origin,
            "{url} initiated by {initiator}"
        );
    }
    for path in [
        "/app.js",
        "/app.css",
        "/v1/scenarios",
        "/v1/plan",
        "/v1/plot/path",
        "/v1/plot/timeseries",
        "/v1/plot/tension",
        "/v1/plot/potential",
        "/v1/robustness",
        "/v1/plot/robustness",
    ] {
        assert!(
            page.iter().any(|(u, _, _)| *u == format!("{origin}{path}")),
            "{path} not requested"
        );
    }

    let png = std::fs::read(&screenshot).expect("screenshot written");
    assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
    let _ = std::fs::remove_dir_all(&profile);
    server.stop().await;
}

/// The JSON answer of `POST path` with `body`.
async fn post_json(server: &Server, path: &str, body: &Value) -> Value {
    client()
        .post(server.url(path))
        .json(body)
        .send()
        .await
        .unwrap()
        .json()
        .await
        .unwrap()
}

/// The `data-state` of the status line with `id`.
fn data_state(dom: &str, id: &str) -> String {
    let tag = dom.split(&format!("id=\"{id}\"")).nth(1).unwrap();
    let tag = &tag[..tag.find('>').unwrap()];
    tag.split("data-state=\"")
        .nth(1)
        .unwrap()
        .split('"')
        .next()
        .unwrap()
        .to_string()
}
