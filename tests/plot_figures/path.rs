//! The path figure: every method's end-point path, the desired path of the
//! requested shape, and the arm, at true scale.

use super::*;
use crate::timeseries::{QUINTIC, assert_profile, timeseries_panels};

#[test]
fn path_figure_draws_every_methods_path_the_desired_path_and_the_arm_at_true_scale() {
    let c = fig4(PlotKind::Path);
    let text = plot::path(&c).unwrap();
    assert!(text.len() < 60_000, "{} bytes", text.len());
    let svg = Svg::parse(&text);
    check_common(&svg, &["x [m]", "y [m]"]);
    assert!(svg.has_text("End-point paths"));

    assert!(svg.has_text("End-point paths: shaped, conventional, tracking"));

    // Series: one polyline per method and for the desired path; the arm's
    // links (one polyline per pose) and 6 muscles per pose.
    assert_eq!(svg.lines(palette::SHAPED).len(), 1);
    assert_eq!(svg.lines(palette::CONVENTIONAL).len(), 1);
    assert_eq!(svg.lines(palette::TRACKING).len(), 1);
    assert_eq!(svg.lines(palette::DESIRED).len(), 1);
    assert!(svg.has_text("desired path (cubic, Eq. 22), n = 4 samples"));
    assert_eq!(svg.lines(palette::LINK).len(), 2);
    assert_eq!(svg.lines(palette::MUSCLE).len(), 12);

    let rows = svg.x_tick_rows();
    let cols = svg.y_tick_columns();
    assert_eq!((rows.len(), cols.len()), (1, 1));
    let chart = Chart {
        x: Axis::fit(&rows[0]),
        y: Axis::fit(&cols[0]),
    };
    // Equal aspect: a metre is as many pixels up as across.
    assert!(chart.y.slope < 0.0);
    assert!(
        (chart.x.slope + chart.y.slope).abs() < 0.01 * chart.x.slope,
        "{chart:?}"
    );

    for (r, colour, name) in [
        (c.shaped.as_ref().unwrap(), palette::SHAPED, "shaped"),
        (
            c.conventional.as_ref().unwrap(),
            palette::CONVENTIONAL,
            "conventional",
        ),
        (c.tracking.as_ref().unwrap(), palette::TRACKING, "tracking"),
    ] {
        assert_traces(
            &chart,
            svg.lines(colour)[0],
            &trace(r, |_, x| (x[0], x[1])),
            name,
        );
        let m = r.metrics.as_ref().unwrap();
        assert!(svg.has_text(&format!(
            "{name}: max deviation {:.0} mm",
            m.max_deviation * 1e3
        )));
    }
    // The desired path: x0, then the samples x_1..x_n (Eq. 23).
    let desired = svg.lines(palette::DESIRED)[0];
    let expect: Vec<(f64, f64)> = std::iter::once((0.2, 0.4))
        .chain(
            c.shaped
                .as_ref()
                .unwrap()
                .desired
                .points
                .iter()
                .map(|p| (p[0], p[1])),
        )
        .collect();
    assert_eq!(desired.points.len(), expect.len());
    for (p, e) in desired.points.iter().zip(&expect) {
        assert!(dist(*p, chart.px(*e)) <= TOL_PX, "{p:?} vs {e:?}");
    }
    // Start marker at x0, goal ring at xf.
    let start = chart.px((0.2, 0.4));
    assert!(
        svg.circles
            .iter()
            .any(|k| k.fill == hex(palette::MARKER) && dist((k.cx, k.cy), start) <= TOL_PX)
    );
    let goal = chart.px((-0.2, 0.2));
    assert!(
        svg.circles
            .iter()
            .any(|k| k.fill == "none" && dist((k.cx, k.cy), goal) <= TOL_PX)
    );

    // Each muscle of each pose is drawn between its two attachment points.
    let muscles = svg.lines(palette::MUSCLE);
    for theta in [
        c.shaped.as_ref().unwrap().start_joint,
        c.shaped.as_ref().unwrap().goal_joint,
    ] {
        let ends = c
            .model
            .muscles
            .endpoints(&c.model.arm, &Vector2::from(theta));
        for (j, (o, i)) in ends.iter().enumerate() {
            let (o, i) = (chart.px((o[0], o[1])), chart.px((i[0], i[1])));
            assert!(
                muscles.iter().any(|l| l.points.len() == 2
                    && dist(l.points[0], o) <= TOL_PX
                    && dist(l.points[1], i) <= TOL_PX),
                "m{} at θ = {theta:?} not drawn",
                j + 1
            );
        }
        // The links: shoulder, elbow, hand.
        let th = Vector2::from(theta);
        let (e, h) = (c.model.arm.elbow(&th), c.model.arm.forward(&th));
        let expect = [(0.0, 0.0), (e[0], e[1]), (h[0], h[1])].map(|p| chart.px(p));
        assert!(svg.lines(palette::LINK).iter().any(|l| {
            l.points.len() == 3
                && l.points
                    .iter()
                    .zip(&expect)
                    .all(|(a, b)| dist(*a, *b) <= TOL_PX)
        }));
    }
}

#[test]
fn figures_draw_the_desired_path_of_the_requested_shape() {
    let mut req = scenarios::get("fig4").unwrap();
    req.path = PathShape::Quintic;
    req.simulate = Some(musculoplan_api::Simulate::Options(
        musculoplan_api::SimulateOptions {
            duration: 2.0,
            dt: 0.002,
            ..Default::default()
        },
    ));
    let c = Comparison::plan(PlotKind::Timeseries, &req).unwrap();
    let svg = Svg::parse(&plot::timeseries(&c).unwrap());
    assert!(svg.has_text("desired x_d(t) (quintic, min. jerk), T = 0.5 s"));
    for (axis, (chart, above, row_y)) in timeseries_panels(&svg).into_iter().enumerate() {
        let desired: Vec<_> = svg
            .lines(palette::DESIRED)
            .into_iter()
            .filter(|l| l.points.iter().all(|p| p.1 > above && p.1 < row_y))
            .collect();
        assert_eq!(desired.len(), 1);
        let (from, to) = (req.start[axis], req.goal[axis]);
        assert_profile(&chart, desired[0], (from, to), 0.5, QUINTIC);
    }

    // The path figure's samples are the quintic's, x_i = x_d(iT/n).
    let svg = Svg::parse(&plot::path(&c).unwrap());
    assert!(svg.has_text("desired path (quintic, min. jerk), n = 4 samples"));
    let chart = Chart {
        x: Axis::fit(&svg.x_tick_rows()[0]),
        y: Axis::fit(&svg.y_tick_columns()[0]),
    };
    let line = &svg.lines(palette::DESIRED)[0].points;
    assert_eq!(line.len(), 5);
    for (i, p) in line.iter().enumerate() {
        let (q, _) = QUINTIC(i as f64 / 4.0);
        let at = |k: usize| req.start[k] + (req.goal[k] - req.start[k]) * q;
        assert!(dist(*p, chart.px((at(0), at(1)))) <= TOL_PX, "sample {i}");
    }
}
