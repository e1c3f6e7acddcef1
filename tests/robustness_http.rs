//! `POST /v1/robustness` (through the typed client) and `musculoplan
//! robustness` give the library's answer, the same for the same seed; a
//! study takes the whole pool.

// Only part of the shared server helpers is used here.
#[path = "support/cli.rs"]
mod cli;
#[allow(dead_code)]
mod support;

use cli::run;
use musculoplan_api::PlanRequest;
use reqwest::StatusCode;
use serde_json::{Value, json};
use support::{Server, as_json, config};

fn body() -> Value {
    json!({"start": [0.2, 0.4], "goal": [-0.2, 0.2], "simulate": {"duration": 3.0, "dt": 0.01},
           "robustness": {"samples": 16, "seed": 99, "perturbation": {"attachment": 0.0005}}})
}

fn request() -> PlanRequest {
    serde_json::from_value(body()).unwrap()
}

#[tokio::test]
async fn http_cli_and_library_agree_for_the_same_seed() {
    let server = Server::start(config(2, 8)).await;
    let api = server.api();
    let a = api.robustness(&request()).await.unwrap();
    let b = api.robustness(&request()).await.unwrap();
    assert_eq!(a, b, "same seed, same answer");
    let library = musculoplan::robustness::study(&request()).unwrap();
    assert_eq!(as_json(&a), as_json(&library));
    assert_eq!(a.samples, 16);
    let shaped = a.methods.shaped.as_ref().unwrap();
    assert!(shaped.drift_per_mm.unwrap() > 0.0);
    assert!(shaped.final_error.unwrap().p50 > 0.0);

    // The CLI prints the same JSON.
    assert_eq!(run(&["robustness"], &body().to_string()), (0, as_json(&a)));

    // A bad study is a 422 naming the field; a plan refuses a study.
    let mut bad = request();
    bad.robustness.as_mut().unwrap().samples = 0;
    let e = api.robustness(&bad).await.unwrap_err();
    assert_eq!(e.status(), Some(StatusCode::UNPROCESSABLE_ENTITY));
    assert_eq!(e.field(), Some("robustness.samples"));
    let e = api.plan(&request()).await.unwrap_err();
    assert_eq!(e.status(), Some(StatusCode::UNPROCESSABLE_ENTITY));
    assert_eq!(e.field(), Some("robustness"));
    server.stop().await;
}
