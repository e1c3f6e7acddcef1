//! End-to-end: the server plans Fig. 4 (shaped, or tracking), streams it to
//! `musculoplan bridge --sink sim` (a child process integrating the arm's
//! dynamics in real time), and the simulated rig ends at the goal.

mod bridge_common;

use std::time::Duration;

use bridge_common::{Server, TOKEN, fig4_request};
use musculoplan::bridge::controller::sink::QUEUE_FRAMES;
use musculoplan::tracking::TensionCommand;
use serde_json::{Value, json};

const GOAL: [f64; 2] = [-0.2, 0.2];

/// What a run on the simulated rig left behind.
struct SimRun {
    /// The execution's status when it was accepted.
    created: Value,
    /// Its terminal status.
    done: Value,
    /// Every frame the server sent, from the journal.
    frames: Vec<Value>,
    /// The simulated rig's end point at the end of the execution [m].
    end_point: Value,
}

fn distance_to_goal(x: &Value) -> f64 {
    ((x[0].as_f64().unwrap() - GOAL[0]).powi(2) + (x[1].as_f64().unwrap() - GOAL[1]).powi(2)).sqrt()
}

/// Runs the execution request `body` (on rig `sim-1`, at `rate` Hz) on a
/// real server and a `musculoplan bridge --sink sim` at Fig. 4's start,
/// and checks what every execution must do there: it completes, every tick
/// is sent (or counted as skipped), the bridge applies every frame in
/// order, the stream's clock keeps time, and the rig ends within 1 mm of
/// the goal and stays there at the safe set-point.
async fn run_on_sim(body: Value, rate: f64) -> SimRun {
    let _serial = bridge_common::serial().await;
    let server = Server::start(Some(TOKEN)).await;
    let api = server.api();
    let mut bridge = server.sim_rig().await;
    let rig = api.wait_rig("sim-1", Duration::from_secs(5)).await;
    assert_eq!(rig["sink"], "sim");
    assert_eq!(rig["state"], "idle");

    let (code, created) = api.post("/v1/executions", Some(body)).await;
    assert_eq!(code, 201, "{created}");
    let id = created["id"].as_u64().unwrap();

    let done = api.wait_terminal(id, Duration::from_secs(30)).await;
    assert_eq!(done["state"], "completed", "{done}");
    let sent = done["frames_sent"].as_u64().unwrap();
    let duration = ["ramp", "command_duration", "hold", "release"]
        .iter()
        .filter_map(|d| done[d].as_f64())
        .sum::<f64>();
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
    // The sink's own write timing covers the execution's frames written
    // by its end (the jitter buffer still holds the last few, never more
    // than its queue), with ordered quantiles.
    let writes = &ended["sink_writes"];
    let counted = writes["intervals"].as_u64().unwrap();
    assert!(
        counted < sent && counted + QUEUE_FRAMES as u64 >= sent - 1,
        "{counted} intervals of {sent} frames: {writes}"
    );
    eprintln!("sink writes (|Δwrite − Δt|): {writes}");
    let q = |k: &str| writes[k].as_f64().unwrap();
    assert!(
        q("p50_ms") <= q("p99_ms") && q("p99_ms") <= q("p999_ms") && q("p999_ms") <= q("max_ms"),
        "{writes}"
    );
    // Frames the bridge's own slew budget had to hold back: only when the
    // stream stalled for longer than its 20 ms burst (heavily loaded cores).
    eprintln!(
        "frames limited by the bridge: {}",
        ended["frames"]["limited"]
    );

    // Frames in order: the journal holds seq first..=last without a gap.
    let (code, frames) = api.get(&format!("/v1/executions/{id}/frames")).await;
    assert_eq!(code, 200);
    let frames = frames.as_array().unwrap().clone();
    assert_eq!(frames.len() as u64, sent);
    let seqs: Vec<u64> = frames.iter().map(|f| f["seq"].as_u64().unwrap()).collect();
    assert!(seqs.windows(2).all(|w| w[1] == w[0] + 1));
    assert_eq!(frames.last().unwrap()["phase"], "safe");

    // Coarse rate bounds only (shared CI cores): the stream's clock does not
    // drift (wall time ≈ the profile's duration), and the mean interval is
    // within a factor of four of the nominal interval at both ends.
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
    let end_point = ended["telemetry"]["end_point"].clone();
    let err = distance_to_goal(&end_point);
    eprintln!(
        "simulated rig end-point {end_point}, {:.4} mm from the goal",
        err * 1e3
    );
    assert!(err < 1e-3, "end-point {end_point} is {err} m from the goal");

    let summary = bridge.terminate().await;
    let x = &summary["telemetry"]["end_point"];
    assert!(distance_to_goal(x) < 1e-3, "final end-point {x}");
    assert_eq!(summary["watchdog_trips"], 0);
    assert_eq!(
        summary["setpoint"],
        serde_json::json!([0.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    );
    server.stop().await;
    SimRun {
        created,
        done,
        frames,
        end_point,
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn fig4_plan_drives_the_simulated_rig_to_the_goal() {
    // The shaped method settles within 1 mm in under 2 s of simulated time;
    // 6 s of hold leave room for a loaded machine stretching the ramp (the
    // bridge's slew budget holds frames back when the stream stalls).
    let rate = 500.0;
    let run = run_on_sim(fig4_request("sim-1", 6.0, rate), rate).await;
    // Target = the planner's tension for this request, within the rig's limits.
    let plan: musculoplan_api::PlanRequest =
        serde_json::from_value(fig4_request("sim-1", 0.0, rate)["plan"].clone()).unwrap();
    let expected = musculoplan::planner::plan(&plan).unwrap().tension;
    let target: Vec<f64> = serde_json::from_value(run.created["target"].clone()).unwrap();
    assert_eq!(target, expected.to_vec());
    assert!(run.done.get("command_duration").is_none(), "{}", run.done);
}

/// Fig. 4 planned with the tracking method on the minimum-jerk path over
/// 1 s: its command needs at most 367 N/s and ends on its terminal tension
/// (zero acceleration at T leaves no step), well within the 1 800 N/s the
/// server streams a default 2 000 N/s rig at. (The cubic path over 0.5 s
/// steps by 103 N at T, and the quintic over 0.5 s needs 1 830 N/s: both
/// are refused, see bridge_failures.)
fn fig4_tracking() -> Value {
    json!({
        "start": [0.2, 0.4], "goal": [-0.2, 0.2], "method": "tracking",
        "path": "quintic", "arrival_time": 1.0, "simulate": false,
    })
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn fig4_tracking_plan_streams_its_command_and_drives_the_simulated_rig_to_the_goal() {
    let rate = 500.0;
    let body = json!({
        "rig": "sim-1", "plan": fig4_tracking(),
        "ramp": 0.3, "hold": 3.0, "release": 0.3, "rate_hz": rate,
    });
    let run = run_on_sim(body, rate).await;
    // The command the server streamed is the planner's for this request.
    let plan: musculoplan_api::PlanRequest = serde_json::from_value(fig4_tracking()).unwrap();
    let planned = musculoplan::planner::plan(&plan).unwrap();
    let c = planned.command.as_ref().unwrap();
    let command = TensionCommand::from_arrays(&c.t, &c.tension, &c.terminal);
    let target: Vec<f64> = serde_json::from_value(run.created["target"].clone()).unwrap();
    assert_eq!(target, planned.tension.to_vec());
    assert_eq!(run.done["command_duration"].as_f64(), Some(1.0));

    // Every frame after the ramp (tick k0, whole ticks at `rate`) is the
    // command at its own time, clamped to the execution's limits: the
    // instants, linear between them, then the terminal tension.
    let ramp = run.done["ramp"].as_f64().unwrap();
    let k0 = (ramp * rate).round() as u64;
    assert!((k0 as f64 / rate - ramp).abs() < 1e-12, "ramp {ramp}");
    let limits = &run.done["limits"];
    let bound = |name: &str| -> Vec<f64> { serde_json::from_value(limits[name].clone()).unwrap() };
    let (v_min, v_max) = (bound("v_min"), bound("v_max"));
    let mut worst: f64 = 0.0;
    let mut followed = 0;
    for f in run.frames.iter().filter(|f| f["phase"] == "hold") {
        let k = (f["t"].as_f64().unwrap() * rate).round() as u64;
        assert!(k >= k0, "{f}");
        let want = command.at((k - k0) as f64 / rate);
        for j in 0..6 {
            let want = want[j].clamp(v_min[j], v_max[j]);
            worst = worst.max((f["tension"][j].as_f64().unwrap() - want).abs());
        }
        followed += usize::from(k - k0 <= (rate as u64));
    }
    eprintln!(
        "tracking: {followed} frames within the command's 1 s, max |frame − command.at(t)| = {worst:e} N, end-point {:.4} mm from the goal",
        distance_to_goal(&run.end_point) * 1e3
    );
    assert!(worst < 1e-9, "frames differ from the command by {worst} N");
    // Most of the command's 501 frames were sent (a loaded machine may
    // skip ticks; each sent frame still carries its own time's value).
    assert!(followed > 250, "{followed} frames of the command");
}
