//! Tests of the robustness figure on hand-made reports: the window, the
//! drift circles, failed plants, the labels and the three methods' marks.

use super::*;
use crate::planner::Model;
use musculoplan_api::robustness::{
    EndPoints, FailedSample, MethodStudies, Percentiles, RobustnessSpec,
};

const GOAL: [f64; 2] = [-0.2, 0.2];

fn metrics(final_error: f64) -> Metrics {
    Metrics {
        final_error,
        settling_time: Some(1.0),
        max_deviation: 0.01,
        rms_path_error: 0.005,
        peak_speed: 1.0,
        final_speed: 0.0,
        converged: false,
        max_torque_residual: None,
        saturated_fraction: None,
    }
}

/// A study of the given end points (`None`: the plant failed).
fn study(ends: &[Option<[f64; 2]>], drift: Option<f64>) -> MethodStudy {
    let mut errors: Vec<f64> = ends
        .iter()
        .flatten()
        .map(|p| ((p[0] - GOAL[0]).powi(2) + (p[1] - GOAL[1]).powi(2)).sqrt())
        .collect();
    errors.sort_by(f64::total_cmp);
    let rank = |q: f64| errors[((q * errors.len() as f64).ceil() as usize).max(1) - 1];
    let final_error = (!errors.is_empty()).then(|| Percentiles {
        p50: rank(0.5),
        p90: rank(0.9),
        p99: rank(0.99),
        max: errors[errors.len() - 1],
    });
    MethodStudy {
        tension: [50.0; 6],
        simulated: errors.len() as u32,
        convergence_rate: 0.0,
        final_error,
        max_deviation: None,
        rms_path_error: None,
        settling_time: None,
        settled: 0,
        drift_per_mm: drift,
        final_error_rms_per_mm: None,
        failed: ends
            .iter()
            .enumerate()
            .filter(|(_, e)| e.is_none())
            .map(|(i, _)| FailedSample {
                sample: i as u32,
                code: "simulation_failed".into(),
                reason: "simulate: the integrator could not keep the step".into(),
            })
            .collect(),
    }
}

fn report(shaped: &[Option<[f64; 2]>], conventional: &[Option<[f64; 2]>]) -> RobustnessReport {
    with_tracking(shaped, conventional, None)
}

/// A report of the three methods when `tracking` holds its end points.
fn with_tracking(
    shaped: &[Option<[f64; 2]>],
    conventional: &[Option<[f64; 2]>],
    tracking: Option<&[Option<[f64; 2]>]>,
) -> RobustnessReport {
    let plant = Model::from_spec(None).unwrap().to_spec();
    let error = |p: &Option<[f64; 2]>| {
        p.map(|p| metrics(((p[0] - GOAL[0]).powi(2) + (p[1] - GOAL[1]).powi(2)).sqrt()))
    };
    RobustnessReport {
        samples: shaped.len() as u32,
        seed: 3,
        methods: MethodStudies {
            conventional: Some(study(conventional, Some(0.0294))),
            shaped: Some(study(shaped, Some(0.0242))),
            tracking: tracking.map(|t| study(t, Some(0.0242))),
        },
        plants: Some(
            shaped
                .iter()
                .zip(conventional)
                .enumerate()
                .map(|(k, (s, c))| {
                    let t = tracking.map(|t| t[k]);
                    SampleRecord {
                        plant: plant.clone(),
                        conventional: error(c),
                        shaped: error(s),
                        tracking: t.and_then(|t| error(&t)),
                        end_points: EndPoints {
                            conventional: *c,
                            shaped: *s,
                            tracking: t.flatten(),
                        },
                    }
                })
                .collect(),
        ),
    }
}

fn request(attachment: f64) -> PlanRequest {
    PlanRequest {
        robustness: Some(RobustnessSpec {
            samples: 4,
            seed: 3,
            perturbation: PerturbationSpec {
                attachment,
                ..PerturbationSpec::default()
            },
            ..RobustnessSpec::default()
        }),
        ..PlanRequest::new([0.2, 0.4], GOAL)
    }
}

/// End points off to one side of the goal, up to 12 mm away.
fn lopsided() -> Vec<Option<[f64; 2]>> {
    (0..4)
        .map(|k| Some([GOAL[0] + 0.003 * (k + 1) as f64, GOAL[1] + 0.001 * k as f64]))
        .collect()
}

fn attr(n: &roxmltree::Node<'_, '_>, name: &str) -> f64 {
    n.attribute(name).unwrap().parse().unwrap()
}

fn has_class(n: &roxmltree::Node<'_, '_>, class: &str) -> bool {
    n.attribute("class") == Some(class)
}

/// End-point markers of `method`.
fn markers(doc: &roxmltree::Document<'_>, method: &str) -> usize {
    doc.descendants()
        .filter(|n| has_class(n, "end-points") && n.attribute("data-method") == Some(method))
        .flat_map(|g| g.children().filter(|n| has_class(n, "end-point")))
        .count()
}

fn texts(doc: &roxmltree::Document<'_>) -> Vec<String> {
    doc.descendants()
        .filter(|n| n.has_tag_name("text"))
        .filter_map(|n| n.text().map(|t| t.trim().to_string()))
        .collect()
}

#[test]
fn the_window_is_centred_on_the_goal() {
    let svg = robustness(&request(0.0005), &report(&lopsided(), &lopsided())).unwrap();
    let doc = roxmltree::Document::parse(&svg).unwrap();
    let frame = doc
        .descendants()
        .find(|n| has_class(n, "plot-area"))
        .unwrap();
    let centre = (
        attr(&frame, "x") + 0.5 * attr(&frame, "width"),
        attr(&frame, "y") + 0.5 * attr(&frame, "height"),
    );
    let goal = doc.descendants().find(|n| has_class(n, "goal")).unwrap();
    let ring = goal.children().find(|n| n.has_tag_name("circle")).unwrap();
    assert!((attr(&ring, "cx") - centre.0).abs() <= 1.0, "{centre:?}");
    assert!((attr(&ring, "cy") - centre.1).abs() <= 1.0, "{centre:?}");
    // Every marker inside the frame, and to the right of the goal as
    // the data is.
    let inside = |x: f64, y: f64| {
        x >= attr(&frame, "x")
            && x <= attr(&frame, "x") + attr(&frame, "width")
            && y >= attr(&frame, "y")
            && y <= attr(&frame, "y") + attr(&frame, "height")
    };
    for n in doc.descendants().filter(|n| has_class(n, "end-point")) {
        let (x, y) = if n.has_tag_name("circle") {
            (attr(&n, "cx"), attr(&n, "cy"))
        } else {
            (
                attr(&n, "x") + MARKER_PX as f64,
                attr(&n, "y") + MARKER_PX as f64,
            )
        };
        assert!(inside(x, y) && x > centre.0, "marker at ({x}, {y})");
    }
    assert_eq!(markers(&doc, "shaped"), 4);
    assert_eq!(markers(&doc, "conventional"), 4);
}

#[test]
fn the_drift_circle_is_drawn_with_an_attachment_error_only() {
    let closed = |svg: &str, colour: (u8, u8, u8)| {
        let doc = roxmltree::Document::parse(svg).unwrap();
        doc.descendants()
            .filter(|n| n.has_tag_name("polyline"))
            .filter(|n| n.attribute("stroke") == Some(palette::hex(colour).as_str()))
            .filter(|n| {
                let pts: Vec<&str> = n.attribute("points").unwrap().split_whitespace().collect();
                pts.len() > 10 && pts.first() == pts.last()
            })
            .count()
    };
    let r = report(&lopsided(), &lopsided());
    let with = robustness(&request(0.0005), &r).unwrap();
    assert_eq!(closed(&with, palette::SHAPED), 1);
    assert_eq!(closed(&with, palette::CONVENTIONAL), 1);
    // 24.2 mm/mm × 0.5 mm.
    assert!(with.contains("= 12.10 mm"), "shaped circle radius");
    let without = robustness(&request(0.0), &r).unwrap();
    assert_eq!(closed(&without, palette::SHAPED), 0);
    assert_eq!(closed(&without, palette::CONVENTIONAL), 0);
}

#[test]
fn a_method_whose_every_plant_failed_is_a_note() {
    let svg = robustness(&request(0.0005), &report(&[None; 4], &lopsided())).unwrap();
    let doc = roxmltree::Document::parse(&svg).unwrap();
    assert_eq!(markers(&doc, "shaped"), 0);
    assert_eq!(markers(&doc, "conventional"), 4);
    let shown = texts(&doc);
    assert!(
        shown
            .iter()
            .any(|t| t.starts_with("shaped: none of the 4 plants could be simulated")),
        "{shown:?}"
    );
    assert!(shown.iter().any(|t| t == "shaped: no plant simulated"));

    // Nothing simulated at all still draws both panels.
    let svg = robustness(&request(0.0005), &report(&[None; 4], &[None; 4])).unwrap();
    let doc = roxmltree::Document::parse(&svg).unwrap();
    assert_eq!(markers(&doc, "shaped") + markers(&doc, "conventional"), 0);
    assert_eq!(
        doc.descendants().filter(|n| has_class(n, "goal")).count(),
        1
    );

    // Some failed: drawn, and counted in a note.
    let mut some = lopsided();
    some[2] = None;
    let svg = robustness(&request(0.0005), &report(&some, &lopsided())).unwrap();
    let doc = roxmltree::Document::parse(&svg).unwrap();
    assert_eq!(markers(&doc, "shaped"), 3);
    assert!(
        texts(&doc)
            .iter()
            .any(|t| t.starts_with("shaped: 1 of 4 plants could not be simulated"))
    );
}

#[test]
fn the_percentile_labels_are_the_reports() {
    let r = report(&lopsided(), &lopsided());
    let svg = robustness(&request(0.0005), &r).unwrap();
    let doc = roxmltree::Document::parse(&svg).unwrap();
    let p = r.methods.shaped.as_ref().unwrap().final_error.unwrap();
    let want = format!(
        "shaped: p50 = {:.3} mm · p90 = {:.3} mm (4 plants)",
        p.p50 * 1e3,
        p.p90 * 1e3
    );
    assert!(texts(&doc).contains(&want), "{want}");
}

#[test]
fn a_report_it_cannot_draw_is_an_error() {
    let mut r = report(&lopsided(), &lopsided());
    r.plants = None;
    assert_eq!(
        robustness(&request(0.0005), &r),
        Err(PlotError::MissingSamples)
    );
    let mut r = report(&lopsided(), &lopsided());
    r.plants.as_mut().unwrap()[1].end_points.shaped = None;
    assert!(matches!(
        robustness(&request(0.0005), &r),
        Err(PlotError::BadData {
            method: "shaped",
            ..
        })
    ));
    let mut r = report(&lopsided(), &lopsided());
    r.plants.as_mut().unwrap()[0].end_points.conventional = Some([f64::NAN, 0.0]);
    assert!(matches!(
        robustness(&request(0.0005), &r),
        Err(PlotError::BadData {
            method: "conventional",
            ..
        })
    ));
}

#[test]
fn numbers_on_the_figure_are_short() {
    assert_eq!(short(0.00025 * 1e3), "0.25");
    assert_eq!(short(5.0), "5");
    assert_eq!(short(-0.00001), "0");
    let p = PerturbationSpec {
        attachment: 0.001,
        mass: 0.1,
        ..PerturbationSpec::default()
    };
    assert_eq!(sigmas(&p), "attachment 1 mm, mass 10 %");
}

#[test]
fn tracking_on_the_shaped_end_points_leaves_both_in_sight() {
    // A tracking plan whose terminal tension is the shaped one ends where
    // the shaped plan does, on every plant.
    let ends = lopsided();
    let r = with_tracking(&ends, &ends, Some(&ends));
    let svg = robustness(&request(0.0005), &r).unwrap();
    let doc = roxmltree::Document::parse(&svg).unwrap();
    assert_eq!(markers(&doc, "shaped"), 4);
    assert_eq!(markers(&doc, "tracking"), 4);
    // Tracking's marks are crosses in outline, the shaped ones dots: a
    // cross over a dot shows both.
    let group = |method: &str| {
        doc.descendants()
            .find(|n| has_class(n, "end-points") && n.attribute("data-method") == Some(method))
            .unwrap()
    };
    let tracking = group("tracking");
    assert_eq!(tracking.attribute("fill"), Some("none"));
    assert_eq!(
        tracking.attribute("stroke"),
        Some(palette::hex(palette::TRACKING).as_str())
    );
    assert!(
        tracking
            .children()
            .filter(|n| has_class(n, "end-point"))
            .all(|n| n.has_tag_name("path"))
    );
    assert!(
        group("shaped")
            .children()
            .filter(|n| has_class(n, "end-point"))
            .all(|n| n.has_tag_name("circle"))
    );
    // Each line of tracking (drift circle, distribution) is wider than the
    // shaped one on it and drawn before it, so it shows as a band on both
    // sides of the shaped line.
    let lines = |colour: (u8, u8, u8)| -> Vec<(usize, f64)> {
        doc.descendants()
            .enumerate()
            .filter(|(_, n)| n.has_tag_name("polyline"))
            .filter(|(_, n)| n.attribute("stroke") == Some(palette::hex(colour).as_str()))
            .filter(|(_, n)| n.attribute("points").unwrap().split_whitespace().count() > 2)
            .map(|(i, n)| (i, attr(&n, "stroke-width")))
            .collect()
    };
    let (under, over) = (lines(palette::TRACKING), lines(palette::SHAPED));
    assert_eq!(under.len(), 2, "drift circle and distribution: {under:?}");
    assert_eq!(over.len(), 2, "drift circle and distribution: {over:?}");
    for ((i, wide), (j, thin)) in under.iter().zip(&over) {
        assert!(i < j, "tracking's line drawn first");
        assert!(*wide >= thin + 3.0, "{wide} px around {thin} px");
    }
}
