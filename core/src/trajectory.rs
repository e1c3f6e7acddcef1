//! The desired end-point path and its computed torques (Eqs. 22–26).

use nalgebra::Vector2;

pub use musculoplan_api::PathShape;

use crate::arm::{Arm, ElbowBranch};
use crate::error::ModelError;

/// A rest-to-rest straight-line path from `x0` to `xf` over `T`,
/// `x_d(t) = x0 + (xf − x0)·s(t/T)`: the paper's cubic of Eq. (22),
/// `s(σ) = 3σ² − 2σ³`, or the minimum-jerk quintic `s(σ) = 10σ³ − 15σ⁴ +
/// 6σ⁵` (Flash & Hogan 1985), whose acceleration also vanishes at both ends.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DesiredPath {
    /// Initial position `x0` \[m\].
    pub start: Vector2<f64>,
    /// Desired position `xf` \[m\].
    pub goal: Vector2<f64>,
    /// Arrival time `T` \[s\] (> 0).
    pub arrival_time: f64,
    /// The time profile `s(σ)`.
    pub shape: PathShape,
}

/// `s(σ)`, `s'(σ)` and `s''(σ)` of the minimum-jerk quintic on `σ ∈ [0, 1]`.
fn quintic(sg: f64) -> (f64, f64, f64) {
    let (s2, s3) = (sg * sg, sg * sg * sg);
    (
        s3 * (10.0 - 15.0 * sg + 6.0 * s2),
        30.0 * s2 * (1.0 - sg) * (1.0 - sg),
        60.0 * sg * (1.0 - sg) * (1.0 - 2.0 * sg),
    )
}

/// One sample `x_i` of the path mapped to joint space, with its desired
/// torque `τ_d(x_i)` (Eqs. 23, 26).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sample {
    /// `t_i = iT/n` \[s\].
    pub t: f64,
    /// `x_i` \[m\].
    pub x: Vector2<f64>,
    /// `θ_d(t_i)` \[rad\].
    pub theta: Vector2<f64>,
    /// `θ̇_d(t_i)` [rad/s].
    pub theta_dot: Vector2<f64>,
    /// `θ̈_d(t_i)` [rad/s²].
    pub theta_ddot: Vector2<f64>,
    /// `τ_d(x_i)` [N m].
    pub torque: Vector2<f64>,
}

impl DesiredPath {
    /// The paper's cubic path (Eq. 22).
    pub fn cubic(start: Vector2<f64>, goal: Vector2<f64>, arrival_time: f64) -> Self {
        DesiredPath {
            start,
            goal,
            arrival_time,
            shape: PathShape::Cubic,
        }
    }

    /// Position, velocity and acceleration at `t` (Eqs. 22, 24, 25 for the
    /// cubic); held at the goal, at rest, for `t ≥ T` and at the start for
    /// `t ≤ 0`.
    pub fn eval(&self, t: f64) -> (Vector2<f64>, Vector2<f64>, Vector2<f64>) {
        if t <= 0.0 {
            return (self.start, Vector2::zeros(), Vector2::zeros());
        }
        if t >= self.arrival_time {
            return (self.goal, Vector2::zeros(), Vector2::zeros());
        }
        self.polynomial(t)
    }

    /// The polynomial at `t` with no hold at either end.
    fn polynomial(&self, t: f64) -> (Vector2<f64>, Vector2<f64>, Vector2<f64>) {
        let big_t = self.arrival_time;
        let d = self.goal - self.start;
        if self.shape == PathShape::Cubic {
            // Eqs. (22), (24), (25) as the paper writes them.
            let s = t / big_t;
            let pos = self.start + d * (-2.0 * s.powi(3) + 3.0 * s * s);
            let vel = d * (-6.0 * t * t / big_t.powi(3) + 6.0 * t / (big_t * big_t));
            let acc = d * (-12.0 * t / big_t.powi(3) + 6.0 / (big_t * big_t));
            return (pos, vel, acc);
        }
        let (s, ds, dds) = quintic(t / big_t);
        (
            self.start + d * s,
            d * (ds / big_t),
            d * (dds / (big_t * big_t)),
        )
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
    /// does, rather than the held state beyond it (the quintic's is 0).
    pub fn samples(
        &self,
        arm: &Arm,
        branch: ElbowBranch,
        n: usize,
    ) -> Result<Vec<Sample>, ModelError> {
        let big_t = self.arrival_time;
        (1..=n)
            .map(|i| self.sample_at(arm, branch, i as f64 * big_t / n as f64))
            .collect()
    }

    /// The path at `t ∈ [0, T]` mapped to joint space, with its computed
    /// torque (Eq. 26); `t = T` is the closed end of the polynomial (see
    /// [`DesiredPath::samples`]).
    pub fn sample_at(&self, arm: &Arm, branch: ElbowBranch, t: f64) -> Result<Sample, ModelError> {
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
    }

    /// The polynomial itself on `[0, T]` (no hold), for the samples: at the
    /// ends the position and velocity are exact (the start, the goal, at
    /// rest), the acceleration is the polynomial's.
    fn eval_closed(&self, t: f64) -> (Vector2<f64>, Vector2<f64>, Vector2<f64>) {
        if t > 0.0 && t < self.arrival_time {
            return self.eval(t);
        }
        let big_t = self.arrival_time;
        let (end, acc) = match (t <= 0.0, self.shape) {
            (false, PathShape::Cubic) => (
                self.goal,
                (self.goal - self.start) * (-6.0 / (big_t * big_t)),
            ),
            (true, _) => (self.start, self.polynomial(0.0).2),
            (false, _) => (self.goal, self.polynomial(big_t).2),
        };
        (end, Vector2::zeros(), acc)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fig4() -> DesiredPath {
        DesiredPath::cubic(Vector2::new(0.2, 0.4), Vector2::new(-0.2, 0.2), 0.5)
    }

    /// Velocity and acceleration of `p` against central differences of
    /// its position and velocity, inside `(0, T)` of the Fig. 4 timing.
    fn assert_derivatives_match_differences(p: &DesiredPath) {
        let h = 1e-6;
        for k in 1..10 {
            let t = 0.05 * k as f64;
            let (_, v, a) = p.eval(t);
            let fd_v = (p.eval(t + h).0 - p.eval(t - h).0) / (2.0 * h);
            let fd_a = (p.eval(t + h).1 - p.eval(t - h).1) / (2.0 * h);
            assert!((fd_v - v).norm() < 1e-7 && (fd_a - a).norm() < 1e-6);
        }
    }

    #[test]
    fn cubic_is_rest_to_rest_and_its_derivatives_match_differences() {
        let p = fig4();
        let (x0, v0, _) = p.eval(1e-12);
        assert!((x0 - p.start).norm() < 1e-12 && v0.norm() < 1e-9);
        let (xt, vt, _) = p.eval(0.5 - 1e-12);
        assert!((xt - p.goal).norm() < 1e-12 && vt.norm() < 1e-9);
        assert_derivatives_match_differences(&p);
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
    fn quintic_is_minimum_jerk_rest_to_rest() {
        let p = DesiredPath {
            shape: PathShape::Quintic,
            ..fig4()
        };
        for t in [0.0, 0.5] {
            let (x, v, a) = p.polynomial(t);
            let end = if t == 0.0 { p.start } else { p.goal };
            assert!((x - end).norm() < 1e-15 && v.norm() < 1e-15 && a.norm() < 1e-12);
        }
        // Symmetric about T/2, where the speed peaks at 15/8 of the mean.
        let (mid, v, a) = p.eval(0.25);
        assert!((mid - (p.start + p.goal) / 2.0).norm() < 1e-15);
        assert!((v.norm() - 1.875 * (p.goal - p.start).norm() / 0.5).abs() < 1e-12);
        assert!(a.norm() < 1e-12);
        assert_derivatives_match_differences(&p);
        let last = p.samples(&Arm::paper(), ElbowBranch::Positive, 4).unwrap()[3];
        assert!(last.theta_ddot.norm() < 1e-9 && last.theta_dot.norm() < 1e-12);
    }

    #[test]
    fn unreachable_path_sample_is_refused() {
        let arm = Arm::paper();
        // The segment passes the shoulder.
        let p = DesiredPath::cubic(Vector2::new(0.3, 0.3), Vector2::new(-0.3, -0.3), 1.0);
        let err = p.samples(&arm, ElbowBranch::Positive, 2).unwrap_err();
        assert!(matches!(err, ModelError::Unreachable { .. }), "{err}");
    }
}
