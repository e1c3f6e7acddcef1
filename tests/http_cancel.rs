//! A request past its compute limit is cancelled, not left running: with a
//! 2 s limit, each of three long requests (a 5,000-plant study, a
//! batch of 60 s tracking plans; a 10⁶-cell potential grid under 20 ms) answers 504
//! within 2.1 s, saying what it cost, and a small plan sent right after
//! answers 200 within 0.2 s — the workers are free again, not still busy
//! for the next 30 s. A request over the cost bound is refused before it
//! runs. The bounds are generous relative to the numerics: what they tell
//! apart is "freed" from "still running".

mod support;

use std::time::{Duration, Instant};

use musculoplan::bridge::server::hub::{Hub, HubConfig};
use musculoplan::http::{Config, Lane};
use serde_json::{Value, json};
use support::{Server, as_json, client, config};

/// The server: 3 workers, the default queue, a compute limit.
fn limited(limit: Duration) -> Config {
    Config {
        compute_timeout: limit,
        ..config(3, Config::DEFAULT_QUEUE)
    }
}

/// The compute limit of the study and batch cases.
const TWO_SECONDS: Duration = Duration::from_millis(2_000);

/// POST `body` to `path`: status, parsed body and the round-trip time.
async fn post(server: &Server, path: &str, body: &Value) -> (u16, Value, Duration) {
    let started = Instant::now();
    let r = client()
        .post(server.url(path))
        .json(body)
        .send()
        .await
        .unwrap();
    let status = r.status().as_u16();
    let body: Value = r.json().await.unwrap();
    (status, body, started.elapsed())
}

/// A small plan: no simulation.
fn small_plan() -> Value {
    json!({"start": [0.2, 0.4], "goal": [-0.2, 0.2], "simulate": false})
}

/// Under a compute limit of `limit`, `long` answers 504 within the limit
/// and 0.1 s, naming `field` as what to reduce, and a small plan sent right
/// after answers 200 within 0.2 s.
async fn cancelled_then_free(limit: Duration, path: &str, long: Value, field: &str) {
    let server = Server::start(limited(limit)).await;
    let (status, body, elapsed) = post(&server, path, &long).await;
    assert_eq!(status, 504, "{body}");
    assert!(
        elapsed < limit + Duration::from_millis(100),
        "504 after {elapsed:?}"
    );
    let message = body["error"]["message"].as_str().unwrap();
    assert!(
        message.contains("steps") && message.contains(field),
        "{message}"
    );
    let (status, body, elapsed) = post(&server, "/v1/plan", &small_plan()).await;
    assert_eq!(status, 200, "{body}");
    assert!(
        elapsed < Duration::from_millis(200),
        "small plan after {elapsed:?}"
    );
    server.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_timed_out_study_frees_the_pool() {
    let study = json!({"start": [0.2, 0.4], "goal": [-0.2, 0.2],
        "simulate": {"duration": 5, "dt": 0.0001},
        "robustness": {"samples": 5000, "seed": 1}});
    cancelled_then_free(TWO_SECONDS, "/v1/robustness", study, "robustness.samples").await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_timed_out_tracking_batch_frees_the_pool() {
    let tracking = json!({"start": [0.2, 0.4], "goal": [-0.2, 0.2], "method": "tracking",
        "arrival_time": 60, "command_dt": 0.001,
        "simulate": {"duration": 60, "dt": 0.001}});
    let batch = json!({"requests": vec![tracking; 8]});
    cancelled_then_free(TWO_SECONDS, "/v1/batch", batch, "command_dt").await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_timed_out_potential_grid_frees_the_pool() {
    // 10⁶ cells, the largest grid a request may ask for. Its numerics are
    // optimised even in test builds and finish in about a second on an idle
    // core, so 2 s would not always reach the deadline: a 20 ms limit does,
    // on any machine, a few rows into the grid.
    let grid = json!({"start": [0.2, 0.4], "goal": [-0.2, 0.2], "method": "conventional",
        "potential": {"x": [-0.45, 0.45], "y": [0.0, 0.55], "resolution": [1000, 1000]}});
    cancelled_then_free(
        Duration::from_millis(20),
        "/v1/potential",
        grid,
        "potential.resolution",
    )
    .await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_client_that_goes_away_frees_its_workers() {
    use tokio::io::AsyncWriteExt;
    // No compute limit to speak of: only the disconnection can stop it.
    let server = Server::start(config(3, Config::DEFAULT_QUEUE)).await;
    let study = json!({"start": [0.2, 0.4], "goal": [-0.2, 0.2],
        "robustness": {"samples": 5000, "seed": 1}})
    .to_string();
    let addr = server.base.trim_start_matches("http://").to_owned();
    let mut stream = tokio::net::TcpStream::connect(&addr).await.unwrap();
    let head = format!(
        "POST /v1/robustness HTTP/1.1\r\nHost: {addr}\r\nContent-Type: application/json\r\nContent-Length: {}\r\n\r\n",
        study.len()
    );
    stream.write_all(head.as_bytes()).await.unwrap();
    stream.write_all(study.as_bytes()).await.unwrap();
    let pool = server.state.lane(Lane::Study).clone();
    while pool.stats().busy == 0 {
        tokio::time::sleep(Duration::from_millis(5)).await;
    }
    drop(stream);
    let gone = Instant::now();
    while pool.stats().busy != 0 {
        assert!(
            gone.elapsed() < Duration::from_secs(2),
            "the study still runs"
        );
        tokio::time::sleep(Duration::from_millis(5)).await;
    }
    let (status, body, _) = post(&server, "/v1/plan", &small_plan()).await;
    assert_eq!(status, 200, "{body}");
    server.stop().await;
}

#[tokio::test]
async fn a_request_over_the_cost_bound_is_refused_before_it_runs() {
    let server = Server::start(Config {
        max_cost: 1_000_000,
        ..Config::default()
    })
    .await;
    let study = json!({"start": [0.2, 0.4], "goal": [-0.2, 0.2],
        "robustness": {"samples": 100, "seed": 1}});
    let mut fastest = Duration::MAX;
    for _ in 0..5 {
        let (status, body, elapsed) = post(&server, "/v1/robustness", &study).await;
        assert_eq!(status, 422, "{body}");
        assert_eq!(body["error"]["code"], "out_of_range");
        assert_eq!(body["error"]["field"], "robustness.samples");
        let message = body["error"]["message"].as_str().unwrap();
        // 100 plants × 2 methods × 50,017 steps, and the bound.
        assert!(
            message.contains("1.0e7") && message.contains("1.0e6"),
            "{message}"
        );
        fastest = fastest.min(elapsed);
    }
    // No work is done: the fastest of five round trips (scheduling noise
    // aside) is well under 10 ms: a refusal before any work is done.
    assert!(fastest < Duration::from_millis(10), "{fastest:?}");
    assert_eq!(as_json(&server.state.lane(Lane::Study).stats())["busy"], 0);
    // A small plan is within the bound.
    let (status, body, _) = post(&server, "/v1/plan", &small_plan()).await;
    assert_eq!(status, 200, "{body}");
    server.stop().await;
}

#[tokio::test]
async fn an_execution_planned_over_the_cost_bound_is_refused_naming_its_plan_field() {
    const TOKEN: &str = "0123456789abcdef-cost";
    let hub = Hub::new(HubConfig {
        token: Some(TOKEN.into()),
        ..HubConfig::default()
    })
    .await
    .unwrap();
    let server = Server::start_with_bridge(
        Config {
            max_cost: 1_000_000,
            ..Config::default()
        },
        Some(hub),
    )
    .await;
    // A 60 s simulation of the tracking command's 6,001 pieces (6.1·10⁵
    // steps) and its 6,001 instants (6.0·10⁵): over the bound of 10⁶.
    let execution = json!({"rig": "sim-1", "plan": {
        "start": [0.2, 0.4], "goal": [-0.2, 0.2], "method": "tracking",
        "arrival_time": 60, "command_dt": 0.01, "simulate": {"duration": 60}}});
    let r = client()
        .post(server.url("/v1/executions"))
        .bearer_auth(TOKEN)
        .json(&execution)
        .send()
        .await
        .unwrap();
    assert_eq!(r.status().as_u16(), 422);
    let body: Value = r.json().await.unwrap();
    assert_eq!(body["error"]["code"], "out_of_range", "{body}");
    assert_eq!(body["error"]["field"], "plan.simulate.duration", "{body}");
    let message = body["error"]["message"].as_str().unwrap();
    assert!(
        message.contains("1.2e6 steps (plan.simulate.duration 6.1e5, plan.command_dt 6.0e5)")
            && message.contains("bound of 1.0e6"),
        "{message}"
    );
    assert_eq!(as_json(&server.state.lane(Lane::Small).stats())["busy"], 0);
    server.stop().await;
}
