//! Whether a converged fit is a credible arm: one that stays within a few
//! prior σ of the rig's drawing and keeps the stiffness of Eq. (14) at the
//! rest poses it was fitted to. The torque balance of Eq. (12) has a
//! degenerate solution: with every insertion on its joint the moment arms
//! vanish and `W(θ) v = 0` holds at every pose. A fit there explains
//! nothing; it is flagged, never reported `converged`.

use std::fmt;

use nalgebra::{Matrix2, Vector2, Vector6};

use crate::arm::Arm;
use crate::equilibrium::stiffness;
use crate::muscles::Arrangement;

/// Largest move of an attachment point from its nominal place, in prior σ:
/// for the prior's Gaussian, `P(|Δ| > 5 σ_p) = e^(−12.5) ≈ 4·10⁻⁶` per
/// point.
pub const MAX_SHIFT_SIGMAS: f64 = 5.0;

/// Least ratio of the fitted to the nominal model's stiffness `‖K(θ_m)‖`
/// (largest eigenvalue magnitude) at a pose the fit rests on. The fits of
/// arms 1 mm off (`core/tests/calibration*.rs`) keep it within 0.72–1.42;
/// the collapse drives it towards zero.
pub const MIN_STIFFNESS_RATIO: f64 = 0.25;

/// Why a converged fit is not to be trusted.
#[derive(Debug, Clone, PartialEq)]
pub enum Implausible {
    /// The fitted model has (almost) no stiffness at a measured pose it
    /// rests on: its moment arms have collapsed.
    Collapsed {
        /// Index of the measurement.
        index: usize,
        /// `‖K‖` fitted / nominal at the pose.
        ratio: f64,
    },
    /// An attachment point moved further from its nominal place than the
    /// prior allows.
    FarFromPrior {
        /// The muscle's name.
        muscle: String,
        /// `origin` or `insertion`.
        end: &'static str,
        /// The move in prior σ.
        sigmas: f64,
    },
}

impl fmt::Display for Implausible {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Implausible::Collapsed { index, ratio } => write!(
                f,
                "the fitted arm has lost its stiffness at measurements[{index}]: ‖K‖ is {ratio:.2e} \
                 of the nominal arm's there (at least {MIN_STIFFNESS_RATIO} is required); its moment \
                 arms have collapsed"
            ),
            Implausible::FarFromPrior {
                muscle,
                end,
                sigmas,
            } => write!(
                f,
                "the fit moved {muscle}'s {end} by {sigmas:.1} prior σ (at most \
                 {MAX_SHIFT_SIGMAS} is plausible): check the nominal arm and prior_sigma"
            ),
        }
    }
}

/// Largest eigenvalue magnitude of a symmetric 2×2 matrix.
fn norm(k: &Matrix2<f64>) -> f64 {
    k.symmetric_eigenvalues().amax()
}

/// The first reason the fit `fitted` of `nominal` is not credible, if any:
/// a collapsed stiffness at one of the `rested_on` poses (index, measured
/// joints, tension), else an attachment point more than
/// [`MAX_SHIFT_SIGMAS`] × `prior_sigma` from its nominal place.
pub fn check(
    arm: &Arm,
    nominal: &Arrangement,
    fitted: &Arrangement,
    prior_sigma: f64,
    rested_on: &[(usize, Vector2<f64>, Vector6<f64>)],
) -> Option<Implausible> {
    let collapsed = rested_on.iter().find_map(|(index, theta, v)| {
        let reference = norm(&stiffness(arm, nominal, theta, v));
        let ratio = norm(&stiffness(arm, fitted, theta, v)) / reference;
        (reference > 0.0 && (ratio.is_nan() || ratio < MIN_STIFFNESS_RATIO)).then_some(
            Implausible::Collapsed {
                index: *index,
                ratio,
            },
        )
    });
    collapsed.or_else(|| {
        let (p, p0) = (fitted.coordinates(), nominal.coordinates());
        (0..2 * nominal.muscles.len())
            .map(|k| {
                let shift = Vector2::new(p[2 * k] - p0[2 * k], p[2 * k + 1] - p0[2 * k + 1]);
                (k, shift.norm() / prior_sigma)
            })
            .filter(|&(_, sigmas)| sigmas > MAX_SHIFT_SIGMAS)
            .max_by(|a, b| a.1.total_cmp(&b.1))
            .map(|(k, sigmas)| Implausible::FarFromPrior {
                muscle: nominal.muscles[k / 2].name.clone(),
                end: if k % 2 == 0 { "origin" } else { "insertion" },
                sigmas,
            })
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::arm::ElbowBranch;

    #[test]
    fn insertions_on_their_joints_are_a_collapse_and_a_far_move_is_flagged() {
        let arm = Arm::paper();
        let nominal = Arrangement::paper(arm.links[0].length);
        let theta = arm
            .inverse(&Vector2::new(-0.2, 0.3), ElbowBranch::Positive)
            .unwrap();
        let poses = [(3, theta, Vector6::repeat(50.0))];
        assert_eq!(check(&arm, &nominal, &nominal, 0.002, &poses), None);
        let mut p = nominal.coordinates();
        for j in 0..6 {
            p[4 * j + 2] = 0.0;
            p[4 * j + 3] = 0.0;
        }
        let collapsed = nominal.with_coordinates(&p);
        let flag = check(&arm, &nominal, &collapsed, 0.002, &poses).unwrap();
        assert!(
            matches!(flag, Implausible::Collapsed { index: 3, ratio } if ratio < MIN_STIFFNESS_RATIO),
            "{flag:?}"
        );
        let mut q = nominal.coordinates();
        q[9] += 0.011;
        let moved = nominal.with_coordinates(&q);
        let flag = check(&arm, &nominal, &moved, 0.002, &poses).unwrap();
        assert!(
            matches!(&flag, Implausible::FarFromPrior { muscle, end: "origin", sigmas }
                if muscle == "m3" && (sigmas - 5.5).abs() < 1e-9),
            "{flag:?}"
        );
    }
}
