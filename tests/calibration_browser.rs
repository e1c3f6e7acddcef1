//! The planner page's calibration panel in a real browser: headless
//! Chromium (Debian's `chromium`) driven over the DevTools protocol, as a
//! user would drive it: typing into the panel's inputs and clicking its
//! buttons. The test
//!
//! - designs 14 tensions with the panel (10–300 N, seed 1) and checks they
//!   are the API's;
//! - computes their rest poses offline on a true arm (the default arm with
//!   σ = 1 mm on every attachment coordinate, seed 1;
//!   `equilibrium::rest_point`), pastes them, fits, and checks that the
//!   page shows the API's numbers for the same request (status,
//!   iterations, every posterior σ, rejected and unobserved counts), that
//!   the drawing has a nominal and a fitted marker and an ellipse for each
//!   of the 12 attachment points, with radii of σ × the stated
//!   exaggeration, and that "use fitted arm" and the download hand over
//!   exactly the API's fitted arm;
//! - pastes bad measurements (a NaN, five poses) and checks the page shows
//!   the field the API names;
//! - runs a calibration on a simulated rig through the bridge
//!   (`sim?start=0.2,0.4`), stops one run after its first pose and lets a
//!   second complete, reading the progress and the fit from the page; the
//!   bridge token is in no URL, no storage and not in the DOM.
//!
//! No console message or script error, and, from Chromium's network log,
//! nothing requested outside the server. A screenshot of the fit lands in
//! `target/calibration-panel.png`.
//!
//! Runs when `/usr/bin/chromium` exists (`.ci/run` installs it); with
//! `MUSCULOPLAN_REQUIRE_BROWSER=1` a missing browser is a failure instead.

mod bridge_common;
#[path = "support/browser.rs"]
mod browser;

use std::path::{Path, PathBuf};
use std::time::Duration;

use bridge_common::{Server, TOKEN};
use browser::{
    CHROMIUM, QUIET_FLAGS, Request, attribute, base64_decode, data_value, installed, requests,
    tag_of, target_dir, text_of,
};
use futures_util::{SinkExt, StreamExt};
use musculoplan::equilibrium::rest_point;
use musculoplan::planner::{self, Model};
use musculoplan::robustness::sampling::{Perturbation, Rng, perturbed};
use musculoplan_api::ArmSpec;
use nalgebra::{Vector2, Vector6};
use serde_json::{Value, json};
use tokio::io::{AsyncBufReadExt, BufReader};
use tokio_tungstenite::tungstenite::Message;

/// The pairs of the calibration drawing's point labels whose rendered
/// boxes overlap (`["no labels"]` when there are none).
const LABEL_OVERLAPS: &str = "(() => { \
    const boxes = [...document.querySelectorAll('#cal-drawing .point-label')] \
      .map((t) => [t.textContent, t.getBBox()]); \
    if (boxes.length === 0) return ['no labels']; \
    const out = []; \
    for (let i = 0; i < boxes.length; i++) for (let j = i + 1; j < boxes.length; j++) { \
      const [a, p] = boxes[i], [b, q] = boxes[j]; \
      if (p.x < q.x + q.width && q.x < p.x + p.width && p.y < q.y + q.height && q.y < p.y + p.height) \
        out.push(a + ' / ' + b); \
    } \
    return out; })()";

/// The drawing's stated exaggeration of offsets and σ (web/calibration.js).
const EXAGGERATION: f64 = 20.0;

/// The 0.1° joint noise the panel declares by default [rad].
const JOINT_NOISE: f64 = 0.0017453292519943296;

type Socket =
    tokio_tungstenite::WebSocketStream<tokio_tungstenite::MaybeTlsStream<tokio::net::TcpStream>>;

/// Headless Chromium with one page, driven over the DevTools protocol.
struct Browser {
    child: tokio::process::Child,
    page: Socket,
    next_id: u64,
    /// Console calls and uncaught exceptions the page reported.
    console: Vec<Value>,
    profile: PathBuf,
    net_log: PathBuf,
    downloads: PathBuf,
}

impl Browser {
    async fn launch(name: &str) -> Browser {
        let profile =
            std::env::temp_dir().join(format!("musculoplan-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&profile);
        std::fs::create_dir_all(&profile).unwrap();
        let net_log = profile.join("net-log.json");
        let downloads = profile.join("downloads");
        let mut child = tokio::process::Command::new(CHROMIUM)
            .args(QUIET_FLAGS)
            .args(["--remote-debugging-port=0", "--window-size=1280,900"])
            .arg(format!("--user-data-dir={}", profile.display()))
            .arg(format!("--log-net-log={}", net_log.display()))
            .arg("about:blank")
            .stderr(std::process::Stdio::piped())
            .kill_on_drop(true)
            .spawn()
            .expect("chromium runs");
        // "DevTools listening on ws://127.0.0.1:PORT/devtools/browser/ID".
        let mut lines = BufReader::new(child.stderr.take().unwrap()).lines();
        let endpoint = tokio::time::timeout(Duration::from_secs(60), async {
            while let Some(line) = lines.next_line().await.unwrap() {
                if let Some(url) = line.strip_prefix("DevTools listening on ") {
                    return url.to_string();
                }
            }
            panic!("chromium exited before listening");
        })
        .await
        .expect("chromium's DevTools endpoint");
        tokio::spawn(async move { while let Ok(Some(_)) = lines.next_line().await {} });
        let http = endpoint
            .strip_prefix("ws://")
            .and_then(|r| r.split('/').next())
            .unwrap()
            .to_string();
        let targets: Value = reqwest::Client::builder()
            .no_proxy()
            .build()
            .unwrap()
            .get(format!("http://{http}/json/list"))
            .send()
            .await
            .unwrap()
            .json()
            .await
            .unwrap();
        let page = targets
            .as_array()
            .unwrap()
            .iter()
            .find(|t| t["type"] == "page")
            .expect("a page target");
        let (page, _) =
            tokio_tungstenite::connect_async(page["webSocketDebuggerUrl"].as_str().unwrap())
                .await
                .unwrap();
        let mut browser = Browser {
            child,
            page,
            next_id: 0,
            console: Vec::new(),
            profile,
            net_log,
            downloads,
        };
        browser.call("Runtime.enable", json!({})).await;
        browser.call("Page.enable", json!({})).await;
        browser
            .call(
                "Browser.setDownloadBehavior",
                json!({"behavior": "allow", "downloadPath": browser.downloads.display().to_string()}),
            )
            .await;
        browser
    }

    /// Sends a DevTools command and returns its result; events that arrive
    /// meanwhile are kept where the test reads them.
    async fn call(&mut self, method: &str, params: Value) -> Value {
        self.next_id += 1;
        let id = self.next_id;
        let command = json!({"id": id, "method": method, "params": params}).to_string();
        self.page.send(Message::text(command)).await.unwrap();
        loop {
            let message = tokio::time::timeout(Duration::from_secs(300), self.page.next())
                .await
                .unwrap_or_else(|_| panic!("{method}: no answer"))
                .expect("the DevTools socket is open")
                .unwrap();
            let Message::Text(text) = message else {
                continue;
            };
            let v: Value = serde_json::from_str(&text).unwrap();
            if v["id"] == id {
                assert!(v.get("error").is_none(), "{method}: {v}");
                return v["result"].clone();
            }
            if let Some("Runtime.consoleAPICalled" | "Runtime.exceptionThrown") =
                v["method"].as_str()
            {
                self.console.push(v["params"].clone());
            }
        }
    }

    /// The value of a JavaScript expression (awaited if a promise).
    async fn eval(&mut self, expression: &str) -> Value {
        let r = self
            .call(
                "Runtime.evaluate",
                json!({"expression": expression, "awaitPromise": true, "returnByValue": true}),
            )
            .await;
        assert!(
            r.get("exceptionDetails").is_none(),
            "{expression}: {}",
            r["exceptionDetails"]
        );
        r["result"]["value"].clone()
    }

    /// Loads `url` and waits until its scripts have run.
    async fn open(&mut self, url: &str) {
        self.call("Page.navigate", json!({"url": url})).await;
        self.until("document.readyState === 'complete' && !!document.getElementById('cal-status')")
            .await;
    }

    /// Polls `condition` until it is true: waits for the page, however
    /// slow the machine (a guard against a hung page, not a time limit).
    async fn until(&mut self, condition: &str) {
        for _ in 0..12_000 {
            if self.eval(condition).await == json!(true) {
                return;
            }
            tokio::time::sleep(Duration::from_millis(50)).await;
        }
        panic!("never true: {condition}");
    }

    /// Types `text` into the input with `id`, replacing its value, as a
    /// paste or keyboard input would (the page sees `input` events).
    async fn fill(&mut self, id: &str, text: &str) {
        self.eval(&format!(
            "(() => {{ const e = document.getElementById({id:?}); e.value = ''; e.focus(); return true; }})()"
        ))
        .await;
        self.call("Input.insertText", json!({"text": text})).await;
        assert_eq!(
            self.eval(&format!("document.getElementById({id:?}).value"))
                .await,
            json!(text),
            "#{id}"
        );
    }

    async fn click(&mut self, id: &str) {
        self.eval(&format!("document.getElementById({id:?}).click(), true"))
            .await;
    }

    /// Waits for the panel's status to leave `running` and returns its state.
    async fn settled(&mut self) -> String {
        self.until("document.getElementById('cal-status').dataset.state !== 'running'")
            .await;
        self.eval("document.getElementById('cal-status').dataset.state")
            .await
            .as_str()
            .unwrap()
            .to_string()
    }

    /// A PNG of the element with `id` and what is around it, into `file`.
    async fn screenshot(&mut self, id: &str, file: &Path) {
        let rect = self
            .eval(&format!(
                "(() => {{ const r = document.getElementById({id:?}).getBoundingClientRect(); \
                 return [r.left + scrollX, r.top + scrollY, r.width, r.height]; }})()"
            ))
            .await;
        let r: [f64; 4] = serde_json::from_value(rect).unwrap();
        let shot = self
            .call(
                "Page.captureScreenshot",
                json!({"format": "png", "captureBeyondViewport": true,
                    "clip": {"x": r[0], "y": r[1], "width": r[2], "height": r[3], "scale": 1}}),
            )
            .await;
        let png = base64_decode(shot["data"].as_str().unwrap());
        assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
        std::fs::write(file, png).unwrap();
    }

    async fn dom(&mut self) -> String {
        self.eval("document.documentElement.outerHTML")
            .await
            .as_str()
            .unwrap()
            .to_string()
    }

    /// Closes the browser (which writes its network log) and returns every
    /// request it started.
    async fn close(mut self) -> Vec<Request> {
        self.next_id += 1;
        let command = json!({"id": self.next_id, "method": "Browser.close"}).to_string();
        let _ = self.page.send(Message::text(command)).await;
        let status = tokio::time::timeout(Duration::from_secs(60), self.child.wait())
            .await
            .expect("chromium did not exit")
            .unwrap();
        assert!(status.success(), "chromium exit {status:?}");
        let reqs = requests(&self.net_log);
        let _ = std::fs::remove_dir_all(&self.profile);
        reqs
    }
}

/// [`browser::only_this_server`], and no URL names the token.
fn only_this_server(reqs: &[Request], origin: &str) -> Vec<String> {
    for r in reqs {
        assert!(!r.url.contains(TOKEN), "the token is in a URL: {}", r.url);
    }
    browser::only_this_server(reqs, origin)
}

/// The opening tags of the drawing's elements of `class`.
fn marks<'a>(svg: &'a str, class: &str) -> Vec<&'a str> {
    svg.split('<')
        .filter(|t| t.contains(&format!("class=\"{class}\"")))
        .collect()
}

/// Rest poses of `tensions` on the default arm with σ = 1 mm on every
/// attachment coordinate (seed 1), from each tension's predicted rest pose
/// on the nominal arm; the unstable ones are left out, as a lab would not
/// record a pose that does not settle.
fn measured(tensions: &[Value], predicted: &[Value]) -> Vec<Value> {
    let truth = perturbed(
        &planner::defaults(),
        &Perturbation {
            attachment: 1e-3,
            ..Perturbation::default()
        },
        &mut Rng::new(1),
    );
    let truth = Model::from_spec(Some(&truth)).unwrap();
    tensions
        .iter()
        .zip(predicted)
        .filter_map(|(v, p)| {
            let v: [f64; 6] = serde_json::from_value(v.clone()).unwrap();
            let th: [f64; 2] = serde_json::from_value(p["joints"].clone()).unwrap();
            let rest = rest_point(
                &truth.arm,
                &truth.muscles,
                &Vector6::from(v),
                &Vector2::from(th),
            )
            .ok()?;
            rest.stable
                .then(|| json!({"tension": v, "joints": [rest.theta[0], rest.theta[1]]}))
        })
        .collect()
}

/// A server with the bridge on (token [`TOKEN`]), its page open in a
/// browser; and the server's origin.
async fn page_on_server(name: &str) -> (Server, String, Browser) {
    let server = Server::start(Some(TOKEN)).await;
    let origin = server.api().base;
    let mut browser = Browser::launch(name).await;
    browser.open(&format!("{origin}/")).await;
    (server, origin, browser)
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_panel_fits_pasted_rest_poses_and_draws_the_fit() {
    if !installed(&[CHROMIUM]) {
        return;
    }
    let _serial = bridge_common::serial().await;
    let (server, origin, mut b) = page_on_server("calibration-fit").await;
    let api = server.api();

    // The design of the panel is the API's.
    b.fill("cal-count", "14").await;
    b.click("cal-design").await;
    assert_eq!(b.settled().await, "done");
    let (code, design) = api
        .post(
            "/v1/calibrate/experiment",
            Some(
                json!({"count": 14, "v_min": 10.0, "v_max": 300.0, "seed": 1,
                "noise": {"joints": JOINT_NOISE}, "prior_sigma": 0.002}),
            ),
        )
        .await;
    assert_eq!(code, 200, "{design}");
    let shown: Value = serde_json::from_str(
        b.eval("document.getElementById('cal-tensions').value")
            .await
            .as_str()
            .unwrap(),
    )
    .unwrap();
    assert_eq!(shown, design["tensions"]);

    // The page's arm: without an arm editor, the server's default arm.
    b.eval(
        "window.handed = null; window.musculoplanSetArm = (arm) => { window.handed = arm; }; true",
    )
    .await;
    let tensions = design["tensions"].as_array().unwrap();
    let poses = measured(tensions, design["rest_poses"].as_array().unwrap());
    assert!(poses.len() >= 12, "{} stable rest poses", poses.len());
    let pasted = serde_json::to_string(&poses).unwrap();
    b.fill("cal-measurements", &pasted).await;
    b.click("cal-fit").await;
    let state = b.settled().await;
    let dom = b.dom().await;
    assert_eq!(state, "done", "{}", text_of(&dom, "cal-status"));

    let (code, fit) = api
        .post(
            "/v1/calibrate",
            Some(json!({"measurements": poses, "noise": {"joints": JOINT_NOISE}})),
        )
        .await;
    assert_eq!(code, 200, "{fit}");
    assert_eq!(fit["status"], "converged");
    assert_eq!(data_value(&dom, "cal-fit-status"), fit["status"]);
    assert_eq!(text_of(&dom, "cal-fit-status"), fit["status"]);
    assert_eq!(
        data_value(&dom, "cal-iterations"),
        fit["iterations"].to_string()
    );
    let count = |id: &str| {
        attribute(tag_of(&dom, id), "data-count")
            .unwrap()
            .to_string()
    };
    assert_eq!(
        count("cal-rejected"),
        fit["rejected"].as_array().unwrap().len().to_string()
    );
    let unobserved = fit["observability"]["unobserved"].as_array().unwrap();
    assert!(!unobserved.is_empty(), "the turns of m1..m4 are unobserved");
    assert_eq!(count("cal-unobserved"), unobserved.len().to_string());
    for u in unobserved {
        assert!(dom.contains(&format!("<li>{}</li>", u.as_str().unwrap())));
    }
    let std = fit["std"].as_array().unwrap();
    for m in std {
        for end in ["origin", "insertion"] {
            for i in 0..2 {
                let id = format!("cal-std-{}-{end}-{i}", m["name"].as_str().unwrap());
                let api = m[end][i].as_f64().unwrap();
                let shown: f64 = data_value(&dom, &id).parse().unwrap();
                assert_eq!(shown, api, "{id}");
                assert_eq!(text_of(&dom, &id), format!("{:.3}", api * 1e3), "{id}");
            }
        }
    }

    // The drawing: each of the 12 attachment points nominal and fitted,
    // with its σ ellipse, σ × 20 in millimetres.
    let svg = dom.split("id=\"cal-drawing\"").nth(1).unwrap();
    let svg = &svg[..svg.find("</svg>").unwrap()];
    assert_eq!(marks(svg, "nominal-point").len(), 12);
    assert_eq!(marks(svg, "fitted-point").len(), 12);
    let ellipses = marks(svg, "std-ellipse");
    assert_eq!(ellipses.len(), 12);
    for m in std {
        let name = m["name"].as_str().unwrap();
        for end in ["origin", "insertion"] {
            let tag = ellipses
                .iter()
                .find(|t| {
                    attribute(t, "data-muscle") == Some(name)
                        && attribute(t, "data-end") == Some(end)
                })
                .unwrap_or_else(|| panic!("no ellipse for {name} {end}"));
            for (i, axis) in ["rx", "ry"].into_iter().enumerate() {
                let r: f64 = attribute(tag, axis).unwrap().parse().unwrap();
                let want = m[end][i].as_f64().unwrap() * 1e3 * EXAGGERATION;
                assert!(
                    (r - want).abs() <= 1e-12 * want,
                    "{name} {end} {axis}: {r} vs {want}"
                );
            }
        }
    }
    assert!(svg.contains("posterior 1σ per coordinate ×20"));
    assert!(svg.contains("fitted, offset from nominal ×20"));
    assert!(svg.contains("drawn at the goal (-0.2, 0.2) m"), "{svg}");

    // The points' labels (m3i: m3's insertion) keep apart: no two of
    // their rendered boxes overlap.
    let overlaps = b.eval(LABEL_OVERLAPS).await;
    assert_eq!(overlaps, json!([]), "labels that overlap");

    b.screenshot("cal-result", &target_dir().join("calibration-panel.png"))
        .await;

    // "Use fitted arm" hands the API's arm to the page; the download is it.
    let arm = |v: Value| serde_json::from_value::<ArmSpec>(v).unwrap();
    b.click("cal-use").await;
    assert_eq!(arm(b.eval("window.handed").await), arm(fit["arm"].clone()));
    b.click("cal-download").await;
    let file = b.downloads.join("musculoplan-fitted-arm.json");
    for _ in 0..1200 {
        if std::fs::read_to_string(&file).is_ok_and(|t| serde_json::from_str::<Value>(&t).is_ok()) {
            break;
        }
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
    let downloaded: Value = serde_json::from_str(&std::fs::read_to_string(&file).unwrap()).unwrap();
    assert_eq!(arm(downloaded), arm(fit["arm"].clone()));

    // Bad pastes: the page shows the field the API names. The NaN goes
    // into the poses as a user pastes them, over several lines; the page
    // gives its position in that text.
    let mut with_nan = serde_json::to_string_pretty(&poses).unwrap();
    let at = with_nan.find("\"tension\": [").unwrap() + "\"tension\": [".len();
    let at = at + with_nan[at..].find(|c: char| !c.is_whitespace()).unwrap();
    let end = at + with_nan[at..].find(',').unwrap();
    with_nan.replace_range(at..end, "NaN");
    let before = &with_nan[..at];
    let nan_at = format!(
        "at line {} column {} of the pasted measurements",
        before.matches('\n').count() + 1,
        before.rsplit('\n').next().unwrap().chars().count() + 1
    );
    let five = serde_json::to_string(&poses[..5]).unwrap();
    for (bad, want_field, position) in [
        (
            with_nan.as_str(),
            "measurements[0].tension[0]",
            Some(&nan_at),
        ),
        (five.as_str(), "measurements", None),
    ] {
        b.fill("cal-measurements", bad).await;
        b.click("cal-fit").await;
        assert_eq!(b.settled().await, "error");
        let dom = b.dom().await;
        let body = format!("{{\"noise\": {{\"joints\": {JOINT_NOISE}}}, \"measurements\": {bad}}}");
        let r = api
            .client
            .post(format!("{origin}/v1/calibrate"))
            .header("content-type", "application/json")
            .body(body)
            .send()
            .await
            .unwrap();
        let error: Value = r.json().await.unwrap();
        assert_eq!(error["error"]["field"], want_field, "{error}");
        assert_eq!(text_of(&dom, "cal-error-field"), want_field);
        assert_eq!(text_of(&dom, "cal-error-code"), error["error"]["code"]);
        // The page's body has its arm before the measurements: the message
        // is the API's up to the position, which the page tells in the
        // pasted text.
        let at_line = |m: &str| m.split(" at line ").next().unwrap().to_string();
        assert_eq!(
            at_line(&text_of(&dom, "cal-error-message")),
            at_line(error["error"]["message"].as_str().unwrap())
        );
        if let Some(position) = position {
            let shown = text_of(&dom, "cal-error-message");
            assert!(shown.contains(position.as_str()), "{shown} vs {position}");
        }
        assert!(attribute(tag_of(&dom, "cal-error"), "hidden").is_none());
    }

    assert!(b.console.is_empty(), "console: {:#?}", b.console);
    let page = only_this_server(&b.close().await, &origin);
    for path in [
        "/calibration.js",
        "/v1/defaults",
        "/v1/calibrate/experiment",
        "/v1/calibrate",
    ] {
        assert!(
            page.iter().any(|u| *u == format!("{origin}{path}")),
            "{path} not requested: {page:#?}"
        );
    }
    server.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_panel_runs_a_calibration_on_a_rig_and_stops_one() {
    if !installed(&[CHROMIUM]) {
        return;
    }
    let _serial = bridge_common::serial().await;
    let (server, origin, mut b) = page_on_server("calibration-rig").await;
    let api = server.api();
    let bridge = server.sim_rig().await;

    b.fill("cal-rig", "sim-1").await;
    b.fill("cal-count", "12").await;

    // A wrong token is the server's 401, shown with its code.
    b.fill("cal-token", "not-the-token").await;
    b.click("cal-run").await;
    assert_eq!(b.settled().await, "error");
    let dom = b.dom().await;
    assert_eq!(text_of(&dom, "cal-error-code"), "unauthorized");
    b.fill("cal-token", TOKEN).await;

    // Stopped after its first pose: the run ends `stopped`, without a fit.
    b.click("cal-run").await;
    b.until("document.getElementById('cal-run-state').textContent === 'measuring' && Number(document.getElementById('cal-run-done').textContent) >= 1")
        .await;
    b.click("cal-stop").await;
    assert_eq!(b.settled().await, "stopped");
    let dom = b.dom().await;
    let first = text_of(&dom, "cal-run-id");
    let (_, stopped) = api.get(&format!("/v1/calibrations/{first}")).await;
    assert_eq!(stopped["state"], "stopped", "{stopped}");
    assert_eq!(text_of(&dom, "cal-run-state"), "stopped");
    assert_eq!(
        text_of(&dom, "cal-run-done"),
        stopped["poses"].as_array().unwrap().len().to_string()
    );
    assert_eq!(text_of(&dom, "cal-run-total"), "12");

    // A run to the end: 12 of 12 poses, and the fit is the run's.
    b.click("cal-run").await;
    let state = b.settled().await;
    let dom = b.dom().await;
    assert_eq!(state, "done", "{}", text_of(&dom, "cal-status"));
    let id = text_of(&dom, "cal-run-id");
    assert_ne!(id, first);
    let (_, done) = api.get(&format!("/v1/calibrations/{id}")).await;
    assert_eq!(done["state"], "completed", "{done}");
    assert_eq!(text_of(&dom, "cal-run-state"), "completed");
    assert_eq!(text_of(&dom, "cal-run-done"), "12");
    assert_eq!(text_of(&dom, "cal-run-total"), "12");
    let fit = &done["result"];
    assert_eq!(data_value(&dom, "cal-fit-status"), fit["status"]);
    assert_eq!(
        data_value(&dom, "cal-iterations"),
        fit["iterations"].to_string()
    );
    let shown: f64 = data_value(&dom, "cal-std-m5-insertion-1").parse().unwrap();
    assert_eq!(shown, fit["std"][4]["insertion"][1].as_f64().unwrap());

    // The token stayed in memory: not in the DOM, storage or cookies.
    assert!(!dom.contains(TOKEN), "the token is in the DOM");
    assert_eq!(
        b.eval("localStorage.length + sessionStorage.length").await,
        json!(0)
    );
    assert_eq!(b.eval("document.cookie").await, json!(""));
    assert!(b.console.is_empty(), "console: {:#?}", b.console);
    let page = only_this_server(&b.close().await, &origin);
    for path in [
        "/v1/calibrations".to_string(),
        format!("/v1/calibrations/{first}/stop"),
        format!("/v1/calibrations/{id}"),
    ] {
        assert!(
            page.iter().any(|u| *u == format!("{origin}{path}")),
            "{path} not requested"
        );
    }
    bridge.terminate().await;
    server.stop().await;
}
