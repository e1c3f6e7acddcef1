//! Trajectory-shaping optimiser of the paper, Eqs. (15)–(21).
//!
//! Given the muscle-to-joint matrices `W(θ_i)` at the samples `x_i` of the
//! desired path (Eq. 23), the desired torques `τ_d,i` there (Eq. 26) and the
//! internal-force projector `N(θd) = I − W(θd)⁺W(θd)` at the target (Eq. 5),
//! find the arbitrary vector `k_e` minimising
//!
//! ```text
//! f(k_e) = Σ_i ‖τ_d,i − W(θ_i) N(θd) k_e‖                     (Eqs. 16–17)
//! subject to  lower ≤ N(θd) k_e ≤ upper                        (Eqs. 18–21)
//! ```
//!
//! Only `v = N(θd) k_e` matters (adding any `W(θd)ᵀ y` to `k_e` leaves `v`,
//! the objective and the constraints unchanged), so both solvers work on
//! `v = B z` with `B` an orthonormal basis of `ker W(θd)` (`N = B Bᵀ`) and
//! `z ∈ R⁴`; the returned `k_e` is the minimum-norm representative, which is
//! `v` itself because `N v = v`.
//!
//! Two solvers:
//! - [`solve_socp`] (default): the problem is a sum of Euclidean norms of affine
//!   maps under linear constraints, i.e. a second-order cone program; an
//!   interior-point method (a dense one specialised to this program, with
//!   Clarabel as the fallback) returns the global optimum together with a
//!   dual certificate, from which a certified duality gap is reported.
//! - [`solve_nelder_mead`]: the paper's own method, an augmented Lagrangian over
//!   the twelve inequalities of Eq. (19) whose inner problems are minimised by
//!   Nelder–Mead.
//!
//! Optional stiffness constraint ([`Stiffness`], not in the paper): the
//! paper's sensor-less convergence needs the goal to be a *stable* minimum of
//! the potential `P(θ) = (q(θ) − q(θd))ᵀ v` (Eqs. 10–14), i.e. its Hessian
//! `H(v) = Σ_j v_j ∇²q_j(θd)` positive definite. The unconstrained optimum of
//! Eq. (17) need not give that (goal E of Table 3 does not), so a caller may
//! add `λ_min(H(v)) ≥ k_min`. `H` is linear in `v` and `λ_min` is concave, so
//! the problem stays convex: for `H = [[a, b], [b, c]]` the constraint is the
//! second-order cone `‖(2b, a − c)‖ ≤ a + c − 2 k_min`.
//!
//! ## Layout
//! This module holds the problem ([`ShapingProblem`], [`Stiffness`]) and
//! Eq. (17) itself; `reduced` validates a problem and maps it to `z`;
//! `socp/` (one file per stage: program assembly, the fast path on the
//! dense interior point of `ipm/`, the Clarabel fallback, clipping, the
//! dual bound, infeasibility diagnosis, the least-tension stage) and
//! `nelder_mead/` (outer loop, simplex, repair) solve it; `drift` adds the
//! optional drift bound; `solution` and `error` are what a solve returns;
//! `triplets` builds Clarabel's matrices, here and for
//! [`tracking`](crate::tracking).

use nalgebra::{Matrix2, Matrix6, SMatrix, Vector2, Vector6};

mod drift;
#[cfg(test)]
mod drift_tests;
mod error;
mod ipm;
#[cfg(test)]
mod least_tension_tests;
mod nelder_mead;
mod reduced;
mod socp;
mod solution;
#[cfg(test)]
pub(crate) mod testkit;
pub(crate) mod triplets;

pub use drift::{DriftBound, certified_ratio, drift_report};
pub use error::OptimizerError;
pub use musculoplan_api::{Backend, LeastTension, LeastTensionSkip};
pub use nelder_mead::{NelderMeadOptions, solve_nelder_mead};
use reduced::{Reduced, ReducedStiffness, check_finite, reduce};
pub use socp::{IPM_MAX_ITER, IPM_TOLERANCE, LEAST_NORM_TOLERANCE, SocpOptions, solve_socp};
pub use solution::{LeastTensionOutcome, Solution, Status};

/// `W(θ) ∈ R^{2×6}`: joint torques per unit muscle tension (Eq. 3).
pub type Matrix2x6 = SMatrix<f64, 2, 6>;
/// Orthonormal basis of `ker W(θd)` (four columns for a 2-DoF, 6-muscle arm).
pub type Matrix6x4 = SMatrix<f64, 6, 4>;
/// `W(θ_i) B`: the map from null-space coordinates `z` to joint torque.
pub(crate) type Matrix2x4 = SMatrix<f64, 2, 4>;

/// Violations up to this size (N) are interior-point round-off and are clipped
/// back into the box after the SOCP solve; larger ones are reported as they are.
pub const CLIP_TOLERANCE: f64 = 1e-9;

/// Relative slack `ε` of the least-tension stage: among tensions whose
/// Eq. (17) value is at most `f*·(1 + ε) + δ` (`f*` = the first-stage
/// optimum, `δ` = [`LEAST_TENSION_ABS`]) both solvers return the one of least
/// norm `‖v‖`.
///
/// Why: the optimum of Eq. (17) is often flat along some internal forces
/// (with goal = start every feasible tension is optimal), and an interior
/// point then stops at an arbitrary, typically large, co-contraction. On a
/// real rig that is wasted actuator effort and wire load for no gain in the
/// fit; giving up 0.1 % of the objective buys the smallest tensions.
pub const LEAST_TENSION_REL: f64 = 1e-3;

/// Absolute slack `δ` (N·m) of the least-tension stage (see
/// [`LEAST_TENSION_REL`]): it keeps the cap meaningful when `f* ≈ 0`
/// (an exact fit, e.g. goal = start), where a relative slack alone would
/// demand a bit-exact optimum.
pub const LEAST_TENSION_ABS: f64 = 1e-6;

/// The cap of the least-tension stage, `f*·(1 + ε) + δ` (N·m).
pub fn least_tension_cap(first_stage_objective: f64) -> f64 {
    first_stage_objective * (1.0 + LEAST_TENSION_REL) + LEAST_TENSION_ABS
}

/// What the least-tension stage's solvers are given as their cap: the cap
/// less `δ/100`, so that their round-off rarely ends outside the advertised
/// one ([`Solution::pulled_into_cap`] moves an answer that does back). Not
/// more: where `f*` is small the least norm falls steeply with the cap
/// (10⁵ N per N·m is seen), so that `δ/2` would cost up to 0.1 % of `‖v‖`.
fn least_tension_aim(cap: f64) -> f64 {
    cap - 0.01 * LEAST_TENSION_ABS
}

/// Bound violation (N) and stiffness shortfall (N·m/rad) a least-tension
/// answer may leave; the same as the slack Nelder–Mead's repaired answers get.
pub const LEAST_TENSION_SLACK: f64 = 1e-6;

/// Entry-wise tolerance for `BᵀB = I` and `N = B Bᵀ` when validating a problem.
pub const BASIS_TOLERANCE: f64 = 1e-8;

/// One shaping problem (Eqs. 16–21): minimise `f(v) = Σ_i ‖τ_d,i − W(θ_i) v‖`
/// over `v = N(θd) k_e`, `lower ≤ v ≤ upper`.
#[derive(Debug, Clone, PartialEq)]
pub struct ShapingProblem {
    /// `W(θ_i)` at each sample `x_i` (Eq. 23).
    pub w_samples: Vec<Matrix2x6>,
    /// `τ_d,i` (Eq. 26), same length as `w_samples`.
    pub tau_d: Vec<Vector2<f64>>,
    /// `N(θd) = I − W(θd)⁺W(θd)` (Eq. 5): symmetric idempotent.
    pub projector: Matrix6<f64>,
    /// Orthonormal basis `B` of `ker W(θd)`: `N = B Bᵀ`.
    pub null_basis: Matrix6x4,
    /// Per-muscle lower bound `v_min` in N (paper: 0, Eq. 21; a rig may need a
    /// pretension).
    pub lower: Vector6<f64>,
    /// Per-muscle upper bound `v_max` in N (Eq. 20).
    pub upper: Vector6<f64>,
    /// Optional stability requirement `λ_min(H(v)) ≥ k_min` at the goal.
    /// `None` is the paper's problem exactly.
    pub stiffness: Option<Stiffness>,
    /// Optional bound on the certified drift of the goal's rest point per
    /// attachment error ([`DriftBound`]; needs `stiffness` with a positive
    /// floor). `None` is the paper's problem.
    pub drift: Option<DriftBound>,
}

/// Minimum stiffness of the goal: `λ_min(Σ_j v_j ∇²q_j(θd)) ≥ min_eigenvalue`.
///
/// `Σ_j v_j ∇²q_j(θd)` is the Hessian of the potential `P(θ)` of Eqs. (10)–(14)
/// at the goal (with constant tensions `v` the muscles act as a conservative
/// field whose stiffness matrix this is); it must be positive definite for
/// the goal to be an asymptotically stable equilibrium.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Stiffness {
    /// `∇²q_j(θd)` [m/rad], one symmetric 2×2 matrix per muscle
    /// (`Arrangement::length_hessians`).
    pub hessians: [Matrix2<f64>; 6],
    /// `k_min` [N·m/rad], at least 0.
    pub min_eigenvalue: f64,
}

/// Relative tolerance on `|H₀₁ − H₁₀|` (to the largest entry of that
/// muscle's Hessian) when validating [`Stiffness::hessians`]; the matrices are
/// symmetrised afterwards.
pub const SYMMETRY_TOLERANCE: f64 = 1e-9;

/// Smallest eigenvalue of the symmetric 2×2 `[[a, b], [b, c]]` in closed form,
/// `(a + c)/2 − √(((a − c)/2)² + b²)` (`hypot` avoids overflow).
pub fn min_eigenvalue_2x2(h: &Matrix2<f64>) -> f64 {
    let (a, b, c) = (h[(0, 0)], 0.5 * (h[(0, 1)] + h[(1, 0)]), h[(1, 1)]);
    0.5 * (a + c) - (0.5 * (a - c)).hypot(b)
}

/// The stiffness matrix `H(v) = Σ_j v_j ∇²q_j(θd)` [N·m/rad] of the goal.
pub fn stiffness_matrix(hessians: &[Matrix2<f64>; 6], v: &Vector6<f64>) -> Matrix2<f64> {
    hessians
        .iter()
        .zip(v.iter())
        .fold(Matrix2::zeros(), |acc, (h, &vj)| acc + h * vj)
}

/// Eq. (17): `f(k_e) = Σ_i ‖τ_d,i − W(θ_i) N(θd) k_e‖` (N·m).
///
/// Pairs `w_samples` with `tau_d` index by index (extra entries of the longer
/// list are ignored; the solvers reject such problems up front).
pub fn objective(problem: &ShapingProblem, k_e: &Vector6<f64>) -> f64 {
    let v = problem.projector * k_e;
    problem
        .w_samples
        .iter()
        .zip(&problem.tau_d)
        .map(|(w, tau)| (tau - w * v).norm())
        .sum()
}

/// Largest positive part of the twelve inequalities `lower − v ≤ 0`,
/// `v − upper ≤ 0` (Eq. 19, generalised), in N.
pub fn max_violation(problem: &ShapingProblem, v: &Vector6<f64>) -> f64 {
    (0..6)
        .map(|j| (problem.lower[j] - v[j]).max(v[j] - problem.upper[j]))
        .fold(0.0, f64::max)
}

/// `λ_min(H(v))` and the shortfall `max(0, k_min − λ_min)` of `v` under the
/// problem's stiffness requirement (`(None, 0)` without one).
pub fn stiffness_report(problem: &ShapingProblem, v: &Vector6<f64>) -> (Option<f64>, f64) {
    match &problem.stiffness {
        None => (None, 0.0),
        Some(st) => {
            let lam = min_eigenvalue_2x2(&stiffness_matrix(&st.hessians, v));
            (Some(lam), (st.min_eigenvalue - lam).max(0.0))
        }
    }
}
