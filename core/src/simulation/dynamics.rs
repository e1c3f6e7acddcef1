//! The arm's equation of motion as a first-order system for the
//! integrators: Eq. (9) under the constant muscle input of Eqs. (10)–(11),
//! evaluated with one set of sines and cosines per call.

use nalgebra::{Matrix2, Vector2, Vector6};

use super::State;
use crate::arm::{Arm, Pose};
use crate::muscles::Arrangement;

/// Forward dynamics of Eq. (9) with the joint torque `τ = W(θ)α` of Eq. (3)
/// and a constant tension `α` (the step input `α = v` of Eqs. 10–11):
/// `θ̈ = M(θ)⁻¹ (W(θ)α − h(θ, θ̇) − Dθ̇)`, as a first-order system in
/// `[θ, θ̇]`.
///
/// `M` is solved in closed form (2×2). For a degenerate arm whose `M` is
/// singular (zero inertia and zero centre-of-gravity offset) the derivative
/// is non-finite, which [`integrate`](super::integrate) reports as
/// [`IntegrationError::NonFinite`](super::IntegrationError::NonFinite).
pub fn dynamics<'a>(
    arm: &'a Arm,
    muscles: &'a Arrangement,
    tension: Vector6<f64>,
) -> impl Fn(f64, &State) -> State + 'a {
    let damping = arm.damping();
    move |_t, y| derivative(arm, muscles, &damping, &tension, y)
}

/// [`dynamics`] under a time-varying tension given in pieces,
/// `tension(k, t)` on piece `k` (for `integrate_piecewise`).
pub fn dynamics_piecewise<'a>(
    arm: &'a Arm,
    muscles: &'a Arrangement,
    tension: impl Fn(usize, f64) -> Vector6<f64> + 'a,
) -> impl Fn(usize, f64, &State) -> State + 'a {
    let damping = arm.damping();
    move |k, t, y| derivative(arm, muscles, &damping, &tension(k, t), y)
}

/// `[θ̇, M⁻¹(Wα − h − Dθ̇)]` at `y` under tension `α`.
fn derivative(
    arm: &Arm,
    muscles: &Arrangement,
    damping: &Matrix2<f64>,
    tension: &Vector6<f64>,
    y: &State,
) -> State {
    let theta = Vector2::new(y[0], y[1]);
    let theta_dot = Vector2::new(y[2], y[3]);
    // One set of sines and cosines for M, h and W (most of the cost).
    let pose = Pose::new(&theta);
    let m = arm.mass_matrix_at(&pose);
    let rhs = muscles.torque_at(arm, &pose, tension)
        - arm.velocity_terms_at(&pose, &theta_dot)
        - damping * theta_dot;
    let acc = accelerations(&m, &rhs);
    State::new(theta_dot[0], theta_dot[1], acc[0], acc[1])
}

/// `θ̈ = M⁻¹ rhs` of Eq. (9) by Cramer's rule: exact for the symmetric 2×2
/// `M`, no allocation; NaN when `M` is singular.
fn accelerations(m: &Matrix2<f64>, rhs: &Vector2<f64>) -> Vector2<f64> {
    let det = m[(0, 0)] * m[(1, 1)] - m[(0, 1)] * m[(1, 0)];
    if det > 0.0 {
        Vector2::new(
            (m[(1, 1)] * rhs[0] - m[(0, 1)] * rhs[1]) / det,
            (m[(0, 0)] * rhs[1] - m[(1, 0)] * rhs[0]) / det,
        )
    } else {
        Vector2::repeat(f64::NAN)
    }
}

#[cfg(test)]
mod tests {
    use super::super::testkit::{end_point, fig4};
    use super::super::{SimOptions, integrate, simulate};
    use super::*;

    /// The right-hand side without the shared [`Pose`] and the fused
    /// `τ = Wα`: `M`, `h` and `W` from the per-call reference formulas, `W`
    /// built whole and multiplied by the tension.
    fn reference_dynamics<'a>(
        arm: &'a Arm,
        muscles: &'a Arrangement,
        tension: Vector6<f64>,
    ) -> impl Fn(f64, &State) -> State + 'a {
        use crate::arm::tests::per_call;
        use crate::muscles::tests::per_point;
        let damping = arm.damping();
        move |_t, y| {
            let theta = Vector2::new(y[0], y[1]);
            let theta_dot = Vector2::new(y[2], y[3]);
            let m = per_call::mass_matrix(arm, &theta);
            let rhs = per_point::moment_arms(muscles, arm, &theta) * tension
                - per_call::velocity_terms(arm, &theta, &theta_dot)
                - damping * theta_dot;
            // The solve for θ̈ did not change; only M, h and Wα are the reference.
            let acc = accelerations(&m, &rhs);
            State::new(theta_dot[0], theta_dot[1], acc[0], acc[1])
        }
    }

    #[test]
    fn fast_dynamics_reproduce_the_reference_trajectory() {
        // Performance work may change results by at most 1e-12 relative
        // (the performance targets, docs/benchmarks.md). The shared trigonometry and the fused torque make the
        // same floating-point operations as the reference, so the whole 3 s
        // Fig. 4 run (shaped and conventional tension) is identical to the
        // bit: same steps, same rejections, same samples.
        let s = fig4();
        let mut request = crate::scenarios::get("fig4").unwrap();
        request.simulate = Some(musculoplan_api::Simulate::Enabled(false));
        let shaped = Vector6::from(crate::planner::plan(&request).unwrap().tension);
        let opts = SimOptions {
            duration: 3.0,
            dt: 1e-3,
            ..SimOptions::default()
        };
        let y0 = State::new(s.theta0[0], s.theta0[1], 0.0, 0.0);
        for tension in [shaped, s.v] {
            let fast = simulate(&s.arm, &s.muscles, &tension, s.theta0, &opts).unwrap();
            let reference =
                integrate(reference_dynamics(&s.arm, &s.muscles, tension), y0, &opts).unwrap();
            assert_eq!(
                (fast.steps, fast.rejected, fast.evaluations),
                (reference.steps, reference.rejected, reference.evaluations)
            );
            assert_eq!(fast.t, reference.t);
            let worst = fast
                .y
                .iter()
                .zip(&reference.y)
                .map(|(a, b)| (a - b).amax() / b.amax())
                .fold(0.0, f64::max);
            assert!(worst <= 1e-12, "largest relative difference {worst:e}");
            assert_eq!(fast.y, reference.y);
            // The right-hand side itself at every sampled state (moving, so
            // `h` and `Dθ̇` are exercised too), to the bit.
            let f = dynamics(&s.arm, &s.muscles, tension);
            let g = reference_dynamics(&s.arm, &s.muscles, tension);
            for y in &fast.y {
                let (a, b) = (f(0.0, y), g(0.0, y));
                assert!(
                    a.iter().zip(&b).all(|(p, q)| p.to_bits() == q.to_bits()),
                    "{a} vs {b}"
                );
            }
            // Not vacuous: the arm moves through the whole Fig. 4 path (into
            // the 5% band around the goal).
            let left = (end_point(&s.arm, fast.y.last().unwrap()) - s.xf).norm();
            assert!(left < 0.05 * (s.xf - s.x0).norm(), "{left} m from the goal");
        }
    }
}
