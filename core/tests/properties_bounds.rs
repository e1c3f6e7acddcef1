//! Property: every solver respects the tension bounds of Eq. (21) (with the
//! per-muscle pretension `v_min` generalisation, docs/model.md §11) for any valid
//! request, or refuses it with a clean, typed error — never a panic, never a
//! tension outside `[v_min, v_max]`.
//!
//! Starts and goals are drawn mostly from the paper's workspace and one time
//! in four from the whole reachable annulus of the default arm, so some
//! desired paths leave the workspace; bounds are drawn wide (scalar or per
//! muscle, with and without pretension, with and without the stiffness
//! constraint). The runner counts outcomes, so the property cannot pass
//! vacuously: at least a quarter of the cases must plan with each method,
//! and each must be seen refusing an infeasible request; SOCP's
//! infeasibility certificate is cross-checked against Nelder–Mead. Every plan also survives its JSON wire
//! form unchanged.

use std::sync::atomic::{AtomicUsize, Ordering};

use musculoplan_api::{Bound, Method, PlanRequest, PlanResponse, Simulate, Solver};
use musculoplan_core::arm::{Arm, ElbowBranch};
use musculoplan_core::error::ErrorCode;
use musculoplan_core::muscles::Arrangement;
use musculoplan_core::planner;
use nalgebra::{Vector2, Vector6};
use proptest::prelude::*;
use proptest::test_runner::{Config, RngAlgorithm, TestRng, TestRunner};

/// Absolute slack on a bound [N] (docs/model.md §13: 1e-6 N; SOCP's interior point
/// lands within ~1e-9 of an active bound, NM's repair within 1e-6).
const SLACK: f64 = 1e-6;

/// A point of the paper's workspace (the disc of radius 0.15 m around
/// `[−0.2, 0.3]` and the band of Fig. 4, docs/model.md §6) or, one time in four,
/// anywhere in the reachable annulus of the default arm, where the default
/// arrangement may not be able to hold a goal at all.
fn workspace_point() -> impl Strategy<Value = [f64; 2]> {
    prop_oneof![
        2 => (0.0f64..0.15, -std::f64::consts::PI..std::f64::consts::PI)
            .prop_map(|(r, a)| [-0.2 + r * a.cos(), 0.3 + r * a.sin()]),
        1 => (-0.25f64..0.25, 0.2f64..0.4).prop_map(|(x, y)| [x, y]),
        1 => (0.09f64..0.54, -std::f64::consts::PI..std::f64::consts::PI)
            .prop_map(|(r, a)| [r * a.cos(), r * a.sin()]),
    ]
}

/// A bound: one number for all muscles, or six.
fn bound(lo: f64, hi: f64) -> impl Strategy<Value = Bound> {
    prop_oneof![
        (lo..hi).prop_map(Bound::Scalar),
        prop::array::uniform6(lo..hi).prop_map(Bound::PerMuscle),
    ]
}

#[derive(Debug, Clone)]
struct Case {
    req: PlanRequest,
}

fn case() -> impl Strategy<Value = Case> {
    (
        workspace_point(),
        workspace_point(),
        // Mostly a rig-like limit; sometimes one so low that the stiffness
        // requirement cannot be met.
        prop_oneof![4 => bound(50.0, 1000.0), 1 => bound(1.0, 50.0)],
        // v_min as a fraction of v_max: mostly none, sometimes a pretension
        // that may make the box infeasible.
        prop_oneof![
            3 => Just(None),
            2 => bound(0.0, 0.6).prop_map(Some),
        ],
        prop_oneof![Just(None), Just(Some(0.5)), (0.0f64..3.0).prop_map(Some)],
        // Conventional k_e: Eq. (28)'s 50·1 scaled and perturbed, so that
        // some tensions leave the box (negative or above v_max).
        (0.2f64..4.0, prop::array::uniform6(0.8f64..1.2)),
        1u32..12,
        0.05f64..3.0,
    )
        .prop_map(
            |(start, goal, v_max, v_min, k_min, (scale, noise), samples, t)| {
                let upper = v_max.per_muscle();
                let v_min = match v_min {
                    None => Bound::Scalar(0.0),
                    Some(f) => {
                        let f = f.per_muscle();
                        Bound::PerMuscle(std::array::from_fn(|j| f[j] * upper[j]))
                    }
                };
                let mut req = PlanRequest::new(start, goal);
                req.v_max = v_max;
                req.v_min = v_min;
                req.min_stiffness = k_min;
                req.k_e = Some(noise.map(|n| 50.0 * scale * n));
                req.samples = samples;
                req.arrival_time = t;
                req.simulate = Some(Simulate::Enabled(false));
                Case { req }
            },
        )
}

/// Outcome counters of one method.
#[derive(Default)]
struct Tally {
    planned: AtomicUsize,
    infeasible: AtomicUsize,
    outside_workspace: AtomicUsize,
    solver_failed: AtomicUsize,
}

impl Tally {
    fn get(&self) -> [usize; 4] {
        [
            &self.planned,
            &self.infeasible,
            &self.outside_workspace,
            &self.solver_failed,
        ]
        .map(|c| c.load(Ordering::SeqCst))
    }
}

/// Checks one method on one request; `Err` describes a violated property.
fn check(req: &PlanRequest, tally: &Tally) -> Result<(), TestCaseError> {
    let lower = req.v_min.per_muscle();
    let upper = req.v_max.per_muscle();
    match planner::plan(req) {
        Ok(resp) => {
            tally.planned.fetch_add(1, Ordering::SeqCst);
            for j in 0..6 {
                let v = resp.tension[j];
                prop_assert!(
                    v.is_finite() && v >= lower[j] - SLACK && v <= upper[j] + SLACK,
                    "m{} tension {v} outside [{}, {}] ({:?} / {:?})",
                    j + 1,
                    lower[j],
                    upper[j],
                    req.method,
                    req.solver
                );
            }
            // The reported violation is the one measured here.
            let measured = (0..6)
                .map(|j| {
                    (lower[j] - resp.tension[j])
                        .max(resp.tension[j] - upper[j])
                        .max(0.0)
                })
                .fold(0.0, f64::max);
            prop_assert!(resp.optimizer.max_violation <= SLACK);
            prop_assert!((resp.optimizer.max_violation - measured).abs() <= 1e-12);
            // Eq. (12), independently of the planner's null space: the
            // tension produces no torque at the goal.
            let arm = Arm::paper();
            let mus = Arrangement::paper(arm.links[0].length);
            let th = arm
                .inverse(&Vector2::from(req.goal), ElbowBranch::Positive)
                .map_err(|e| TestCaseError::fail(e.to_string()))?;
            prop_assert!((Vector2::from(resp.goal_joint) - th).norm() < 1e-12);
            let v = Vector6::from(resp.tension);
            let torque = mus.moment_arms(&arm, &th) * v;
            prop_assert!(
                torque.norm() <= 1e-9 * (1.0 + v.norm()),
                "W(θd) v = {torque:?}"
            );
            // The response survives its JSON wire form unchanged (every
            // number finite: a NaN would come back as null and fail here).
            let text =
                serde_json::to_string(&resp).map_err(|e| TestCaseError::fail(e.to_string()))?;
            let back: PlanResponse =
                serde_json::from_str(&text).map_err(|e| TestCaseError::fail(e.to_string()))?;
            prop_assert_eq!(back, resp);
        }
        Err(e) => {
            prop_assert!(!e.message.is_empty() && e.field.is_some(), "{e:?}");
            let field = e.field.as_deref().unwrap_or_default();
            match e.code {
                ErrorCode::Infeasible => {
                    tally.infeasible.fetch_add(1, Ordering::SeqCst);
                    prop_assert!(
                        ["v_max", "v_min", "min_stiffness", "k_e"].contains(&field),
                        "{e:?}"
                    );
                    // v = 0 satisfies 0 ≤ v ≤ v_max: without pretension or a
                    // stiffness requirement the optimiser is never infeasible.
                    if req.method == Method::Shaped {
                        prop_assert!(
                            lower.iter().any(|&l| l > 0.0) || req.min_stiffness.is_some(),
                            "infeasible with v = 0 feasible: {e:?}"
                        );
                    }
                }
                ErrorCode::Unreachable | ErrorCode::Singular | ErrorCode::InvalidArrangement => {
                    tally.outside_workspace.fetch_add(1, Ordering::SeqCst);
                    prop_assert!(
                        ["start", "goal"].contains(&field) || field.starts_with("arm.muscles"),
                        "{e:?}"
                    );
                }
                // Nelder–Mead has no infeasibility certificate: an
                // infeasible box ends in a failed repair.
                ErrorCode::SolverFailed if req.solver == Solver::NelderMead => {
                    tally.solver_failed.fetch_add(1, Ordering::SeqCst);
                    prop_assert!(e.message.contains("nelder_mead"), "{e:?}");
                }
                _ => prop_assert!(false, "unexpected error for {req:?}: {e:?}"),
            }
        }
    }
    Ok(())
}

#[test]
fn every_solver_respects_the_tension_bounds_or_refuses_cleanly() {
    let methods = [
        (Method::Shaped, Solver::Socp),
        (Method::Shaped, Solver::NelderMead),
        (Method::Conventional, Solver::Socp),
    ];
    let tallies: [Tally; 3] = Default::default();
    // NM failing where SOCP found a feasible tension (it has no certificate,
    // but it should not miss a feasible box).
    let nm_missed = AtomicUsize::new(0);
    // NM planning where SOCP certified infeasibility: one of them is wrong.
    let contradictions = AtomicUsize::new(0);
    // A fixed seed: the coverage counts below (a quarter of the cases must
    // plan) are then a property of these 96 cases, not of the day's luck —
    // with a random seed the conventional tally fell short 2 runs in 6.
    let mut runner = TestRunner::new_with_rng(
        Config {
            cases: 96,
            failure_persistence: None,
            ..Config::default()
        },
        TestRng::deterministic_rng(RngAlgorithm::ChaCha),
    );
    runner
        .run(&case(), |Case { req }| {
            let (mut socp_planned, mut socp_infeasible) = (false, false);
            for ((method, solver), tally) in methods.iter().zip(&tallies) {
                let req = PlanRequest {
                    method: *method,
                    solver: *solver,
                    // k_e belongs to the conventional method only (the
                    // shaped one refuses it rather than ignore it).
                    k_e: req.k_e.filter(|_| *method == Method::Conventional),
                    ..req.clone()
                };
                let before = tally.get();
                check(&req, tally)?;
                let after = tally.get();
                let planned = after[0] > before[0];
                match (method, solver) {
                    (Method::Shaped, Solver::Socp) => {
                        socp_planned = planned;
                        socp_infeasible = after[1] > before[1];
                    }
                    (Method::Shaped, Solver::NelderMead) => {
                        if socp_planned && !planned {
                            nm_missed.fetch_add(1, Ordering::SeqCst);
                        }
                        if socp_infeasible && planned {
                            contradictions.fetch_add(1, Ordering::SeqCst);
                        }
                    }
                    _ => {}
                }
            }
            Ok(())
        })
        .unwrap();
    let [socp, nm, conv] = tallies.map(|t| t.get());
    let nm_missed = nm_missed.load(Ordering::SeqCst);
    assert_eq!(
        contradictions.load(Ordering::SeqCst),
        0,
        "Nelder–Mead found a tension within bounds where SOCP certified none"
    );
    // [planned, infeasible, outside workspace, NM failed]; at least a quarter
    // of the cases must plan (the rest are refusals the test checks too).
    eprintln!("socp {socp:?}  nelder_mead {nm:?}  conventional {conv:?}  nm missed {nm_missed}");
    for (name, t) in [("socp", socp), ("nelder_mead", nm), ("conventional", conv)] {
        let total: usize = t.iter().sum();
        assert!(t[0] * 4 >= total, "{name}: too few plans {t:?}");
        assert!(
            t[1] + t[3] > 0,
            "{name}: never saw an infeasible request {t:?}"
        );
    }
}
