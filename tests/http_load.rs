//! Concurrency, back-pressure and shutdown over real HTTP: 64 concurrent
//! plans, 503 when the pool and queue are full, 504 past the compute limit,
//! and a graceful shutdown that lets an in-flight request finish.
//!
//! Saturation is made deterministic by occupying the server's own pool
//! with a job that blocks until the test releases it; no assertion depends
//! on how fast this machine is.

#[path = "support/compare.rs"]
mod compare;
mod support;

use std::sync::mpsc;
use std::time::Duration;

use compare::{assert_same, without_timing};
use musculoplan::http::{Config, Pool, PoolError};
use musculoplan::planner;
use musculoplan_api::{GridSpec, Method, PlanRequest, Simulate};
use reqwest::StatusCode;
use serde_json::Value;
use support::{Server, as_json, client, config};
use tokio::task::JoinHandle;

/// Hold `n` workers of `pool` until the returned sender is dropped.
async fn occupy(
    pool: &Pool,
    n: usize,
) -> (mpsc::Sender<()>, Vec<JoinHandle<Result<(), PoolError>>>) {
    let (tx, rx) = mpsc::channel::<()>();
    let rx = std::sync::Arc::new(std::sync::Mutex::new(rx));
    let before = pool.stats().busy;
    let jobs = (0..n)
        .map(|_| {
            let (pool, rx) = (pool.clone(), rx.clone());
            tokio::spawn(async move {
                pool.run(1, move |_| {
                    // Each job waits for its own release message (or the sender's drop).
                    let _ = rx.lock().map(|r| r.recv());
                })
                .await
            })
        })
        .collect();
    wait_until(|| pool.stats().busy == before + n).await;
    (tx, jobs)
}

async fn wait_until(mut cond: impl FnMut() -> bool) {
    while !cond() {
        tokio::time::sleep(Duration::from_millis(2)).await;
    }
}

fn plan_request(goal: [f64; 2]) -> PlanRequest {
    let mut r = PlanRequest::new([-0.2, 0.3], goal);
    r.method = Method::Conventional;
    r.simulate = Some(Simulate::Enabled(false));
    r
}

async fn post(server: &Server, path: &str, body: &Value) -> reqwest::Response {
    client()
        .post(server.url(path))
        .json(body)
        .send()
        .await
        .unwrap()
}

async fn assert_overloaded(r: reqwest::Response) {
    assert_eq!(r.status(), StatusCode::SERVICE_UNAVAILABLE);
    assert_eq!(r.headers()["retry-after"], "1");
    let body: Value = r.json().await.unwrap();
    assert_eq!(body["error"]["code"], "overloaded", "{body}");
}

#[tokio::test]
async fn sixty_four_concurrent_plans_all_succeed_and_are_correct() {
    let server = Server::start(config(2, 64)).await;
    // 64 different goals on circles around Table 3's start.
    let reqs: Vec<PlanRequest> = (0..64)
        .map(|i| {
            let a = i as f64 * std::f64::consts::TAU / 16.0;
            let r = 0.05 + 0.025 * (i / 16) as f64;
            plan_request([-0.2 + r * a.cos(), 0.3 + r * a.sin()])
        })
        .collect();
    let answers = futures_util::future::join_all(reqs.iter().map(|req| {
        let body = as_json(req);
        let server = &server;
        async move {
            let r = post(server, "/v1/plan", &body).await;
            (r.status(), r.json::<Value>().await.unwrap())
        }
    }))
    .await;
    for (i, ((status, body), req)) in answers.into_iter().zip(&reqs).enumerate() {
        assert_eq!(status, StatusCode::OK, "request {i}: {body}");
        let want = without_timing(as_json(&planner::plan(req).unwrap()));
        assert_same(&without_timing(body), &want, &format!("request {i}"));
    }
    server.stop().await;
}

#[tokio::test]
async fn a_full_pool_answers_503_with_retry_after_then_recovers() {
    let server = Server::start(config(1, 0)).await;
    let body = as_json(&plan_request([-0.1, 0.35]));
    let (release, jobs) = occupy(server.state.pool(), 1).await;

    assert_overloaded(post(&server, "/v1/plan", &body).await).await;
    assert_overloaded(post(&server, "/v1/potential", &body).await).await;
    let r = client().get(server.url("/readyz")).send().await.unwrap();
    assert_eq!(r.status(), StatusCode::SERVICE_UNAVAILABLE);
    assert_eq!(r.json::<Value>().await.unwrap()["status"], "saturated");
    // Cheap routes do not need the pool.
    let r = client()
        .get(server.url("/v1/defaults"))
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), StatusCode::OK);
    let metrics = client()
        .get(server.url("/metrics"))
        .send()
        .await
        .unwrap()
        .text()
        .await
        .unwrap();
    assert!(
        metrics.contains("musculoplan_pool_rejections_total"),
        "{metrics}"
    );

    drop(release);
    for j in jobs {
        j.await.unwrap().unwrap();
    }
    let r = post(&server, "/v1/plan", &body).await;
    assert_eq!(r.status(), StatusCode::OK);
    server.stop().await;
}

#[tokio::test]
async fn concurrent_slow_requests_on_a_tiny_pool_get_503_not_a_queue() {
    let server = Server::start(config(1, 0)).await;
    let mut req = plan_request([-0.2, 0.2]);
    req.start = [0.2, 0.4];
    // A dense grid keeps the single worker busy far longer than it takes
    // the other requests to arrive.
    req.potential = Some(GridSpec {
        x: [-0.55, 0.55],
        y: [-0.1, 0.55],
        resolution: [300, 200],
    });
    let body = as_json(&req);
    let answers = futures_util::future::join_all((0..6).map(|_| async {
        let r = post(&server, "/v1/potential", &body).await;
        let status = r.status();
        let retry = r.headers().get("retry-after").cloned();
        (status, retry, r.json::<Value>().await.unwrap())
    }))
    .await;
    let want = as_json(&planner::potential(&req).unwrap());
    let (mut ok, mut refused) = (0, 0);
    for (status, retry, body) in answers {
        match status {
            StatusCode::OK => {
                ok += 1;
                assert_same(&body, &want, "grid");
            }
            StatusCode::SERVICE_UNAVAILABLE => {
                refused += 1;
                assert_eq!(retry.unwrap(), "1");
                assert_eq!(body["error"]["code"], "overloaded");
            }
            s => panic!("unexpected {s}: {body}"),
        }
    }
    assert!(ok >= 1 && refused >= 1, "ok {ok}, refused {refused}");
    server.stop().await;
}

#[tokio::test]
async fn the_compute_limit_answers_504() {
    // Queued behind a held worker, the request cannot finish within 50 ms.
    let server = Server::start(Config {
        compute_timeout: Duration::from_millis(50),
        ..config(1, 1)
    })
    .await;
    let (release, jobs) = occupy(server.state.pool(), 1).await;
    let r = post(&server, "/v1/plan", &as_json(&plan_request([-0.1, 0.35]))).await;
    assert_eq!(r.status(), StatusCode::GATEWAY_TIMEOUT);
    let body: Value = r.json().await.unwrap();
    assert_eq!(body["error"]["code"], "timeout");
    assert!(
        body["error"]["message"].as_str().unwrap().contains("50 ms"),
        "{body}"
    );
    drop(release);
    for j in jobs {
        // The occupying jobs exceeded the limit too, but ran to completion.
        assert_eq!(j.await.unwrap(), Err(PoolError::Timeout { limit_ms: 50 }));
    }
    server.stop().await;

    // A genuinely slow computation: a 4·10⁴-cell grid cannot take under 1 ms.
    let server = Server::start(Config {
        compute_timeout: Duration::from_millis(1),
        ..config(1, 1)
    })
    .await;
    let mut req = plan_request([-0.2, 0.2]);
    req.potential = Some(GridSpec {
        x: [-0.55, 0.55],
        y: [-0.1, 0.55],
        resolution: [200, 200],
    });
    let r = post(&server, "/v1/potential", &as_json(&req)).await;
    assert_eq!(r.status(), StatusCode::GATEWAY_TIMEOUT);
    assert_eq!(r.json::<Value>().await.unwrap()["error"]["code"], "timeout");
    server.stop().await;
}

#[tokio::test]
async fn graceful_shutdown_completes_the_in_flight_request() {
    let server = Server::start(config(1, 1)).await;
    let pool = server.state.pool().clone();
    let (release, jobs) = occupy(&pool, 1).await;
    let req = plan_request([-0.1, 0.35]);
    let url = server.url("/v1/plan");
    let body = as_json(&req);
    let in_flight = tokio::spawn(async move {
        let r = client().post(url).json(&body).send().await.unwrap();
        (r.status(), r.json::<Value>().await.unwrap())
    });
    // The request has reached the server: it waits in the queue.
    wait_until(|| pool.stats().queued == 1).await;

    let base = server.base.clone();
    let state = server.state.clone();
    let stopped = tokio::spawn(server.stop());
    wait_until(|| state.is_draining()).await;
    // New connections are no longer accepted once draining...
    wait_until_refused(&base).await;
    // ...but the queued request is still answered, correctly.
    drop(release);
    for j in jobs {
        j.await.unwrap().unwrap();
    }
    let (status, got) = in_flight.await.unwrap();
    assert_eq!(status, StatusCode::OK, "{got}");
    assert_same(
        &without_timing(got),
        &without_timing(as_json(&planner::plan(&req).unwrap())),
        "in-flight plan",
    );
    stopped.await.unwrap();
}

/// Waits until a fresh connection to the server fails.
async fn wait_until_refused(base: &str) {
    let addr = base.trim_start_matches("http://").to_owned();
    while tokio::net::TcpStream::connect(&addr).await.is_ok() {
        tokio::time::sleep(Duration::from_millis(2)).await;
    }
}
