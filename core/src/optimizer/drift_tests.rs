//! Tests of the drift bound (`super::drift`) in both solvers, on synthetic
//! problems whose bound is active at the optimum.

use std::time::Instant;

use nalgebra::{Vector4, Vector6};

use super::testkit::*;
use super::*;

/// A problem with an *active*, attainable drift bound: gains in [0.5, 1.5],
/// arm-like Hessians, a stiffness floor of a tenth of the stiffest sample's
/// (the bound needs one), `c` halfway between the smallest certified ratio of
/// many sampled box-feasible points and the unconstrained optimum's ratio
/// (twice the smallest when that optimum is not even stable). Returns the
/// problem, the unconstrained first-stage solution and the sampled points.
/// `None` when no sample is stable or none beats the optimum's ratio.
fn active_drift_problem(
    rng: &mut Rng,
    k: usize,
) -> Option<(ShapingProblem, Solution, Vec<Vector6<f64>>)> {
    let (lo, mut up) = paper_bounds();
    if k % 4 == 3 {
        up = Vector6::repeat(300.0);
    }
    let mut p = realistic(rng, 4 + k % 9, lo, up);
    let hessians = arm_hessians(rng);
    let gains = Vector6::from_fn(|_, _| rng.uniform(0.5, 1.5));
    let lam = |v: &Vector6<f64>| min_eigenvalue_2x2(&stiffness_matrix(&hessians, v));
    let all = feasible_points(rng, &p, 4000);
    let stiffest = all.iter().map(lam).fold(f64::NEG_INFINITY, f64::max);
    if stiffest.is_nan() || stiffest <= 0.0 {
        return None;
    }
    let k_min = 0.1 * stiffest;
    p.stiffness = Some(Stiffness {
        hessians,
        min_eigenvalue: k_min,
    });
    let free = solve_socp(&p, &first_stage_socp()).ok()?;
    let points: Vec<_> = all.into_iter().filter(|v| lam(v) >= k_min).collect();
    let best = points
        .iter()
        .map(|v| certified_ratio(&hessians, &gains, v))
        .fold(f64::INFINITY, f64::min);
    let at_free = certified_ratio(&hessians, &gains, &free.v);
    if !best.is_finite() || best >= 0.999 * at_free {
        return None;
    }
    let max_ratio = if at_free.is_finite() {
        best + 0.5 * (at_free - best)
    } else {
        2.0 * best
    };
    p.drift = Some(DriftBound { gains, max_ratio });
    Some((p, free, points))
}

/// The first `count` problems [`active_drift_problem`] finds from `seed`
/// (in at most 400 attempts), each with its attempt's number from 1.
fn active_drift_problems(
    seed: u64,
    count: usize,
) -> Vec<(usize, ShapingProblem, Solution, Vec<Vector6<f64>>)> {
    let mut rng = Rng::new(seed);
    let found: Vec<_> = (0..400)
        .filter_map(|k| active_drift_problem(&mut rng, k).map(|(p, f, v)| (k + 1, p, f, v)))
        .take(count)
        .collect();
    assert_eq!(found.len(), count, "active drift problems from seed {seed}");
    found
}

/// No point that keeps the box, the floor and the drift bound, among the
/// samples (stiff enough by construction) and
/// on the segments from `sol` towards them (feasible by convexity), beats
/// `sol` by more than its certified gap. Returns the number compared.
fn never_beaten(p: &ShapingProblem, sol: &Solution, points: &[Vector6<f64>]) -> usize {
    let d = p.drift.as_ref().unwrap();
    let hessians = &p.stiffness.as_ref().unwrap().hessians;
    let floor = sol.objective - sol.gap.unwrap_or(0.0) - 1e-7 * (1.0 + sol.objective);
    let mut checked = 0;
    for target in points
        .iter()
        .filter(|v| certified_ratio(hessians, &d.gains, v) <= d.max_ratio)
        .take(200)
    {
        for e in 0..=6 {
            let v = sol.v + (target - sol.v) * 10f64.powi(-e);
            checked += 1;
            let f = objective(p, &v);
            assert!(
                f >= floor,
                "a drift-feasible point beats the SOCP: {f} < {floor}"
            );
        }
    }
    checked
}

#[test]
fn both_solvers_keep_the_bound_and_the_socp_is_certified() {
    for (k, p, free, points) in active_drift_problems(2024, 12) {
        let c = p.drift.unwrap().max_ratio;
        let socp = solve_socp(&p, &first_stage_socp()).unwrap();
        assert!(
            socp.drift_excess <= 1e-7 * c,
            "case {k}: excess {}",
            socp.drift_excess
        );
        assert_eq!(socp.max_violation, 0.0);
        let gap = socp.gap.expect("the drift program keeps its dual bound");
        assert!(gap <= 1e-6 * (1.0 + socp.objective), "case {k}: gap {gap}");
        // The bound costs objective and never gains it.
        assert!(socp.objective >= free.objective - 1e-7 * (1.0 + free.objective));
        assert!(never_beaten(&p, &socp, &points) > 0);

        let nm = solve_nelder_mead(&p, &first_stage_nm()).unwrap();
        assert!(
            nm.drift_excess <= 1e-6 * c,
            "case {k}: NM excess {}",
            nm.drift_excess
        );
        assert!(nm.max_violation <= 1e-6);
        let rel = (nm.objective - socp.objective) / socp.objective.max(1.0);
        assert!(
            (-1e-7..=2e-4).contains(&rel),
            "case {k}: NM {} vs SOCP {}",
            nm.objective,
            socp.objective
        );

        // The least-tension stage keeps the bound too, within its cap.
        for sol in [
            solve_socp(&p, &SocpOptions::default()).unwrap(),
            solve_nelder_mead(&p, &NelderMeadOptions::default()).unwrap(),
        ] {
            assert!(sol.drift_excess <= LEAST_TENSION_SLACK * c, "case {k}");
            assert!(sol.objective <= least_tension_cap(sol.first_stage_objective) + 1e-9);
            let hessians = &p.stiffness.as_ref().unwrap().hessians;
            let ratio = certified_ratio(hessians, &p.drift.unwrap().gains, &sol.v);
            assert_eq!(sol.drift_ratio, Some(ratio));
        }
    }
}

#[test]
fn an_inactive_bound_changes_nothing() {
    let mut rng = Rng::new(77);
    let (lo, up) = paper_bounds();
    let mut p = realistic(&mut rng, 6, lo, up);
    let hessians = [nalgebra::Matrix2::new(0.02, 0.0, 0.0, 0.02); 6];
    p.stiffness = Some(Stiffness {
        hessians,
        min_eigenvalue: 0.1,
    });
    let free = solve_socp(&p, &first_stage_socp()).unwrap();
    let gains = Vector6::repeat(1.0);
    p.drift = Some(DriftBound {
        gains,
        max_ratio: 10.0 * certified_ratio(&hessians, &gains, &free.v),
    });
    let bound = solve_socp(&p, &first_stage_socp()).unwrap();
    assert_eq!(bound.backend, Backend::DenseIpm);
    assert!((bound.objective - free.objective).abs() <= 1e-7 * (1.0 + free.objective));
    assert_eq!(bound.drift_excess, 0.0);
}

#[test]
fn unreachable_bounds_name_the_constraint_that_fails() {
    let mut rng = Rng::new(5);
    let (lo, up) = paper_bounds();
    let mut p = realistic(&mut rng, 5, lo, up);
    let hessians = [nalgebra::Matrix2::new(0.02, 0.001, 0.001, 0.03); 6];
    p.stiffness = Some(Stiffness {
        hessians,
        min_eigenvalue: 0.1,
    });
    // No tension of the box is this robust: ‖v‖ ≥ Σv/√6 and
    // λ_min ≤ 0.031·Σv, so the ratio is at least 1/(0.031·√6) ≈ 13 rad/m.
    p.drift = Some(DriftBound {
        gains: Vector6::repeat(1.0),
        max_ratio: 1.0,
    });
    assert!(matches!(
        solve_socp(&p, &SocpOptions::default()).unwrap_err(),
        OptimizerError::DriftInfeasible { max_ratio, .. } if max_ratio == 1.0
    ));
    // Nelder–Mead has no infeasibility certificate: it ends in a repair
    // that cannot meet every row at once.
    assert!(matches!(
        solve_nelder_mead(&p, &NelderMeadOptions::default()).unwrap_err(),
        OptimizerError::DriftRepairFailed { .. }
            | OptimizerError::StiffnessRepairFailed { .. }
            | OptimizerError::RepairFailed { .. }
    ));
    // With an unreachable stiffness floor as well, the floor is named: it
    // fails without the drift bound already.
    p.stiffness = Some(Stiffness {
        hessians,
        min_eigenvalue: 1e6,
    });
    assert!(matches!(
        solve_socp(&p, &SocpOptions::default()).unwrap_err(),
        OptimizerError::StiffnessInfeasible { .. }
    ));
}

#[test]
fn invalid_bounds_are_refused() {
    let mut rng = Rng::new(9);
    let (lo, up) = paper_bounds();
    let mut base = realistic(&mut rng, 4, lo, up);
    base.stiffness = Some(Stiffness {
        hessians: [nalgebra::Matrix2::identity(); 6],
        min_eigenvalue: 0.1,
    });
    let bound = DriftBound {
        gains: Vector6::repeat(1.0),
        max_ratio: 1.0,
    };
    let with = |d: DriftBound| ShapingProblem {
        drift: Some(d),
        ..base.clone()
    };
    let mut gains = bound.gains;
    gains[3] = -1.0;
    assert!(matches!(
        solve_socp(&with(DriftBound { gains, ..bound }), &SocpOptions::default()).unwrap_err(),
        OptimizerError::InvalidDriftBound { field: "drift.gains", value, .. } if value == -1.0
    ));
    for max_ratio in [0.0, -2.0] {
        assert!(matches!(
            solve_nelder_mead(
                &with(DriftBound { max_ratio, ..bound }),
                &NelderMeadOptions::default()
            )
            .unwrap_err(),
            OptimizerError::InvalidDriftBound {
                field: "drift.max_ratio",
                ..
            }
        ));
    }
    assert!(matches!(
        solve_socp(
            &with(DriftBound {
                max_ratio: f64::NAN,
                ..bound
            }),
            &SocpOptions::default()
        )
        .unwrap_err(),
        OptimizerError::NonFinite {
            field: "drift.max_ratio",
            ..
        }
    ));
    // Without a positive stiffness floor the bound is refused.
    for stiffness in [
        None,
        Some(Stiffness {
            hessians: [nalgebra::Matrix2::identity(); 6],
            min_eigenvalue: 0.0,
        }),
    ] {
        let p = ShapingProblem {
            stiffness,
            ..with(bound)
        };
        assert!(matches!(
            solve_socp(&p, &SocpOptions::default()).unwrap_err(),
            OptimizerError::InvalidDriftBound {
                field: "stiffness.min_eigenvalue",
                ..
            }
        ));
    }
}

#[test]
fn the_reduced_excess_is_convex_and_its_gradient_matches_finite_differences() {
    let mut rng = Rng::new(31);
    let (lo, up) = paper_bounds();
    let mut p = realistic(&mut rng, 4, lo, up);
    let hessians = arm_hessians(&mut rng);
    p.stiffness = Some(Stiffness {
        hessians,
        min_eigenvalue: 0.1,
    });
    let bound = DriftBound {
        gains: Vector6::from_fn(|_, _| rng.uniform(0.5, 1.5)),
        max_ratio: 3.0,
    };
    p.drift = Some(bound);
    let d = reduce(&p).unwrap().drift.unwrap();
    for _ in 0..200 {
        let z = Vector4::from_fn(|_, _| rng.uniform(-300.0, 300.0));
        let w = Vector4::from_fn(|_, _| rng.uniform(-300.0, 300.0));
        // Convexity along the segment.
        let mid = d.excess(&((z + w) * 0.5));
        assert!(mid <= 0.5 * (d.excess(&z) + d.excess(&w)) + 1e-9 * (1.0 + mid.abs()));
        // Gradient by central differences (smooth away from λ1 = λ2).
        let h = 1e-5;
        let fd = Vector4::from_fn(|i, _| {
            let e = Vector4::from_fn(|k, _| if k == i { h } else { 0.0 });
            (d.excess(&(z + e)) - d.excess(&(z - e))) / (2.0 * h)
        });
        let g = d.excess_gradient(&z);
        assert!((g - fd).norm() <= 1e-5 * (1.0 + g.norm()), "{g} vs {fd}");
        // The reduced excess is the full-space ratio test.
        let v = p.null_basis * z;
        let ratio = certified_ratio(&hessians, &bound.gains, &v);
        if ratio.is_finite() {
            assert_eq!(d.excess(&z) <= 0.0, ratio <= bound.max_ratio);
        }
    }
}

/// The dense interior point against Clarabel on the same drift-bounded
/// program: over seeded problems whose bound is active, the fast path
/// certifies every one, its Eq. (17) optimum is Clarabel's to 1e-8
/// relative (and neither solver beats the other's certified bound), and
/// its tension keeps the bound.
#[test]
fn the_dense_ipm_agrees_with_clarabel_under_a_drift_bound() {
    let opts = first_stage_socp();
    let mut steps = Vec::new();
    for (k, p, _, _) in active_drift_problems(2026, 24) {
        let red = reduce(&p).unwrap();
        let program = socp::Program::new(&red, red.stiffness.as_ref(), red.drift.as_ref());
        let fast = socp::dense_ipm(&p, &program, &opts, Instant::now())
            .unwrap_or_else(|| panic!("case {k}: the fast path declined"));
        let slow = socp::clarabel(&p, &program, &opts, Instant::now()).unwrap();
        assert_eq!(
            (fast.backend, slow.backend),
            (Backend::DenseIpm, Backend::Clarabel)
        );
        let scale = slow.objective.abs().max(1.0);
        let rel = (fast.objective - slow.objective).abs() / scale;
        assert!(
            rel <= 1e-8,
            "case {k}: {} vs {}",
            fast.objective,
            slow.objective
        );
        let (gf, gs) = (fast.gap.unwrap(), slow.gap.unwrap());
        assert!(gf <= opts.tol_gap_abs + opts.tol_gap_rel * fast.objective);
        assert!(
            fast.objective >= slow.objective - gs - 1e-10 * scale,
            "case {k}"
        );
        assert!(
            slow.objective >= fast.objective - gf - 1e-10 * scale,
            "case {k}"
        );
        let c = p.drift.unwrap().max_ratio;
        assert!(
            fast.drift_excess <= 1e-9 * c,
            "case {k}: {}",
            fast.drift_excess
        );
        assert_eq!(fast.max_violation, 0.0);
        // The public entry point takes the fast path and returns it.
        let public = solve_socp(&p, &opts).unwrap();
        assert_eq!((public.backend, public.v), (fast.backend, fast.v));
        steps.push(fast.iterations);
    }
    eprintln!("dense IPM Newton steps under a drift bound: {steps:?}");
}

/// The least-tension stage of drift-bounded programs on the fast path (the
/// dense interior point, and the active set where it answers: these
/// problems have the bound active, so rarely) against Clarabel on the same
/// program (cap, SOC(5) and the drift cones): the dense stage certifies,
/// each norm is Clarabel's to [`LEAST_NORM_TOLERANCE`], never below
/// Clarabel's certified bound, and each tension keeps the cap and the bound.
#[test]
fn the_fast_least_tension_stage_agrees_with_clarabel_under_a_drift_bound() {
    let opts = SocpOptions::default();
    let (mut compared, mut answered) = (0, 0);
    for (k, p, _, _) in active_drift_problems(2027, 20) {
        let first = solve_socp(&p, &first_stage_socp()).unwrap();
        let red = reduce(&p).unwrap();
        let stage = socp::Program::new(&red, red.stiffness.as_ref(), red.drift.as_ref())
            .least_tension_stage(first.objective);
        let solver = stage.solve(&opts, false).unwrap();
        if solver.solution.status != clarabel::solver::SolverStatus::Solved {
            continue;
        }
        compared += 1;
        let z1 = red.basis.transpose() * first.v;
        let dense = socp::dense_least_norm(&stage, &z1, &opts)
            .unwrap_or_else(|| panic!("case {k}: the dense stage was not certified"));
        // The active set leaves the drift bound out of its working set: an
        // answer it gives keeps the bound and is the stage's.
        let active = socp::active_set_least_norm(&stage, &z1);
        answered += usize::from(active.is_some());
        for (backend, z) in [("dense", dense)]
            .into_iter()
            .chain(active.map(|z| ("active set", z)))
        {
            let (norm, reference) = (
                z.norm(),
                Vector4::from_column_slice(&solver.solution.x[..4]).norm(),
            );
            let bound = stage.least_norm_lower_bound(&solver.solution.z).unwrap();
            let tol = LEAST_NORM_TOLERANCE * (1.0 + reference);
            assert!(
                (norm - reference).abs() <= tol && norm >= bound - tol,
                "case {k}, {backend}: ‖z‖ = {norm}, Clarabel's {reference}, its bound {bound}"
            );
            let v = red.basis * z;
            assert!(objective(&p, &v) <= least_tension_cap(first.objective) + 1e-9);
            let d = p.drift.unwrap();
            let hessians = &p.stiffness.as_ref().unwrap().hessians;
            let ratio = certified_ratio(hessians, &d.gains, &v);
            assert!(
                ratio <= d.max_ratio * (1.0 + 1e-9),
                "case {k}, {backend}: {ratio}"
            );
        }
    }
    println!("{answered} of {compared} answered by the active set");
    assert!(compared >= 15, "{compared} of 20 solved by Clarabel");
}

/// Every preset, drift-bounded as the planner's benchmark asks (1.2 times
/// the conventional tension's certified drift), is planned on the dense
/// interior point, and its least-tension stage applies or is not needed.
#[test]
fn drift_bounded_presets_take_the_fast_path() {
    use musculoplan_api::{SensitivityBound, Simulate};
    let mut planned = 0;
    for (name, mut req) in crate::scenarios::all() {
        req.simulate = Some(Simulate::Enabled(false));
        req.max_sensitivity = Some(SensitivityBound::Relative(1.2));
        let Ok(plan) = crate::planner::plan(&req) else {
            continue;
        };
        planned += 1;
        let report = &plan.optimizer;
        assert_eq!(report.backend, Some(Backend::DenseIpm), "{name}");
        assert!(
            matches!(
                report.least_tension,
                Some(LeastTension::Applied | LeastTension::NotNeeded)
            ),
            "{name}: {:?}",
            report.least_tension
        );
    }
    assert!(planned >= 5, "{planned}");
}
