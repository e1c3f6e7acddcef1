//! Infeasibility diagnosis: which constraint of an infeasible program is
//! to blame, decided by re-solving without it.

use clarabel::solver::SolverStatus;

use super::SocpOptions;
use super::program::Program;
use crate::optimizer::{OptimizerError, Reduced};

/// Which constraint made the program infeasible, peeled off from the last
/// added: the drift bound ([`OptimizerError::DriftInfeasible`]) when the box
/// and the stiffness cone alone are feasible, else the stiffness cone
/// ([`OptimizerError::StiffnessInfeasible`]) when the box alone is, else the
/// box ([`OptimizerError::Infeasible`]); each decided by re-solving without
/// the constraint. A re-solve that fails numerically counts as infeasible,
/// so the box is the answer of last resort.
pub(super) fn infeasibility(red: &Reduced, opts: &SocpOptions) -> OptimizerError {
    let feasible = |program: Program| {
        program.solve(opts, true).is_ok_and(|solver| {
            matches!(
                solver.solution.status,
                SolverStatus::Solved
                    | SolverStatus::AlmostSolved
                    | SolverStatus::MaxIterations
                    | SolverStatus::MaxTime
            )
        })
    };
    if let Some(d) = &red.drift
        && feasible(Program::new(red, red.stiffness.as_ref(), None))
    {
        return red.drift_infeasible(d.max_ratio);
    }
    match &red.stiffness {
        Some(st) if feasible(Program::new(red, None, None)) => red.stiffness_infeasible(st.k_min),
        _ => red.infeasible(),
    }
}
