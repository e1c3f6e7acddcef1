//! `musculoplan bridge --sink sim?arm=FILE&pose_noise=σ&seed=N`: the
//! simulated rig is a true arm of its own, not the server's nominal model,
//! and reports its pose with seeded noise. A plan made on the nominal arm
//! and streamed to it comes to rest where the true arm's potential puts it
//! (core `equilibrium::rest_point` on the true arm), not at the goal.

mod bridge_common;

use std::time::Duration;

use bridge_common::{Bridge, Server, TOKEN, fig4_request};
use musculoplan::equilibrium::rest_point;
use musculoplan::planner::{self, Model};
use musculoplan::robustness::sampling::{Perturbation, Rng, perturbed};
use nalgebra::{Vector2, Vector6};

/// σ of the reported joint angles: 0.1° [rad].
const POSE_NOISE: f64 = 0.1 * std::f64::consts::PI / 180.0;

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_sim_rig_runs_its_own_arm_and_reports_a_noisy_pose() {
    // The nominal arm with a Gaussian error of σ = 1 mm on every attachment
    // coordinate.
    let truth = perturbed(
        &planner::defaults(),
        &Perturbation {
            attachment: 1e-3,
            ..Perturbation::default()
        },
        &mut Rng::new(1),
    );
    let model = Model::from_spec(Some(&truth)).unwrap();
    let file =
        std::env::temp_dir().join(format!("musculoplan-true-arm-{}.json", std::process::id()));
    std::fs::write(&file, serde_json::to_string(&truth).unwrap()).unwrap();

    let _serial = bridge_common::serial().await;
    let server = Server::start(Some(TOKEN)).await;
    let api = server.api();
    let sink = format!(
        "sim?start=0.2,0.4&arm={}&pose_noise={POSE_NOISE}&seed=3",
        file.display()
    );
    let mut bridge = Bridge::spawn(&server.ws(), "sim-1", &sink, &["--watchdog-ms", "1000"]);
    bridge.event("connected", Duration::from_secs(10)).await;
    api.wait_rig("sim-1", Duration::from_secs(5)).await;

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
    // 0.1° per joint is about 0.5 mm at the end point: four of those bound
    // one reading; the true arm misses the goal by far more.
    assert!(
        off_rest < 2e-3,
        "reported {reported} vs rest {}",
        rest.point
    );
    assert!(off_goal > 5e-3, "the true arm must differ from the nominal");
}
