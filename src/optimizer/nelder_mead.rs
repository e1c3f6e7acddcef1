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

use std::time::Instant;

use nalgebra::{DMatrix, DVector, Vector4, Vector6};

use super::{
    OptimizerError, Reduced, ShapingProblem, Solution, Status, max_violation, objective, reduce,
};

/// A Nelder–Mead result is accepted only if, after repair, no bound is
/// violated by more than this (N).
pub const REPAIR_TOLERANCE: f64 = 1e-6;

/// Settings of [`solve_nelder_mead`]. The defaults keep a 20–50-sample solve at
/// a few milliseconds in a release build (the evaluation cap bounds the worst
/// case: one evaluation costs ~25 flops per sample).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NelderMeadOptions {
    /// Outer augmented-Lagrangian iterations (default 30).
    pub max_outer_iterations: u32,
    /// Hard cap on evaluations of the augmented Lagrangian, summed over all
    /// inner solves (default 20 000).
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
}

impl Default for NelderMeadOptions {
    fn default() -> Self {
        NelderMeadOptions {
            max_outer_iterations: 30,
            max_evaluations: 20_000,
            max_restarts: 3,
            initial_step: 0.1,
            f_tol: 1e-12,
            x_tol: 1e-9,
            feasibility_tol: 1e-9,
            initial_penalty: 10.0,
            penalty_growth: 10.0,
            max_penalty: 1e10,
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
/// rows `2j+1` are `(v_j − upper_j)/s`; feasible iff all ≤ 0.
fn constraints(red: &Reduced, u: &Vector4<f64>) -> [f64; 12] {
    let v = red.basis * u;
    let mut g = [0.0; 12];
    for j in 0..6 {
        g[2 * j] = red.lower[j] / red.scale - v[j];
        g[2 * j + 1] = v[j] - red.upper[j] / red.scale;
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
/// over the twelve inequalities `g_l ≤ 0` of Eq. (19) (with `lower`/`upper`),
/// multipliers updated `λ_l ← max(0, λ_l + ρ g_l)`, ρ raised when the
/// feasibility/complementarity measure stalls. Each inner problem is minimised
/// by Nelder–Mead with restarts, warm-started from the previous iterate.
///
/// Deterministic: the initial point is the projection onto `ker W(θd)` of the
/// box centre, `z₀ = Bᵀ (lower + upper)/2`; the first simplex has edges
/// `initial_step · s` along the axes of `z` (orthonormal directions of v-space).
///
/// The final iterate is repaired into the box if it violates a bound (minimum
/// norm correction in `z`, so `N v = v` still holds) and the repair is
/// reported in [`Solution::repaired`]; a violation above [`REPAIR_TOLERANCE`]
/// after repair is [`OptimizerError::RepairFailed`]. `iterations` counts outer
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
    let mut u = red.basis.transpose() * centre / s;
    let f_init = red.f(&(u * s));
    let tau_sum: f64 = red.b.iter().map(|b| b.norm()).sum();
    let f_scale = if f_init.max(tau_sum) > 0.0 {
        f_init.max(tau_sum)
    } else {
        1.0
    };

    let mut lambda = [0.0; 12];
    let mut rho = opts.initial_penalty;
    let mut prev_measure = f64::INFINITY;
    let mut budget = Budget {
        used: 0,
        cap: opts.max_evaluations,
    };
    let mut status = Status::MaxIterations;
    let mut outer = 0;
    while outer < opts.max_outer_iterations {
        outer += 1;
        let (lam, r) = (lambda, rho);
        let mut phi = |x: &Vector4<f64>| {
            let g = constraints(&red, x);
            let penalty: f64 = g
                .iter()
                .zip(&lam)
                .map(|(&g, &l)| (l + r * g).max(0.0).powi(2) - l * l)
                .sum();
            red.f(&(x * s)) / f_scale + penalty / (2.0 * r)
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
                &mut budget,
            );
            (u, best, converged) = (x, value, ok);
            // A restart that no longer improves means the simplex did not stop
            // on a spurious kink: the inner problem is solved.
            if !ok || before - best <= opts.f_tol {
                break;
            }
        }
        let g = constraints(&red, &u);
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

    let z_raw = u * s;
    let z = repair(&red, z_raw);
    let v: Vector6<f64> = red.basis * z;
    let violation = max_violation(problem, &v);
    if violation > REPAIR_TOLERANCE {
        return Err(OptimizerError::RepairFailed {
            violation,
            tolerance: REPAIR_TOLERANCE,
        });
    }
    Ok(Solution {
        v,
        k_e: v,
        objective: objective(problem, &v),
        status,
        iterations: outer,
        evaluations: budget.used,
        max_violation: violation,
        gap: None,
        repaired: z != z_raw,
        solve_seconds: start.elapsed().as_secs_f64(),
    })
}

/// Moves `z` into the box by minimum-norm corrections in z-space (so `v = B z`
/// stays in `ker W(θd)`): every bound row found violated joins an active set,
/// whose rows are then imposed as equalities at the bound moved inwards by a
/// tiny margin, `Δz = C⁺ r`. The active set only grows, so this ends in at most
/// twelve rounds; an inconsistent set leaves the least-squares compromise and
/// the caller checks the remaining violation.
fn repair(red: &Reduced, mut z: Vector4<f64>) -> Vector4<f64> {
    // Inward margin so round-off in B z cannot leave a 1e-16-sized violation;
    // 1e-10 relative is far below any physically meaningful force.
    let margin = |j: usize| (1e-10 * red.scale).min(0.5 * (red.upper[j] - red.lower[j]));
    let mut active = [false; 12];
    for _ in 0..12 {
        let v = red.basis * z;
        let mut grew = false;
        for j in 0..6 {
            if red.is_constant_row(j) {
                continue;
            }
            if v[j] < red.lower[j] && !active[2 * j] {
                active[2 * j] = true;
                grew = true;
            }
            if v[j] > red.upper[j] && !active[2 * j + 1] {
                active[2 * j + 1] = true;
                grew = true;
            }
        }
        if !grew {
            break;
        }
        let rows: Vec<usize> = (0..12).filter(|&l| active[l]).collect();
        let c = DMatrix::from_fn(rows.len(), 4, |r, k| red.basis[(rows[r] / 2, k)]);
        let r = DVector::from_fn(rows.len(), |r, _| {
            let j = rows[r] / 2;
            let target = if rows[r] % 2 == 0 {
                red.lower[j] + margin(j)
            } else {
                red.upper[j] - margin(j)
            };
            target - v[j]
        });
        let Ok(pinv) = c.pseudo_inverse(1e-12) else {
            break;
        };
        let dz = pinv * r;
        z += Vector4::from_column_slice(dz.as_slice());
    }
    z
}
