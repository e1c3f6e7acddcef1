//! Calibration of the arrangement from rest poses (docs/calibration.md): a
//! fit recovers every direction that matters from exact rest poses, brings
//! the final error of plans at the nine paper goals from centimetres to
//! below a millimetre with 0.1° joint noise, has the Jacobian of its
//! residual, rejects poses that are no stable rest pose, and the designed
//! tensions beat random ones.

use musculoplan_api::calibration::{CalibrateRequest, ExperimentRequest, FitSpec, NoiseSpec};
use musculoplan_api::{ArmSpec, Bound, Method, PlanRequest, Simulate, SimulateOptions};
use musculoplan_core::calibration::experiment::{self, Candidate, DesignOptions, Region};
use musculoplan_core::calibration::fit::{self, Fit, FitOptions, Measurement, Noise, Observed};
use musculoplan_core::calibration::residual::{Balance, PoseNoise};
use musculoplan_core::calibration::symmetry::nearest_on_orbits;
use musculoplan_core::calibration::{self as cal, CalibrationError, MIN_MEASUREMENTS};
use musculoplan_core::equilibrium::rest_point;
use musculoplan_core::muscles::{ATTACHMENT_COORDINATES, coordinate_name};
use musculoplan_core::planner::{self, Model};
use musculoplan_core::robustness::sampling::Rng;
use musculoplan_core::scenarios;
use nalgebra::{Vector2, Vector6};

mod calibration_support;

use calibration_support::{
    PRIOR_SIGMA, final_errors, max, median, tenth_of_a_degree, truth, try_fit_joints,
};

/// The true arms of the offline study: the default arm with every
/// attachment coordinate off by σ = 1 mm, one draw per seed.
const TRUTH_SEEDS: [u64; 5] = [1, 2, 3, 4, 5];
/// The one design every true arm is measured with (a lab designs on its
/// nominal model, before it knows its errors).
const DESIGN_SEED: u64 = 7;

fn options(count: usize, seed: u64) -> DesignOptions {
    DesignOptions {
        count,
        candidates: 2000,
        lower: Vector6::repeat(10.0),
        upper: Vector6::repeat(300.0),
        region: Region::PAPER,
        seed,
        min_stiffness: 0.5,
        noise: PoseNoise::Joints(tenth_of_a_degree()),
        prior_sigma: PRIOR_SIGMA,
    }
}

/// The rest pose of each tension on the true arm (Newton from the pose the
/// nominal model predicts), plus Gaussian noise of `sigma` per joint. A
/// tension whose rest point on the truth is not stable is not measured (the
/// arm would go elsewhere); returns how many were.
fn measure(truth: &Model, chosen: &[Candidate], sigma: f64, rng: &mut Rng) -> Vec<Measurement> {
    chosen
        .iter()
        .filter_map(|c| {
            let rest = rest_point(&truth.arm, &truth.muscles, &c.tension, &c.theta).ok()?;
            let noise = Vector2::new(sigma * rng.gaussian(), sigma * rng.gaussian());
            rest.stable.then_some(Measurement {
                tension: c.tension,
                pose: Observed::Joints(rest.theta + noise),
            })
        })
        .collect()
}

fn fit_joints(measurements: &[Measurement], sigma: f64) -> Fit {
    try_fit_joints(measurements, sigma).unwrap()
}

fn fitted_spec(fit: &Fit) -> ArmSpec {
    Model {
        muscles: fit.muscles.clone(),
        ..Model::paper()
    }
    .to_spec()
}

fn rms(v: &[f64]) -> f64 {
    (v.iter().map(|x| x * x).sum::<f64>() / v.len() as f64).sqrt()
}

#[test]
fn exact_rest_poses_recover_every_direction_that_matters() {
    let design = experiment::design(&Model::paper(), &options(40, DESIGN_SEED)).unwrap();
    let nominal = Model::paper().muscles.coordinates();
    for seed in TRUTH_SEEDS {
        let (spec, truth) = truth(seed);
        // Exact poses, half of them given as end points (the forward
        // kinematics of the true rest pose, which shares the links).
        let mut measurements = measure(&truth, &design.chosen, 0.0, &mut Rng::new(0));
        for m in measurements.iter_mut().skip(1).step_by(2) {
            let Observed::Joints(theta) = m.pose else {
                unreachable!()
            };
            m.pose = Observed::Point(truth.arm.forward(&theta));
        }
        // Exact data with a declared accuracy of 0.1 µrad / 0.1 µm: the
        // prior then pulls the weakest observed direction (singular value
        // ~1e6 /m) by (σ_p·s)⁻² ≈ 1e-7 of its offset, nanometres.
        let fit = fit::fit(
            &Model::paper(),
            &measurements,
            &FitOptions {
                prior_sigma: PRIOR_SIGMA,
                noise: Noise {
                    joints: Some(1e-7),
                    point: Some(1e-7),
                },
            },
        )
        .unwrap();
        assert!(fit.converged, "seed {seed}: {} iterations", fit.iterations);
        assert!(fit.rejected.is_empty(), "seed {seed}: {:?}", fit.rejected);
        let fitted = fitted_spec(&fit);
        let mut worst: f64 = 0.0;
        for method in [Method::Conventional, Method::Shaped] {
            worst = worst.max(max(&final_errors(&fitted, &spec, method)));
        }
        // Twenty of the 24 singular values are data, four are the turns of
        // the single-joint muscles about their joints (exactly unobservable,
        // at round-off).
        let s = &fit.singular_values;
        let names: Vec<String> = fit.unobserved.iter().map(|&i| coordinate_name(i)).collect();
        println!(
            "seed {seed}: {} poses, {} iterations, worst final error {worst:.2e} m, \
             singular values {:.2e} … {:.2e} | {:.2e}, unobserved {names:?}",
            measurements.len(),
            fit.iterations,
            s[0],
            s[19],
            s[20]
        );
        assert!(worst <= 1e-6, "seed {seed}: {worst:e} m");
        assert!(s[19] > 1e-6 * s[0] && s[20] < 1e-12 * s[0], "{s:?}");
        // What no rest pose sees stays where the prior puts it: the fit is
        // the prior's point of its orbits, and the flagged coordinates (the
        // origins' perpendicular coordinates of m1..m4, along which the turn
        // moves them) moved by a fraction of σ_p only.
        assert_eq!(
            names,
            ["m1.origin.y", "m2.origin.y", "m3.origin.y", "m4.origin.y"]
        );
        let p = fit.muscles.coordinates();
        let arm = Model::paper().arm;
        let turned = nearest_on_orbits(&arm, &Model::paper().muscles, &p, &nominal);
        assert!((turned - p).amax() < 1e-12, "{:e}", (turned - p).amax());
        for &i in &fit.unobserved {
            let moved = (p[i] - nominal[i]).abs();
            assert!(
                moved < 0.5 * PRIOR_SIGMA,
                "seed {seed} {}: {moved:e}",
                coordinate_name(i)
            );
        }
    }
}

#[test]
fn with_a_tenth_of_a_degree_of_joint_noise_plans_on_the_fitted_arm_land_within_millimetres() {
    let sigma = tenth_of_a_degree();
    let design = experiment::design(&Model::paper(), &options(40, DESIGN_SEED)).unwrap();
    let nominal = planner::defaults();
    println!(
        "| seed | method | fitted median [mm] | fitted max [mm] | nominal median [mm] | nominal max [mm] |"
    );
    println!("|---|---|---|---|---|---|");
    for seed in TRUTH_SEEDS {
        let (spec, truth) = truth(seed);
        let measurements = measure(&truth, &design.chosen, sigma, &mut Rng::new(100 + seed));
        let fit = fit_joints(&measurements, sigma);
        assert!(fit.converged && fit.rejected.is_empty(), "seed {seed}");
        let fitted = fitted_spec(&fit);
        for method in [Method::Conventional, Method::Shaped] {
            let (f, n) = (
                final_errors(&fitted, &spec, method),
                final_errors(&nominal, &spec, method),
            );
            println!(
                "| {seed} | {method:?} | {:.2} | {:.2} | {:.1} | {:.1} |",
                median(&f) * 1e3,
                max(&f) * 1e3,
                median(&n) * 1e3,
                max(&n) * 1e3
            );
            assert!(median(&f) <= 2e-3, "seed {seed} {method:?}: {f:?}");
            assert!(max(&f) <= 5e-3, "seed {seed} {method:?}: {f:?}");
            assert!(median(&f) < 0.1 * median(&n), "seed {seed} {method:?}");
        }
        if seed == TRUTH_SEEDS[0] {
            // The rest point is where the simulated arm on the truth ends.
            for method in [Method::Conventional, Method::Shaped] {
                let req = PlanRequest {
                    method,
                    arm: Some(fitted.clone()),
                    plant: Some(spec.clone()),
                    simulate: Some(Simulate::Options(SimulateOptions {
                        duration: 20.0,
                        dt: 0.01,
                        ..SimulateOptions::default()
                    })),
                    ..scenarios::get("fig4").unwrap()
                };
                let plan = planner::plan(&req).unwrap();
                let simulated = plan.metrics.unwrap().final_error;
                let rest = (Vector2::from(plan.plant_equilibrium.unwrap().point)
                    - Vector2::from(req.goal))
                .norm();
                assert!(
                    (simulated - rest).abs() < 1e-6,
                    "{method:?}: {simulated} vs {rest}"
                );
            }
        }
    }
}

#[test]
fn the_residual_jacobian_is_the_central_difference_of_the_residual() {
    let (_, truth) = truth(11);
    let design = experiment::design(&Model::paper(), &options(10, 3)).unwrap();
    let h = 1e-7;
    let mut worst: f64 = 0.0;
    for (k, c) in design.chosen.iter().enumerate() {
        // Unit noise keeps the whitened numbers of order one; both kinds.
        let noise = if k % 2 == 0 {
            PoseNoise::Joints(1.0)
        } else {
            PoseNoise::Point(1.0)
        };
        let b = Balance::new(&truth.arm, &truth.muscles, &c.theta, &c.tension, noise).unwrap();
        let exact = b.jacobian(&truth.arm, &truth.muscles);
        let p = truth.muscles.coordinates();
        for i in 0..ATTACHMENT_COORDINATES {
            let at = |d: f64| {
                let mut q = p;
                q[i] += d;
                b.residual(&truth.arm, &truth.muscles.with_coordinates(&q))
            };
            let numeric = (at(h) - at(-h)) / (2.0 * h);
            let scale = exact.amax();
            let err = (numeric - exact.column(i)).amax() / scale;
            worst = worst.max(err);
            // Truncation (h/10 mm)² ≈ 1e-10 and round-off ε·|e|/h ≈ 1e-9
            // relative: 1e-6 leaves room without hiding a wrong term.
            assert!(err < 1e-6, "pose {k} {}: {err:e}", coordinate_name(i));
        }
    }
    println!("worst relative error {worst:.2e}");
    assert!(worst > 0.0);
}

#[test]
fn the_design_beats_random_tensions_of_the_same_count() {
    let sigma = tenth_of_a_degree();
    let model = Model::paper();
    let (mut designed, mut random) = (Vec::new(), Vec::new());
    for seed in TRUTH_SEEDS {
        let opts = options(24, 100 + seed);
        let design = experiment::design(&model, &opts).unwrap();
        // Random tensions: the first 24 candidates of the same seeded pool,
        // a uniform draw from it.
        let pool = experiment::candidates(&model, &opts).unwrap();
        assert_eq!(pool.len(), 2000);
        let picked = &pool[..24];
        let std_random = experiment::predicted_std(&model, picked, opts.noise, PRIOR_SIGMA);
        let geometric = |s: &nalgebra::SVector<f64, 24>| s.map(f64::ln).mean().exp();
        println!(
            "seed {seed}: predicted σ, geometric mean over the 24: designed {:.3e} m, random {:.3e} m",
            geometric(&design.predicted_std),
            geometric(&std_random)
        );
        assert!(geometric(&design.predicted_std) < 0.8 * geometric(&std_random));
        let (spec, truth) = truth(seed);
        for (chosen, out) in [(&design.chosen[..], &mut designed), (picked, &mut random)] {
            let measurements = measure(&truth, chosen, sigma, &mut Rng::new(200 + seed));
            let fit = fit_joints(&measurements, sigma);
            for method in [Method::Conventional, Method::Shaped] {
                out.extend(final_errors(&fitted_spec(&fit), &spec, method));
            }
        }
    }
    println!(
        "final error over 5 arms × 9 goals × 2 methods: designed median {:.2} mm, RMS {:.2} mm; \
         random median {:.2} mm, RMS {:.2} mm",
        median(&designed) * 1e3,
        rms(&designed) * 1e3,
        median(&random) * 1e3,
        rms(&random) * 1e3
    );
    assert!(median(&designed) < median(&random));
    assert!(rms(&designed) < rms(&random));
}

/// A tension whose goal is an unstable equilibrium of the default arm: the
/// paper's shaped problem at Table 3's E, with no stiffness floor.
fn unstable_measurement() -> Measurement {
    let plan = planner::plan(&PlanRequest {
        min_stiffness: None,
        simulate: Some(Simulate::Enabled(false)),
        ..scenarios::get("table3-e").unwrap()
    })
    .unwrap();
    assert!(!plan.stability.stable);
    Measurement {
        tension: Vector6::from(plan.tension),
        pose: Observed::Joints(Vector2::from(plan.goal_joint)),
    }
}

#[test]
fn a_pose_that_is_no_stable_rest_pose_is_reported_and_left_out() {
    let sigma = tenth_of_a_degree();
    let design = experiment::design(&Model::paper(), &options(12, DESIGN_SEED)).unwrap();
    let (_, truth) = truth(1);
    let good = measure(&truth, &design.chosen, sigma, &mut Rng::new(9));
    let mut with_bad = good.clone();
    with_bad.insert(3, unstable_measurement());
    let clean = fit_joints(&good, sigma);
    let fit = fit_joints(&with_bad, sigma);
    assert_eq!(fit.rejected.len(), 1, "{:?}", fit.rejected);
    let (index, why) = &fit.rejected[0];
    assert_eq!(*index, 3);
    assert!(
        why.to_string().contains("not a stable equilibrium"),
        "{why}"
    );
    // Left out, not down-weighted: the fit is the one without it, bit for bit.
    assert_eq!(fit.muscles, clean.muscles);
    assert_eq!(fit.std, clean.std);
    assert_eq!(fit.residuals.len(), with_bad.len());
    assert_eq!(fit.residuals[4], clean.residuals[3]);

    // With fewer usable poses than a fit needs, the error says how many.
    let mut too_few = good[..MIN_MEASUREMENTS].to_vec();
    too_few[0] = unstable_measurement();
    let e = try_fit_joints(&too_few, sigma).unwrap_err();
    assert!(
        matches!(e, CalibrationError::TooFewUsable { usable: 9, .. }),
        "{e:?}"
    );
    let text = e.to_string();
    assert!(
        text.contains("at least 10") && text.contains("measurements[0]"),
        "{text}"
    );
}

fn assert_refused(e: musculoplan_core::error::Error, field: &str, code: &str) {
    assert_eq!(
        (e.field.as_deref(), e.code.as_str()),
        (Some(field), code),
        "{}",
        e.message
    );
}

/// A measurement as a request carries it.
fn wire(m: &Measurement) -> musculoplan_api::calibration::Measurement {
    let (joints, point) = match m.pose {
        Observed::Joints(t) => (Some([t[0], t[1]]), None),
        Observed::Point(x) => (None, Some([x[0], x[1]])),
    };
    musculoplan_api::calibration::Measurement {
        tension: std::array::from_fn(|j| m.tension[j]),
        joints,
        point,
    }
}

/// A valid request: 12 exact rest poses of the default arm (so the fit is
/// the default arm), from a design.
fn request() -> CalibrateRequest {
    let design = experiment::design(&Model::paper(), &options(12, DESIGN_SEED)).unwrap();
    CalibrateRequest {
        arm: None,
        prior_sigma: PRIOR_SIGMA,
        measurements: design
            .chosen
            .iter()
            .map(|c| {
                wire(&Measurement {
                    tension: c.tension,
                    pose: Observed::Joints(c.theta),
                })
            })
            .collect(),
        noise: NoiseSpec {
            joints: Some(1e-3),
            point: None,
        },
        fit: FitSpec::default(),
    }
}

#[test]
fn a_request_of_exact_rest_poses_of_the_nominal_arm_returns_it() {
    let resp = cal::calibrate(&request()).unwrap();
    let nominal = planner::defaults();
    let (got, want) = (resp.arm.muscles.unwrap(), nominal.muscles.unwrap());
    for (g, w) in got.iter().zip(&want) {
        for (a, b) in [(g.origin.at, w.origin.at), (g.insertion.at, w.insertion.at)] {
            assert!((a[0] - b[0]).abs() < 1e-12 && (a[1] - b[1]).abs() < 1e-12);
        }
        assert_eq!(g.name, w.name);
    }
    assert_eq!(resp.arm.links, nominal.links);
    assert_eq!(resp.std.len(), 6);
    assert_eq!(resp.residuals.len(), 12);
    assert!(
        resp.residuals
            .iter()
            .all(|r| r.joints.unwrap()[0].abs() < 1e-9)
    );
    assert_eq!(resp.observability.singular_values.len(), 24);
    assert!(resp.rejected.is_empty());
    assert_eq!(
        resp.status,
        musculoplan_api::calibration::FitStatus::Converged
    );
}

#[test]
fn bad_requests_are_refused_naming_the_field() {
    type Patch = fn(&mut CalibrateRequest);
    let cases: Vec<(Patch, &str, &str)> = vec![
        (
            |r| r.measurements.truncate(9),
            "measurements",
            "out_of_range",
        ),
        (
            |r| r.measurements[2].tension[4] = f64::NAN,
            "measurements[2].tension",
            "not_finite",
        ),
        (
            |r| r.measurements[2].tension[1] = -1.0,
            "measurements[2].tension",
            "out_of_range",
        ),
        (
            |r| r.measurements[2].tension[1] = 2e6,
            "measurements[2].tension",
            "out_of_range",
        ),
        (
            |r| r.measurements[5].joints = Some([f64::INFINITY, 1.0]),
            "measurements[5].joints",
            "not_finite",
        ),
        (
            |r| r.measurements[5].point = Some([0.1, 0.3]),
            "measurements[5]",
            "invalid_request",
        ),
        (
            |r| r.measurements[5].joints = None,
            "measurements[5]",
            "invalid_request",
        ),
        (
            |r| {
                r.measurements[6].joints = None;
                r.measurements[6].point = Some([0.9, 0.1]);
                r.noise.point = Some(1e-3);
            },
            "measurements[6].point",
            "unreachable",
        ),
        (|r| r.prior_sigma = 0.0, "prior_sigma", "out_of_range"),
        (|r| r.prior_sigma = -1e-3, "prior_sigma", "out_of_range"),
        (|r| r.prior_sigma = f64::NAN, "prior_sigma", "not_finite"),
        (|r| r.noise.joints = None, "noise.joints", "invalid_request"),
        (
            |r| r.noise.joints = Some(0.0),
            "noise.joints",
            "out_of_range",
        ),
        (
            |r| r.noise.point = Some(1e-3),
            "noise.point",
            "invalid_request",
        ),
        (|r| r.fit.links = true, "fit.links", "invalid_request"),
        (
            |r| r.fit.attachments = false,
            "fit.attachments",
            "invalid_request",
        ),
        (
            |r| {
                r.measurements.truncate(MIN_MEASUREMENTS);
                r.measurements[0] = wire(&unstable_measurement());
            },
            "measurements",
            "out_of_range",
        ),
    ];
    for (patch, field, code) in cases {
        let mut req = request();
        patch(&mut req);
        assert_refused(cal::calibrate(&req).unwrap_err(), field, code);
    }
    let mut many = request();
    many.measurements = vec![many.measurements[0]; 1001];
    assert_eq!(
        cal::calibrate(&many).unwrap_err().field.as_deref(),
        Some("measurements")
    );
    let few = {
        let mut r = request();
        r.measurements.truncate(4);
        cal::calibrate(&r).unwrap_err()
    };
    assert!(few.message.contains("needs 10 to 1000"), "{}", few.message);
}

fn experiment_request() -> ExperimentRequest {
    ExperimentRequest {
        arm: None,
        count: 12,
        v_min: Bound::Scalar(10.0),
        v_max: Bound::Scalar(300.0),
        region: None,
        seed: 5,
        candidates: 500,
        noise: None,
        prior_sigma: PRIOR_SIGMA,
        min_stiffness: 0.5,
    }
}

#[test]
fn an_experiment_request_returns_reachable_stable_rest_poses_within_the_bounds() {
    let resp = cal::design_experiment(&experiment_request()).unwrap();
    assert_eq!(resp.tensions.len(), 12);
    assert_eq!(resp.candidates, 500);
    let model = Model::paper();
    for (v, pose) in resp.tensions.iter().zip(&resp.rest_poses) {
        assert!(v.iter().all(|&t| (10.0..=300.0).contains(&t)), "{v:?}");
        let theta = Vector2::from(pose.joints);
        let x = Vector2::from(pose.point);
        assert!((model.arm.forward(&theta) - x).norm() < 1e-12);
        assert!((Region::PAPER.x[0]..=Region::PAPER.x[1]).contains(&x[0]));
        assert!((Region::PAPER.y[0]..=Region::PAPER.y[1]).contains(&x[1]));
        // θ is the rest point of v on the nominal arm, and a stiff one.
        let rest = rest_point(&model.arm, &model.muscles, &Vector6::from(*v), &theta).unwrap();
        assert!(rest.stable && (rest.theta - theta).norm() < 1e-9);
        assert!(rest.stiffness.symmetric_eigenvalues().min() >= 0.5 - 1e-9);
    }
    // Distinct: no tension chosen twice.
    for (i, a) in resp.tensions.iter().enumerate() {
        assert!(resp.tensions[..i].iter().all(|b| b != a));
    }
    // Seeded: the same request gives the same design, another seed another.
    assert_eq!(cal::design_experiment(&experiment_request()).unwrap(), resp);
    let other = cal::design_experiment(&ExperimentRequest {
        seed: 6,
        ..experiment_request()
    })
    .unwrap();
    assert_ne!(other.tensions, resp.tensions);
}

#[test]
fn bad_experiment_requests_are_refused_naming_the_field() {
    type Patch = fn(&mut ExperimentRequest);
    let cases: Vec<(Patch, &str, &str)> = vec![
        (|r| r.count = 9, "count", "out_of_range"),
        (|r| r.count = 201, "count", "out_of_range"),
        (|r| r.candidates = 11, "candidates", "out_of_range"),
        (|r| r.candidates = 20_001, "candidates", "out_of_range"),
        (|r| r.v_max = Bound::Scalar(f64::NAN), "v_max", "not_finite"),
        (|r| r.v_min = Bound::Scalar(-1.0), "v_min", "out_of_range"),
        (|r| r.v_min = Bound::Scalar(400.0), "v_min", "out_of_range"),
        (
            |r| {
                r.region = Some(musculoplan_api::calibration::RegionSpec {
                    x: [0.1, -0.1],
                    y: [0.2, 0.3],
                })
            },
            "region.x",
            "out_of_range",
        ),
        (
            |r| {
                r.region = Some(musculoplan_api::calibration::RegionSpec {
                    x: [0.1, 0.2],
                    y: [f64::NAN, 0.3],
                })
            },
            "region.y",
            "not_finite",
        ),
        (
            // Beyond reach: no candidate at all.
            |r| {
                r.region = Some(musculoplan_api::calibration::RegionSpec {
                    x: [0.7, 0.8],
                    y: [0.7, 0.8],
                })
            },
            "region",
            "infeasible",
        ),
        (|r| r.prior_sigma = 0.0, "prior_sigma", "out_of_range"),
        (|r| r.min_stiffness = -1.0, "min_stiffness", "out_of_range"),
        (
            |r| {
                r.noise = Some(NoiseSpec {
                    joints: Some(1e-3),
                    point: Some(1e-3),
                })
            },
            "noise",
            "invalid_request",
        ),
        (
            |r| {
                r.noise = Some(NoiseSpec {
                    joints: Some(1.0),
                    point: None,
                })
            },
            "noise.joints",
            "out_of_range",
        ),
    ];
    for (patch, field, code) in cases {
        let mut req = experiment_request();
        patch(&mut req);
        assert_refused(cal::design_experiment(&req).unwrap_err(), field, code);
    }
}

#[test]
fn an_empty_experiment_names_the_constraint_that_empties_it() {
    // Each request differs from a designable one in one field; the error
    // names that field, and restoring it alone gives a design.
    type Patch = fn(&mut ExperimentRequest);
    let cases: Vec<(Patch, Patch, &str, &str)> = vec![
        (
            |r| r.min_stiffness = 1000.0,
            |r| r.min_stiffness = 0.5,
            "min_stiffness",
            "min_stiffness 1000 N·m/rad",
        ),
        (
            |r| r.v_max = Bound::Scalar(11.0),
            |r| r.v_max = Bound::Scalar(300.0),
            "v_max",
            "v_max [10, 11]",
        ),
        (
            |r| {
                r.region = Some(musculoplan_api::calibration::RegionSpec {
                    x: [0.7, 0.8],
                    y: [0.7, 0.8],
                });
                // A floor no pose could meet either: the region, checked
                // first, is what leaves nothing to check it on.
                r.min_stiffness = 1000.0;
            },
            |r| {
                r.region = None;
                r.min_stiffness = 0.5;
            },
            "region",
            "goals drawn in the region",
        ),
    ];
    for (patch, restore, field, says) in cases {
        let mut req = experiment_request();
        patch(&mut req);
        let e = cal::design_experiment(&req).unwrap_err();
        assert_refused(e.clone(), field, "infeasible");
        assert!(e.message.contains(says), "{}", e.message);
        restore(&mut req);
        let design = cal::design_experiment(&req).unwrap();
        assert_eq!(design.tensions.len(), req.count as usize);
    }
}
