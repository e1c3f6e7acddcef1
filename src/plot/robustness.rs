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

/// Figure size [px]: as wide as the path figure, so that on a page about
/// 1,000 px wide its smallest text (the 15 px label, a 12.1 px font) shows
/// at 10 px or more.
const SIZE: (u32, u32) = (1160, 780);

/// Simplification tolerance of the distribution curves [px].
const TOLERANCE_PX: f64 = 0.3;

/// Vertices of a drawn drift circle.
const CIRCLE_VERTICES: usize = 144;

/// Radius of a dot, half the side of a square end-point marker [px].
const MARKER_PX: i32 = 3;

/// Half the span of a cross marker [px]: past a dot's edge.
const CROSS_PX: i32 = 5;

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

/// Stroke width of a method's lines (drift circle, distribution) [px].
const LINE_PX: u32 = 2;

/// Stroke width of the tracking method's lines [px]: drawn first and wide,
/// so that where its terminal tension is the shaped one (the default) and
/// its lines run on the shaped method's, both show.
const WIDE_LINE_PX: u32 = 6;

/// How a method's end points are marked: a shape of its own as well as a
/// colour, so the clouds stay apart in grey scale too. The tracking
/// method's cross is an outline: over a shaped dot at the same end point,
/// both show.
#[derive(Debug, Clone, Copy)]
enum Marker {
    Dot,
    Square,
    Cross,
}

impl Marker {
    fn glyph(self, colour: (u8, u8, u8)) -> Glyph {
        match self {
            Marker::Dot => Glyph::Dot(colour),
            Marker::Square => Glyph::Square(colour),
            Marker::Cross => Glyph::Cross(colour),
        }
    }

    /// The attributes of a group of these markers in `colour`: filled
    /// shapes, or the cross's strokes.
    fn paint(self, colour: (u8, u8, u8)) -> String {
        let hex = palette::hex(colour);
        match self {
            Marker::Dot | Marker::Square => {
                format!("fill=\"{hex}\" fill-opacity=\"{MARKER_OPACITY}\"")
            }
            Marker::Cross => format!(
                "fill=\"none\" stroke=\"{hex}\" stroke-width=\"1.5\" stroke-opacity=\"{MARKER_OPACITY}\""
            ),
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
            Marker::Cross => format!(
                "<path class=\"end-point\" d=\"M{} {y}h{w}M{x} {}v{w}\"/>\n",
                x - CROSS_PX,
                y - CROSS_PX,
                w = 2 * CROSS_PX
            ),
        }
    }
}

/// One method's plants, checked, in millimetres.
struct Cloud<'a> {
    name: &'static str,
    colour: (u8, u8, u8),
    marker: Marker,
    /// Stroke width of its lines [px].
    width: u32,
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
            LINE_PX,
            &report.methods.shaped,
        ),
        (
            Method::Conventional,
            palette::CONVENTIONAL,
            Marker::Square,
            LINE_PX,
            &report.methods.conventional,
        ),
        (
            Method::Tracking,
            palette::TRACKING,
            Marker::Cross,
            WIDE_LINE_PX,
            &report.methods.tracking,
        ),
    ];
    let mut out = Vec::new();
    for (method, colour, marker, width, study) in methods {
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
            width,
            study,
            ends,
            errors,
            ring,
        });
    }
    Ok(out)
}

/// The clouds in drawing order for their lines: the wide ones first, so
/// that the thin lines over them stay in sight.
fn beneath_first<'c, 'a>(clouds: &'c [Cloud<'a>]) -> Vec<&'c Cloud<'a>> {
    let mut order: Vec<&Cloud<'_>> = clouds.iter().collect();
    order.sort_by_key(|c| std::cmp::Reverse(c.width));
    order
}

/// What the distribution's key says of a cloud's lines: nothing for the
/// usual width.
fn line_note(c: &Cloud<'_>) -> &'static str {
    if c.width > LINE_PX {
        " (wide line)"
    } else {
        ""
    }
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
                format!(" (Monte Carlo {:.2} mm)", m * attachment * 1e6)
            });
            key.push((
                Glyph::Ring(c.colour),
                format!(
                    "{}: linearised 1-σ drift {:.1} mm/mm × {} mm = {:.2} mm{measured}",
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
    for c in beneath_first(clouds) {
        if let Some(r) = c.ring {
            let circle: Vec<(f64, f64)> = (0..=CIRCLE_VERTICES)
                .map(|k| {
                    let a = std::f64::consts::TAU * k as f64 / CIRCLE_VERTICES as f64;
                    (r * a.cos(), r * a.sin())
                })
                .collect();
            chart.draw_series(std::iter::once(PathElement::new(
                circle,
                rgb(c.colour).stroke_width(c.width),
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
            "<g class=\"end-points\" data-method=\"{}\" {}>\n",
            c.name,
            c.marker.paint(c.colour)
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
                    "{}: p50 = {:.3} mm · p90 = {:.3} mm ({n} plants){}",
                    c.name,
                    p.p50 * 1e3,
                    p.p90 * 1e3,
                    line_note(c)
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
    let guide_label = TextStyle::from((FONT, 15).into_font())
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
    for c in beneath_first(clouds)
        .into_iter()
        .filter(|c| !c.errors.is_empty())
    {
        chart.draw_series(std::iter::once(PathElement::new(
            simplify(&staircase(&c.errors, x.hi), unit, TOLERANCE_PX),
            rgb(c.colour).stroke_width(c.width),
        )))?;
        if let Some(p) = c.study.final_error {
            for (v, level) in [(p.p50 * 1e3, 0.5), (p.p90 * 1e3, 0.9)] {
                chart.draw_series(std::iter::once(PathElement::new(
                    vec![(v, 0.0), (v, level)],
                    rgb(c.colour).mix(0.6).stroke_width(c.width / 2),
                )))?;
                chart.draw_series(std::iter::once(Circle::new(
                    (v, level),
                    3 + c.width as i32 / 2,
                    rgb(c.colour).filled(),
                )))?;
            }
        }
    }
    draw_key(&key_area, &key)
}

#[cfg(test)]
mod tests;
