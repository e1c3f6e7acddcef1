//! The SVG figures, parsed back with an XML parser and checked against the
//! planner's responses: the right series, axis labels with units, and drawn
//! coordinates that match the data once mapped through the chart's own tick
//! labels (what a reader of the figure sees), not through the renderer's
//! internals.
//!
//! One module per figure ([`path`], [`timeseries`], [`tension`],
//! [`potential`]), [`failures`] for the figures' errors and the command
//! line, on the SVG reader of [`svg`].

mod failures;
mod path;
mod potential;
mod svg;
mod tension;
mod timeseries;

use std::io::Write;
use std::process::{Command, Stdio};

use musculoplan::plot::palette::{self, hex};
use musculoplan::plot::{self, Comparison, PlotError, PlotKind};
use musculoplan::scenarios;
use musculoplan_api::{Bound, GridSpec, PathShape, PlanRequest};
use nalgebra::Vector2;

use svg::*;

fn check_common(svg: &Svg, units: &[&str]) {
    assert!(
        !svg.elements.iter().any(|e| e == "image"),
        "no raster images"
    );
    for u in units {
        assert!(svg.has_text(u), "axis label `{u}` missing");
    }
    // No label reads as a negative zero ("-0.0", "-0"): a tick a rounding
    // error below zero is zero.
    for t in &svg.texts {
        let negative_zero = t
            .content
            .strip_prefix('-')
            .is_some_and(|r| !r.is_empty() && r.chars().all(|c| c == '0' || c == '.'));
        assert!(!negative_zero, "label {:?}", t.content);
    }
    // Every element is one plotters writes: no scripts, no foreign objects.
    for e in &svg.elements {
        assert!(
            [
                "svg", "rect", "polyline", "polygon", "line", "circle", "text"
            ]
            .contains(&e.as_str()),
            "unexpected <{e}>"
        );
    }
}

fn fig4(kind: PlotKind) -> Comparison {
    let mut req = scenarios::get("fig4").unwrap();
    // A shorter step keeps the test quick; the figure draws what it gets.
    req.simulate = Some(musculoplan_api::Simulate::Options(
        musculoplan_api::SimulateOptions {
            duration: 4.0,
            dt: 0.002,
            ..Default::default()
        },
    ));
    Comparison::plan(kind, &req).unwrap()
}

fn trace(
    r: &musculoplan_api::PlanResponse,
    f: impl Fn(f64, [f64; 2]) -> (f64, f64),
) -> Vec<(f64, f64)> {
    let sim = r.simulation.as_ref().unwrap();
    sim.t.iter().zip(&sim.x).map(|(&t, &x)| f(t, x)).collect()
}
