//! What the figures do when a comparison fails or the data is missing or
//! broken, and `musculoplan plot` on the command line.

use super::*;

#[test]
fn a_figure_whose_tracking_comparison_fails_draws_the_others_and_says_why() {
    // Shaped and conventional plan at T = 15 ms; the tracking comparison
    // cannot, its default 10 ms command step needing T ≥ 20 ms.
    let mut req = scenarios::get("fig4").unwrap();
    req.arrival_time = 0.015;
    req.simulate = Some(musculoplan_api::Simulate::Options(
        musculoplan_api::SimulateOptions {
            duration: 2.0,
            dt: 0.002,
            ..Default::default()
        },
    ));
    let note =
        "tracking method not shown: the default command_dt = 0.01 s needs arrival_time ≥ 0.02 s";
    for kind in [
        PlotKind::Path,
        PlotKind::Timeseries,
        PlotKind::Tension,
        PlotKind::Potential,
    ] {
        let figure = plot::render(kind, &req).unwrap();
        assert_eq!(
            figure.omitted.as_deref(),
            Some("tracking: out_of_range"),
            "{kind}"
        );
        let svg = Svg::parse(&figure.svg);
        assert!(
            svg.has_text(note),
            "{kind}: the note, with its method named once"
        );
        assert!(svg.lines(palette::TRACKING).is_empty(), "{kind}");
        for m in palette::MUSCLES {
            assert!(svg.lines(m).is_empty(), "{kind}: no command panel");
        }
        let shaped_lines = svg.lines(palette::SHAPED).len();
        let conventional_lines = svg.lines(palette::CONVENTIONAL).len();
        match kind {
            PlotKind::Tension => {
                assert_eq!(svg.width, 900.0);
                assert!(svg.has_text("Tension command v = N(θd) k_e per muscle"));
                assert_eq!(svg.lines(palette::LIMIT).len(), 1, "the bars panel alone");
            }
            PlotKind::Potential => {
                assert_eq!(svg.y_tick_columns().len(), 4, "two panels");
                assert_eq!((shaped_lines, conventional_lines), (1, 1));
            }
            PlotKind::Timeseries => assert_eq!((shaped_lines, conventional_lines), (2, 2)),
            _ => assert_eq!((shaped_lines, conventional_lines), (1, 1)),
        }
    }
    // Asked for, the same failure is the request's error.
    req.method = musculoplan_api::Method::Tracking;
    let e = plot::render(PlotKind::Path, &req).unwrap_err();
    assert_eq!(
        (e.code.as_str(), e.field.as_deref()),
        ("out_of_range", Some("arrival_time"))
    );
    assert!(e.message.starts_with("tracking method: "), "{}", e.message);
}

#[test]
fn missing_or_broken_data_is_a_typed_error_not_a_panic() {
    let mut c = fig4(PlotKind::Path);
    let sim = c.conventional.as_mut().unwrap().simulation.take();
    assert_eq!(
        plot::path(&c),
        Err(PlotError::MissingSimulation {
            method: "conventional"
        })
    );
    assert_eq!(
        plot::timeseries(&c),
        Err(PlotError::MissingSimulation {
            method: "conventional"
        })
    );
    assert!(matches!(
        plot::potential(&c),
        Err(PlotError::MissingPotential { method: "shaped" })
    ));
    assert!(plot::tension(&c).is_ok(), "tensions need no simulation");
    let mut sim = sim.unwrap();
    sim.x[17][1] = f64::NAN;
    c.conventional.as_mut().unwrap().simulation = Some(sim);
    let e = plot::path(&c).unwrap_err();
    assert!(
        matches!(
            e,
            PlotError::BadData {
                method: "conventional",
                what: "simulation.x",
                ..
            }
        ),
        "{e}"
    );
    let wire = e.into_error();
    assert_eq!(wire.code.as_str(), "simulation_failed");
    c.shaped.as_mut().unwrap().tension[3] = f64::INFINITY;
    assert!(matches!(
        plot::tension(&c),
        Err(PlotError::BadData {
            what: "tension",
            ..
        })
    ));

    // So is a tracking command that cannot be drawn.
    let mut t = fig4(PlotKind::Tension);
    let cmd = t.tracking.as_mut().unwrap().command.as_mut().unwrap();
    cmd.tension[3][2] = f64::NAN;
    assert!(matches!(
        plot::tension(&t),
        Err(PlotError::BadData {
            method: "tracking",
            what: "command",
            ..
        })
    ));
    let cmd = t.tracking.as_mut().unwrap().command.as_mut().unwrap();
    cmd.tension[3][2] = 1.0;
    cmd.residual.pop();
    assert!(plot::tension(&t).is_err(), "a residual per instant");

    // A comparison without any planned method is an error, never a panic.
    let mut none = c.clone();
    none.shaped = None;
    none.conventional = None;
    none.tracking = None;
    assert!(matches!(
        plot::path(&none),
        Err(PlotError::BadData {
            what: "response",
            ..
        })
    ));

    // Planner errors come through render with their field.
    let bad = PlanRequest::new([0.2, 0.4], [0.9, 0.2]);
    let e = plot::render(PlotKind::Path, &bad).unwrap_err();
    assert_eq!(
        (e.code.as_str(), e.field.as_deref()),
        ("unreachable", Some("goal"))
    );

    for k in PlotKind::ALL {
        assert_eq!(k.as_str().parse::<PlotKind>(), Ok(k));
        assert_eq!(serde_json::to_string(&k).unwrap(), format!("\"{k}\""));
    }
    assert!(matches!(
        "fig7".parse::<PlotKind>(),
        Err(PlotError::UnknownKind { .. })
    ));
}

#[test]
fn cli_plot_prints_svg_and_fails_like_plan() {
    let run = |args: &[&str], stdin: &str| {
        let mut child = Command::new(env!("CARGO_BIN_EXE_musculoplan"))
            .args(args)
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        // A usage error exits before reading its input.
        let _ = child.stdin.take().unwrap().write_all(stdin.as_bytes());
        let out = child.wait_with_output().unwrap();
        (out.status.code(), String::from_utf8(out.stdout).unwrap())
    };
    let req = serde_json::to_string(&scenarios::get("fig4").unwrap()).unwrap();
    let (code, out) = run(&["plot", "tension"], &req);
    assert_eq!(code, Some(0));
    let svg = Svg::parse(&out);
    // Each bound once in the bars panel and once in the tracking panel.
    assert_eq!(svg.lines(palette::LIMIT).len(), 2);
    assert_eq!(svg.lines(palette::LIMIT_LOW).len(), 2);
    assert_eq!(svg.lines(palette::MUSCLES[0]).len(), 1);
    assert!(svg.has_text("Tension command"));
    let (code, out) = run(
        &["plot", "path"],
        r#"{"start": [0.2, 0.4], "goal": [0.9, 0.2]}"#,
    );
    assert_eq!(code, Some(2));
    let body: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(body["error"]["code"], "unreachable");
    let (code, _) = run(&["plot", "fig7"], &req);
    assert_ne!(code, Some(0));
}
