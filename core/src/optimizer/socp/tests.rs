//! The SOCP's optimum against feasible points and its own certificate,
//! pinned muscles, infeasible bounds, invalid input and the stiffness
//! floor.

use nalgebra::{DMatrix, Vector2, Vector4, Vector6};

use super::super::testkit::*;
use super::super::{Status, max_violation, objective};
use super::*;

/// Independent optimality test by convexity: if no feasible point near
/// the optimum (along random directions, and along the face of active
/// bounds) nor any random feasible point of the box does better, the
/// point is the global minimum. Returns how many feasible points were
/// compared, so the check cannot pass vacuously.
fn never_beaten(p: &ShapingProblem, sol: &Solution, rng: &mut Rng) -> usize {
    let b = p.null_basis;
    let z0 = b.transpose() * sol.v;
    let f0 = sol.objective;
    let feasible = |v: &Vector6<f64>| max_violation(p, v) <= 0.0;
    // Rows of active bounds, in z-space.
    let active: Vec<usize> = (0..6)
        .filter(|&j| (sol.v[j] - p.lower[j]).abs() < 1e-6 || (sol.v[j] - p.upper[j]).abs() < 1e-6)
        .collect();
    let face = if active.is_empty() {
        nalgebra::Matrix4::identity()
    } else {
        let c = DMatrix::from_fn(active.len(), 4, |r, k| b[(active[r], k)]);
        let pinv = c.clone().pseudo_inverse(1e-12).unwrap();
        let proj = DMatrix::<f64>::identity(4, 4) - pinv * c;
        nalgebra::Matrix4::from_fn(|r, k| proj[(r, k)])
    };
    let mut checked = 0;
    for trial in 0..3000i32 {
        let d = Vector4::from_fn(|_, _| rng.normal());
        let d = if trial % 2 == 0 { face * d } else { d };
        if d.norm() < 1e-12 {
            continue;
        }
        let d = d / d.norm();
        let h = p.upper.amax() * 10f64.powi(-(trial % 7));
        let v = b * (z0 + d * h);
        if !feasible(&v) {
            continue;
        }
        checked += 1;
        let f = objective(p, &v);
        assert!(
            f >= f0 - 1e-6 * (1.0 + f0),
            "feasible point beats SOCP: {f} < {f0}"
        );
    }
    // Global random feasible points (rejection sampling in the box).
    for _ in 0..3000 {
        let q = Vector6::from_fn(|j, _| rng.uniform(p.lower[j], p.upper[j]));
        let v = p.projector * q;
        if feasible(&v) {
            checked += 1;
            assert!(objective(p, &v) >= f0 - 1e-6 * (1.0 + f0));
        }
    }
    checked
}

#[test]
fn socp_optimum_is_certified_and_never_beaten() {
    let mut rng = Rng::new(2024);
    let mut with_active = 0;
    for k in 0..24 {
        let p = cross_check_problem(&mut rng, k);
        let sol = solve_socp(&p, &first_stage_socp()).unwrap();
        assert_eq!(sol.status, Status::Optimal, "problem {k}");
        assert!(
            sol.max_violation <= 1e-6,
            "problem {k}: {}",
            sol.max_violation
        );
        assert_eq!(sol.k_e, sol.v);
        assert!((p.projector * sol.v - sol.v).amax() < 1e-8);
        assert!((objective(&p, &sol.k_e) - sol.objective).abs() < 1e-12);
        let gap = sol.gap.expect("dual certificate");
        assert!(
            gap <= 1e-6 * (1.0 + sol.objective),
            "problem {k}: gap {gap}"
        );
        let checked = never_beaten(&p, &sol, &mut rng);
        assert!(
            checked >= 30,
            "problem {k}: only {checked} feasible comparisons"
        );
        if (0..6).any(|j| sol.v[j] - p.lower[j] < 1e-6 || p.upper[j] - sol.v[j] < 1e-6) {
            with_active += 1;
        }
    }
    assert!(
        with_active >= 8,
        "only {with_active} problems with active bounds"
    );
}

#[test]
fn dual_bound_is_below_every_feasible_point() {
    // Weak duality: f(v) − gap is a lower bound, so no feasible point of
    // the box may fall below it.
    let mut rng = Rng::new(99);
    for k in 0..6 {
        let p = cross_check_problem(&mut rng, k);
        let sol = solve_socp(&p, &first_stage_socp()).unwrap();
        let lb = sol.objective - sol.gap.unwrap();
        for _ in 0..2000 {
            let q = Vector6::from_fn(|j, _| rng.uniform(p.lower[j], p.upper[j]));
            let v = p.projector * q;
            if max_violation(&p, &v) <= 0.0 {
                assert!(objective(&p, &v) >= lb - 1e-9 * (1.0 + lb));
            }
        }
    }
}

#[test]
fn interior_exact_fit_is_recovered() {
    let mut rng = Rng::new(5);
    for _ in 0..10 {
        let (lo, up) = paper_bounds();
        let mut p = realistic(&mut rng, 12, lo, up);
        let v_star = interior_internal_force(&mut rng, &p, 20.0);
        p.tau_d = p.w_samples.iter().map(|w| w * v_star).collect();
        let sol = solve_socp(&p, &first_stage_socp()).unwrap();
        let scale: f64 = p.tau_d.iter().map(|t| t.norm()).sum();
        assert!(sol.objective <= 1e-7 * scale, "objective {}", sol.objective);
        assert!((sol.v - v_star).amax() <= 1e-4, "{} vs {}", sol.v, v_star);
        assert_eq!(sol.max_violation, 0.0);
    }
}

#[test]
fn zero_torque_gives_zero_objective() {
    let mut rng = Rng::new(3);
    let (lo, up) = paper_bounds();
    let mut p = realistic(&mut rng, 6, lo, up);
    for t in &mut p.tau_d {
        *t = Vector2::zeros();
    }
    let sol = solve_socp(&p, &first_stage_socp()).unwrap();
    assert!(sol.objective <= 1e-7, "{}", sol.objective);
    assert!(sol.max_violation <= 1e-9);
}

#[test]
fn equal_bounds_pin_the_muscle() {
    let mut rng = Rng::new(17);
    for k in 0..5 {
        let (lo, up) = paper_bounds();
        let mut p = realistic(&mut rng, 10, lo, up);
        let relaxed = solve_socp(&p, &first_stage_socp()).unwrap();
        let vf = interior_internal_force(&mut rng, &p, 20.0);
        let j = k % 6;
        p.lower[j] = vf[j];
        p.upper[j] = vf[j];
        let sol = solve_socp(&p, &first_stage_socp()).unwrap();
        assert!(matches!(
            sol.status,
            Status::Optimal | Status::AlmostOptimal
        ));
        assert!(
            (sol.v[j] - vf[j]).abs() <= 1e-6,
            "{} vs {}",
            sol.v[j],
            vf[j]
        );
        assert!(sol.max_violation <= 1e-6);
        // Pinning shrinks the feasible set: never better than relaxed.
        assert!(sol.objective >= relaxed.objective - 1e-6 * (1.0 + relaxed.objective));
    }
}

/// Flexors (muscles 0, 4 on the shoulder) forced ≥ 400 N, extensors (1, 5)
/// ≤ 1 N: the shoulder torque W(θd)v cannot vanish, so no internal force
/// exists.
fn infeasible_problem() -> ShapingProblem {
    let mut rng = Rng::new(1);
    let (mut lo, mut up) = paper_bounds();
    lo[0] = 400.0;
    lo[4] = 400.0;
    up[1] = 1.0;
    up[5] = 1.0;
    realistic(&mut rng, 5, lo, up)
}

#[test]
fn infeasible_bounds_are_reported() {
    let p = infeasible_problem();
    let err = solve_socp(&p, &first_stage_socp()).unwrap_err();
    assert!(matches!(err, OptimizerError::Infeasible { .. }), "{err:?}");
    assert!(err.to_string().contains("lower"));

    // Every muscle pinned to a force outside ker W(θd).
    let mut rng = Rng::new(2);
    let (lo, up) = paper_bounds();
    let mut p = realistic(&mut rng, 5, lo, up);
    let c = Vector6::repeat(100.0) - p.projector * Vector6::repeat(100.0) + Vector6::repeat(1.0);
    let c = c - p.projector * c;
    p.lower = c;
    p.upper = c;
    assert!(matches!(
        solve_socp(&p, &first_stage_socp()).unwrap_err(),
        OptimizerError::Infeasible { .. }
    ));
}

#[test]
fn invalid_inputs_and_options_are_errors() {
    let mut rng = Rng::new(4);
    let (lo, up) = paper_bounds();
    let base = realistic(&mut rng, 4, lo, up);
    let opts = first_stage_socp();

    let mut p = base.clone();
    p.w_samples.clear();
    p.tau_d.clear();
    assert_eq!(
        solve_socp(&p, &opts).unwrap_err(),
        OptimizerError::EmptyProblem
    );

    let mut p = base.clone();
    p.lower[2] = 10.0;
    p.upper[2] = 5.0;
    assert!(matches!(
        solve_socp(&p, &opts).unwrap_err(),
        OptimizerError::InvertedBounds { muscle: 2, .. }
    ));

    let mut p = base.clone();
    p.projector[(0, 0)] = f64::NAN;
    assert!(matches!(
        solve_socp(&p, &opts).unwrap_err(),
        OptimizerError::NonFinite {
            field: "projector",
            ..
        }
    ));

    for bad in [
        SocpOptions {
            max_iter: 0,
            ..opts
        },
        SocpOptions {
            time_limit_seconds: 0.0,
            ..opts
        },
        SocpOptions {
            time_limit_seconds: f64::NAN,
            ..opts
        },
        SocpOptions {
            tol_feas: -1.0,
            ..opts
        },
    ] {
        assert!(matches!(
            solve_socp(&base, &bad).unwrap_err(),
            OptimizerError::InvalidOption { .. }
        ));
    }
    // An unreachable iteration cap is a status, not an error.
    let sol = solve_socp(
        &base,
        &SocpOptions {
            max_iter: 1,
            ..opts
        },
    )
    .unwrap();
    assert_eq!(sol.status, Status::MaxIterations);
    assert_eq!(sol.iterations, 1);
}

fn lam(p: &ShapingProblem, v: &Vector6<f64>) -> f64 {
    let st = p.stiffness.as_ref().unwrap();
    super::super::min_eigenvalue_2x2(&super::super::stiffness_matrix(&st.hessians, v))
}

/// Local optimality under the stiffness constraint, checked by convexity:
/// no box-feasible, stiff-enough point along random directions at scales
/// 10⁻⁶…1 of the force scale, nor on the segments from `sol` towards the
/// given stiff feasible points (feasible by convexity, so these probe
/// every feasible direction class even when several constraints are
/// tight), beats `sol`. Returns the number compared.
fn never_beaten_stiff(
    p: &ShapingProblem,
    sol: &Solution,
    stiff: &[&Vector6<f64>],
    rng: &mut Rng,
) -> usize {
    let k_min = p.stiffness.as_ref().unwrap().min_eigenvalue;
    let z0 = p.null_basis.transpose() * sol.v;
    let mut checked = 0;
    for target in stiff.iter().take(50) {
        for e in 1..=6 {
            let v = sol.v + (*target - sol.v) * 10f64.powi(-e);
            checked += 1;
            let f = objective(p, &v);
            assert!(
                f >= sol.objective - 1e-7 * (1.0 + sol.objective),
                "point towards a stiff sample beats SOCP: {f} < {}",
                sol.objective
            );
        }
    }
    for trial in 0..2000i32 {
        let d = Vector4::from_fn(|_, _| rng.normal()).normalize();
        let v = p.null_basis * (z0 + d * (p.upper.amax() * 10f64.powi(-(trial % 7))));
        if max_violation(p, &v) > 0.0 || lam(p, &v) < k_min {
            continue;
        }
        checked += 1;
        let f = objective(p, &v);
        assert!(
            f >= sol.objective - 1e-6 * (1.0 + sol.objective),
            "stiff feasible point beats SOCP: {f} < {}",
            sol.objective
        );
    }
    checked
}

#[test]
fn stiffness_constraint_is_met_and_optimal_when_active() {
    let mut rng = Rng::new(77);
    let (mut cases, mut unstable, mut costly, mut k) = (0, 0, 0, 0);
    while cases < 24 {
        assert!(k < 200, "only {cases} usable problems in {k}");
        let Some((p, free, points)) = active_stiffness_problem(&mut rng, k) else {
            k += 1;
            continue;
        };
        k += 1;
        cases += 1;
        let k_min = p.stiffness.as_ref().unwrap().min_eigenvalue;
        if lam(&p, &free.v) < 0.0 {
            unstable += 1;
        }
        let sol = solve_socp(&p, &first_stage_socp()).unwrap();
        assert_eq!(sol.status, Status::Optimal, "case {k}");
        let l = lam(&p, &sol.v);
        assert!(l >= k_min - 1e-6, "case {k}: λ_min {l} < {k_min}");
        assert_eq!(sol.min_eigenvalue, Some(l));
        assert_eq!(sol.stiffness_shortfall, (k_min - l).max(0.0));
        assert!(sol.stiffness_shortfall <= 1e-6);
        assert!(sol.max_violation <= 1e-6, "case {k}: {}", sol.max_violation);
        assert!((p.projector * sol.v - sol.v).amax() < 1e-8);
        // A smaller feasible set never does better than the paper's optimum.
        assert!(sol.objective >= free.first_stage_objective - 1e-7 * (1.0 + free.objective));
        if sol.objective > free.first_stage_objective + 1e-6 * (1.0 + free.objective) {
            costly += 1;
            // The unconstrained optimum is too soft, so the constraint is tight.
            assert!(
                l <= k_min + 1e-5 * (1.0 + k_min),
                "case {k}: λ_min {l} vs {k_min}"
            );
        }
        let gap = sol.gap.expect("dual certificate");
        assert!(gap <= 1e-6 * (1.0 + sol.objective), "case {k}: gap {gap}");
        let lb = sol.objective - gap;
        // Independent check: every sampled stiff point is no better than
        // the SOCP and no better than its certified lower bound.
        let stiff: Vec<_> = points.iter().filter(|v| lam(&p, v) >= k_min).collect();
        assert!(!stiff.is_empty());
        for v in &stiff {
            let f = objective(&p, v);
            assert!(f >= sol.objective - 1e-7 * (1.0 + f), "case {k}: {f}");
            assert!(f >= lb - 1e-9 * (1.0 + lb));
        }
        let checked = never_beaten_stiff(&p, &sol, &stiff, &mut rng);
        assert!(checked >= 6, "case {k}: only {checked} local comparisons");
    }
    assert!(
        unstable >= 8,
        "only {unstable} unstable unconstrained optima"
    );
    assert!(
        costly >= 16,
        "only {costly} cases where the constraint costs"
    );
}

#[test]
fn inactive_stiffness_constraint_changes_nothing() {
    let mut rng = Rng::new(78);
    let mut cases = 0;
    // Tight tolerances: near-flat optima (several muscles at 0 N) make v
    // itself only as accurate as √tolerance.
    let tight = SocpOptions {
        tol_gap_abs: 1e-10,
        tol_gap_rel: 1e-10,
        tol_feas: 1e-10,
        ..first_stage_socp()
    };
    for k in 0..200 {
        if cases == 10 {
            break;
        }
        let (lo, up) = paper_bounds();
        let mut p = realistic(&mut rng, 4 + k % 12, lo, up);
        let hessians = arm_hessians(&mut rng);
        let free = solve_socp(&p, &tight).unwrap();
        let l0 =
            super::super::min_eigenvalue_2x2(&super::super::stiffness_matrix(&hessians, &free.v));
        // Clearly stable (the Hessian scale here is ~0.01 m/rad × 100 N).
        if l0 <= 0.05 {
            continue;
        }
        cases += 1;
        p.stiffness = Some(super::super::Stiffness {
            hessians,
            min_eigenvalue: 0.5 * l0,
        });
        let sol = solve_socp(&p, &tight).unwrap();
        assert!(matches!(
            sol.status,
            Status::Optimal | Status::AlmostOptimal
        ));
        assert!(
            (sol.objective - free.objective).abs() <= 1e-8 * (1.0 + free.objective),
            "{} vs {}",
            sol.objective,
            free.objective
        );
        // Equal to solver accuracy: the optimum is unique but can be flat to
        // ~1e-5 of the force scale when several muscles sit at 0 N.
        assert!((sol.v - free.v).amax() <= 5e-3, "{} vs {}", sol.v, free.v);
        assert!(sol.min_eigenvalue.unwrap() >= 0.5 * l0 + 1e-3);
        assert_eq!(sol.stiffness_shortfall, 0.0);
        assert!(free.min_eigenvalue.is_none() && free.stiffness_shortfall == 0.0);
    }
    assert_eq!(cases, 10);
}

#[test]
fn unreachable_stiffness_is_reported() {
    let mut rng = Rng::new(79);
    let (lo, up) = paper_bounds();
    let mut p = realistic(&mut rng, 6, lo, up);
    let hessians = arm_hessians(&mut rng);
    // |λ(H(v))| ≤ Σ_j |v_j| ‖H_j‖₂ ≤ 500 Σ_j ‖H_j‖_F over the box, so twice
    // that is provably out of reach.
    let reach: f64 = hessians.iter().map(|h| 500.0 * h.norm()).sum();
    let k_min = 2.0 * reach;
    p.stiffness = Some(super::super::Stiffness {
        hessians,
        min_eigenvalue: k_min,
    });
    let err = solve_socp(&p, &first_stage_socp()).unwrap_err();
    assert_eq!(
        err,
        OptimizerError::StiffnessInfeasible {
            min_eigenvalue: k_min,
            lower: lo.into(),
            upper: up.into()
        }
    );
    assert!(err.to_string().contains("no tension within the bounds"));

    // A box that is infeasible on its own stays `Infeasible`.
    let mut p = infeasible_problem();
    p.stiffness = Some(super::super::Stiffness {
        hessians,
        min_eigenvalue: 0.1,
    });
    assert!(matches!(
        solve_socp(&p, &first_stage_socp()).unwrap_err(),
        OptimizerError::Infeasible { .. }
    ));
}

/// λ_min of the potential's Hessian at goal E, computed independently by
/// `PotentialField::stability` (nalgebra's symmetric eigen-solver).
fn goal_e_lambda(v: &Vector6<f64>) -> f64 {
    use crate::arm::{Arm, ElbowBranch};
    use crate::muscles::Arrangement;
    use crate::potential::PotentialField;
    let arm = Arm::paper();
    let muscles = Arrangement::paper(arm.links[0].length);
    let theta_d = arm
        .inverse(&Vector2::new(-0.306, 0.194), ElbowBranch::Positive)
        .unwrap();
    PotentialField::new(&arm, &muscles, &theta_d, *v)
        .stability(&theta_d)
        .eigenvalues[0]
}

#[test]
fn goal_e_is_unstable_unless_stiffness_is_required() {
    // The finding: the paper's optimum for goal E is a saddle of P.
    let free = solve_socp(&goal_e_problem(None), &first_stage_socp()).unwrap();
    assert_eq!(free.status, Status::Optimal);
    let l_free = goal_e_lambda(&free.v);
    assert!(l_free < 0.0, "λ_min {l_free} (expected unstable)");
    assert!(free.min_eigenvalue.is_none());

    let p = goal_e_problem(Some(0.5));
    let stiff = solve_socp(&p, &first_stage_socp()).unwrap();
    assert_eq!(stiff.status, Status::Optimal);
    let l_stiff = goal_e_lambda(&stiff.v);
    assert!(l_stiff >= 0.5 - 1e-6, "λ_min {l_stiff}");
    assert!((stiff.min_eigenvalue.unwrap() - l_stiff).abs() <= 1e-9 * (1.0 + l_stiff));
    assert!(stiff.max_violation <= 1e-6 && stiff.stiffness_shortfall <= 1e-6);
    let gap = stiff.gap.unwrap();
    assert!(gap <= 1e-6 * (1.0 + stiff.objective), "gap {gap}");
    // Stability costs torque fit, but the fit is still certified optimal.
    assert!(stiff.objective >= free.objective);
    // And the paper's solver agrees.
    let nm = super::super::solve_nelder_mead(&p, &first_stage_nm()).unwrap();
    assert!(goal_e_lambda(&nm.v) >= 0.5 - 1e-6);
    assert!(nm.objective >= stiff.objective - gap - 1e-9);
    assert!(nm.objective <= 1.02 * stiff.objective + 1e-6);
}
