//! Figure `tension`: the six tension commands of both methods against their
//! bounds (paper Figs. 6, 10; Eqs. 18–21).

use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use super::{
    Comparison, FONT, Frame, PlotError, desc_style, document, draw_legend, heading, label_style,
    palette, rgb, swatch,
};

/// Figure size [px].
const SIZE: (u32, u32) = (900, 560);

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

/// Bars of `v = N(θd) k_e` per muscle (shaped left, conventional right),
/// with `v_min` and `v_max` drawn per muscle (one step line each).
pub fn tension(c: &Comparison) -> Result<String, PlotError> {
    let lower = c.request.v_min.per_muscle();
    let upper = c.request.v_max.per_muscle();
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
    let top = methods
        .iter()
        .flat_map(|m| m.1.tension)
        .chain(upper)
        .fold(1.0, f64::max)
        * 1.3;
    let bottom = methods
        .iter()
        .flat_map(|m| m.1.tension)
        .chain(lower)
        .fold(0.0, f64::min);

    document(SIZE, |root| {
        let area = heading(
            root,
            "Tension command v = N(θd) k_e per muscle (cf. Figs. 6, 10)",
            c,
        )?;
        let frame = Frame {
            margin: 12,
            x_labels: 56,
            y_labels: 80,
            right: 0,
        };
        let x = -0.5..5.5;
        let mut chart = frame.builder(&area).build_cartesian_2d(x, bottom..top)?;
        let names: Vec<String> = c
            .model
            .muscles
            .muscles
            .iter()
            .map(|m| m.name.clone())
            .collect();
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
            .label_style(label_style())
            .axis_desc_style(desc_style())
            .disable_x_mesh()
            .bold_line_style(BLACK.mix(0.12))
            .light_line_style(TRANSPARENT)
            .draw()?;

        for (name, r, colour) in &methods {
            // Each method keeps its side of the slot, drawn alone or not.
            let m = usize::from(*name != "shaped");
            chart
                .draw_series((0..6).map(|j| {
                    let (x0, x1) = bar_extent(j, m);
                    Rectangle::new([(x0, 0.0), (x1, r.tension[j])], rgb(*colour).filled())
                }))?
                .label(format!(
                    "{name}: k_e {}",
                    if m == 0 {
                        "optimised (Eq. 17)"
                    } else {
                        "given (Eq. 28)"
                    }
                ))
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
        let describe = |b: &[f64; 6]| {
            if b.iter().all(|&v| v == b[0]) {
                format!("{} N", b[0])
            } else {
                "per muscle".to_string()
            }
        };
        chart
            .draw_series(std::iter::once(PathElement::new(
                step(&upper),
                rgb(palette::LIMIT).stroke_width(2),
            )))?
            .label(format!("v_max = {} (Eq. 20)", describe(&upper)))
            .legend(swatch(palette::LIMIT));
        chart
            .draw_series(std::iter::once(PathElement::new(
                step(&lower),
                rgb(palette::LIMIT_LOW).stroke_width(2),
            )))?
            .label(format!("v_min = {} (Eq. 21)", describe(&lower)))
            .legend(swatch(palette::LIMIT_LOW));
        draw_legend(&mut chart, SeriesLabelPosition::UpperRight)
    })
}
