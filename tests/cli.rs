//! The `musculoplan` command end to end: the real binary, real JSON.

#[path = "support/cli.rs"]
mod cli;

use cli::run;
use serde_json::{Value, json};

fn base() -> Value {
    json!({"start": [0.2, 0.4], "goal": [-0.2, 0.2], "method": "conventional", "simulate": false})
}

fn with(patch: Value) -> String {
    let mut req = base();
    for (k, v) in patch.as_object().unwrap() {
        req[k] = v.clone();
    }
    req.to_string()
}

#[test]
fn every_validation_rule_names_its_field_and_exits_nonzero() {
    let big_grid = json!({"x": [-0.5, 0.5], "y": [0.0, 0.5], "resolution": [1001, 1000]});
    let cases: Vec<(String, &str, Option<&str>, &str)> = vec![
        (
            "{\"start\": [0.2, 0.4], \"goal\": [".into(),
            "invalid_json",
            Some("goal"),
            "EOF",
        ),
        ("not json".into(), "invalid_json", None, "expected"),
        (
            with(json!({"goal": [0.9, 0.2]})),
            "unreachable",
            Some("goal"),
            "0.9220 m",
        ),
        (
            with(json!({"start": [0.0, 0.05]})),
            "unreachable",
            Some("start"),
            "0.0500 m",
        ),
        // 0.1 mm inside the outer edge: reachable in theory, singular in practice.
        (
            with(json!({"goal": [0.5489, 0.0]})),
            "unreachable",
            Some("goal"),
            "non-singular",
        ),
        (
            with(json!({"goal": [-0.2, 0.2]})).replace("0.2]", "1e999]"),
            "not_finite",
            Some("goal[1]"),
            "out of range",
        ),
        (
            with(json!({"samples": 0})),
            "out_of_range",
            Some("samples"),
            "1..=1000",
        ),
        (
            with(json!({"samples": 1001})),
            "out_of_range",
            Some("samples"),
            "got 1001",
        ),
        (
            with(json!({"samples": -1})),
            "invalid_request",
            Some("samples"),
            "an integer from 1 to 1000",
        ),
        (
            with(json!({"arrival_time": 0.0})),
            "out_of_range",
            Some("arrival_time"),
            "[0.001, 60]",
        ),
        (
            with(json!({"arrival_time": -1.0})),
            "out_of_range",
            Some("arrival_time"),
            "got -1",
        ),
        (
            with(json!({"v_max": 0.0})),
            "out_of_range",
            Some("v_max"),
            "m1",
        ),
        (
            with(json!({"v_max": [500, 500, 500, -1, 500, 500]})),
            "out_of_range",
            Some("v_max"),
            "m4",
        ),
        (
            with(json!({"v_min": 600.0})),
            "out_of_range",
            Some("v_min"),
            "exceeds v_max",
        ),
        (
            with(json!({"v_min": -5.0})),
            "out_of_range",
            Some("v_min"),
            "only pull",
        ),
        (
            with(json!({"potential": big_grid})),
            "out_of_range",
            Some("potential.resolution"),
            "1001×1000",
        ),
        (
            with(json!({"potential": {"x": [0.3, -0.3], "y": [0, 1], "resolution": [2, 2]}})),
            "out_of_range",
            Some("potential.x"),
            "min < max",
        ),
        (
            with(json!({"sample": 4})),
            "invalid_request",
            Some("sample"),
            "unknown field `sample`",
        ),
        (
            with(json!({"k_e": [-500, 0, 0, 0, 0, 0]})),
            "infeasible",
            Some("k_e"),
            "outside [v_min, v_max]",
        ),
        (
            with(json!({"arm": {"muscles": []}})),
            "invalid_arrangement",
            Some("arm.muscles"),
            "exactly six",
        ),
        (
            with(json!({"arm": {"links": [
            {"mass": 1.678, "length": 0.315, "com": 0.1575, "inertia": 0.011, "viscosity": 1.0},
            {"mass": 0.95, "length": 0.234, "com": 0.5, "inertia": 0.004, "viscosity": 1.0}]}})),
            "out_of_range",
            Some("arm.links[1].com"),
            "com",
        ),
    ];
    for (input, code, field, needle) in cases {
        let (status, out) = run(&["plan"], &input);
        assert_eq!(status, 2, "{input} → {out}");
        let err = &out["error"];
        assert_eq!(err["code"], code, "{input} → {out}");
        assert_eq!(err["field"].as_str(), field, "{input} → {out}");
        let message = err["message"].as_str().unwrap();
        assert!(
            message.contains(needle),
            "{input}: message {message:?} lacks {needle:?}"
        );
    }
}

#[test]
fn arrangement_errors_name_the_muscle() {
    let (_, defaults) = run(&["defaults"], "");
    let mut arm = defaults.clone();
    arm["muscles"][3]["origin"]["body"] = json!(7);
    let (status, out) = run(&["plan"], &with(json!({"arm": arm})));
    assert_eq!(status, 2);
    assert_eq!(out["error"]["field"], "arm.muscles[3].origin.body");
    let mut arm = defaults.clone();
    arm["muscles"][4]["insertion"]["body"] = json!(1); // biarticular must reach link 2
    let (_, out) = run(&["plan"], &with(json!({"arm": arm})));
    assert_eq!(out["error"]["code"], "invalid_arrangement");
    assert_eq!(out["error"]["field"], "arm.muscles[4]");
    assert!(
        out["error"]["message"]
            .as_str()
            .unwrap()
            .starts_with("muscle m5")
    );
}

#[test]
fn defaults_round_trip_through_a_request() {
    let (status, defaults) = run(&["defaults"], "");
    assert_eq!(status, 0);
    assert_eq!(defaults["muscles"].as_array().unwrap().len(), 6);
    assert_eq!(defaults["links"][0]["length"], 0.315);
    assert_eq!(defaults["muscles"][2]["origin"]["at"][0], 0.195);
    // Sending the defaults explicitly gives exactly the implicit answer.
    let (_, implicit) = run(&["plan"], &base().to_string());
    let (_, explicit) = run(&["plan"], &with(json!({"arm": defaults})));
    assert_eq!(implicit["tension"], explicit["tension"]);
    assert_eq!(implicit["stability"], explicit["stability"]);
}

#[test]
fn conventional_plan_satisfies_the_paper_identities() {
    let (status, out) = run(
        &["plan"],
        &with(json!({"potential": {"x": [-0.6, 0.6], "y": [0.0, 0.5], "resolution": [7, 6]}})),
    );
    assert_eq!(status, 0, "{out}");
    let v: Vec<f64> = serde_json::from_value(out["tension"].clone()).unwrap();
    assert!(v.iter().all(|&t| t > 0.0 && t <= 500.0));
    // Eq. (12): no torque at the goal — the last sample is the goal.
    let last = out["desired"]["achieved_torques"][3].as_array().unwrap();
    assert!(last.iter().all(|t| t.as_f64().unwrap().abs() < 1e-12));
    assert_eq!(out["optimizer"]["solver"], "none");
    assert!(out["stability"]["stable"].as_bool().unwrap());
    let grid = &out["potential"];
    assert_eq!(grid["values"].as_array().unwrap().len(), 6);
    assert!(grid["values"][0][0].is_null(), "(−0.6, 0) is out of reach");
    // Objective recomputed here from the reported torques (Eq. 17).
    let f: f64 = (0..4)
        .map(|i| {
            let d = &out["desired"];
            let dx = d["torques"][i][0].as_f64().unwrap()
                - d["achieved_torques"][i][0].as_f64().unwrap();
            let dy = d["torques"][i][1].as_f64().unwrap()
                - d["achieved_torques"][i][1].as_f64().unwrap();
            dx.hypot(dy)
        })
        .sum();
    assert!((f - out["optimizer"]["objective"].as_f64().unwrap()).abs() < 1e-12);
}

#[test]
fn a_missing_field_is_named_at_its_full_path() {
    let (status, out) = run(&["plan"], r#"{"start": [0.2, 0.4]}"#);
    assert_eq!(status, 2);
    assert_eq!(out["error"]["code"], "invalid_request");
    assert_eq!(out["error"]["field"], "goal");
    let (_, out) = run(
        &["plan"],
        r#"{"start": [0.2, 0.4], "goal": [0, 0.3], "arm": {"links": [{"mass": 1}]}}"#,
    );
    assert_eq!(out["error"]["field"], "arm.links[0].length");
}

#[test]
fn a_file_that_cannot_be_read_is_a_json_error_with_exit_2() {
    for cmd in ["plan", "batch", "plot path"] {
        let mut args: Vec<&str> = cmd.split(' ').collect();
        args.push("/nonexistent/request.json");
        let (code, body) = run(&args, "");
        assert_eq!(code, 2, "{cmd}");
        let e = &body["error"];
        assert_eq!(
            (e["code"].as_str(), e["field"].as_str()),
            (Some("bad_request"), Some("file")),
            "{cmd}: {body}"
        );
        assert!(
            e["message"]
                .as_str()
                .unwrap()
                .contains("/nonexistent/request.json"),
            "{body}"
        );
    }
}

/// `musculoplan bridge` with `--sink ARG`: its exit code and standard error.
fn bridge_with_sink(sink: &str) -> (i32, String) {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_musculoplan"))
        .args(["bridge", "--server", "ws://127.0.0.1:9", "--rig", "r1"])
        .args(["--sink", sink])
        .env("MUSCULOPLAN_BRIDGE_TOKEN", "a-token-of-twenty-bytes")
        .output()
        .expect("spawn musculoplan");
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8(out.stderr).unwrap(),
    )
}

#[test]
fn a_bad_ros2_sink_exits_2_naming_the_parameter() {
    for (sink, says) in [
        ("ros2://", "topic missing: ros2:///NAMESPACE/NAME"),
        ("ros2://robot/commands", "topic: ros2 sinks take no host"),
        (
            "ros2:///arm/2nd",
            "topic \"/arm/2nd\" has \"2nd\", which starts with a digit",
        ),
        (
            "ros2:///tension_controller/commands?domain=300",
            "domain must be a ROS domain id in 0..=232, not \"300\"",
        ),
    ] {
        let (code, stderr) = bridge_with_sink(sink);
        assert_eq!(code, 2, "{sink}: {stderr}");
        assert!(stderr.contains("invalid sink"), "{sink}: {stderr}");
        assert!(stderr.contains(says), "{sink}: {stderr}");
    }
    // A valid URL in a build without the sink: said, exit 2, before any
    // connection.
    if !cfg!(feature = "ros2") {
        let (code, stderr) = bridge_with_sink("ros2:///tension_controller/commands");
        assert_eq!(code, 2, "{stderr}");
        assert!(stderr.contains("needs the `ros2` feature"), "{stderr}");
    }
}
