//! The simulation's horizon covers the motion (docs/model.md §14): by
//! default `T` plus the settling time for every method, and an explicit
//! `simulate.duration` shorter than `T` is refused, whatever the method.

use musculoplan_api::{Method, PlanRequest, Simulate, SimulateOptions};
use musculoplan_core::error::ErrorCode;
use musculoplan_core::planner::{self, REST_SPEED, SETTLING_TIME, default_duration};
use musculoplan_core::scenarios;
use nalgebra::Vector2;

const METHODS: [Method; 3] = [Method::Conventional, Method::Shaped, Method::Tracking];

/// A slow motion: `T` = 10 s, twice the paper's 5 s horizon.
fn slow(method: Method) -> PlanRequest {
    PlanRequest {
        method,
        arrival_time: 10.0,
        command_dt: (method == Method::Tracking).then_some(0.05),
        ..PlanRequest::new([0.2, 0.4], [-0.2, 0.2])
    }
}

#[test]
fn a_default_simulation_runs_past_the_end_of_a_slow_motion_and_arrives() {
    for method in METHODS {
        let req = slow(method);
        let p = planner::plan(&req).unwrap_or_else(|e| panic!("{method:?}: {e}"));
        let sim = p.simulation.unwrap();
        assert_eq!(*sim.t.last().unwrap(), 10.0 + SETTLING_TIME, "{method:?}");
        // At the end of the run, the arm is at the goal and at rest: the
        // last simulated point against the goal, independently of the
        // metrics' own.
        let end = Vector2::from(*sim.x.last().unwrap());
        let miss = (end - Vector2::from(req.goal)).norm();
        assert!(miss < 1e-3, "{method:?}: {miss} m from the goal");
        let m = p.metrics.unwrap();
        assert!((m.final_error - miss).abs() < 1e-12, "{method:?}");
        assert!(m.final_speed < REST_SPEED, "{method:?}: {}", m.final_speed);
        assert!(m.converged, "{method:?}: {m:?}");
    }
}

#[test]
fn a_duration_shorter_than_the_motion_is_refused_for_every_method() {
    for method in METHODS {
        let mut req = slow(method);
        req.simulate = Some(Simulate::Options(SimulateOptions {
            duration: 5.0,
            dt: 0.01,
            ..SimulateOptions::default()
        }));
        let e = planner::plan(&req).unwrap_err();
        assert_eq!(e.code, ErrorCode::OutOfRange, "{method:?}: {e}");
        assert_eq!(e.field.as_deref(), Some("simulate.duration"), "{method:?}");
        assert!(e.message.contains("arrival_time = 10 s"), "{}", e.message);
        // Ending exactly at T is allowed.
        req.simulate = Some(Simulate::Options(SimulateOptions {
            duration: 10.0,
            dt: 0.01,
            ..SimulateOptions::default()
        }));
        let p = planner::plan(&req).unwrap_or_else(|e| panic!("{method:?}: {e}"));
        assert_eq!(*p.simulation.unwrap().t.last().unwrap(), 10.0);
    }
}

#[test]
fn the_paper_scenarios_keep_the_paper_horizon() {
    // Every preset ends by 1.4 s: 5 s already covers T + settling.
    for (name, req) in scenarios::all() {
        assert!(req.arrival_time + SETTLING_TIME <= 5.0, "{name}");
        assert_eq!(default_duration(req.arrival_time), 5.0, "{name}");
    }
    // Beyond 3 s the horizon grows with T, up to the longest simulation.
    assert_eq!(default_duration(3.0), 5.0);
    assert_eq!(default_duration(4.0), 6.0);
    assert_eq!(default_duration(58.0), 60.0);
    assert_eq!(default_duration(60.0), 60.0);
}
