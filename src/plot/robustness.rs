//! Figure `robustness`: what each method's constant tension does on rigs
//! that differ from the model, from the Monte Carlo study of
//! `POST /v1/robustness` (docs/model.md §20). Panel (a) puts every random
//! plant's end point around the goal, with the linearised RMS drift of §19
//! as a circle; panel (b) is the empirical distribution of the final error
//! with its p50 and p90.
//!
//! plotters' SVG backend cannot tag an element, so panel (a)'s frame, the
//! end points and the goal are written by this module after plotters has
//! drawn the rest, each with a `class` (`plot-area`, `end-point`, `goal`):
//! a reader, a stylesheet or a test selects them by name instead of
//! guessing from colours. Their pixels are the chart's own mapping, and
//! they carry presentation attributes only, like plotters' output (the
//! page's Content-Security-Policy allows no inline style).

use musculoplan_api::robustness::{
    MethodStudy, PerturbationSpec, RobustnessReport, RobustnessSpec, SampleRecord,
};
use musculoplan_api::{Method, Metrics, PlanRequest, Solver};
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use super::simplify::simplify;
use super::{
    Area, FONT, Frame, Glyph, PlotError, Span, document, draw_grid, draw_key, equal_aspect,
    key_height, method_name, palette, request_line, rgb, subtitle_style, titled,
};

/// Figure size [px].
const SIZE: (u32, u32) = (1400, 860);

/// Simplification tolerance of the distribution curves [px].
const TOLERANCE_PX: f64 = 0.3;

/// Vertices of a drawn drift circle.
const CIRCLE_VERTICES: usize = 144;

/// Radius of a dot, half the side of a square end-point marker [px].
const MARKER_PX: i32 = 3;

/// Opacity of an end-point marker: where hundreds overlap, the dense core
/// still reads darker than the fringe.
const MARKER_OPACITY: f64 = 0.55;

/// Smallest half-width of panel (a)'s window [mm]: a study without errors
/// (every plant the nominal one) still gets readable axes.
const MIN_HALF_WIDTH_MM: f64 = 0.05;

/// Longest failure reason quoted on the figure [characters].
const REASON_CHARS: usize = 110;

/// The layout of each panel's chart.
const FRAME: Frame = Frame {
    margin: 10,
    x_labels: 48,
    y_labels: 70,
    right: 0,
};

/// How a method's end points are marked: a shape of its own as well as a
/// colour, so the two clouds stay apart in grey scale too.
#[derive(Debug, Clone, Copy)]
enum Marker {
    Dot,
    Square,
}

impl Marker {
    fn glyph(self, colour: (u8, u8, u8)) -> Glyph {
        match self {
            Marker::Dot => Glyph::Dot(colour),
            Marker::Square => Glyph::Square(colour),
        }
    }

    /// The marker's element centred on pixel `(x, y)`.
    fn svg(self, (x, y): (i32, i32)) -> String {
        match self {
            Marker::Dot => {
                format!("<circle class=\"end-point\" cx=\"{x}\" cy=\"{y}\" r=\"{MARKER_PX}\"/>\n")
            }
            Marker::Square => format!(
                "<rect class=\"end-point\" x=\"{}\" y=\"{}\" width=\"{w}\" height=\"{w}\"/>\n",
                x - MARKER_PX,
                y - MARKER_PX,
                w = 2 * MARKER_PX
            ),
        }
    }
}

/// One method's plants, checked, in millimetres.
struct Cloud<'a> {
    name: &'static str,
    colour: (u8, u8, u8),
    marker: Marker,
    study: &'a MethodStudy,
    /// End points of the simulated plants relative to the goal [mm].
    ends: Vec<(f64, f64)>,
    /// Their final errors, ascending [mm].
    errors: Vec<f64>,
    /// Radius of the linearised 1-σ circle, `drift_per_mm × σ` [mm]: with
    /// an attachment error and a stable goal only.
    ring: Option<f64>,
}

/// The metrics and end point of `method` on one plant.
fn outcome(r: &SampleRecord, method: Method) -> (Option<&Metrics>, Option<[f64; 2]>) {
    match method {
        Method::Shaped => (r.shaped.as_ref(), r.end_points.shaped),
        Method::Conventional => (r.conventional.as_ref(), r.end_points.conventional),
        Method::Tracking => (r.tracking.as_ref(), r.end_points.tracking),
    }
}

/// The methods of the study, shaped first (as in every figure), with
/// their plants checked: a simulated plant has metrics and an end point,
/// both finite; a failed one has neither.
fn clouds<'a>(
    goal: [f64; 2],
    attachment: f64,
    report: &'a RobustnessReport,
) -> Result<Vec<Cloud<'a>>, PlotError> {
    let plants = report.plants.as_deref().ok_or(PlotError::MissingSamples)?;
    if plants.len() != report.samples as usize {
        return Err(PlotError::BadData {
            method: "study",
            what: "plants",
            reason: format!("{} records for {} samples", plants.len(), report.samples),
        });
    }
    let methods = [
        (
            Method::Shaped,
            palette::SHAPED,
            Marker::Dot,
            &report.methods.shaped,
        ),
        (
            Method::Conventional,
            palette::CONVENTIONAL,
            Marker::Square,
            &report.methods.conventional,
        ),
        (
            Method::Tracking,
            palette::TRACKING,
            Marker::Dot,
            &report.methods.tracking,
        ),
    ];
    let mut out = Vec::new();
    for (method, colour, marker, study) in methods {
        let Some(study) = study else { continue };
        let name = method_name(method);
        let (mut ends, mut errors) = (Vec::new(), Vec::new());
        for (i, record) in plants.iter().enumerate() {
            let bad = |reason: String| PlotError::BadData {
                method: name,
                what: "plants",
                reason: format!("sample {i}: {reason}"),
            };
            match outcome(record, method) {
                (Some(m), Some(p)) => {
                    let d = ((p[0] - goal[0]) * 1e3, (p[1] - goal[1]) * 1e3);
                    if !(d.0.is_finite() && d.1.is_finite() && m.final_error.is_finite()) {
                        return Err(bad("its end point or final error is not finite".into()));
                    }
                    ends.push(d);
                    errors.push(m.final_error * 1e3);
                }
                (None, None) => {}
                _ => return Err(bad("metrics and end point must come together".into())),
            }
        }
        errors.sort_by(f64::total_cmp);
        let ring = study
            .drift_per_mm
            .filter(|d| attachment > 0.0 && d.is_finite())
            .map(|d| d * attachment * 1e6);
        out.push(Cloud {
            name,
            colour,
            marker,
            study,
            ends,
            errors,
            ring,
        });
    }
    Ok(out)
}

/// Half the side of panel (a)'s window [mm], which is centred on the goal
/// so that the goal sits in the middle and a drift to one side reads as
/// one: every end point and drift circle inside, with a margin.
fn half_width(clouds: &[Cloud<'_>]) -> f64 {
    clouds
        .iter()
        .flat_map(|c| {
            c.ends
                .iter()
                .map(|p| p.0.abs().max(p.1.abs()))
                .chain(c.ring)
        })
        .fold(MIN_HALF_WIDTH_MM, f64::max)
        * 1.1
}

/// A number as written on the figure: at most four decimals, no trailing
/// zeros (0.25, not 0.2500 or 0.25000000000000006).
fn short(v: f64) -> String {
    let s = format!("{v:.4}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s == "-0" { "0".into() } else { s.into() }
}

/// The perturbation as the title states it: the attachment σ always, the
/// others when drawn at all.
fn sigmas(p: &PerturbationSpec) -> String {
    let mut parts = vec![format!("attachment {} mm", short(p.attachment * 1e3))];
    for (name, v) in [
        ("mass", p.mass),
        ("inertia", p.inertia),
        ("viscosity", p.viscosity),
    ] {
        if v > 0.0 {
            parts.push(format!("{name} {} %", short(v * 100.0)));
        }
    }
    if p.length > 0.0 {
        parts.push(format!("length {} mm", short(p.length * 1e3)));
    }
    parts.join(", ")
}

/// Why some (or all) of a method's plants are missing from the figure.
fn failure_note(c: &Cloud<'_>, samples: u32) -> Option<String> {
    let first = c.study.failed.first()?;
    let mut reason: String = first.reason.chars().take(REASON_CHARS).collect();
    if first.reason.chars().count() > REASON_CHARS {
        reason.push('…');
    }
    let how = if c.ends.is_empty() {
        format!("none of the {samples} plants could be simulated, nothing is drawn for it")
    } else {
        format!(
            "{} of {samples} plants could not be simulated and are left out",
            c.study.failed.len()
        )
    };
    Some(format!(
        "{}: {how} (sample {}: {}: {reason})",
        c.name, first.sample, first.code
    ))
}

/// The study drawn: (a) every simulated plant's end point relative to the
/// goal \[mm\], one marker shape and colour per method, with the linearised
/// 1-σ circle of radius `drift_per_mm × σ_attachment` when the attachment
/// σ is positive; (b) the empirical distribution of the final error \[mm\]
/// per method with the report's p50 and p90 marked. `req` is the request
/// the study ran (its goal, perturbation and horizon); the report must
/// hold its sample records. A method whose every plant failed is named in
/// a note and not drawn.
pub fn robustness(req: &PlanRequest, report: &RobustnessReport) -> Result<String, PlotError> {
    let default_spec = RobustnessSpec::default();
    let spec = req.robustness.as_ref().unwrap_or(&default_spec);
    let attachment = spec.perturbation.attachment;
    let clouds = clouds(req.goal, attachment, report)?;
    let title = format!(
        "Robustness over {} random plants (seed {}): σ {}",
        report.samples,
        report.seed,
        sigmas(&spec.perturbation)
    );
    let duration = musculoplan_core::planner::simulation_options(req)
        .unwrap_or_default()
        .duration;
    let solver = match req.solver {
        Solver::Socp => "socp",
        Solver::NelderMead => "nelder_mead",
    };
    let line = format!(
        "{} · each plant simulated for {} s",
        request_line(req, solver),
        short(duration)
    );
    let notes: Vec<String> = clouds
        .iter()
        .filter_map(|c| failure_note(c, report.samples))
        .collect();

    let mut overlay = String::new();
    let mut svg = document(SIZE, |root| {
        let area = titled(root, &title, &line, &notes)?;
        let halves = area.split_evenly((1, 2));
        draw_scatter(&halves[0], &clouds, req.goal, attachment, &mut overlay)?;
        draw_distribution(&halves[1], &clouds)
    })?;
    // plotters ends the document with the closing tag of its root.
    let end = svg.rfind("</svg>").ok_or_else(|| PlotError::Drawing {
        message: "the SVG backend wrote no closing </svg>".to_string(),
    })?;
    svg.insert_str(end, &overlay);
    Ok(svg)
}

/// Panel (a): end points around the goal with the drift circles; the
/// frame, markers and goal go to `overlay` (see the module's notes).
fn draw_scatter(
    area: &Area<'_>,
    clouds: &[Cloud<'_>],
    goal: [f64; 2],
    attachment: f64,
    overlay: &mut String,
) -> Result<(), PlotError> {
    let area = area.titled(
        "(a) End points relative to the goal, one marker per plant",
        subtitle_style(),
    )?;
    let mut key = Vec::new();
    for c in clouds {
        let shown = match (c.ends.len(), c.study.failed.len()) {
            (0, _) => "no plant simulated".to_string(),
            (n, 0) => format!("end points of {n} plants"),
            (n, failed) => format!("end points of {n} plants ({failed} failed)"),
        };
        let unstable = attachment > 0.0 && c.study.drift_per_mm.is_none();
        key.push((
            c.marker.glyph(c.colour),
            format!(
                "{}: {shown}{}",
                c.name,
                if unstable {
                    " · no linearised drift (the goal is not stable)"
                } else {
                    ""
                }
            ),
        ));
        if let (Some(r), Some(d)) = (c.ring, c.study.drift_per_mm) {
            // Both per mm of σ [m per mm]: times σ in mm, in mm.
            let measured = c.study.final_error_rms_per_mm.map_or(String::new(), |m| {
                format!(" (Monte Carlo RMS {:.2} mm)", m * attachment * 1e6)
            });
            key.push((
                Glyph::Ring(c.colour),
                format!(
                    "{}: linearised 1-σ drift, {:.1} mm/mm × {} mm = {:.2} mm{measured}",
                    c.name,
                    d * 1e3,
                    short(attachment * 1e3),
                    r
                ),
            ));
        }
    }
    key.push((
        Glyph::Ring(palette::MARKER),
        format!("goal xf = [{:.3}, {:.3}] m", goal[0], goal[1]),
    ));
    let h = area.dim_in_pixel().1;
    let (chart_area, key_area) = area.split_vertically(h.saturating_sub(key_height(key.len())));

    let half = half_width(clouds);
    let window = Span {
        lo: -half,
        hi: half,
    };
    let (x, y) = equal_aspect(window, window, FRAME.plot_span(chart_area.dim_in_pixel()));
    let mut chart = FRAME
        .builder(&chart_area)
        .build_cartesian_2d(x.range(), y.range())?;
    draw_grid(&mut chart, "Δx = x(end) − xf [mm]", "Δy = y(end) − yf [mm]")?;
    for c in clouds {
        if let Some(r) = c.ring {
            let circle: Vec<(f64, f64)> = (0..=CIRCLE_VERTICES)
                .map(|k| {
                    let a = std::f64::consts::TAU * k as f64 / CIRCLE_VERTICES as f64;
                    (r * a.cos(), r * a.sin())
                })
                .collect();
            chart.draw_series(std::iter::once(PathElement::new(
                circle,
                rgb(c.colour).stroke_width(2),
            )))?;
        }
    }

    let (px, py) = chart.plotting_area().get_pixel_range();
    overlay.push_str(&format!(
        "<rect class=\"plot-area\" x=\"{}\" y=\"{}\" width=\"{}\" height=\"{}\" \
         fill=\"none\" stroke=\"#000000\" stroke-opacity=\"0.4\"/>\n",
        px.start,
        py.start,
        px.end - px.start,
        py.end - py.start
    ));
    for c in clouds {
        overlay.push_str(&format!(
            "<g class=\"end-points\" data-method=\"{}\" fill=\"{}\" fill-opacity=\"{MARKER_OPACITY}\">\n",
            c.name,
            palette::hex(c.colour)
        ));
        for p in &c.ends {
            overlay.push_str(&c.marker.svg(chart.backend_coord(p)));
        }
        overlay.push_str("</g>\n");
    }
    let (gx, gy) = chart.backend_coord(&(0.0, 0.0));
    let marker = palette::hex(palette::MARKER);
    overlay.push_str(&format!(
        "<g class=\"goal\">\n\
         <circle cx=\"{gx}\" cy=\"{gy}\" r=\"9\" fill=\"none\" stroke=\"{marker}\" stroke-width=\"2\"/>\n\
         <circle cx=\"{gx}\" cy=\"{gy}\" r=\"2\" fill=\"{marker}\"/>\n\
         </g>\n"
    ));
    draw_key(&key_area, &key)
}

/// The empirical distribution function of `errors` (ascending) as a
/// staircase from `(0, 0)` to `(x_end, 1)`.
fn staircase(errors: &[f64], x_end: f64) -> Vec<(f64, f64)> {
    let n = errors.len() as f64;
    std::iter::once((0.0, 0.0))
        .chain(
            errors
                .iter()
                .enumerate()
                .flat_map(|(i, &e)| [(e, i as f64 / n), (e, (i + 1) as f64 / n)]),
        )
        .chain(std::iter::once((x_end, 1.0)))
        .collect()
}

/// Panel (b): the distribution of the final error per method, with the
/// report's p50 and p90 (nearest rank, so each sits on its staircase).
fn draw_distribution(area: &Area<'_>, clouds: &[Cloud<'_>]) -> Result<(), PlotError> {
    let area = area.titled(
        "(b) Final error over the simulated plants (empirical distribution)",
        subtitle_style(),
    )?;
    let key: Vec<(Glyph, String)> = clouds
        .iter()
        .map(|c| {
            let text = match (&c.study.final_error, c.errors.len()) {
                (Some(p), n) if n > 0 => format!(
                    "{}: p50 = {:.3} mm · p90 = {:.3} mm ({n} plants)",
                    c.name,
                    p.p50 * 1e3,
                    p.p90 * 1e3
                ),
                _ => format!("{}: no plant simulated", c.name),
            };
            (Glyph::Bar(c.colour), text)
        })
        .collect();
    let h = area.dim_in_pixel().1;
    let (chart_area, key_area) = area.split_vertically(h.saturating_sub(key_height(key.len())));

    let largest = clouds
        .iter()
        .flat_map(|c| {
            c.errors
                .iter()
                .copied()
                .chain(c.study.final_error.iter().map(|p| p.p90 * 1e3))
        })
        .fold(MIN_HALF_WIDTH_MM, f64::max);
    let x = Span {
        lo: 0.0,
        hi: largest * 1.08,
    };
    let y = Span { lo: 0.0, hi: 1.04 };
    let span = FRAME.plot_span(chart_area.dim_in_pixel());
    let unit = (x.width() / span.0, y.width() / span.1);
    let mut chart = FRAME
        .builder(&chart_area)
        .build_cartesian_2d(x.range(), y.range())?;
    draw_grid(
        &mut chart,
        "final error |x(end) − xf| [mm]",
        "fraction of simulated plants",
    )?;
    let guide = BLACK.mix(0.35).stroke_width(1);
    let grey = BLACK.mix(0.6);
    let guide_label = TextStyle::from((FONT, 14).into_font())
        .pos(Pos::new(HPos::Right, VPos::Bottom))
        .color(&grey);
    for (level, label) in [(0.5, "p50"), (0.9, "p90")] {
        chart.draw_series(std::iter::once(PathElement::new(
            vec![(x.lo, level), (x.hi, level)],
            guide,
        )))?;
        chart.draw_series(std::iter::once(Text::new(
            label,
            (x.hi, level),
            guide_label.clone(),
        )))?;
    }
    for c in clouds.iter().filter(|c| !c.errors.is_empty()) {
        chart.draw_series(std::iter::once(PathElement::new(
            simplify(&staircase(&c.errors, x.hi), unit, TOLERANCE_PX),
            rgb(c.colour).stroke_width(2),
        )))?;
        if let Some(p) = c.study.final_error {
            for (v, level) in [(p.p50 * 1e3, 0.5), (p.p90 * 1e3, 0.9)] {
                chart.draw_series(std::iter::once(PathElement::new(
                    vec![(v, 0.0), (v, level)],
                    rgb(c.colour).mix(0.6).stroke_width(1),
                )))?;
                chart.draw_series(std::iter::once(Circle::new(
                    (v, level),
                    4,
                    rgb(c.colour).filled(),
                )))?;
            }
        }
    }
    draw_key(&key_area, &key)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::planner::Model;
    use musculoplan_api::robustness::{
        EndPoints, FailedSample, MethodStudies, Percentiles, RobustnessSpec,
    };

    const GOAL: [f64; 2] = [-0.2, 0.2];

    fn metrics(final_error: f64) -> Metrics {
        Metrics {
            final_error,
            settling_time: Some(1.0),
            max_deviation: 0.01,
            rms_path_error: 0.005,
            peak_speed: 1.0,
            final_speed: 0.0,
            converged: false,
            max_torque_residual: None,
            saturated_fraction: None,
        }
    }

    /// A study of the given end points (`None`: the plant failed).
    fn study(ends: &[Option<[f64; 2]>], drift: Option<f64>) -> MethodStudy {
        let mut errors: Vec<f64> = ends
            .iter()
            .flatten()
            .map(|p| ((p[0] - GOAL[0]).powi(2) + (p[1] - GOAL[1]).powi(2)).sqrt())
            .collect();
        errors.sort_by(f64::total_cmp);
        let rank = |q: f64| errors[((q * errors.len() as f64).ceil() as usize).max(1) - 1];
        let final_error = (!errors.is_empty()).then(|| Percentiles {
            p50: rank(0.5),
            p90: rank(0.9),
            p99: rank(0.99),
            max: errors[errors.len() - 1],
        });
        MethodStudy {
            tension: [50.0; 6],
            convergence_rate: 0.0,
            final_error,
            max_deviation: None,
            rms_path_error: None,
            settling_time: None,
            settled: 0,
            drift_per_mm: drift,
            final_error_rms_per_mm: None,
            failed: ends
                .iter()
                .enumerate()
                .filter(|(_, e)| e.is_none())
                .map(|(i, _)| FailedSample {
                    sample: i as u32,
                    code: "simulation_failed".into(),
                    reason: "simulate: the integrator could not keep the step".into(),
                })
                .collect(),
        }
    }

    fn report(shaped: &[Option<[f64; 2]>], conventional: &[Option<[f64; 2]>]) -> RobustnessReport {
        let plant = Model::from_spec(None).unwrap().to_spec();
        let error = |p: &Option<[f64; 2]>| {
            p.map(|p| metrics(((p[0] - GOAL[0]).powi(2) + (p[1] - GOAL[1]).powi(2)).sqrt()))
        };
        RobustnessReport {
            samples: shaped.len() as u32,
            seed: 3,
            methods: MethodStudies {
                conventional: Some(study(conventional, Some(0.0294))),
                shaped: Some(study(shaped, Some(0.0242))),
                tracking: None,
            },
            plants: Some(
                shaped
                    .iter()
                    .zip(conventional)
                    .map(|(s, c)| SampleRecord {
                        plant: plant.clone(),
                        conventional: error(c),
                        shaped: error(s),
                        tracking: None,
                        end_points: EndPoints {
                            conventional: *c,
                            shaped: *s,
                            tracking: None,
                        },
                    })
                    .collect(),
            ),
        }
    }

    fn request(attachment: f64) -> PlanRequest {
        PlanRequest {
            robustness: Some(RobustnessSpec {
                samples: 4,
                seed: 3,
                perturbation: PerturbationSpec {
                    attachment,
                    ..PerturbationSpec::default()
                },
                ..RobustnessSpec::default()
            }),
            ..PlanRequest::new([0.2, 0.4], GOAL)
        }
    }

    /// End points off to one side of the goal, up to 12 mm away.
    fn lopsided() -> Vec<Option<[f64; 2]>> {
        (0..4)
            .map(|k| Some([GOAL[0] + 0.003 * (k + 1) as f64, GOAL[1] + 0.001 * k as f64]))
            .collect()
    }

    fn attr(n: &roxmltree::Node<'_, '_>, name: &str) -> f64 {
        n.attribute(name).unwrap().parse().unwrap()
    }

    fn has_class(n: &roxmltree::Node<'_, '_>, class: &str) -> bool {
        n.attribute("class") == Some(class)
    }

    /// End-point markers of `method`.
    fn markers(doc: &roxmltree::Document<'_>, method: &str) -> usize {
        doc.descendants()
            .filter(|n| has_class(n, "end-points") && n.attribute("data-method") == Some(method))
            .flat_map(|g| g.children().filter(|n| has_class(n, "end-point")))
            .count()
    }

    fn texts(doc: &roxmltree::Document<'_>) -> Vec<String> {
        doc.descendants()
            .filter(|n| n.has_tag_name("text"))
            .filter_map(|n| n.text().map(|t| t.trim().to_string()))
            .collect()
    }

    #[test]
    fn the_window_is_centred_on_the_goal() {
        let svg = robustness(&request(0.0005), &report(&lopsided(), &lopsided())).unwrap();
        let doc = roxmltree::Document::parse(&svg).unwrap();
        let frame = doc
            .descendants()
            .find(|n| has_class(n, "plot-area"))
            .unwrap();
        let centre = (
            attr(&frame, "x") + 0.5 * attr(&frame, "width"),
            attr(&frame, "y") + 0.5 * attr(&frame, "height"),
        );
        let goal = doc.descendants().find(|n| has_class(n, "goal")).unwrap();
        let ring = goal.children().find(|n| n.has_tag_name("circle")).unwrap();
        assert!((attr(&ring, "cx") - centre.0).abs() <= 1.0, "{centre:?}");
        assert!((attr(&ring, "cy") - centre.1).abs() <= 1.0, "{centre:?}");
        // Every marker inside the frame, and to the right of the goal as
        // the data is.
        let inside = |x: f64, y: f64| {
            x >= attr(&frame, "x")
                && x <= attr(&frame, "x") + attr(&frame, "width")
                && y >= attr(&frame, "y")
                && y <= attr(&frame, "y") + attr(&frame, "height")
        };
        for n in doc.descendants().filter(|n| has_class(n, "end-point")) {
            let (x, y) = if n.has_tag_name("circle") {
                (attr(&n, "cx"), attr(&n, "cy"))
            } else {
                (
                    attr(&n, "x") + MARKER_PX as f64,
                    attr(&n, "y") + MARKER_PX as f64,
                )
            };
            assert!(inside(x, y) && x > centre.0, "marker at ({x}, {y})");
        }
        assert_eq!(markers(&doc, "shaped"), 4);
        assert_eq!(markers(&doc, "conventional"), 4);
    }

    #[test]
    fn the_drift_circle_is_drawn_with_an_attachment_error_only() {
        let closed = |svg: &str, colour: (u8, u8, u8)| {
            let doc = roxmltree::Document::parse(svg).unwrap();
            doc.descendants()
                .filter(|n| n.has_tag_name("polyline"))
                .filter(|n| n.attribute("stroke") == Some(palette::hex(colour).as_str()))
                .filter(|n| {
                    let pts: Vec<&str> =
                        n.attribute("points").unwrap().split_whitespace().collect();
                    pts.len() > 10 && pts.first() == pts.last()
                })
                .count()
        };
        let r = report(&lopsided(), &lopsided());
        let with = robustness(&request(0.0005), &r).unwrap();
        assert_eq!(closed(&with, palette::SHAPED), 1);
        assert_eq!(closed(&with, palette::CONVENTIONAL), 1);
        // 24.2 mm/mm × 0.5 mm.
        assert!(with.contains("= 12.10 mm"), "shaped circle radius");
        let without = robustness(&request(0.0), &r).unwrap();
        assert_eq!(closed(&without, palette::SHAPED), 0);
        assert_eq!(closed(&without, palette::CONVENTIONAL), 0);
    }

    #[test]
    fn a_method_whose_every_plant_failed_is_a_note() {
        let svg = robustness(&request(0.0005), &report(&[None; 4], &lopsided())).unwrap();
        let doc = roxmltree::Document::parse(&svg).unwrap();
        assert_eq!(markers(&doc, "shaped"), 0);
        assert_eq!(markers(&doc, "conventional"), 4);
        let shown = texts(&doc);
        assert!(
            shown
                .iter()
                .any(|t| t.starts_with("shaped: none of the 4 plants could be simulated")),
            "{shown:?}"
        );
        assert!(shown.iter().any(|t| t == "shaped: no plant simulated"));

        // Nothing simulated at all still draws both panels.
        let svg = robustness(&request(0.0005), &report(&[None; 4], &[None; 4])).unwrap();
        let doc = roxmltree::Document::parse(&svg).unwrap();
        assert_eq!(markers(&doc, "shaped") + markers(&doc, "conventional"), 0);
        assert_eq!(
            doc.descendants().filter(|n| has_class(n, "goal")).count(),
            1
        );

        // Some failed: drawn, and counted in a note.
        let mut some = lopsided();
        some[2] = None;
        let svg = robustness(&request(0.0005), &report(&some, &lopsided())).unwrap();
        let doc = roxmltree::Document::parse(&svg).unwrap();
        assert_eq!(markers(&doc, "shaped"), 3);
        assert!(
            texts(&doc)
                .iter()
                .any(|t| t.starts_with("shaped: 1 of 4 plants could not be simulated"))
        );
    }

    #[test]
    fn the_percentile_labels_are_the_reports() {
        let r = report(&lopsided(), &lopsided());
        let svg = robustness(&request(0.0005), &r).unwrap();
        let doc = roxmltree::Document::parse(&svg).unwrap();
        let p = r.methods.shaped.as_ref().unwrap().final_error.unwrap();
        let want = format!(
            "shaped: p50 = {:.3} mm · p90 = {:.3} mm (4 plants)",
            p.p50 * 1e3,
            p.p90 * 1e3
        );
        assert!(texts(&doc).contains(&want), "{want}");
    }

    #[test]
    fn a_report_it_cannot_draw_is_an_error() {
        let mut r = report(&lopsided(), &lopsided());
        r.plants = None;
        assert_eq!(
            robustness(&request(0.0005), &r),
            Err(PlotError::MissingSamples)
        );
        let mut r = report(&lopsided(), &lopsided());
        r.plants.as_mut().unwrap()[1].end_points.shaped = None;
        assert!(matches!(
            robustness(&request(0.0005), &r),
            Err(PlotError::BadData {
                method: "shaped",
                ..
            })
        ));
        let mut r = report(&lopsided(), &lopsided());
        r.plants.as_mut().unwrap()[0].end_points.conventional = Some([f64::NAN, 0.0]);
        assert!(matches!(
            robustness(&request(0.0005), &r),
            Err(PlotError::BadData {
                method: "conventional",
                ..
            })
        ));
    }

    #[test]
    fn numbers_on_the_figure_are_short() {
        assert_eq!(short(0.00025 * 1e3), "0.25");
        assert_eq!(short(5.0), "5");
        assert_eq!(short(-0.00001), "0");
        let p = PerturbationSpec {
            attachment: 0.001,
            mass: 0.1,
            ..PerturbationSpec::default()
        };
        assert_eq!(sigmas(&p), "attachment 1 mm, mass 10 %");
    }
}
