//! Tests of the least-tension stage of both solvers.

use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSettings, DefaultSolver, IPSolver, SolverStatus, SupportedConeT};
use musculoplan_api::PlanRequest;
use nalgebra::Vector6;

use super::testkit::*;
use super::*;

/// What the independent reference minimises.
#[derive(Clone, Copy)]
enum Aim {
    /// Eq. (17): the first stage.
    Fit,
    /// `‖v‖`, with Eq. (17) at most the cap when one is given.
    LeastNorm(Option<f64>),
}

/// Independent reference of both stages over `v ∈ R⁶` with `W(θd) v = 0`,
/// the box and the stiffness cone, assembled here from scratch (the
/// variables are `[v; t; s]`, not the null-space coordinates the solvers
/// use; `‖τ_d,i − W(θ_i) v‖ ≤ t_i` per sample, `‖v‖ ≤ s`). Returns `v`.
fn reference(p: &ShapingProblem, wd: &Matrix2x6, aim: Aim) -> Vector6<f64> {
    let n = p.w_samples.len();
    let (col_t, col_s) = (6, 6 + n);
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
    if let Aim::LeastNorm(Some(cap)) = aim {
        for i in 0..n {
            push(r0, col_t + i, 1.0);
        }
        b.push(cap);
        cones.push(SupportedConeT::NonnegativeConeT(1));
        r0 += 1;
    }
    for (i, (w, tau)) in p.w_samples.iter().zip(&p.tau_d).enumerate() {
        // [t_i; τ_i − W_i v] ∈ SOC(3).
        push(r0, col_t + i, -1.0);
        for r in 0..2 {
            for c in 0..6 {
                push(r0 + 1 + r, c, w[(r, c)]);
            }
        }
        b.extend([0.0, tau[0], tau[1]]);
        cones.push(SupportedConeT::SecondOrderConeT(3));
        r0 += 3;
    }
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
    push(r0, col_s, -1.0);
    for j in 0..6 {
        push(r0 + 1 + j, j, -1.0);
    }
    b.extend([0.0; 7]);
    cones.push(SupportedConeT::SecondOrderConeT(7));
    let nx = col_s + 1;
    let a = CscMatrix::new_from_triplets(b.len(), nx, rows, cols, vals);
    let mut q = vec![0.0; nx];
    match aim {
        Aim::Fit => q[col_t..col_s].fill(1.0),
        Aim::LeastNorm(_) => q[col_s] = 1.0,
    }
    let settings = DefaultSettings {
        verbose: false,
        tol_gap_abs: 1e-10,
        tol_gap_rel: 1e-10,
        tol_feas: 1e-10,
        ..DefaultSettings::default()
    };
    let mut solver =
        DefaultSolver::new(&CscMatrix::zeros((nx, nx)), &q, &a, &b, &cones, settings).unwrap();
    solver.solve();
    assert!(
        matches!(
            solver.solution.status,
            SolverStatus::Solved | SolverStatus::AlmostSolved
        ),
        "reference: {:?}",
        solver.solution.status
    );
    Vector6::from_column_slice(&solver.solution.x[..6])
}

/// [`reference`] of the least norm alone (no cap): where Eq. (17) is the
/// same for every feasible tension.
fn least_norm_reference(p: &ShapingProblem, wd: &Matrix2x6) -> Vector6<f64> {
    reference(p, wd, Aim::LeastNorm(None))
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
    assert_eq!(
        sol.least_tension == LeastTensionOutcome::Applied,
        sol.v != sol.first_stage_v,
        "{name}"
    );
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

/// `W(θd)` of a request's arm at its goal, for [`reference`].
fn goal_moment_arms(req: &PlanRequest) -> Matrix2x6 {
    let model = crate::planner::Model::from_spec(req.arm.as_ref()).unwrap();
    let theta_d = model
        .arm
        .inverse(&nalgebra::Vector2::from(req.goal), model.branch)
        .unwrap();
    model.muscles.moment_arms(&model.arm, &theta_d)
}

/// A seeded random shaped request: the paper's arm with every attachment
/// moved by up to ±5 mm per coordinate, start and goal in the arm's
/// working region, `T`, `n` and the box at random, the stiffness floor off,
/// the default or random; no simulation.
fn random_request(rng: &mut Rng, k: usize) -> PlanRequest {
    let mut arm = crate::planner::Model::paper().to_spec();
    for m in arm.muscles.as_mut().unwrap() {
        for at in [&mut m.origin.at, &mut m.insertion.at] {
            for x in at.iter_mut() {
                *x += rng.uniform(-0.005, 0.005);
            }
        }
    }
    let point = |rng: &mut Rng| [rng.uniform(-0.35, 0.25), rng.uniform(0.15, 0.45)];
    let mut req = PlanRequest::new(point(rng), point(rng));
    req.arm = Some(arm);
    req.arrival_time = rng.uniform(0.1, 2.0);
    req.samples = 2 + (rng.next_u64() % 23) as u32;
    req.v_max = musculoplan_api::Bound::Scalar(rng.uniform(300.0, 800.0));
    if k % 5 == 4 {
        req.v_min = musculoplan_api::Bound::Scalar(rng.uniform(0.0, 20.0));
    }
    req.min_stiffness = match k % 3 {
        0 => None,
        1 => req.min_stiffness,
        _ => Some(rng.uniform(0.1, 2.0)),
    };
    req.simulate = Some(musculoplan_api::Simulate::Enabled(false));
    req
}

#[test]
fn random_requests_get_the_least_tension_of_an_independent_solve() {
    let mut rng = Rng::new(28);
    let (mut planned, mut applied, mut worst) = (0, 0, 0.0_f64);
    let mut skipped = std::collections::BTreeMap::new();
    for k in 0..1200 {
        let req = random_request(&mut rng, k);
        let Ok(resp) = crate::planner::plan(&req) else {
            continue;
        };
        planned += 1;
        let p = preset_problem(&req);
        let sol = solve_socp(&p, &SocpOptions::default()).unwrap();
        let v = Vector6::from(resp.tension);
        assert!((v - sol.v).amax() < 1e-9, "case {k}: the planner's problem");
        let report = &resp.optimizer;
        assert_eq!(report.least_tension, Some(sol.least_tension.stage()));
        assert_eq!(
            report.least_tension_skipped,
            sol.least_tension.skip_reason()
        );
        if let Some(reason) = report.least_tension_skipped {
            *skipped.entry(format!("{reason:?}")).or_insert(0) += 1;
        }
        applied += usize::from(sol.least_tension == LeastTensionOutcome::Applied);

        let wd = goal_moment_arms(&req);
        let f_ref = objective(&p, &reference(&p, &wd, Aim::Fit));
        let v_ref = reference(&p, &wd, Aim::LeastNorm(Some(least_tension_cap(f_ref))));
        let (norm, norm_ref) = (v.norm(), v_ref.norm());
        let rel = (norm - norm_ref).abs() / norm_ref.max(1.0);
        worst = worst.max(rel);
        assert!(
            rel <= 1e-3,
            "case {k}: ‖v‖ {norm} vs the reference's {norm_ref} ({:?}, {req:?})",
            sol.least_tension
        );
        assert!(report.objective <= least_tension_cap(sol.first_stage_objective) + 1e-9);
        if sol.first_stage_v.norm() - norm_ref > 1e-3 * norm_ref.max(1.0) {
            assert_eq!(sol.least_tension, LeastTensionOutcome::Applied, "case {k}");
        }
    }
    println!("{planned} planned, {applied} applied, skipped {skipped:?}, worst {worst:.2e}");
    assert!(planned >= 500, "{planned}");
    assert!(skipped.values().sum::<usize>() == 0, "{skipped:?}");
}

/// The least-tension stage's fast backends (the active-set method and the
/// dense interior point) against Clarabel on the same program (the
/// cross-check of the fast path): over seeded random requests each
/// certifies nearly always, and its norm is Clarabel's to
/// [`LEAST_NORM_TOLERANCE`] (and never below Clarabel's certified bound).
#[test]
fn fast_least_tension_backends_agree_with_clarabel() {
    let mut rng = Rng::new(29);
    let (mut compared, mut dense, mut active) = (0, 0, 0);
    let first_only = SocpOptions {
        least_tension: false,
        ..SocpOptions::default()
    };
    for k in 0..300 {
        let req = random_request(&mut rng, k);
        if crate::planner::plan(&req).is_err() {
            continue;
        }
        let p = preset_problem(&req);
        let Ok(first) = solve_socp(&p, &first_only) else {
            continue;
        };
        let red = reduce(&p).unwrap();
        let stage = socp::Program::new(&red, red.stiffness.as_ref(), red.drift.as_ref())
            .least_tension_stage(first.objective);
        let solver = stage.solve(&SocpOptions::default(), false).unwrap();
        if solver.solution.status != clarabel::solver::SolverStatus::Solved {
            continue;
        }
        compared += 1;
        let reference = nalgebra::Vector4::from_column_slice(&solver.solution.x[..4]).norm();
        let bound = stage.least_norm_lower_bound(&solver.solution.z).unwrap();
        let tol = LEAST_NORM_TOLERANCE * (1.0 + reference);
        let z1 = red.basis.transpose() * first.v;
        let answers = [
            (
                "dense",
                socp::dense_least_norm(&stage, &z1, &SocpOptions::default()),
            ),
            ("active set", socp::active_set_least_norm(&stage, &z1)),
        ];
        for (backend, z) in answers {
            let Some(z) = z else { continue };
            match backend {
                "dense" => dense += 1,
                _ => active += 1,
            }
            assert!(
                (z.norm() - reference).abs() <= tol,
                "case {k}, {backend}: {} vs {reference}",
                z.norm()
            );
            assert!(
                z.norm() >= bound - tol,
                "case {k}, {backend}: {} under {bound}",
                z.norm()
            );
            let v = red.basis * z;
            assert!(
                objective(&p, &v) <= least_tension_cap(first.objective) + 1e-9,
                "case {k}, {backend}"
            );
            assert!(max_violation(&p, &v) <= 1e-6, "case {k}, {backend}");
            if let Some(st) = &p.stiffness {
                assert!(
                    lambda(&p, &v) >= st.min_eigenvalue - 1e-9,
                    "case {k}, {backend}"
                );
            }
        }
    }
    println!("of {compared}: {dense} on the dense interior point, {active} by the active set");
    assert!(compared >= 200, "{compared}");
    assert!(dense * 100 >= compared * 95, "{dense} of {compared}");
    // The active set leaves to the interior point mainly the stages whose
    // answer lies on the stiffness floor as well as on the cap (175 of 235).
    assert!(active * 3 >= compared * 2, "{active} of {compared}");
}

/// The presets' least-tension stages on the active set, the fast path's
/// first try: it answers Fig. 4 (the benchmark) and all but one of Table 3
/// (table3-c meets a kink whose face is a single point over the cap, and
/// goes to the interior point), each with the dense interior point's norm.
#[test]
fn the_active_set_answers_the_presets() {
    let mut unanswered = vec![];
    for (name, req) in crate::scenarios::all() {
        let p = preset_problem(&req);
        let first = solve_socp(&p, &testkit::first_stage_socp()).unwrap();
        let red = reduce(&p).unwrap();
        let stage = socp::Program::new(&red, red.stiffness.as_ref(), red.drift.as_ref())
            .least_tension_stage(first.objective);
        let z1 = red.basis.transpose() * first.v;
        let Some(active) = socp::active_set_least_norm(&stage, &z1) else {
            unanswered.push(name);
            continue;
        };
        let dense = socp::dense_least_norm(&stage, &z1, &SocpOptions::default()).unwrap();
        let tol = LEAST_NORM_TOLERANCE * (1.0 + dense.norm());
        assert!(
            (active.norm() - dense.norm()).abs() <= tol,
            "{name}: {} vs {}",
            active.norm(),
            dense.norm()
        );
    }
    assert_eq!(unanswered, ["table3-c"]);
}
