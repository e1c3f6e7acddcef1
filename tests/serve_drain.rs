//! The drain a load balancer sees, on the real binary: SIGTERM during a
//! study → for the grace period the listener still accepts, `/readyz`
//! answers 503 `draining` and new work 503 with `Retry-After` and the error
//! object; the study answers 200; the process exits 0.

mod bridge_common;

use std::process::Stdio;
use std::time::{Duration, Instant};

use bridge_common::free_port;
use serde_json::{Value, json};

/// The grace period given to the server.
const GRACE: Duration = Duration::from_millis(3000);

const SECS: Duration = Duration::from_secs(60);

fn client() -> reqwest::Client {
    reqwest::Client::builder()
        .no_proxy()
        .timeout(SECS)
        .build()
        .unwrap()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn sigterm_during_a_study_drains_then_exits_0() {
    let port = free_port();
    let base = format!("http://127.0.0.1:{port}");
    let mut server = tokio::process::Command::new(env!("CARGO_BIN_EXE_musculoplan"))
        .args(["serve", "--listen", &format!("127.0.0.1:{port}")])
        .args(["--drain-grace-ms", &GRACE.as_millis().to_string()])
        .args(["--workers", "1", "--study-workers", "2"])
        .env_remove("MUSCULOPLAN_BRIDGE_TOKEN")
        .env_remove("MUSCULOPLAN_BRIDGE_CREDENTIALS")
        .env("RUST_LOG", "warn")
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .kill_on_drop(true)
        .spawn()
        .unwrap();
    let deadline = Instant::now() + SECS;
    while client()
        .get(format!("{base}/healthz"))
        .send()
        .await
        .is_err()
    {
        assert!(Instant::now() < deadline, "server did not start");
        tokio::time::sleep(Duration::from_millis(50)).await;
    }

    // A study of a few seconds; wait until it computes.
    let url = format!("{base}/v1/robustness");
    let study = tokio::spawn(async move {
        let body = json!({"start": [0.2, 0.4], "goal": [-0.2, 0.2],
                          "robustness": {"samples": 600, "seed": 1}});
        let r = client().post(url).json(&body).send().await.unwrap();
        (r.status(), r.json::<Value>().await.unwrap())
    });
    loop {
        let ready: Value = client()
            .get(format!("{base}/readyz"))
            .send()
            .await
            .unwrap()
            .json()
            .await
            .unwrap();
        if ready["lanes"]["study"]["busy"] == 2 {
            break;
        }
        assert!(
            Instant::now() < deadline,
            "the study never started: {ready}"
        );
        tokio::time::sleep(Duration::from_millis(10)).await;
    }

    let signalled = Instant::now();
    let pid = server.id().unwrap().to_string();
    assert!(
        std::process::Command::new("kill")
            .args(["-TERM", &pid])
            .status()
            .unwrap()
            .success()
    );
    // Within the grace: still accepting, unready, refusing new work.
    let ready = loop {
        let r = client().get(format!("{base}/readyz")).send().await.unwrap();
        let (status, body) = (r.status(), r.json::<Value>().await.unwrap());
        if body["status"] == "draining" {
            assert_eq!(status, reqwest::StatusCode::SERVICE_UNAVAILABLE);
            break body;
        }
        assert!(signalled.elapsed() < GRACE, "not draining: {body}");
        tokio::time::sleep(Duration::from_millis(10)).await;
    };
    assert!(ready["lanes"]["small"].is_object(), "{ready}");
    let r = client()
        .post(format!("{base}/v1/plan"))
        .json(&json!({"start": [0.2, 0.4], "goal": [-0.2, 0.2], "simulate": false}))
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), reqwest::StatusCode::SERVICE_UNAVAILABLE);
    assert_eq!(r.headers()["retry-after"], "1");
    let e: Value = r.json().await.unwrap();
    assert_eq!(e["error"]["code"], "overloaded", "{e}");
    assert!(
        signalled.elapsed() < GRACE,
        "the checks outlasted the grace period: lengthen GRACE"
    );

    let (status, report) = study.await.unwrap();
    assert_eq!(status, reqwest::StatusCode::OK, "{report}");
    assert_eq!(report["samples"], 600);
    let exit = tokio::time::timeout(SECS, server.wait())
        .await
        .expect("server exits after the drain")
        .unwrap();
    assert!(exit.success(), "{exit:?}");
    // It drained for the whole grace before closing the listener.
    assert!(signalled.elapsed() >= GRACE, "{:?}", signalled.elapsed());
}
