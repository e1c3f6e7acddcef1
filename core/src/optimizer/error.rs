//! Why a shaping problem has no solution: invalid data or options, an
//! infeasible bound, stiffness floor or drift bound, or a solver failure.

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
        /// Accepted relative deviation ([`SYMMETRY_TOLERANCE`](super::SYMMETRY_TOLERANCE)).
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
    /// A [`DriftBound`](super::DriftBound) entry is out of range.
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
