//! The desired end-point path and its computed torques (Eqs. 22–26).

use nalgebra::Vector2;

use crate::arm::{Arm, ElbowBranch};
use crate::error::ModelError;

/// The cubic rest-to-rest path of Eq. (22) from `x0` to `xf` over `T`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CubicPath {
    /// Initial position `x0` [m].
    pub start: Vector2<f64>,
    /// Desired position `xf` [m].
    pub goal: Vector2<f64>,
    /// Arrival time `T` [s] (> 0).
    pub arrival_time: f64,
}

/// One sample `x_i` of the path mapped to joint space, with its desired
/// torque `τ_d(x_i)` (Eqs. 23, 26).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sample {
    /// `t_i = iT/n` [s].
    pub t: f64,
    /// `x_i` [m].
    pub x: Vector2<f64>,
    /// `θ_d(t_i)` [rad].
    pub theta: Vector2<f64>,
    /// `θ̇_d(t_i)` [rad/s].
    pub theta_dot: Vector2<f64>,
    /// `θ̈_d(t_i)` [rad/s²].
    pub theta_ddot: Vector2<f64>,
    /// `τ_d(x_i)` [N m].
    pub torque: Vector2<f64>,
}

impl CubicPath {
    /// Position, velocity and acceleration at `t` (Eqs. 22, 24, 25); held at
    /// the goal, at rest, for `t ≥ T` and at the start for `t ≤ 0`.
    pub fn eval(&self, t: f64) -> (Vector2<f64>, Vector2<f64>, Vector2<f64>) {
        let big_t = self.arrival_time;
        let d = self.goal - self.start;
        if t <= 0.0 {
            return (self.start, Vector2::zeros(), Vector2::zeros());
        }
        if t >= big_t {
            return (self.goal, Vector2::zeros(), Vector2::zeros());
        }
        let s = t / big_t;
        let pos = self.start + d * (-2.0 * s.powi(3) + 3.0 * s * s);
        let vel = d * (-6.0 * t * t / big_t.powi(3) + 6.0 * t / (big_t * big_t));
        let acc = d * (-12.0 * t / big_t.powi(3) + 6.0 / (big_t * big_t));
        (pos, vel, acc)
    }

    /// Position only (for path-error metrics).
    pub fn position(&self, t: f64) -> Vector2<f64> {
        self.eval(t).0
    }

    /// The `n` samples `x_i = x_d(iT/n)`, `i = 1..n` (Eq. 23), each mapped
    /// to joint space and given its computed torque (Eq. 26).
    ///
    /// At `t_n = T` the cubic's acceleration is `−6(xf − x0)/T²`, not 0:
    /// Eq. (25) is evaluated at the closed end of the interval, as the paper
    /// does, rather than the held state beyond it.
    pub fn samples(
        &self,
        arm: &Arm,
        branch: ElbowBranch,
        n: usize,
    ) -> Result<Vec<Sample>, ModelError> {
        let big_t = self.arrival_time;
        (1..=n)
            .map(|i| {
                let t = i as f64 * big_t / n as f64;
                let (x, xd, xdd) = self.eval_closed(t);
                let theta = arm.inverse(&x, branch)?;
                let (theta_dot, theta_ddot) = arm.joint_motion(&theta, &xd, &xdd)?;
                Ok(Sample {
                    t,
                    x,
                    theta,
                    theta_dot,
                    theta_ddot,
                    torque: arm.inverse_dynamics(&theta, &theta_dot, &theta_ddot),
                })
            })
            .collect()
    }

    /// The polynomial itself on `[0, T]` (no hold), for the samples.
    fn eval_closed(&self, t: f64) -> (Vector2<f64>, Vector2<f64>, Vector2<f64>) {
        if t < self.arrival_time {
            return self.eval(t);
        }
        let big_t = self.arrival_time;
        let d = self.goal - self.start;
        (self.goal, Vector2::zeros(), d * (-6.0 / (big_t * big_t)))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fig4() -> CubicPath {
        CubicPath {
            start: Vector2::new(0.2, 0.4),
            goal: Vector2::new(-0.2, 0.2),
            arrival_time: 0.5,
        }
    }

    #[test]
    fn cubic_is_rest_to_rest_and_its_derivatives_match_differences() {
        let p = fig4();
        let (x0, v0, _) = p.eval(1e-12);
        assert!((x0 - p.start).norm() < 1e-12 && v0.norm() < 1e-9);
        let (xt, vt, _) = p.eval(0.5 - 1e-12);
        assert!((xt - p.goal).norm() < 1e-12 && vt.norm() < 1e-9);
        let h = 1e-6;
        for k in 1..10 {
            let t = 0.05 * k as f64;
            let (_, v, a) = p.eval(t);
            let fd_v = (p.eval(t + h).0 - p.eval(t - h).0) / (2.0 * h);
            let fd_a = (p.eval(t + h).1 - p.eval(t - h).1) / (2.0 * h);
            assert!((fd_v - v).norm() < 1e-7 && (fd_a - a).norm() < 1e-6);
        }
        // Moves along the straight segment only.
        let (mid, _, _) = p.eval(0.25);
        assert!((mid - (p.start + p.goal) / 2.0).norm() < 1e-15);
    }

    /// The computed torque of Eq. (26) from IK-derived joint motion must
    /// equal the one obtained by differentiating θ_d(t) = IK(x_d(t))
    /// numerically: an independent check of J⁻¹ and J̇ (Eqs. 7–8).
    #[test]
    fn joint_motion_matches_finite_differences_of_ik() {
        let arm = Arm::paper();
        let p = fig4();
        let samples = p.samples(&arm, ElbowBranch::Positive, 7).unwrap();
        assert_eq!(samples.len(), 7);
        let h = 1e-5;
        let ik = |t: f64| arm.inverse(&p.eval(t).0, ElbowBranch::Positive).unwrap();
        for s in &samples[..6] {
            let fd_w = (ik(s.t + h) - ik(s.t - h)) / (2.0 * h);
            let fd_a = (ik(s.t + h) - 2.0 * ik(s.t) + ik(s.t - h)) / (h * h);
            assert!(
                (fd_w - s.theta_dot).norm() < 1e-7,
                "{fd_w} vs {}",
                s.theta_dot
            );
            assert!((fd_a - s.theta_ddot).norm() < 1e-3 * s.theta_ddot.norm().max(1.0));
            assert!((arm.forward(&s.theta) - s.x).norm() < 1e-12);
        }
        let last = samples[6];
        assert_eq!(last.t, 0.5);
        assert!(last.theta_dot.norm() < 1e-12);
        // At T the path decelerates with −6(xf − x0)/T².
        let acc = arm.jacobian(&last.theta) * last.theta_ddot;
        assert!((acc - (p.goal - p.start) * (-6.0 / 0.25)).norm() < 1e-10);
    }

    #[test]
    fn unreachable_path_sample_is_refused() {
        let arm = Arm::paper();
        let p = CubicPath {
            start: Vector2::new(0.3, 0.3),
            goal: Vector2::new(-0.3, -0.3), // the segment passes the shoulder
            arrival_time: 1.0,
        };
        let err = p.samples(&arm, ElbowBranch::Positive, 2).unwrap_err();
        assert!(matches!(err, ModelError::Unreachable { .. }), "{err}");
    }
}
