//! Figure `tension`: the tension commands per muscle against their bounds.
//! Panel (a): the constant tension `v = N(θd) k_e` of the shaped and
//! conventional methods as bars (paper Figs. 6, 10; Eqs. 18–21). Panel
//! (b), when the tracking method planned: its command `α_j(t)`, one line
//! per muscle through the command instants (the command is linear between
//! them), then the step at `T` to the terminal tension and a short stretch
//! of its hold (docs/model.md §22), against the same bounds — a line that
//! runs along a bound is a muscle that saturates there.

use musculoplan_api::{CommandReport, Method, PlanResponse};
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use super::simplify::simplify;
use super::{
    Area, Comparison, FONT, Frame, Glyph, PlotError, Span, desc_style, document, draw_grid,
    draw_key, draw_legend, heading, input_label, label_style, palette, rgb, subtitle_style, swatch,
    terminal_label, tick,
};
use crate::error::Num;
use crate::tracking::SATURATION_RESIDUAL;

/// Width of the figure [px].
const WIDTH: u32 = 900;

/// Height of the bars panel, the whole figure when it is alone [px].
const BARS_HEIGHT: u32 = 560;

/// Height of the tracking command's panel [px].
const COMMAND_HEIGHT: u32 = 480;

/// How far past `T` the command panel draws the terminal hold, as a
/// fraction of `T`: enough to see the step and the level held.
pub const HOLD_FRACTION: f64 = 0.2;

/// Room for the command panel's key, right of its plot [px].
const KEY_WIDTH: u32 = 250;

/// Simplification tolerance of a command with more instants than the plot
/// has pixels across [px]; fewer are drawn vertex for vertex.
const TOLERANCE_PX: f64 = 0.3;

/// Half the width of one bar, and the gap between a muscle's two bars, in
/// muscle slots (a slot is 1 wide).
const BAR: f64 = 0.36;
const GAP: f64 = 0.02;

/// The x extent of the bar of muscle `j` (0-based) for method `m` (0 =
/// shaped, left; 1 = conventional, right).
pub(crate) fn bar_extent(j: usize, m: usize) -> (f64, f64) {
    let x = j as f64;
    if m == 0 {
        (x - BAR, x - GAP)
    } else {
        (x + GAP, x + BAR)
    }
}

/// A method drawn in the figure: name, response, colour.
type Drawn<'r> = (&'static str, &'r PlanResponse, (u8, u8, u8));

/// Bars of `v = N(θd) k_e` per muscle (shaped left, conventional right),
/// with `v_min` and `v_max` drawn per muscle (one step line each); under
/// them, when the tracking method planned, its command `α_j(t)`.
pub fn tension(c: &Comparison) -> Result<String, PlotError> {
    let methods = c.methods();
    for &(name, r, _) in &methods {
        if let Some(j) = r.tension.iter().position(|v| !v.is_finite()) {
            return Err(PlotError::BadData {
                method: name,
                what: "tension",
                reason: format!("m{} is not finite", j + 1),
            });
        }
    }
    // The constant tensions are bars; a command is a panel of its own.
    let constant: Vec<Drawn<'_>> = methods
        .iter()
        .copied()
        .filter(|m| m.1.command.is_none())
        .collect();
    let command = methods
        .iter()
        .find_map(|&(name, r, _)| r.command.as_ref().map(|cmd| Command::checked(name, cmd)))
        .transpose()?;
    // A figure with no command keeps its bars panel, limits only if need be.
    let bars = !constant.is_empty() || command.is_none();
    let height =
        if bars { BARS_HEIGHT } else { 0 } + if command.is_some() { COMMAND_HEIGHT } else { 0 };
    let title = match (bars, command.is_some()) {
        (true, true) => "Tension commands per muscle (cf. Figs. 6, 10)",
        (false, _) => "Tension command α(t) per muscle of the tracking method",
        (true, false) => "Tension command v = N(θd) k_e per muscle (cf. Figs. 6, 10)",
    };

    document((WIDTH, height), |root| {
        let area = heading(root, title, c)?;
        match &command {
            Some(cmd) if bars => {
                let h = area.dim_in_pixel().1;
                let (top, bottom) =
                    area.split_vertically(h * BARS_HEIGHT / (BARS_HEIGHT + COMMAND_HEIGHT));
                draw_bars(c, &constant, &top, Some('a'))?;
                draw_command(c, cmd, &bottom, Some('b'))
            }
            Some(cmd) => draw_command(c, cmd, &area, None),
            None => draw_bars(c, &constant, &area, None),
        }
    })
}

/// `(letter) text`, or `text` alone in a figure of one panel.
fn panel_title(letter: Option<char>, text: &str) -> String {
    match letter {
        Some(l) => format!("({l}) {text}"),
        None => text.to_string(),
    }
}

/// `500 N` when every muscle has the same bound, else `per muscle`.
fn describe(b: &[f64; 6]) -> String {
    if b.iter().all(|&v| v == b[0]) {
        format!("{} N", b[0])
    } else {
        "per muscle".to_string()
    }
}

/// Height of one entry of plotters' legend at the label font [px].
const LEGEND_ROW_PX: f64 = 19.0;

/// The legend's padding and its distance from the plot's top edge [px].
const LEGEND_PAD_PX: f64 = 22.0;

/// Room above a bar for its value label [px].
const VALUE_LABEL_PX: f64 = 16.0;

/// The top of the bars' axis [N]: 30% above the tallest bound or bar, and
/// higher where that would put the legend (`rows` entries at the top right
/// of a plot `height` px tall, from `bottom` N up) over the tallest bound
/// or over the value label of the tallest bar.
fn axis_top(bottom: f64, bound: f64, bar: f64, rows: usize, height: f64) -> f64 {
    let legend = LEGEND_ROW_PX * rows as f64 + LEGEND_PAD_PX;
    // A value drawn `extra` px tall stays below the legend when the share
    // of the axis above it, (top − v) / (top − bottom), is at least g.
    let clear = |v: f64, extra: f64| {
        let g = ((legend + extra) / height).min(0.9);
        (v - g * bottom) / (1.0 - g)
    };
    (1.3 * bound.max(bar).max(1.0))
        .max(clear(bound, 0.0))
        .max(clear(bar, VALUE_LABEL_PX))
}

/// The bars of the constant tensions with the bounds as step lines.
fn draw_bars(
    c: &Comparison,
    methods: &[Drawn<'_>],
    area: &Area<'_>,
    letter: Option<char>,
) -> Result<(), PlotError> {
    let lower = c.request.v_min.per_muscle();
    let upper = c.request.v_max.per_muscle();
    let bottom = methods
        .iter()
        .flat_map(|m| m.1.tension)
        .chain(lower)
        .fold(0.0, f64::min);
    let area = match letter {
        Some(_) => area.titled(
            &panel_title(letter, "constant tension v = N(θd) k_e per method"),
            subtitle_style(),
        )?,
        None => area.clone(),
    };
    let frame = Frame {
        margin: 12,
        x_labels: 56,
        y_labels: 80,
        right: 0,
    };
    let top = axis_top(
        bottom,
        upper.into_iter().fold(0.0, f64::max),
        methods.iter().flat_map(|m| m.1.tension).fold(0.0, f64::max),
        methods.len() + 2,
        frame.plot_span(area.dim_in_pixel()).1,
    );
    let x = -0.5..5.5;
    let mut chart = frame.builder(&area).build_cartesian_2d(x, bottom..top)?;
    let names = muscle_names(c);
    // Ticks fall on whole numbers (a step of 1 over a width of 6 with at
    // most 7 labels): slot j is muscle j.
    let name_of = |v: &f64| {
        let j = v.round();
        if (v - j).abs() < 1e-9 && (0.0..6.0).contains(&j) {
            names[j as usize].clone()
        } else {
            String::new()
        }
    };
    chart
        .configure_mesh()
        .x_desc("muscle (m1/m2 shoulder, m3/m4 elbow, m5/m6 biarticular)")
        .y_desc("tension v [N]")
        .x_labels(7)
        .x_label_formatter(&name_of)
        .y_label_formatter(&tick)
        .label_style(label_style())
        .axis_desc_style(desc_style())
        .disable_x_mesh()
        .bold_line_style(BLACK.mix(0.12))
        .light_line_style(TRANSPARENT)
        .draw()?;

    for (name, r, colour) in methods {
        // Each method keeps its side of the slot, drawn alone or not.
        let m = usize::from(r.method != Method::Shaped);
        chart
            .draw_series((0..6).map(|j| {
                let (x0, x1) = bar_extent(j, m);
                Rectangle::new([(x0, 0.0), (x1, r.tension[j])], rgb(*colour).filled())
            }))?
            .label(format!("{name}: {}", input_label(r.method, &c.request)))
            .legend(swatch(*colour));
        let value_style = TextStyle::from((FONT, 12).into_font())
            .pos(Pos::new(HPos::Center, VPos::Bottom))
            .color(&BLACK);
        chart.draw_series((0..6).map(|j| {
            let (x0, x1) = bar_extent(j, m);
            Text::new(
                format!("{:.1}", r.tension[j]),
                (0.5 * (x0 + x1), r.tension[j].max(0.0)),
                value_style.clone(),
            )
        }))?;
    }

    // Bounds as step lines across each muscle's slot (equal bounds make
    // one straight line).
    let step = |b: &[f64; 6]| -> Vec<(f64, f64)> {
        (0..6)
            .flat_map(|j| [(j as f64 - 0.5, b[j]), (j as f64 + 0.5, b[j])])
            .collect()
    };
    for (b, colour, name, eq) in [
        (&upper, palette::LIMIT, "v_max", 20),
        (&lower, palette::LIMIT_LOW, "v_min", 21),
    ] {
        chart
            .draw_series(std::iter::once(PathElement::new(
                step(b),
                rgb(colour).stroke_width(2),
            )))?
            .label(format!("{name} = {} (Eq. {eq})", describe(b)))
            .legend(swatch(colour));
    }
    draw_legend(&mut chart, SeriesLabelPosition::UpperRight)
}

fn muscle_names(c: &Comparison) -> Vec<String> {
    c.model
        .muscles
        .muscles
        .iter()
        .map(|m| m.name.clone())
        .collect()
}

/// A tracking command, checked for drawing.
struct Command<'r> {
    name: &'static str,
    report: &'r CommandReport,
    /// The arrival time `T`, the last instant [s].
    arrival: f64,
    /// Where the drawn hold ends, `T·(1 + HOLD_FRACTION)` [s].
    hold_end: f64,
}

impl<'r> Command<'r> {
    fn checked(name: &'static str, report: &'r CommandReport) -> Result<Self, PlotError> {
        let bad = |reason: String| PlotError::BadData {
            method: name,
            what: "command",
            reason,
        };
        let n = report.t.len();
        if n < 2 || report.tension.len() != n || report.residual.len() != n {
            return Err(bad(format!(
                "{n} instants with {} tensions and {} residuals (at least 2, one each)",
                report.tension.len(),
                report.residual.len()
            )));
        }
        let finite = report
            .t
            .iter()
            .chain(report.tension.iter().flatten())
            .chain(&report.terminal)
            .chain(&report.residual)
            .all(|v| v.is_finite());
        if !finite {
            return Err(bad("a value is not finite".to_string()));
        }
        if !report.t.windows(2).all(|w| w[0] < w[1]) {
            return Err(bad("the instants do not increase".to_string()));
        }
        let arrival = report.t[n - 1];
        Ok(Command {
            name,
            report,
            arrival,
            hold_end: arrival * (1.0 + HOLD_FRACTION),
        })
    }

    /// Muscle `j`'s command at the instants.
    fn instants(&self, j: usize) -> Vec<(f64, f64)> {
        self.report
            .t
            .iter()
            .zip(&self.report.tension)
            .map(|(&t, a)| (t, a[j]))
            .collect()
    }

    /// The step at `T` to muscle `j`'s terminal tension, and its hold.
    fn hold(&self, j: usize) -> [(f64, f64); 2] {
        let v = self.report.terminal[j];
        [(self.arrival, v), (self.hold_end, v)]
    }
}

/// The bound values of `b` with the muscles (0-based) at each, in order
/// of first appearance.
fn levels(b: &[f64; 6]) -> Vec<(f64, Vec<usize>)> {
    let mut out: Vec<(f64, Vec<usize>)> = Vec::new();
    for (j, &v) in b.iter().enumerate() {
        match out.iter_mut().find(|l| l.0 == v) {
            Some(l) => l.1.push(j),
            None => out.push((v, vec![j])),
        }
    }
    out
}

/// The tracking command: `α_j(t)` per muscle in its colour, the terminal
/// hold shaded, the bounds as horizontal lines (labelled with their
/// muscles when they differ), and a key right of the plot.
fn draw_command(
    c: &Comparison,
    cmd: &Command<'_>,
    area: &Area<'_>,
    letter: Option<char>,
) -> Result<(), PlotError> {
    let report = cmd.report;
    let lower = c.request.v_min.per_muscle();
    let upper = c.request.v_max.per_muscle();
    let n = report.t.len();
    let area = area.titled(
        &panel_title(
            letter,
            &format!(
                "{} α_j(t): {n} instants, Δ = {} s, linear between them",
                cmd.name,
                report.t[1] - report.t[0],
            ),
        ),
        subtitle_style(),
    )?;
    // Where the bounds (or the stiffness floor) keep an instant from the
    // computed torque: the lines running along a bound say which muscle.
    let worst = report.residual.iter().copied().fold(0.0, f64::max);
    let unmet = report
        .residual
        .iter()
        .filter(|&&r| r > SATURATION_RESIDUAL)
        .count();
    let met = match unmet {
        0 => "the computed torque is met at every instant".to_string(),
        k => format!(
            "the computed torque is not met at {k} of {n} instants (residual > {} N m)",
            Num(SATURATION_RESIDUAL)
        ),
    };
    let grey = BLACK.mix(0.7);
    let area = area.titled(
        &format!("max torque residual {worst:.3} N m · {met}"),
        (FONT, 15).into_font().color(&grey),
    )?;
    let w = area.dim_in_pixel().0;
    let (plot, key_area) = area.split_horizontally(w.saturating_sub(KEY_WIDTH));
    let values = Span::of(
        report
            .tension
            .iter()
            .flatten()
            .chain(&report.terminal)
            .chain(&lower)
            .chain(&upper)
            .copied(),
    )
    .expect("the bounds are six values each");
    let v = values.padded(0.05, 1.0);
    let t = Span {
        lo: 0.0,
        hi: cmd.hold_end,
    };
    let frame = Frame {
        margin: 12,
        x_labels: 48,
        y_labels: 80,
        right: 0,
    };
    let span = frame.plot_span(plot.dim_in_pixel());
    let unit = (t.width() / span.0, v.width() / span.1);
    let mut chart = frame
        .builder(&plot)
        .build_cartesian_2d(t.range(), v.range())?;
    draw_grid(&mut chart, "t [s]", "tension α [N]")?;

    chart.draw_series(std::iter::once(Rectangle::new(
        [(cmd.arrival, v.lo), (cmd.hold_end, v.hi)],
        rgb(palette::HOLD).mix(0.7).filled(),
    )))?;
    let names = muscle_names(c);
    let tag_colour = BLACK.mix(0.75);
    let tag_style = TextStyle::from((FONT, 12).into_font())
        .pos(Pos::new(HPos::Left, VPos::Bottom))
        .color(&tag_colour);
    for (b, colour) in [(&upper, palette::LIMIT), (&lower, palette::LIMIT_LOW)] {
        let levels = levels(b);
        for (value, muscles) in &levels {
            chart.draw_series(std::iter::once(PathElement::new(
                vec![(0.0, *value), (cmd.hold_end, *value)],
                rgb(colour).stroke_width(2),
            )))?;
            if levels.len() > 1 {
                let tag: Vec<&str> = muscles.iter().map(|&j| names[j].as_str()).collect();
                chart.draw_series(std::iter::once(Text::new(
                    tag.join(", "),
                    (0.01 * cmd.hold_end, *value),
                    tag_style.clone(),
                )))?;
            }
        }
    }
    // Every instant is a vertex unless there are more than pixels across.
    let dense = report.t.len() as f64 > span.0;
    for (j, colour) in palette::MUSCLES.iter().enumerate() {
        let at = cmd.instants(j);
        let mut line = if dense {
            simplify(&at, unit, TOLERANCE_PX)
        } else {
            at
        };
        line.extend(cmd.hold(j));
        chart.draw_series(std::iter::once(PathElement::new(
            line,
            rgb(*colour).stroke_width(2),
        )))?;
    }

    let mut key: Vec<(Glyph, String)> = names
        .iter()
        .zip(palette::MUSCLES)
        .map(|(name, colour)| (Glyph::Bar(colour), format!("α of {name}")))
        .collect();
    key.push((
        Glyph::Bar(palette::LIMIT),
        format!("v_max = {}", describe(&upper)),
    ));
    key.push((
        Glyph::Bar(palette::LIMIT_LOW),
        format!("v_min = {}", describe(&lower)),
    ));
    key.push((
        Glyph::Square(palette::HOLD),
        format!("t ≥ T: {}", terminal_label(&c.request)),
    ));
    draw_key(&key_area, &key)
}
