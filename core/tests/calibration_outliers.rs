use musculoplan_api::calibration::{CalibrateRequest, ExperimentRequest, FitSpec, NoiseSpec, Measurement as WireMeasurement};
use musculoplan_api::ArmSpec;
use musculoplan_core::calibration as cal;
use musculoplan_core::equilibrium::rest_point;
use musculoplan_core::planner::{self, Model};
use musculoplan_core::robustness::sampling::{Perturbation, Rng, perturbed};
use nalgebra::{Vector2, Vector6};

fn truth(seed: u64) -> (ArmSpec, Model) {
    let spec = perturbed(&planner::defaults(), &Perturbation { attachment: 1e-3, ..Perturbation::default() }, &mut Rng::new(seed));
    let model = Model::from_spec(Some(&spec)).unwrap();
    (spec, model)
}

#[test]
fn explore() {
    let design: ExperimentRequest = serde_json::from_str(r#"{"count":40,"v_min":10,"v_max":300,"seed":1}"#).unwrap();
    let design = cal::design_experiment(&design).unwrap();
    let (_spec, truth) = truth(1);
    let sigma = 0.1_f64.to_radians();
    let mut rng = Rng::new(42);
    let mut ms = Vec::new();
    for (t, pose) in design.tensions.iter().zip(&design.rest_poses) {
        let v = Vector6::from(*t);
        let Ok(rest) = rest_point(&truth.arm, &truth.muscles, &v, &Vector2::from(pose.joints)) else { continue };
        if !rest.stable { continue; }
        let th = rest.theta + Vector2::new(sigma * rng.gaussian(), sigma * rng.gaussian());
        ms.push(WireMeasurement { tension: *t, joints: Some([th[0], th[1]]), point: None });
    }
    println!("{} measured", ms.len());
    for (label, bump) in [("clean", vec![]), ("one", vec![(5usize, 0.2)]), ("one03", vec![(5usize, 0.3)]), ("three", vec![(3, 0.2), (17, 0.25), (29, 0.3)]), ("threeneg", vec![(0, -0.2), (11, 0.25), (38, -0.3)])] {
        for noise in [sigma, 1e-3] {
        let mut m = ms.clone();
        for &(i, d) in &bump { m[i].joints.as_mut().unwrap()[0] += d; }
        let req = CalibrateRequest { arm: None, prior_sigma: 0.002, measurements: m, noise: NoiseSpec { joints: Some(noise), point: None }, fit: FitSpec::default() };
        let t0 = std::time::Instant::now();
        match cal::calibrate(&req) {
            Ok(r) => {
                let ins: Vec<_> = r.arm.muscles.as_ref().unwrap().iter().map(|m| m.insertion.at[0]).collect();
                println!("{label} {noise}: {:?} {:?} it {} rejected {:?} outliers {:?} ins {:?} {:?}", r.status, r.reason, r.iterations, r.rejected, r.outliers.iter().map(|o| (o.index, o.residual)).collect::<Vec<_>>(), ins, t0.elapsed());
            }
            Err(e) => println!("{label}: error {}", e.message),
        }
        }
    }
}
