//! The potential figure: cells, contours and paths against the grid, and
//! the grid's bounds and defaults.

use super::*;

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

    // Two panels to a row: the figure is 1,160 px wide, three methods
    // take two rows, each with its row of x labels; the y labels of the
    // field and of the colour bar form one column per column of panels.
    assert_eq!(svg.width, 1160.0);
    let rows = svg.x_tick_rows();
    assert_eq!(rows.len(), 2, "one row of x labels per row of panels");
    let cols = svg.y_tick_columns();
    assert_eq!(cols.len(), 4, "field and colour bar, per column of panels");
    let panel = svg.width / 2.0;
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
        let (column, row) = (k % 2, k / 2);
        let (lo_px, hi_px) = (panel * column as f64, panel * (column + 1) as f64);
        // A panel's row reaches from the x labels of the row above to its own.
        let top_px = if row == 0 { 0.0 } else { rows[row - 1][0].0 };
        let bottom_px = rows[row][0].0;
        let in_row = |y: f64| y > top_px && y < bottom_px;
        let ticks_in_row = |ticks: &[(f64, f64, f64)]| -> Vec<(f64, f64, f64)> {
            ticks.iter().copied().filter(|t| in_row(t.1)).collect()
        };
        let xs: Vec<_> = rows[row]
            .iter()
            .copied()
            .filter(|t| t.1 > lo_px && t.1 < hi_px)
            .collect();
        let chart = Chart {
            x: Axis::fit(&xs),
            y: Axis::fit(&ticks_in_row(&cols[2 * column])),
        };
        assert!(
            (chart.x.slope + chart.y.slope).abs() < 0.01 * chart.x.slope,
            "equal aspect"
        );
        let bar_ticks = ticks_in_row(&cols[2 * column + 1]);
        let bar_axis = Axis::fit(&bar_ticks);

        // The colour bar: BANDS rects right of the bar's labels.
        let bar_x = bar_ticks[0].0;
        let bar: Vec<_> = svg
            .rects
            .iter()
            .filter(|(b, _)| b.x > bar_x && b.x < hi_px && in_row(b.y))
            .collect();
        let g = r.potential.as_ref().unwrap();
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
            .filter(|(b, f)| {
                b.x >= lo_px && b.x + b.w < bar_x && in_row(b.y) && band_fills.contains(f)
            })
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
            .filter(|l| l.points[0].0 > lo_px && l.points[0].0 < hi_px && in_row(l.points[0].1))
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
            .find(|l| l.points[0].0 > lo_px && l.points[0].0 < hi_px && in_row(l.points[0].1))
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
