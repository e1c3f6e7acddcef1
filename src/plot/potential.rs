//! Figure `potential`: the potential field `P(θ) = (q(θ) − q(θd))ᵀ v` of
//! Eq. (14) over the task space for each method, with the desired and the
//! simulated paths over it (paper Figs. 7, 11).
//!
//! The field is drawn as filled cells (one per grid point, merged along each
//! row where neighbours share a colour band) with contour lines at the band
//! edges; unreachable grid points (`null`) stay blank. Bands are spaced
//! quadratically in `P`, so a bowl `P ∝ r²` gets evenly spaced rings.

use std::collections::HashMap;

use musculoplan_api::{PlanResponse, PotentialGrid};
use plotters::prelude::*;

use super::contour::{band, isolines};
use super::simplify::simplify;
use super::{
    Area, Comparison, Frame, PlotError, Span, bounds, check_finite, desc_style, document,
    draw_legend, equal_aspect, heading, input_label, label_style, palette, rgb, simulation,
    subtitle_style, swatch, tick,
};

/// Size of one method's panel, field and colour bar [px].
const PANEL: (u32, u32) = (580, 550);

/// Panels side by side, at most: three methods take two rows, and the
/// figure stays two panels (1,160 px, as wide as the path figure) wide,
/// so that on a page about 1,000 px wide its smallest text (plotters'
/// 15 px label, written as a 12.1 px font) still shows at 10 px or more.
const COLUMNS: usize = 2;

/// Width of each panel's colour bar, with its labels [px].
const BAR_WIDTH: u32 = 115;

/// Number of colour bands (contour lines sit between them).
pub const BANDS: usize = 12;

const TOLERANCE_PX: f64 = 0.3;

/// The `BANDS − 1` contour levels between `lo` and `hi`, spaced
/// quadratically from `lo`; none if the field is flat.
pub fn levels(lo: f64, hi: f64) -> Vec<f64> {
    let flat = hi - lo <= 1e-12 * hi.abs().max(lo.abs());
    if flat || !(lo.is_finite() && hi.is_finite()) {
        return Vec::new();
    }
    (1..BANDS)
        .map(|k| lo + (hi - lo) * (k as f64 / BANDS as f64).powi(2))
        .collect()
}

/// Anchors of the viridis colour map at 0, 0.1, …, 1 (perceptually uniform,
/// readable in grey scale and by most colour-blind readers).
const VIRIDIS: [(u8, u8, u8); 11] = [
    (0x44, 0x01, 0x54),
    (0x48, 0x24, 0x75),
    (0x41, 0x44, 0x87),
    (0x35, 0x5F, 0x8D),
    (0x2A, 0x78, 0x8E),
    (0x21, 0x91, 0x8C),
    (0x22, 0xA8, 0x84),
    (0x44, 0xBF, 0x70),
    (0x7A, 0xD1, 0x51),
    (0xBD, 0xDF, 0x26),
    (0xFD, 0xE7, 0x25),
];

/// The fill colour of band `k` of [`BANDS`]: viridis at the band's centre.
pub fn band_colour(k: usize) -> (u8, u8, u8) {
    let t = (k.min(BANDS - 1) as f64 + 0.5) / BANDS as f64 * 10.0;
    let i = (t.floor() as usize).min(9);
    let f = t - i as f64;
    let (a, b) = (VIRIDIS[i], VIRIDIS[i + 1]);
    let mix = |a: u8, b: u8| (a as f64 + f * (b as f64 - a as f64)).round() as u8;
    (mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}

/// One panel's data, checked.
struct Panel<'r> {
    name: &'static str,
    colour: (u8, u8, u8),
    response: &'r PlanResponse,
    grid: &'r PotentialGrid,
    trace: Vec<(f64, f64)>,
    /// Reachable values' range.
    range: Span,
    levels: Vec<f64>,
}

fn checked_grid<'r>(
    name: &'static str,
    r: &'r PlanResponse,
) -> Result<(&'r PotentialGrid, Span), PlotError> {
    let g = r
        .potential
        .as_ref()
        .ok_or(PlotError::MissingPotential { method: name })?;
    let bad = |reason: String| PlotError::BadData {
        method: name,
        what: "potential",
        reason,
    };
    let increasing =
        |v: &[f64]| v.windows(2).all(|w| w[0] < w[1]) && v.iter().all(|x| x.is_finite());
    if g.x.len() < 2 || g.y.len() < 2 || !increasing(&g.x) || !increasing(&g.y) {
        return Err(bad(
            "x and y must each hold at least 2 increasing finite coordinates".to_string(),
        ));
    }
    if g.values.len() != g.y.len() || g.values.iter().any(|row| row.len() != g.x.len()) {
        return Err(bad(format!(
            "values must be {} rows of {} (one per y, then x)",
            g.y.len(),
            g.x.len()
        )));
    }
    let reachable = g.values.iter().flatten().flatten().copied();
    if reachable.clone().any(|v| !v.is_finite()) {
        return Err(bad("a value is not finite".to_string()));
    }
    let range = Span::of(reachable).ok_or_else(|| bad("no grid point is reachable".to_string()))?;
    Ok((g, range))
}

/// The potential field of each method (shaped, conventional, tracking
/// in reading order, two to a row; the field of a tracking plan is that of
/// its terminal tension) with its contour lines, colour bar, the desired path
/// and the method's simulated path.
pub fn potential(c: &Comparison) -> Result<String, PlotError> {
    let mut panels = Vec::new();
    for (name, r, colour) in c.methods() {
        let (grid, range) = checked_grid(name, r)?;
        let sim = simulation(name, r)?;
        check_finite(name, "desired.points", &r.desired.points)?;
        panels.push(Panel {
            name,
            colour,
            response: r,
            grid,
            trace: sim.x.iter().map(|p| (p[0], p[1])).collect(),
            range,
            levels: levels(range.lo, range.hi),
        });
    }
    let count = panels.len().max(1);
    let columns = count.min(COLUMNS);
    let rows = count.div_ceil(columns);
    document((PANEL.0 * columns as u32, PANEL.1 * rows as u32), |root| {
        let area = heading(
            root,
            "Potential field P(θ) = (q(θ) − q(θd))ᵀ v over the task space (Eq. 14; cf. Figs. 7, 11) · each panel has its own colour scale",
            c,
        )?;
        let cells = area.split_evenly((rows, columns));
        for ((panel, cell), letter) in panels.iter().zip(cells.iter()).zip('a'..) {
            let w = cell.dim_in_pixel().0;
            let (main, bar) = cell.split_horizontally(w.saturating_sub(BAR_WIDTH));
            draw_field(c, panel, letter, &main)?;
            draw_colour_bar(panel, &bar)?;
        }
        Ok(())
    })
}

fn draw_field(
    c: &Comparison,
    p: &Panel<'_>,
    letter: char,
    area: &Area<'_>,
) -> Result<(), PlotError> {
    let (start, goal) = (c.request.start, c.request.goal);
    let g = p.grid;
    let area = area.titled(
        &format!(
            "({letter}) {}: {}",
            p.name,
            input_label(p.response.method, &c.request)
        ),
        subtitle_style(),
    )?;
    let desired: Vec<(f64, f64)> = std::iter::once((start[0], start[1]))
        .chain(p.response.desired.points.iter().map(|q| (q[0], q[1])))
        .collect();
    let (x, y) = bounds(
        (g.x[0], g.y[0]),
        p.trace
            .iter()
            .copied()
            .chain(desired.iter().copied())
            .chain([(g.x[g.x.len() - 1], g.y[g.y.len() - 1]), (goal[0], goal[1])]),
    );
    let frame = Frame {
        margin: 10,
        x_labels: 48,
        y_labels: 66,
        right: 0,
    };
    let span = frame.plot_span(area.dim_in_pixel());
    let (x, y) = equal_aspect(x.padded(0.02, 0.02), y.padded(0.02, 0.02), span);
    let unit = (x.width() / span.0, y.width() / span.1);
    let mut chart = frame
        .builder(&area)
        .build_cartesian_2d(x.range(), y.range())?;
    chart
        .configure_mesh()
        .disable_mesh()
        .x_desc("x [m]")
        .y_desc("y [m]")
        .x_label_formatter(&tick)
        .y_label_formatter(&tick)
        .label_style(label_style())
        .axis_desc_style(desc_style())
        .draw()?;

    // Cells: grid point (c, r) owns the box between the midpoints to its
    // neighbours (the grid's edge at the border). Runs of one band along a
    // row merge into one box, and a box grows upward while the next row has
    // the same run.
    let mid = |v: &[f64], i: usize, upper: bool| -> f64 {
        match (upper, i) {
            (false, 0) => v[0],
            (false, i) => 0.5 * (v[i - 1] + v[i]),
            (true, i) if i + 1 == v.len() => v[i],
            (true, i) => 0.5 * (v[i] + v[i + 1]),
        }
    };
    // (first column, last column, band) → index into `boxes` of a box
    // that reaches the previous row.
    let mut open: HashMap<(usize, usize, usize), usize> = HashMap::new();
    let mut boxes: Vec<([(f64, f64); 2], usize)> = Vec::new();
    for (r, row) in g.values.iter().enumerate() {
        let (y0, y1) = (mid(&g.y, r, false), mid(&g.y, r, true));
        let mut still_open = HashMap::with_capacity(open.len());
        let mut col = 0;
        while col < row.len() {
            let Some(v) = row[col] else {
                col += 1;
                continue;
            };
            let b = band(&p.levels, v);
            let first = col;
            while col + 1 < row.len() && row[col + 1].is_some_and(|w| band(&p.levels, w) == b) {
                col += 1;
            }
            let key = (first, col, b);
            let i = match open.get(&key) {
                Some(&i) => {
                    boxes[i].0[1].1 = y1;
                    i
                }
                None => {
                    boxes.push((
                        [(mid(&g.x, first, false), y0), (mid(&g.x, col, true), y1)],
                        b,
                    ));
                    boxes.len() - 1
                }
            };
            still_open.insert(key, i);
            col += 1;
        }
        open = still_open;
    }
    let cells = boxes
        .into_iter()
        .map(|(corners, b)| Rectangle::new(corners, rgb(band_colour(b)).filled()));
    chart.draw_series(cells)?;

    let contour = rgb(palette::CONTOUR).mix(0.55).stroke_width(1);
    let mut lines = Vec::new();
    for &level in &p.levels {
        for line in isolines(&g.x, &g.y, &g.values, level) {
            lines.push(PathElement::new(
                simplify(&line, unit, TOLERANCE_PX),
                contour,
            ));
        }
    }
    chart
        .draw_series(lines)?
        .label("contours of P (band edges)")
        .legend(swatch(palette::CONTOUR));

    chart
        .draw_series(std::iter::once(PathElement::new(
            desired.clone(),
            rgb(palette::DESIRED).stroke_width(2),
        )))?
        .label("desired path")
        .legend(swatch(palette::DESIRED));
    chart.draw_series(
        desired[1..]
            .iter()
            .map(|&q| Circle::new(q, 4, rgb(palette::DESIRED).stroke_width(2))),
    )?;
    chart
        .draw_series(LineSeries::new(
            simplify(&p.trace, unit, TOLERANCE_PX),
            rgb(p.colour).stroke_width(3),
        ))?
        .label(format!("{}: simulated", p.name))
        .legend(swatch(p.colour));
    let marker = rgb(palette::MARKER);
    chart.draw_series([
        Circle::new((start[0], start[1]), 6, marker.filled()),
        Circle::new((goal[0], goal[1]), 9, WHITE.stroke_width(3)),
        Circle::new((goal[0], goal[1]), 9, marker.stroke_width(1)),
    ])?;
    draw_legend(&mut chart, SeriesLabelPosition::LowerRight)
}

/// The colour bar: each band's colour between its edges on a `P [J]` axis.
fn draw_colour_bar(p: &Panel<'_>, area: &Area<'_>) -> Result<(), PlotError> {
    // The same heading height as the field's subtitle keeps the axes level.
    let area = area.titled(" ", subtitle_style())?;
    let frame = Frame {
        margin: 10,
        x_labels: 48,
        y_labels: 70,
        right: 0,
    };
    let (lo, hi) = if p.levels.is_empty() {
        (p.range.lo - 0.5, p.range.hi + 0.5)
    } else {
        (p.range.lo, p.range.hi)
    };
    let mut chart = frame.builder(&area).build_cartesian_2d(0.0..1.0, lo..hi)?;
    chart
        .configure_mesh()
        .disable_mesh()
        .disable_x_axis()
        .y_desc("P [J]")
        .y_label_formatter(&tick)
        .label_style(label_style())
        .axis_desc_style(desc_style())
        .draw()?;
    let edges: Vec<f64> = std::iter::once(lo)
        .chain(p.levels.iter().copied())
        .chain(std::iter::once(hi))
        .collect();
    chart.draw_series(
        edges
            .windows(2)
            .enumerate()
            .map(|(k, e)| Rectangle::new([(0.0, e[0]), (1.0, e[1])], rgb(band_colour(k)).filled())),
    )?;
    Ok(())
}
