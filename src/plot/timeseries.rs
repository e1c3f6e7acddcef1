//! Figure `timeseries`: `x(t)` and `y(t)` of every method with the desired
//! path and the 5% settling band (paper Figs. 5, 9).

use nalgebra::Vector2;
use plotters::prelude::*;

use super::simplify::simplify;
use super::{
    Comparison, Frame, PlotError, Span, bounds, document, draw_grid, draw_legend, heading, palette,
    rgb, shape_label, simulation, swatch,
};
use crate::trajectory::DesiredPath;

/// Figure size [px].
const SIZE: (u32, u32) = (900, 760);

/// Simplification tolerance of the traces [px].
const TOLERANCE_PX: f64 = 0.3;

/// Points on the drawn desired curve over `[0, T]`.
const DESIRED_POINTS: usize = 200;

/// The settling band of docs/model.md §15: `|x − xf| ≤ 5% of |xf − x0|`.
const SETTLING_FRACTION: f64 = 0.05;

/// `x(t)` (top) and `y(t)` (bottom) of every simulation, the desired path
/// `x_d(t)` of the request's shape (the cubic of Eq. 22 or the minimum-jerk
/// quintic, held at the goal after `T`), and the band
/// `xf ± 5% |xf − x0|` in each coordinate — the projection of the settling
/// disc that the response's `settling_time` uses.
pub fn timeseries(c: &Comparison) -> Result<String, PlotError> {
    let (start, goal) = (c.request.start, c.request.goal);
    let mut traces = Vec::new();
    for (name, r, colour) in c.methods() {
        let sim = simulation(name, r)?;
        traces.push((name, r, colour, sim));
    }
    let t_end = traces
        .iter()
        .filter_map(|t| t.3.t.last().copied())
        .fold(c.request.arrival_time, f64::max);
    let desired_path = DesiredPath {
        start: Vector2::from(start),
        goal: Vector2::from(goal),
        arrival_time: c.request.arrival_time,
        shape: c.request.path,
    };
    let t_desired = c.request.arrival_time.min(t_end);
    let desired: Vec<(f64, Vector2<f64>)> = (0..=DESIRED_POINTS)
        .map(|i| t_desired * i as f64 / DESIRED_POINTS as f64)
        .chain((t_end > t_desired).then_some(t_end))
        .map(|t| (t, desired_path.position(t)))
        .collect();
    let half_band = SETTLING_FRACTION * (desired_path.goal - desired_path.start).norm();

    document(SIZE, |root| {
        let area = heading(root, "End-point position vs time (cf. Figs. 5, 9)", c)?;
        let panels = area.split_evenly((2, 1));
        for (axis, panel) in panels.iter().enumerate() {
            let name = ["x", "y"][axis];
            let (_, values) = bounds(
                (0.0, goal[axis]),
                traces
                    .iter()
                    .flat_map(|tr| tr.3.t.iter().zip(&tr.3.x).map(|(&t, p)| (t, p[axis])))
                    .chain(desired.iter().map(|(t, p)| (*t, p[axis])))
                    .chain([(0.0, goal[axis] - half_band), (0.0, goal[axis] + half_band)]),
            );
            let t = Span { lo: 0.0, hi: t_end };
            let v = values.padded(0.06, 0.01);
            let frame = Frame {
                margin: 10,
                x_labels: 44,
                y_labels: 70,
                right: 0,
            };
            let span = frame.plot_span(panel.dim_in_pixel());
            let unit = (t.width() / span.0, v.width() / span.1);
            let mut chart = frame
                .builder(panel)
                .build_cartesian_2d(t.range(), v.range())?;
            draw_grid(&mut chart, "t [s]", &format!("{name} [m]"))?;
            let labelled = axis == 0;

            let band = chart.draw_series(std::iter::once(Rectangle::new(
                [
                    (0.0, goal[axis] - half_band),
                    (t_end, goal[axis] + half_band),
                ],
                rgb(palette::LIMIT).mix(0.18).filled(),
            )))?;
            if labelled {
                band.label(format!(
                    "goal ± 5% of |xf − x0| (± {:.1} mm)",
                    half_band * 1e3
                ))
                .legend(swatch(palette::LIMIT));
            }
            let d = chart.draw_series(LineSeries::new(
                desired.iter().map(|(t, p)| (*t, p[axis])),
                rgb(palette::DESIRED).stroke_width(2),
            ))?;
            if labelled {
                d.label(format!(
                    "desired x_d(t) ({}), T = {} s",
                    shape_label(c.request.path),
                    c.request.arrival_time
                ))
                .legend(swatch(palette::DESIRED));
            }
            for (method, r, colour, sim) in &traces {
                let pts: Vec<(f64, f64)> = sim
                    .t
                    .iter()
                    .zip(&sim.x)
                    .map(|(&t, p)| (t, p[axis]))
                    .collect();
                let s = chart.draw_series(LineSeries::new(
                    simplify(&pts, unit, TOLERANCE_PX),
                    rgb(*colour).stroke_width(3),
                ))?;
                if labelled {
                    let settle = match r.metrics.as_ref().map(|m| m.settling_time) {
                        Some(Some(ts)) => format!(", settles (5%) at {ts:.2} s"),
                        Some(None) => ", does not settle within the horizon".to_string(),
                        None => String::new(),
                    };
                    s.label(format!("{method}{settle}")).legend(swatch(*colour));
                }
            }
            if labelled {
                draw_legend(&mut chart, SeriesLabelPosition::UpperRight)?;
            }
        }
        Ok(())
    })
}
