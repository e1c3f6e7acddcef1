//! The end of a stage: its iterate repaired into the box (and up to the
//! stiffness floor, and under the drift bound) by minimum-norm corrections
//! in `z`, then accepted only within the repair tolerances.

use std::time::Instant;

use nalgebra::{DMatrix, DVector, Vector4, Vector6};

use super::{DRIFT_ROW, ROWS, STIFFNESS_ROW};
use crate::optimizer::{
    Backend, LeastTensionOutcome, LeastTensionSkip, OptimizerError, Reduced, ShapingProblem,
    Solution, Status, drift_report, max_violation, objective, stiffness_report,
};

/// A Nelder–Mead result is accepted only if, after repair, no bound is
/// violated by more than this (N).
pub const REPAIR_TOLERANCE: f64 = 1e-6;

/// A Nelder–Mead result is accepted only if, after repair, it falls short of
/// the requested stiffness by no more than this (N·m/rad).
pub const STIFFNESS_REPAIR_TOLERANCE: f64 = 1e-6;

/// A Nelder–Mead result is accepted only if, after repair, its certified
/// drift ratio exceeds the bound by no more than this fraction of it.
pub const DRIFT_REPAIR_TOLERANCE: f64 = 1e-6;

/// Repairs a stage's final `u` into the box (and up to the stiffness) and
/// builds its [`Solution`], or the repair error.
pub(super) fn finish_stage(
    problem: &ShapingProblem,
    red: &Reduced,
    u: Vector4<f64>,
    status: Status,
    outer: u32,
    evaluations: u32,
    start: Instant,
) -> Result<Solution, OptimizerError> {
    let s = red.scale;
    let z_raw = u * s;
    let z = repair(red, z_raw);
    let v: Vector6<f64> = red.basis * z;
    let violation = max_violation(problem, &v);
    if violation > REPAIR_TOLERANCE {
        return Err(OptimizerError::RepairFailed {
            violation,
            tolerance: REPAIR_TOLERANCE,
        });
    }
    let (min_eigenvalue, stiffness_shortfall) = stiffness_report(problem, &v);
    if stiffness_shortfall > STIFFNESS_REPAIR_TOLERANCE {
        return Err(OptimizerError::StiffnessRepairFailed {
            shortfall: stiffness_shortfall,
            tolerance: STIFFNESS_REPAIR_TOLERANCE,
        });
    }
    let (drift_ratio, drift_excess) = drift_report(problem, &v);
    if let Some(d) = &problem.drift
        && drift_excess > DRIFT_REPAIR_TOLERANCE * d.max_ratio
    {
        return Err(OptimizerError::DriftRepairFailed {
            excess: drift_excess,
            tolerance: DRIFT_REPAIR_TOLERANCE,
        });
    }
    let f = objective(problem, &v);
    Ok(Solution {
        v,
        k_e: v,
        objective: f,
        first_stage_objective: f,
        first_stage_v: v,
        // The first stage alone: what it is until the second stage runs.
        least_tension: LeastTensionOutcome::Skipped(LeastTensionSkip::Disabled),
        status,
        iterations: outer,
        evaluations,
        max_violation: violation,
        min_eigenvalue,
        stiffness_shortfall,
        drift_ratio,
        drift_excess,
        gap: None,
        repaired: z != z_raw,
        backend: Backend::NelderMead,
        solve_seconds: start.elapsed().as_secs_f64(),
    })
}

/// Rounds of [`repair`]: the twelve linear rows need at most twelve (the
/// active set only grows), the stiffness and drift rows a few Newton steps
/// more.
const REPAIR_ROUNDS: usize = 40;

/// Moves `z` into the box (and up to the stiffness, and under the drift
/// bound) by minimum-norm
/// corrections in z-space (so `v = B z` stays in `ker W(θd)`): every row found
/// violated joins an active set, whose rows are then imposed as equalities at
/// the bound moved inwards by a tiny margin, `Δz = C⁺ r`. The stiffness row is
/// re-linearised every round (`λ_min` is concave, so its tangent overestimates
/// the step's effect and the iteration approaches the target from below,
/// Newton-fast; the inward margin lets it end strictly inside; the drift
/// row, convex, likewise). Stops as soon
/// as nothing is violated; an inconsistent set leaves the least-squares
/// compromise and the caller checks what remains.
pub(super) fn repair(red: &Reduced, mut z: Vector4<f64>) -> Vector4<f64> {
    // Inward margin so round-off in B z cannot leave a 1e-16-sized violation;
    // 1e-10 relative is far below any physically meaningful force.
    let margin = |j: usize| (1e-10 * red.scale).min(0.5 * (red.upper[j] - red.lower[j]));
    // Same relative margin for the stiffness [N·m/rad]: s·h is the natural
    // scale of λ_min(H(v)) over the box.
    let stiff_margin = red.stiffness.map_or(0.0, |st| 1e-10 * red.scale * st.scale);
    let drift_margin = red
        .drift
        .map_or(0.0, |d| 1e-10 * red.scale * d.max_ratio * d.stiffness.scale);
    let mut active = [false; ROWS];
    for _ in 0..REPAIR_ROUNDS {
        let v = red.basis * z;
        let mut violated = false;
        for j in 0..6 {
            if red.is_constant_row(j) {
                continue;
            }
            if v[j] < red.lower[j] {
                active[2 * j] = true;
                violated = true;
            }
            if v[j] > red.upper[j] {
                active[2 * j + 1] = true;
                violated = true;
            }
        }
        if let Some(st) = &red.stiffness
            && st.lambda_min(&z) < st.k_min
        {
            active[STIFFNESS_ROW] = true;
            violated = true;
        }
        if let Some(d) = &red.drift
            && d.excess(&z) > 0.0
        {
            active[DRIFT_ROW] = true;
            violated = true;
        }
        if !violated {
            break;
        }
        let rows: Vec<usize> = (0..ROWS).filter(|&l| active[l]).collect();
        let mut c = DMatrix::zeros(rows.len(), 4);
        let mut r = DVector::zeros(rows.len());
        for (k, &l) in rows.iter().enumerate() {
            if let (STIFFNESS_ROW, Some(st)) = (l, &red.stiffness) {
                c.set_row(k, &st.lambda_min_gradient(&z).transpose());
                r[k] = st.k_min + stiff_margin - st.lambda_min(&z);
                continue;
            }
            if let (DRIFT_ROW, Some(d)) = (l, &red.drift) {
                c.set_row(k, &d.excess_gradient(&z).transpose());
                r[k] = -drift_margin - d.excess(&z);
                continue;
            }
            let j = l / 2;
            c.set_row(k, &red.basis.row(j));
            let target = if l.is_multiple_of(2) {
                red.lower[j] + margin(j)
            } else {
                red.upper[j] - margin(j)
            };
            r[k] = target - v[j];
        }
        let Ok(pinv) = c.pseudo_inverse(1e-12) else {
            break;
        };
        let dz = pinv * r;
        z += Vector4::from_column_slice(dz.as_slice());
    }
    z
}
