//! The tension figure: bars of the constant tensions against their bounds,
//! and the tracking command per muscle with its terminal hold.

use super::*;

/// The y pixel of the first text that starts with `prefix`.
fn text_y(svg: &Svg, prefix: &str) -> f64 {
    svg.texts
        .iter()
        .find(|t| t.content.starts_with(prefix))
        .unwrap_or_else(|| panic!("no text starting {prefix:?}"))
        .y
}

#[test]
fn tension_figure_bars_match_the_tensions_and_bounds() {
    let mut req = scenarios::get("fig4").unwrap();
    req.v_max = Bound::PerMuscle([500.0, 450.0, 500.0, 400.0, 500.0, 480.0]);
    req.v_min = Bound::Scalar(5.0);
    let c = Comparison::plan(PlotKind::Tension, &req).unwrap();
    assert!(
        c.shaped.as_ref().unwrap().simulation.is_none(),
        "the tension figure needs no simulation"
    );
    let text = plot::tension(&c).unwrap();
    assert!(text.len() < 40_000, "{} bytes", text.len());
    let svg = Svg::parse(&text);
    check_common(&svg, &["tension v [N]", "muscle", "tension α [N]", "t [s]"]);
    // Panel (a), the bars, above panel (b), the tracking command.
    let split = text_y(&svg, "(b) tracking");
    assert!(text_y(&svg, "(a) constant tension") < split);
    let above = |l: &&Polyline| l.points.iter().all(|p| p.1 < split);
    let cols = svg.y_tick_columns();
    assert_eq!(cols.len(), 1, "both panels' y labels share one column");
    let ticks: Vec<_> = cols[0].iter().copied().filter(|t| t.1 < split).collect();
    let y = Axis::fit(&ticks);
    // x tick labels are the muscle names, in order, left to right.
    let mut names: Vec<_> = svg
        .texts
        .iter()
        .filter(|t| t.anchor == "middle" && t.dy == "0.76em")
        .collect();
    names.sort_by(|a, b| a.x.total_cmp(&b.x));
    let names: Vec<_> = names
        .iter()
        .map(|t| t.content.as_str())
        .filter(|s| s.len() == 2 && s.starts_with('m'))
        .collect();
    assert_eq!(names, ["m1", "m2", "m3", "m4", "m5", "m6"]);

    let zero = y.px(0.0);
    let mut centres = Vec::new();
    for (r, colour) in [
        (c.shaped.as_ref().unwrap(), palette::SHAPED),
        (c.conventional.as_ref().unwrap(), palette::CONVENTIONAL),
    ] {
        // Bars stand on zero (the legend swatch does not).
        let mut bars: Vec<Rect> = svg
            .rects
            .iter()
            .filter(|(b, f)| *f == hex(colour) && (b.y + b.h - zero).abs() <= TOL_PX)
            .map(|(b, _)| *b)
            .collect();
        assert_eq!(bars.len(), 6);
        bars.sort_by(|a, b| a.x.total_cmp(&b.x));
        for (j, b) in bars.iter().enumerate() {
            assert!(
                (y.px(r.tension[j]) - b.y).abs() <= TOL_PX,
                "m{}: {} N",
                j + 1,
                r.tension[j]
            );
            assert!(svg.has_text(&format!("{:.1}", r.tension[j])));
        }
        centres.push(bars.iter().map(|b| b.x + 0.5 * b.w).collect::<Vec<_>>());
    }
    // The tracking method's constant tension is its terminal one, drawn
    // in its own panel: no bars of its colour.
    assert!(!svg.rects.iter().any(|(_, f)| *f == hex(palette::TRACKING)));
    // Shaped left of conventional within each muscle's slot, slots in order.
    for j in 0..6 {
        assert!(centres[0][j] < centres[1][j]);
        if j > 0 {
            assert!(centres[1][j - 1] < centres[0][j]);
        }
    }
    // Bounds: v_max as a step line across each muscle's slot (a slot is
    // centred between the muscle's two bars, one pitch wide); v_min flat at 5 N.
    let slot: Vec<f64> = (0..6)
        .map(|j| 0.5 * (centres[0][j] + centres[1][j]))
        .collect();
    let pitch = (slot[5] - slot[0]) / 5.0;
    let upper_lines: Vec<_> = svg
        .lines(palette::LIMIT)
        .into_iter()
        .filter(above)
        .collect();
    assert_eq!(upper_lines.len(), 1);
    let vmax = upper_lines[0];
    assert_eq!(vmax.points.len(), 12);
    let upper = req.v_max.per_muscle();
    for j in 0..6 {
        let [a, b] = [vmax.points[2 * j], vmax.points[2 * j + 1]];
        assert!((a.1 - y.px(upper[j])).abs() <= TOL_PX && (b.1 - y.px(upper[j])).abs() <= TOL_PX);
        assert!((a.0 - (slot[j] - 0.5 * pitch)).abs() <= TOL_PX);
        assert!((b.0 - (slot[j] + 0.5 * pitch)).abs() <= TOL_PX);
    }
    let lower_lines: Vec<_> = svg
        .lines(palette::LIMIT_LOW)
        .into_iter()
        .filter(above)
        .collect();
    assert_eq!(lower_lines.len(), 1);
    assert!(
        lower_lines[0]
            .points
            .iter()
            .all(|p| (p.1 - y.px(5.0)).abs() <= TOL_PX),
        "v_min line at 5 N"
    );
    assert!(svg.has_text("v_max = per muscle") && svg.has_text("v_min = 5 N"));

    // Panel (b) draws each distinct bound once, across the whole time
    // axis, labelled with its muscles when the bounds differ.
    let below = |l: &&Polyline| l.points.iter().all(|p| p.1 > split);
    let ticks: Vec<_> = cols[0].iter().copied().filter(|t| t.1 > split).collect();
    let yb = Axis::fit(&ticks);
    let mut levels: Vec<f64> = svg
        .lines(palette::LIMIT)
        .into_iter()
        .filter(below)
        .map(|l| {
            assert_eq!(l.points.len(), 2);
            assert_eq!(l.points[0].1, l.points[1].1, "horizontal");
            yb.value(l.points[0].1)
        })
        .collect();
    levels.sort_by(f64::total_cmp);
    assert_eq!(levels.len(), 4);
    for (got, want) in levels.iter().zip([400.0, 450.0, 480.0, 500.0]) {
        assert!(
            (yb.px(*got) - yb.px(want)).abs() <= TOL_PX,
            "{got} vs {want}"
        );
    }
    for tag in ["m1, m3, m5", "m2", "m4", "m6"] {
        assert!(svg.texts.iter().any(|t| t.content == tag), "tag {tag}");
    }
    let low: Vec<_> = svg
        .lines(palette::LIMIT_LOW)
        .into_iter()
        .filter(below)
        .collect();
    assert_eq!(low.len(), 1, "one v_min level");
    assert!((low[0].points[0].1 - yb.px(5.0)).abs() <= TOL_PX);
}

#[test]
fn tension_figure_draws_the_tracking_command_per_muscle_with_its_terminal_hold() {
    // Table 3 B (T = 0.08 s) asks for more torque than the bounds allow:
    // the command runs along v_max and v_min for several muscles.
    let req = scenarios::get("table3-b").unwrap();
    let c = Comparison::plan(PlotKind::Tension, &req).unwrap();
    let tracking = c.tracking.as_ref().expect("tracking plans");
    let cmd = tracking.command.as_ref().unwrap();
    let n = cmd.t.len();
    assert_eq!(n, 9, "0, 0.01, …, 0.08 s");
    let svg = Svg::parse(&plot::tension(&c).unwrap());
    check_common(&svg, &["tension α [N]", "t [s]"]);
    let split = text_y(&svg, "(b) tracking α_j(t): 9 instants, Δ = 0.01 s");

    let rows = svg.x_tick_rows();
    assert_eq!(rows.len(), 1, "numbers under panel (b) only");
    let cols = svg.y_tick_columns();
    let ticks: Vec<_> = cols[0].iter().copied().filter(|t| t.1 > split).collect();
    let chart = Chart {
        x: Axis::fit(&rows[0]),
        y: Axis::fit(&ticks),
    };
    let t_end = 0.08 * (1.0 + plot::HOLD_FRACTION);

    // One line per muscle, in its own colour: a vertex per instant at the
    // command's value, then the step at T to the terminal tension (the
    // shaped one: the request names no other) and its hold.
    let shaped = c.shaped.as_ref().unwrap();
    assert_eq!(cmd.terminal, shaped.tension);
    for (j, colour) in palette::MUSCLES.iter().enumerate() {
        let lines = svg.lines(*colour);
        assert_eq!(lines.len(), 1, "m{}", j + 1);
        let line = &lines[0].points;
        assert_eq!(
            line.len(),
            n + 2,
            "m{}: one vertex per instant and two for the hold",
            j + 1
        );
        for (k, (&t, a)) in cmd.t.iter().zip(&cmd.tension).enumerate() {
            let want = chart.px((t, a[j]));
            assert!(
                dist(line[k], want) <= TOL_PX,
                "m{} at t = {t}: {:?} drawn, {want:?} expected",
                j + 1,
                line[k]
            );
        }
        assert!(dist(line[n], chart.px((0.08, cmd.terminal[j]))) <= TOL_PX);
        assert!(dist(line[n + 1], chart.px((t_end, cmd.terminal[j]))) <= TOL_PX);
    }
    // The bounds, across the whole axis; muscles at a bound lie on them.
    let limit = |colour| {
        let lines: Vec<_> = svg
            .lines(colour)
            .into_iter()
            .filter(|l| l.points.iter().all(|p| p.1 > split))
            .collect();
        assert_eq!(lines.len(), 1);
        assert!((lines[0].points[0].0 - chart.x.px(0.0)).abs() <= TOL_PX);
        assert!((lines[0].points[1].0 - chart.x.px(t_end)).abs() <= TOL_PX);
        lines[0].points[0].1
    };
    let (top, bottom) = (limit(palette::LIMIT), limit(palette::LIMIT_LOW));
    assert!((top - chart.y.px(500.0)).abs() <= TOL_PX);
    assert!((bottom - chart.y.px(0.0)).abs() <= TOL_PX);
    let at_bound = cmd
        .tension
        .iter()
        .flatten()
        .filter(|&&a| a >= 500.0 - 1e-9 || a <= 1e-9)
        .count();
    assert!(
        at_bound > 6,
        "{at_bound} (muscle, instant) pairs at a bound"
    );
    // The hold is shaded from T on.
    let hold: Vec<_> = svg
        .rects
        .iter()
        .filter(|(_, f)| *f == hex(palette::HOLD))
        .map(|(r, _)| *r)
        .filter(|r| r.y > split)
        .collect();
    assert_eq!(hold.len(), 2, "the shading and its key swatch");
    let shade = hold.iter().max_by(|a, b| a.h.total_cmp(&b.h)).unwrap();
    assert!((shade.x - chart.x.px(0.08)).abs() <= TOL_PX);
    assert!((shade.x + shade.w - chart.x.px(t_end)).abs() <= TOL_PX);

    // The residual, as the command reports it, and how many instants the
    // bounds keep from the computed torque.
    let worst = cmd.residual.iter().copied().fold(0.0, f64::max);
    let unmet = cmd.residual.iter().filter(|&&r| r > 1e-6).count();
    assert!(unmet > 0 && worst > 1.0, "{unmet} unmet, worst {worst} N m");
    assert!(svg.has_text(&format!(
        "max torque residual {worst:.3} N m · the computed torque is not met at {unmet} of {n} instants"
    )));
    for j in 1..=6 {
        assert!(svg.has_text(&format!("α of m{j}")));
    }
    assert!(svg.has_text("t ≥ T: the shaped tension"));

    // With the tracking method alone, the figure is its command only.
    let alone = Comparison {
        shaped: None,
        conventional: None,
        ..c.clone()
    };
    let svg = Svg::parse(&plot::tension(&alone).unwrap());
    assert!(svg.has_text("Tension command α(t) per muscle of the tracking method"));
    assert!(svg.has_text("tracking α_j(t): 9 instants") && !svg.has_text("(b) "));
    assert!(!svg.has_text("tension v [N]"), "no bars panel");
    for colour in palette::MUSCLES {
        assert_eq!(svg.lines(colour)[0].points.len(), n + 2);
    }
}

#[test]
fn a_long_tracking_command_is_simplified_and_still_passes_every_instant() {
    // 2 s at 1 ms: more instants than the plot has pixels across.
    let mut req = scenarios::get("fig4").unwrap();
    req.method = musculoplan_api::Method::Tracking;
    req.arrival_time = 2.0;
    req.command_dt = Some(0.001);
    let c = Comparison::plan(PlotKind::Tension, &req).unwrap();
    let cmd = c.tracking.as_ref().unwrap().command.as_ref().unwrap();
    assert_eq!(cmd.t.len(), 2001);
    let text = plot::tension(&c).unwrap();
    assert!(text.len() < 60_000, "{} bytes", text.len());
    let svg = Svg::parse(&text);
    let split = text_y(&svg, "(b) tracking α_j(t): 2001 instants, Δ = 0.001 s");
    let cols = svg.y_tick_columns();
    let ticks: Vec<_> = cols[0].iter().copied().filter(|t| t.1 > split).collect();
    let chart = Chart {
        x: Axis::fit(&svg.x_tick_rows()[0]),
        y: Axis::fit(&ticks),
    };
    for (j, colour) in palette::MUSCLES.iter().enumerate() {
        let line = svg.lines(*colour)[0];
        assert!(line.points.len() < 500, "m{}: {}", j + 1, line.points.len());
        let (body, hold) = line.points.split_at(line.points.len() - 2);
        let instants: Vec<(f64, f64)> = cmd
            .t
            .iter()
            .zip(&cmd.tension)
            .map(|(&t, a)| (t, a[j]))
            .collect();
        assert_traces(
            &chart,
            &Polyline {
                stroke: line.stroke.clone(),
                points: body.to_vec(),
            },
            &instants,
            "command",
        );
        assert!(dist(hold[0], chart.px((2.0, cmd.terminal[j]))) <= TOL_PX);
    }
}

#[test]
fn a_tension_at_v_max_keeps_its_label_and_the_bound_clear_of_the_legend() {
    let req = scenarios::get("fig4").unwrap();
    let mut c = Comparison::plan(PlotKind::Tension, &req).unwrap();
    let upper = req.v_max.per_muscle();
    // m6, the rightmost slot under the legend, at its bound for both
    // methods: the tallest bar, its value label and the bound meet there.
    for r in [c.shaped.as_mut(), c.conventional.as_mut()] {
        r.unwrap().tension[5] = upper[5];
    }
    let svg = Svg::parse(&plot::tension(&c).unwrap());
    let split = text_y(&svg, "(b) tracking");
    let legends: Vec<Rect> = svg
        .rects
        .iter()
        .filter(|(b, f)| f == "#FFFFFF" && b.w < 0.9 * svg.width && b.y < split)
        .map(|(b, _)| *b)
        .collect();
    assert_eq!(legends.len(), 1, "panel (a)'s legend");
    let legend = legends[0];
    // A value label stands on its bar, 12 px tall, centred on its text (a
    // y tick may read the same number, right-aligned).
    let label = format!("{:.1}", upper[5]);
    let labels: Vec<&Text> = svg
        .texts
        .iter()
        .filter(|t| t.content == label && t.anchor == "middle" && t.y < split)
        .collect();
    assert_eq!(labels.len(), 2, "both bars' labels");
    for t in labels {
        let half = 0.6 * 12.0 * t.content.len() as f64 / 2.0;
        let (x0, x1, y0, y1) = (t.x - half, t.x + half, t.y - 14.0, t.y + 2.0);
        let apart =
            x1 < legend.x || x0 > legend.x + legend.w || y1 < legend.y || y0 > legend.y + legend.h;
        assert!(
            apart,
            "label at ({}, {}) under the legend {legend:?}",
            t.x, t.y
        );
    }
    let vmax = svg
        .lines(palette::LIMIT)
        .into_iter()
        .find(|l| l.points.iter().all(|p| p.1 < split))
        .unwrap();
    for p in &vmax.points {
        let under = p.0 > legend.x && p.0 < legend.x + legend.w;
        assert!(
            !under || p.1 > legend.y + legend.h,
            "v_max at {p:?} under the legend"
        );
    }
}
