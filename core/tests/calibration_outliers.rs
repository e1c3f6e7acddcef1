//! Rest poses a fit must survive (docs/calibration.md §4): outlying poses
//! are named and the rest fitted as if they were absent, the collapse of
//! the moment arms cannot pass as converged, and repeated or unobservable
//! poses are refused.

mod calibration_support;

use calibration_support::{
    PRIOR_SIGMA, final_errors, max, median, tenth_of_a_degree, truth, try_fit_joints,
};
use musculoplan_api::calibration::{
    CalibrateRequest, CalibrateResponse, ExperimentRequest, FitSpec, FitStatus,
    Measurement as WireMeasurement, NoiseSpec,
};
use musculoplan_api::{ArmSpec, Method};
use musculoplan_core::calibration::fit::{Measurement, Observed};
use musculoplan_core::calibration::{self as cal, CalibrationError};
use musculoplan_core::equilibrium::rest_point;
use musculoplan_core::planner::{self, Model};
use musculoplan_core::robustness::sampling::Rng;
use nalgebra::{Matrix6, Vector2, Vector6};

/// The outlier scenario of docs/calibration.md §4.2: the true arm is the default one with N(0,
/// 1 mm) on each attachment coordinate (seed 1); the 40 tensions are what
/// `POST /v1/calibrate/experiment` designs for `{"count": 40, "v_min": 10,
/// "v_max": 300, "seed": 1}`; each is measured at its rest pose on the true
/// arm (Newton's method from the predicted pose) with 0.1° of Gaussian
/// noise per joint (seed 42). All 40 come to a stable rest there.
fn scenario() -> (ArmSpec, Vec<WireMeasurement>) {
    let design: ExperimentRequest =
        serde_json::from_str(r#"{"count": 40, "v_min": 10, "v_max": 300, "seed": 1}"#).unwrap();
    let design = cal::design_experiment(&design).unwrap();
    let (spec, truth) = truth(1);
    let sigma = tenth_of_a_degree();
    let mut rng = Rng::new(42);
    let measurements: Vec<WireMeasurement> = design
        .tensions
        .iter()
        .zip(&design.rest_poses)
        .map(|(t, pose)| {
            let v = Vector6::from(*t);
            let rest =
                rest_point(&truth.arm, &truth.muscles, &v, &Vector2::from(pose.joints)).unwrap();
            assert!(rest.stable);
            let theta = rest.theta + Vector2::new(sigma * rng.gaussian(), sigma * rng.gaussian());
            WireMeasurement {
                tension: *t,
                joints: Some([theta[0], theta[1]]),
                point: None,
            }
        })
        .collect();
    assert_eq!(measurements.len(), 40);
    (spec, measurements)
}

fn request(measurements: Vec<WireMeasurement>, noise: f64) -> CalibrateRequest {
    CalibrateRequest {
        arm: None,
        prior_sigma: PRIOR_SIGMA,
        measurements,
        noise: NoiseSpec {
            joints: Some(noise),
            point: None,
        },
        fit: FitSpec::default(),
    }
}

/// The largest distance of a fitted attachment point from its nominal
/// place [m], and the shortest of a fitted insertion from the joint it
/// turns about ([0, 0] in its link's frame) [m].
fn shift_and_reach(arm: &ArmSpec) -> (f64, f64) {
    let (fitted, nominal) = (
        arm.muscles.as_ref().unwrap(),
        planner::defaults().muscles.unwrap(),
    );
    let mut shift: f64 = 0.0;
    let mut reach = f64::INFINITY;
    for (f, n) in fitted.iter().zip(&nominal) {
        for (a, b) in [(f.origin.at, n.origin.at), (f.insertion.at, n.insertion.at)] {
            shift = shift.max((Vector2::from(a) - Vector2::from(b)).norm());
        }
        reach = reach.min(Vector2::from(f.insertion.at).norm());
    }
    (shift, reach)
}

/// Adds `bumps` (measurement, radians on its first joint) to the scenario,
/// fits, and checks: exactly the bumped poses are named as outliers, with
/// residuals of tens of σ; nothing else is rejected; the answer is the fit
/// of the other poses alone, bit for bit; the arm has not collapsed and is
/// `converged`; and plans on it at the nine goals bring the true arm within
/// 2 mm of the goal in median, with either method.
fn survives(bumps: &[(usize, f64)], noise: f64) -> CalibrateResponse {
    let (spec, clean) = scenario();
    let mut measurements = clean.clone();
    for &(i, d) in bumps {
        measurements[i].joints.as_mut().unwrap()[0] += d;
    }
    let resp = cal::calibrate(&request(measurements, noise)).unwrap();
    let mut named: Vec<u32> = bumps.iter().map(|&(i, _)| i as u32).collect();
    named.sort_unstable();
    let found: Vec<u32> = resp.outliers.iter().map(|o| o.index).collect();
    assert_eq!(found, named, "{:?}", resp.outliers);
    for o in &resp.outliers {
        assert!(o.residual > 50.0, "{o:?}");
        assert!(o.reason.contains("σ of the noise"), "{}", o.reason);
    }
    assert!(resp.rejected.is_empty(), "{:?}", resp.rejected);
    assert_eq!(resp.status, FitStatus::Converged, "{:?}", resp.reason);
    assert_eq!(resp.reason, None);

    let others: Vec<WireMeasurement> = clean
        .iter()
        .enumerate()
        .filter(|(i, _)| bumps.iter().all(|(b, _)| b != i))
        .map(|(_, m)| *m)
        .collect();
    let without = cal::calibrate(&request(others, noise)).unwrap();
    assert!(without.outliers.is_empty(), "{:?}", without.outliers);
    assert_eq!(resp.arm, without.arm);
    assert_eq!(resp.std, without.std);

    let (shift, reach) = shift_and_reach(&resp.arm);
    assert!(shift < 5.0 * PRIOR_SIGMA, "moved {shift:e} m");
    assert!(reach > 0.015, "an insertion {reach:e} m from its joint");

    for method in [Method::Conventional, Method::Shaped] {
        let errors = final_errors(&resp.arm, &spec, method);
        println!(
            "{bumps:?} at σ = {noise:.2e} rad, {method:?}: median {:.2} mm, max {:.2} mm; \
             outliers {:?}",
            median(&errors) * 1e3,
            max(&errors) * 1e3,
            resp.outliers
                .iter()
                .map(|o| (o.index, o.residual.round()))
                .collect::<Vec<_>>()
        );
        assert!(median(&errors) <= 2e-3, "{method:?}: {errors:?}");
    }
    resp
}

#[test]
fn one_pose_off_by_a_fifth_of_a_radian_is_named_and_left_out() {
    survives(&[(5, 0.2)], tenth_of_a_degree());
}

#[test]
fn one_pose_off_by_three_tenths_with_the_noise_understated_is_named_and_left_out() {
    // Declared 1e-3 rad against the true 0.1° (1.75e-3 rad): the threshold
    // follows the residual scale, so no good pose is taken for an outlier.
    survives(&[(5, 0.3)], 1e-3);
}

#[test]
fn three_poses_off_by_two_to_three_tenths_are_named_and_left_out() {
    survives(&[(3, 0.2), (17, -0.25), (29, 0.3)], tenth_of_a_degree());
    survives(&[(0, -0.3), (11, 0.25), (38, -0.2)], 1e-3);
}

#[test]
fn clean_poses_have_no_outliers_and_the_answer_is_their_least_squares_fit() {
    let (spec, clean) = scenario();
    let resp = cal::calibrate(&request(clean, tenth_of_a_degree())).unwrap();
    assert!(resp.outliers.is_empty() && resp.rejected.is_empty());
    assert_eq!(resp.status, FitStatus::Converged);
    let errors = final_errors(&resp.arm, &spec, Method::Conventional);
    assert!(median(&errors) <= 2e-3, "{errors:?}");
}

#[test]
fn a_fit_that_moves_points_far_beyond_the_prior_is_flagged_not_converged() {
    // A prior of 0.1 mm around an arm that is 1 mm off: the data move the
    // points by ~10 prior σ, which a rig built to its drawing cannot be.
    let (_, clean) = scenario();
    let resp = cal::calibrate(&CalibrateRequest {
        prior_sigma: 1e-4,
        ..request(clean, tenth_of_a_degree())
    })
    .unwrap();
    assert_eq!(resp.status, FitStatus::FarFromPrior);
    let reason = resp.reason.unwrap();
    assert!(
        reason.contains("prior σ") && reason.contains("'s "),
        "{reason}"
    );
}

fn core_measurement(m: &WireMeasurement) -> Measurement {
    Measurement {
        tension: Vector6::from(m.tension),
        pose: Observed::Joints(Vector2::from(m.joints.unwrap())),
    }
}

#[test]
fn repeated_poses_count_once() {
    let (_, clean) = scenario();
    let cases: [(Vec<WireMeasurement>, &str); 3] = [
        (vec![clean[0]; 12], "only 1 of the 12"),
        (
            clean[..5].iter().chain(&clean[..5]).copied().collect(),
            "only 5 of the 10",
        ),
        // A tension twice another rests at the same pose.
        (
            clean[..9]
                .iter()
                .copied()
                .chain([WireMeasurement {
                    tension: clean[4].tension.map(|t| 2.0 * t),
                    ..clean[4]
                }])
                .collect(),
            "only 9 of the 10",
        ),
    ];
    for (measurements, text) in cases {
        let e = cal::calibrate(&request(measurements.clone(), tenth_of_a_degree())).unwrap_err();
        assert_eq!(
            (e.field.as_deref(), e.code.as_str()),
            (Some("measurements"), "out_of_range")
        );
        assert!(e.message.contains(text), "{}", e.message);
        let core: Vec<Measurement> = measurements.iter().map(core_measurement).collect();
        assert!(matches!(
            try_fit_joints(&core, tenth_of_a_degree()),
            Err(CalibrationError::TooFewDistinct { .. })
        ));
    }
    // Ten distinct poses are enough.
    let ten: Vec<Measurement> = clean[..10].iter().map(core_measurement).collect();
    assert!(try_fit_joints(&ten, tenth_of_a_degree()).is_ok());
}

#[test]
fn distinct_tensions_that_all_rest_at_one_pose_are_refused_as_unobservable() {
    // Tensions differing only in the null space of W(θ) (Eq. 5) all rest at
    // θ: twelve distinct poses of the data, but a single measured pose,
    // which determines at most two of the four coordinates of each muscle.
    let model = Model::paper();
    let (_, clean) = scenario();
    let base = core_measurement(&clean[0]);
    let Observed::Joints(theta) = base.pose else {
        unreachable!()
    };
    let rest = rest_point(&model.arm, &model.muscles, &base.tension, &theta).unwrap();
    let w = model.muscles.moment_arms(&model.arm, &rest.theta);
    let null = Matrix6::identity() - w.pseudo_inverse(1e-12).unwrap() * w;
    let step = 0.3 * base.tension.min();
    let measurements: Vec<Measurement> = (0..12)
        .map(|k| {
            let n = null.column(k % 6) * if k < 6 { 1.0 } else { -1.0 };
            Measurement {
                tension: base.tension + n * (step / n.norm()),
                pose: Observed::Joints(rest.theta),
            }
        })
        .collect();
    for m in &measurements {
        assert!(m.tension.min() > 0.0);
        assert!((w * m.tension).norm() < 1e-9 * m.tension.norm());
    }
    let e = try_fit_joints(&measurements, tenth_of_a_degree()).unwrap_err();
    let CalibrationError::Unobservable {
        determined, needed, ..
    } = &e
    else {
        panic!("{e:?}");
    };
    assert_eq!(*needed, 20);
    assert!(*determined <= 12, "{e}");
    assert!(e.to_string().contains("unobserved: m"), "{e}");
}
