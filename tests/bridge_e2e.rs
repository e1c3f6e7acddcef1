//! End-to-end: the server plans Fig. 4 (shaped), streams it to
//! `musculoplan bridge --sink sim` (a child process integrating the arm's
//! dynamics in real time), and the simulated rig ends at the goal.

mod bridge_common;

use std::time::Duration;

use bridge_common::{Bridge, Server, TOKEN, fig4_request};

const GOAL: [f64; 2] = [-0.2, 0.2];

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn fig4_plan_drives_the_simulated_rig_to_the_goal() {
    let _serial = bridge_common::serial().await;
    let server = Server::start(Some(TOKEN)).await;
    let api = server.api();
    // A generous watchdog: this test is about the motion and the stream,
    // on shared CI cores; the 50 ms default is exercised in bridge_failures.
    let mut bridge = Bridge::spawn(
        &server.ws(),
        "sim-1",
        "sim?start=0.2,0.4",
        &["--watchdog-ms", "1000"],
    );
    bridge.event("connected", Duration::from_secs(10)).await;
    let rig = api.wait_rig("sim-1", Duration::from_secs(5)).await;
    assert_eq!(rig["sink"], "sim");
    assert_eq!(rig["state"], "idle");

    // The shaped method settles within 1 mm in under 2 s of simulated time;
    // 6 s of hold leave room for a loaded machine stretching the ramp (the
    // bridge's slew budget holds frames back when the stream stalls).
    let rate = 500.0;
    let (code, created) = api
        .post("/v1/executions", Some(fig4_request("sim-1", 6.0, rate)))
        .await;
    assert_eq!(code, 201, "{created}");
    let id = created["id"].as_u64().unwrap();
    // Target = the planner's tension for this request, within the rig's limits.
    let plan: musculoplan_api::PlanRequest =
        serde_json::from_value(fig4_request("sim-1", 0.0, rate)["plan"].clone()).unwrap();
    let expected = musculoplan::planner::plan(&plan).unwrap().tension;
    let target: Vec<f64> = serde_json::from_value(created["target"].clone()).unwrap();
    assert_eq!(target, expected.to_vec());

    let done = api.wait_terminal(id, Duration::from_secs(30)).await;
    assert_eq!(done["state"], "completed", "{done}");
    let sent = done["frames_sent"].as_u64().unwrap();
    let duration = done["ramp"].as_f64().unwrap()
        + done["hold"].as_f64().unwrap()
        + done["release"].as_f64().unwrap();
    // Every tick's frame was sent: duration·rate, plus the final safe frame
    // (a tick skipped under load would lower the count and show in `skipped`).
    let skipped = done["timing"]["skipped"].as_u64().unwrap();
    assert_eq!(
        sent + skipped,
        (duration * rate - 1e-9).ceil() as u64 + 1,
        "{done}"
    );

    // The client saw every frame, in order, none dropped.
    let ended = bridge.event("execution", Duration::from_secs(5)).await; // running
    assert_eq!(ended["state"], "running");
    let ended = bridge.event("execution", Duration::from_secs(5)).await;
    assert_eq!(ended["state"], "completed", "{ended}");
    assert_eq!(ended["frames"]["applied"].as_u64().unwrap(), sent);
    assert_eq!(ended["frames"]["dropped"].as_u64().unwrap(), 0);
    // Frames the bridge's own slew budget had to hold back: only when the
    // stream stalled for longer than its 20 ms burst (heavily loaded cores).
    eprintln!(
        "frames limited by the bridge: {}",
        ended["frames"]["limited"]
    );

    // Frames in order: the journal holds seq first..=last without a gap.
    let (code, frames) = api.get(&format!("/v1/executions/{id}/frames")).await;
    assert_eq!(code, 200);
    let frames = frames.as_array().unwrap();
    assert_eq!(frames.len() as u64, sent);
    let seqs: Vec<u64> = frames.iter().map(|f| f["seq"].as_u64().unwrap()).collect();
    assert!(seqs.windows(2).all(|w| w[1] == w[0] + 1));
    assert_eq!(frames.last().unwrap()["phase"], "safe");

    // Coarse rate bounds only (shared CI cores): the stream's clock does not
    // drift (wall time ≈ the profile's duration), and the mean interval is
    // within a factor of four of the nominal 2 ms at both ends.
    let wall = done["ended"].as_f64().unwrap() - done["started"].as_f64().unwrap();
    assert!(
        wall > 0.9 * duration && wall < duration + 1.0,
        "streamed {wall} s for a {duration} s profile"
    );
    let nominal = 1000.0 / rate;
    let send = &done["timing"];
    let recv = &ended["arrival"];
    for (side, t) in [("server send", send), ("client receive", recv)] {
        let mean = t["mean_ms"].as_f64().unwrap();
        assert!(mean > 0.5 * nominal && mean < 4.0 * nominal, "{side}: {t}");
        eprintln!(
            "jitter ({side}, {rate} Hz): mean {:.3} ms, std {:.3} ms, min {:.3} ms, max {:.3} ms over {} intervals, {} skipped",
            mean,
            t["std_ms"].as_f64().unwrap(),
            t["min_ms"].as_f64().unwrap(),
            t["max_ms"].as_f64().unwrap(),
            t["intervals"].as_u64().unwrap(),
            t["skipped"].as_u64().unwrap_or(0),
        );
    }

    // The simulated rig ends within 1 mm of the goal (after the release it
    // stays: scaling v keeps θd the equilibrium).
    let x = &ended["telemetry"]["end_point"];
    let err = ((x[0].as_f64().unwrap() - GOAL[0]).powi(2)
        + (x[1].as_f64().unwrap() - GOAL[1]).powi(2))
    .sqrt();
    eprintln!(
        "simulated rig end-point {x}, {:.3} mm from the goal",
        err * 1e3
    );
    assert!(err < 1e-3, "end-point {x} is {err} m from the goal");

    let summary = bridge.terminate().await;
    let x = &summary["telemetry"]["end_point"];
    let err = ((x[0].as_f64().unwrap() - GOAL[0]).powi(2)
        + (x[1].as_f64().unwrap() - GOAL[1]).powi(2))
    .sqrt();
    assert!(err < 1e-3, "final end-point {x}");
    assert_eq!(summary["watchdog_trips"], 0);
    assert_eq!(
        summary["setpoint"],
        serde_json::json!([0.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    );
    server.stop().await;
}
