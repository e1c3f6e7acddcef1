//! The planner page in a real browser: headless Chromium (Debian's
//! `chromium`) loads `/?scenario=fig4&method=tracking&command_dt=0.02&robustness`
//! from a server on a loopback port; the page plans the three methods
//! (tracking asked for, with a 20 ms command step), draws the four figures,
//! then runs its robustness panel with the panel's defaults (σ = 0.25 mm,
//! 200 plants, seed 1, every method the plan shows); the test reads the DOM Chromium dumps and checks
//! that the k_e, tensions, tracking metrics and study numbers shown are the
//! API's, that the figures draw every method (the tension figure the
//! tracking command), that the study figure has a marker per plant, that
//! the page reported no error (it writes
//! every failure into `#errors`) and logged nothing to the console, and,
//! from Chromium's network log, that the page requested nothing outside the
//! server. A screenshot at 1,400 px lands in `target/planner.png`.
//!
//! The arm editor is driven through WebDriver (`chromedriver`, Debian's
//! `chromium-driver`), as a user types: one attachment point edited in the
//! table, then a plan, a robustness study and a calibration, each checked
//! for the arm the page sent and for the API's numbers with that arm; the
//! figure's point moved by the edit; an invalid value shown with the
//! server's field and message; the URL, a downloaded file and a loaded one
//! reproducing the arm. At a 1,400 px window it checks that no control cuts
//! its text off and that every figure's text shows at 10 px or more
//! without scrolling sideways, and saves the potential
//! figure as shown in `target/planner-potential.png`.
//!
//! Runs when `/usr/bin/chromium` (and, for the editor, `chromedriver`)
//! exists (`.ci/run` installs both); with `MUSCULOPLAN_REQUIRE_BROWSER=1` a
//! missing one is a failure instead.

// Only part of the shared server helpers is used here.
#[path = "support/browser.rs"]
mod browser;
#[allow(dead_code)]
mod support;
#[path = "support/webdriver.rs"]
mod webdriver;

use std::time::Duration;

use browser::{
    CHROMIUM, QUIET_FLAGS, attribute, data_value, installed, only_this_server, requests, tag_of,
    target_dir, text_of,
};
use serde_json::{Value, json};
use support::{Server, client, config};
use webdriver::{Browser, CHROMEDRIVER};

/// Chromium's own log on standard error, where the page's console lines show.
const LOGGING: [&str; 2] = ["--enable-logging=stderr", "--v=0"];

/// The page as the test loads it: Fig. 4 asking for the tracking method
/// with a 20 ms command step, then the study.
const PAGE: &str = "/?scenario=fig4&method=tracking&command_dt=0.02&robustness";

/// The tracking command step the page is given [s].
const COMMAND_DT: f64 = 0.02;

/// The methods the robustness panel studies by default: every method the
/// plan shows.
const STUDIED: [&str; 3] = ["shaped", "conventional", "tracking"];

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_planner_page_runs_fig4_and_shows_the_apis_numbers() {
    if !installed(&[CHROMIUM]) {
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
        .args(QUIET_FLAGS)
        .args(LOGGING)
        // Virtual time stands still while requests are in flight, so the
        // dump waits for every plan and figure, however slow the machine.
        .arg("--virtual-time-budget=120000")
        // The width the page is checked at; tall enough for the
        // screenshot to show the results and figures under the arm editor.
        .arg("--window-size=1400,3200")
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
    let fig4 = get_json(&server, "/v1/scenarios/fig4").await;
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
                assert!(attribute(tag_of(&dom, id), "data-value").is_none(), "{id}");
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
    // The page's request: tracking asked for, with its command step.
    let mut study = fig4.clone();
    study["method"] = json!("tracking");
    study["command_dt"] = json!(COMMAND_DT);
    study["robustness"] = json!({"samples": 200, "seed": 1,
        "perturbation": {"attachment": 0.00025}, "methods": STUDIED});
    let report = post_json(&server, "/v1/robustness", &study).await;
    let figure = dom
        .split("id=\"plot-robustness\"")
        .nth(1)
        .expect("the robustness figure's container");
    let figure = &figure[..figure.find("</svg>").expect("the robustness figure")];
    for method in STUDIED {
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
    let page = only_this_server(&requests(&net_log), &origin);
    assert!(page.len() >= 11, "page requests: {page:#?}");
    for path in [
        "/app.js",
        "/arm.js",
        "/dom.js",
        "/app.css",
        "/v1/defaults",
        "/v1/scenarios",
        "/v1/plan",
        "/v1/plot/path",
        "/v1/plot/timeseries",
        "/v1/plot/tension",
        "/v1/plot/potential",
        "/v1/robustness?figure=true",
    ] {
        assert!(
            page.iter().any(|u| *u == format!("{origin}{path}")),
            "{path} not requested"
        );
    }
    // The study's figure came with the study: it was not run a second time.
    assert!(
        !page
            .iter()
            .any(|u| *u == format!("{origin}/v1/plot/robustness")),
        "the study was run twice: {page:#?}"
    );

    let png = std::fs::read(&screenshot).expect("screenshot written");
    assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
    let _ = std::fs::remove_dir_all(&profile);
    server.stop().await;
}

/// The JSON answer of `GET path`.
async fn get_json(server: &Server, path: &str) -> Value {
    answer(client().get(server.url(path))).await
}

/// The JSON answer of `POST path` with `body`.
async fn post_json(server: &Server, path: &str, body: &Value) -> Value {
    answer(client().post(server.url(path)).json(body)).await
}

async fn answer(request: reqwest::RequestBuilder) -> Value {
    request.send().await.unwrap().json().await.unwrap()
}

/// The `data-state` of the status line with `id`.
fn data_state(dom: &str, id: &str) -> String {
    attribute(tag_of(dom, id), "data-state")
        .unwrap_or_else(|| panic!("#{id} has no data-state"))
        .to_string()
}

/// Records every request the page sends from now on (`window.sent`: URL
/// and parsed body) by wrapping `fetch`, which is all the page sends with
/// (once per page load; a second call empties the record).
const RECORD: &str = "if (!window.sent) { const original = window.fetch; \
    window.fetch = (url, init) => { window.sent.push({url: String(url), \
    body: init && init.body ? JSON.parse(init.body) : null}); return original(url, init); }; } \
    window.sent = [];";

/// The page's visible controls whose text does not fit: an input, select
/// or button that scrolls (`scrollWidth > clientWidth`), or a select with
/// an option wider than its box less its padding and its arrow (20 px),
/// measured in the select's own font.
const CUT_OFF_CONTROLS: &str = "const cut = []; \
    const ctx = document.createElement('canvas').getContext('2d'); \
    for (const e of document.querySelectorAll('input, select, button')) { \
      if (e.offsetParent === null || e.type === 'checkbox' || e.type === 'file') continue; \
      const name = e.id || e.textContent.trim(); \
      if (e.scrollWidth > e.clientWidth) cut.push(name + ': scrollWidth ' + e.scrollWidth + ' > ' + e.clientWidth); \
      if (e.tagName !== 'SELECT') continue; \
      const s = getComputedStyle(e); ctx.font = s.font; \
      const room = e.clientWidth - parseFloat(s.paddingLeft) - parseFloat(s.paddingRight) - 20; \
      for (const o of e.options) { const w = ctx.measureText(o.text).width; \
        if (w > room) cut.push(name + ': \"' + o.text + '\" ' + w.toFixed(1) + ' px in ' + room + ' px'); } \
    } \
    return cut;";

/// Per figure container (`.plot` with an SVG): the smallest text as shown
/// [CSS px] (computed font size × the text's screen scale, rotated text
/// too), the figure's
/// shown and intrinsic widths and its container's width.
const FIGURE_TEXT: &str = "const out = {}; \
    for (const box of document.querySelectorAll('.plot')) { \
      const svg = box.querySelector('svg'); \
      if (!svg || box.offsetParent === null) continue; \
      let smallest = null; \
      for (const t of svg.querySelectorAll('text')) { \
        if (t.textContent.trim() === '') continue; \
        const m = t.getScreenCTM(); \
        const px = parseFloat(getComputedStyle(t).fontSize) * Math.hypot(m.a, m.b); \
        if (smallest === null || px < smallest) smallest = px; \
      } \
      out[box.id] = { smallest, shown: svg.getBoundingClientRect().width, \
        intrinsic: svg.viewBox.baseVal.width, box: box.clientWidth }; \
    } \
    return out;";

/// The JSON view's arm.
const JSON_VIEW: &str = "return JSON.parse(document.getElementById('arm-json').value);";

/// The JSON view's arm, numbers as `f64`.
async fn json_view(browser: &Browser) -> Value {
    floats(&browser.eval(JSON_VIEW, json!([])).await)
}

/// `v` with every number an `f64`: JavaScript writes `500.0` as `500`,
/// which serde_json reads as an integer and compares unequal.
fn floats(v: &Value) -> Value {
    match v {
        Value::Number(n) => json!(n.as_f64().unwrap()),
        Value::Array(a) => Value::Array(a.iter().map(floats).collect()),
        Value::Object(o) => Value::Object(o.iter().map(|(k, v)| (k.clone(), floats(v))).collect()),
        other => other.clone(),
    }
}

/// A script body that holds once status line `id` is in `state`.
fn state_is(id: &str, state: &str) -> String {
    format!("return document.getElementById('{id}').dataset.state === '{state}';")
}

/// A script body that holds once status line `id` has left `running`.
fn finished(id: &str) -> String {
    format!("return ['done', 'error'].includes(document.getElementById('{id}').dataset.state);")
}

/// `expr` of the page element `e` with `id` (`e.value`, `e.textContent`).
async fn read(browser: &Browser, id: &str, expr: &str) -> Value {
    let script = format!("const e = document.getElementById(arguments[0]); return {expr};");
    browser.eval(&script, json!([id])).await
}

/// The drawn `(cx, cy)` of the circle with `id` [SVG units: mm, y down].
async fn drawn(browser: &Browser, id: &str) -> (f64, f64) {
    let xy = "e && [Number(e.getAttribute('cx')), Number(e.getAttribute('cy'))]";
    let v = read(browser, id, xy).await;
    let xy = v.as_array().unwrap_or_else(|| panic!("no #{id} drawn"));
    (xy[0].as_f64().unwrap(), xy[1].as_f64().unwrap())
}

/// The requests the page sent to `path` since [`RECORD`], their bodies.
async fn sent(browser: &Browser, origin: &str, path: &str) -> Vec<Value> {
    let all = browser.eval("return window.sent;", json!([])).await;
    all.as_array()
        .unwrap()
        .iter()
        .filter(|r| r["url"] == format!("{origin}{path}") || r["url"] == path)
        .map(|r| r["body"].clone())
        .collect()
}

/// A page element's text.
async fn text(browser: &Browser, id: &str) -> String {
    let v = read(browser, id, "e.textContent").await;
    v.as_str().unwrap().to_string()
}

/// The `data-value` of the element with `id`, as a number.
async fn shown(browser: &Browser, id: &str) -> f64 {
    let v = read(browser, id, "Number(e.dataset.value)").await;
    v.as_f64()
        .unwrap_or_else(|| panic!("#{id} shows no number"))
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_arm_editor_sends_draws_checks_and_links_the_edited_arm() {
    if !installed(&[CHROMIUM, CHROMEDRIVER]) {
        return;
    }
    let server = Server::start(config(2, 16)).await;
    let origin = server.base.clone();
    let files = std::env::temp_dir().join(format!("musculoplan-arm-editor-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&files);
    std::fs::create_dir_all(&files).unwrap();
    let mut flags = [&QUIET_FLAGS[..], &LOGGING].concat();
    flags.push("--window-size=1400,1200");
    let browser = Browser::start(&flags, &files).await;
    let valid = state_is("arm-status", "valid");

    // The page starts on the default arm, both views showing it.
    browser.open(&server.url("/")).await;
    browser.wait_for(&valid).await;
    let defaults = get_json(&server, "/v1/defaults").await;
    assert_eq!(json_view(&browser).await, floats(&defaults));
    let origin_before = drawn(&browser, "arm-goal-m1-origin").await;
    let start_before = drawn(&browser, "arm-start-m1-origin").await;
    let insertion_before = drawn(&browser, "arm-goal-m1-insertion").await;
    // m1's origin is on the base: drawn at (1000 x, −1000 y).
    assert_eq!(origin_before, (-120.0, 20.0));

    // Type m1's origin 20 mm further along: the JSON view follows, and the
    // point (on the base, in both poses) moves 20 units in x, nothing else.
    browser.eval(RECORD, json!([])).await;
    browser.type_into("arm-muscles-0-origin-at-0", "-0.1").await;
    let mut arm = defaults.clone();
    arm["muscles"][0]["origin"]["at"][0] = json!(-0.1);
    assert_eq!(json_view(&browser).await, floats(&arm));
    assert_eq!(
        drawn(&browser, "arm-goal-m1-origin").await,
        (origin_before.0 + 20.0, origin_before.1)
    );
    assert_eq!(
        drawn(&browser, "arm-start-m1-origin").await,
        (start_before.0 + 20.0, start_before.1)
    );
    assert_eq!(
        drawn(&browser, "arm-goal-m1-insertion").await,
        insertion_before
    );
    let line = read(&browser, "arm-goal-m1", "Number(e.getAttribute('x1'))").await;
    assert_eq!(line.as_f64().unwrap(), origin_before.0 + 20.0);
    browser.wait_for(&valid).await;

    // Plan: every plan and figure the page asked for carries the edited
    // arm, and the numbers shown are the API's for Fig. 4 with it (and not
    // those of the default arm).
    browser.click("run").await;
    browser.wait_for(&finished("status")).await;
    assert_eq!(
        text(&browser, "status").await,
        "Done: all three methods planned, four figures drawn."
    );
    let plans: Vec<Value> = sent(&browser, &origin, "/v1/plan")
        .await
        .iter()
        .map(floats)
        .collect();
    // The checks while typing, then the three methods.
    assert!(plans.len() >= 4, "{plans:#?}");
    for body in plans
        .iter()
        .chain(&sent(&browser, &origin, "/v1/plot/path").await)
    {
        assert_eq!(floats(&body["arm"]), floats(&arm), "{body}");
    }
    let fig4 = get_json(&server, "/v1/scenarios/fig4").await;
    let default_plan = post_json(&server, "/v1/plan", &fig4).await;
    let mut fig4 = fig4;
    fig4["arm"] = arm.clone();
    for method in ["shaped", "conventional", "tracking"] {
        let mut req = fig4.clone();
        req["method"] = json!(method);
        assert!(plans.contains(&floats(&req)), "the page's {method} request");
        let plan = post_json(&server, "/v1/plan", &req).await;
        for field in ["k_e", "tension"] {
            for j in 0..6 {
                let id = format!("{method}-{field}-{j}");
                assert_eq!(
                    shown(&browser, &id).await,
                    plan[field][j].as_f64().unwrap(),
                    "{id}"
                );
            }
        }
    }
    // Some muscle's tension moves (several sit on a bound in both plans).
    let mut moved = false;
    for j in 0..6 {
        let id = format!("shaped-tension-{j}");
        moved |= shown(&browser, &id).await != default_plan["tension"][j].as_f64().unwrap();
    }
    assert!(moved, "the edit changes the plan");

    // A robustness study of 20 plants: sent with the arm, the API's numbers.
    browser.type_into("study-samples", "20").await;
    browser.click("study-run").await;
    browser.wait_for(&finished("study-status")).await;
    let studies = sent(&browser, &origin, "/v1/robustness?figure=true").await;
    assert_eq!(studies.len(), 1);
    let mut study = fig4.clone();
    study["robustness"] = json!({"samples": 20, "seed": 1,
        "perturbation": {"attachment": 0.00025}, "methods": STUDIED});
    assert_eq!(floats(&studies[0]), floats(&study));
    let report = post_json(&server, "/v1/robustness", &study).await;
    assert_eq!(
        shown(&browser, "study-shaped-p50").await,
        report["methods"]["shaped"]["final_error"]["p50"]
            .as_f64()
            .unwrap()
    );
    assert_eq!(
        shown(&browser, "study-tracking-p50").await,
        report["methods"]["tracking"]["final_error"]["p50"]
            .as_f64()
            .unwrap()
    );

    // At 1,400 px, with the plan's results, figures and study shown: no
    // control cuts its text off, and every figure's text shows at 10 px or
    // more (its font size times the figure's displayed / intrinsic scale).
    let cut = browser.eval(CUT_OFF_CONTROLS, json!([])).await;
    assert_eq!(cut, json!([]), "controls whose text is cut off");
    let sizes = browser.eval(FIGURE_TEXT, json!([])).await;
    for id in [
        "plot-path",
        "plot-timeseries",
        "plot-tension",
        "plot-potential",
        "plot-robustness",
    ] {
        let size = &sizes[id];
        let smallest = size["smallest"]
            .as_f64()
            .unwrap_or_else(|| panic!("#{id} shows no text: {sizes}"));
        assert!(smallest >= 10.0, "#{id}: {size}");
        // Each figure shows whole, without scrolling sideways (the box's
        // width is whole pixels).
        let (shown, room) = (size["shown"].as_f64(), size["box"].as_f64());
        assert!(
            shown.unwrap() <= room.unwrap() + 1.0,
            "#{id} scrolls: {size}"
        );
    }
    // The potential figure as the page shows it at this width.
    let png = browser.screenshot_of("plot-potential").await;
    assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
    std::fs::write(target_dir().join("planner-potential.png"), png).unwrap();

    // The URL carries the arm compactly; a fresh load of it restores the
    // edit in both views and in the figure.
    let url = browser.url().await;
    assert!(url.contains("arm="), "{url}");
    assert!(url.len() < 400, "{url}");
    browser.open(&url).await;
    browser.wait_for(&valid).await;
    assert_eq!(json_view(&browser).await, floats(&arm));
    let typed = read(&browser, "arm-muscles-0-origin-at-0", "e.value").await;
    assert_eq!(typed, "-0.1");
    assert_eq!(
        drawn(&browser, "arm-goal-m1-origin").await,
        (origin_before.0 + 20.0, origin_before.1)
    );

    // Downloaded, the file is the arm.
    browser.click("arm-download").await;
    let saved = files.join("musculoplan-arm.json");
    browser
        .wait_for("return document.readyState === 'complete';")
        .await;
    let mut tries = 0;
    while !saved.exists() {
        tries += 1;
        assert!(tries < 3000, "no download in {}", files.display());
        tokio::time::sleep(Duration::from_millis(100)).await;
    }
    let file: Value = serde_json::from_str(&std::fs::read_to_string(&saved).unwrap()).unwrap();
    assert_eq!(floats(&file), floats(&arm));

    // An invalid value: the server's field and message beside the row.
    browser.eval(RECORD, json!([])).await;
    browser.type_into("arm-links-0-mass", "-1").await;
    browser.wait_for(&state_is("arm-status", "invalid")).await;
    let check = sent(&browser, &origin, "/v1/plan").await.pop().unwrap();
    assert_eq!(check["arm"]["links"][0]["mass"], json!(-1));
    let refused = client()
        .post(server.url("/v1/plan"))
        .json(&check)
        .send()
        .await
        .unwrap();
    assert_eq!(refused.status(), 422);
    let error = refused.json::<Value>().await.unwrap()["error"].clone();
    assert_eq!(error["field"], "arm.links[0].mass");
    assert_eq!(
        text(&browser, "arm-error-links-0").await,
        format!("arm.links[0].mass: {}", error["message"].as_str().unwrap())
    );
    let invalid = read(
        &browser,
        "arm-links-0-mass",
        "e.getAttribute('aria-invalid')",
    )
    .await;
    assert_eq!(invalid, "true");

    // Reset: the defaults again, and no arm in the URL.
    browser.click("arm-reset").await;
    browser.wait_for(&valid).await;
    assert_eq!(json_view(&browser).await, floats(&defaults));
    assert_eq!(text(&browser, "arm-error-links-0").await, "");
    assert!(!browser.url().await.contains("arm="));

    // Loading the downloaded file brings the edit back.
    browser.choose_file("arm-file", &saved).await;
    browser.wait_for(&valid).await;
    assert_eq!(json_view(&browser).await, floats(&arm));

    // Typed into the JSON view, an arm reaches the table (and the URL).
    browser.click("arm-json-summary").await;
    let mut typed = arm.clone();
    typed["links"][1]["viscosity"] = json!(1.5);
    browser.type_into("arm-json", &typed.to_string()).await;
    browser.wait_for(&valid).await;
    let viscosity = read(&browser, "arm-links-1-viscosity", "e.value").await;
    assert_eq!(viscosity, "1.5");
    assert!(browser.url().await.contains("_1.5_"));
    browser.choose_file("arm-file", &saved).await;
    browser.wait_for(&valid).await;
    assert_eq!(json_view(&browser).await, floats(&arm));

    // A calibration starts from the edited arm: measured rest poses (those
    // the edited arm itself predicts for a designed experiment) fitted with
    // it as the prior, the fit the API's; its fitted arm then replaces the
    // edited one.
    let design = post_json(
        &server,
        "/v1/calibrate/experiment",
        &json!({"arm": arm, "count": 12, "v_min": 10, "v_max": 300, "seed": 1}),
    )
    .await;
    let measurements: Vec<Value> = design["tensions"]
        .as_array()
        .unwrap()
        .iter()
        .zip(design["rest_poses"].as_array().unwrap())
        .map(|(t, pose)| json!({"tension": t, "joints": pose["joints"]}))
        .collect();
    // The calibration panel's fit of pasted poses (its default noise and
    // prior σ).
    browser.eval(RECORD, json!([])).await;
    browser
        .eval(
            "document.getElementById('cal-measurements').value = arguments[0];",
            json!([Value::Array(measurements.clone()).to_string()]),
        )
        .await;
    browser.click("cal-fit").await;
    browser.wait_for(&finished("cal-status")).await;
    let status = text(&browser, "cal-status").await;
    assert!(status.contains("converged"), "{status}");
    let fits = sent(&browser, &origin, "/v1/calibrate").await;
    let calibration = json!({
        "arm": arm, "prior_sigma": 0.002,
        "noise": {"joints": 0.0017453292519943296}, "measurements": measurements,
    });
    assert_eq!(fits.len(), 1);
    assert_eq!(floats(&fits[0]), floats(&calibration));
    let fit = post_json(&server, "/v1/calibrate", &calibration).await;
    browser.click("cal-use").await;
    browser.wait_for(&valid).await;
    assert_eq!(json_view(&browser).await, floats(&fit["arm"]));

    let errors = text(&browser, "errors").await;
    assert_eq!(errors, "", "the page reported errors");
    browser.stop().await;
    let _ = std::fs::remove_dir_all(&files);
    server.stop().await;
}
