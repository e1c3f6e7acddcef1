//! Drift-aware shaping: a convex bound on how far the goal's rest point can
//! move per unit attachment error (docs/model.md §21).
//!
//! On a rig whose attachment points `p` differ from the model's by `δp`, the
//! tension `v` settles at `θd + δθ` with `K(v) δθ = S(v) δp`
//! (`crate::equilibrium::sensitivity`), `K(v) = Σ_j v_j ∇²q_j(θd)` the
//! stiffness of the potential of Eq. (14) and `S(v) = [v_j ∂w_j/∂p_j]`. The
//! end-point drift is `J K⁻¹ S(v) δp`, and
//!
//! ```text
//! ‖J K⁻¹ S(v)‖_F ≤ ‖J‖₂ · ‖K(v)⁻¹‖₂ · ‖S(v)‖_F = ‖J‖₂ · ‖diag(g) v‖ / λ_min(K(v))
//! ```
//!
//! with `g_j = ‖∂w_j/∂p_j‖_F` (the columns of `S` belong to one muscle each,
//! so `‖S‖_F² = Σ_j v_j² g_j²`). The *certified ratio*
//! `ρ(v) = ‖diag(g) v‖ / λ_min(K(v))` [rad/m] is therefore a bound on the
//! drift per unit error, up to the constant `‖J‖₂`, that holds for every
//! direction of `δp`. `ρ(v) ≤ c` is convex: with an auxiliary `κ`, it is the
//! pair of second-order cones
//!
//! ```text
//! ‖diag(g) v‖ ≤ c κ,    K(v) ⪰ κ I   (‖(2b, a − c)‖ ≤ a + c − 2κ for K = [[a, b], [b, c]])
//! ```
//!
//! which the SOCP carries as two more cones and Nelder–Mead as one more
//! inequality, `‖diag(g) v‖ − c λ_min(K(v)) ≤ 0` (convex: a norm minus a
//! positive multiple of a concave function).
//!
//! The bound is homogeneous: `v = 0` meets it with `κ = 0`, yet has no rest
//! point at all. So it is only accepted together with a stiffness floor
//! `λ_min(K(v)) ≥ k_min > 0` (`super::Stiffness`, whose Hessians it shares),
//! and the SOCP also asks `κ ≥ k_min`.

use nalgebra::{Matrix2, SMatrix, Vector4, Vector6};

use super::{
    Matrix6x4, OptimizerError, ReducedStiffness, ShapingProblem, Stiffness, min_eigenvalue_2x2,
    stiffness_matrix,
};

/// A bound `ρ(v) = ‖diag(g) v‖ / λ_min(K(v)) ≤ max_ratio` on the certified
/// drift of the goal's rest point (see the module documentation), with
/// `K(v)` from the problem's [`Stiffness`](super::Stiffness), which must be
/// given with `min_eigenvalue > 0`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DriftBound {
    /// `g_j = ‖∂w_j/∂p_j‖_F` (dimensionless: metres of moment arm per
    /// metre of attachment error), at least 0.
    pub gains: Vector6<f64>,
    /// `c` [rad/m], positive: the largest certified ratio allowed.
    pub max_ratio: f64,
}

/// The certified ratio `ρ(v) = ‖diag(g) v‖ / λ_min(K(v))` [rad/m]; `+∞` when
/// `K(v)` is not positive definite (no stable rest point, no bound).
pub fn certified_ratio(
    hessians: &[Matrix2<f64>; 6],
    gains: &Vector6<f64>,
    v: &Vector6<f64>,
) -> f64 {
    let lambda = min_eigenvalue_2x2(&stiffness_matrix(hessians, v));
    if lambda > 0.0 {
        gains.component_mul(v).norm() / lambda
    } else {
        f64::INFINITY
    }
}

/// The bound in null-space coordinates `v = B z`.
#[derive(Debug, Clone, Copy)]
pub(crate) struct ReducedDrift {
    /// `K(Bz)` as linear maps of `z`, and the floor `k_min > 0` of `κ`.
    pub stiffness: ReducedStiffness,
    /// `diag(g) B`.
    pub gains: Matrix6x4,
    /// `c` [rad/m].
    pub max_ratio: f64,
    /// An upper bound on `κ` over the box: `λ_min(K) ≤ tr K / 2` and
    /// `tr K(v) = Σ_j v_j tr ∇²q_j` is largest at a corner of the box, so
    /// `κ ≤ Σ_j max(lower_j t_j, upper_j t_j) / 2`. It makes the dual bound
    /// of the SOCP finite in the `κ` direction.
    pub kappa_max: f64,
}

impl ReducedDrift {
    /// `‖diag(g) B z‖ − c λ_min(K(Bz))` [N]: ≤ 0 exactly when `ρ(Bz) ≤ c`
    /// (for `z ≠ 0`). Convex in `z`.
    pub fn excess(&self, z: &Vector4<f64>) -> f64 {
        (self.gains * z).norm() - self.max_ratio * self.stiffness.lambda_min(z)
    }

    /// A subgradient of [`ReducedDrift::excess`] in `z`.
    pub fn excess_gradient(&self, z: &Vector4<f64>) -> Vector4<f64> {
        let d = self.gains * z;
        let norm = d.norm();
        let of_norm = if norm > 0.0 {
            self.gains.transpose() * d / norm
        } else {
            Vector4::zeros()
        };
        of_norm - self.stiffness.lambda_min_gradient(z) * self.max_ratio
    }
}

/// `ρ(v)` and the excess `max(0, ρ(v) − c)` [rad/m] of `v` under a problem's
/// drift bound (`(None, 0)` without one, or without the stiffness it needs).
pub fn drift_report(problem: &ShapingProblem, v: &Vector6<f64>) -> (Option<f64>, f64) {
    match (&problem.drift, &problem.stiffness) {
        (Some(d), Some(st)) => {
            let ratio = certified_ratio(&st.hessians, &d.gains, v);
            (Some(ratio), (ratio - d.max_ratio).max(0.0))
        }
        _ => (None, 0.0),
    }
}

/// Validates a [`DriftBound`] against the problem's (reduced) stiffness
/// floor and maps it to `z`.
pub(crate) fn reduce_drift(
    bound: &DriftBound,
    stiffness: Option<(&Stiffness, &ReducedStiffness)>,
    basis: &Matrix6x4,
    lower: &Vector6<f64>,
    upper: &Vector6<f64>,
) -> Result<ReducedDrift, OptimizerError> {
    super::check_finite("drift.gains", bound.gains.iter())?;
    super::check_finite("drift.max_ratio", [&bound.max_ratio])?;
    if let Some(muscle) = bound.gains.iter().position(|&g| g < 0.0) {
        return Err(OptimizerError::InvalidDriftBound {
            field: "drift.gains",
            value: bound.gains[muscle],
            reason: "every gain ‖∂w_j/∂p_j‖_F must be ≥ 0",
        });
    }
    // Finite was checked above, so `<= 0` catches every refused value.
    if bound.max_ratio <= 0.0 {
        return Err(OptimizerError::InvalidDriftBound {
            field: "drift.max_ratio",
            value: bound.max_ratio,
            reason: "must be > 0 (no tension has a zero drift)",
        });
    }
    let (hessians, stiffness) = match stiffness {
        Some((spec, st)) if st.k_min > 0.0 => (spec.hessians, *st),
        _ => {
            return Err(OptimizerError::InvalidDriftBound {
                field: "stiffness.min_eigenvalue",
                value: stiffness.map_or(0.0, |(_, st)| st.k_min),
                reason: "a drift bound needs a stiffness floor > 0: the bound is homogeneous, \
                         and v = 0 meets it with no rest point at all",
            });
        }
    };
    let traces = Vector6::from_fn(|j, _| hessians[j].trace());
    let kappa_max = 0.5
        * (0..6)
            .map(|j| (lower[j] * traces[j]).max(upper[j] * traces[j]))
            .sum::<f64>();
    let gains: SMatrix<f64, 6, 4> = Matrix6x4::from_fn(|r, c| bound.gains[r] * basis[(r, c)]);
    Ok(ReducedDrift {
        stiffness,
        gains,
        max_ratio: bound.max_ratio,
        kappa_max: kappa_max.max(0.0),
    })
}
