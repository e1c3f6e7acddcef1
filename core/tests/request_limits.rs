//! The output-sample limit is one number: the planner accepts a simulation
//! grid exactly when the integrator does, and its message says the limit
//! the constant holds (the OpenAPI description, from the same wire type's
//! doc comment, says "at most 100 001").

use musculoplan_api::{PlanRequest, Simulate, SimulateOptions};
use musculoplan_core::planner;
use musculoplan_core::simulation::{self, MAX_SAMPLES};

fn with_grid(duration: f64, dt: f64) -> PlanRequest {
    PlanRequest {
        method: musculoplan_api::Method::Conventional,
        simulate: Some(Simulate::Options(SimulateOptions {
            duration,
            dt,
            ..SimulateOptions::default()
        })),
        ..PlanRequest::new([0.2, 0.4], [-0.2, 0.2])
    }
}

#[test]
fn the_planner_accepts_exactly_the_grids_the_integrator_accepts() {
    assert_eq!(MAX_SAMPLES, 100_001);
    // 60 s at 0.6 ms is 100,000 intervals (the float quotient is
    // 100000.00000000001): exactly the limit, accepted by both.
    for (duration, dt) in [(60.0, 0.0006), (10.0, 1e-4)] {
        assert_eq!(
            simulation::output_samples(duration, dt).unwrap(),
            MAX_SAMPLES
        );
        let resp = planner::plan(&with_grid(duration, dt)).unwrap();
        assert_eq!(
            resp.simulation.unwrap().t.len(),
            MAX_SAMPLES,
            "{duration} s at {dt} s"
        );
    }
    // One interval more is refused, with the limit the constant says.
    for (duration, dt) in [(10.0001, 1e-4), (60.0, 0.00059)] {
        assert!(simulation::output_samples(duration, dt).is_err());
        let e = planner::plan(&with_grid(duration, dt)).unwrap_err();
        assert_eq!(e.field.as_deref(), Some("simulate.dt"), "{}", e.message);
        assert!(
            e.message.contains("at most 100001 output samples"),
            "{}",
            e.message
        );
    }
}
