//! Where a constant tension really settles (docs/model.md §19).
//!
//! A tension `v` planned on a model makes the model's goal an equilibrium,
//! `W(θd) v = 0` (Eq. 12). On a rig whose attachment points differ from the
//! model's, the same `v` settles where the *rig's* torque `W_plant(θ) v`
//! vanishes: [`rest_point`] finds that pose by Newton's method, and
//! [`sensitivity`] gives its linearised drift per unit attachment error.

use nalgebra::{Matrix2, SMatrix, Vector2, Vector6};

use crate::arm::Arm;
pub use crate::muscles::ATTACHMENT_COORDINATES;
use crate::muscles::Arrangement;
use crate::optimizer::{DriftBound, certified_ratio};

/// Most Newton iterations of [`rest_point`].
pub const MAX_ITERATIONS: usize = 100;

/// `K(θ) = Σ_j v_j ∇²q_j(θ)`, the stiffness of the potential of `v`
/// (Eq. 14; docs/model.md §8) [N m/rad]: `∂(W(θ) v)/∂θ = −K(θ)`. The sum
/// runs in muscle order, as `PotentialField::stability` adds it.
pub fn stiffness(
    arm: &Arm,
    muscles: &Arrangement,
    theta: &Vector2<f64>,
    v: &Vector6<f64>,
) -> Matrix2<f64> {
    muscles
        .length_hessians(arm, theta)
        .iter()
        .zip(v.iter())
        .fold(Matrix2::zeros(), |acc, (h, &vj)| acc + h * vj)
}

/// The smaller eigenvalue of a symmetric 2×2 matrix.
pub fn least_eigenvalue(k: &Matrix2<f64>) -> f64 {
    let e = k.symmetric_eigenvalues();
    e[0].min(e[1])
}

/// Both eigenvalues of a symmetric 2×2 matrix positive.
fn positive_definite(k: &Matrix2<f64>) -> bool {
    least_eigenvalue(k) > 0.0
}

/// A rest point `θ*` of a constant tension: `W(θ*) v = 0`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RestPoint {
    /// `θ*` \[rad\].
    pub theta: Vector2<f64>,
    /// Its end point, forward kinematics of `θ*` \[m\].
    pub point: Vector2<f64>,
    /// `K(θ*)` [N m/rad].
    pub stiffness: Matrix2<f64>,
    /// Whether `K(θ*)` is positive definite (a strict minimum of the
    /// potential, hence where the damped arm comes to rest).
    pub stable: bool,
    /// Newton iterations taken.
    pub iterations: usize,
    /// `‖W(θ*) v‖` at the answer [N m].
    pub residual: f64,
}

/// Why [`rest_point`] found no rest point.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RestPointError {
    /// `K(θ)` cannot be inverted at an iterate.
    #[error("the stiffness K(θ) is singular at θ = [{0:.6}, {1:.6}]")]
    Singular(f64, f64),
    /// No step along the Newton direction reduces `‖W(θ) v‖`.
    #[error("no Newton step reduces the torque ‖W(θ) v‖ = {0:.3e} N m")]
    NoDecrease(f64),
    /// The iteration limit was reached.
    #[error("no rest point within {MAX_ITERATIONS} Newton iterations (‖W(θ) v‖ = {0:.3e} N m)")]
    MaxIterations(f64),
    /// An iterate or residual is not finite.
    #[error("Newton's method left the finite numbers")]
    NotFinite,
}

/// The rest point of tension `v` on the arm `arm` + `muscles`, by Newton's
/// method on `F(θ) = W(θ) v = 0` from `start` (the goal the plan was made
/// for), with `∂F/∂θ = −K(θ)` ([`stiffness`]): the step is `δ = K⁻¹ F`,
/// halved until `‖F‖` falls by the Armijo fraction `1 − 1e-4·α` (the Newton
/// direction always descends on `‖F‖²`). Converged when
/// `‖F‖ ≤ 1e-12·(1 + ‖v‖)` or the accepted step is below 1e-14 rad; at most
/// [`MAX_ITERATIONS`]. The answer may be a saddle (`stable = false`):
/// Newton finds stationary points, not minima.
pub fn rest_point(
    arm: &Arm,
    muscles: &Arrangement,
    v: &Vector6<f64>,
    start: &Vector2<f64>,
) -> Result<RestPoint, RestPointError> {
    let torque = |th: &Vector2<f64>| muscles.moment_arms(arm, th) * v;
    let tolerance = 1e-12 * (1.0 + v.norm());
    let mut theta = *start;
    let mut f = torque(&theta);
    let mut iterations = 0;
    let done = |theta: Vector2<f64>, f: Vector2<f64>, iterations| {
        let k = stiffness(arm, muscles, &theta, v);
        Ok(RestPoint {
            theta,
            point: arm.forward(&theta),
            stiffness: k,
            stable: positive_definite(&k),
            iterations,
            residual: f.norm(),
        })
    };
    loop {
        if !(theta.iter().all(|x| x.is_finite()) && f.iter().all(|x| x.is_finite())) {
            return Err(RestPointError::NotFinite);
        }
        if f.norm() <= tolerance {
            return done(theta, f, iterations);
        }
        if iterations == MAX_ITERATIONS {
            return Err(RestPointError::MaxIterations(f.norm()));
        }
        iterations += 1;
        let k = stiffness(arm, muscles, &theta, v);
        let step = k
            .try_inverse()
            .map(|inv| inv * f)
            .filter(|s| s.iter().all(|x| x.is_finite()))
            .ok_or(RestPointError::Singular(theta[0], theta[1]))?;
        let mut alpha = 1.0;
        loop {
            let candidate = theta + step * alpha;
            let fc = torque(&candidate);
            if fc.norm() < (1.0 - 1e-4 * alpha) * f.norm() {
                theta = candidate;
                f = fc;
                break;
            }
            if (step * alpha).norm() < 1e-14 {
                // Round-off floor: the step no longer moves θ.
                return done(theta, f, iterations);
            }
            alpha *= 0.5;
            if alpha < 1e-10 {
                return Err(RestPointError::NoDecrease(f.norm()));
            }
        }
        if (step * alpha).norm() < 1e-14 {
            return done(theta, f, iterations);
        }
    }
}

/// `A S(v)`: a 2 × 2 weight `A` times `S(v) = ∂(W(θ; p) v)/∂p =
/// [v_1 ∂w_1/∂p_1 … v_6 ∂w_6/∂p_6]` (2 × 24), the change of the torque of
/// Eq. (3) per attachment coordinate at pose `theta`
/// ([`Arrangement::moment_arm_gradients`]; muscle j in columns `4j..4j+4`).
/// With `A = J K⁻¹` it is the rest point's drift ([`sensitivity`]); with
/// the whitening of the measurement noise, the Jacobian of a calibration
/// residual (`calibration::residual`).
pub fn weighted_torque_gradient(
    arm: &Arm,
    muscles: &Arrangement,
    theta: &Vector2<f64>,
    v: &Vector6<f64>,
    a: &Matrix2<f64>,
) -> SMatrix<f64, 2, ATTACHMENT_COORDINATES> {
    let gradients = muscles.moment_arm_gradients(arm, theta);
    let mut matrix = SMatrix::<f64, 2, ATTACHMENT_COORDINATES>::zeros();
    for (j, g) in gradients.iter().enumerate() {
        matrix
            .fixed_view_mut::<2, 4>(0, 4 * j)
            .copy_from(&(a * g * v[j]));
    }
    matrix
}

/// The linearised drift of the rest point per attachment error.
#[derive(Debug, Clone, PartialEq)]
pub struct Sensitivity {
    /// `J K⁻¹ S(v)` (2 × 24) [m per m]: the end-point drift `δx` per error
    /// `δp` of the attachment coordinates, muscle j in columns `4j..4j+4`.
    pub matrix: SMatrix<f64, 2, ATTACHMENT_COORDINATES>,
    /// `‖J K⁻¹ S(v)‖_F · 1e-3`: the RMS end-point drift for independent
    /// errors of 1 mm in every coordinate [m per mm].
    pub drift_per_mm: f64,
    /// Muscle j's share `‖J K⁻¹ S_j‖_F² / ‖J K⁻¹ S‖_F²` (sum 1).
    pub shares: [f64; 6],
}

/// The drift of the rest point of `v` about `theta_d` (where
/// `W(θd) v = 0`) per attachment error: linearising `W(θ; p) v = 0` gives
/// `K(v) δθ = S(v) δp` with `S(v) = [v_1 ∂w_1/∂p_1 … v_6 ∂w_6/∂p_6]`
/// ([`Arrangement::moment_arm_gradients`]), so `δx = J K⁻¹ S(v) δp`.
/// `None` when `K(θd)` is not positive definite (no stable rest point to
/// drift) or the drift is exactly zero (no share to give).
pub fn sensitivity(
    arm: &Arm,
    muscles: &Arrangement,
    theta_d: &Vector2<f64>,
    v: &Vector6<f64>,
) -> Option<Sensitivity> {
    let k = stiffness(arm, muscles, theta_d, v);
    if !positive_definite(&k) {
        return None;
    }
    let jk = arm.jacobian(theta_d) * k.try_inverse()?;
    let matrix = weighted_torque_gradient(arm, muscles, theta_d, v, &jk);
    let total = matrix.norm_squared();
    if !(total > 0.0 && total.is_finite()) {
        return None;
    }
    let shares =
        std::array::from_fn(|j| matrix.fixed_view::<2, 4>(0, 4 * j).norm_squared() / total);
    Some(Sensitivity {
        drift_per_mm: total.sqrt() * 1e-3,
        matrix,
        shares,
    })
}

/// The certified drift of the goal's rest point: an upper bound on
/// [`Sensitivity::drift_per_mm`] that is convex in `v`, so the shaping
/// optimiser can bound it (`crate::optimizer::DriftBound`; docs/model.md
/// §21). From `‖J K⁻¹ S(v)‖_F ≤ ‖J‖₂ ‖K⁻¹‖₂ ‖S(v)‖_F`:
/// `certified(v) = ‖J(θd)‖₂ · ‖diag(g) v‖ / λ_min(K(v)) · 1e-3` [m per mm],
/// `g_j = ‖∂w_j/∂p_j(θd)‖_F`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CertifiedDrift {
    /// `∇²q_j(θd)` [m/rad].
    pub hessians: [Matrix2<f64>; 6],
    /// `g_j = ‖∂w_j/∂p_j(θd)‖_F`.
    pub gains: Vector6<f64>,
    /// `‖J(θd)‖₂` [m/rad], the largest singular value of the Jacobian.
    pub jacobian_norm: f64,
}

impl CertifiedDrift {
    /// The certificate's data at the goal `theta_d`.
    pub fn at(arm: &Arm, muscles: &Arrangement, theta_d: &Vector2<f64>) -> Self {
        let gradients = muscles.moment_arm_gradients(arm, theta_d);
        let j = arm.jacobian(theta_d);
        let jtj = j.transpose() * j;
        let largest = jtj.symmetric_eigenvalues().max();
        CertifiedDrift {
            hessians: muscles.length_hessians(arm, theta_d),
            gains: Vector6::from_fn(|k, _| gradients[k].norm()),
            jacobian_norm: largest.max(0.0).sqrt(),
        }
    }

    /// `certified(v)` [m per mm]; `None` when `K(v)` is not positive
    /// definite (no stable rest point, so nothing to bound).
    pub fn per_mm(&self, v: &Vector6<f64>) -> Option<f64> {
        let ratio = certified_ratio(&self.hessians, &self.gains, v);
        ratio
            .is_finite()
            .then_some(self.jacobian_norm * ratio * 1e-3)
    }

    /// The optimiser's bound `certified(v) ≤ per_mm` [m per mm], i.e. a
    /// certified ratio of at most `per_mm / (‖J‖₂ · 1e-3)` (its `K(v)` is
    /// the problem's stiffness, built from the same [`CertifiedDrift::hessians`]).
    pub fn bound(&self, per_mm: f64) -> DriftBound {
        DriftBound {
            gains: self.gains,
            max_ratio: per_mm / (self.jacobian_norm * 1e-3),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::arm::ElbowBranch;
    use crate::internal_force::{NullSpace, conventional_k_e};

    #[test]
    fn the_goal_is_its_own_rest_point_and_a_nearby_start_returns_to_it() {
        let arm = Arm::paper();
        let mus = Arrangement::paper(arm.links[0].length);
        let th = arm
            .inverse(&Vector2::new(-0.2, 0.2), ElbowBranch::Positive)
            .unwrap();
        let v = NullSpace::at(&mus.moment_arms(&arm, &th), &th)
            .unwrap()
            .internal_force(&conventional_k_e());
        let at = rest_point(&arm, &mus, &v, &th).unwrap();
        assert!(at.stable);
        assert!((at.theta - th).norm() < 1e-12, "{:?}", at.theta - th);
        let near = rest_point(&arm, &mus, &v, &(th + Vector2::new(0.05, -0.05))).unwrap();
        assert!((near.theta - th).norm() < 1e-11, "{:?}", near.theta - th);
        assert!(near.iterations > 1 && near.residual <= 1e-12 * (1.0 + v.norm()));
        let s = sensitivity(&arm, &mus, &th, &v).unwrap();
        assert!((s.shares.iter().sum::<f64>() - 1.0).abs() < 1e-12);
        assert!(s.drift_per_mm > 0.0);
        // No tension, no stiffness: no stable rest point to drift.
        assert!(sensitivity(&arm, &mus, &th, &Vector6::zeros()).is_none());
        assert!(matches!(
            rest_point(&arm, &mus, &Vector6::zeros(), &th),
            Ok(RestPoint { stable: false, .. })
        ));
    }
}
