//! A W3C WebDriver session on Debian's `chromedriver` (package
//! `chromium-driver`) driving headless Chromium: enough of the protocol for
//! the browser tests to type, click, run a script and wait for the page.

use std::path::Path;
use std::process::Stdio;
use std::time::Duration;

use serde_json::{Value, json};
use tokio::io::{AsyncBufReadExt, BufReader};
use tokio::process::{Child, Command};

pub const CHROMEDRIVER: &str = "/usr/bin/chromedriver";

/// The key WebDriver names an element reference by.
const ELEMENT: &str = "element-6066-11e4-a52e-4f735466cecf";

/// The page's status lines and error list, for a failed wait's message.
const STATUS_LINES: &str = "return [...document.querySelectorAll('[role=status], [aria-live]')]\
    .map((e) => '#' + e.id + ': ' + e.textContent).join('\\n');";

/// How long a wait for the page lasts before the test fails: a guard
/// against a hung page, not a performance assertion.
const PATIENCE: Duration = Duration::from_secs(300);

/// A running chromedriver with one browser session.
pub struct Browser {
    driver: Child,
    session: String,
    http: reqwest::Client,
}

impl Browser {
    /// Starts chromedriver on a free loopback port and opens a session of
    /// `/usr/bin/chromium` with `args`, saving downloads in `downloads`.
    pub async fn start(args: &[&str], downloads: &Path) -> Browser {
        let mut driver = Command::new(CHROMEDRIVER)
            .arg("--port=0")
            .stdout(Stdio::piped())
            .stderr(Stdio::null())
            .kill_on_drop(true)
            .spawn()
            .expect("chromedriver starts");
        let mut lines = BufReader::new(driver.stdout.take().unwrap()).lines();
        let port = loop {
            let line = lines
                .next_line()
                .await
                .unwrap()
                .expect("chromedriver announces its port");
            if let Some(rest) = line.split("started successfully on port ").nth(1) {
                break rest.trim_end_matches('.').to_string();
            }
        };
        // The rest of its output is not read; keep the pipe drained.
        tokio::spawn(async move { while let Ok(Some(_)) = lines.next_line().await {} });
        let http = crate::support::client();
        let base = format!("http://127.0.0.1:{port}");
        let caps = json!({"capabilities": {"alwaysMatch": {
            "browserName": "chrome",
            "goog:chromeOptions": {
                "binary": "/usr/bin/chromium",
                "args": args,
                "prefs": {
                    "download.default_directory": downloads,
                    "download.prompt_for_download": false,
                },
            },
        }}});
        let answer: Value = http
            .post(format!("{base}/session"))
            .json(&caps)
            .send()
            .await
            .unwrap()
            .json()
            .await
            .unwrap();
        let session = answer["value"]["sessionId"]
            .as_str()
            .unwrap_or_else(|| panic!("no session: {answer}"))
            .to_string();
        Browser {
            driver,
            session: format!("{base}/session/{session}"),
            http,
        }
    }

    async fn call(&self, method: reqwest::Method, path: &str, body: Value) -> Value {
        let mut request = self.http.request(method, format!("{}{path}", self.session));
        if !body.is_null() {
            request = request.json(&body);
        }
        let answer: Value = request.send().await.unwrap().json().await.unwrap();
        assert!(
            answer["value"].get("error").is_none(),
            "webdriver {path}: {answer}"
        );
        answer["value"].clone()
    }

    /// Loads `url` (returns once the document has loaded).
    pub async fn open(&self, url: &str) {
        self.call(reqwest::Method::POST, "/url", json!({"url": url}))
            .await;
    }

    /// The page's current URL.
    pub async fn url(&self) -> String {
        let v = self.call(reqwest::Method::GET, "/url", Value::Null).await;
        v.as_str().unwrap().to_string()
    }

    /// Runs `script` (a function body; `arguments` holds `args`) in the
    /// page and returns its JSON value.
    pub async fn eval(&self, script: &str, args: Value) -> Value {
        let body = json!({"script": script, "args": args});
        self.call(reqwest::Method::POST, "/execute/sync", body)
            .await
    }

    async fn element(&self, id: &str) -> String {
        let by = json!({"using": "css selector", "value": format!("#{id}")});
        let v = self.call(reqwest::Method::POST, "/element", by).await;
        v[ELEMENT]
            .as_str()
            .unwrap_or_else(|| panic!("#{id}: {v}"))
            .to_string()
    }

    /// `POST /element/{el}/{action}` with `body`: an action on an element.
    async fn act(&self, el: &str, action: &str, body: Value) {
        let path = format!("/element/{el}/{action}");
        self.call(reqwest::Method::POST, &path, body).await;
    }

    /// Replaces the text of the input with `id` by typing `text` into it,
    /// key by key, as a user does.
    pub async fn type_into(&self, id: &str, text: &str) {
        let el = self.element(id).await;
        self.act(&el, "clear", json!({})).await;
        self.act(&el, "value", json!({ "text": text })).await;
    }

    /// Chooses `file` in the file input with `id`.
    pub async fn choose_file(&self, id: &str, file: &Path) {
        let el = self.element(id).await;
        let path = file.display().to_string();
        self.act(&el, "value", json!({ "text": path })).await;
    }

    /// Clicks the element with `id`.
    pub async fn click(&self, id: &str) {
        let el = self.element(id).await;
        self.act(&el, "click", json!({})).await;
    }

    /// Waits until `condition` (a script body returning a boolean) holds
    /// in the page.
    pub async fn wait_for(&self, condition: &str) {
        let deadline = tokio::time::Instant::now() + PATIENCE;
        while self.eval(condition, json!([])).await != Value::Bool(true) {
            if tokio::time::Instant::now() > deadline {
                let page = self.eval(STATUS_LINES, json!([])).await;
                panic!(
                    "the page never satisfied: {condition}\n{}",
                    page.as_str().unwrap_or("")
                );
            }
            tokio::time::sleep(Duration::from_millis(100)).await;
        }
    }

    /// A PNG of the element with `id` as the page shows it (scrolled into
    /// view).
    pub async fn screenshot_of(&self, id: &str) -> Vec<u8> {
        let el = self.element(id).await;
        let path = format!("/element/{el}/screenshot");
        let v = self.call(reqwest::Method::GET, &path, Value::Null).await;
        crate::browser::base64_decode(v.as_str().expect("a base64 PNG"))
    }

    /// Ends the session and the driver (and with them the browser).
    pub async fn stop(mut self) {
        self.call(reqwest::Method::DELETE, "", Value::Null).await;
        let _ = self.driver.kill().await;
    }
}
