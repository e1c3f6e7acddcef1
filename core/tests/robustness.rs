//! The Monte Carlo robustness study: reproducible, exact at zero error,
//! replayable through a plan, and in agreement with the linearised drift.

use musculoplan_api::robustness::{PerturbationSpec, RobustnessSpec};
use musculoplan_api::{Method, PlanRequest, Simulate, SimulateOptions};
use musculoplan_core::{planner, robustness};

fn request(spec: RobustnessSpec) -> PlanRequest {
    PlanRequest {
        robustness: Some(spec),
        simulate: Some(Simulate::Options(SimulateOptions {
            duration: 5.0,
            dt: 0.01,
            ..SimulateOptions::default()
        })),
        ..PlanRequest::new([0.2, 0.4], [-0.2, 0.2])
    }
}

fn nominal(req: &PlanRequest, method: Method) -> musculoplan_api::Metrics {
    planner::plan(&PlanRequest {
        robustness: None,
        method,
        ..req.clone()
    })
    .unwrap()
    .metrics
    .unwrap()
}

#[test]
fn zero_error_gives_every_sample_the_nominal_simulation_bit_for_bit() {
    let req = request(RobustnessSpec {
        samples: 4,
        perturbation: PerturbationSpec {
            attachment: 0.0,
            ..PerturbationSpec::default()
        },
        include_samples: true,
        ..RobustnessSpec::default()
    });
    let report = robustness::study(&req).unwrap();
    let (conv, shaped) = (
        nominal(&req, Method::Conventional),
        nominal(&req, Method::Shaped),
    );
    let plants = report.plants.unwrap();
    assert_eq!(plants.len(), 4);
    for rec in &plants {
        assert_eq!(rec.conventional.as_ref(), Some(&conv));
        assert_eq!(rec.shaped.as_ref(), Some(&shaped));
    }
    let s = report.methods.shaped.unwrap();
    assert_eq!(s.final_error.unwrap().max, shaped.final_error);
    assert!(s.failed.is_empty());
}

#[test]
fn the_same_seed_gives_the_same_study_and_a_sample_replays_through_a_plan() {
    let spec = RobustnessSpec {
        samples: 12,
        seed: 2026,
        perturbation: PerturbationSpec {
            attachment: 0.0005,
            mass: 0.1,
            ..PerturbationSpec::default()
        },
        include_samples: true,
        ..RobustnessSpec::default()
    };
    let req = request(spec.clone());
    let a = robustness::study(&req).unwrap();
    let b = robustness::study(&req).unwrap();
    assert_eq!(a, b);
    // Another seed draws other plants.
    let other = robustness::study(&request(RobustnessSpec { seed: 2027, ..spec })).unwrap();
    assert_ne!(a.plants, other.plants);
    // Replay sample 5 through an ordinary plan on its plant.
    let rec = &a.plants.as_ref().unwrap()[5];
    for (method, recorded, end_point) in [
        (
            Method::Conventional,
            &rec.conventional,
            rec.end_points.conventional,
        ),
        (Method::Shaped, &rec.shaped, rec.end_points.shaped),
    ] {
        let replay = planner::plan(&PlanRequest {
            robustness: None,
            method,
            plant: Some(rec.plant.clone()),
            ..req.clone()
        })
        .unwrap();
        assert_eq!(replay.metrics.as_ref(), recorded.as_ref(), "{method:?}");
        let trace = &replay.simulation.as_ref().unwrap().x;
        assert_eq!(end_point.as_ref(), trace.last(), "{method:?}");
    }
}

#[test]
fn the_monte_carlo_drift_agrees_with_the_linearised_prediction_at_small_error() {
    // σ = 0.05 mm: the rest point moves ~1 mm, well inside the linear
    // range; 20 s lets every plant settle at its rest point. With 200
    // plants the RMS is known to about 1/√(2·200) = 5 %.
    let mut req = request(RobustnessSpec {
        samples: 200,
        seed: 11,
        perturbation: PerturbationSpec {
            attachment: 5e-5,
            ..PerturbationSpec::default()
        },
        ..RobustnessSpec::default()
    });
    req.simulate = Some(Simulate::Options(SimulateOptions {
        duration: 20.0,
        dt: 0.01,
        ..SimulateOptions::default()
    }));
    let report = robustness::study(&req).unwrap();
    for (name, study) in [
        ("conventional", report.methods.conventional.unwrap()),
        ("shaped", report.methods.shaped.unwrap()),
    ] {
        let predicted = study.drift_per_mm.unwrap();
        let measured = study.final_error_rms_per_mm.unwrap();
        let ratio = measured / predicted;
        println!(
            "{name}: linearised {predicted:.4} m/mm, Monte Carlo {measured:.4} m/mm, ratio {ratio:.3}"
        );
        assert!((0.85..1.15).contains(&ratio), "{name}: ratio {ratio}");
        assert!(study.failed.is_empty());
    }
}

#[test]
fn bad_studies_are_refused_naming_the_field() {
    let with = |f: fn(&mut RobustnessSpec)| {
        let mut spec = RobustnessSpec::default();
        f(&mut spec);
        request(spec)
    };
    let cases: Vec<(PlanRequest, &str)> = vec![
        (with(|s| s.samples = 0), "robustness.samples"),
        (with(|s| s.samples = 1_000_000), "robustness.samples"),
        (
            with(|s| s.perturbation.attachment = -1e-3),
            "robustness.perturbation.attachment",
        ),
        (
            with(|s| s.perturbation.mass = f64::NAN),
            "robustness.perturbation.mass",
        ),
        (
            // A unit mistake: 1 m sent for 1 mm.
            with(|s| s.perturbation.attachment = 1.0),
            "robustness.perturbation.attachment",
        ),
        (
            with(|s| s.perturbation.inertia = 0.3),
            "robustness.perturbation.inertia",
        ),
        (
            PlanRequest {
                potential: Some(musculoplan_api::GridSpec {
                    x: [-0.3, 0.3],
                    y: [0.1, 0.5],
                    resolution: [10, 10],
                }),
                ..request(RobustnessSpec::default())
            },
            "potential",
        ),
        (
            // The request's method must be among those studied.
            PlanRequest {
                method: Method::Tracking,
                ..with(|s| s.methods = Some(vec![Method::Shaped]))
            },
            "robustness.methods",
        ),
        (with(|s| s.methods = Some(vec![])), "robustness.methods"),
        (
            with(|s| s.methods = Some(vec![Method::Shaped, Method::Shaped])),
            "robustness.methods",
        ),
        (
            PlanRequest {
                plant: Some(planner::defaults()),
                ..request(RobustnessSpec::default())
            },
            "plant",
        ),
        (
            PlanRequest {
                simulate: Some(Simulate::Enabled(false)),
                ..request(RobustnessSpec::default())
            },
            "simulate",
        ),
        (
            // 5,000 plants × 2 methods × 60 s is more than a study may simulate.
            PlanRequest {
                simulate: Some(Simulate::Options(SimulateOptions {
                    duration: 60.0,
                    dt: 0.01,
                    ..SimulateOptions::default()
                })),
                ..with(|s| s.samples = 5_000)
            },
            "robustness.samples",
        ),
    ];
    for (req, field) in cases {
        let e = robustness::study(&req).unwrap_err();
        assert_eq!(e.field.as_deref(), Some(field), "{}", e.message);
    }
    // A plan never ignores a study it was sent.
    let e = planner::plan(&request(RobustnessSpec::default())).unwrap_err();
    assert_eq!(e.field.as_deref(), Some("robustness"));
}

/// The tracking method in a study: its command (not its terminal tension
/// alone) runs on every plant; at zero error every plant gives the nominal
/// tracking simulation bit for bit, and a perturbed sample replays through
/// a tracking plan on its plant.
#[test]
fn a_study_runs_the_tracking_command_on_every_plant() {
    let spec = |attachment: f64| RobustnessSpec {
        samples: 3,
        seed: 7,
        methods: Some(vec![Method::Tracking, Method::Shaped]),
        perturbation: PerturbationSpec {
            attachment,
            ..PerturbationSpec::default()
        },
        include_samples: true,
    };
    let exact = request(spec(0.0));
    let tracked = nominal(&exact, Method::Tracking);
    let report = robustness::study(&exact).unwrap();
    for rec in report.plants.as_ref().unwrap() {
        assert_eq!(rec.tracking.as_ref(), Some(&tracked));
        assert!(rec.conventional.is_none());
    }
    // The command follows the path: far below the shaped bulge.
    let shaped = nominal(&exact, Method::Shaped);
    assert!(tracked.max_deviation < 0.01 * shaped.max_deviation);

    let perturbed = request(spec(0.0005));
    let report = robustness::study(&perturbed).unwrap();
    let rec = &report.plants.as_ref().unwrap()[1];
    let replay = planner::plan(&PlanRequest {
        robustness: None,
        method: Method::Tracking,
        plant: Some(rec.plant.clone()),
        ..perturbed.clone()
    })
    .unwrap();
    assert_eq!(replay.metrics.as_ref(), rec.tracking.as_ref());
    // On a perturbed plant it settles where the terminal tension's rest
    // point is, as the constant shaped tension does.
    let shaped_end = rec.end_points.shaped.unwrap();
    let tracking_end = rec.end_points.tracking.unwrap();
    let gap = ((shaped_end[0] - tracking_end[0]).powi(2)
        + (shaped_end[1] - tracking_end[1]).powi(2))
    .sqrt();
    assert!(gap < 1e-4, "tracking and shaped rest {gap} m apart");
}

#[test]
fn a_tracking_request_is_studied_with_its_command_beside_the_default_methods() {
    let req = PlanRequest {
        method: Method::Tracking,
        command_dt: Some(0.05),
        ..request(RobustnessSpec {
            samples: 2,
            seed: 3,
            include_samples: true,
            ..RobustnessSpec::default()
        })
    };
    let report = robustness::study(&req).unwrap();
    let m = &report.methods;
    let (conventional, shaped, tracking) = (
        m.conventional.as_ref().unwrap(),
        m.shaped.as_ref().unwrap(),
        m.tracking.as_ref().unwrap(),
    );
    for study in [conventional, shaped, tracking] {
        assert_eq!(study.simulated, 2);
        assert!(study.failed.is_empty());
    }
    // The tracking study runs the request's own command: its plants
    // replay through a tracking plan with the same `command_dt`.
    let rec = &report.plants.as_ref().unwrap()[0];
    let replay = planner::plan(&PlanRequest {
        robustness: None,
        plant: Some(rec.plant.clone()),
        ..req.clone()
    })
    .unwrap();
    assert_eq!(replay.metrics.as_ref(), rec.tracking.as_ref());
    let coarse = planner::plan(&PlanRequest {
        robustness: None,
        plant: Some(rec.plant.clone()),
        command_dt: Some(0.1),
        ..req.clone()
    })
    .unwrap();
    assert_ne!(coarse.metrics.as_ref(), rec.tracking.as_ref());
}
