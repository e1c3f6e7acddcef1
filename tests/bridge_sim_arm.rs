//! `musculoplan bridge --sink sim?arm=FILE&pose_noise=σ&seed=N`: the
//! simulated rig is a true arm of its own, not the server's nominal model,
//! and reports its pose with seeded noise. A plan made on the nominal arm
//! and streamed to it comes to rest where the true arm's potential puts it
//! (core `equilibrium::rest_point` on the true arm), not at the goal; and
//! the rest poses the rig reports under a designed experiment, run and
//! fitted by `POST /v1/calibrations`, give an arm whose plans bring the
//! true arm to the goal.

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
    true_arm_seeded(name, 1)
}

/// [`true_arm`] with the error drawn from `seed`.
fn true_arm_seeded(name: &str, seed: u64) -> (Model, std::path::PathBuf) {
    let truth = perturbed(
        &planner::defaults(),
        &Perturbation {
            attachment: 1e-3,
            ..Perturbation::default()
        },
        &mut Rng::new(seed),
    );
    let model = Model::from_spec(Some(&truth)).unwrap();
    let file = std::env::temp_dir().join(format!("musculoplan-{name}-{}.json", std::process::id()));
    std::fs::write(&file, serde_json::to_string(&truth).unwrap()).unwrap();
    (model, file)
}

/// A bridge on rig `sim-1` whose simulated rig is the arm in `file`, with
/// 0.1° of seeded pose noise, connected to `server`.
async fn sim_bridge(server: &Server, file: &std::path::Path) -> Bridge {
    sim_bridge_on(server, "sim-1", file, 3, "1000").await
}

/// [`sim_bridge`] on rig `rig`, its pose noise drawn from `seed`, its
/// watchdog `watchdog_ms`.
async fn sim_bridge_on(
    server: &Server,
    rig: &str,
    file: &std::path::Path,
    seed: u64,
    watchdog_ms: &str,
) -> Bridge {
    let sink = format!(
        "sim?start=0.2,0.4&arm={}&pose_noise={POSE_NOISE}&seed={seed}",
        file.display()
    );
    let mut bridge = Bridge::spawn(&server.ws(), rig, &sink, &["--watchdog-ms", watchdog_ms]);
    bridge.event("connected", Duration::from_secs(10)).await;
    server.api().wait_rig(rig, Duration::from_secs(5)).await;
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

/// Polls a calibration run until it is terminal.
async fn wait_calibration(api: &bridge_common::Api, id: u64, within: Duration) -> Value {
    let deadline = tokio::time::Instant::now() + within;
    loop {
        let (code, c) = api.get(&format!("/v1/calibrations/{id}")).await;
        assert_eq!(code, 200, "{c}");
        if !["pending", "measuring", "fitting"].contains(&c["state"].as_str().unwrap()) {
            return c;
        }
        assert!(
            tokio::time::Instant::now() < deadline,
            "calibration {id} still {} after {within:?}",
            c["state"]
        );
        tokio::time::sleep(Duration::from_millis(100)).await;
    }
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

    // 14 tensions designed on the nominal arm, run on the rig: each held
    // until the rig reports rest, 5 readings averaged, then fitted.
    let started = std::time::Instant::now();
    let (code, created) = api
        .post(
            "/v1/calibrations",
            Some(json!({
                "rig": "sim-1",
                "experiment": {"count": 14, "v_min": 10, "v_max": 300, "seed": 7},
                "noise": {"joints": POSE_NOISE},
                "samples_per_pose": 5,
            })),
        )
        .await;
    assert_eq!(code, 201, "{created}");
    assert_eq!(created["tensions"].as_array().unwrap().len(), 14);
    let id = created["id"].as_u64().unwrap();
    let run = wait_calibration(&api, id, Duration::from_secs(240)).await;
    assert_eq!(run["state"], "completed", "{run}");
    let poses = run["poses"].as_array().unwrap();
    assert_eq!(poses.len(), 14);
    assert!(
        poses
            .iter()
            .all(|p| p["at_rest"] == true && p["samples"] == 5),
        "{poses:?}"
    );
    let fit = &run["result"];
    eprintln!(
        "fit: {}, {} iterations, rejected {}; {} poses measured in {:.1} s",
        fit["status"],
        fit["iterations"],
        fit["rejected"],
        poses.len(),
        started.elapsed().as_secs_f64()
    );
    // Each pose is a journalled execution that was released smoothly, and
    // the run itself is in the journal.
    for p in poses {
        let (_, e) = api.get(&format!("/v1/executions/{}", p["execution"])).await;
        assert_eq!(e["state"], "stopped", "{e}");
    }
    let (_, listed) = api.get("/v1/calibrations?rig=sim-1").await;
    assert_eq!(listed["calibrations"][0]["id"], id);
    assert_eq!(
        server
            .hub
            .journal()
            .get::<musculoplan_api::calibration_run::CalibrationRunStatus>(id)
            .await
            .unwrap()
            .unwrap()
            .state,
        musculoplan_api::calibration_run::CalibrationState::Completed
    );
    let fitted_arm: ArmSpec = serde_json::from_value(fit["arm"].clone()).unwrap();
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

/// Holds `tension` on `rig` until the rig reports rest, averages five
/// distinct readings of its end point, then stops the execution.
async fn rest_on_rig(api: &bridge_common::Api, rig: &str, tension: [f64; 6]) -> Vector2<f64> {
    let body = json!({
        "rig": rig, "tension": tension,
        "ramp": 0.3, "hold": 30.0, "release": 0.1, "rate_hz": 100,
    });
    let (code, created) = api.post("/v1/executions", Some(body)).await;
    assert_eq!(code, 201, "{created}");
    let id = created["id"].as_u64().unwrap();
    let deadline = tokio::time::Instant::now() + Duration::from_secs(30);
    let (mut last_t, mut still, mut sum, mut n) = (f64::NAN, 0, Vector2::zeros(), 0);
    while n < 5 {
        assert!(
            tokio::time::Instant::now() < deadline,
            "{rig}: execution {id} never settled"
        );
        tokio::time::sleep(Duration::from_millis(20)).await;
        let (_, e) = api.get(&format!("/v1/executions/{id}")).await;
        assert_eq!(e["state"], "running", "{e}");
        if e["phase"] != "hold" {
            continue;
        }
        let (_, s) = api.get("/v1/bridge/status").await;
        let status = s["rigs"]
            .as_array()
            .unwrap()
            .iter()
            .find(|r| r["rig"] == rig)
            .unwrap();
        let r: musculoplan_api::bridge::Telemetry =
            serde_json::from_value(status["telemetry"].clone()).unwrap();
        if r.t == last_t {
            continue;
        }
        last_t = r.t;
        still = if Vector2::from(r.joint_velocity).norm() < 5e-3 {
            still + 1
        } else {
            0
        };
        if still > 3 {
            sum += Vector2::from(r.end_point);
            n += 1;
        }
    }
    let (code, _) = api.post(&format!("/v1/executions/{id}/stop"), None).await;
    assert_eq!(code, 202);
    let done = api.wait_terminal(id, Duration::from_secs(10)).await;
    assert_eq!(done["state"], "stopped", "{done}");
    sum / n as f64
}

/// One true arm of the table: calibrated through the bridge with 24
/// designed tensions, then the nine paper goals planned (conventional and
/// shaped) on the fitted and on the nominal arm and run on the rig. Returns
/// the final errors [m] in the order (fitted conventional, fitted shaped,
/// nominal conventional, nominal shaped) per goal.
async fn table_row(server: &Server, seed: u64) -> (Vec<[f64; 4]>, f64, usize) {
    let rig = format!("sim-{seed}");
    let (_, file) = true_arm_seeded(&format!("table-{seed}"), seed);
    let api = server.api();
    // Five rigs stream at once: a 3 s watchdog rides out the stalls of a
    // loaded 2-core machine (the watchdog itself is tested elsewhere).
    let bridge = sim_bridge_on(server, &rig, &file, seed + 100, "3000").await;
    let started = std::time::Instant::now();
    let (code, created) = api
        .post(
            "/v1/calibrations",
            Some(json!({
                "rig": rig,
                "experiment": {"count": 24, "v_min": 10, "v_max": 300, "seed": 1},
                "noise": {"joints": POSE_NOISE},
            })),
        )
        .await;
    assert_eq!(code, 201, "{created}");
    let run = wait_calibration(
        &api,
        created["id"].as_u64().unwrap(),
        Duration::from_secs(900),
    )
    .await;
    assert_eq!(run["state"], "completed", "{run}");
    let minutes = started.elapsed().as_secs_f64() / 60.0;
    let at_rest = run["poses"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|p| p["at_rest"] == true)
        .count();
    let fitted: ArmSpec = serde_json::from_value(run["result"]["arm"].clone()).unwrap();
    let mut rows = Vec::new();
    for (_, preset) in musculoplan::scenarios::all() {
        let goal = Vector2::from(preset.goal);
        let mut row = [0.0; 4];
        for (k, (arm, method)) in [
            (Some(&fitted), "conventional"),
            (Some(&fitted), "shaped"),
            (None, "conventional"),
            (None, "shaped"),
        ]
        .into_iter()
        .enumerate()
        {
            let mut request: PlanRequest = serde_json::from_value(json!({
                "start": preset.start, "goal": preset.goal, "method": method,
                "arrival_time": preset.arrival_time, "simulate": false, "arm": arm,
            }))
            .unwrap();
            request.v_max = preset.v_max;
            let v = planner::plan(&request).unwrap().tension;
            row[k] = (rest_on_rig(&api, &rig, v).await - goal).norm();
        }
        rows.push(row);
    }
    bridge.terminate().await;
    std::fs::remove_file(&file).unwrap();
    (rows, minutes, at_rest)
}

fn median(mut x: Vec<f64>) -> f64 {
    x.sort_by(f64::total_cmp);
    let n = x.len();
    if n % 2 == 1 {
        x[n / 2]
    } else {
        (x[n / 2 - 1] + x[n / 2]) / 2.0
    }
}

/// docs/calibration.md's table: five true arms (σ = 1 mm per coordinate,
/// seeds 1–5), each calibrated through the bridge with 24 designed
/// tensions, the nine paper goals run on the rig planned on the fitted and
/// on the nominal arm. About 10 minutes in a release build:
/// `cargo test --release --test bridge_sim_arm -- --ignored --nocapture`.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
#[ignore = "a 10-minute study whose table is in docs/calibration.md"]
async fn calibration_table_through_the_bridge() {
    let _serial = bridge_common::serial().await;
    let server = Server::start_with(
        "127.0.0.1:0".parse().unwrap(),
        musculoplan::bridge::server::hub::HubConfig {
            token: Some(TOKEN.into()),
            timeout: Duration::from_secs(5),
            ..Default::default()
        },
    )
    .await;
    let rows = futures_util::future::join_all((1..=5).map(|seed| table_row(&server, seed))).await;
    server.stop().await;
    println!(
        "| true arm (seed) | poses at rest | fitted conventional: median / max [mm] | fitted shaped | nominal conventional | nominal shaped | run [min] |"
    );
    println!("|---|---|---|---|---|---|---|");
    let mut all_fitted = Vec::new();
    for (seed, (row, minutes, at_rest)) in (1..).zip(&rows) {
        let col = |k: usize| row.iter().map(|r| r[k] * 1e3).collect::<Vec<_>>();
        let cell = |k: usize| {
            let c = col(k);
            format!(
                "{:.2} / {:.2}",
                median(c.clone()),
                c.iter().cloned().fold(0.0, f64::max)
            )
        };
        println!(
            "| {seed} | {at_rest} / 24 | {} | {} | {} | {} | {minutes:.1} |",
            cell(0),
            cell(1),
            cell(2),
            cell(3)
        );
        all_fitted.extend(col(0));
        all_fitted.extend(col(1));
    }
    let worst = all_fitted.iter().cloned().fold(0.0, f64::max);
    let med = median(all_fitted);
    println!("fitted, all: median {med:.2} mm, worst {worst:.2} mm");
    assert!(
        med <= 2.0 && worst <= 5.0,
        "median {med} mm, worst {worst} mm"
    );
}
