//! The SVG figures, parsed back with an XML parser and checked against the
//! planner's responses: the right series, axis labels with units, and drawn
//! coordinates that match the data once mapped through the chart's own tick
//! labels (what a reader of the figure sees), not through the renderer's
//! internals.

use std::io::Write;
use std::process::{Command, Stdio};

use musculoplan::plot::palette::{self, hex};
use musculoplan::plot::{self, Comparison, PlotError, PlotKind};
use musculoplan::scenarios;
use musculoplan_api::{Bound, GridSpec, PathShape, PlanRequest};
use nalgebra::Vector2;

// ---------------------------------------------------------------------------
// A small reader of plotters' SVG.

#[derive(Debug, Clone)]
struct Polyline {
    stroke: String,
    points: Vec<(f64, f64)>,
}

#[derive(Debug, Clone, Copy)]
struct Rect {
    x: f64,
    y: f64,
    w: f64,
    h: f64,
}

impl Rect {
    /// Whether `p` lies inside with at least `margin` pixels to spare.
    fn contains(&self, p: (f64, f64), margin: f64) -> bool {
        p.0 >= self.x + margin
            && p.0 <= self.x + self.w - margin
            && p.1 >= self.y + margin
            && p.1 <= self.y + self.h - margin
    }
}

#[derive(Debug, Clone)]
struct Text {
    x: f64,
    y: f64,
    anchor: String,
    dy: String,
    content: String,
}

#[derive(Debug, Clone)]
struct Circle {
    cx: f64,
    cy: f64,
    fill: String,
}

struct Svg {
    width: f64,
    polylines: Vec<Polyline>,
    rects: Vec<(Rect, String)>,
    texts: Vec<Text>,
    circles: Vec<Circle>,
    elements: Vec<String>,
}

fn num(node: &roxmltree::Node, attr: &str) -> f64 {
    node.attribute(attr)
        .unwrap_or_else(|| panic!("<{}> without {attr}", node.tag_name().name()))
        .parse()
        .unwrap()
}

impl Svg {
    fn parse(text: &str) -> Svg {
        let doc = roxmltree::Document::parse(text).expect("well-formed XML");
        let root = doc.root_element();
        assert_eq!(root.tag_name().name(), "svg");
        assert_eq!(
            root.tag_name().namespace(),
            Some("http://www.w3.org/2000/svg")
        );
        let mut svg = Svg {
            width: num(&root, "width"),
            polylines: vec![],
            rects: vec![],
            texts: vec![],
            circles: vec![],
            elements: vec![],
        };
        for n in root.descendants().filter(|n| n.is_element()) {
            svg.elements.push(n.tag_name().name().to_string());
            // Nothing may point outside the document.
            for a in n.attributes() {
                assert!(
                    !a.name().contains("href"),
                    "{} has {}",
                    n.tag_name().name(),
                    a.name()
                );
                assert!(!a.value().contains("url("), "{}", a.value());
            }
            match n.tag_name().name() {
                "polyline" => svg.polylines.push(Polyline {
                    stroke: n.attribute("stroke").unwrap().to_string(),
                    points: n
                        .attribute("points")
                        .unwrap()
                        .split_whitespace()
                        .map(|p| {
                            let (x, y) = p.split_once(',').unwrap();
                            (x.parse().unwrap(), y.parse().unwrap())
                        })
                        .collect(),
                }),
                "rect" => svg.rects.push((
                    Rect {
                        x: num(&n, "x"),
                        y: num(&n, "y"),
                        w: num(&n, "width"),
                        h: num(&n, "height"),
                    },
                    n.attribute("fill").unwrap().to_string(),
                )),
                "circle" => svg.circles.push(Circle {
                    cx: num(&n, "cx"),
                    cy: num(&n, "cy"),
                    fill: n.attribute("fill").unwrap().to_string(),
                }),
                "text" => {
                    assert_eq!(n.attribute("font-family"), Some("sans-serif"));
                    svg.texts.push(Text {
                        x: num(&n, "x"),
                        y: num(&n, "y"),
                        anchor: n.attribute("text-anchor").unwrap().to_string(),
                        dy: n.attribute("dy").unwrap().to_string(),
                        content: n.text().unwrap_or("").trim().to_string(),
                    })
                }
                _ => {}
            }
        }
        svg
    }

    fn lines(&self, colour: (u8, u8, u8)) -> Vec<&Polyline> {
        self.polylines
            .iter()
            .filter(|p| p.stroke == hex(colour))
            .collect()
    }

    fn has_text(&self, needle: &str) -> bool {
        self.texts.iter().any(|t| t.content.contains(needle))
    }

    /// Bottom tick labels (centred under their tick), grouped by row.
    fn x_tick_rows(&self) -> Vec<Vec<(f64, f64, f64)>> {
        group(
            self.texts
                .iter()
                .filter(|t| t.anchor == "middle" && t.dy == "0.76em")
                .filter_map(|t| t.content.parse::<f64>().ok().map(|v| (t.y, t.x, v))),
        )
    }

    /// Left tick labels (right-aligned, vertically centred), grouped by column.
    fn y_tick_columns(&self) -> Vec<Vec<(f64, f64, f64)>> {
        group(
            self.texts
                .iter()
                .filter(|t| t.anchor == "end" && t.dy == "0.5ex")
                .filter_map(|t| t.content.parse::<f64>().ok().map(|v| (t.x, t.y, v))),
        )
    }
}

/// Groups `(key, pixel, value)` by equal key, sorted by key.
fn group(items: impl Iterator<Item = (f64, f64, f64)>) -> Vec<Vec<(f64, f64, f64)>> {
    let mut out: Vec<Vec<(f64, f64, f64)>> = Vec::new();
    let mut items: Vec<_> = items.collect();
    items.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.total_cmp(&b.1)));
    for it in items {
        match out.last_mut() {
            Some(g) if g[0].0 == it.0 => g.push(it),
            _ => out.push(vec![it]),
        }
    }
    out
}

/// A linear data → pixel map fitted to tick labels (least squares); the
/// labels must sit on it to within pixel rounding.
#[derive(Debug, Clone, Copy)]
struct Axis {
    slope: f64,
    offset: f64,
}

impl Axis {
    fn fit(ticks: &[(f64, f64, f64)]) -> Axis {
        assert!(ticks.len() >= 3, "too few tick labels: {ticks:?}");
        let n = ticks.len() as f64;
        let (sv, sp) = ticks.iter().fold((0.0, 0.0), |a, t| (a.0 + t.2, a.1 + t.1));
        let (mv, mp) = (sv / n, sp / n);
        let (num, den) = ticks.iter().fold((0.0, 0.0), |a, t| {
            (a.0 + (t.2 - mv) * (t.1 - mp), a.1 + (t.2 - mv).powi(2))
        });
        let axis = Axis {
            slope: num / den,
            offset: mp - num / den * mv,
        };
        for t in ticks {
            assert!(
                (axis.px(t.2) - t.1).abs() < 1.0,
                "tick {} at {} px, fit {}",
                t.2,
                t.1,
                axis.px(t.2)
            );
        }
        axis
    }

    fn px(&self, v: f64) -> f64 {
        self.slope * v + self.offset
    }

    fn value(&self, px: f64) -> f64 {
        (px - self.offset) / self.slope
    }
}

#[derive(Debug, Clone, Copy)]
struct Chart {
    x: Axis,
    y: Axis,
}

impl Chart {
    fn px(&self, p: (f64, f64)) -> (f64, f64) {
        (self.x.px(p.0), self.y.px(p.1))
    }

    fn data(&self, p: (f64, f64)) -> (f64, f64) {
        (self.x.value(p.0), self.y.value(p.1))
    }
}

fn dist(a: (f64, f64), b: (f64, f64)) -> f64 {
    ((a.0 - b.0).powi(2) + (a.1 - b.1).powi(2)).sqrt()
}

fn segment_distance(p: (f64, f64), a: (f64, f64), b: (f64, f64)) -> f64 {
    let (dx, dy) = (b.0 - a.0, b.1 - a.1);
    let len2 = dx * dx + dy * dy;
    let t = if len2 > 0.0 {
        (((p.0 - a.0) * dx + (p.1 - a.1) * dy) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    dist(p, (a.0 + t * dx, a.1 + t * dy))
}

fn distance_to(p: (f64, f64), line: &[(f64, f64)]) -> f64 {
    if line.len() == 1 {
        return dist(p, line[0]);
    }
    line.windows(2)
        .map(|w| segment_distance(p, w[0], w[1]))
        .fold(f64::INFINITY, f64::min)
}

/// plotters floors pixel coordinates (< 1 px per axis; the tick-label fit
/// absorbs half of it), plus the renderer's 0.3 px simplification.
const TOL_PX: f64 = 1.5;

/// Every data point, mapped, lies on the drawn line; and the line starts and
/// ends where the data does.
fn assert_traces(chart: &Chart, line: &Polyline, data: &[(f64, f64)], what: &str) {
    assert!(
        line.points.len() >= 2,
        "{what}: {} points",
        line.points.len()
    );
    assert!(line.points.len() <= data.len());
    for (i, &p) in data.iter().enumerate() {
        let d = distance_to(chart.px(p), &line.points);
        assert!(
            d <= TOL_PX,
            "{what}: sample {i} {p:?} is {d:.2} px from the drawn line"
        );
    }
    assert!(
        dist(line.points[0], chart.px(data[0])) <= TOL_PX,
        "{what}: first point"
    );
    assert!(
        dist(
            *line.points.last().unwrap(),
            chart.px(*data.last().unwrap())
        ) <= TOL_PX,
        "{what}: last point"
    );
}

fn check_common(svg: &Svg, units: &[&str]) {
    assert!(
        !svg.elements.iter().any(|e| e == "image"),
        "no raster images"
    );
    for u in units {
        assert!(svg.has_text(u), "axis label `{u}` missing");
    }
    // Every element is one plotters writes: no scripts, no foreign objects.
    for e in &svg.elements {
        assert!(
            [
                "svg", "rect", "polyline", "polygon", "line", "circle", "text"
            ]
            .contains(&e.as_str()),
            "unexpected <{e}>"
        );
    }
}

fn fig4(kind: PlotKind) -> Comparison {
    let mut req = scenarios::get("fig4").unwrap();
    // A shorter step keeps the test quick; the figure draws what it gets.
    req.simulate = Some(musculoplan_api::Simulate::Options(
        musculoplan_api::SimulateOptions {
            duration: 4.0,
            dt: 0.002,
            ..Default::default()
        },
    ));
    Comparison::plan(kind, &req).unwrap()
}

fn trace(
    r: &musculoplan_api::PlanResponse,
    f: impl Fn(f64, [f64; 2]) -> (f64, f64),
) -> Vec<(f64, f64)> {
    let sim = r.simulation.as_ref().unwrap();
    sim.t.iter().zip(&sim.x).map(|(&t, &x)| f(t, x)).collect()
}

// ---------------------------------------------------------------------------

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

/// The two panels of a time-series figure, `x` then `y`: each one's chart
/// (fitted to its own tick labels) and the pixel rows above which and
/// below which its polylines lie.
fn timeseries_panels(svg: &Svg) -> [(Chart, f64, f64); 2] {
    let rows = svg.x_tick_rows();
    assert_eq!(rows.len(), 2);
    let cols = svg.y_tick_columns();
    assert_eq!(cols.len(), 1, "both panels' y labels share one column");
    [0, 1].map(|axis| {
        let row_y = rows[axis][0].0;
        let above = if axis == 0 { 0.0 } else { rows[0][0].0 };
        let ticks: Vec<_> = cols[0]
            .iter()
            .copied()
            .filter(|t| t.1 > above && t.1 < row_y)
            .collect();
        let chart = Chart {
            x: Axis::fit(&rows[axis]),
            y: Axis::fit(&ticks),
        };
        (chart, above, row_y)
    })
}

/// A rest-to-rest time profile: the fraction of the way at `s = t/T`, and
/// its derivative in `s`.
type Profile = fn(f64) -> (f64, f64);

/// The paper's cubic, Eq. (22).
const CUBIC: Profile = |s| (3.0 * s * s - 2.0 * s.powi(3), 6.0 * s * (1.0 - s));

/// The minimum-jerk quintic.
const QUINTIC: Profile = |s| {
    (
        10.0 * s.powi(3) - 15.0 * s.powi(4) + 6.0 * s.powi(5),
        30.0 * s * s * (1.0 - s).powi(2),
    )
};

/// Every vertex of `line` lies on `from + (to − from)·profile(t/T)`, held at
/// `to` after `T`.
fn assert_profile(
    chart: &Chart,
    line: &Polyline,
    (from, to): (f64, f64),
    arrival: f64,
    profile: Profile,
) {
    for &p in &line.points {
        let (t, _) = chart.data(p);
        let s = (t / arrival).clamp(0.0, 1.0);
        let (fraction, rate) = profile(s);
        let expect = from + (to - from) * fraction;
        // Compare in pixels: the vertex, and the curve at the vertex's
        // own (rounded) time, within rounding of both coordinates.
        let slope = (to - from) * rate / arrival;
        let tol = TOL_PX + (slope * chart.y.slope / chart.x.slope).abs();
        assert!(
            (chart.y.px(expect) - p.1).abs() <= tol,
            "t = {t}: {p:?} = {:?} vs {expect} (tol {tol} px, {chart:?})",
            chart.data(p)
        );
    }
}

#[test]
fn timeseries_figure_has_x_and_y_panels_with_the_band_and_the_cubic() {
    let c = fig4(PlotKind::Timeseries);
    let text = plot::timeseries(&c).unwrap();
    assert!(text.len() < 60_000, "{} bytes", text.len());
    let svg = Svg::parse(&text);
    check_common(&svg, &["t [s]", "x [m]", "y [m]"]);
    for colour in [
        palette::SHAPED,
        palette::CONVENTIONAL,
        palette::TRACKING,
        palette::DESIRED,
    ] {
        assert_eq!(svg.lines(colour).len(), 2, "one per panel");
    }
    let (x0, xf) = (Vector2::new(0.2, 0.4), Vector2::new(-0.2, 0.2));
    let half_band = 0.05 * (xf - x0).norm();
    let t_end = c
        .shaped
        .as_ref()
        .unwrap()
        .simulation
        .as_ref()
        .unwrap()
        .t
        .last()
        .copied()
        .unwrap();
    for (axis, (chart, above, row_y)) in timeseries_panels(&svg).into_iter().enumerate() {
        // Polylines of this panel lie between its top and its axis row.
        let in_panel = |l: &&Polyline| l.points.iter().all(|p| p.1 > above && p.1 < row_y);
        for (r, colour) in [
            (c.shaped.as_ref().unwrap(), palette::SHAPED),
            (c.conventional.as_ref().unwrap(), palette::CONVENTIONAL),
            (c.tracking.as_ref().unwrap(), palette::TRACKING),
        ] {
            let lines: Vec<_> = svg.lines(colour).into_iter().filter(in_panel).collect();
            assert_eq!(lines.len(), 1);
            assert_traces(&chart, lines[0], &trace(r, |t, x| (t, x[axis])), "trace");
        }
        // The desired curve is Eq. (22), held at xf after T.
        let desired: Vec<_> = svg
            .lines(palette::DESIRED)
            .into_iter()
            .filter(in_panel)
            .collect();
        assert_eq!(desired.len(), 1);
        assert_profile(&chart, desired[0], (x0[axis], xf[axis]), 0.5, CUBIC);
        let last = desired[0].points.last().unwrap();
        assert!(dist(*last, chart.px((t_end, xf[axis]))) <= TOL_PX);
        // The 5% band: xf ± 5% |xf − x0| over the whole horizon.
        let band: Vec<_> = svg
            .rects
            .iter()
            .filter(|(r, f)| *f == hex(palette::LIMIT) && r.y > above && r.y < row_y && r.w > 100.0)
            .collect();
        assert_eq!(band.len(), 1, "one band per panel");
        let (r, _) = band[0];
        assert!((chart.y.px(xf[axis] + half_band) - r.y).abs() <= TOL_PX);
        assert!((chart.y.px(xf[axis] - half_band) - (r.y + r.h)).abs() <= TOL_PX);
        assert!(
            (chart.x.px(0.0) - r.x).abs() <= TOL_PX
                && (chart.x.px(t_end) - (r.x + r.w)).abs() <= TOL_PX
        );
    }
    let ts = c
        .shaped
        .as_ref()
        .unwrap()
        .metrics
        .as_ref()
        .unwrap()
        .settling_time
        .unwrap();
    assert!(svg.has_text(&format!("shaped, settles (5%) at {ts:.2} s")));
    assert!(svg.has_text("desired x_d(t) (cubic, Eq. 22), T = 0.5 s"));
    // Three legend entries, one per method, each in its colour.
    for (name, colour) in [
        ("shaped", palette::SHAPED),
        ("conventional", palette::CONVENTIONAL),
        ("tracking", palette::TRACKING),
    ] {
        assert!(
            svg.texts
                .iter()
                .any(|t| t.content.starts_with(&format!("{name}, "))),
            "{name} legend entry"
        );
        assert!(
            svg.rects.iter().any(|(_, f)| *f == hex(colour)),
            "{name} swatch"
        );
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

/// Bilinear interpolation of the grid at `(x, y)`, and the spread of the
/// four corners of its square.
fn interpolate(g: &musculoplan_api::PotentialGrid, x: f64, y: f64) -> Option<(f64, f64)> {
    let c = g.x.windows(2).position(|w| w[0] <= x && x <= w[1])?;
    let r = g.y.windows(2).position(|w| w[0] <= y && y <= w[1])?;
    let v = [
        g.values[r][c]?,
        g.values[r][c + 1]?,
        g.values[r + 1][c]?,
        g.values[r + 1][c + 1]?,
    ];
    let (s, t) = (
        (x - g.x[c]) / (g.x[c + 1] - g.x[c]),
        (y - g.y[r]) / (g.y[r + 1] - g.y[r]),
    );
    let p = (1.0 - t) * ((1.0 - s) * v[0] + s * v[1]) + t * ((1.0 - s) * v[2] + s * v[3]);
    let spread = v.iter().fold(f64::NEG_INFINITY, |a, &b| a.max(b))
        - v.iter().fold(f64::INFINITY, |a, &b| a.min(b));
    Some((p, spread))
}

#[test]
fn potential_figure_cells_contours_and_paths_match_the_grid() {
    let c = fig4(PlotKind::Potential);
    let text = plot::potential(&c).unwrap();
    assert!(text.len() < 400_000, "{} bytes", text.len());
    let svg = Svg::parse(&text);
    check_common(&svg, &["x [m]", "y [m]", "P [J]"]);
    assert_eq!(svg.lines(palette::SHAPED).len(), 1);
    assert_eq!(svg.lines(palette::CONVENTIONAL).len(), 1);
    assert_eq!(svg.lines(palette::TRACKING).len(), 1);
    assert_eq!(svg.lines(palette::DESIRED).len(), 3);
    for title in [
        "(a) shaped: optimised k_e (Eq. 17)",
        "(b) conventional: k_e = 50·1 (Eq. 28)",
        "(c) tracking: α(t) along the path, then the shaped tension",
    ] {
        assert!(svg.has_text(title), "{title}");
    }

    let rows = svg.x_tick_rows();
    assert_eq!(rows.len(), 1, "one row of x labels across the panels");
    let cols = svg.y_tick_columns();
    assert_eq!(cols.len(), 6, "field and colour bar, per method");
    // One panel per method, side by side.
    let panel = svg.width / 3.0;
    let band_fills: Vec<String> = (0..plot::BANDS)
        .map(|k| hex(plot::band_colour(k)))
        .collect();
    let mut checked = 0;
    for (k, (r, colour)) in [
        (c.shaped.as_ref().unwrap(), palette::SHAPED),
        (c.conventional.as_ref().unwrap(), palette::CONVENTIONAL),
        (c.tracking.as_ref().unwrap(), palette::TRACKING),
    ]
    .into_iter()
    .enumerate()
    {
        let g = r.potential.as_ref().unwrap();
        let (lo_px, hi_px) = (panel * k as f64, panel * (k + 1) as f64);
        let xs: Vec<_> = rows[0]
            .iter()
            .copied()
            .filter(|t| t.1 > lo_px && t.1 < hi_px)
            .collect();
        let chart = Chart {
            x: Axis::fit(&xs),
            y: Axis::fit(&cols[2 * k]),
        };
        assert!(
            (chart.x.slope + chart.y.slope).abs() < 0.01 * chart.x.slope,
            "equal aspect"
        );
        let bar_axis = Axis::fit(&cols[2 * k + 1]);

        // The colour bar: BANDS rects right of the bar's labels.
        let bar_x = cols[2 * k + 1][0].0;
        let bar: Vec<_> = svg
            .rects
            .iter()
            .filter(|(b, _)| b.x > bar_x && b.x < hi_px)
            .collect();
        assert_eq!(bar.len(), plot::BANDS);
        let band_of = |fill: &str| -> (f64, f64) {
            let (b, _) = bar
                .iter()
                .find(|(_, f)| f == fill)
                .expect("a colour of the bar");
            (bar_axis.value(b.y + b.h), bar_axis.value(b.y))
        };
        let all: Vec<f64> = g.values.iter().flatten().flatten().copied().collect();
        let (pmin, pmax) = all
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |a, &v| {
                (a.0.min(v), a.1.max(v))
            });
        let scale = pmax - pmin;
        let (bottom, _) = band_of(&band_fills[0]);
        let (_, top) = band_of(&band_fills[plot::BANDS - 1]);
        assert!((bottom - pmin).abs() < 0.01 * scale && (top - pmax).abs() < 0.01 * scale);

        // Field cells: each reachable grid point sits in a cell whose colour
        // band holds its value; unreachable points are in no cell.
        let cells: Vec<_> = svg
            .rects
            .iter()
            .filter(|(b, f)| b.x >= lo_px && b.x + b.w < bar_x && band_fills.contains(f))
            .collect();
        assert!(
            cells.len() > 50 && cells.len() < 3000,
            "{} cells",
            cells.len()
        );
        for (ri, row) in g.values.iter().enumerate() {
            for (ci, v) in row.iter().enumerate() {
                let p = chart.px((g.x[ci], g.y[ri]));
                let inside: Vec<_> = cells.iter().filter(|(b, _)| b.contains(p, 1.0)).collect();
                match v {
                    None => assert!(
                        inside.is_empty(),
                        "unreachable ({}, {}) is painted",
                        g.x[ci],
                        g.y[ri]
                    ),
                    Some(v) => {
                        if let [(_, fill)] = inside[..] {
                            let (a, b) = band_of(fill);
                            let eps = 0.01 * scale;
                            assert!(a - eps <= *v && *v <= b + eps, "P = {v} in band [{a}, {b}]");
                            checked += 1;
                        }
                    }
                }
            }
        }

        // Contours: every vertex lies where the field equals a band edge.
        let edges: Vec<f64> = band_fills[1..].iter().map(|f| band_of(f).0).collect();
        let contours: Vec<_> = svg
            .lines(palette::CONTOUR)
            .into_iter()
            .filter(|l| l.points[0].0 > lo_px && l.points[0].0 < hi_px)
            .collect();
        assert!(!contours.is_empty());
        let mut on_level = 0;
        for l in &contours {
            for &q in &l.points {
                let (x, y) = chart.data(q);
                if let Some((p, spread)) = interpolate(g, x, y) {
                    let nearest = edges
                        .iter()
                        .map(|e| (e - p).abs())
                        .fold(f64::INFINITY, f64::min);
                    assert!(
                        nearest <= 0.35 * spread + 0.01 * scale,
                        "contour vertex at P = {p}, nearest level {nearest} away"
                    );
                    on_level += 1;
                }
            }
        }
        assert!(on_level > 100, "{on_level}");

        // This method's simulated path and the desired path over the field.
        assert_traces(
            &chart,
            svg.lines(colour)[0],
            &trace(r, |_, x| (x[0], x[1])),
            "path",
        );
        let desired = svg
            .lines(palette::DESIRED)
            .into_iter()
            .find(|l| l.points[0].0 > lo_px && l.points[0].0 < hi_px)
            .unwrap();
        assert!(dist(desired.points[0], chart.px((0.2, 0.4))) <= TOL_PX);
    }
    assert!(checked > 1000, "{checked} grid points checked");
}

#[test]
fn potential_grids_are_bounded_and_default_when_omitted() {
    let req = scenarios::get("table3-g").unwrap();
    let c = Comparison::plan(PlotKind::Potential, &req).unwrap();
    let g = c.shaped.as_ref().unwrap().potential.as_ref().unwrap();
    let spec = plot::default_grid(req.start, req.goal);
    assert_eq!(
        (g.x.len() as u32, g.y.len() as u32),
        (spec.resolution[0], spec.resolution[1])
    );
    assert!(
        g.x[0] < req.start[0].min(req.goal[0])
            && g.x[g.x.len() - 1] > req.start[0].max(req.goal[0])
    );
    let req = PlanRequest {
        potential: Some(GridSpec {
            x: [-0.4, 0.0],
            y: [0.1, 0.5],
            resolution: [1000, 7],
        }),
        simulate: Some(musculoplan_api::Simulate::Enabled(false)),
        ..req
    };
    let c = Comparison::plan(PlotKind::Potential, &req).unwrap();
    let g = c.conventional.as_ref().unwrap().potential.as_ref().unwrap();
    assert_eq!((g.x.len() as u32, g.y.len()), (plot::MAX_PLOT_GRID, 7));
    assert_eq!(g.x[0], -0.4);
    assert!((g.y[6] - 0.5).abs() < 1e-12);
    assert!(
        c.conventional.as_ref().unwrap().simulation.is_some(),
        "the figure turns the simulation back on"
    );
    assert_eq!(
        c.conventional.as_ref().unwrap().method,
        musculoplan_api::Method::Conventional
    );
    assert_eq!(
        c.shaped.as_ref().unwrap().method,
        musculoplan_api::Method::Shaped
    );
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
