//! Drift-aware shaping (`max_sensitivity`, docs/model.md §21) on the
//! paper's nine scenarios: both solvers keep the bound, the bound costs
//! Eq. (17) objective and never gains it, the certified drift really bounds
//! the linearised drift, and bad bounds are refused naming the field.

use musculoplan_api::{Method, PlanRequest, PlanResponse, SensitivityBound, Simulate, Solver};
use musculoplan_core::error::ErrorCode;
use musculoplan_core::planner;
use musculoplan_core::scenarios;

fn request(base: &PlanRequest, solver: Solver, bound: Option<SensitivityBound>) -> PlanRequest {
    PlanRequest {
        solver,
        max_sensitivity: bound,
        simulate: Some(Simulate::Enabled(false)),
        ..base.clone()
    }
}

fn plan(req: &PlanRequest) -> PlanResponse {
    planner::plan(req).unwrap_or_else(|e| panic!("{e}"))
}

/// `(drift_per_mm, certified_per_mm)` of a plan.
fn drift(p: &PlanResponse) -> (f64, f64) {
    (
        p.sensitivity.drift_per_mm.unwrap(),
        p.sensitivity.certified_per_mm.unwrap(),
    )
}

#[test]
fn the_bound_holds_costs_objective_and_both_solvers_agree() {
    for (name, base) in scenarios::all() {
        let conventional = plan(&PlanRequest {
            method: Method::Conventional,
            ..request(&base, Solver::Socp, None)
        });
        let reference = drift(&conventional).1;
        for factor in [1.0, 1.2, 2.0] {
            let mut first_stage = Vec::new();
            for solver in [Solver::Socp, Solver::NelderMead] {
                let free = plan(&request(&base, solver, None));
                let bound = plan(&request(
                    &base,
                    solver,
                    Some(SensitivityBound::Relative(factor)),
                ));
                let label = format!("{name} {solver:?} ×{factor}");
                let limit = bound.sensitivity.bound_per_mm.unwrap();
                assert!(
                    (limit - factor * reference).abs() <= 1e-12 * limit,
                    "{label}: {limit} vs {factor} × {reference}"
                );
                let (linear, certified) = drift(&bound);
                // Certified to the solvers' acceptance slack (1e-6 of it).
                assert!(
                    certified <= limit * (1.0 + 1e-6),
                    "{label}: {certified} > {limit}"
                );
                assert!(linear <= certified, "{label}: {linear} > {certified}");
                // The unconstrained plan carries the certificate too.
                let (free_linear, free_certified) = drift(&free);
                assert!(free_linear <= free_certified, "{label}");
                assert!(free.sensitivity.bound_per_mm.is_none());
                // A bound never improves the first-stage optimum of Eq. (17).
                let (f_free, f_bound) = (
                    free.optimizer.first_stage_objective.unwrap(),
                    bound.optimizer.first_stage_objective.unwrap(),
                );
                assert!(
                    f_bound >= f_free - 1e-6 * (1.0 + f_free),
                    "{label}: {f_bound} < {f_free}"
                );
                assert!(bound.stability.stable, "{label}");
                first_stage.push(f_bound);
            }
            // Nelder–Mead finds the SOCP's constrained optimum to 0.1 %.
            let (socp, nm) = (first_stage[0], first_stage[1]);
            assert!(
                (nm - socp) / socp.max(1.0) <= 1e-3 && nm >= socp - 1e-6 * (1.0 + socp),
                "{name} ×{factor}: NM {nm} vs SOCP {socp}"
            );
        }
    }
}

/// The independent prototype's yardstick at Table 3 G and C (bound 1.2×
/// the conventional tension's certified drift): the linearised drift
/// falls from 68 to about 42 mm per mm at G and from 103 to about 71 at C.
#[test]
fn the_bound_cuts_the_drift_where_the_prototype_did() {
    for (name, free_mm, bound_mm) in [("table3-g", 68.0, 41.5), ("table3-c", 103.1, 70.8)] {
        let base = scenarios::get(name).unwrap();
        let free = drift(&plan(&request(&base, Solver::Socp, None))).0 * 1e3;
        let bound = plan(&request(
            &base,
            Solver::Socp,
            Some(SensitivityBound::Relative(1.2)),
        ));
        let bound = drift(&bound).0 * 1e3;
        assert!((free - free_mm).abs() < 0.5, "{name}: free {free} mm/mm");
        assert!(
            (bound - bound_mm).abs() < 0.5,
            "{name}: bound {bound} mm/mm"
        );
    }
}

#[test]
fn bad_bounds_are_refused_naming_the_field() {
    let base = scenarios::get("table3-g").unwrap();
    let with = |bound: SensitivityBound| request(&base, Solver::Socp, Some(bound));
    let refused = |req: &PlanRequest, code: ErrorCode, field: &str| {
        let e = planner::plan(req).unwrap_err();
        assert_eq!((e.code, e.field.as_deref()), (code, Some(field)), "{e}");
        e.message
    };
    for x in [0.0, -0.01, 2.0, f64::NAN, f64::INFINITY] {
        refused(
            &with(SensitivityBound::Absolute(x)),
            if x.is_finite() {
                ErrorCode::OutOfRange
            } else {
                ErrorCode::NotFinite
            },
            "max_sensitivity.absolute",
        );
    }
    refused(
        &with(SensitivityBound::Relative(1e4)),
        ErrorCode::OutOfRange,
        "max_sensitivity.relative",
    );
    let message = refused(
        &PlanRequest {
            method: Method::Conventional,
            ..with(SensitivityBound::Relative(1.2))
        },
        ErrorCode::InvalidRequest,
        "max_sensitivity",
    );
    assert!(message.contains("shaped"), "{message}");
    for min_stiffness in [None, Some(0.0)] {
        refused(
            &PlanRequest {
                min_stiffness,
                ..with(SensitivityBound::Relative(1.2))
            },
            ErrorCode::InvalidRequest,
            "max_sensitivity",
        );
    }
    // 1 µm per mm: no tension within 500 N is that robust here.
    let message = refused(
        &with(SensitivityBound::Absolute(1e-6)),
        ErrorCode::Infeasible,
        "max_sensitivity",
    );
    assert!(message.contains("loosen max_sensitivity"), "{message}");
}
