//! `musculoplan bridge --sink sim?arm=FILE&pose_noise=σ&seed=N`: the
//! simulated rig is a true arm of its own, not the server's nominal model,
//! and reports its pose with seeded noise. A plan made on the nominal arm
//! and streamed to it comes to rest where the true arm's potential puts it
//! (core `equilibrium::rest_point` on the true arm), not at the goal; and
//! the rest poses the rig reports under a designed experiment, fitted by
//! `POST /v1/calibrate`, give an arm whose plans bring the true arm to the
//! goal.

mod bridge_common;

use std::time::Duration;

use bridge_common::{Bridge, Server, TOKEN, fig4_request};
use musculoplan::equilibrium::rest_point;
use musculoplan::planner::{self, Model};
use musculoplan::robustness::sampling::{Perturbation, Rng, perturbed};
use musculoplan_api::{ArmSpec, PlanRequest};
use nalgebra::{Vector2, Vector6};
use serde_json::{Value, json};

/// σ of the reported joint angles: 0.1° [rad].
const POSE_NOISE: f64 = 0.1 * std::f64::consts::PI / 180.0;

/// The nominal arm with a Gaussian error of σ = 1 mm on every attachment
/// coordinate (seed 1), and a file holding it for `sim?arm=`.
fn true_arm(name: &str) -> (Model, std::path::PathBuf) {
    let truth = perturbed(
        &planner::defaults(),
        &Perturbation {
            attachment: 1e-3,
            ..Perturbation::default()
        },
        &mut Rng::new(1),
    );
    let model = Model::from_spec(Some(&truth)).unwrap();
    let file = std::env::temp_dir().join(format!("musculoplan-{name}-{}.json", std::process::id()));
    std::fs::write(&file, serde_json::to_string(&truth).unwrap()).unwrap();
    (model, file)
}

/// A bridge on rig `sim-1` whose simulated rig is the arm in `file`, with
/// 0.1° of seeded pose noise, connected to `server`.
async fn sim_bridge(server: &Server, file: &std::path::Path) -> Bridge {
    let sink = format!(
        "sim?start=0.2,0.4&arm={}&pose_noise={POSE_NOISE}&seed=3",
        file.display()
    );
    let mut bridge = Bridge::spawn(&server.ws(), "sim-1", &sink, &["--watchdog-ms", "1000"]);
    bridge.event("connected", Duration::from_secs(10)).await;
    server.api().wait_rig("sim-1", Duration::from_secs(5)).await;
    bridge
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_sim_rig_runs_its_own_arm_and_reports_a_noisy_pose() {
    let (model, file) = true_arm("true-arm");
    let _serial = bridge_common::serial().await;
    let server = Server::start(Some(TOKEN)).await;
    let api = server.api();
    let mut bridge = sim_bridge(&server, &file).await;

    let (code, created) = api
        .post("/v1/executions", Some(fig4_request("sim-1", 6.0, 500.0)))
        .await;
    assert_eq!(code, 201, "{created}");
    let done = api
        .wait_terminal(created["id"].as_u64().unwrap(), Duration::from_secs(30))
        .await;
    assert_eq!(done["state"], "completed", "{done}");
    assert_eq!(
        bridge.event("execution", Duration::from_secs(5)).await["state"],
        "running"
    );
    let ended = bridge.event("execution", Duration::from_secs(5)).await;
    assert_eq!(ended["state"], "completed", "{ended}");
    let reported: [f64; 2] =
        serde_json::from_value(ended["telemetry"]["end_point"].clone()).unwrap();
    let reported = Vector2::from(reported);
    bridge.terminate().await;
    server.stop().await;
    std::fs::remove_file(&file).unwrap();

    // The release scales the tension down to zero, which keeps its rest
    // point: the rig stays where the planned tension brought the true arm.
    let target: [f64; 6] = serde_json::from_value(created["target"].clone()).unwrap();
    let goal = Vector2::new(-0.2, 0.2);
    let th_goal = model.arm.inverse(&goal, model.branch).unwrap();
    let rest = rest_point(&model.arm, &model.muscles, &Vector6::from(target), &th_goal).unwrap();
    assert!(rest.stable);
    let off_goal = (rest.point - goal).norm();
    let off_rest = (reported - rest.point).norm();
    eprintln!(
        "true arm's rest point {:.2} mm from the goal; the rig reports {:.3} mm from it",
        off_goal * 1e3,
        off_rest * 1e3
    );
    // 0.1° per joint is about 0.5 mm at the end point: six of those bound
    // one reading; the true arm misses the goal by far more.
    assert!(
        off_rest < 3e-3,
        "reported {reported} vs rest {}",
        rest.point
    );
    assert!(off_goal > 5e-3, "the true arm must differ from the nominal");
}

/// Readings averaged per pose.
const SAMPLES_PER_POSE: usize = 5;
/// Joint speed below which the rig counts as at rest [rad/s].
const REST_SPEED: f64 = 5e-3;

/// Holds `tension` on the rig until it reports rest, averages
/// [`SAMPLES_PER_POSE`] distinct readings of its joints, then stops the
/// execution (a smooth release, which keeps the rest point).
async fn measure(api: &bridge_common::Api, tension: &Value) -> [f64; 2] {
    let body = json!({
        "rig": "sim-1", "tension": tension,
        "ramp": 0.3, "hold": 10.0, "release": 0.1, "rate_hz": 100,
    });
    let (code, created) = api.post("/v1/executions", Some(body)).await;
    assert_eq!(code, 201, "{created}");
    let id = created["id"].as_u64().unwrap();
    let deadline = tokio::time::Instant::now() + Duration::from_secs(20);
    let (mut last_t, mut at_rest, mut sum, mut n) = (f64::NAN, 0, [0.0; 2], 0);
    while n < SAMPLES_PER_POSE {
        assert!(
            tokio::time::Instant::now() < deadline,
            "execution {id} never settled"
        );
        tokio::time::sleep(Duration::from_millis(20)).await;
        let (_, e) = api.get(&format!("/v1/executions/{id}")).await;
        assert_eq!(e["state"], "running", "{e}");
        if e["phase"] != "hold" {
            continue;
        }
        let (_, s) = api.get("/v1/bridge/status").await;
        let r: musculoplan_api::bridge::Telemetry =
            serde_json::from_value(s["rigs"][0]["telemetry"].clone()).unwrap();
        if r.t == last_t {
            continue;
        }
        last_t = r.t;
        let speed = Vector2::from(r.joint_velocity).norm();
        at_rest = if speed < REST_SPEED { at_rest + 1 } else { 0 };
        if at_rest >= 3 {
            sum = [sum[0] + r.joint[0], sum[1] + r.joint[1]];
            n += 1;
        }
    }
    let (code, _) = api.post(&format!("/v1/executions/{id}/stop"), None).await;
    assert_eq!(code, 202);
    let done = api.wait_terminal(id, Duration::from_secs(10)).await;
    assert_eq!(done["state"], "stopped", "{done}");
    [sum[0] / n as f64, sum[1] / n as f64]
}

/// Where the true arm comes to rest under the tension planned for Fig. 4's
/// goal with `method` on `arm`, and how far that is from the goal [m].
fn final_error(arm: Option<&ArmSpec>, method: &str, truth: &Model) -> f64 {
    let goal = Vector2::new(-0.2, 0.2);
    let request: PlanRequest = serde_json::from_value(json!({
        "start": [0.2, 0.4], "goal": [-0.2, 0.2], "method": method,
        "simulate": false, "arm": arm,
    }))
    .unwrap();
    let v = planner::plan(&request).unwrap().tension;
    let th_goal = truth.arm.inverse(&goal, truth.branch).unwrap();
    let rest = rest_point(&truth.arm, &truth.muscles, &Vector6::from(v), &th_goal).unwrap();
    assert!(rest.stable, "{method}: the rest point is a saddle");
    (rest.point - goal).norm()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn rest_poses_measured_through_the_bridge_calibrate_the_arm() {
    let (truth, file) = true_arm("calibration-arm");
    let _serial = bridge_common::serial().await;
    let server = Server::start(Some(TOKEN)).await;
    let api = server.api();
    let bridge = sim_bridge(&server, &file).await;

    // A design of 14 tensions on the nominal arm.
    let (code, design) = api
        .post(
            "/v1/calibrate/experiment",
            Some(json!({"count": 14, "v_min": 10, "v_max": 300, "seed": 7})),
        )
        .await;
    assert_eq!(code, 200, "{design}");
    let started = std::time::Instant::now();
    let mut measurements = Vec::new();
    for tension in design["tensions"].as_array().unwrap() {
        let joints = measure(&api, tension).await;
        measurements.push(json!({"tension": tension, "joints": joints}));
    }

    // The reported joints are averages of SAMPLES_PER_POSE readings.
    let noise = POSE_NOISE / (SAMPLES_PER_POSE as f64).sqrt();
    let (code, fit) = api
        .post(
            "/v1/calibrate",
            Some(json!({"measurements": measurements, "noise": {"joints": noise}})),
        )
        .await;
    assert_eq!(code, 200, "{fit}");
    eprintln!(
        "fit: {}, {} iterations, rejected {}",
        fit["status"], fit["iterations"], fit["rejected"]
    );
    let fitted_arm: ArmSpec = serde_json::from_value(fit["arm"].clone()).unwrap();
    eprintln!(
        "{} poses measured in {:.1} s",
        measurements.len(),
        started.elapsed().as_secs_f64()
    );
    bridge.terminate().await;
    server.stop().await;
    std::fs::remove_file(&file).unwrap();

    for method in ["conventional", "shaped"] {
        let fitted = final_error(Some(&fitted_arm), method, &truth);
        let nominal = final_error(None, method, &truth);
        eprintln!(
            "fig4 {method}: the true arm rests {:.2} mm from the goal planned on the fitted arm, {:.2} mm on the nominal",
            fitted * 1e3,
            nominal * 1e3
        );
        assert!(fitted < 5e-3, "{method}: fitted {fitted} m");
        assert!(
            fitted < nominal / 3.0,
            "{method}: fitted {fitted} m, nominal {nominal} m"
        );
    }
}
