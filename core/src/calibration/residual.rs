//! The residual of one measured rest pose: the torque balance of Eq. (12)
//! at the measured pose, whitened by its linearised measurement noise.
//!
//! A rest pose `θ_m` of tension `v_m` on the rig satisfies
//! `W(θ_m; p) v_m = 0` (Eqs. 3 and 12: the rest point of the potential of
//! Eqs. 10–14) for the rig's attachment coordinates `p`. The *equation
//! error* `r_m(p) = W(θ_m; p) v_m` [N m] is exact and cheap to
//! differentiate: `∂r_m/∂p_j = v_j ∂w_j/∂p_j`
//! ([`Arrangement::moment_arm_gradients`]), with no rest point to solve for.
//! Its noise comes from the measured pose: `δr = ∂(W v)/∂θ δθ = −K δθ`
//! (`K = Σ v_j ∇²q_j`, the stiffness of Eq. 14), so its covariance is
//! `K Σθ Kᵀ`. Whitening by it, `e_m = (K Σθ Kᵀ)^(−1/2) r_m`, makes the
//! residual the *output error* to first order: with `Σθ = σ² I`,
//! `e_m = K⁻¹ W(θ_m) v_m / σ`, which is one Newton step from the measured
//! pose to the model's rest point, in units of σ (docs/calibration.md §2).

use nalgebra::{Matrix2, SMatrix, Vector2, Vector6};

use crate::arm::{Arm, Pose};
use crate::equilibrium::{self, ATTACHMENT_COORDINATES};
use crate::muscles::Arrangement;

/// How a pose is measured, with the standard deviation of the noise.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum PoseNoise {
    /// Joint angles with independent errors of σ \[rad\] each.
    Joints(f64),
    /// End point with independent errors of σ \[m\] per coordinate; as joints,
    /// `Σθ = σ² J⁻¹ J⁻ᵀ` (Eq. 7).
    Point(f64),
}

/// The whitened torque balance of one rest pose: `e = A W(θ; p) v` with
/// the whitening `A` of its linearised noise, held fixed while `p` varies
/// (`calibration::fit` refreshes it between passes).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Balance {
    /// The measured pose `θ_m` \[rad\].
    pub theta: Vector2<f64>,
    /// The tension applied `v_m` \[N\].
    pub tension: Vector6<f64>,
    /// `A` with `Aᵀ A = (K Σθ Kᵀ)⁻¹` [1/(N m)]: `K⁻¹/σ` for joints,
    /// `J K⁻¹/σ` for a point.
    pub weight: Matrix2<f64>,
}

impl Balance {
    /// The balance of tension `v` at pose `theta`, whitened on the model
    /// `arm` + `muscles`; `None` when its stiffness `K(θ)` is singular (the
    /// noise would not move the torque: no weight exists).
    pub fn new(
        arm: &Arm,
        muscles: &Arrangement,
        theta: &Vector2<f64>,
        tension: &Vector6<f64>,
        noise: PoseNoise,
    ) -> Option<Self> {
        let k_inv = equilibrium::stiffness(arm, muscles, theta, tension).try_inverse()?;
        let weight = match noise {
            PoseNoise::Joints(sigma) => k_inv / sigma,
            PoseNoise::Point(sigma) => arm.jacobian(theta) * k_inv / sigma,
        };
        weight.iter().all(|a| a.is_finite()).then_some(Balance {
            theta: *theta,
            tension: *tension,
            weight,
        })
    }

    /// `W(θ_m; p) v_m` on `muscles` [N m] (Eq. 3).
    pub fn torque(&self, arm: &Arm, muscles: &Arrangement) -> Vector2<f64> {
        muscles.torque_at(arm, &Pose::new(&self.theta), &self.tension)
    }

    /// The whitened residual `e = A W(θ_m; p) v_m` (dimensionless).
    pub fn residual(&self, arm: &Arm, muscles: &Arrangement) -> Vector2<f64> {
        self.weight * self.torque(arm, muscles)
    }

    /// `∂e/∂p = A S(v_m)` [1/m], exact for the fixed weight
    /// ([`equilibrium::weighted_torque_gradient`]).
    pub fn jacobian(
        &self,
        arm: &Arm,
        muscles: &Arrangement,
    ) -> SMatrix<f64, 2, ATTACHMENT_COORDINATES> {
        equilibrium::weighted_torque_gradient(
            arm,
            muscles,
            &self.theta,
            &self.tension,
            &self.weight,
        )
    }
}
