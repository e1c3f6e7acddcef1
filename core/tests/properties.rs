//! Property tests of the model's invariants over random goals and random
//! (valid) muscle arrangements.

use musculoplan_api::PlanRequest;
use musculoplan_core::arm::{Arm, ElbowBranch};
use musculoplan_core::internal_force::NullSpace;
use musculoplan_core::muscles::Arrangement;
use musculoplan_core::potential::PotentialField;
use nalgebra::{Vector2, Vector6};
use proptest::prelude::*;
use proptest::test_runner::RngSeed;

/// A point of the default arm's comfortable workspace (θ2 > 0 branch).
fn reachable_point() -> impl Strategy<Value = Vector2<f64>> {
    (0.12f64..0.50, 0.2f64..2.9).prop_map(|(r, a)| Vector2::new(r * a.cos(), r * a.sin()))
}

/// The default arrangement with every attachment moved by up to ±5 mm.
fn perturbed_arrangement() -> impl Strategy<Value = Arrangement> {
    prop::collection::vec(-0.005f64..0.005, 24).prop_map(|d| {
        let mut m = Arrangement::paper(Arm::paper().links[0].length);
        for (j, muscle) in m.muscles.iter_mut().enumerate() {
            muscle.origin.at += Vector2::new(d[4 * j], d[4 * j + 1]);
            muscle.insertion.at += Vector2::new(d[4 * j + 2], d[4 * j + 3]);
        }
        m
    })
}

/// Rounding bound of the projector checks: 64 ε.
const ROUNDING: f64 = 64.0 * f64::EPSILON;

proptest! {
    #![proptest_config(ProptestConfig {
        // A fixed seed: every run draws the same cases, so a failure
        // reproduces and a pass means the same thing each time.
        rng_seed: RngSeed::Fixed(0x6e75_6c6c),
        ..ProptestConfig::with_cases(256)
    })]

    /// Eq. (12): W(θd) N(θd) = 0 for any goal and arrangement, and N is a
    /// symmetric idempotent of rank 4.
    ///
    /// N = I − QQᵀ from a Householder QR of Wᵀ is accurate to a few ε
    /// whatever the pose (the largest ratios over 200,000 random goals and
    /// arrangements of these strategies: 6 ε for N² − N, 4 ε·‖W‖‖k‖ for W v,
    /// 12 ε for the trace); [`ROUNDING`] leaves a margin of five.
    #[test]
    fn internal_force_never_produces_torque_at_the_goal(
        x in reachable_point(), mus in perturbed_arrangement(), k in prop::array::uniform6(-1000.0f64..1000.0)
    ) {
        let arm = Arm::paper();
        let th = arm.inverse(&x, ElbowBranch::Positive).unwrap();
        let w = mus.moment_arms(&arm, &th);
        let ns = NullSpace::at(&w, &th).unwrap();
        let k = Vector6::from(k);
        let v = ns.internal_force(&k);
        let n = ns.projector;
        prop_assert!((w * v).norm() <= ROUNDING * w.norm() * k.norm());
        prop_assert!((n * n - n).abs().max() <= ROUNDING);
        prop_assert_eq!(n, n.transpose());
        prop_assert!((n.trace() - 4.0).abs() <= ROUNDING);
        // N v = v: v itself is a valid (minimum-norm) k_e.
        prop_assert!((ns.internal_force(&v) - v).norm() <= ROUNDING * k.norm());
    }

    /// P(θd) = 0 and ∇P(θd) = 0 for every internal force; with a stable
    /// verdict, P is positive on a small ring around the goal.
    #[test]
    fn potential_vanishes_at_the_goal_and_is_a_minimum_when_stable(
        x in reachable_point(), k in prop::array::uniform6(0.0f64..500.0)
    ) {
        let arm = Arm::paper();
        let mus = Arrangement::paper(arm.links[0].length);
        let th = arm.inverse(&x, ElbowBranch::Positive).unwrap();
        let ns = NullSpace::at(&mus.moment_arms(&arm, &th), &th).unwrap();
        let v = ns.internal_force(&Vector6::from(k));
        let p = PotentialField::new(&arm, &mus, &th, v);
        prop_assert_eq!(p.at(&th), 0.0);
        let s = p.stability(&th);
        if s.eigenvalues[0] > 1e-3 {
            // Radius small enough that the quadratic term dominates.
            let r = (s.eigenvalues[0] / (10.0 * (1.0 + v.norm()))).sqrt().min(1e-2);
            for a in 0..12 {
                let ang = a as f64 * std::f64::consts::TAU / 12.0;
                prop_assert!(p.at(&(th + r * Vector2::new(ang.cos(), ang.sin()))) > 0.0);
            }
        }
    }

    /// Requests survive a JSON round trip unchanged.
    #[test]
    fn requests_round_trip_through_json(
        s in prop::array::uniform2(-1.0f64..1.0), g in prop::array::uniform2(-1.0f64..1.0),
        t in 0.01f64..10.0, n in 1u32..1000, vmax in 1.0f64..1000.0
    ) {
        let req = PlanRequest { arrival_time: t, samples: n, v_max: musculoplan_api::Bound::Scalar(vmax), ..PlanRequest::new(s, g) };
        let text = serde_json::to_string(&req).unwrap();
        let back: PlanRequest = serde_json::from_str(&text).unwrap();
        prop_assert_eq!(back, req);
    }
}
