//! In-process figures of issue 8 (docs/benchmarks.md):
//! `cargo bench --bench planner`.

use criterion::{Criterion, criterion_group, criterion_main};
use musculoplan::planner;
use musculoplan_api::{GridSpec, Method, PlanRequest, Simulate};
use std::hint::black_box;

fn fig4() -> PlanRequest {
    let mut r = musculoplan::scenarios::get("fig4").expect("fig4 preset");
    r.simulate = Some(Simulate::Enabled(false));
    r
}

fn benches(c: &mut Criterion) {
    let conventional = PlanRequest {
        method: Method::Conventional,
        ..fig4()
    };
    c.bench_function("plan/conventional/fig4/no-sim", |b| {
        b.iter(|| planner::plan(black_box(&conventional)).expect("plan"))
    });
    let grid = PlanRequest {
        potential: Some(GridSpec {
            x: [-0.45, 0.45],
            y: [0.0, 0.55],
            resolution: [200, 200],
        }),
        ..conventional.clone()
    };
    c.bench_function("potential/grid-200x200", |b| {
        b.iter(|| planner::potential(black_box(&grid)).expect("grid"))
    });
}

criterion_group!(planner_benches, benches);
criterion_main!(planner_benches);
