//! The least-tension stage: the tension of least norm among those within
//! [`least_tension_cap`] of the first-stage optimum.

use std::time::Instant;

use clarabel::solver::SolverStatus;
use nalgebra::Vector4;

use super::SocpOptions;
use super::active_set::active_set_least_norm;
use super::clip::clip;
use super::fast_path::dense_least_norm;
use super::program::Program;
use crate::optimizer::{LeastTensionSkip, ShapingProblem, Solution, Status};

/// The least-tension stage: among tensions with Eq. (17) at most
/// `f*·(1 + ε) + δ` (plus the bounds and the stiffness cone of the first
/// stage), the one of least `‖v‖ = ‖z‖`: the program
///
/// ```text
/// min s  s.t.  ‖z‖ ≤ s,  ‖b_i − A_i z‖ ≤ t_i,  Σ t_i ≤ cap,  bounds,  stiffness
/// ```
///
/// over `[z; t; s]`, with the cap moved inwards by `δ/100`: by the active
/// set from the first stage's answer, else the dense interior point, each
/// answer certified, else Clarabel. An answer, after
/// the round-off clip of the first stage, replaces `first` by the
/// acceptance rule both solvers share ([`Solution::adopt_least_tension`]),
/// which checks the bounds, the floor and the cap itself: Clarabel's
/// `AlmostSolved` is taken to it too (this program's optimum is a single
/// point on a flat face of Eq. (17), where Clarabel's last digits of the
/// gap stall; its point is nonetheless feasible and within the cap).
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
    if !opts.least_tension {
        return first;
    }
    if !matches!(first.status, Status::Optimal | Status::AlmostOptimal) {
        first.skip_least_tension(LeastTensionSkip::FirstStageNotOptimal);
        return first;
    }
    let stage = program.least_tension_stage(first.objective);
    let z1 = program.red.basis.transpose() * first.v;
    // The fast path first (from the first stage's optimum); Clarabel's equilibration can stall
    // this program (a thin sliver of Eq. 17 values above f*) short of its
    // cap, and without it, it converges.
    let clarabel = [true, false].into_iter().map(|equilibrate| {
        let solver = stage.solve(opts, equilibrate).ok()?;
        let solved = matches!(
            solver.solution.status,
            SolverStatus::Solved | SolverStatus::AlmostSolved
        );
        let z = Vector4::from_column_slice(&solver.solution.x[..4]);
        (solved && z.iter().all(|x| x.is_finite())).then_some(z)
    });
    let answer = std::iter::once_with(|| active_set_least_norm(&stage, &z1))
        .chain(std::iter::once_with(|| dense_least_norm(&stage, &z1, opts)))
        .chain(clarabel)
        .find_map(|z| z);
    match answer {
        Some(z) => {
            first.adopt_least_tension(problem, clip(program.red, &(program.red.basis * z)));
        }
        None => first.skip_least_tension(LeastTensionSkip::SolverFailed),
    }
    first.solve_seconds = start.elapsed().as_secs_f64();
    first
}
