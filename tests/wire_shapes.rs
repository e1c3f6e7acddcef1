//! The wire's shapes over HTTP (docs/model.md §17, "Shapes and finite
//! answers"): a union given a value of no allowed form, or a struct given
//! as an array, is 422 `invalid_request` naming the field (malformed JSON
//! stays 400); a standard deviation small enough to make an answer
//! non-finite is refused naming it, and the answers at the accepted
//! extremes hold only finite numbers.

#[path = "support/post.rs"]
mod post;
// Only part of the shared server helpers is used here.
#[allow(dead_code)]
mod support;

use post::post_json;
use reqwest::StatusCode;
use serde_json::{Value, json};
use support::{Server, config};

/// `base` with the fields of `patch` set (replaced or added).
fn with(base: &Value, patch: Value) -> Value {
    let mut b = base.clone();
    for (k, v) in patch.as_object().unwrap() {
        b[k] = v.clone();
    }
    b
}

/// Posts `body` and returns the status and the error object.
async fn refusal(server: &Server, path: &str, body: &Value) -> (StatusCode, Value) {
    let r = post_json(server, path, &body.to_string()).await;
    let status = r.status();
    let body: Value = r.json().await.unwrap();
    (status, body["error"].clone())
}

/// Asserts `body` is refused as 422 `code` at `field`, with a message
/// containing every one of `words`.
async fn assert_refused(
    server: &Server,
    path: &str,
    body: &Value,
    code: &str,
    field: &str,
    words: &[&str],
) {
    let (status, e) = refusal(server, path, body).await;
    assert_eq!(status, StatusCode::UNPROCESSABLE_ENTITY, "{body}: {e}");
    assert_eq!(e["code"], code, "{body}: {e}");
    assert_eq!(e["field"], field, "{body}: {e}");
    let message = e["message"].as_str().unwrap();
    for w in words {
        assert!(message.contains(w), "{body}: {message:?} lacks {w:?}");
    }
}

fn plan() -> Value {
    json!({"start": [0.2, 0.4], "goal": [-0.2, 0.2], "simulate": false})
}

#[tokio::test]
async fn every_union_of_the_wrong_shape_is_422_at_its_field_listing_the_forms() {
    let server = Server::start(config(1, 4)).await;
    let sensitivity = ["absolute", "relative"];
    let terminal = ["\"shaped\"", "\"conventional\"", "six numbers"];
    let simulate = ["true, false, or an object", "duration"];
    let bound = ["a number of newtons", "an array of six"];
    // Every enum, given anything but its name, lists the names.
    let methods = ["one of `shaped`, `conventional`, `tracking`"];
    let elbows = ["one of `positive`, `negative`"];
    let integrators = ["one of `dp45`, `rk4`"];
    let cases: Vec<(Value, &str, &[&str])> = vec![
        (
            json!({"max_sensitivity": {}}),
            "max_sensitivity",
            &sensitivity,
        ),
        (
            json!({"max_sensitivity": 1.2}),
            "max_sensitivity",
            &sensitivity,
        ),
        (
            json!({"max_sensitivity": {"absolute": 0.03, "relative": 1}}),
            "max_sensitivity",
            &sensitivity,
        ),
        (
            json!({"max_sensitivity": "relative"}),
            "max_sensitivity",
            &sensitivity,
        ),
        (
            json!({"max_sensitivity": {"within": 1}}),
            "max_sensitivity",
            &sensitivity,
        ),
        (
            json!({"max_sensitivity": {"relative": "1.2"}}),
            "max_sensitivity.relative",
            &["f64"],
        ),
        (
            json!({"method": "tracking", "terminal": "fast"}),
            "terminal",
            &terminal,
        ),
        (
            json!({"method": "tracking", "terminal": {}}),
            "terminal",
            &terminal,
        ),
        (
            json!({"method": "tracking", "terminal": [1, 2]}),
            "terminal",
            &terminal,
        ),
        (json!({"simulate": 1}), "simulate", &simulate),
        (json!({"simulate": "yes"}), "simulate", &simulate),
        (
            json!({"simulate": [3.0, 0.01, "dp45"]}),
            "simulate",
            &simulate,
        ),
        (json!({"simulate": {"dt": "x"}}), "simulate.dt", &["f64"]),
        (json!({"method": {}}), "method", &methods),
        (json!({"method": 1}), "method", &methods),
        (
            json!({"method": {"shaped": null, "tracking": null}}),
            "method",
            &["exactly one field"],
        ),
        (json!({"arm": {"elbow": {}}}), "arm.elbow", &elbows),
        (
            json!({"simulate": {"integrator": ["rk4"]}}),
            "simulate.integrator",
            &integrators,
        ),
        (json!({"v_max": {}}), "v_max", &bound),
        (json!({"v_max": "500"}), "v_max", &bound),
        (json!({"v_max": [1, 2, 3]}), "v_max", &bound),
        (json!({"v_min": [1, 2, 3, 4, 5, 6, 7]}), "v_min", &bound),
        (json!({"v_min": [1, 2, "x", 4, 5, 6]}), "v_min[2]", &["f64"]),
    ];
    for (patch, field, words) in cases {
        let body = with(&plan(), patch);
        assert_refused(&server, "/v1/plan", &body, "invalid_request", field, words).await;
    }
    let experiment = json!({"count": 12, "v_min": 10.0, "v_max": 300.0});
    for field in ["v_min", "v_max"] {
        let body = with(&experiment, json!({field: {"all": 10}}));
        let path = "/v1/calibrate/experiment";
        assert_refused(&server, path, &body, "invalid_request", field, &bound).await;
    }
    // A measurement is one of two forms, its joints or its point.
    let pose = json!({"tension": [10, 10, 10, 10, 10, 10], "joints": [0.5, 1.0]});
    let mut measurements = vec![pose; 10];
    // Both forms at once, and the struct as an array.
    let both =
        json!({"tension": [10, 10, 10, 10, 10, 10], "joints": [0.5, 1.0], "point": [0.1, 0.3]});
    let array = json!([[10, 10, 10, 10, 10, 10], [0.5, 1.0]]);
    let forms: [&[&str]; 2] = [
        &["exactly one of `joints`", "`point`"],
        &["must be an object"],
    ];
    for (bad, words) in [both, array].into_iter().zip(forms) {
        measurements[3] = bad;
        let body = json!({"measurements": measurements, "noise": {"joints": 1e-3}});
        let (path, code) = ("/v1/calibrate", "invalid_request");
        assert_refused(&server, path, &body, code, "measurements[3]", words).await;
    }
    // Not JSON at all stays a syntax error.
    for body in [r#"{"max_sensitivity": {"#, r#"{"v_max": [1, 2,]}"#] {
        let r = post_json(&server, "/v1/plan", body).await;
        assert_eq!(r.status(), StatusCode::BAD_REQUEST, "{body}");
        let e: Value = r.json().await.unwrap();
        assert_eq!(e["error"]["code"], "invalid_json", "{body}");
    }
    server.stop().await;
}

#[tokio::test]
async fn every_struct_given_as_an_array_is_422_naming_it() {
    let server = Server::start(config(1, 4)).await;
    let link = json!([1.678, 0.315, 0.1575, 0.011, 1.0]);
    let end = |body: u8| json!({"body": body, "at": [0.0, 0.0]});
    let muscle = json!({"name": "m1", "origin": end(0), "insertion": end(1)});
    let muscles = |m: Value| json!({"arm": {"muscles": [m]}});
    let cases = [
        (json!({"arm": {"links": [link, link]}}), "arm.links[0]"),
        (json!({"arm": [null, null, null]}), "arm"),
        (json!({"plant": [null, null, null]}), "plant"),
        (muscles(json!(["m1", end(0), end(1)])), "arm.muscles[0]"),
        (
            muscles(with(&muscle, json!({"origin": [0, [0.0, 0.0]]}))),
            "arm.muscles[0].origin",
        ),
        (
            muscles(with(&muscle, json!({"insertion": [1, [0.0, 0.0]]}))),
            "arm.muscles[0].insertion",
        ),
        (json!({"potential": [[0, 1], [0, 1], [2, 2]]}), "potential"),
        (json!({"robustness": [16, 1]}), "robustness"),
    ];
    let words = ["must be an object"];
    for (patch, field) in cases {
        let body = with(&plan(), patch);
        assert_refused(&server, "/v1/plan", &body, "invalid_request", field, &words).await;
    }
    let study = with(&plan(), json!({"robustness": {"perturbation": [0.001]}}));
    let (path, field) = ("/v1/robustness", "robustness.perturbation");
    assert_refused(&server, path, &study, "invalid_request", field, &words).await;
    let batch = json!({"requests": [[null, [0.2, 0.4], [-0.2, 0.2]]]});
    let (path, field) = ("/v1/batch", "requests[0]");
    assert_refused(&server, path, &batch, "invalid_request", field, &words).await;
    let experiment = json!({"count": 12, "v_min": 10.0, "v_max": 300.0});
    for (patch, field) in [
        (json!({"region": [[-0.3, 0.2], [0.15, 0.45]]}), "region"),
        (json!({"noise": [0.001]}), "noise"),
        (json!({"arm": {"links": [link, link]}}), "arm.links[0]"),
    ] {
        let body = with(&experiment, patch);
        let path = "/v1/calibrate/experiment";
        assert_refused(&server, path, &body, "invalid_request", field, &words).await;
    }
    server.stop().await;
}

/// Every number under `value`, with its path; `null` is collected as NaN
/// so that an answer's non-finite number (which serde_json writes as
/// `null`) is caught where a number belongs.
fn numbers(value: &Value, path: &str, out: &mut Vec<(String, f64)>) {
    match value {
        Value::Number(n) => out.push((path.into(), n.as_f64().unwrap())),
        Value::Null => out.push((path.into(), f64::NAN)),
        Value::Array(a) => {
            for (i, v) in a.iter().enumerate() {
                numbers(v, &format!("{path}[{i}]"), out);
            }
        }
        Value::Object(o) => {
            for (k, v) in o {
                numbers(v, &format!("{path}.{k}"), out);
            }
        }
        Value::Bool(_) | Value::String(_) => {}
    }
}

/// Asserts the listed arrays of numbers in `body` are all finite.
fn assert_finite(body: &Value, fields: &[&str]) {
    for field in fields {
        let mut found = Vec::new();
        numbers(&body[field], field, &mut found);
        assert!(!found.is_empty(), "{field}: {body}");
        for (path, v) in found {
            assert!(v.is_finite(), "{path} = {v}");
        }
    }
}

#[tokio::test]
async fn a_prior_or_noise_sigma_too_small_is_refused_and_the_extremes_answer_finite_numbers() {
    let server = Server::start(config(2, 8)).await;
    let experiment =
        json!({"count": 12, "v_min": 10.0, "v_max": 300.0, "seed": 3, "candidates": 400});
    let path = "/v1/calibrate/experiment";
    for (patch, field) in [
        (json!({"prior_sigma": 5e-324}), "prior_sigma"),
        (json!({"prior_sigma": 1e-7}), "prior_sigma"),
        (json!({"noise": {"joints": 5e-324}}), "noise.joints"),
        (json!({"noise": {"point": 1e-9}}), "noise.point"),
    ] {
        let body = with(&experiment, patch);
        let words = ["must be in [1e-"];
        assert_refused(&server, path, &body, "out_of_range", field, &words).await;
    }
    // At the least prior σ with the most noise, and the most prior σ with
    // the least noise: every σ a number.
    for patch in [
        json!({"prior_sigma": 1e-6, "noise": {"joints": 0.1}}),
        json!({"prior_sigma": 0.1, "noise": {"joints": 1e-7}}),
    ] {
        let body = with(&experiment, patch.clone());
        let r = post_json(&server, path, &body.to_string()).await;
        assert_eq!(r.status(), StatusCode::OK, "{patch}");
        let design: Value = r.json().await.unwrap();
        assert_finite(&design, &["predicted_std", "tensions", "rest_poses"]);
        let measurements: Vec<Value> = design["tensions"]
            .as_array()
            .unwrap()
            .iter()
            .zip(design["rest_poses"].as_array().unwrap())
            .map(|(v, pose)| json!({"tension": v, "joints": pose["joints"]}))
            .collect();
        let calibration = json!({
            "measurements": measurements,
            "noise": patch["noise"],
            "prior_sigma": patch["prior_sigma"],
        });
        let r = post_json(&server, "/v1/calibrate", &calibration.to_string()).await;
        assert_eq!(r.status(), StatusCode::OK, "{patch}");
        let fit: Value = r.json().await.unwrap();
        assert_finite(&fit, &["std", "arm", "observability"]);
        let too_small = with(&calibration, json!({"prior_sigma": 5e-324}));
        let words = ["must be in [1e-6, 0.1] m"];
        let (path, code) = ("/v1/calibrate", "out_of_range");
        assert_refused(&server, path, &too_small, code, "prior_sigma", &words).await;
    }
    server.stop().await;
}
