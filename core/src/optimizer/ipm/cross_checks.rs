//! The dense interior-point method checked against an independent second
//! solver and against the optimality conditions themselves: on ≥ 40
//! problems of the test families and on every paper scenario, the fast path
//! of `solve_socp` must agree with Clarabel, its iterate and its polished
//! point must satisfy the KKT conditions assembled from Clarabel's (not the
//! fast path's) problem data, and the cases it declines must keep Clarabel's
//! answer unchanged.

use std::time::Instant;

use nalgebra::{DMatrix, DVector};

use super::super::socp::{Program, clarabel, dense_ipm};
use super::super::testkit::*;
use super::super::{
    Backend, IPM_MAX_ITER, IPM_TOLERANCE, OptimizerError, ShapingProblem, SocpOptions, Solution,
    Status, Stiffness, reduce, solve_socp,
};
use super::{Ipm, POLISH_MERIT, Settings, polish};

/// Both backends on one problem: `(fast path, Clarabel)`.
fn both(p: &ShapingProblem) -> (Option<Solution>, Solution) {
    let opts = first_stage_socp();
    let red = reduce(p).unwrap();
    let program = Program::new(&red, red.stiffness.as_ref(), red.drift.as_ref());
    let fast = dense_ipm(p, &program, &opts, Instant::now());
    let slow = clarabel(p, &program, &opts, Instant::now()).unwrap();
    (fast, slow)
}

/// ≥ 40 problems of the existing families: active bounds
/// (`cross_check_problem`), active stiffness (`active_stiffness_problem`),
/// and the paper's box with n from 1 to 200 (some with a stiffness floor).
fn families() -> Vec<ShapingProblem> {
    let mut out = Vec::new();
    let mut rng = Rng::new(4242);
    for k in 0..24 {
        out.push(cross_check_problem(&mut rng, k));
    }
    let mut rng = Rng::new(4343);
    let mut k = 0;
    let mut stiff = 0;
    while stiff < 12 && k < 200 {
        if let Some((p, _, _)) = active_stiffness_problem(&mut rng, k) {
            out.push(p);
            stiff += 1;
        }
        k += 1;
    }
    assert_eq!(stiff, 12);
    let (lo, up) = paper_bounds();
    for (i, n) in [1usize, 2, 3, 25, 50, 100, 200].into_iter().enumerate() {
        let mut p = realistic(&mut rng, n, lo, up);
        if i % 2 == 1 {
            p.stiffness = Some(Stiffness {
                hessians: arm_hessians(&mut rng),
                min_eigenvalue: 0.0,
            });
        }
        out.push(p);
    }
    out
}

#[test]
fn dense_ipm_agrees_with_clarabel() {
    let problems = families();
    assert!(problems.len() >= 40);
    let opts = first_stage_socp();
    let (mut worst_rel, mut worst_dv) = (0.0f64, 0.0f64);
    for (k, p) in problems.iter().enumerate() {
        let (fast, slow) = both(p);
        let fast = fast.unwrap_or_else(|| panic!("problem {k}: fast path declined"));
        assert_eq!(fast.backend, Backend::DenseIpm);
        assert_eq!(slow.backend, Backend::Clarabel);
        assert_eq!(fast.status, Status::Optimal);
        // The public entry point takes the fast path and returns it.
        let public = solve_socp(p, &opts).unwrap();
        assert_eq!((public.backend, public.v), (fast.backend, fast.v));
        // Objectives agree to 1e-9 relative …
        let scale = slow.objective.abs().max(1.0);
        let rel = (fast.objective - slow.objective).abs() / scale;
        assert!(
            rel <= 1e-9,
            "problem {k}: {} vs {}",
            fast.objective,
            slow.objective
        );
        // … and neither beats the other's certified lower bound (weak
        // duality across two independent solvers).
        let (gf, gs) = (fast.gap.unwrap(), slow.gap.unwrap());
        assert!(
            fast.objective >= slow.objective - gs - 1e-12 * scale,
            "problem {k}"
        );
        // Clarabel's point may violate the stiffness cone by its own
        // feasibility tolerance (seen: 1e-10 N·m/rad), which can buy it
        // ~1e-11 relative below the optimum; the fast path's point is
        // feasible to round-off.
        assert!(
            slow.objective >= fast.objective - gf - 1e-10 * scale,
            "problem {k}: {} < {} − {gf}",
            slow.objective,
            fast.objective
        );
        // The certificate the fast path was accepted on.
        assert!(
            gf <= opts.tol_gap_abs + opts.tol_gap_rel * fast.objective,
            "{k}: {gf}"
        );
        assert_eq!(fast.max_violation, 0.0);
        assert!(fast.stiffness_shortfall <= 1e-9, "problem {k}");
        assert!((p.projector * fast.v - fast.v).amax() < 1e-8);
        worst_rel = worst_rel.max(rel);
        worst_dv = worst_dv.max((fast.v - slow.v).amax());
    }
    // Tensions: the optimum is unique but flat (docs/python-comparison.md:
    // the ε-optimal set is 1e-2–0.3 N wide at ε = 1e-9), and Clarabel
    // stops at ε ≈ 1e-10, so v agrees only to the width of that set.
    assert!(worst_dv <= 0.5, "max |Δv| = {worst_dv} N");
    eprintln!("dense IPM vs Clarabel: max rel Δf = {worst_rel:e}, max |Δv| = {worst_dv:e} N");
}

/// The cone program as dense `A`, `b` (Clarabel's assembly, not the fast
/// path's), the cone sizes, and `q`.
fn clarabel_dense(program: &Program) -> (DMatrix<f64>, DVector<f64>, usize, usize) {
    let (t, b) = program.clarabel_data();
    let nx = 4 + program.red.a.len();
    let mut a = DMatrix::zeros(b.len(), nx);
    for (r, c, v) in t.entries() {
        a[(r, c)] += v;
    }
    (a, DVector::from_vec(b), program.bound_rows.len(), nx)
}

/// Largest violation of `x ∈ K` (linear rows, then SOC(3) blocks).
fn cone_violation(x: &DVector<f64>, linear: usize) -> f64 {
    let lp = (0..linear).map(|r| -x[r]).fold(0.0, f64::max);
    (linear..x.len())
        .step_by(3)
        .fold(lp, |acc, r| acc.max(x[r + 1].hypot(x[r + 2]) - x[r]))
}

#[test]
fn dense_ipm_satisfies_the_kkt_conditions() {
    for (k, p) in families().iter().enumerate() {
        let red = reduce(p).unwrap();
        let program = Program::new(&red, red.stiffness.as_ref(), red.drift.as_ref());
        let cone = program.cone_program::<4>().unwrap();
        let mut solver = Ipm::new(&cone);
        let settings = Settings {
            max_iter: IPM_MAX_ITER,
            gap_abs: IPM_TOLERANCE,
            gap_rel: IPM_TOLERANCE,
            feas: IPM_TOLERANCE,
        };
        let converged = solver.run(&settings);
        let out = solver.outcome(converged);
        assert!(
            out.merit <= POLISH_MERIT,
            "problem {k}: merit {}",
            out.merit
        );
        let (a, b, linear, nx) = clarabel_dense(&program);
        let mut q = DVector::zeros(nx);
        q.rows_mut(4, nx - 4).fill(1.0);
        let x = DVector::from_iterator(nx, out.z.iter().chain(&out.t).copied());
        let s = DVector::from_vec(out.slack.clone());
        let lam = DVector::from_vec(out.dual.clone());
        let f = out.t.iter().sum::<f64>().max(1.0);
        // A x + s = b, Aᵀλ + q = 0, s, λ ∈ K, sᵀλ ≈ 0.
        let pres = (&a * &x + &s - &b).amax() / (1.0 + b.amax());
        let dres = (a.transpose() * &lam + &q).amax();
        assert!(pres <= 1e-9, "problem {k}: primal residual {pres}");
        assert!(dres <= 1e-9, "problem {k}: dual residual {dres}");
        assert!(cone_violation(&s, linear) <= 0.0 && cone_violation(&lam, linear) <= 0.0);
        assert!(s.dot(&lam) <= 1e-8 * f, "problem {k}: gap {}", s.dot(&lam));

        // The polished point: s = b − A x with t_i = ‖b_i − A_i z‖ is in
        // K up to round-off, its duals in K, stationary and complementary.
        let Some((z, dual)) = polish(&cone, &out) else {
            continue;
        };
        let t = red
            .a
            .iter()
            .zip(&red.b)
            .map(|(ai, bi)| (bi - ai * z).norm());
        let x = DVector::from_iterator(nx, z.iter().copied().chain(t));
        let s = &b - &a * &x;
        let lam = DVector::from_vec(dual);
        assert!(
            cone_violation(&s, linear) <= 1e-9 * (1.0 + b.amax()),
            "problem {k}"
        );
        assert!(cone_violation(&lam, linear) <= 1e-12, "problem {k}");
        let dres = (a.transpose() * &lam + &q).amax();
        assert!(
            dres <= 1e-10,
            "problem {k}: polished dual residual {dres} {}",
            (a.transpose() * &lam + &q).transpose()
        );
        assert!(
            s.dot(&lam).abs() <= 1e-10 * f,
            "problem {k}: {}",
            s.dot(&lam)
        );
    }
}

#[test]
fn fast_path_is_taken_on_every_paper_scenario() {
    let opts = first_stage_socp();
    let presets = crate::scenarios::all();
    assert_eq!(presets.len(), 9);
    for (name, req) in &presets {
        for k_min in [req.min_stiffness, None] {
            let mut req = req.clone();
            req.min_stiffness = k_min;
            let p = preset_problem(&req);
            let sol = solve_socp(&p, &opts).unwrap();
            assert_eq!(sol.backend, Backend::DenseIpm, "{name} (k_min {k_min:?})");
            let gap = sol.gap.unwrap();
            assert!(
                gap <= opts.tol_gap_abs + opts.tol_gap_rel * sol.objective,
                "{name}"
            );
            let (_, slow) = both(&p);
            let rel = (sol.objective - slow.objective).abs() / slow.objective.max(1.0);
            assert!(
                rel <= 1e-9,
                "{name}: {} vs {}",
                sol.objective,
                slow.objective
            );
        }
    }
}

#[test]
fn declined_cases_keep_clarabels_answer() {
    let opts = first_stage_socp();
    // Equality bounds: the dense method has no zero cone.
    let mut rng = Rng::new(17);
    let (lo, up) = paper_bounds();
    let mut p = realistic(&mut rng, 10, lo, up);
    let vf = interior_internal_force(&mut rng, &p, 20.0);
    p.lower[2] = vf[2];
    p.upper[2] = vf[2];
    let red = reduce(&p).unwrap();
    let program = Program::new(&red, red.stiffness.as_ref(), red.drift.as_ref());
    assert!(program.cone_program::<4>().is_none());
    assert!(dense_ipm(&p, &program, &opts, Instant::now()).is_none());
    let sol = solve_socp(&p, &opts).unwrap();
    let reference = clarabel(&p, &program, &opts, Instant::now()).unwrap();
    assert_eq!(sol.backend, Backend::Clarabel);
    assert_eq!(
        (sol.v, sol.objective, sol.iterations, sol.gap),
        (
            reference.v,
            reference.objective,
            reference.iterations,
            reference.gap
        )
    );
    assert!((sol.v[2] - vf[2]).abs() <= 1e-6);

    // An infeasible box: the fast path never converges, so it declines
    // and Clarabel classifies.
    let (mut lo, mut up) = paper_bounds();
    lo[0] = 400.0;
    lo[4] = 400.0;
    up[1] = 1.0;
    up[5] = 1.0;
    let p = realistic(&mut Rng::new(1), 5, lo, up);
    let red = reduce(&p).unwrap();
    let program = Program::new(&red, None, None);
    assert!(dense_ipm(&p, &program, &opts, Instant::now()).is_none());
    assert!(matches!(
        solve_socp(&p, &opts).unwrap_err(),
        OptimizerError::Infeasible { .. }
    ));

    // Box feasible, stiffness out of reach: StiffnessInfeasible.
    let mut p = realistic(&mut rng, 6, lo.map(|_| 0.0), up.map(|_| 500.0));
    let hessians = arm_hessians(&mut rng);
    let reach: f64 = hessians.iter().map(|h| 500.0 * h.norm()).sum();
    p.stiffness = Some(Stiffness {
        hessians,
        min_eigenvalue: 2.0 * reach,
    });
    let red = reduce(&p).unwrap();
    let program = Program::new(&red, red.stiffness.as_ref(), red.drift.as_ref());
    assert!(dense_ipm(&p, &program, &opts, Instant::now()).is_none());
    assert!(matches!(
        solve_socp(&p, &opts).unwrap_err(),
        OptimizerError::StiffnessInfeasible { .. }
    ));

    // An iteration cap below what the dense method needs: Clarabel's
    // MaxIterations status, as before.
    let p = realistic(&mut rng, 4, lo.map(|_| 0.0), up.map(|_| 500.0));
    let sol = solve_socp(
        &p,
        &SocpOptions {
            max_iter: 1,
            ..opts
        },
    )
    .unwrap();
    assert_eq!(
        (sol.status, sol.iterations, sol.backend),
        (Status::MaxIterations, 1, Backend::Clarabel)
    );
}
