//! The tension of a plan, by its method: the conventional `v = N(θd) k_e`
//! (Eq. 12, with Eq. 28's `k_e` unless one is given) or the shaped optimum
//! of Eq. (17) under Eq. (21) from the chosen solver, each failure mapped to
//! the request field a user can change.

use musculoplan_api::{
    Method, OptimizerReport, PlanRequest, SensitivityBound, Solver, Terminal, TerminalMethod,
};
use nalgebra::Vector6;

use super::tracking;
use super::validate::Setup;
use crate::arm::ElbowBranch;
use crate::equilibrium::CertifiedDrift;
use crate::error::{Error, ErrorCode};
use crate::internal_force::{NullSpace, conventional_k_e};
use crate::optimizer::{self, NelderMeadOptions, OptimizerError, ShapingProblem, SocpOptions};

/// The tension `v` a request's method gives on `problem`, with the
/// optimiser's report: conventional for `"method": "conventional"` and for
/// tracking ending on a conventional or given tension, else shaped.
pub(super) fn tension(
    req: &PlanRequest,
    s: &Setup,
    problem: &ShapingProblem,
) -> Result<(Vector6<f64>, OptimizerReport), Error> {
    match (req.method, tracking::terminal(req)) {
        (Method::Conventional, _) => conventional(req.k_e, "k_e", problem),
        (Method::Tracking, Terminal::Method(TerminalMethod::Conventional)) => {
            conventional(None, "terminal", problem)
        }
        (Method::Tracking, Terminal::KE(k_e)) => conventional(Some(k_e), "terminal", problem),
        _ => shaped(req.solver, problem).map_err(|e| {
            let default_muscles = req.arm.as_ref().is_none_or(|a| a.muscles.is_none());
            if e.code == ErrorCode::Infeasible
                && default_muscles
                && s.model.branch == ElbowBranch::Negative
            {
                // The default arrangement's moment arms are laid out for
                // θ2 > 0; mirrored, the elbow wires cannot make it stiff.
                e.with_hint(
                    "the default muscle arrangement is built for the positive elbow branch \
                     (θ2 > 0); for elbow: negative send your rig's own arm.muscles",
                )
            } else {
                e
            }
        }),
    }
}

/// The bound of `max_sensitivity` in m per mm at this goal: the absolute
/// value, or the relative factor times the certified drift of the
/// conventional tension `N(θd)·50·1` (Eq. 28).
pub(super) fn sensitivity_bound(
    bound: &SensitivityBound,
    certified: &CertifiedDrift,
    null_space: &NullSpace,
) -> Result<f64, Error> {
    match *bound {
        SensitivityBound::Absolute(per_mm) => Ok(per_mm),
        SensitivityBound::Relative(factor) => certified
            .per_mm(&(null_space.projector * conventional_k_e()))
            .map(|reference| factor * reference)
            .ok_or_else(|| {
                Error::field(
                    ErrorCode::Infeasible,
                    "max_sensitivity.relative",
                    "the conventional tension N(θd)·50·1 leaves this goal unstable, so it \
                     gives no reference drift; give max_sensitivity.absolute instead",
                )
            }),
    }
}

/// Slack on the bounds of a conventional `k_e`: the projection `N k_e`
/// carries round-off of order 1e-13 N.
const BOUND_TOLERANCE: f64 = 1e-9;

/// The conventional PTP method: `v = N(θd) k_e` with the given (or Eq. 28's)
/// `k_e`, refused (naming `field`, where the `k_e` came from) if the wires
/// would have to push or exceed their limits.
fn conventional(
    k_e: Option<[f64; 6]>,
    field: &str,
    problem: &ShapingProblem,
) -> Result<(Vector6<f64>, OptimizerReport), Error> {
    let k_e = k_e.map(Vector6::from).unwrap_or_else(conventional_k_e);
    let v = problem.projector * k_e;
    let excess = |j: usize| (problem.lower[j] - v[j]).max(v[j] - problem.upper[j]);
    let worst = (0..6)
        .filter(|&j| excess(j) > BOUND_TOLERANCE)
        .max_by(|&a, &b| excess(a).total_cmp(&excess(b)));
    if let Some(j) = worst {
        return Err(Error::field(
            ErrorCode::Infeasible,
            field,
            format!(
                "gives tension m{} = {:.4} N outside [v_min, v_max] = [{}, {}] N",
                j + 1,
                v[j],
                problem.lower[j],
                problem.upper[j]
            ),
        ));
    }
    let report = OptimizerReport {
        solver: "none".to_string(),
        backend: None,
        objective: optimizer::objective(problem, &k_e),
        first_stage_objective: None,
        status: "given".to_string(),
        least_tension: None,
        least_tension_skipped: None,
        iterations: 0,
        evaluations: 0,
        max_violation: optimizer::max_violation(problem, &v),
        gap: None,
        solve_seconds: 0.0,
    };
    Ok((v, report))
}

/// The proposed method: the `v` minimising Eq. (17) under Eq. (21).
fn shaped(
    solver: Solver,
    problem: &ShapingProblem,
) -> Result<(Vector6<f64>, OptimizerReport), Error> {
    let (name, result) = match solver {
        Solver::Socp => (
            "socp",
            optimizer::solve_socp(problem, &SocpOptions::default()),
        ),
        Solver::NelderMead => (
            "nelder_mead",
            optimizer::solve_nelder_mead(problem, &NelderMeadOptions::default()),
        ),
    };
    let sol = result.map_err(|e| match e {
        // The bound is what keeps the tension from reaching the floor:
        // name it, and say which two knobs there are.
        OptimizerError::StiffnessInfeasible { .. } => Error::field(
            ErrorCode::Infeasible,
            "v_max",
            format!(
                "{e}; raise v_max, or lower min_stiffness (null: no floor, the paper's problem)"
            ),
        ),
        OptimizerError::DriftInfeasible { .. } => Error::field(
            ErrorCode::Infeasible,
            "max_sensitivity",
            format!("{e}; loosen max_sensitivity, or raise v_max"),
        ),
        OptimizerError::Infeasible { .. } => {
            let field = if problem.lower.max() > 0.0 {
                "v_min"
            } else {
                "v_max"
            };
            Error::field(ErrorCode::Infeasible, field, e.to_string())
        }
        other => Error::field(
            ErrorCode::SolverFailed,
            "solver",
            format!("{name}: {other}"),
        ),
    })?;
    let report = OptimizerReport {
        solver: name.to_string(),
        backend: Some(sol.backend),
        objective: sol.objective,
        first_stage_objective: Some(sol.first_stage_objective),
        status: sol.status.as_str().to_string(),
        least_tension: Some(sol.least_tension.stage()),
        least_tension_skipped: sol.least_tension.skip_reason(),
        iterations: sol.iterations,
        evaluations: sol.evaluations,
        max_violation: sol.max_violation,
        gap: sol.gap,
        solve_seconds: sol.solve_seconds,
    };
    Ok((sol.v, report))
}
