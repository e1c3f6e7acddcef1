//! Legends of the figures: plotters' own legend inside a chart
//! ([`draw_legend`], with [`swatch`] glyphs), and a key of its own area
//! ([`draw_key`]) for legends that would be clipped inside one.

use plotters::coord::CoordTranslate;
use plotters::prelude::*;

use super::{Area, PlotError, label_style, rgb};

/// A legend swatch: a short bar in the series' colour. A filled rectangle
/// rather than a line sample, so that every polyline in the SVG is data.
pub(super) fn swatch(c: (u8, u8, u8)) -> impl Fn((i32, i32)) -> Rectangle<(i32, i32)> {
    move |(x, y)| Rectangle::new([(x, y - 3), (x + 20, y + 3)], rgb(c).filled())
}

pub(super) fn draw_legend<'a, DB, CT>(
    chart: &mut ChartContext<'a, DB, CT>,
    pos: SeriesLabelPosition,
) -> Result<(), PlotError>
where
    DB: DrawingBackend + 'a,
    CT: CoordTranslate,
{
    chart
        .configure_series_labels()
        .position(pos)
        .label_font(label_style())
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK.mix(0.4))
        .draw()?;
    Ok(())
}

/// The glyph of a legend entry drawn by [`draw_key`].
#[derive(Debug, Clone, Copy)]
pub(super) enum Glyph {
    /// A short bar in a series' colour.
    Bar((u8, u8, u8)),
    /// A filled dot (the start marker).
    Dot((u8, u8, u8)),
    /// A ring (the goal marker).
    Ring((u8, u8, u8)),
    /// A filled square.
    Square((u8, u8, u8)),
    /// An upright cross (two thin bars).
    Cross((u8, u8, u8)),
}

/// Height of one entry of a [`draw_key`] legend [px].
const KEY_ROW: u32 = 24;

/// The height a [`draw_key`] legend of `rows` entries needs, with its
/// border and a margin below [px].
pub(super) fn key_height(rows: usize) -> u32 {
    KEY_ROW * rows as u32 + 28
}

/// A legend in its own area (outside the plot, where plotters' own legend
/// would be clipped): one row per entry, from the top-left corner.
pub(super) fn draw_key(area: &Area<'_>, entries: &[(Glyph, String)]) -> Result<(), PlotError> {
    const ROW: i32 = KEY_ROW as i32;
    let (x0, y0) = (8, 8);
    let height = ROW * entries.len() as i32 + 12;
    let width = area.dim_in_pixel().0 as i32 - 2 * x0;
    area.draw(&Rectangle::new(
        [(x0, y0), (x0 + width, y0 + height)],
        BLACK.mix(0.4).stroke_width(1),
    ))?;
    let text = label_style().pos(plotters::style::text_anchor::Pos::new(
        plotters::style::text_anchor::HPos::Left,
        plotters::style::text_anchor::VPos::Center,
    ));
    for (k, (glyph, label)) in entries.iter().enumerate() {
        let y = y0 + 6 + ROW * k as i32 + ROW / 2;
        let gx = x0 + 10;
        match *glyph {
            Glyph::Bar(c) => area.draw(&Rectangle::new(
                [(gx, y - 3), (gx + 20, y + 3)],
                rgb(c).filled(),
            ))?,
            Glyph::Dot(c) => area.draw(&Circle::new((gx + 10, y), 5, rgb(c).filled()))?,
            Glyph::Ring(c) => area.draw(&Circle::new((gx + 10, y), 6, rgb(c).stroke_width(2)))?,
            Glyph::Square(c) => area.draw(&Rectangle::new(
                [(gx + 5, y - 5), (gx + 15, y + 5)],
                rgb(c).filled(),
            ))?,
            Glyph::Cross(c) => {
                area.draw(&Rectangle::new(
                    [(gx + 4, y - 1), (gx + 16, y + 1)],
                    rgb(c).filled(),
                ))?;
                area.draw(&Rectangle::new(
                    [(gx + 9, y - 6), (gx + 11, y + 6)],
                    rgb(c).filled(),
                ))?
            }
        }
        area.draw(&Text::new(label.clone(), (gx + 30, y), text.clone()))?;
    }
    Ok(())
}
