//! `POST /v1/calibrations` on a simulated rig, through a real server and a
//! real `musculoplan bridge` process: refusals before anything moves (each
//! naming its field), the rig held against other executions for the whole
//! run, a stop that releases the current pose and ends `stopped`, and an
//! e-stop that aborts the run. The full run and its fit are in
//! `bridge_sim_arm.rs`.

mod bridge_common;

use std::time::Duration;

use bridge_common::{Api, Server, TOKEN};
use musculoplan::bridge::server::credentials::SHARED_ID;
use musculoplan_api::calibration_run::CalibrationState;
use serde_json::{Value, json};

/// Ten tensions whose rest poses on the default arm are stable (the first
/// ten of `POST /v1/calibrate/experiment`'s design for seed 1, rounded).
fn tensions() -> Value {
    json!([
        [139.6, 215.0, 107.6, 199.9, 67.7, 42.0],
        [190.0, 98.5, 180.4, 137.3, 19.7, 45.7],
        [48.6, 177.3, 107.6, 268.3, 76.0, 18.1],
        [47.1, 23.9, 84.9, 42.8, 170.6, 191.9],
        [16.5, 48.1, 152.8, 177.1, 16.9, 12.2],
        [266.9, 11.7, 143.7, 296.3, 128.8, 219.3],
        [14.8, 243.5, 286.6, 231.7, 111.6, 21.8],
        [155.3, 46.9, 226.8, 174.2, 11.9, 55.5],
        [117.2, 107.7, 107.4, 136.3, 26.1, 24.5],
        [47.0, 215.1, 189.0, 276.1, 82.6, 62.7]
    ])
}

fn error_of(body: &Value) -> (&str, &str) {
    (
        body["error"]["code"].as_str().unwrap_or_default(),
        body["error"]["field"].as_str().unwrap_or_default(),
    )
}

/// Polls the run until `done` holds for its status.
async fn wait_for(api: &Api, id: u64, within: Duration, done: impl Fn(&Value) -> bool) -> Value {
    let deadline = tokio::time::Instant::now() + within;
    loop {
        let (code, c) = api.get(&format!("/v1/calibrations/{id}")).await;
        assert_eq!(code, 200, "{c}");
        if done(&c) {
            return c;
        }
        assert!(
            tokio::time::Instant::now() < deadline,
            "calibration {id} is still {c}"
        );
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn bad_runs_are_refused_before_the_rig_moves() {
    let _serial = bridge_common::serial().await;
    let server = Server::start(Some(TOKEN)).await;
    let api = server.api();
    let run = |extra: Value| {
        let mut body = json!({"rig": "sim-1", "tensions": tensions()});
        for (k, v) in extra.as_object().unwrap() {
            if v.is_null() {
                body.as_object_mut().unwrap().remove(k);
            } else {
                body[k] = v.clone();
            }
        }
        body
    };
    // No rig connected yet.
    let (code, body) = api.post("/v1/calibrations", Some(run(json!({})))).await;
    assert_eq!(
        (code, error_of(&body)),
        (409, ("rig_not_connected", "rig")),
        "{body}"
    );
    let (code, body) = api.get("/v1/calibrations/77").await;
    assert_eq!((code, error_of(&body).0), (404, "not_found"), "{body}");
    let (code, _) = api
        .with_token(None)
        .post("/v1/calibrations", Some(run(json!({}))))
        .await;
    assert_eq!(code, 401);

    let bridge = server.sim_rig().await;
    let mut high = tensions();
    high[4][2] = json!(5000.0); // above the sim rig's 1000 N
    let few: Vec<Value> = tensions().as_array().unwrap()[..5].to_vec();
    let cases = [
        (json!({"tensions": few}), "out_of_range", "tensions"),
        (json!({"tensions": high}), "out_of_range", "tensions[4]"),
        (
            json!({"experiment": {"count": 10, "v_min": 10, "v_max": 300}}),
            "invalid_request",
            "tensions",
        ),
        (
            json!({"tensions": null, "experiment": {"count": 5, "v_min": 10, "v_max": 300}}),
            "out_of_range",
            "experiment.count",
        ),
        (json!({"settle": 0}), "out_of_range", "settle"),
        (
            json!({"samples_per_pose": 0}),
            "out_of_range",
            "samples_per_pose",
        ),
        (
            json!({"noise": {"joints": 0.001, "point": 0.001}}),
            "invalid_request",
            "noise",
        ),
        (json!({"prior_sigma": -1}), "out_of_range", "prior_sigma"),
        (
            json!({"fit": {"links": true}}),
            "invalid_request",
            "fit.links",
        ),
        // The rig's 1000 ms watchdog needs at least 2 frames per second.
        (json!({"rate_hz": 1.5}), "out_of_range", "rate_hz"),
    ];
    for (extra, code, field) in cases {
        let (status, body) = api.post("/v1/calibrations", Some(run(extra.clone()))).await;
        assert_eq!(
            (status, error_of(&body)),
            (422, (code, field)),
            "{extra}: {body}"
        );
    }
    // Nothing was journalled and the rig never moved.
    let (_, listed) = api.get("/v1/calibrations").await;
    assert_eq!(listed["calibrations"], json!([]));
    let (_, executions) = api.get("/v1/executions").await;
    assert_eq!(executions["executions"], json!([]));
    bridge.terminate().await;
    server.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_run_holds_the_rig_and_a_stop_releases_it() {
    let _serial = bridge_common::serial().await;
    let server = Server::start(Some(TOKEN)).await;
    let api = server.api();
    let bridge = server.sim_rig().await;
    let body = json!({"rig": "sim-1", "tensions": tensions(), "settle": 30});
    let (code, created) = api.post("/v1/calibrations", Some(body.clone())).await;
    assert_eq!(code, 201, "{created}");
    let id = created["id"].as_u64().unwrap();
    assert_eq!(created["state"], "pending");

    // Once the first pose is measured the run is between or in poses; the
    // rig takes no other execution and no second run.
    let c = wait_for(&api, id, Duration::from_secs(30), |c| {
        c["poses"].as_array().is_some_and(|p| !p.is_empty())
    })
    .await;
    assert_eq!(c["state"], "measuring", "{c}");
    let first = &c["poses"][0];
    assert_eq!(
        (first["at_rest"].clone(), first["samples"].clone()),
        (json!(true), json!(5))
    );
    assert_eq!(first["tension"], tensions()[0]);
    let (code, refused) = api
        .post(
            "/v1/executions",
            Some(json!({"rig": "sim-1", "tension": [1, 1, 1, 1, 1, 1]})),
        )
        .await;
    assert_eq!(
        (code, error_of(&refused)),
        (409, ("rig_busy", "rig")),
        "{refused}"
    );
    let (code, refused) = api.post("/v1/calibrations", Some(body)).await;
    assert_eq!((code, error_of(&refused).0), (409, "rig_busy"), "{refused}");
    assert!(
        refused["error"]["message"]
            .as_str()
            .unwrap()
            .contains(&format!("calibration {id}")),
        "{refused}"
    );

    // Stop: the pose being held is released and the run ends stopped,
    // keeping the poses it measured and no fit.
    let (code, _) = api.post(&format!("/v1/calibrations/{id}/stop"), None).await;
    assert_eq!(code, 202);
    let c = wait_for(&api, id, Duration::from_secs(15), |c| {
        c["state"] != "measuring"
    })
    .await;
    assert_eq!(c["state"], "stopped", "{c}");
    assert!(
        c["reason"].as_str().unwrap().contains("stopped on request"),
        "{c}"
    );
    assert!(c.get("result").is_none(), "{c}");
    let poses = c["poses"].as_array().unwrap().len();
    assert!((1..10).contains(&poses), "{poses}");
    let (_, executions) = api.get("/v1/executions?rig=sim-1").await;
    let executions = executions["executions"].as_array().unwrap();
    assert!(
        executions.iter().all(|e| e["state"] == "stopped"),
        "{executions:?}"
    );
    // The last execution was the pose being held when the run stopped.
    assert!(executions.len() == poses || executions.len() == poses + 1);
    let last = executions[0]["id"].as_u64().unwrap();
    server.hub.journal().flush().await.unwrap();
    let events = server.hub.journal().events_of(last).await.unwrap();
    assert!(
        events
            .iter()
            .any(|(_, kind, detail, who)| kind == "calibration"
                && detail.starts_with(&format!("calibration {id} pose "))
                && who.as_deref() == Some(SHARED_ID)),
        "{events:?}"
    );
    // The rig is free again.
    let (code, e) = api
        .post(
            "/v1/executions",
            Some(json!({"rig": "sim-1", "tension": [1, 1, 1, 1, 1, 1], "hold": 0.1, "ramp": 0.1})),
        )
        .await;
    assert_eq!(code, 201, "{e}");
    api.wait_terminal(e["id"].as_u64().unwrap(), Duration::from_secs(10))
        .await;
    assert_eq!(
        server
            .hub
            .journal()
            .get::<musculoplan_api::calibration_run::CalibrationRunStatus>(id)
            .await
            .unwrap()
            .unwrap()
            .state,
        CalibrationState::Stopped
    );
    bridge.terminate().await;
    server.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn an_estop_aborts_the_run() {
    let _serial = bridge_common::serial().await;
    let server = Server::start(Some(TOKEN)).await;
    let api = server.api();
    let bridge = server.sim_rig().await;
    let (code, created) = api
        .post(
            "/v1/calibrations",
            Some(json!({"rig": "sim-1", "tensions": tensions()})),
        )
        .await;
    assert_eq!(code, 201, "{created}");
    let id = created["id"].as_u64().unwrap();
    let c = wait_for(&api, id, Duration::from_secs(15), |c| {
        c.get("execution").is_some()
    })
    .await;
    let held = c["execution"].as_u64().unwrap();
    let (code, estop) = api.post("/v1/bridge/estop", None).await;
    assert_eq!(code, 200, "{estop}");
    let c = wait_for(&api, id, Duration::from_secs(10), |c| {
        c["state"] != "measuring"
    })
    .await;
    assert_eq!(c["state"], "aborted", "{c}");
    let reason = c["reason"].as_str().unwrap();
    assert!(
        reason.contains(&format!("execution {held}")) && reason.contains("e-stop"),
        "{reason}"
    );
    let (_, e) = api.get(&format!("/v1/executions/{held}")).await;
    assert_eq!(e["state"], "aborted", "{e}");
    // The latch refuses a new run until it is reset.
    let (code, refused) = api
        .post(
            "/v1/calibrations",
            Some(json!({"rig": "sim-1", "tensions": tensions()})),
        )
        .await;
    assert_eq!(
        (code, error_of(&refused).0),
        (409, "estop_latched"),
        "{refused}"
    );
    bridge.terminate().await;
    server.stop().await;
}
