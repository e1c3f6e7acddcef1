//! What the calibration tests share: the true arms of the offline study and
//! the final error of plans made on a fitted arm and run on the truth.

use musculoplan_api::{ArmSpec, Method, PlanRequest, Simulate, SimulateOptions};
use musculoplan_core::calibration::CalibrationError;
use musculoplan_core::calibration::fit::{self, Fit, FitOptions, Measurement, Noise};
use musculoplan_core::planner::{self, Model};
use musculoplan_core::robustness::sampling::{Perturbation, Rng, perturbed};
use musculoplan_core::scenarios;
use nalgebra::Vector2;

/// σ of the prior of every fit [m].
pub const PRIOR_SIGMA: f64 = 0.002;

/// 0.1° [rad], the joint noise of the study.
pub fn tenth_of_a_degree() -> f64 {
    0.1_f64.to_radians()
}

/// A fit of joint measurements on the default arm, with noise `sigma`
/// [rad] and the prior of [`PRIOR_SIGMA`].
pub fn try_fit_joints(measurements: &[Measurement], sigma: f64) -> Result<Fit, CalibrationError> {
    fit::fit(
        &Model::paper(),
        measurements,
        &FitOptions {
            prior_sigma: PRIOR_SIGMA,
            noise: Noise {
                joints: Some(sigma),
                point: None,
            },
        },
    )
}

/// A true arm: the default arm with every attachment coordinate off by an
/// independent Gaussian error of σ = 1 mm, drawn with `seed`.
pub fn truth(seed: u64) -> (ArmSpec, Model) {
    let spec = perturbed(
        &planner::defaults(),
        &Perturbation {
            attachment: 1e-3,
            ..Perturbation::default()
        },
        &mut Rng::new(seed),
    );
    let model = Model::from_spec(Some(&spec)).unwrap();
    (spec, model)
}

/// Final error [m] at the nine paper goals of a plan made on `arm` and run
/// on `plant`: the distance from the goal of the plant's stable rest point,
/// or, where Newton's method finds none near the goal (a plan on the
/// nominal arm can miss by 20 cm), of where a 20 s simulation ends.
pub fn final_errors(arm: &ArmSpec, plant: &ArmSpec, method: Method) -> Vec<f64> {
    scenarios::all()
        .into_iter()
        .map(|(name, req)| {
            let req = PlanRequest {
                method,
                arm: Some(arm.clone()),
                plant: Some(plant.clone()),
                simulate: Some(Simulate::Enabled(false)),
                ..req
            };
            let plan = planner::plan(&req).unwrap_or_else(|e| panic!("{name}: {e}"));
            match plan.plant_equilibrium.filter(|rest| rest.stable) {
                Some(rest) => (Vector2::from(rest.point) - Vector2::from(req.goal)).norm(),
                None => {
                    let simulated = planner::plan(&PlanRequest {
                        simulate: Some(Simulate::Options(SimulateOptions {
                            duration: 20.0,
                            dt: 0.01,
                            ..SimulateOptions::default()
                        })),
                        ..req
                    })
                    .unwrap();
                    simulated.metrics.unwrap().final_error
                }
            }
        })
        .collect()
}

pub fn median(v: &[f64]) -> f64 {
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    let n = s.len();
    if n % 2 == 1 {
        s[n / 2]
    } else {
        0.5 * (s[n / 2 - 1] + s[n / 2])
    }
}

pub fn max(v: &[f64]) -> f64 {
    v.iter().copied().fold(0.0, f64::max)
}
