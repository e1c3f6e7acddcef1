//! The cost model's promise (docs/model.md §24): the predicted simulation
//! cost of a request bounds the integrator steps (accepted plus rejected)
//! its simulation really takes, on random requests — measured with the
//! integrators' default step limit, far above the budget, so the bound is
//! checked, not enforced — and the planner's own run, which is held to the
//! budget, succeeds.

use musculoplan_api::{Bound, IntegratorKind, Method, PlanRequest, Simulate, SimulateOptions};
use musculoplan_core::cost;
use musculoplan_core::planner::{self, Model};
use musculoplan_core::scenarios;
use musculoplan_core::simulation::{self, Integrator, SimOptions, TensionCommand};
use nalgebra::{Vector2, Vector6};
use proptest::prelude::*;
use proptest::test_runner::RngSeed;

/// The simulation term of a request's predicted cost.
fn predicted_steps(req: &PlanRequest) -> u64 {
    cost::plan(req)
        .terms()
        .into_iter()
        .find(|t| t.field == "simulate.duration")
        .map(|t| t.units)
        .expect("a simulated request has a simulation term")
}

/// Steps and rejected steps of `req`'s input simulated on its arm with the
/// default step limit.
fn measured_steps(req: &PlanRequest, o: &SimulateOptions) -> u64 {
    let planned = planner::plan(&PlanRequest {
        simulate: Some(Simulate::Enabled(false)),
        ..req.clone()
    })
    .expect("the request plans");
    let model = Model::from_spec(req.arm.as_ref()).unwrap();
    let opts = SimOptions {
        duration: o.duration,
        dt: o.dt,
        integrator: match o.integrator {
            IntegratorKind::Dp45 => Integrator::default(),
            IntegratorKind::Rk4 => Integrator::Rk4 {
                step: planner::RK4_STEP,
            },
        },
        ..SimOptions::default()
    };
    let theta0 = Vector2::from(planned.start_joint);
    let traj = match &planned.command {
        Some(c) => simulation::simulate_command(
            &model.arm,
            &model.muscles,
            &TensionCommand::from_arrays(&c.t, &c.tension, &c.terminal),
            theta0,
            &opts,
        ),
        None => simulation::simulate(
            &model.arm,
            &model.muscles,
            &Vector6::from(planned.tension),
            theta0,
            &opts,
        ),
    }
    .expect("the simulation runs");
    (traj.steps + traj.rejected) as u64
}

fn method() -> impl Strategy<Value = Method> {
    prop_oneof![
        Just(Method::Conventional),
        Just(Method::Shaped),
        Just(Method::Tracking)
    ]
}

proptest! {
    #![proptest_config(ProptestConfig {
        // A fixed seed: every run draws the same requests.
        rng_seed: RngSeed::Fixed(0x636f_7374),
        ..ProptestConfig::with_cases(24)
    })]

    #[test]
    fn predicted_cost_bounds_the_measured_integrator_steps(
        preset in 0usize..9,
        method in method(),
        // The horizon covers the motion (docs/model.md §14): T plus up to
        // 2.5 s.
        past_arrival in 0.0f64..2.5,
        dt_ms in 1u32..20,
        rk4 in any::<bool>(),
        arrival_time in 0.2f64..1.5,
        command_dt in 0.002f64..0.05,
        v_max in 150.0f64..900.0,
    ) {
        let (_, base) = scenarios::all().swap_remove(preset);
        let duration = arrival_time + past_arrival;
        let o = SimulateOptions {
            duration,
            dt: (f64::from(dt_ms) * 1e-3).min(duration),
            integrator: if rk4 { IntegratorKind::Rk4 } else { IntegratorKind::Dp45 },
        };
        let req = PlanRequest {
            simulate: Some(Simulate::Options(o)),
            arrival_time,
            v_max: Bound::Scalar(v_max),
            ..planner::for_method(&PlanRequest { command_dt: Some(command_dt), ..base }, method)
        };
        // Requests the planner refuses (too low a v_max for the path) cost
        // nothing to simulate: only plannable ones are measured.
        prop_assume!(planner::plan(&PlanRequest {
            simulate: Some(Simulate::Enabled(false)),
            ..req.clone()
        })
        .is_ok());
        let predicted = predicted_steps(&req);
        let measured = measured_steps(&req, &o);
        prop_assert!(
            measured <= predicted,
            "measured {measured} steps > predicted {predicted}"
        );
        // The planner's own run, held to the predicted budget, succeeds.
        let run = planner::plan(&req);
        prop_assert!(run.is_ok(), "{:?}", run.err());
    }
}
