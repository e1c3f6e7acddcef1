//! `POST /v1/robustness` and `musculoplan robustness` give the library's
//! answer, the same for the same seed; a study takes the whole pool.

// Only part of the shared server helpers is used here.
#[path = "support/cli.rs"]
mod cli;
#[allow(dead_code)]
mod support;

use cli::run;
use reqwest::StatusCode;
use serde_json::{Value, json};
use support::{Server, client, config};

fn body() -> Value {
    json!({"start": [0.2, 0.4], "goal": [-0.2, 0.2], "simulate": {"duration": 3.0, "dt": 0.01},
           "robustness": {"samples": 16, "seed": 99, "perturbation": {"attachment": 0.0005}}})
}

#[tokio::test]
async fn http_cli_and_library_agree_for_the_same_seed() {
    let server = Server::start(config(2, 8)).await;
    let post = || async {
        let r = client()
            .post(server.url("/v1/robustness"))
            .json(&body())
            .send()
            .await
            .unwrap();
        assert_eq!(r.status(), StatusCode::OK);
        r.json::<Value>().await.unwrap()
    };
    let (a, b) = (post().await, post().await);
    assert_eq!(a, b, "same seed, same answer");
    let request: musculoplan_api::PlanRequest = serde_json::from_value(body()).unwrap();
    let library = serde_json::to_value(musculoplan::robustness::study(&request).unwrap()).unwrap();
    assert_eq!(a, library);
    assert_eq!(a["samples"], 16);
    let shaped = &a["methods"]["shaped"];
    assert!(shaped["drift_per_mm"].as_f64().unwrap() > 0.0);
    assert!(shaped["final_error"]["p50"].as_f64().unwrap() > 0.0);

    // The CLI prints the same JSON.
    assert_eq!(run(&["robustness"], &body().to_string()), (0, a));

    // A bad study is a 422 naming the field; a plan refuses a study.
    let mut bad = body();
    bad["robustness"]["samples"] = json!(0);
    let r = client()
        .post(server.url("/v1/robustness"))
        .json(&bad)
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), StatusCode::UNPROCESSABLE_ENTITY);
    let e: Value = r.json().await.unwrap();
    assert_eq!(e["error"]["field"], "robustness.samples");
    let r = client()
        .post(server.url("/v1/plan"))
        .json(&body())
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), StatusCode::UNPROCESSABLE_ENTITY);
    let e: Value = r.json().await.unwrap();
    assert_eq!(e["error"]["field"], "robustness");
    server.stop().await;
}
