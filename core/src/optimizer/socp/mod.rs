//! Second-order cone formulation of Eqs. (17)–(21), solved by the dense
//! interior-point method of the `ipm` module (fast path) or Clarabel (fallback).
//!
//! With `v = B z` (`B` orthonormal basis of `ker W(θd)`), `A_i = W(θ_i) B` and
//! `b_i = τ_d,i`, the epigraph form over `x = [z; t] ∈ R^{4+n}` is
//!
//! ```text
//! min 1ᵀt   s.t.  ‖b_i − A_i z‖ ≤ t_i         (one SOC(3) per sample)
//!                 lower_j ≤ (B z)_j ≤ upper_j  (NonnegativeCone, or ZeroCone
//!                                               when lower_j = upper_j)
//! ```
//!
//! Clarabel's convention is `A x + s = b`, `s ∈ K`; for a sample the cone rows
//! are `s = [t_i; b_i − A_i z]`. An optional stiffness requirement adds
//! `s = [a + c − 2k_min; 2b; a − c] ∈ SOC(3)` with `H(Bz) = [[a, b], [b, c]]`
//! (`λ_min(H) ≥ k_min` ⇔ `√((a − c)² + 4b²) ≤ a + c − 2k_min`). An optional
//! drift bound (`super::drift`) adds a variable `κ` after `t`, the cones
//! `[a + c − 2κ; 2b; a − c] ∈ SOC(3)` and `[c κ; diag(g) B z] ∈ SOC(7)` and
//! the row `κ ≥ k_min`; the dense method then carries `κ` as a fifth free
//! coordinate.
//!
//! One file per stage of a solve: `program` assembles the conic program
//! (both backends' forms), `fast_path` runs the dense interior point,
//! `fallback` Clarabel, `clip` turns either backend's `z` into the
//! [`Solution`] (round-off clipped into the box), `dual_bound` certifies
//! the gap, `infeasibility` names the constraint that made a program
//! infeasible, `least_tension` is the second stage and `active_set` its
//! first try, a primal active-set method from the first stage's answer.

use std::time::Instant;

mod active_set;
mod clip;
mod dual_bound;
mod fallback;
mod fast_path;
mod infeasibility;
mod least_tension;
mod program;
#[cfg(test)]
mod tests;

#[cfg(test)]
pub(super) use active_set::active_set_least_norm;
pub(super) use fallback::clarabel;
pub(super) use fast_path::dense_ipm;
#[cfg(test)]
pub(super) use fast_path::dense_least_norm;
pub use fast_path::{IPM_MAX_ITER, IPM_TOLERANCE, LEAST_NORM_TOLERANCE};
use least_tension::least_tension;
pub(super) use program::Program;

use super::{OptimizerError, ShapingProblem, Solution, reduce};

/// Settings of [`solve_socp`]. Defaults are Clarabel's own tolerances with a
/// bounded iteration count and time limit so a pathological input cannot hang
/// a request.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SocpOptions {
    /// Interior-point iteration cap (default 200; typical solves take 8–20).
    pub max_iter: u32,
    /// Wall-clock limit in seconds (default 1.0).
    pub time_limit_seconds: f64,
    /// Absolute duality-gap tolerance, N·m (default 1e-10: the optimum is flat along some tensions, so a looser stop leaves v up to 0.06 N from the optimum, see docs/python-comparison.md).
    pub tol_gap_abs: f64,
    /// Relative duality-gap tolerance (default 1e-10).
    pub tol_gap_rel: f64,
    /// Primal/dual feasibility tolerance (default 1e-10).
    pub tol_feas: f64,
    /// Run the least-tension stage after the first (default `true`); off,
    /// the answer is the Eq. (17) optimum the interior point stopped at.
    pub least_tension: bool,
}

impl Default for SocpOptions {
    fn default() -> Self {
        SocpOptions {
            max_iter: 200,
            time_limit_seconds: 1.0,
            tol_gap_abs: 1e-10,
            tol_gap_rel: 1e-10,
            tol_feas: 1e-10,
            least_tension: true,
        }
    }
}

impl SocpOptions {
    fn validate(&self) -> Result<(), OptimizerError> {
        if self.max_iter == 0 {
            return Err(OptimizerError::InvalidOption {
                name: "max_iter",
                value: 0.0,
                reason: "must be at least 1",
            });
        }
        // Infinity is a legitimate "no time limit"; NaN and non-positive are not.
        if self.time_limit_seconds.is_nan() || self.time_limit_seconds <= 0.0 {
            return Err(OptimizerError::InvalidOption {
                name: "time_limit_seconds",
                value: self.time_limit_seconds,
                reason: "must be positive",
            });
        }
        for (name, value) in [
            ("tol_gap_abs", self.tol_gap_abs),
            ("tol_gap_rel", self.tol_gap_rel),
            ("tol_feas", self.tol_feas),
        ] {
            if !(value.is_finite() && value > 0.0) {
                return Err(OptimizerError::InvalidOption {
                    name,
                    value,
                    reason: "must be positive and finite",
                });
            }
        }
        Ok(())
    }
}

/// Solves Eqs. (17)–(21) as a second-order cone program (the default solver).
///
/// Returns the global optimum `v` (and `k_e = v`), the objective recomputed by
/// [`objective`](super::objective), the backend's iteration count and a certified duality gap
/// (see [`Solution::gap`]). Bound violations up to [`CLIP_TOLERANCE`](super::CLIP_TOLERANCE) left by
/// the interior-point method are clipped back into the box; larger ones are
/// left and reported in `max_violation`.
///
/// Two backends ([`Solution::backend`]): a dense interior-point method
/// specialised to this program ([`Backend::DenseIpm`](super::Backend::DenseIpm), O(n) per iteration) is tried
/// first; its answer is used only if it converged to
/// [`IPM_TOLERANCE`] (or the options, if tighter), lies in the box and its
/// certified gap is at most `tol_gap_abs + tol_gap_rel·f`. Otherwise — and
/// always when some muscle has `lower = upper` — Clarabel solves the program
/// ([`Backend::Clarabel`](super::Backend::Clarabel)) and alone decides infeasibility.
///
/// With a [`Stiffness`](super::Stiffness) the program gets one more cone,
/// `[a + c − 2k_min; 2b; a − c] ∈ SOC(3)` for `H(Bz) = [[a, b], [b, c]]`, i.e.
/// `λ_min(H(v)) ≥ k_min`, and the gap certifies the optimum of that problem.
///
/// Errors: invalid input (see [`OptimizerError`]), [`OptimizerError::Infeasible`]
/// when no `v ∈ ker W(θd)` fits the bounds, [`OptimizerError::StiffnessInfeasible`]
/// when some do but none is stiff enough (decided by a second solve without
/// the stiffness cone), [`OptimizerError::SolverFailed`] for numerical
/// failures. Iteration and time caps return `Ok` with
/// [`Status::MaxIterations`](super::Status::MaxIterations) / [`Status::MaxTime`](super::Status::MaxTime) and the last iterate.
pub fn solve_socp(
    problem: &ShapingProblem,
    opts: &SocpOptions,
) -> Result<Solution, OptimizerError> {
    let start = Instant::now();
    opts.validate()?;
    let red = reduce(problem)?;
    red.check_constant_rows()?;

    let program = Program::new(&red, red.stiffness.as_ref(), red.drift.as_ref());
    let first = match dense_ipm(problem, &program, opts, start) {
        Some(sol) => sol,
        None => clarabel(problem, &program, opts, start)?,
    };
    Ok(least_tension(problem, &program, opts, first, start))
}
