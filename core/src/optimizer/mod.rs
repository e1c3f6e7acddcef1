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

use nalgebra::{Matrix2, Matrix6, SMatrix, Vector2, Vector4, Vector6};

mod drift;
#[cfg(test)]
mod drift_tests;
mod ipm;
#[cfg(test)]
mod least_tension_tests;
mod nelder_mead;
mod socp;

pub use drift::{DriftBound, certified_ratio, drift_report};
pub use musculoplan_api::Backend;
pub use nelder_mead::{NelderMeadOptions, solve_nelder_mead};
pub use socp::{IPM_MAX_ITER, IPM_TOLERANCE, SocpOptions, solve_socp};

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
/// less `δ/2`, so that their round-off cannot end just outside the
/// advertised one.
fn least_tension_aim(cap: f64) -> f64 {
    cap - 0.5 * LEAST_TENSION_ABS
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

/// Termination status of a solve, with stable wire strings ([`Status::as_str`]).
#[non_exhaustive]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Status {
    /// SOCP: solved to the requested tolerances (certified global optimum).
    Optimal,
    /// SOCP: solved to Clarabel's reduced-accuracy tolerances.
    AlmostOptimal,
    /// Iteration cap hit (SOCP: interior-point iterations; Nelder–Mead: outer
    /// augmented-Lagrangian iterations) before the tolerances were met.
    MaxIterations,
    /// SOCP: time limit hit before the tolerances were met.
    MaxTime,
    /// Nelder–Mead: augmented Lagrangian met its feasibility/complementarity
    /// tolerance and the inner simplex collapsed. No optimality certificate.
    Converged,
    /// Nelder–Mead: the objective-evaluation cap was hit.
    MaxEvaluations,
}

impl Status {
    /// Wire string: `"optimal"`, `"almost_optimal"`, `"max_iterations"`,
    /// `"max_time"`, `"converged"`, `"max_evaluations"`.
    pub fn as_str(self) -> &'static str {
        match self {
            Status::Optimal => "optimal",
            Status::AlmostOptimal => "almost_optimal",
            Status::MaxIterations => "max_iterations",
            Status::MaxTime => "max_time",
            Status::Converged => "converged",
            Status::MaxEvaluations => "max_evaluations",
        }
    }
}

impl std::fmt::Display for Status {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// Result of a shaping solve.
#[derive(Debug, Clone, PartialEq)]
pub struct Solution {
    /// Optimal internal force `v = N(θd) k_e` (N).
    pub v: Vector6<f64>,
    /// Minimum-norm arbitrary vector giving `v`; equal to `v` since `N v = v`.
    pub k_e: Vector6<f64>,
    /// Eq. (17) recomputed with [`objective`] at `k_e` (N·m): the value of
    /// the returned tension, i.e. after the least-tension stage.
    pub objective: f64,
    /// The first-stage optimum `f*` of Eq. (17) (N·m), before the
    /// least-tension stage; `objective ≤ f*·(1 + ε) + δ`
    /// ([`LEAST_TENSION_REL`], [`LEAST_TENSION_ABS`]).
    pub first_stage_objective: f64,
    /// The first-stage answer (N); equal to `v` unless the least-tension stage
    /// found a feasible tension of smaller norm (`least_tension`).
    pub first_stage_v: Vector6<f64>,
    /// `true` when the least-tension stage replaced the first-stage answer
    /// (it is kept when the second stage fails, is infeasible, or is not
    /// smaller in norm).
    pub least_tension: bool,
    /// How the solve ended.
    pub status: Status,
    /// SOCP: interior-point iterations of the first-stage backend (see
    /// `backend`; the least-tension stage is not counted); Nelder–Mead: outer
    /// augmented-Lagrangian iterations of both stages.
    pub iterations: u32,
    /// Objective evaluations (Nelder–Mead); 0 for the SOCP, which never
    /// evaluates Eq. (17) pointwise.
    pub evaluations: u32,
    /// Largest positive part of the twelve inequalities of Eq. (19)
    /// (generalised to `lower`/`upper`), in N, after any clip or repair.
    pub max_violation: f64,
    /// `λ_min(H(v))` [N·m/rad] at the answer when a [`Stiffness`] was given.
    pub min_eigenvalue: Option<f64>,
    /// `max(0, k_min − λ_min(H(v)))` [N·m/rad]; 0 without a [`Stiffness`].
    /// Kept apart from `max_violation` because the units differ.
    pub stiffness_shortfall: f64,
    /// The certified ratio `ρ(v)` [rad/m] at the answer when a
    /// [`DriftBound`] was given ([`certified_ratio`]).
    pub drift_ratio: Option<f64>,
    /// `max(0, ρ(v) − c)` [rad/m]; 0 without a [`DriftBound`].
    pub drift_excess: f64,
    /// SOCP: certified duality gap `f*₁ − LB` of the *first stage*, where
    /// `f*₁` is `first_stage_objective` and `LB` a lower bound on the optimum
    /// of Eq. (17) built from the solver's dual variables (N·m). The returned
    /// `v` is then within `gap + ε·f* + δ` of the optimum. `None` for
    /// Nelder–Mead.
    pub gap: Option<f64>,
    /// `true` when `v` was moved after the solver returned: an interior-point
    /// round-off clip (≤ [`CLIP_TOLERANCE`]) for the SOCP, a feasibility repair
    /// for Nelder–Mead.
    pub repaired: bool,
    /// Which solver produced the first-stage answer: [`Backend::DenseIpm`]
    /// (the SOCP's specialised interior-point fast path), [`Backend::Clarabel`]
    /// (the SOCP's general fallback) or [`Backend::NelderMead`]. The SOCP's
    /// least-tension stage always runs on Clarabel.
    pub backend: Backend,
    /// Wall-clock time of the solve, both stages (s).
    pub solve_seconds: f64,
}

impl Solution {
    /// Takes `v`, the least-tension stage's answer, in place of this
    /// first-stage answer when it keeps the bounds, the stiffness floor and
    /// the drift bound to [`LEAST_TENSION_SLACK`] (the drift bound
    /// relatively; or no worse than the first stage), stays
    /// within [`least_tension_cap`] of `first_stage_objective` (recomputed
    /// with [`objective`], 1e-9 N·m of round-off) and carries less tension.
    /// The status, certificate, backend and counts stay the first stage's.
    /// Returns whether `v` was taken. Both solvers' second stages end here.
    fn adopt_least_tension(&mut self, problem: &ShapingProblem, v: Vector6<f64>) -> bool {
        let violation = max_violation(problem, &v);
        let (min_eigenvalue, shortfall) = stiffness_report(problem, &v);
        let (drift_ratio, drift_excess) = drift_report(problem, &v);
        let drift_slack = problem
            .drift
            .map_or(0.0, |d| LEAST_TENSION_SLACK * d.max_ratio);
        let f = objective(problem, &v);
        let taken = violation <= LEAST_TENSION_SLACK.max(self.max_violation)
            && shortfall <= LEAST_TENSION_SLACK.max(self.stiffness_shortfall)
            && drift_excess <= drift_slack.max(self.drift_excess)
            && f <= least_tension_cap(self.first_stage_objective) + 1e-9
            && v.norm() < self.v.norm();
        if taken {
            self.v = v;
            self.k_e = v;
            self.objective = f;
            self.max_violation = violation;
            self.min_eigenvalue = min_eigenvalue;
            self.stiffness_shortfall = shortfall;
            self.drift_ratio = drift_ratio;
            self.drift_excess = drift_excess;
            self.least_tension = true;
        }
        taken
    }
}

/// Errors of the shaping optimiser.
#[non_exhaustive]
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum OptimizerError {
    /// No samples to fit.
    #[error("shaping problem has no samples (w_samples and tau_d are empty)")]
    EmptyProblem,
    /// `w_samples` and `tau_d` differ in length.
    #[error("w_samples has {w_samples} entries but tau_d has {tau_d}")]
    LengthMismatch {
        /// Number of `W(θ_i)`.
        w_samples: usize,
        /// Number of `τ_d,i`.
        tau_d: usize,
    },
    /// A NaN or infinity in the problem data.
    #[error("non-finite value in {field} (entry {index})")]
    NonFinite {
        /// Which input.
        field: &'static str,
        /// Flattened entry index.
        index: usize,
    },
    /// `lower > upper` for a muscle.
    #[error("muscle {muscle}: lower bound {lower} N exceeds upper bound {upper} N")]
    InvertedBounds {
        /// 0-based muscle index.
        muscle: usize,
        /// Its lower bound \[N\].
        lower: f64,
        /// Its upper bound \[N\].
        upper: f64,
    },
    /// `BᵀB ≠ I`.
    #[error("null_basis is not orthonormal: max |BᵀB − I| = {deviation:e} > {tolerance:e}")]
    NullBasisNotOrthonormal {
        /// Largest entry of `|BᵀB − I|`.
        deviation: f64,
        /// Accepted deviation.
        tolerance: f64,
    },
    /// `N ≠ BBᵀ`.
    #[error("projector differs from null_basis·null_basisᵀ by {deviation:e} > {tolerance:e}")]
    ProjectorMismatch {
        /// Largest entry of `|N − BBᵀ|`.
        deviation: f64,
        /// Accepted deviation.
        tolerance: f64,
    },
    /// No internal force satisfies the bounds (Eq. 21).
    #[error(
        "infeasible: no internal force v = N(θd) k_e satisfies lower ≤ v ≤ upper \
         (lower = {lower:?} N, upper = {upper:?} N)"
    )]
    Infeasible {
        /// Lower bounds \[N\].
        lower: [f64; 6],
        /// Upper bounds \[N\].
        upper: [f64; 6],
    },
    /// A solver option is out of range.
    #[error("invalid option {name} = {value}: {reason}")]
    InvalidOption {
        /// Option name.
        name: &'static str,
        /// Its value.
        value: f64,
        /// Why it is refused.
        reason: &'static str,
    },
    /// Clarabel refused the problem data.
    #[error("SOCP solver rejected the problem: {reason}")]
    SolverSetup {
        /// Clarabel's message.
        reason: String,
    },
    /// Clarabel stopped without a solution.
    #[error("SOCP solver failed with status {status} after {iterations} iterations")]
    SolverFailed {
        /// Clarabel's status.
        status: &'static str,
        /// Interior-point iterations done.
        iterations: u32,
    },
    /// `min_eigenvalue` of the stiffness requirement is negative.
    #[error("stiffness.min_eigenvalue = {min_eigenvalue} N·m/rad must be ≥ 0")]
    NegativeStiffness {
        /// The value given [N·m/rad].
        min_eigenvalue: f64,
    },
    /// A muscle's length Hessian `∇²q_j(θd)` is not symmetric.
    #[error(
        "stiffness.hessians[{muscle}] is not symmetric: |H01 − H10| = {deviation:e} \
         > {tolerance:e} × its largest entry"
    )]
    AsymmetricHessian {
        /// 0-based muscle index.
        muscle: usize,
        /// `|H₀₁ − H₁₀|` [m/rad].
        deviation: f64,
        /// Accepted relative deviation ([`SYMMETRY_TOLERANCE`]).
        tolerance: f64,
    },
    /// The bounds alone are feasible, but no internal force within them makes
    /// the goal as stiff as asked.
    #[error(
        "stiffness infeasible: no tension within the bounds \
         (lower = {lower:?} N, upper = {upper:?} N) makes the goal that stiff \
         (λ_min(H(v)) ≥ {min_eigenvalue} N·m/rad)"
    )]
    StiffnessInfeasible {
        /// The requested `k_min` [N·m/rad].
        min_eigenvalue: f64,
        /// Lower bounds \[N\].
        lower: [f64; 6],
        /// Upper bounds \[N\].
        upper: [f64; 6],
    },
    /// A [`DriftBound`] entry is out of range.
    #[error("invalid {field} = {value}: {reason}")]
    InvalidDriftBound {
        /// Which entry.
        field: &'static str,
        /// Its value.
        value: f64,
        /// Why it is refused.
        reason: &'static str,
    },
    /// The bounds (and the stiffness floor) are feasible, but no internal
    /// force within them keeps the certified drift under the bound.
    #[error(
        "drift infeasible: no tension within the bounds (lower = {lower:?} N, \
         upper = {upper:?} N) keeps the certified ratio ‖diag(g) v‖ / λ_min(K(v)) \
         ≤ {max_ratio} rad/m"
    )]
    DriftInfeasible {
        /// The bound `c` [rad/m].
        max_ratio: f64,
        /// Lower bounds \[N\].
        lower: [f64; 6],
        /// Upper bounds \[N\].
        upper: [f64; 6],
    },
    /// Nelder–Mead's repaired iterate still exceeds the drift bound.
    #[error(
        "Nelder–Mead iterate still exceeds the drift bound by {excess:e} rad/m \
         (> {tolerance:e} of the bound) after feasibility repair"
    )]
    DriftRepairFailed {
        /// `ρ(v) − c` [rad/m].
        excess: f64,
        /// Accepted excess, relative to `c`.
        tolerance: f64,
    },
    /// Nelder–Mead's repaired iterate still falls short of the stiffness.
    #[error(
        "Nelder–Mead iterate is still {shortfall:e} N·m/rad short of the \
         requested stiffness (> {tolerance:e} N·m/rad) after feasibility repair"
    )]
    StiffnessRepairFailed {
        /// `k_min − λ_min(H(v))` [N·m/rad].
        shortfall: f64,
        /// Accepted shortfall [N·m/rad].
        tolerance: f64,
    },
    /// Nelder–Mead could not bring its iterate inside the bounds.
    #[error(
        "Nelder–Mead iterate still violates the bounds by {violation:e} N \
         (> {tolerance:e} N) after feasibility repair"
    )]
    RepairFailed {
        /// Remaining violation \[N\].
        violation: f64,
        /// Accepted violation \[N\].
        tolerance: f64,
    },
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

/// The stiffness requirement in null-space coordinates: with `v = B z` the
/// entries of `H(Bz) = [[a, b], [b, c]]` are linear, `a = αᵀz`, `b = βᵀz`,
/// `c = γᵀz`.
#[derive(Debug, Clone, Copy)]
pub(crate) struct ReducedStiffness {
    pub alpha: Vector4<f64>,
    pub beta: Vector4<f64>,
    pub gamma: Vector4<f64>,
    /// `k_min` [N·m/rad].
    pub k_min: f64,
    /// Hessian scale [m/rad] for relative tolerances: largest |entry| of any
    /// `∇²q_j`, or 1 if all vanish.
    pub scale: f64,
}

impl ReducedStiffness {
    /// `H(Bz)`.
    pub fn matrix(&self, z: &Vector4<f64>) -> Matrix2<f64> {
        let b = self.beta.dot(z);
        Matrix2::new(self.alpha.dot(z), b, b, self.gamma.dot(z))
    }

    /// `λ_min(H(Bz))`, concave in `z`.
    pub fn lambda_min(&self, z: &Vector4<f64>) -> f64 {
        min_eigenvalue_2x2(&self.matrix(z))
    }

    /// A supergradient of `λ_min(H(Bz))` in `z` (the gradient where the two
    /// eigenvalues differ): `∂λ/∂z = eᵀ (∂H/∂z) e` for the unit eigenvector
    /// `e` of `λ_min`.
    pub fn lambda_min_gradient(&self, z: &Vector4<f64>) -> Vector4<f64> {
        let h = self.matrix(z);
        let (a, b, c) = (h[(0, 0)], h[(0, 1)], h[(1, 1)]);
        // Eigenvector of the smaller eigenvalue at angle φ with
        // tan 2φ = 2b/(a − c), shifted by π/2 to the minimum.
        let phi = 0.5 * (2.0 * b).atan2(a - c) + std::f64::consts::FRAC_PI_2;
        let (s, co) = phi.sin_cos();
        self.alpha * (co * co) + self.beta * (2.0 * s * co) + self.gamma * (s * s)
    }
}

/// Validated problem in null-space coordinates `v = B z`, shared by both solvers.
#[derive(Debug, Clone)]
pub(crate) struct Reduced {
    /// `A_i = W(θ_i) B`.
    pub a: Vec<Matrix2x4>,
    /// `b_i = τ_d,i`.
    pub b: Vec<Vector2<f64>>,
    pub basis: Matrix6x4,
    pub lower: Vector6<f64>,
    pub upper: Vector6<f64>,
    /// Force scale (N) for relative tolerances: largest |bound|, at least 1.
    pub scale: f64,
    pub stiffness: Option<ReducedStiffness>,
    pub drift: Option<drift::ReducedDrift>,
}

impl Reduced {
    /// Eq. (17) in null-space coordinates: `Σ_i ‖b_i − A_i z‖`.
    pub fn f(&self, z: &Vector4<f64>) -> f64 {
        self.a
            .iter()
            .zip(&self.b)
            .map(|(a, b)| (b - a * z).norm())
            .sum()
    }

    /// Bound rows whose basis row is numerically zero: `v_j ≡ 0` on the whole
    /// feasible subspace, so the row is a constant and must hold at 0.
    pub fn is_constant_row(&self, j: usize) -> bool {
        self.basis.row(j).norm() <= 1e-12
    }

    /// Constant rows decide feasibility on their own (`lower_j ≤ 0 ≤ upper_j`).
    pub fn check_constant_rows(&self) -> Result<(), OptimizerError> {
        let bad = (0..6)
            .any(|j| self.is_constant_row(j) && !(self.lower[j] <= 0.0 && 0.0 <= self.upper[j]));
        if bad { Err(self.infeasible()) } else { Ok(()) }
    }

    pub fn infeasible(&self) -> OptimizerError {
        OptimizerError::Infeasible {
            lower: self.lower.into(),
            upper: self.upper.into(),
        }
    }

    /// The error for "box feasible, but not stiff enough".
    pub fn stiffness_infeasible(&self, k_min: f64) -> OptimizerError {
        OptimizerError::StiffnessInfeasible {
            min_eigenvalue: k_min,
            lower: self.lower.into(),
            upper: self.upper.into(),
        }
    }

    /// The error for "box (and stiffness) feasible, but the drift too large".
    pub fn drift_infeasible(&self, max_ratio: f64) -> OptimizerError {
        OptimizerError::DriftInfeasible {
            max_ratio,
            lower: self.lower.into(),
            upper: self.upper.into(),
        }
    }
}

fn check_finite<'a>(
    field: &'static str,
    values: impl IntoIterator<Item = &'a f64>,
) -> Result<(), OptimizerError> {
    match values.into_iter().position(|x| !x.is_finite()) {
        Some(index) => Err(OptimizerError::NonFinite { field, index }),
        None => Ok(()),
    }
}

/// Validates a problem (finiteness first, so no NaN reaches a solver) and
/// reduces it to null-space coordinates.
pub(crate) fn reduce(problem: &ShapingProblem) -> Result<Reduced, OptimizerError> {
    let n = problem.w_samples.len();
    if n != problem.tau_d.len() {
        return Err(OptimizerError::LengthMismatch {
            w_samples: n,
            tau_d: problem.tau_d.len(),
        });
    }
    if n == 0 {
        return Err(OptimizerError::EmptyProblem);
    }
    // Index = flattened position (12 entries per W, 2 per τ) so the caller can
    // locate the offending sample: sample = index / 12 or index / 2.
    check_finite("w_samples", problem.w_samples.iter().flat_map(|w| w.iter()))?;
    check_finite("tau_d", problem.tau_d.iter().flat_map(|t| t.iter()))?;
    check_finite("projector", problem.projector.iter())?;
    check_finite("null_basis", problem.null_basis.iter())?;
    check_finite("lower", problem.lower.iter())?;
    check_finite("upper", problem.upper.iter())?;
    for j in 0..6 {
        if problem.lower[j] > problem.upper[j] {
            return Err(OptimizerError::InvertedBounds {
                muscle: j,
                lower: problem.lower[j],
                upper: problem.upper[j],
            });
        }
    }
    let basis = problem.null_basis;
    let deviation = (basis.transpose() * basis - nalgebra::Matrix4::identity()).amax();
    if deviation > BASIS_TOLERANCE {
        return Err(OptimizerError::NullBasisNotOrthonormal {
            deviation,
            tolerance: BASIS_TOLERANCE,
        });
    }
    let deviation = (basis * basis.transpose() - problem.projector).amax();
    if deviation > BASIS_TOLERANCE {
        return Err(OptimizerError::ProjectorMismatch {
            deviation,
            tolerance: BASIS_TOLERANCE,
        });
    }
    let scale = problem.lower.amax().max(problem.upper.amax()).max(1.0);
    let stiffness = problem
        .stiffness
        .as_ref()
        .map(|st| reduce_stiffness(st, &basis))
        .transpose()?;
    let drift = problem
        .drift
        .as_ref()
        .map(|d| {
            let floor = problem.stiffness.as_ref().zip(stiffness.as_ref());
            drift::reduce_drift(d, floor, &basis, &problem.lower, &problem.upper)
        })
        .transpose()?;
    Ok(Reduced {
        a: problem.w_samples.iter().map(|w| w * basis).collect(),
        b: problem.tau_d.clone(),
        basis,
        lower: problem.lower,
        upper: problem.upper,
        scale,
        stiffness,
        drift,
    })
}

/// Validates a [`Stiffness`] and maps it to `z`: `a(z) = Σ_j (Bz)_j H_j,00`,
/// i.e. `α = Bᵀ [H_j,00]_j`, and likewise for `b`, `c`.
fn reduce_stiffness(st: &Stiffness, basis: &Matrix6x4) -> Result<ReducedStiffness, OptimizerError> {
    // Flattened index 4j + (column-major entry) locates muscle j.
    check_finite(
        "stiffness.hessians",
        st.hessians.iter().flat_map(|h| h.iter()),
    )?;
    check_finite("stiffness.min_eigenvalue", [&st.min_eigenvalue])?;
    if st.min_eigenvalue < 0.0 {
        return Err(OptimizerError::NegativeStiffness {
            min_eigenvalue: st.min_eigenvalue,
        });
    }
    for (muscle, h) in st.hessians.iter().enumerate() {
        let deviation = (h[(0, 1)] - h[(1, 0)]).abs();
        if deviation > SYMMETRY_TOLERANCE * h.amax() {
            return Err(OptimizerError::AsymmetricHessian {
                muscle,
                deviation,
                tolerance: SYMMETRY_TOLERANCE,
            });
        }
    }
    let entry = |k: usize, l: usize| {
        let per_muscle =
            Vector6::from_fn(|j, _| 0.5 * (st.hessians[j][(k, l)] + st.hessians[j][(l, k)]));
        basis.transpose() * per_muscle
    };
    let largest = st.hessians.iter().map(|h| h.amax()).fold(0.0, f64::max);
    Ok(ReducedStiffness {
        alpha: entry(0, 0),
        beta: entry(0, 1),
        gamma: entry(1, 1),
        k_min: st.min_eigenvalue,
        scale: if largest > 0.0 { largest } else { 1.0 },
    })
}

#[cfg(test)]
pub(crate) mod testkit {
    //! Deterministic synthetic problems for the optimiser tests.
    use super::*;
    use nalgebra::Matrix2;
    use nalgebra::SymmetricEigen;

    /// Options of the first stage alone: the optimality tests (certified
    /// gap, weak duality, agreement between solvers) are about the Eq. (17)
    /// optimum, which the least-tension stage leaves by design.
    pub fn first_stage_socp() -> SocpOptions {
        SocpOptions {
            least_tension: false,
            ..SocpOptions::default()
        }
    }

    /// [`first_stage_socp`] for Nelder–Mead.
    pub fn first_stage_nm() -> NelderMeadOptions {
        NelderMeadOptions {
            least_tension: false,
            ..NelderMeadOptions::default()
        }
    }

    /// SplitMix64: tiny, deterministic, good enough for test data.
    pub struct Rng(u64);

    impl Rng {
        pub fn new(seed: u64) -> Self {
            Rng(seed)
        }
        pub fn next_u64(&mut self) -> u64 {
            self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
            let mut z = self.0;
            z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
            z ^ (z >> 31)
        }
        /// Uniform in [lo, hi).
        pub fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
            let u = (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64;
            lo + (hi - lo) * u
        }
        pub fn normal(&mut self) -> f64 {
            // Box–Muller.
            let u1 = self.uniform(f64::MIN_POSITIVE, 1.0);
            let u2 = self.uniform(0.0, 1.0);
            (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
        }
    }

    /// Orthonormal basis of ker W and the projector I − W⁺W, from the
    /// eigen-decomposition of the projector (eigenvalues 1 on the kernel).
    pub fn null_space(w: &Matrix2x6) -> (Matrix6<f64>, Matrix6x4) {
        let pinv = w.pseudo_inverse(1e-12).expect("pseudo-inverse");
        let p = Matrix6::identity() - pinv * w;
        let p = (p + p.transpose()) * 0.5;
        let eig = SymmetricEigen::new(p);
        let mut idx: Vec<usize> = (0..6).collect();
        idx.sort_by(|&a, &b| eig.eigenvalues[b].total_cmp(&eig.eigenvalues[a]));
        let mut basis = Matrix6x4::zeros();
        for (c, &k) in idx.iter().take(4).enumerate() {
            basis.set_column(c, &eig.eigenvectors.column(k));
        }
        (basis * basis.transpose(), basis)
    }

    /// Arm-like W: muscles 1–2 act on the shoulder, 3–4 on the elbow, 5–6 are
    /// biarticular; flexors positive, extensors negative; moment arms in
    /// [0.01, 0.03] m.
    pub fn arm_w(rng: &mut Rng) -> Matrix2x6 {
        let mut w = Matrix2x6::zeros();
        let pattern = [
            [1.0, -1.0, 0.0, 0.0, 1.0, -1.0],
            [0.0, 0.0, 1.0, -1.0, 1.0, -1.0],
        ];
        for r in 0..2 {
            for c in 0..6 {
                w[(r, c)] = pattern[r][c] * rng.uniform(0.01, 0.03);
            }
        }
        w
    }

    /// Realistic problem: W(θ_i) a ±30 % perturbation of W(θd), torques of
    /// 1–10 N·m in random directions, bounds [0, 500] N unless given.
    pub fn realistic(
        rng: &mut Rng,
        n: usize,
        lower: Vector6<f64>,
        upper: Vector6<f64>,
    ) -> ShapingProblem {
        let wd = arm_w(rng);
        let (projector, null_basis) = null_space(&wd);
        let mut w_samples = Vec::with_capacity(n);
        let mut tau_d = Vec::with_capacity(n);
        for _ in 0..n {
            let w = wd.map(|x| x * rng.uniform(0.7, 1.3));
            w_samples.push(w);
            let mag = rng.uniform(1.0, 10.0);
            let ang = rng.uniform(0.0, 2.0 * std::f64::consts::PI);
            tau_d.push(Vector2::new(mag * ang.cos(), mag * ang.sin()));
        }
        ShapingProblem {
            w_samples,
            tau_d,
            projector,
            null_basis,
            lower,
            upper,
            stiffness: None,
            drift: None,
        }
    }

    pub fn paper_bounds() -> (Vector6<f64>, Vector6<f64>) {
        (Vector6::zeros(), Vector6::repeat(500.0))
    }

    /// A strictly positive internal force in ker W(θd): N p for random p,
    /// resampled until it lies inside [margin, 500 − margin].
    pub fn interior_internal_force(rng: &mut Rng, p: &ShapingProblem, margin: f64) -> Vector6<f64> {
        loop {
            let q = Vector6::from_fn(|_, _| rng.uniform(100.0, 400.0));
            let v = p.projector * q;
            if v.iter().all(|&x| x > margin && x < 500.0 - margin) {
                return v;
            }
        }
    }

    /// Length Hessians `∇²q_j` [m/rad] shaped like an arm's: entry (k, l) is
    /// non-zero only if muscle j crosses joints k and l (the pattern of
    /// [`arm_w`]), magnitudes log-uniform in [0.001, 0.05] m/rad, each entry
    /// negative with probability 0.4 so that many unconstrained optima are
    /// unstable.
    pub fn arm_hessians(rng: &mut Rng) -> [Matrix2<f64>; 6] {
        let crosses = [
            [true, false],
            [true, false],
            [false, true],
            [false, true],
            [true, true],
            [true, true],
        ];
        let entry = |rng: &mut Rng| {
            let mag = (rng.uniform(0.001f64.ln(), 0.05f64.ln())).exp();
            if rng.uniform(0.0, 1.0) < 0.4 {
                -mag
            } else {
                mag
            }
        };
        std::array::from_fn(|j| {
            let c = crosses[j];
            let d0 = if c[0] { entry(rng) } else { 0.0 };
            let d1 = if c[1] { entry(rng) } else { 0.0 };
            let o = if c[0] && c[1] { entry(rng) } else { 0.0 };
            Matrix2::new(d0, o, o, d1)
        })
    }

    /// `count` attempts at internal forces inside the box (rejection sampling
    /// of `N q`, `q` uniform in the box); returns the feasible ones.
    pub fn feasible_points(rng: &mut Rng, p: &ShapingProblem, count: usize) -> Vec<Vector6<f64>> {
        (0..count)
            .filter_map(|_| {
                let q = Vector6::from_fn(|j, _| rng.uniform(p.lower[j], p.upper[j]));
                let v = p.projector * q;
                (max_violation(p, &v) <= 0.0).then_some(v)
            })
            .collect()
    }

    /// A problem whose stiffness requirement is *active*: `k_min` halfway
    /// between `max(0, λ_min)` at the unconstrained optimum and the stiffest
    /// of many sampled box-feasible points (so it is attainable). Also returns
    /// the unconstrained solution and the sampled points. `None` when no
    /// sample is stiffer than the unconstrained optimum.
    pub fn active_stiffness_problem(
        rng: &mut Rng,
        k: usize,
    ) -> Option<(ShapingProblem, Solution, Vec<Vector6<f64>>)> {
        let (lo, mut up) = paper_bounds();
        if k % 4 == 3 {
            // Tighter box: bounds and stiffness active together.
            up = Vector6::repeat(300.0);
        }
        let mut p = realistic(rng, 4 + k % 12, lo, up);
        let free = super::solve_socp(&p, &super::SocpOptions::default()).ok()?;
        let hessians = arm_hessians(rng);
        let lam = |v: &Vector6<f64>| min_eigenvalue_2x2(&stiffness_matrix(&hessians, v));
        let points = feasible_points(rng, &p, 4000);
        let best = points.iter().map(lam).fold(f64::NEG_INFINITY, f64::max);
        let floor = lam(&free.v).max(0.0);
        if best.is_nan() || best <= floor + 1e-3 {
            return None;
        }
        p.stiffness = Some(Stiffness {
            hessians,
            min_eigenvalue: floor + 0.5 * (best - floor),
        });
        Some((p, free, points))
    }

    /// Problems whose bounds are active at the optimum in many cases: the
    /// paper's [0, 500] for every third one, otherwise a per-muscle box.
    pub fn cross_check_problem(rng: &mut Rng, k: usize) -> ShapingProblem {
        let (lo, up) = paper_bounds();
        let n = 3 + k % 17;
        let mut p = realistic(rng, n, lo, up);
        if k.is_multiple_of(3) {
            return p;
        }
        // Per-muscle box around a known internal force: never empty, and
        // narrow enough (1–30 N above it in every other problem) that the
        // optimum sits on several faces.
        let vf = interior_internal_force(rng, &p, 1.0);
        let width = if k % 3 == 1 { 30.0 } else { 150.0 };
        for j in 0..6 {
            p.lower[j] = (vf[j] - rng.uniform(0.0, 1.0) * vf[j]).max(0.0);
            p.upper[j] = vf[j] + rng.uniform(1.0, width);
        }
        if k % 3 == 1 {
            // Large torques: the unconstrained fit wants forces beyond the box.
            for t in &mut p.tau_d {
                *t *= 4.0;
            }
        }
        p
    }

    /// The paper's nine presets (docs/model.md §16, `crate::scenarios`), built as
    /// the planner builds them.
    pub fn preset_problem(req: &musculoplan_api::PlanRequest) -> ShapingProblem {
        use crate::arm::{Arm, ElbowBranch};
        use crate::internal_force::NullSpace;
        use crate::muscles::Arrangement;
        use crate::trajectory::DesiredPath;
        use musculoplan_api::Bound;
        let arm = Arm::paper();
        let muscles = Arrangement::paper(arm.links[0].length);
        let branch = ElbowBranch::Positive;
        let goal = Vector2::from(req.goal);
        let theta_d = arm.inverse(&goal, branch).unwrap();
        let ns = NullSpace::at(&muscles.moment_arms(&arm, &theta_d), &theta_d).unwrap();
        let path = DesiredPath::cubic(Vector2::from(req.start), goal, req.arrival_time);
        let samples = path.samples(&arm, branch, req.samples as usize).unwrap();
        let (Bound::Scalar(lo), Bound::Scalar(up)) = (&req.v_min, &req.v_max) else {
            panic!("presets use scalar bounds");
        };
        ShapingProblem {
            w_samples: samples
                .iter()
                .map(|x| muscles.moment_arms(&arm, &x.theta))
                .collect(),
            tau_d: samples.iter().map(|x| x.torque).collect(),
            projector: ns.projector,
            null_basis: ns.basis,
            lower: Vector6::repeat(*lo),
            upper: Vector6::repeat(*up),
            stiffness: req.min_stiffness.map(|k| Stiffness {
                hessians: muscles.length_hessians(&arm, &theta_d),
                min_eigenvalue: k,
            }),
            drift: None,
        }
    }

    /// Goal E of Table 3 on the paper's arm, built as the planner does:
    /// start [−0.2, 0.3], goal [−0.306, 0.194], T = 1.4 s, n = 4, [0, 500] N
    /// (the `table3-e` preset), with the given stiffness floor.
    pub fn goal_e_problem(min_stiffness: Option<f64>) -> ShapingProblem {
        let mut req = crate::scenarios::get("table3-e").expect("table3-e preset");
        req.min_stiffness = min_stiffness;
        preset_problem(&req)
    }
}

#[cfg(test)]
mod tests {
    use super::testkit::*;
    use super::*;
    use nalgebra::Matrix2;

    #[test]
    fn status_wire_strings() {
        assert_eq!(Status::Optimal.as_str(), "optimal");
        assert_eq!(Status::AlmostOptimal.as_str(), "almost_optimal");
        assert_eq!(Status::MaxIterations.as_str(), "max_iterations");
        assert_eq!(Status::MaxTime.to_string(), "max_time");
        assert_eq!(Status::Converged.as_str(), "converged");
        assert_eq!(Status::MaxEvaluations.as_str(), "max_evaluations");
    }

    #[test]
    fn objective_is_invariant_along_range_of_w_transpose() {
        // k_e and k_e + W(θd)ᵀ y give the same v, hence the same Eq. (17).
        let mut rng = Rng::new(7);
        let (lo, up) = paper_bounds();
        let p = realistic(&mut rng, 8, lo, up);
        let k = Vector6::from_fn(|_, _| rng.uniform(0.0, 500.0));
        // W(θd)ᵀ y spans the orthogonal complement of ker W(θd) = range(B).
        let y = Vector6::from_fn(|_, _| rng.uniform(-100.0, 100.0));
        let perp = y - p.projector * y;
        let f0 = objective(&p, &k);
        let f1 = objective(&p, &(k + perp));
        assert!((f0 - f1).abs() <= 1e-9 * f0.max(1.0), "{f0} vs {f1}");
        // And the reduced form agrees with Eq. (17).
        let r = reduce(&p).unwrap();
        let z = p.null_basis.transpose() * k;
        assert!((r.f(&z) - f0).abs() <= 1e-9 * f0.max(1.0));
    }

    #[test]
    fn validation_errors() {
        let mut rng = Rng::new(11);
        let (lo, up) = paper_bounds();
        let base = realistic(&mut rng, 5, lo, up);

        let mut p = base.clone();
        p.w_samples.clear();
        p.tau_d.clear();
        assert_eq!(reduce(&p).unwrap_err(), OptimizerError::EmptyProblem);

        let mut p = base.clone();
        p.tau_d.pop();
        assert!(matches!(
            reduce(&p).unwrap_err(),
            OptimizerError::LengthMismatch {
                w_samples: 5,
                tau_d: 4
            }
        ));

        let mut p = base.clone();
        p.tau_d[2][1] = f64::NAN;
        assert_eq!(
            reduce(&p).unwrap_err(),
            OptimizerError::NonFinite {
                field: "tau_d",
                index: 5
            }
        );

        let mut p = base.clone();
        p.w_samples[1][(0, 3)] = f64::INFINITY;
        assert!(matches!(
            reduce(&p).unwrap_err(),
            OptimizerError::NonFinite {
                field: "w_samples",
                ..
            }
        ));

        let mut p = base.clone();
        p.upper[4] = f64::NAN;
        assert_eq!(
            reduce(&p).unwrap_err(),
            OptimizerError::NonFinite {
                field: "upper",
                index: 4
            }
        );

        let mut p = base.clone();
        p.lower[3] = 600.0;
        let err = reduce(&p).unwrap_err();
        assert_eq!(
            err,
            OptimizerError::InvertedBounds {
                muscle: 3,
                lower: 600.0,
                upper: 500.0
            }
        );
        assert!(err.to_string().contains("muscle 3"));

        let mut p = base.clone();
        p.null_basis[(0, 0)] += 0.1;
        assert!(matches!(
            reduce(&p).unwrap_err(),
            OptimizerError::NullBasisNotOrthonormal { .. }
        ));

        let mut p = base;
        p.projector[(1, 2)] += 1e-3;
        assert!(matches!(
            reduce(&p).unwrap_err(),
            OptimizerError::ProjectorMismatch { .. }
        ));
    }

    #[test]
    fn closed_form_min_eigenvalue_and_gradient() {
        let mut rng = Rng::new(21);
        for _ in 0..200 {
            let (a, b, c) = (rng.normal(), rng.normal(), rng.normal());
            let h = Matrix2::new(a, b, b, c);
            let e = h.symmetric_eigenvalues();
            let reference = e[0].min(e[1]);
            assert!((min_eigenvalue_2x2(&h) - reference).abs() <= 1e-12 * (1.0 + h.norm()));
        }
        // ∇_z λ_min(H(Bz)) against central differences.
        let (lo, up) = paper_bounds();
        let p = realistic(&mut rng, 5, lo, up);
        let hessians = arm_hessians(&mut rng);
        let st = reduce_stiffness(
            &Stiffness {
                hessians,
                min_eigenvalue: 0.0,
            },
            &p.null_basis,
        )
        .unwrap();
        for _ in 0..50 {
            let z = Vector4::from_fn(|_, _| rng.uniform(-300.0, 300.0));
            let g = st.lambda_min_gradient(&z);
            let h = 1e-4;
            for c in 0..4 {
                let mut d = Vector4::zeros();
                d[c] = h;
                let fd = (st.lambda_min(&(z + d)) - st.lambda_min(&(z - d))) / (2.0 * h);
                assert!((fd - g[c]).abs() <= 1e-6, "{fd} vs {}", g[c]);
            }
            // And H(Bz) is Σ_j (Bz)_j ∇²q_j.
            let direct = stiffness_matrix(&hessians, &(p.null_basis * z));
            assert!((direct - st.matrix(&z)).amax() <= 1e-9 * (1.0 + direct.amax()));
        }
    }

    #[test]
    fn stiffness_validation_errors() {
        let mut rng = Rng::new(23);
        let (lo, up) = paper_bounds();
        let mut base = realistic(&mut rng, 5, lo, up);
        base.stiffness = Some(Stiffness {
            hessians: arm_hessians(&mut rng),
            min_eigenvalue: 0.5,
        });
        assert!(reduce(&base).unwrap().stiffness.is_some());
        let edit = |f: &dyn Fn(&mut Stiffness)| {
            let mut p = base.clone();
            f(p.stiffness.as_mut().unwrap());
            reduce(&p).unwrap_err()
        };
        assert_eq!(
            edit(&|s| s.hessians[2][(1, 1)] = f64::NAN),
            OptimizerError::NonFinite {
                field: "stiffness.hessians",
                index: 11
            }
        );
        assert_eq!(
            edit(&|s| s.min_eigenvalue = f64::INFINITY),
            OptimizerError::NonFinite {
                field: "stiffness.min_eigenvalue",
                index: 0
            }
        );
        let err = edit(&|s| s.min_eigenvalue = -0.1);
        assert_eq!(
            err,
            OptimizerError::NegativeStiffness {
                min_eigenvalue: -0.1
            }
        );
        assert!(err.to_string().contains("≥ 0"));
        let err = edit(&|s| s.hessians[4][(0, 1)] += 1e-3);
        assert!(
            matches!(err, OptimizerError::AsymmetricHessian { muscle: 4, .. }),
            "{err:?}"
        );
        // Round-off asymmetry is accepted (and symmetrised).
        let mut p = base.clone();
        let h = &mut p.stiffness.as_mut().unwrap().hessians[4];
        h[(0, 1)] *= 1.0 + 1e-13;
        assert!(reduce(&p).is_ok());
    }
}
