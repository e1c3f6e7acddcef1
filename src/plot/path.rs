//! Figure `path`: the end-point paths in the task space (paper Figs. 4, 8).

use musculoplan_api::PlanResponse;
use nalgebra::Vector2;
use plotters::prelude::*;

use super::simplify::simplify;
use super::{
    Comparison, Frame, Glyph, PlotError, bounds, check_finite, document, draw_grid, draw_key,
    equal_aspect, heading, mm, palette, rgb, shape_label, simulation,
};
use crate::planner::Model;

/// Figure size [px].
const SIZE: (u32, u32) = (1160, 800);

/// Room for the legend right of the plot [px].
const LEGEND_WIDTH: u32 = 360;

/// Simplification tolerance of the simulated traces [px].
const TOLERANCE_PX: f64 = 0.3;

/// The arm drawn at one pose: shoulder, elbow and hand, and each muscle's
/// two attachment points (Fig. 1).
struct ArmPicture {
    joints: [(f64, f64); 3],
    muscles: [((f64, f64), (f64, f64)); 6],
}

fn tuple(v: Vector2<f64>) -> (f64, f64) {
    (v[0], v[1])
}

impl ArmPicture {
    fn at(model: &Model, theta: [f64; 2]) -> Self {
        let th = Vector2::from(theta);
        let ends = model.muscles.endpoints(&model.arm, &th);
        ArmPicture {
            joints: [
                (0.0, 0.0),
                tuple(model.arm.elbow(&th)),
                tuple(model.arm.forward(&th)),
            ],
            muscles: ends.map(|(o, i)| (tuple(o), tuple(i))),
        }
    }

    fn points(&self) -> impl Iterator<Item = (f64, f64)> + '_ {
        self.joints
            .iter()
            .copied()
            .chain(self.muscles.iter().flat_map(|&(o, i)| [o, i]))
    }
}

/// The desired path as drawn: `x0`, then the samples `x_1..x_n` of Eq. (23)
/// (the last is `xf`); the desired path (of either shape) runs along this
/// straight segment.
fn desired_points(start: [f64; 2], r: &PlanResponse) -> Vec<(f64, f64)> {
    std::iter::once((start[0], start[1]))
        .chain(r.desired.points.iter().map(|p| (p[0], p[1])))
        .collect()
}

/// Desired vs simulated end-point paths of every method, start and goal
/// marked, and the arm with its six muscles at the start pose (faint) and
/// the goal pose; equal scales on x and y.
pub fn path(c: &Comparison) -> Result<String, PlotError> {
    let (start, goal) = (c.request.start, c.request.goal);
    let mut traces = Vec::new();
    for (name, r, colour) in c.methods() {
        let sim = simulation(name, r)?;
        let pts: Vec<(f64, f64)> = sim.x.iter().map(|p| (p[0], p[1])).collect();
        traces.push((name, r, colour, pts));
    }
    let names: Vec<&str> = traces.iter().map(|t| t.0).collect();
    let names = names.join(", ");
    let asked = c.requested()?;
    check_finite("requested", "desired.points", &asked.desired.points)?;
    let desired = desired_points(start, asked);
    let arms = [
        ArmPicture::at(&c.model, asked.start_joint),
        ArmPicture::at(&c.model, asked.goal_joint),
    ];

    let (x, y) = bounds(
        (start[0], start[1]),
        traces
            .iter()
            .flat_map(|t| t.3.iter().copied())
            .chain(desired.iter().copied())
            .chain(arms.iter().flat_map(ArmPicture::points))
            .chain([(goal[0], goal[1])]),
    );
    let (x, y) = (x.padded(0.05, 0.05), y.padded(0.05, 0.05));

    document(SIZE, |root| {
        let area = heading(
            root,
            &format!("End-point paths: {names} (cf. Figs. 4, 8)"),
            c,
        )?;
        let w = area.dim_in_pixel().0;
        let (area, key_area) = area.split_horizontally(w.saturating_sub(LEGEND_WIDTH));
        let frame = Frame::STANDARD;
        let span = frame.plot_span(area.dim_in_pixel());
        let (x, y) = equal_aspect(x, y, span);
        let unit = (x.width() / span.0, y.width() / span.1);
        let mut chart = frame
            .builder(&area)
            .build_cartesian_2d(x.range(), y.range())?;
        draw_grid(&mut chart, "x [m]", "y [m]")?;

        // The arm under everything else: the start pose faint.
        for (k, arm) in arms.iter().enumerate() {
            let alpha = if k == 0 { 0.4 } else { 0.9 };
            let muscle = rgb(palette::MUSCLE).mix(alpha).stroke_width(2);
            chart.draw_series(
                arm.muscles
                    .iter()
                    .map(|&(o, i)| PathElement::new(vec![o, i], muscle)),
            )?;
            let link = rgb(palette::LINK).mix(alpha).stroke_width(5);
            chart.draw_series(std::iter::once(PathElement::new(arm.joints.to_vec(), link)))?;
            chart.draw_series(
                arm.joints[..2]
                    .iter()
                    .map(|&p| Circle::new(p, 5, rgb(palette::LINK).mix(alpha).filled())),
            )?;
            chart.draw_series(
                arm.muscles
                    .iter()
                    .flat_map(|&(o, i)| [o, i])
                    .map(|p| Circle::new(p, 2, rgb(palette::MUSCLE).mix(alpha).filled())),
            )?;
        }
        let mut key = vec![
            (
                Glyph::Bar(palette::LINK),
                "arm links at start (faint) and goal".to_string(),
            ),
            (
                Glyph::Bar(palette::MUSCLE),
                "muscles m1–m6 between attachments".to_string(),
            ),
        ];

        chart.draw_series(std::iter::once(PathElement::new(
            desired.clone(),
            rgb(palette::DESIRED).stroke_width(2),
        )))?;
        chart.draw_series(
            desired[1..]
                .iter()
                .map(|&p| Circle::new(p, 4, rgb(palette::DESIRED).stroke_width(2))),
        )?;
        key.push((
            Glyph::Bar(palette::DESIRED),
            format!(
                "desired path ({}), n = {} samples",
                shape_label(c.request.path),
                asked.desired.points.len()
            ),
        ));

        for (name, r, colour, pts) in &traces {
            chart.draw_series(LineSeries::new(
                simplify(pts, unit, TOLERANCE_PX),
                rgb(*colour).stroke_width(3),
            ))?;
            key.push((
                Glyph::Bar(*colour),
                match &r.metrics {
                    Some(m) => format!("{name}: max deviation {}", mm(m.max_deviation)),
                    None => format!("{name}: simulated"),
                },
            ));
        }

        let marker = rgb(palette::MARKER);
        chart.draw_series([
            Circle::new((start[0], start[1]), 6, marker.filled()),
            Circle::new((goal[0], goal[1]), 9, marker.stroke_width(2)),
            Circle::new((goal[0], goal[1]), 2, marker.filled()),
        ])?;
        key.push((
            Glyph::Dot(palette::MARKER),
            format!("start x0 = [{:.3}, {:.3}] m", start[0], start[1]),
        ));
        key.push((
            Glyph::Ring(palette::MARKER),
            format!("goal xf = [{:.3}, {:.3}] m", goal[0], goal[1]),
        ));
        draw_key(&key_area, &key)
    })
}
