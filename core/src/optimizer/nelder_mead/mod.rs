//! The paper's solver for Eq. (18): an augmented Lagrangian over the twelve
//! inequalities of Eq. (19), each inner unconstrained problem minimised by
//! Nelder–Mead (Sect. 3 of the paper, ref. [21]).
//!
//! The search runs over `z ∈ R⁴` with `v = B z` instead of `k_e ∈ R⁶`: Eq. (17)
//! and Eq. (19) depend on `k_e` only through `v = N(θd) k_e = B Bᵀ k_e`, so
//! they are flat along the two directions of `range(W(θd)ᵀ)`; dropping those
//! degenerate directions gives the same problem with a non-degenerate simplex.
//! Variables are scaled (`u = z / s`, `s` = largest |bound|) and the objective
//! is normalised by its value at the initial point, so all tolerances below are
//! relative.
//!
//! An optional stiffness requirement `λ_min(H(v)) ≥ k_min` (see
//! [`Stiffness`](super::Stiffness)) enters as a thirteenth inequality
//! `(k_min/s − λ_min(H(B u)))/h ≤ 0` (`h` = largest |entry| of the length
//! Hessians, so it is as well scaled as the bound rows); `λ_min` is concave, so
//! the inequality is convex like the other twelve. An optional drift bound
//! (`super::drift`) is a fourteenth, `(‖diag(g) B u‖/c − λ_min(H(B u)))/h ≤ 0`,
//! convex for the same reason.
//!
//! Here the options, the outer loop of both stages and the rows; `simplex`
//! is the inner minimiser, `repair` the end of a stage (its iterate moved
//! into the feasible set and checked against the repair tolerances).

mod repair;
mod simplex;
#[cfg(test)]
mod tests;

use std::time::Instant;

use nalgebra::Vector4;

use super::{
    LeastTensionOutcome, LeastTensionSkip, OptimizerError, Reduced, ShapingProblem, Solution,
    Status, least_tension_aim, least_tension_cap, reduce,
};
use repair::finish_stage;
use simplex::{Budget, nelder_mead};

/// Number of inequalities: twelve bounds (Eq. 19), the stiffness row and
/// the drift row.
const ROWS: usize = 14;

/// Index of the stiffness row in [`constraints`].
const STIFFNESS_ROW: usize = 12;

/// Index of the drift row in [`constraints`].
const DRIFT_ROW: usize = 13;

/// Settings of [`solve_nelder_mead`]. The defaults keep a 20–50-sample solve at
/// a few milliseconds in a release build (the evaluation cap bounds the worst
/// case: one evaluation costs ~25 flops per sample).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NelderMeadOptions {
    /// Outer augmented-Lagrangian iterations (default 30).
    pub max_outer_iterations: u32,
    /// Hard cap on evaluations of the augmented Lagrangian, summed over all
    /// inner solves of one stage; each of the two stages has its own
    /// (default 40 000; the first stage takes 5,000–14,000 on the paper's
    /// scenarios, the second up to 44,000).
    pub max_evaluations: u32,
    /// Restarts of each inner Nelder–Mead from its best vertex with a fresh
    /// simplex, needed because Eq. (17) is non-smooth where a residual vanishes
    /// and the simplex can collapse on such a kink (default 3).
    pub max_restarts: u32,
    /// Edge of the first simplex relative to the force scale `s` (default 0.1,
    /// i.e. 50 N for `v_max = 500`).
    pub initial_step: f64,
    /// Inner stop: spread of the simplex values of the normalised augmented
    /// Lagrangian (default 1e-12).
    pub f_tol: f64,
    /// Inner stop: simplex diameter (∞-norm) relative to `s` (default 1e-9).
    pub x_tol: f64,
    /// Outer stop: `max_l |max(g_l, −λ_l/ρ)|` (feasibility and complementarity
    /// of Eq. 19) relative to `s` (default 1e-9).
    pub feasibility_tol: f64,
    /// First penalty parameter ρ (default 10).
    pub initial_penalty: f64,
    /// Factor applied to ρ when the constraint measure did not fall by 4×
    /// (default 10).
    pub penalty_growth: f64,
    /// Upper limit of ρ (default 1e10).
    pub max_penalty: f64,
    /// Run the least-tension stage after the first (default `true`), with
    /// a budget of `max_evaluations` of its own.
    pub least_tension: bool,
}

impl Default for NelderMeadOptions {
    fn default() -> Self {
        NelderMeadOptions {
            max_outer_iterations: 30,
            max_evaluations: 40_000,
            max_restarts: 3,
            initial_step: 0.1,
            f_tol: 1e-12,
            x_tol: 1e-9,
            feasibility_tol: 1e-9,
            initial_penalty: 10.0,
            penalty_growth: 10.0,
            max_penalty: 1e10,
            least_tension: true,
        }
    }
}

impl NelderMeadOptions {
    fn validate(&self) -> Result<(), OptimizerError> {
        let counts = [
            ("max_outer_iterations", self.max_outer_iterations),
            ("max_evaluations", self.max_evaluations),
        ];
        for (name, value) in counts {
            if value == 0 {
                return Err(OptimizerError::InvalidOption {
                    name,
                    value: 0.0,
                    reason: "must be at least 1",
                });
            }
        }
        let positives = [
            ("initial_step", self.initial_step),
            ("f_tol", self.f_tol),
            ("x_tol", self.x_tol),
            ("feasibility_tol", self.feasibility_tol),
            ("initial_penalty", self.initial_penalty),
            ("max_penalty", self.max_penalty),
        ];
        for (name, value) in positives {
            if !(value.is_finite() && value > 0.0) {
                return Err(OptimizerError::InvalidOption {
                    name,
                    value,
                    reason: "must be positive and finite",
                });
            }
        }
        if !(self.penalty_growth.is_finite() && self.penalty_growth >= 1.0) {
            return Err(OptimizerError::InvalidOption {
                name: "penalty_growth",
                value: self.penalty_growth,
                reason: "must be finite and at least 1",
            });
        }
        Ok(())
    }
}

/// Eq. (19) generalised, scaled by `1/s`: rows `2j` are `(lower_j − v_j)/s`,
/// rows `2j+1` are `(v_j − upper_j)/s`; row 12 is the stiffness shortfall
/// `(k_min/s − λ_min(H(B u)))/h` (`λ_min` is homogeneous of degree one), or
/// identically 0 without a stiffness requirement; row 13 the drift excess
/// `(‖diag(g) B u‖/c − λ_min(K(B u)))/h`, or 0 without a drift bound.
/// Feasible iff all ≤ 0.
fn constraints(red: &Reduced, u: &Vector4<f64>) -> [f64; ROWS] {
    let v = red.basis * u;
    let mut g = [0.0; ROWS];
    for j in 0..6 {
        g[2 * j] = red.lower[j] / red.scale - v[j];
        g[2 * j + 1] = v[j] - red.upper[j] / red.scale;
    }
    if let Some(st) = &red.stiffness {
        g[STIFFNESS_ROW] = (st.k_min / red.scale - st.lambda_min(u)) / st.scale;
    }
    if let Some(d) = &red.drift {
        g[DRIFT_ROW] = d.excess(u) / (d.max_ratio * d.stiffness.scale);
    }
    g
}

/// Solves Eq. (18) with the paper's method: Powell–Hestenes–Rockafellar
/// augmented Lagrangian
/// `Φ(u; λ, ρ) = F(u) + (1/2ρ) Σ_l [max(0, λ_l + ρ g_l(u))² − λ_l²]`
/// over the twelve inequalities `g_l ≤ 0` of Eq. (19) (with `lower`/`upper`)
/// and, with a [`Stiffness`](super::Stiffness), the thirteenth
/// `k_min − λ_min(H(B z)) ≤ 0` (scaled),
/// multipliers updated `λ_l ← max(0, λ_l + ρ g_l)`, ρ raised when the
/// feasibility/complementarity measure stalls. Each inner problem is minimised
/// by Nelder–Mead with restarts, warm-started from the previous iterate.
///
/// The search variable is `z ∈ R⁴` (`v = B z`) rather than `k_e ∈ R⁶`: it is
/// the same problem minus the two directions of `range(W(θd)ᵀ)` along which
/// Eqs. (17) and (19) are flat.
///
/// Deterministic: the initial point is the projection onto `ker W(θd)` of the
/// box centre, `z₀ = Bᵀ (lower + upper)/2`; the first simplex has edges
/// `initial_step · s` along the axes of `z` (orthonormal directions of v-space).
///
/// The final iterate is repaired into the box (and up to the stiffness) if it
/// violates a bound (minimum norm correction in `z`, so `N v = v` still holds)
/// and the repair is reported in [`Solution::repaired`]; a violation above
/// `REPAIR_TOLERANCE` after repair is [`OptimizerError::RepairFailed`], a
/// stiffness shortfall above `STIFFNESS_REPAIR_TOLERANCE` is
/// [`OptimizerError::StiffnessRepairFailed`] (NM has no infeasibility
/// certificate, so an unreachable `k_min` also ends there), a drift ratio
/// above the bound by more than `DRIFT_REPAIR_TOLERANCE` of it is
/// [`OptimizerError::DriftRepairFailed`]. `iterations` counts outer
/// iterations, `evaluations` objective calls; `gap` is `None` (no certificate).
pub fn solve_nelder_mead(
    problem: &ShapingProblem,
    opts: &NelderMeadOptions,
) -> Result<Solution, OptimizerError> {
    let start = Instant::now();
    opts.validate()?;
    let red = reduce(problem)?;
    red.check_constant_rows()?;
    let s = red.scale;

    let centre = (red.lower + red.upper) * 0.5;
    let u0 = red.basis.transpose() * centre / s;
    let f_init = red.f(&(u0 * s));
    let tau_sum: f64 = red.b.iter().map(|b| b.norm()).sum();
    let f_scale = if f_init.max(tau_sum) > 0.0 {
        f_init.max(tau_sum)
    } else {
        1.0
    };
    let mut budget = Budget {
        used: 0,
        cap: opts.max_evaluations,
    };
    let fit = |x: &Vector4<f64>| red.f(&(x * s)) / f_scale;
    let (u, status, outer) =
        augmented_lagrangian(&red, opts, u0, &fit, None, &mut budget, &mut |_| {});
    let first = finish_stage(problem, &red, u, status, outer, budget.used, start)?;
    Ok(least_tension(problem, &red, opts, first, f_scale, start))
}

/// The least-tension stage of Nelder–Mead: the same augmented Lagrangian
/// with objective `‖u‖²/‖u₁‖²` (`u₁` the first-stage point, where it starts)
/// and a fourteenth inequality `(f(Bz) − cap)/f_scale ≤ 0`, `cap =
/// f*·(1 + ε) + δ` less `δ/100` so the stage ends inside the advertised cap.
/// It has a budget of `max_evaluations` of its own: from the first-stage
/// point the cap row is active at once and the augmented Lagrangian needs
/// more outer iterations than the first stage (44,000 evaluations on
/// Table 3 D, which the 26,600 a shared budget leaves there cut short at
/// ‖v‖ = 232.19 N instead of 226.49 N). The iterate at the end of every
/// outer iteration is offered to the acceptance rule both solvers share
/// ([`Solution::adopt_least_tension`], after repair into the box), and the
/// accepted one of least norm replaces `first`: the cap row is often still
/// violated when the loop stops (by 2e-4 of `f_scale` on Table 3 A, where
/// the penalty stalls), so its last iterate, pulled back into the cap, need
/// not be the smallest tension it passed. The outcome reported is the last
/// iterate's unless an earlier one was applied.
/// `status` stays the first stage's; `iterations` and `evaluations` add both.
fn least_tension(
    problem: &ShapingProblem,
    red: &Reduced,
    opts: &NelderMeadOptions,
    mut first: Solution,
    f_scale: f64,
    start: Instant,
) -> Solution {
    let s = red.scale;
    let cap = least_tension_cap(first.objective);
    let u1 = red.basis.transpose() * first.v / s;
    let norm1 = u1.norm_squared();
    if !opts.least_tension {
        return first;
    }
    if norm1 == 0.0 {
        // No tension at all: nothing is smaller.
        first.least_tension = LeastTensionOutcome::NotNeeded;
        return first;
    }
    if first.status == Status::MaxEvaluations {
        // `f*` is not an optimum, so neither is the cap derived from it.
        first.skip_least_tension(LeastTensionSkip::FirstStageNotOptimal);
        return first;
    }
    let mut budget = Budget {
        used: 0,
        cap: opts.max_evaluations,
    };
    let tension = |x: &Vector4<f64>| x.norm_squared() / norm1;
    let extra = (least_tension_aim(cap), f_scale);
    let mut best: Option<Solution> = None;
    let mut keep = |x: &Vector4<f64>| {
        let mut candidate = first.clone();
        if adopt(problem, red, &mut candidate, *x, start) == LeastTensionOutcome::Applied
            && best
                .as_ref()
                .is_none_or(|b| candidate.v.norm() < b.v.norm())
        {
            best = Some(candidate);
        }
    };
    let (u, _, outer) =
        augmented_lagrangian(red, opts, u1, &tension, Some(extra), &mut budget, &mut keep);
    adopt(problem, red, &mut first, u, start);
    if let Some(b) = best
        && b.v.norm() < first.v.norm()
    {
        first = b;
    }
    first.evaluations += budget.used;
    first.iterations += outer;
    first.solve_seconds = start.elapsed().as_secs_f64();
    first
}

/// Repairs a second-stage iterate `u` and offers it to `first` under the
/// shared acceptance rule ([`Solution::adopt_least_tension`]); an iterate
/// that cannot be repaired into the box is rejected.
fn adopt(
    problem: &ShapingProblem,
    red: &Reduced,
    first: &mut Solution,
    u: Vector4<f64>,
    start: Instant,
) -> LeastTensionOutcome {
    match finish_stage(problem, red, u, first.status, 0, 0, start) {
        Ok(second) => {
            let outcome = first.adopt_least_tension(problem, second.v);
            if outcome == LeastTensionOutcome::Applied {
                first.repaired = second.repaired;
            }
            outcome
        }
        Err(_) => {
            first.skip_least_tension(LeastTensionSkip::Rejected);
            first.least_tension
        }
    }
}

/// The augmented-Lagrangian loop shared by both stages: minimises
/// `objective(u)` (already normalised) subject to the rows of
/// [`constraints`] and, with `extra = Some((cap, f_scale))`, the row
/// `(f(B u s) − cap)/f_scale ≤ 0`. `outer_end` sees the iterate after
/// every outer iteration. Returns the final `u`, the status and the outer
/// iterations.
fn augmented_lagrangian(
    red: &Reduced,
    opts: &NelderMeadOptions,
    mut u: Vector4<f64>,
    objective: &dyn Fn(&Vector4<f64>) -> f64,
    extra: Option<(f64, f64)>,
    budget: &mut Budget,
    outer_end: &mut dyn FnMut(&Vector4<f64>),
) -> (Vector4<f64>, Status, u32) {
    let s = red.scale;
    let rows = |x: &Vector4<f64>| {
        let g = constraints(red, x);
        let mut all = [0.0; ROWS + 1];
        all[..ROWS].copy_from_slice(&g);
        if let Some((cap, f_scale)) = extra {
            all[ROWS] = (red.f(&(x * s)) - cap) / f_scale;
        }
        all
    };
    let mut lambda = [0.0; ROWS + 1];
    let mut rho = opts.initial_penalty;
    let mut prev_measure = f64::INFINITY;
    let mut status = Status::MaxIterations;
    let mut outer = 0;
    while outer < opts.max_outer_iterations {
        if budget.exhausted() {
            status = Status::MaxEvaluations;
            break;
        }
        outer += 1;
        let (lam, r) = (lambda, rho);
        let mut phi = |x: &Vector4<f64>| {
            let g = rows(x);
            let penalty: f64 = g
                .iter()
                .zip(&lam)
                .map(|(&g, &l)| (l + r * g).max(0.0).powi(2) - l * l)
                .sum();
            objective(x) + penalty / (2.0 * r)
        };
        budget.used += 1;
        let mut best = phi(&u);
        let mut converged = false;
        for _ in 0..=opts.max_restarts {
            let before = best;
            let (x, value, ok) = nelder_mead(
                &mut phi,
                u,
                best,
                opts.initial_step,
                opts.f_tol,
                opts.x_tol,
                budget,
            );
            (u, best, converged) = (x, value, ok);
            // A restart that no longer improves means the simplex did not stop
            // on a spurious kink: the inner problem is solved.
            if !ok || before - best <= opts.f_tol {
                break;
            }
        }
        let g = rows(&u);
        let measure = g
            .iter()
            .zip(&lambda)
            .map(|(&g, &l)| g.max(-l / rho).abs())
            .fold(0.0, f64::max);
        for (l, &g) in lambda.iter_mut().zip(&g) {
            *l = (*l + rho * g).max(0.0);
        }
        outer_end(&u);
        if budget.exhausted() {
            status = Status::MaxEvaluations;
            break;
        }
        if converged && measure <= opts.feasibility_tol {
            status = Status::Converged;
            break;
        }
        if measure > 0.25 * prev_measure {
            rho = (rho * opts.penalty_growth).min(opts.max_penalty);
        }
        prev_measure = measure;
    }
    (u, status, outer)
}
