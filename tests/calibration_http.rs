//! `POST /v1/calibrate/experiment` and `POST /v1/calibrate` (through the
//! typed client) give the library's answer, so do `musculoplan calibrate-experiment` and
//! `musculoplan calibrate`; the fitted arm is ready to plan with; every bad
//! input is a 4xx naming its field.

#[path = "support/cli.rs"]
mod cli;
#[path = "support/post.rs"]
mod post;
// Only part of the shared server helpers is used here.
#[allow(dead_code)]
mod support;

use cli::run;
use musculoplan_api::calibration::{CalibrateRequest, ExperimentRequest, FitStatus};
use musculoplan_api::{PlanRequest, Simulate};
use post::post_json;
use reqwest::StatusCode;
use serde_json::{Value, json};
use support::{Server, as_json, config};

fn experiment() -> Value {
    json!({"count": 12, "v_min": 10.0, "v_max": 300.0, "seed": 3, "candidates": 400})
}

/// A calibration from the experiment's answer: its tensions at their
/// predicted rest poses (exact rest poses of the default arm), half of them
/// given as end points.
fn calibration(design: &Value) -> Value {
    let measurements: Vec<Value> = design["tensions"]
        .as_array()
        .unwrap()
        .iter()
        .zip(design["rest_poses"].as_array().unwrap())
        .enumerate()
        .map(|(i, (v, pose))| {
            if i % 2 == 0 {
                json!({"tension": v, "joints": pose["joints"]})
            } else {
                json!({"tension": v, "point": pose["point"]})
            }
        })
        .collect();
    json!({"measurements": measurements, "noise": {"joints": 1e-3, "point": 3e-4}})
}

fn experiment_request() -> ExperimentRequest {
    serde_json::from_value(experiment()).unwrap()
}

#[tokio::test]
async fn http_cli_and_library_agree_and_the_fitted_arm_plans() {
    let server = Server::start(config(2, 8)).await;
    let api = server.api();
    let request = experiment_request();
    let design = api.calibrate_experiment(&request).await.unwrap();
    assert_eq!(design.tensions.len(), 12);
    assert_eq!(design.predicted_std.len(), 6);
    let library = musculoplan::calibration::design_experiment(&request).unwrap();
    assert_eq!(as_json(&design), as_json(&library));
    assert_eq!(
        run(&["calibrate-experiment"], &experiment().to_string()),
        (0, as_json(&design))
    );

    let body = calibration(&as_json(&design));
    let request: CalibrateRequest = serde_json::from_value(body.clone()).unwrap();
    let fit = api.calibrate(&request).await.unwrap();
    assert_eq!(
        as_json(&fit),
        as_json(&musculoplan::calibration::calibrate(&request).unwrap())
    );
    assert_eq!(run(&["calibrate"], &body.to_string()), (0, as_json(&fit)));
    assert_eq!(fit.status, FitStatus::Converged);
    assert!(fit.rejected.is_empty(), "{:?}", fit.rejected);
    assert_eq!(fit.residuals.len(), 12);
    assert_eq!(fit.observability.singular_values.len(), 24);
    // Exact rest poses of the default arm: the fit is the default arm.
    let defaults = api.defaults().await.unwrap();
    let fitted = fit.arm.muscles.as_ref().unwrap();
    for (got, want) in fitted.iter().zip(defaults.muscles.as_ref().unwrap()) {
        for (end, g, w) in [
            ("origin", got.origin.at, want.origin.at),
            ("insertion", got.insertion.at, want.insertion.at),
        ] {
            for c in 0..2 {
                assert!((g[c] - w[c]).abs() < 1e-9, "{end}: {} vs {}", g[c], w[c]);
            }
        }
    }
    // The fitted arm is a plan's `arm` as it stands.
    let mut plan = PlanRequest::new([0.2, 0.4], [-0.2, 0.2]);
    plan.arm = Some(fit.arm);
    plan.simulate = Some(Simulate::Enabled(false));
    assert!(api.plan(&plan).await.unwrap().stability.stable);
    server.stop().await;
}

#[tokio::test]
async fn bad_inputs_are_refused_naming_the_field() {
    let server = Server::start(config(1, 4)).await;
    let api = server.api();
    let design = api.calibrate_experiment(&experiment_request()).await;
    let good = calibration(&as_json(&design.unwrap()));
    let patched = |f: &dyn Fn(&mut Value)| {
        let mut b = good.clone();
        f(&mut b);
        b.to_string()
    };
    let unstable = {
        // The paper's shaped tension at Table 3's E with no stiffness floor:
        // its goal is a saddle of the potential, no stable rest pose.
        let mut request = PlanRequest::new([-0.2, 0.3], [-0.306, 0.194]);
        request.arrival_time = 1.4;
        request.min_stiffness = None;
        request.simulate = Some(Simulate::Enabled(false));
        let plan = api.plan(&request).await.unwrap();
        json!({"tension": plan.tension, "joints": plan.goal_joint})
    };
    let calibrate_cases: Vec<(String, StatusCode, &str, &str)> = vec![
        (
            patched(&|b| b["measurements"].as_array_mut().unwrap().truncate(9)),
            StatusCode::UNPROCESSABLE_ENTITY,
            "out_of_range",
            "measurements",
        ),
        (
            patched(&|b| {
                let m = b["measurements"].as_array_mut().unwrap();
                m.truncate(10);
                m[4] = unstable.clone();
            }),
            StatusCode::UNPROCESSABLE_ENTITY,
            "out_of_range",
            "measurements",
        ),
        (
            patched(&|b| b["measurements"][1]["tension"][2] = json!(-5.0)),
            StatusCode::UNPROCESSABLE_ENTITY,
            "out_of_range",
            "measurements[1].tension",
        ),
        (
            patched(&|b| b["measurements"][1]["tension"][2] = json!(2e6)),
            StatusCode::UNPROCESSABLE_ENTITY,
            "out_of_range",
            "measurements[1].tension",
        ),
        (
            // JSON has no NaN: a number beyond f64 is refused as non-finite
            // at its path.
            patched(&|b| b["measurements"][0]["tension"][5] = json!(12345.678)).replacen(
                "12345.678",
                "1e999",
                1,
            ),
            StatusCode::UNPROCESSABLE_ENTITY,
            "not_finite",
            "measurements[0].tension[5]",
        ),
        (
            patched(&|b| b["measurements"][1]["point"] = json!([0.9, 0.2])),
            StatusCode::UNPROCESSABLE_ENTITY,
            "unreachable",
            "measurements[1].point",
        ),
        (
            patched(&|b| b["measurements"][0]["point"] = json!([0.1, 0.2])),
            StatusCode::UNPROCESSABLE_ENTITY,
            "invalid_request",
            "measurements[0]",
        ),
        (
            patched(&|b| b["prior_sigma"] = json!(0.0)),
            StatusCode::UNPROCESSABLE_ENTITY,
            "out_of_range",
            "prior_sigma",
        ),
        (
            patched(&|b| b["prior_sigma"] = json!(-0.001)),
            StatusCode::UNPROCESSABLE_ENTITY,
            "out_of_range",
            "prior_sigma",
        ),
        (
            patched(&|b| b["noise"] = json!({"joints": 1e-3})),
            StatusCode::UNPROCESSABLE_ENTITY,
            "invalid_request",
            "noise.point",
        ),
        (
            patched(&|b| b["fit"] = json!({"links": true})),
            StatusCode::UNPROCESSABLE_ENTITY,
            "invalid_request",
            "fit.links",
        ),
        (
            patched(&|b| b["measurement"] = json!([])),
            StatusCode::UNPROCESSABLE_ENTITY,
            "invalid_request",
            "measurement",
        ),
        (
            patched(&|b| b["measurements"][3]["tension"] = json!([1, 2, 3])),
            StatusCode::UNPROCESSABLE_ENTITY,
            "invalid_request",
            "measurements[3].tension",
        ),
    ];
    let with = |patch: Value| {
        let mut b = experiment();
        for (k, v) in patch.as_object().unwrap() {
            b[k] = v.clone();
        }
        b.to_string()
    };
    let experiment_cases: Vec<(String, StatusCode, &str, &str)> = vec![
        (
            with(json!({"count": 9})),
            StatusCode::UNPROCESSABLE_ENTITY,
            "out_of_range",
            "count",
        ),
        (
            with(json!({"count": 201})),
            StatusCode::UNPROCESSABLE_ENTITY,
            "out_of_range",
            "count",
        ),
        (
            with(json!({"candidates": 20001})),
            StatusCode::UNPROCESSABLE_ENTITY,
            "out_of_range",
            "candidates",
        ),
        (
            with(json!({"v_min": -1.0})),
            StatusCode::UNPROCESSABLE_ENTITY,
            "out_of_range",
            "v_min",
        ),
        (
            with(json!({"region": {"x": [0.8, 0.9], "y": [0.8, 0.9]}})),
            StatusCode::UNPROCESSABLE_ENTITY,
            "infeasible",
            "region",
        ),
        (
            with(json!({"prior_sigma": 0.0})),
            StatusCode::UNPROCESSABLE_ENTITY,
            "out_of_range",
            "prior_sigma",
        ),
        (
            with(json!({"noise": {"joints": 1e-3, "point": 1e-3}})),
            StatusCode::UNPROCESSABLE_ENTITY,
            "invalid_request",
            "noise",
        ),
    ];
    for (path, cases) in [
        ("/v1/calibrate", calibrate_cases),
        ("/v1/calibrate/experiment", experiment_cases),
    ] {
        for (body, status, code, field) in cases {
            let r = post_json(&server, path, &body).await;
            assert_eq!(r.status(), status, "{path} {body}");
            let e: Value = r.json().await.unwrap();
            assert_eq!(e["error"]["code"], code, "{path} {e}");
            assert_eq!(e["error"]["field"], field, "{path} {e}");
        }
    }
    // A missing `v_max` is named like any missing field.
    let r = post_json(
        &server,
        "/v1/calibrate/experiment",
        r#"{"count": 12, "v_min": 0}"#,
    )
    .await;
    let e: Value = r.json().await.unwrap();
    assert_eq!(e["error"]["field"], "v_max", "{e}");
    // The CLI speaks the same errors, with exit status 2.
    let mut bad = experiment();
    bad["count"] = json!(0);
    let (code, e) = run(&["calibrate-experiment"], &bad.to_string());
    assert_eq!((code, &e["error"]["field"]), (2, &json!("count")));
    server.stop().await;
}
