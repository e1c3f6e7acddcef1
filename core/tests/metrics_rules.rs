//! The metrics describe the motion, not the output grid, and `converged`
//! means the arm is at the goal and at rest there.

use musculoplan_api::{Method, PlanRequest, Simulate, SimulateOptions};
use musculoplan_core::planner::{self, REST_SPEED};

fn request(duration: f64, dt: f64) -> PlanRequest {
    PlanRequest {
        simulate: Some(Simulate::Options(SimulateOptions {
            duration,
            dt,
            ..SimulateOptions::default()
        })),
        ..PlanRequest::new([0.2, 0.4], [-0.2, 0.2])
    }
}

#[test]
fn metrics_do_not_depend_on_the_output_step() {
    let fine = planner::plan(&request(5.0, 0.001)).unwrap();
    let fm = fine.metrics.unwrap();
    for dt in [0.002, 0.0105, 0.25, 0.5] {
        let coarse = planner::plan(&request(5.0, dt)).unwrap();
        let m = coarse.metrics.unwrap();
        let sim = coarse.simulation.unwrap();
        // The response keeps the requested grid...
        assert_eq!(
            sim.t.len(),
            musculoplan_core::simulation::output_samples(5.0, dt).unwrap()
        );
        assert_eq!(*sim.t.last().unwrap(), 5.0);
        // ...and the metrics come from a grid of at most 2 ms: the same
        // motion to the integrator's tolerance (its steps do not depend on
        // the output grid; only the sampled instants differ).
        assert!(
            (m.max_deviation - fm.max_deviation).abs() < 2e-5,
            "dt {dt}: {} vs {}",
            m.max_deviation,
            fm.max_deviation
        );
        assert!(
            (m.peak_speed - fm.peak_speed).abs() < 2e-3 * fm.peak_speed,
            "dt {dt}"
        );
        assert!((m.final_error - fm.final_error).abs() < 1e-9);
        assert!(
            (m.settling_time.unwrap() - fm.settling_time.unwrap()).abs() <= 2e-3,
            "dt {dt}"
        );
    }
}

#[test]
fn converged_requires_the_arm_at_rest() {
    // Viscosity 0.3 on both links: at 3.211 s the conventional run is inside
    // the 1 mm disc but still moving at 2 cm/s.
    let mut arm = planner::defaults();
    for link in arm.links.as_mut().unwrap() {
        link.viscosity = 0.3;
    }
    let req = |duration: f64| PlanRequest {
        method: Method::Conventional,
        arm: Some(arm.clone()),
        ..request(duration, 0.001)
    };
    let early = planner::plan(&req(3.211)).unwrap().metrics.unwrap();
    assert!(
        early.final_error <= 1e-3,
        "inside the disc: {}",
        early.final_error
    );
    assert!(
        early.final_speed > 10.0 * REST_SPEED,
        "still moving: {}",
        early.final_speed
    );
    assert!(!early.converged);
    let late = planner::plan(&req(30.0)).unwrap().metrics.unwrap();
    assert!(late.final_speed <= REST_SPEED && late.final_error <= 1e-3);
    assert!(late.converged);
}
