//! The least-tension stage: the tension of least norm among those within
//! [`least_tension_cap`] of the first-stage optimum.

use std::time::Instant;

use clarabel::solver::SolverStatus;
use nalgebra::Vector4;

use super::SocpOptions;
use super::clip::clip;
use super::program::Program;
use crate::optimizer::{ShapingProblem, Solution, Status, least_tension_aim, least_tension_cap};

/// The least-tension stage: among tensions with Eq. (17) at most
/// `f*·(1 + ε) + δ` (plus the bounds and the stiffness cone of the first
/// stage), the one of least `‖v‖ = ‖z‖`, solved by Clarabel as
///
/// ```text
/// min s  s.t.  ‖z‖ ≤ s,  ‖b_i − A_i z‖ ≤ t_i,  Σ t_i ≤ cap,  bounds,  stiffness
/// ```
///
/// over `[z; t; s]`, with the cap moved inwards by `δ/2`. A solved answer,
/// after the round-off clip of the first stage, replaces `first` by the
/// acceptance rule both solvers share ([`Solution::adopt_least_tension`]).
/// Skipped unless the first stage is (almost) optimal.
pub(super) fn least_tension(
    problem: &ShapingProblem,
    program: &Program,
    opts: &SocpOptions,
    mut first: Solution,
    start: Instant,
) -> Solution {
    first.first_stage_objective = first.objective;
    first.first_stage_v = first.v;
    if !opts.least_tension || !matches!(first.status, Status::Optimal | Status::AlmostOptimal) {
        return first;
    }
    let stage = Program {
        cap: Some(least_tension_aim(least_tension_cap(first.objective))),
        ..program.clone()
    };
    if let Ok(solver) = stage.solve(opts)
        && solver.solution.status == SolverStatus::Solved
    {
        let z = Vector4::from_column_slice(&solver.solution.x[..4]);
        if z.iter().all(|x| x.is_finite()) {
            first.adopt_least_tension(problem, clip(program.red, &(program.red.basis * z)));
        }
    }
    first.solve_seconds = start.elapsed().as_secs_f64();
    first
}
