//! The end of either backend: its `z` mapped to `v = B z`, interior-point
//! round-off clipped into the box, Eq. (17) recomputed and the gap
//! certified.

use std::time::Instant;

use nalgebra::{Vector4, Vector6};

use super::program::Program;
use crate::optimizer::{
    Backend, CLIP_TOLERANCE, LeastTensionOutcome, LeastTensionSkip, Reduced, ShapingProblem,
    Solution, Status, drift_report, max_violation, objective, stiffness_report,
};

/// `v` with interior-point round-off (≤ [`CLIP_TOLERANCE`]) clipped into the box.
pub(super) fn clip(red: &Reduced, raw_v: &Vector6<f64>) -> Vector6<f64> {
    let mut v = *raw_v;
    for j in 0..6 {
        let (lo, up) = (red.lower[j], red.upper[j]);
        if v[j] < lo && lo - v[j] <= CLIP_TOLERANCE {
            v[j] = lo;
        } else if v[j] > up && v[j] - up <= CLIP_TOLERANCE {
            v[j] = up;
        }
    }
    v
}

/// The [`Solution`] of a backend's `z` and duals: `v = Bz` with round-off
/// clipped into the box, Eq. (17) recomputed, the certified gap.
#[allow(clippy::too_many_arguments)]
pub(super) fn finish(
    problem: &ShapingProblem,
    program: &Program,
    z: &Vector4<f64>,
    dual: &[f64],
    status: Status,
    iterations: u32,
    backend: Backend,
    start: Instant,
) -> Solution {
    let red = program.red;
    let raw_v = red.basis * z;
    let v = clip(red, &raw_v);
    let f = objective(problem, &v);
    let lb = program.dual_lower_bound(dual);
    let (min_eigenvalue, stiffness_shortfall) = stiffness_report(problem, &v);
    let (drift_ratio, drift_excess) = drift_report(problem, &v);
    Solution {
        v,
        k_e: v,
        objective: f,
        first_stage_objective: f,
        first_stage_v: v,
        // The first stage alone: what it is until the second stage runs.
        least_tension: LeastTensionOutcome::Skipped(LeastTensionSkip::Disabled),
        status,
        iterations,
        evaluations: 0,
        max_violation: max_violation(problem, &v),
        min_eigenvalue,
        stiffness_shortfall,
        drift_ratio,
        drift_excess,
        gap: lb.map(|lb| (f - lb).max(0.0)),
        repaired: v != raw_v,
        backend,
        solve_seconds: start.elapsed().as_secs_f64(),
    }
}
