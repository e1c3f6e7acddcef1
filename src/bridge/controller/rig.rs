//! A simulated rig: the arm of Eq. (9) driven by the streamed tensions
//! through the moment arms, `M(θ)θ̈ + h(θ, θ̇) + Dθ̇ = W(θ)α` (Eqs. 3, 9).
//!
//! A motor holds its last set-point until the next one arrives, so the
//! tension is piecewise constant (zero-order hold) and each interval is
//! integrated with fixed-step classical Runge–Kutta on
//! [`simulation::dynamics`] (in real time the intervals are the frames'
//! arrival gaps, so an adaptive whole-horizon solver does not fit). With a constant
//! tension the system has the energy `E = ½θ̇ᵀMθ̇ + αᵀq(θ)` (the tension's
//! potential: `τ = Wα = −(∂q/∂θ)ᵀα`, Eq. 2), dissipated only by the joint
//! viscosity: `dE/dt = −θ̇ᵀDθ̇`. The tests check that identity.

use nalgebra::{Vector2, Vector6};

use crate::arm::{Arm, ElbowBranch};
use crate::error::ModelError;
use crate::muscles::Arrangement;
use crate::simulation::{self, State};

/// Largest Runge–Kutta step \[s\]. The arm's fastest mode under 500 N
/// tensions has a period of tens of milliseconds; 0.5 ms resolves it.
pub const MAX_STEP: f64 = 5e-4;
/// Longest interval one call may integrate \[s\].
pub const MAX_ADVANCE: f64 = 60.0;

/// A simulation step that cannot be taken.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum RigError {
    /// The model is invalid or the start is unreachable.
    #[error(transparent)]
    Model(#[from] ModelError),
    /// An input or the state is NaN or infinite.
    #[error("{what} is not finite")]
    NotFinite {
        /// What was not finite.
        what: &'static str,
    },
    /// An interval is negative or longer than [`MAX_ADVANCE`].
    #[error("cannot advance by {duration} s (0..{MAX_ADVANCE} s)")]
    Interval {
        /// The requested interval \[s\].
        duration: f64,
    },
}

/// The simulated arm and its state.
#[derive(Debug, Clone, PartialEq)]
pub struct SimRig {
    arm: Arm,
    muscles: Arrangement,
    theta: Vector2<f64>,
    theta_dot: Vector2<f64>,
    t: f64,
}

impl SimRig {
    /// The arm at rest with its end-point at `start`.
    pub fn at_rest(
        arm: Arm,
        muscles: Arrangement,
        start: &Vector2<f64>,
        branch: ElbowBranch,
    ) -> Result<SimRig, RigError> {
        arm.validate()?;
        muscles.validate()?;
        let theta = arm.inverse(start, branch)?;
        muscles.check_pose(&arm, &theta)?;
        Ok(SimRig {
            arm,
            muscles,
            theta,
            theta_dot: Vector2::zeros(),
            t: 0.0,
        })
    }

    /// Joint angles \[rad\].
    pub fn theta(&self) -> &Vector2<f64> {
        &self.theta
    }

    /// Joint velocities \[rad/s\].
    pub fn theta_dot(&self) -> &Vector2<f64> {
        &self.theta_dot
    }

    /// Simulated time \[s\].
    pub fn time(&self) -> f64 {
        self.t
    }

    /// End-point position, Eq. (6) \[m\].
    pub fn end_point(&self) -> Vector2<f64> {
        self.arm.forward(&self.theta)
    }

    /// `E = ½θ̇ᵀMθ̇ + αᵀq(θ)` under the constant tension `alpha` \[J\].
    pub fn energy(&self, alpha: &Vector6<f64>) -> f64 {
        self.arm.kinetic_energy(&self.theta, &self.theta_dot)
            + alpha.dot(&self.muscles.lengths(&self.arm, &self.theta))
    }

    /// Integrates `duration` seconds with the tension `alpha` held constant.
    /// On error the state is left as it was.
    pub fn advance(&mut self, duration: f64, alpha: &Vector6<f64>) -> Result<(), RigError> {
        if !duration.is_finite() || !(0.0..=MAX_ADVANCE).contains(&duration) {
            return Err(RigError::Interval { duration });
        }
        if !alpha.iter().all(|a| a.is_finite()) {
            return Err(RigError::NotFinite { what: "tension" });
        }
        let steps = (duration / MAX_STEP).ceil().max(1.0) as usize;
        let h = duration / steps as f64;
        let f = simulation::dynamics(&self.arm, &self.muscles, *alpha);
        let mut y = State::new(
            self.theta[0],
            self.theta[1],
            self.theta_dot[0],
            self.theta_dot[1],
        );
        for _ in 0..steps {
            let k1 = f(0.0, &y);
            let k2 = f(0.0, &(y + k1 * (h / 2.0)));
            let k3 = f(0.0, &(y + k2 * (h / 2.0)));
            let k4 = f(0.0, &(y + k3 * h));
            y += (k1 + (k2 + k3) * 2.0 + k4) * (h / 6.0);
            // A singular inertia matrix shows as a non-finite derivative.
            if !y.iter().all(|v| v.is_finite()) {
                return Err(RigError::NotFinite { what: "state" });
            }
        }
        self.theta = Vector2::new(y[0], y[1]);
        self.theta_dot = Vector2::new(y[2], y[3]);
        self.t += duration;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::internal_force::{NullSpace, conventional_k_e};

    fn rig(arm: Arm) -> SimRig {
        let muscles = Arrangement::paper(arm.links[0].length);
        SimRig::at_rest(arm, muscles, &Vector2::new(0.2, 0.4), ElbowBranch::Positive).unwrap()
    }

    fn tension() -> Vector6<f64> {
        Vector6::new(40.0, 10.0, 80.0, 25.0, 60.0, 5.0)
    }

    #[test]
    fn without_viscosity_energy_is_conserved() {
        let mut arm = Arm::paper();
        arm.links[0].viscosity = 0.0;
        arm.links[1].viscosity = 0.0;
        let mut r = rig(arm);
        let a = tension();
        let e0 = r.energy(&a);
        for _ in 0..100 {
            r.advance(0.01, &a).unwrap();
        }
        let speed = r.theta_dot().norm();
        assert!(speed > 0.5, "the arm must actually move ({speed} rad/s)");
        assert!(
            (r.energy(&a) - e0).abs() < 1e-8 * e0.abs(),
            "{} vs {e0}",
            r.energy(&a)
        );
    }

    #[test]
    fn viscosity_dissipates_exactly_the_damping_power() {
        let mut r = rig(Arm::paper());
        let a = tension();
        let d = Arm::paper().damping();
        let e0 = r.energy(&a);
        // ∫ θ̇ᵀDθ̇ dt by the trapezoid rule on 0.1 ms steps.
        let (mut dissipated, dt) = (0.0, 1e-4);
        let mut p_prev = 0.0;
        for _ in 0..10_000 {
            r.advance(dt, &a).unwrap();
            let p = r.theta_dot().dot(&(d * r.theta_dot()));
            dissipated += 0.5 * (p + p_prev) * dt;
            p_prev = p;
        }
        let lost = e0 - r.energy(&a);
        assert!(lost > 0.1, "energy lost {lost}");
        assert!(
            (lost - dissipated).abs() < 1e-5 * lost,
            "lost {lost} vs dissipated {dissipated}"
        );
    }

    #[test]
    fn the_conventional_internal_force_brings_the_arm_to_the_goal() {
        // Fig. 4's motion under the conventional command (Eq. 28),
        // sensor-less: only the constant tension, no feedback.
        let arm = Arm::paper();
        let muscles = Arrangement::paper(arm.links[0].length);
        let goal = Vector2::new(-0.2, 0.2);
        let th_d = arm.inverse(&goal, ElbowBranch::Positive).unwrap();
        let ns = NullSpace::at(&muscles.moment_arms(&arm, &th_d), &th_d).unwrap();
        let v = ns.internal_force(&conventional_k_e());
        let mut r = rig(arm);
        r.advance(10.0, &v).unwrap();
        let err = (r.end_point() - goal).norm();
        assert!(err < 1e-3, "end-point error {err} m");
        // And stays: the goal is an equilibrium (Eq. 12).
        let mut at_goal = SimRig::at_rest(arm, muscles, &goal, ElbowBranch::Positive).unwrap();
        at_goal.advance(1.0, &v).unwrap();
        assert!((at_goal.end_point() - goal).norm() < 1e-9);
    }

    #[test]
    fn bad_inputs_are_refused_and_leave_the_state() {
        let mut r = rig(Arm::paper());
        let before = r.clone();
        let mut a = tension();
        a[2] = f64::NAN;
        assert_eq!(
            r.advance(0.1, &a),
            Err(RigError::NotFinite { what: "tension" })
        );
        assert!(matches!(
            r.advance(-1.0, &tension()),
            Err(RigError::Interval { .. })
        ));
        assert!(matches!(
            r.advance(f64::INFINITY, &tension()),
            Err(RigError::Interval { .. })
        ));
        assert_eq!(r, before);
        assert!(matches!(
            SimRig::at_rest(
                Arm::paper(),
                Arrangement::paper(0.315),
                &Vector2::new(2.0, 0.0),
                ElbowBranch::Positive
            ),
            Err(RigError::Model(ModelError::Unreachable { .. }))
        ));
    }
}
