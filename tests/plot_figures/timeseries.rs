//! The time-series figure: the x and y panels, the band, and the desired
//! time profile (the paper's cubic, Eq. 22, or the quintic).

use super::*;

/// The two panels of a time-series figure, `x` then `y`: each one's chart
/// (fitted to its own tick labels) and the pixel rows above which and
/// below which its polylines lie.
pub fn timeseries_panels(svg: &Svg) -> [(Chart, f64, f64); 2] {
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
pub type Profile = fn(f64) -> (f64, f64);

/// The paper's cubic, Eq. (22).
pub const CUBIC: Profile = |s| (3.0 * s * s - 2.0 * s.powi(3), 6.0 * s * (1.0 - s));

/// The minimum-jerk quintic.
pub const QUINTIC: Profile = |s| {
    (
        10.0 * s.powi(3) - 15.0 * s.powi(4) + 6.0 * s.powi(5),
        30.0 * s * s * (1.0 - s).powi(2),
    )
};

/// Every vertex of `line` lies on `from + (to − from)·profile(t/T)`, held at
/// `to` after `T`.
pub fn assert_profile(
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
