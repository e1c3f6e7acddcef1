//! Tests of the least-tension stage of both solvers.

use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSettings, DefaultSolver, IPSolver, SolverStatus, SupportedConeT};
use musculoplan_api::PlanRequest;
use nalgebra::Vector6;

use super::testkit::*;
use super::*;

/// Independent reference: `min ‖v‖` over `v ∈ R⁶` with `W(θd) v = 0`,
/// the box and the stiffness cone, assembled here from scratch (the variables
/// are `[v; s]`, not the null-space coordinates the solvers use).
fn least_norm_reference(p: &ShapingProblem, wd: &Matrix2x6) -> Vector6<f64> {
    let (mut rows, mut cols, mut vals, mut b) = (vec![], vec![], vec![], vec![]);
    let mut push = |r: usize, c: usize, x: f64| {
        rows.push(r);
        cols.push(c);
        vals.push(x);
    };
    for r in 0..2 {
        for c in 0..6 {
            push(r, c, wd[(r, c)]);
        }
        b.push(0.0);
    }
    for j in 0..6 {
        push(2 + 2 * j, j, 1.0);
        b.push(p.upper[j]);
        push(3 + 2 * j, j, -1.0);
        b.push(-p.lower[j]);
    }
    let mut cones = vec![
        SupportedConeT::ZeroConeT(2),
        SupportedConeT::NonnegativeConeT(12),
    ];
    let mut r0 = 14;
    if let Some(st) = &p.stiffness {
        // [a + c − 2k; 2b; a − c] ∈ SOC(3), H(v) = [[a, b], [b, c]].
        for (j, h) in st.hessians.iter().enumerate() {
            push(r0, j, -(h[(0, 0)] + h[(1, 1)]));
            push(r0 + 1, j, -2.0 * h[(0, 1)]);
            push(r0 + 2, j, -(h[(0, 0)] - h[(1, 1)]));
        }
        b.extend([-2.0 * st.min_eigenvalue, 0.0, 0.0]);
        cones.push(SupportedConeT::SecondOrderConeT(3));
        r0 += 3;
    }
    push(r0, 6, -1.0);
    for j in 0..6 {
        push(r0 + 1 + j, j, -1.0);
    }
    b.extend([0.0; 7]);
    cones.push(SupportedConeT::SecondOrderConeT(7));
    let a = CscMatrix::new_from_triplets(b.len(), 7, rows, cols, vals);
    let q = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0];
    let settings = DefaultSettings {
        verbose: false,
        tol_gap_abs: 1e-10,
        tol_gap_rel: 1e-10,
        tol_feas: 1e-10,
        ..DefaultSettings::default()
    };
    let mut solver =
        DefaultSolver::new(&CscMatrix::zeros((7, 7)), &q, &a, &b, &cones, settings).unwrap();
    solver.solve();
    assert_eq!(solver.solution.status, SolverStatus::Solved);
    Vector6::from_column_slice(&solver.solution.x[..6])
}

fn lambda(p: &ShapingProblem, v: &Vector6<f64>) -> f64 {
    stiffness_report(p, v).0.unwrap_or(f64::INFINITY)
}

#[test]
fn goal_equal_to_start_returns_the_least_tension() {
    let req = PlanRequest::new([0.2, 0.4], [0.2, 0.4]);
    let p = preset_problem(&req);
    let k_min = p.stiffness.as_ref().unwrap().min_eigenvalue;
    let reference = least_norm_reference(&p, &p.w_samples[0]);
    for sol in [
        solve_socp(&p, &SocpOptions::default()).unwrap(),
        solve_nelder_mead(&p, &NelderMeadOptions::default()).unwrap(),
    ] {
        let label = format!("{:?}", sol.backend);
        assert!(sol.first_stage_objective < 1e-9, "{label}");
        assert!(sol.objective <= least_tension_cap(sol.first_stage_objective) + 1e-9);
        assert!(sol.max_violation <= 1e-6, "{label}");
        assert!(lambda(&p, &sol.v) >= k_min - 1e-6, "{label}");
        // Far below the arbitrary co-contraction the first stage may return
        // (it was [107, 321, 336, 166, 107, 217] N on the SOCP).
        assert!(sol.v.amax() < 100.0, "{label}: {:?}", sol.v);
        let tol = if sol.backend == Backend::NelderMead {
            1e-3 * reference.norm()
        } else {
            1e-6 * (1.0 + reference.norm())
        };
        assert!(
            (sol.v - reference).amax() <= tol.max(1e-6) * 10.0
                && sol.v.norm() <= reference.norm() + tol,
            "{label}: {:?} vs reference {:?}",
            sol.v,
            reference
        );
        // No seeded feasible, stiff point (all meet the cap: f ≡ f* here)
        // has a smaller norm.
        let mut rng = Rng::new(99);
        let mut checked = 0;
        for _ in 0..2000 {
            let v = reference * rng.uniform(1.0, 3.0)
                + p.projector * Vector6::from_fn(|_, _| rng.uniform(-20.0, 20.0));
            if max_violation(&p, &v) > 0.0 || lambda(&p, &v) < k_min {
                continue;
            }
            assert!(objective(&p, &v) <= least_tension_cap(sol.first_stage_objective));
            checked += 1;
            assert!(
                v.norm() >= sol.v.norm() - tol,
                "{label}: {v:?} beats {:?}",
                sol.v
            );
        }
        assert!(checked > 100, "{checked}");
    }
}

fn check_preset(name: &str, sol: &Solution, p: &ShapingProblem, rel: f64, abs: f64) {
    let f_star = sol.first_stage_objective;
    assert!(
        sol.objective - f_star <= rel * f_star + abs,
        "{name}: f {} vs f* {f_star}",
        sol.objective
    );
    assert!(sol.v.norm() <= sol.first_stage_v.norm() + 1e-12, "{name}");
    assert_eq!(sol.least_tension, sol.v != sol.first_stage_v, "{name}");
    assert!(max_violation(p, &sol.v) <= 1e-6, "{name}");
    if let Some(st) = &p.stiffness {
        assert!(lambda(p, &sol.v) >= st.min_eigenvalue - 1e-6, "{name}");
    }
    assert!((p.projector * sol.v - sol.v).amax() < 1e-8, "{name}");
}

#[test]
fn presets_keep_the_optimum_within_the_slack_and_never_raise_the_tension() {
    let mut rows = vec![];
    for (name, req) in crate::scenarios::all() {
        let p = preset_problem(&req);
        let sol = solve_socp(&p, &SocpOptions::default()).unwrap();
        check_preset(&name, &sol, &p, LEAST_TENSION_REL, LEAST_TENSION_ABS + 1e-9);
        // And the planner reports the same thing on the wire.
        let mut req = req.clone();
        req.simulate = Some(musculoplan_api::Simulate::Enabled(false));
        let resp = crate::planner::plan(&req).unwrap();
        assert_eq!(resp.optimizer.first_stage_objective, Some(f_star_of(&sol)));
        assert!(
            (Vector6::from(resp.tension) - sol.v).amax() < 1e-9,
            "{name}"
        );
        rows.push((name, sol));
    }
    println!(
        "| preset | f* stage 1 [N m] | f stage 2 [N m] | ‖v‖ stage 1 → 2 [N] | v stage 1 [N] | v stage 2 [N] |"
    );
    println!("|---|---|---|---|---|---|");
    let fmt = |v: &Vector6<f64>| {
        v.iter()
            .map(|x| format!("{x:.1}"))
            .collect::<Vec<_>>()
            .join(", ")
    };
    for (name, sol) in rows {
        println!(
            "| {name} | {:.6} | {:.6} | {:.1} → {:.1} | {} | {} |",
            sol.first_stage_objective,
            sol.objective,
            sol.first_stage_v.norm(),
            sol.v.norm(),
            fmt(&sol.first_stage_v),
            fmt(&sol.v)
        );
    }
}

fn f_star_of(sol: &Solution) -> f64 {
    sol.first_stage_objective
}

#[test]
fn nelder_mead_presets_keep_the_optimum_within_the_slack() {
    for (name, req) in crate::scenarios::all() {
        let p = preset_problem(&req);
        let nm = solve_nelder_mead(&p, &NelderMeadOptions::default()).unwrap();
        check_preset(&name, &nm, &p, LEAST_TENSION_REL, LEAST_TENSION_ABS + 1e-9);
        // Within its tolerances, NM's least tension is near the SOCP's.
        let socp = solve_socp(&p, &SocpOptions::default()).unwrap();
        println!(
            "{name}: NM ‖v‖ {:.3} → {:.3} (f {:.6}), SOCP ‖v‖ {:.3} (f {:.6})",
            nm.first_stage_v.norm(),
            nm.v.norm(),
            nm.objective,
            socp.v.norm(),
            socp.objective
        );
        assert!(
            nm.v.norm() <= socp.v.norm() * 1.05 + 1.0,
            "{name}: NM {} vs SOCP {}",
            nm.v.norm(),
            socp.v.norm()
        );
    }
}
