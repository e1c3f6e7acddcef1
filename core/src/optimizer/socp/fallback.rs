//! The general path, taken whenever the fast path declines: Clarabel,
//! which alone decides infeasibility.

use std::time::Instant;

use clarabel::solver::SolverStatus;
use nalgebra::Vector4;

use super::SocpOptions;
use super::clip::finish;
use super::infeasibility::infeasibility;
use super::program::Program;
use crate::optimizer::{Backend, OptimizerError, ShapingProblem, Solution, Status};

/// The general path: Clarabel, which also classifies infeasibility.
pub(in crate::optimizer) fn clarabel(
    problem: &ShapingProblem,
    program: &Program,
    opts: &SocpOptions,
    start: Instant,
) -> Result<Solution, OptimizerError> {
    let red = program.red;
    let solver = program.solve(opts, true)?;
    let sol = &solver.solution;
    let iterations = sol.iterations;
    let status = match sol.status {
        SolverStatus::Solved => Status::Optimal,
        SolverStatus::AlmostSolved => Status::AlmostOptimal,
        SolverStatus::MaxIterations => Status::MaxIterations,
        SolverStatus::MaxTime => Status::MaxTime,
        SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible => {
            return Err(infeasibility(red, opts));
        }
        other => {
            return Err(OptimizerError::SolverFailed {
                status: status_str(other),
                iterations,
            });
        }
    };
    let z = Vector4::from_column_slice(&sol.x[..4]);
    if !z.iter().all(|x| x.is_finite()) {
        return Err(OptimizerError::SolverFailed {
            status: "non_finite_iterate",
            iterations,
        });
    }
    Ok(finish(
        problem,
        program,
        &z,
        &sol.z,
        status,
        iterations,
        Backend::Clarabel,
        start,
    ))
}

fn status_str(status: SolverStatus) -> &'static str {
    match status {
        SolverStatus::Unsolved => "unsolved",
        SolverStatus::Solved => "solved",
        SolverStatus::PrimalInfeasible => "primal_infeasible",
        SolverStatus::DualInfeasible => "dual_infeasible",
        SolverStatus::AlmostSolved => "almost_solved",
        SolverStatus::AlmostPrimalInfeasible => "almost_primal_infeasible",
        SolverStatus::AlmostDualInfeasible => "almost_dual_infeasible",
        SolverStatus::MaxIterations => "max_iterations",
        SolverStatus::MaxTime => "max_time",
        SolverStatus::NumericalError => "numerical_error",
        SolverStatus::InsufficientProgress => "insufficient_progress",
        SolverStatus::CallbackTerminated => "callback_terminated",
    }
}
