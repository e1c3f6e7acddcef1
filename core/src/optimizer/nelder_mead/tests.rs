//! Nelder–Mead against the SOCP's certified optimum, its budget, its
//! repair and its refusals.

use super::super::testkit::*;
use super::super::{SocpOptions, max_violation, objective, solve_socp};
use super::repair::repair;
use super::*;
use nalgebra::Vector2;

/// NM may not beat the SOCP's certified lower bound `f − gap`, and is
/// asked to come within 2 % of the optimum.
fn assert_close_to_socp(p: &ShapingProblem, label: &str) -> (Solution, Solution) {
    let socp = solve_socp(p, &first_stage_socp()).unwrap();
    let nm = solve_nelder_mead(p, &first_stage_nm()).unwrap();
    let lb = socp.objective - socp.gap.unwrap();
    assert!(
        nm.objective >= lb - 1e-9 * (1.0 + lb),
        "{label}: NM {} below the SOCP lower bound {lb}",
        nm.objective
    );
    assert!(
        nm.objective <= 1.02 * socp.objective + 1e-6,
        "{label}: NM {} vs SOCP {}",
        nm.objective,
        socp.objective
    );
    assert!(
        nm.max_violation <= 1e-6 && socp.max_violation <= 1e-6,
        "{label}"
    );
    assert_eq!(nm.max_violation, max_violation(p, &nm.v));
    assert!(
        (p.projector * nm.v - nm.v).amax() < 1e-8,
        "{label}: v ∉ ker W(θd)"
    );
    assert_eq!(nm.k_e, nm.v);
    assert!(nm.gap.is_none());
    assert!(nm.evaluations <= first_stage_nm().max_evaluations);
    (socp, nm)
}

#[test]
fn nelder_mead_matches_socp_on_realistic_problems() {
    let mut rng = Rng::new(31);
    for k in 0..20 {
        let (lo, up) = paper_bounds();
        let p = realistic(&mut rng, 5 + k, lo, up);
        let (_, nm) = assert_close_to_socp(&p, &format!("realistic {k}"));
        assert_eq!(nm.status, Status::Converged, "realistic {k}");
    }
}

#[test]
fn nelder_mead_matches_socp_with_active_bounds() {
    let mut rng = Rng::new(2024);
    let mut with_active = 0;
    for k in 0..21 {
        let p = cross_check_problem(&mut rng, k);
        let (socp, _) = assert_close_to_socp(&p, &format!("bounded {k}"));
        if (0..6).any(|j| socp.v[j] - p.lower[j] < 1e-6 || p.upper[j] - socp.v[j] < 1e-6) {
            with_active += 1;
        }
    }
    assert!(
        with_active >= 5,
        "only {with_active} problems with active bounds"
    );
}

#[test]
fn nelder_mead_handles_pinned_muscle_and_zero_torque() {
    let mut rng = Rng::new(8);
    let (lo, up) = paper_bounds();
    let mut p = realistic(&mut rng, 10, lo, up);
    let vf = interior_internal_force(&mut rng, &p, 20.0);
    p.lower[1] = vf[1];
    p.upper[1] = vf[1];
    let (_, nm) = assert_close_to_socp(&p, "pinned");
    assert!((nm.v[1] - vf[1]).abs() <= 1e-6);

    let mut p = realistic(&mut rng, 6, lo, up);
    for t in &mut p.tau_d {
        *t = Vector2::zeros();
    }
    let nm = solve_nelder_mead(&p, &first_stage_nm()).unwrap();
    // Optimum is v = 0 (objective 0); the first term scale is ~10 N·m.
    assert!(nm.objective <= 1e-5, "{}", nm.objective);
    assert!(nm.max_violation <= 1e-6);
}

#[test]
fn nelder_mead_recovers_an_interior_exact_fit() {
    // τ_d,i = W(θ_i) v* with v* strictly inside the box: the optimum is
    // v* with objective 0, a kink where every residual vanishes at once.
    let mut rng = Rng::new(5);
    for k in 0..5 {
        let (lo, up) = paper_bounds();
        let mut p = realistic(&mut rng, 12, lo, up);
        let v_star = interior_internal_force(&mut rng, &p, 20.0);
        p.tau_d = p.w_samples.iter().map(|w| w * v_star).collect();
        let nm = solve_nelder_mead(&p, &first_stage_nm()).unwrap();
        let scale: f64 = p.tau_d.iter().map(|t| t.norm()).sum();
        assert!(
            nm.objective <= 1e-6 * scale,
            "fit {k}: objective {}",
            nm.objective
        );
        assert!(
            (nm.v - v_star).amax() <= 1e-3,
            "fit {k}: {} vs {}",
            nm.v,
            v_star
        );
    }
}

#[test]
fn nelder_mead_is_deterministic() {
    let mut rng = Rng::new(12);
    let (lo, up) = paper_bounds();
    let p = realistic(&mut rng, 15, lo, up);
    let a = solve_nelder_mead(&p, &first_stage_nm()).unwrap();
    let b = solve_nelder_mead(&p, &first_stage_nm()).unwrap();
    assert_eq!(a.v, b.v);
    assert_eq!((a.iterations, a.evaluations), (b.iterations, b.evaluations));
}

#[test]
fn evaluation_cap_is_hard() {
    let mut rng = Rng::new(13);
    let (lo, up) = paper_bounds();
    let p = realistic(&mut rng, 15, lo, up);
    let opts = NelderMeadOptions {
        max_evaluations: 40,
        ..first_stage_nm()
    };
    // A starved run either returns a feasible iterate flagged
    // max_evaluations or refuses with RepairFailed; never a silent
    // infeasible v.
    match solve_nelder_mead(&p, &opts) {
        Ok(sol) => {
            assert_eq!(sol.status, Status::MaxEvaluations);
            assert!(sol.evaluations <= 40);
            assert!(sol.max_violation <= 1e-6);
        }
        Err(e) => assert!(matches!(e, OptimizerError::RepairFailed { .. }), "{e:?}"),
    }
}

#[test]
fn repair_moves_a_violating_point_into_the_box() {
    let mut rng = Rng::new(2024);
    let mut repaired = 0;
    for k in 0..12 {
        let p = cross_check_problem(&mut rng, k);
        let socp = solve_socp(&p, &first_stage_socp()).unwrap();
        let red = reduce(&p).unwrap();
        // Push the optimum 1e-3·s out of the box along a random direction.
        let z0 = p.null_basis.transpose() * socp.v;
        let d = Vector4::from_fn(|_, _| rng.normal()).normalize();
        let z = z0 + d * (1e-3 * red.scale);
        if max_violation(&p, &(p.null_basis * z)) <= 0.0 {
            continue;
        }
        let fixed = repair(&red, z);
        let v = p.null_basis * fixed;
        assert!(
            max_violation(&p, &v) <= 1e-9,
            "problem {k}: {}",
            max_violation(&p, &v)
        );
        // Minimum-norm style: the correction is of the size of the push.
        assert!((fixed - z).norm() <= 10.0 * 1e-3 * red.scale);
        repaired += 1;
    }
    assert!(
        repaired >= 3,
        "only {repaired} pushed points were infeasible"
    );
}

#[test]
fn infeasible_and_invalid_problems_are_errors() {
    let mut rng = Rng::new(1);
    let (mut lo, mut up) = paper_bounds();
    lo[0] = 400.0;
    lo[4] = 400.0;
    up[1] = 1.0;
    up[5] = 1.0;
    let p = realistic(&mut rng, 5, lo, up);
    // NM has no infeasibility certificate: it must refuse rather than
    // return a v outside the box.
    assert!(matches!(
        solve_nelder_mead(&p, &first_stage_nm()).unwrap_err(),
        OptimizerError::RepairFailed { .. }
    ));

    let (lo, up) = paper_bounds();
    let base = realistic(&mut rng, 4, lo, up);
    let opts = first_stage_nm();
    let mut p = base.clone();
    p.w_samples.clear();
    p.tau_d.clear();
    assert_eq!(
        solve_nelder_mead(&p, &opts).unwrap_err(),
        OptimizerError::EmptyProblem
    );
    let mut p = base.clone();
    p.lower[5] = 501.0;
    assert!(matches!(
        solve_nelder_mead(&p, &opts).unwrap_err(),
        OptimizerError::InvertedBounds { muscle: 5, .. }
    ));
    let mut p = base.clone();
    p.w_samples[0][(1, 1)] = f64::NAN;
    assert!(matches!(
        solve_nelder_mead(&p, &opts).unwrap_err(),
        OptimizerError::NonFinite {
            field: "w_samples",
            index: 3
        }
    ));
    for bad in [
        NelderMeadOptions {
            max_evaluations: 0,
            ..opts
        },
        NelderMeadOptions {
            initial_step: f64::NAN,
            ..opts
        },
        NelderMeadOptions {
            penalty_growth: 0.5,
            ..opts
        },
    ] {
        assert!(matches!(
            solve_nelder_mead(&base, &bad).unwrap_err(),
            OptimizerError::InvalidOption { .. }
        ));
    }
}

#[test]
fn nelder_mead_matches_socp_with_active_stiffness() {
    let mut rng = Rng::new(77);
    let (mut cases, mut k) = (0, 0);
    while cases < 12 {
        assert!(k < 100, "only {cases} usable problems in {k}");
        let Some((p, _, _)) = active_stiffness_problem(&mut rng, k) else {
            k += 1;
            continue;
        };
        k += 1;
        cases += 1;
        let (socp, nm) = assert_close_to_socp(&p, &format!("stiff {k}"));
        let k_min = p.stiffness.as_ref().unwrap().min_eigenvalue;
        let st = p.stiffness.as_ref().unwrap();
        let l =
            super::super::min_eigenvalue_2x2(&super::super::stiffness_matrix(&st.hessians, &nm.v));
        assert!(l >= k_min - 1e-6, "stiff {k}: λ_min {l} < {k_min}");
        assert_eq!(nm.min_eigenvalue, Some(l));
        assert!(nm.stiffness_shortfall <= 1e-6);
        assert!(socp.stiffness_shortfall <= 1e-6);
    }
}

#[test]
fn repair_restores_stiffness_and_bounds() {
    let mut rng = Rng::new(91);
    let (mut repaired, mut k) = (0, 0);
    while repaired < 6 {
        assert!(k < 100, "only {repaired} repairs in {k}");
        let Some((p, _, _)) = active_stiffness_problem(&mut rng, k) else {
            k += 1;
            continue;
        };
        k += 1;
        let socp = solve_socp(&p, &first_stage_socp()).unwrap();
        let red = reduce(&p).unwrap();
        let st = red.stiffness.unwrap();
        // The SOCP optimum sits on the stiffness boundary: a push along
        // −∇λ_min makes it too soft (and maybe out of the box).
        let z0 = p.null_basis.transpose() * socp.v;
        let g = st.lambda_min_gradient(&z0);
        let z = z0 - g.normalize() * (1e-2 * red.scale);
        if st.lambda_min(&z) >= st.k_min {
            continue;
        }
        let fixed = repair(&red, z);
        let v = p.null_basis * fixed;
        assert!(max_violation(&p, &v) <= 1e-9, "{}", max_violation(&p, &v));
        assert!(
            st.lambda_min(&fixed) >= st.k_min,
            "λ_min {} < {}",
            st.lambda_min(&fixed),
            st.k_min
        );
        // The correction is of the size of the push, not a jump across
        // the feasible set.
        assert!((fixed - z).norm() <= 10.0 * 1e-2 * red.scale);
        repaired += 1;
    }
}

#[test]
fn unreachable_stiffness_is_refused() {
    let mut rng = Rng::new(79);
    let (lo, up) = paper_bounds();
    let mut p = realistic(&mut rng, 6, lo, up);
    let hessians = arm_hessians(&mut rng);
    let reach: f64 = hessians.iter().map(|h| 500.0 * h.norm()).sum();
    p.stiffness = Some(super::super::Stiffness {
        hessians,
        min_eigenvalue: 2.0 * reach,
    });
    // No certificate: NM must refuse rather than return a soft v.
    let err = solve_nelder_mead(&p, &first_stage_nm()).unwrap_err();
    assert!(
        matches!(
            err,
            OptimizerError::StiffnessRepairFailed { .. } | OptimizerError::RepairFailed { .. }
        ),
        "{err:?}"
    );
}

/// The least-tension stage has a budget of its own: on the paper's nine
/// presets Nelder–Mead's second stage ends within 3e-4 relative of the SOCP
/// least norm (the SOCP's is certified to 1e-6; Nelder–Mead's worst is
/// 1.9e-4 on Table 3 A, and on Table 3 D, where it needs 44,000
/// evaluations, the first stage's leftover budget stopped it at 2.5e-2),
/// below its first-stage tension and within the cap.
#[test]
fn least_tension_reaches_the_socp_least_norm_on_the_presets() {
    let names = [
        "fig4", "table3-a", "table3-b", "table3-c", "table3-d", "table3-e", "table3-f", "table3-g",
        "table3-h",
    ];
    for name in names {
        let p = preset_problem(&crate::scenarios::get(name).expect("a preset"));
        let nm = solve_nelder_mead(&p, &NelderMeadOptions::default()).unwrap();
        let socp = solve_socp(&p, &SocpOptions::default()).unwrap();
        assert_eq!(nm.least_tension, LeastTensionOutcome::Applied, "{name}");
        let ratio = nm.v.norm() / socp.v.norm() - 1.0;
        assert!(
            ratio <= 3e-4,
            "{name}: ‖v‖ {} vs SOCP {}",
            nm.v.norm(),
            socp.v.norm()
        );
        assert!(nm.v.norm() < nm.first_stage_v.norm(), "{name}");
        let cap = least_tension_cap(nm.first_stage_objective);
        assert!(objective(&p, &nm.v) <= cap, "{name}");
    }
}
