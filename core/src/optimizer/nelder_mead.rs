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

use std::time::Instant;

use nalgebra::{DMatrix, DVector, Vector4, Vector6};

use super::{
    Backend, OptimizerError, Reduced, ShapingProblem, Solution, Status, drift_report,
    least_tension_aim, least_tension_cap, max_violation, objective, reduce, stiffness_report,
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
    /// inner solves of both stages (default 40 000; the first stage takes
    /// 5,000–13,000 on the paper's scenarios).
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
    /// Run the least-tension stage after the first (default `true`), on
    /// what is left of `max_evaluations`.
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

/// Evaluation budget shared by all inner solves.
struct Budget {
    used: u32,
    cap: u32,
}

impl Budget {
    fn exhausted(&self) -> bool {
        self.used >= self.cap
    }
}

/// Deterministic Nelder–Mead on R⁴ with the adaptive coefficients of Gao & Han
/// (2012), which for n = 4 are reflection 1, expansion 1.5, contraction 0.625,
/// shrink 0.75 (less prone to premature collapse than 1, 2, ½, ½ beyond n = 2).
/// Returns the best vertex, its value, and whether the simplex converged
/// (as opposed to running out of budget).
fn nelder_mead(
    f: &mut impl FnMut(&Vector4<f64>) -> f64,
    x0: Vector4<f64>,
    f0: f64,
    step: f64,
    f_tol: f64,
    x_tol: f64,
    budget: &mut Budget,
) -> (Vector4<f64>, f64, bool) {
    const N: f64 = 4.0;
    const ALPHA: f64 = 1.0;
    const BETA: f64 = 1.0 + 2.0 / N;
    const GAMMA: f64 = 0.75 - 1.0 / (2.0 * N);
    const DELTA: f64 = 1.0 - 1.0 / N;

    let mut eval = |x: &Vector4<f64>, budget: &mut Budget| {
        // The cap is hard: past it a trial point ranks worst without being
        // evaluated, and the loop below returns the best evaluated vertex.
        if budget.exhausted() {
            return f64::INFINITY;
        }
        budget.used += 1;
        let value = f(x);
        // A non-finite value (overflow far outside the box) ranks worst.
        if value.is_finite() {
            value
        } else {
            f64::INFINITY
        }
    };

    let mut xs = [x0; 5];
    let mut fs = [f0; 5];
    for k in 0..4 {
        if budget.exhausted() {
            return (x0, f0, false);
        }
        xs[k + 1][k] += step;
        fs[k + 1] = eval(&xs[k + 1], budget);
    }
    loop {
        // Order vertices best → worst (insertion sort keeps ties stable, so the
        // run is deterministic).
        for i in 1..5 {
            let mut k = i;
            while k > 0 && fs[k] < fs[k - 1] {
                fs.swap(k, k - 1);
                xs.swap(k, k - 1);
                k -= 1;
            }
        }
        let diameter = (1..5).map(|k| (xs[k] - xs[0]).amax()).fold(0.0, f64::max);
        if diameter <= x_tol || fs[4] - fs[0] <= f_tol {
            return (xs[0], fs[0], true);
        }
        if budget.exhausted() {
            return (xs[0], fs[0], false);
        }
        let centroid = (xs[0] + xs[1] + xs[2] + xs[3]) / N;
        let xr = centroid + (centroid - xs[4]) * ALPHA;
        let fr = eval(&xr, budget);
        if fr < fs[0] {
            let xe = centroid + (xr - centroid) * BETA;
            let fe = eval(&xe, budget);
            if fe < fr {
                (xs[4], fs[4]) = (xe, fe);
            } else {
                (xs[4], fs[4]) = (xr, fr);
            }
            continue;
        }
        if fr < fs[3] {
            (xs[4], fs[4]) = (xr, fr);
            continue;
        }
        // Outside contraction if the reflection beat the worst, inside otherwise.
        let (xc, fc, accept) = if fr < fs[4] {
            let xc = centroid + (xr - centroid) * GAMMA;
            let fc = eval(&xc, budget);
            (xc, fc, fc <= fr)
        } else {
            let xc = centroid + (xs[4] - centroid) * GAMMA;
            let fc = eval(&xc, budget);
            (xc, fc, fc < fs[4])
        };
        if accept {
            (xs[4], fs[4]) = (xc, fc);
            continue;
        }
        for k in 1..5 {
            if budget.exhausted() {
                break;
            }
            xs[k] = xs[0] + (xs[k] - xs[0]) * DELTA;
            fs[k] = eval(&xs[k], budget);
        }
    }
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
    let (u, status, outer) = augmented_lagrangian(&red, opts, u0, &fit, None, &mut budget);
    let first = finish_stage(problem, &red, u, status, outer, budget.used, start)?;
    Ok(least_tension(
        problem,
        &red,
        opts,
        first,
        f_scale,
        &mut budget,
        start,
    ))
}

/// The least-tension stage of Nelder–Mead: the same augmented Lagrangian
/// with objective `‖u‖²/‖u₁‖²` (`u₁` the first-stage point, where it starts)
/// and a fourteenth inequality `(f(Bz) − cap)/f_scale ≤ 0`, `cap =
/// f*·(1 + ε) + δ` less `δ/2` so the stage ends inside the advertised cap.
/// It spends what is left of the first stage's budget, so
/// `max_evaluations` bounds both stages together. A result that repairs
/// into the box replaces `first` by the acceptance rule both solvers share
/// ([`Solution::adopt_least_tension`]).
/// `status` stays the first stage's; `iterations` and `evaluations` add both.
fn least_tension(
    problem: &ShapingProblem,
    red: &Reduced,
    opts: &NelderMeadOptions,
    mut first: Solution,
    f_scale: f64,
    budget: &mut Budget,
    start: Instant,
) -> Solution {
    let s = red.scale;
    let cap = least_tension_cap(first.objective);
    let u1 = red.basis.transpose() * first.v / s;
    let norm1 = u1.norm_squared();
    if !opts.least_tension || norm1 == 0.0 || budget.exhausted() {
        return first;
    }
    let tension = |x: &Vector4<f64>| x.norm_squared() / norm1;
    let extra = (least_tension_aim(cap), f_scale);
    let (u, status, outer) = augmented_lagrangian(red, opts, u1, &tension, Some(extra), budget);
    first.evaluations = budget.used;
    first.iterations += outer;
    // A second stage that cannot be repaired into the box leaves the first.
    if let Ok(second) = finish_stage(problem, red, u, status, outer, 0, start)
        && first.adopt_least_tension(problem, second.v)
    {
        first.repaired = second.repaired;
    }
    first.solve_seconds = start.elapsed().as_secs_f64();
    first
}

/// The augmented-Lagrangian loop shared by both stages: minimises
/// `objective(u)` (already normalised) subject to the rows of
/// [`constraints`] and, with `extra = Some((cap, f_scale))`, the row
/// `(f(B u s) − cap)/f_scale ≤ 0`. Returns the final `u`, the status and the
/// outer iterations.
fn augmented_lagrangian(
    red: &Reduced,
    opts: &NelderMeadOptions,
    mut u: Vector4<f64>,
    objective: &dyn Fn(&Vector4<f64>) -> f64,
    extra: Option<(f64, f64)>,
    budget: &mut Budget,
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

/// Repairs a stage's final `u` into the box (and up to the stiffness) and
/// builds its [`Solution`], or the repair error.
fn finish_stage(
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
        least_tension: false,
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
fn repair(red: &Reduced, mut z: Vector4<f64>) -> Vector4<f64> {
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

#[cfg(test)]
mod tests {
    use super::super::solve_socp;
    use super::super::testkit::*;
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
            let l = super::super::min_eigenvalue_2x2(&super::super::stiffness_matrix(
                &st.hessians,
                &nm.v,
            ));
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
}
