//! In-process figures for the performance targets (docs/benchmarks.md):
//! `cargo bench --bench planner`, or one group, e.g.
//! `cargo bench --bench planner -- simulate/`.
//!
//! Every benchmark runs the same code path a request does; the inputs are
//! the paper's Fig. 4 scenario (docs/model.md §16) unless the name says otherwise.
//! Timing lives here only: the test suite asserts results, never durations.

use criterion::{Criterion, criterion_group, criterion_main};
use musculoplan::equilibrium::{self, CertifiedDrift};
use musculoplan::planner::{self, Model};
use musculoplan::simulation::{self, SimOptions, TensionCommand};
use musculoplan_api::{
    GridSpec, Method, PlanRequest, SensitivityBound, Simulate, SimulateOptions, Solver,
};
use nalgebra::{Vector2, Vector6};
use std::hint::black_box;

/// Fig. 4 as preset (shaped, SOCP, stiffness floor 0.5 N m/rad), no simulation.
fn fig4() -> PlanRequest {
    let mut r = musculoplan::scenarios::get("fig4").expect("fig4 preset");
    r.simulate = Some(Simulate::Enabled(false));
    r
}

/// Fig. 4 simulated for `duration` seconds with output step `dt`.
fn fig4_simulated(duration: f64, dt: f64) -> PlanRequest {
    PlanRequest {
        simulate: Some(Simulate::Options(SimulateOptions {
            duration,
            dt,
            ..SimulateOptions::default()
        })),
        ..fig4()
    }
}

fn grid_200() -> GridSpec {
    GridSpec {
        x: [-0.45, 0.45],
        y: [0.0, 0.55],
        resolution: [200, 200],
    }
}

fn plans(c: &mut Criterion) {
    let shaped = fig4();
    c.bench_function("plan/shaped-socp/fig4/no-sim", |b| {
        b.iter(|| planner::plan(black_box(&shaped)).expect("plan"))
    });
    let nelder_mead = PlanRequest {
        solver: Solver::NelderMead,
        ..fig4()
    };
    c.bench_function("plan/shaped-nelder-mead/fig4/no-sim", |b| {
        b.iter(|| planner::plan(black_box(&nelder_mead)).expect("plan"))
    });
    let conventional = PlanRequest {
        method: Method::Conventional,
        ..fig4()
    };
    c.bench_function("plan/conventional/fig4/no-sim", |b| {
        b.iter(|| planner::plan(black_box(&conventional)).expect("plan"))
    });
    // The load test's request body (scripts/loadtest.sh): shaped, 3 s at 10 ms.
    let load = fig4_simulated(3.0, 0.01);
    c.bench_function("plan/shaped-socp/fig4/sim-3s-10ms", |b| {
        b.iter(|| planner::plan(black_box(&load)).expect("plan"))
    });
    let sim = fig4_simulated(3.0, 0.001);
    c.bench_function("plan/shaped-socp/fig4/sim-3s-1ms", |b| {
        b.iter(|| planner::plan(black_box(&sim)).expect("plan"))
    });
}

fn simulations(c: &mut Criterion) {
    // The tension of the shaped Fig. 4 plan, integrated on its own.
    let plan = planner::plan(&fig4()).expect("plan");
    let model = Model::paper();
    let tension = Vector6::from(plan.tension);
    let theta0 = Vector2::from(plan.start_joint);
    let opts = SimOptions {
        duration: 3.0,
        dt: 0.001,
        ..SimOptions::default()
    };
    c.bench_function("simulate/dp45/3s-1ms", |b| {
        b.iter(|| {
            simulation::simulate(
                &model.arm,
                &model.muscles,
                black_box(&tension),
                black_box(theta0),
                &opts,
            )
            .expect("simulate")
        })
    });
}

/// What `sensitivity` adds to every plan: the linearised drift (§19) and
/// the certified drift (§21) of the shaped Fig. 4 tension at its goal.
fn sensitivities(c: &mut Criterion) {
    let plan = planner::plan(&fig4()).expect("plan");
    let model = Model::paper();
    let tension = Vector6::from(plan.tension);
    let goal = Vector2::from(plan.goal_joint);
    c.bench_function("sensitivity/fig4/drift-and-certificate", |b| {
        b.iter(|| {
            let drift = equilibrium::sensitivity(
                &model.arm,
                &model.muscles,
                black_box(&goal),
                black_box(&tension),
            );
            let certified = CertifiedDrift::at(&model.arm, &model.muscles, black_box(&goal));
            (drift, certified.per_mm(black_box(&tension)))
        })
    });
    // The drift-bounded plan, against plan/shaped-socp/fig4/no-sim.
    let bounded = PlanRequest {
        max_sensitivity: Some(SensitivityBound::Relative(1.2)),
        ..fig4()
    };
    c.bench_function("plan/shaped-socp-drift-bound/fig4/no-sim", |b| {
        b.iter(|| planner::plan(black_box(&bounded)).expect("plan"))
    });
}

/// The tracking method at Table 3 C (T = 1.4 s): the command alone, at
/// 10 ms (141 instants) and 1 ms (1,401 instants), and the simulation of
/// the 10 ms command for 5 s.
fn trackings(c: &mut Criterion) {
    let base = PlanRequest {
        method: Method::Tracking,
        simulate: Some(Simulate::Enabled(false)),
        ..musculoplan::scenarios::get("table3-c").expect("table3-c preset")
    };
    c.bench_function("plan/tracking/table3-c/10ms/no-sim", |b| {
        b.iter(|| planner::plan(black_box(&base)).expect("plan"))
    });
    let fine = PlanRequest {
        command_dt: Some(0.001),
        ..base.clone()
    };
    c.bench_function("plan/tracking/table3-c/1ms/no-sim", |b| {
        b.iter(|| planner::plan(black_box(&fine)).expect("plan"))
    });
    let plan = planner::plan(&base).expect("plan");
    let wire = plan.command.expect("a tracking plan has a command");
    let command = TensionCommand {
        t: wire.t,
        tension: wire.tension.iter().map(|a| Vector6::from(*a)).collect(),
        terminal: Vector6::from(wire.terminal),
    };
    let model = Model::paper();
    let theta0 = Vector2::from(plan.start_joint);
    let opts = SimOptions {
        duration: 5.0,
        dt: 0.001,
        ..SimOptions::default()
    };
    c.bench_function("simulate/tracking-command/table3-c/5s-1ms", |b| {
        b.iter(|| {
            simulation::simulate_command(
                &model.arm,
                &model.muscles,
                black_box(&command),
                black_box(theta0),
                &opts,
            )
            .expect("simulate")
        })
    });
}

fn grids(c: &mut Criterion) {
    // `POST /v1/potential`: the conventional plan plus a 200×200 grid.
    let conventional = PlanRequest {
        method: Method::Conventional,
        potential: Some(grid_200()),
        ..fig4()
    };
    c.bench_function("potential/grid-200x200/conventional", |b| {
        b.iter(|| planner::potential(black_box(&conventional)).expect("grid"))
    });
    let shaped = PlanRequest {
        potential: Some(grid_200()),
        ..fig4()
    };
    c.bench_function("potential/grid-200x200/shaped", |b| {
        b.iter(|| planner::potential(black_box(&shaped)).expect("grid"))
    });
}

fn batches(c: &mut Criterion) {
    // The nine paper presets exactly as GET /v1/scenarios returns them
    // (shaped, SOCP, default simulation of 5 s at 1 ms).
    let presets: Vec<PlanRequest> = musculoplan::scenarios::all()
        .into_iter()
        .map(|(_, r)| r)
        .collect();
    let mut g = c.benchmark_group("batch");
    g.sample_size(20);
    g.bench_function("scenarios-9/plan", |b| {
        b.iter(|| planner::batch(black_box(&presets)))
    });
    // What `POST /v1/batch` computes inside its pool job: plan and encode
    // each preset on rayon's threads (the response bytes, before the transfer).
    g.bench_function("scenarios-9/plan-and-encode", |b| {
        b.iter(|| musculoplan::http::batch::plan_and_encode(black_box(&presets)).expect("encode"))
    });
    g.finish();
}

/// The nine paper presets one by one, shaped SOCP with the least-tension
/// stage, without simulation: the solve time of each.
fn presets(c: &mut Criterion) {
    for (name, mut req) in musculoplan::scenarios::all() {
        req.simulate = Some(Simulate::Enabled(false));
        c.bench_function(&format!("plan/preset/{name}/no-sim"), |b| {
            b.iter(|| planner::plan(black_box(&req)).expect("plan"))
        });
    }
}

fn encoding(c: &mut Criterion) {
    // What the HTTP handler serialises after planning (axum's `Json`).
    for (name, req) in [
        ("json/plan-response/sim-3s-10ms", fig4_simulated(3.0, 0.01)),
        ("json/plan-response/sim-3s-1ms", fig4_simulated(3.0, 0.001)),
        ("json/plan-response/sim-5s-1ms", fig4_simulated(5.0, 0.001)),
    ] {
        let response = planner::plan(&req).expect("plan");
        c.bench_function(name, |b| {
            b.iter(|| serde_json::to_vec(black_box(&response)).expect("encode"))
        });
    }
    let grid = planner::plan(&PlanRequest {
        method: Method::Conventional,
        potential: Some(grid_200()),
        ..fig4()
    })
    .expect("plan");
    c.bench_function("json/plan-response/grid-200x200", |b| {
        b.iter(|| serde_json::to_vec(black_box(&grid)).expect("encode"))
    });
}

criterion_group!(
    planner_benches,
    plans,
    simulations,
    sensitivities,
    trackings,
    grids,
    batches,
    presets,
    encoding
);
criterion_main!(planner_benches);
