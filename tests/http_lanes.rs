//! The lanes over real HTTP: while a study holds every worker of the study
//! lane, small plans do not queue behind it (each answers within 50 ms of
//! its own compute time, measured alone on the same server first), a second
//! study is refused, and `/readyz` reports both lanes, answering 503 only
//! when the small lane is full.

#[path = "support/occupy.rs"]
mod occupy;
mod support;

use std::time::{Duration, Instant};

use musculoplan::http::Lane;
use occupy::{occupy, wait_until};
use reqwest::StatusCode;
use serde_json::{Value, json};
use support::{Server, as_json, client, config};

/// What a small plan may take beyond its own compute time while a study
/// runs: CPU shared with the study, never a wait for it.
const SLACK: Duration = Duration::from_millis(50);

/// Twenty small plans: the three methods, without simulation or with a
/// short one, from different starts.
fn small_plans() -> Vec<Value> {
    (0..20)
        .map(|i| {
            let method = ["shaped", "conventional", "tracking"][i % 3];
            let simulate = if i % 4 == 0 {
                json!({"duration": 1.0, "dt": 0.01})
            } else {
                json!(false)
            };
            json!({
                "start": [0.2 - 0.01 * i as f64, 0.4],
                "goal": [-0.2, 0.2],
                "method": method,
                "simulate": simulate,
            })
        })
        .collect()
}

/// A study that keeps both study workers busy for seconds.
fn study() -> Value {
    json!({"start": [0.2, 0.4], "goal": [-0.2, 0.2],
           "robustness": {"samples": 1500, "seed": 1}})
}

/// Wall time of one `POST /v1/plan`, which must answer 200.
async fn timed_plan(server: &Server, body: &Value) -> Duration {
    let t0 = Instant::now();
    let r = client()
        .post(server.url("/v1/plan"))
        .json(body)
        .send()
        .await
        .unwrap();
    let status = r.status();
    let text = r.text().await.unwrap();
    let took = t0.elapsed();
    assert_eq!(status, StatusCode::OK, "{text}");
    took
}

async fn readyz(server: &Server) -> (StatusCode, Value) {
    let r = client().get(server.url("/readyz")).send().await.unwrap();
    (r.status(), r.json().await.unwrap())
}

/// The median of three runs of `body` alone.
async fn alone(server: &Server, body: &Value) -> Duration {
    let mut runs = Vec::new();
    for _ in 0..3 {
        runs.push(timed_plan(server, body).await);
    }
    runs.sort();
    runs[1]
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn small_plans_do_not_queue_behind_a_study_and_readyz_reports_the_lanes() {
    let server = Server::start(config(2, 0)).await;
    let plans = small_plans();
    let mut own = Vec::new();
    for body in &plans {
        own.push(alone(&server, body).await);
    }

    // The study takes every worker of its lane.
    let url = server.url("/v1/robustness");
    let running = tokio::spawn(async move {
        let r = client().post(url).json(&study()).send().await.unwrap();
        (r.status(), r.text().await.unwrap())
    });
    let study_lane = server.state.lane(Lane::Study).clone();
    wait_until(|| study_lane.stats().busy == 2).await;

    // Ready: a small plan would be admitted; both lanes are reported.
    let (status, ready) = readyz(&server).await;
    assert_eq!(status, StatusCode::OK, "{ready}");
    assert_eq!(ready["status"], "ready");
    assert_eq!(ready["lanes"]["study"]["busy"], 2, "{ready}");
    assert_eq!(ready["lanes"]["small"]["busy"], 0, "{ready}");
    assert_eq!(ready["lanes"], as_json(&server.state.lanes().stats()));
    // A second study finds its lane full: refused at once, not queued.
    let r = client()
        .post(server.url("/v1/robustness"))
        .json(&study())
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), StatusCode::SERVICE_UNAVAILABLE);
    assert_eq!(r.headers()["retry-after"], "1");

    let mut late = Vec::new();
    for (i, body) in plans.iter().enumerate() {
        let took = timed_plan(&server, body).await;
        if took > own[i] + SLACK {
            late.push(format!("plan {i}: {took:?} against {:?} alone", own[i]));
        }
    }
    // The property is only shown if the study ran throughout.
    assert_eq!(
        study_lane.stats().busy,
        2,
        "the study ended before the small plans did: make it longer"
    );
    assert!(late.is_empty(), "small plans waited: {late:#?}");

    // Holding both small workers (queue 0) makes the server unready, and
    // says which lane is full.
    let small = server.state.lane(Lane::Small).clone();
    let (release, held) = occupy(&small, 2).await;
    let (status, ready) = readyz(&server).await;
    assert_eq!(status, StatusCode::SERVICE_UNAVAILABLE, "{ready}");
    assert_eq!(ready["status"], "saturated");
    assert_eq!(ready["lanes"]["small"]["busy"], 2, "{ready}");
    drop(release);
    for job in held {
        job.await.unwrap().unwrap();
    }

    let (status, body) = running.await.unwrap();
    assert_eq!(status, StatusCode::OK, "{body}");
    let (status, ready) = readyz(&server).await;
    assert_eq!(
        (status, &ready["status"]),
        (StatusCode::OK, &json!("ready"))
    );
    server.stop().await;
}
