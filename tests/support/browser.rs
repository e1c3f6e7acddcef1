//! What the browser tests share, however they drive Chromium (WebDriver in
//! `webdriver.rs`, the DevTools protocol, or a `--dump-dom` run): where the
//! browser is and whether the test can run, the flags that keep it off the
//! network, reading the dumped DOM, and the request list of Chromium's
//! network log with the check that the page asked nothing of another origin.

use std::path::{Path, PathBuf};

use serde_json::Value;

/// Debian's `chromium`.
pub const CHROMIUM: &str = "/usr/bin/chromium";

/// Headless Chromium, with nothing of its own on the network.
pub const QUIET_FLAGS: [&str; 11] = [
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
];

/// Whether the browser tests can run: `tools` exist, or the test is
/// skipped, unless `MUSCULOPLAN_REQUIRE_BROWSER` makes that a failure.
pub fn installed(tools: &[&str]) -> bool {
    let missing: Vec<_> = tools.iter().filter(|t| !Path::new(t).exists()).collect();
    if missing.is_empty() {
        return true;
    }
    assert!(
        std::env::var_os("MUSCULOPLAN_REQUIRE_BROWSER").is_none(),
        "MUSCULOPLAN_REQUIRE_BROWSER is set but {missing:?} is missing (apt-get install -y chromium chromium-driver)"
    );
    eprintln!("skipped: {missing:?} not installed");
    false
}

/// The build's `target/` directory, where screenshots land.
pub fn target_dir() -> PathBuf {
    std::env::var_os("CARGO_TARGET_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| Path::new(env!("CARGO_MANIFEST_DIR")).join("target"))
}

/// The opening tag of the element with `id` in the dumped DOM.
pub fn tag_of<'a>(dom: &'a str, id: &str) -> &'a str {
    let tag = dom
        .split(&format!("id=\"{id}\""))
        .nth(1)
        .unwrap_or_else(|| panic!("no element #{id} in the page"));
    &tag[..tag.find('>').unwrap()]
}

/// The value of attribute `name` in a tag's text.
pub fn attribute<'a>(tag: &'a str, name: &str) -> Option<&'a str> {
    tag.split(&format!(" {name}=\""))
        .nth(1)
        .and_then(|v| v.split('"').next())
}

/// The `data-value` of the element with `id` in the dumped DOM.
pub fn data_value(dom: &str, id: &str) -> String {
    attribute(tag_of(dom, id), "data-value")
        .unwrap_or_else(|| panic!("#{id} has no data-value"))
        .to_string()
}

/// The text of the element with `id` (up to its first child tag).
pub fn text_of(dom: &str, id: &str) -> String {
    let rest = dom.split(&format!("id=\"{id}\"")).nth(1).unwrap();
    let rest = &rest[rest.find('>').unwrap() + 1..];
    rest[..rest.find('<').unwrap()].to_string()
}

/// One request of the network log: its URL, the origin that initiated it
/// (`"not an origin"` for the browser's own machinery, and for the
/// top-level navigation) and its type (`"main frame"` for a navigation).
pub struct Request {
    pub url: String,
    pub initiator: String,
    pub kind: String,
}

/// Every URL Chromium's network stack (`--log-net-log=net_log`) started a
/// job for.
pub fn requests(net_log: &Path) -> Vec<Request> {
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
            Request {
                url: s("url"),
                initiator: s("initiator"),
                kind: s("request_type"),
            }
        })
        .collect()
}

/// Checks that nothing left the server at `origin`: every request was
/// initiated by the page on `origin` or by the browser itself, and every
/// request of the page (and its navigation) went to `origin`. Returns the
/// page's request URLs.
pub fn only_this_server(reqs: &[Request], origin: &str) -> Vec<String> {
    for r in reqs {
        assert!(
            r.initiator == "not an origin" || r.initiator == origin,
            "{} initiated by {}",
            r.url,
            r.initiator
        );
    }
    let page: Vec<String> = reqs
        .iter()
        .filter(|r| r.initiator == origin || r.kind == "main frame")
        .map(|r| r.url.clone())
        .collect();
    for url in &page {
        assert!(
            url.starts_with(&format!("{origin}/")),
            "the page requested {url}"
        );
    }
    page
}

/// Standard base64 (the screenshots DevTools and WebDriver send).
pub fn base64_decode(text: &str) -> Vec<u8> {
    let value = |c: u8| match c {
        b'A'..=b'Z' => c - b'A',
        b'a'..=b'z' => c - b'a' + 26,
        b'0'..=b'9' => c - b'0' + 52,
        b'+' => 62,
        b'/' => 63,
        _ => panic!("not base64: {c}"),
    };
    let digits: Vec<u8> = text.bytes().filter(|&c| c != b'=').map(value).collect();
    digits
        .chunks(4)
        .flat_map(|q| {
            let n = q.iter().fold(0u32, |n, &d| n << 6 | u32::from(d)) << (6 * (4 - q.len()));
            let bytes = n.to_be_bytes();
            bytes[1..q.len()].to_vec()
        })
        .collect()
}
