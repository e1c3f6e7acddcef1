//! The four directions no rest pose can determine.
//!
//! A single-joint muscle's length depends only on where its two
//! attachments are relative to the joint it crosses: turning both about
//! that joint by the same angle α, the origin in its body's frame and the
//! insertion in its own, gives `q(θ) = |R(θ)a − o| = |R(θ)R(α)a − R(α)o|`
//! at every pose (Eq. 1), hence the same `W(θ)` (Eq. 2) and the same rest
//! points. m1..m4 each have such an angle, so 4 of the 24 coordinates are
//! unobservable from any measurement of poses and tensions, and equally
//! irrelevant to any plan.
//!
//! The orbit is a circle, not a line: a fit that moves along its tangent
//! leaves it by the square of the step, and with precise data the valley of
//! the cost is too narrow and curved for Levenberg–Marquardt to follow. The
//! fit therefore turns every candidate to the point of its orbit nearest the
//! prior mean ([`nearest_on_orbits`]): that changes no residual and never
//! increases the prior's penalty, and at the answer it is exactly where the
//! prior puts the unobservable angles.

use nalgebra::{Matrix2, Vector2};

use crate::arm::Arm;
use crate::muscles::{Arrangement, Body, Coordinates};

/// Where the joint a single-joint muscle crosses sits in the frames of its
/// origin and insertion bodies, or `None` for a muscle crossing two joints
/// (m5, m6), whose attachments have no such freedom.
fn joint(arm: &Arm, origin: Body, insertion: Body) -> Option<(Vector2<f64>, Vector2<f64>)> {
    // Body k + 1's frame has its origin at joint k (docs/model.md §2).
    match (origin, insertion) {
        (Body::Base, Body::Link1) => Some((Vector2::zeros(), Vector2::zeros())),
        (Body::Link1, Body::Link2) => {
            Some((Vector2::new(arm.links[0].length, 0.0), Vector2::zeros()))
        }
        _ => None,
    }
}

/// How many of the arrangement's muscles cross a single joint, each with
/// one turn no rest pose determines.
pub fn turns(arm: &Arm, template: &Arrangement) -> usize {
    template
        .muscles
        .iter()
        .filter(|m| joint(arm, m.origin.body, m.insertion.body).is_some())
        .count()
}

/// `p` with each single-joint muscle's origin and insertion turned together
/// about its joint by the angle that brings them closest (in least squares)
/// to their coordinates in `reference`: `α = atan2(Σ xᵢ × yᵢ, Σ xᵢ · yᵢ)`
/// over the two attachments, `x` in `p` and `y` in `reference`, both
/// relative to the joint. Muscle lengths, `W` and every rest point are those
/// of `p`.
pub fn nearest_on_orbits(
    arm: &Arm,
    template: &Arrangement,
    p: &Coordinates,
    reference: &Coordinates,
) -> Coordinates {
    let mut out = *p;
    for (j, m) in template.muscles.iter().enumerate() {
        let Some(centres) = joint(arm, m.origin.body, m.insertion.body) else {
            continue;
        };
        let at =
            |q: &Coordinates, end: usize| Vector2::new(q[4 * j + 2 * end], q[4 * j + 2 * end + 1]);
        let centre = |end: usize| if end == 0 { centres.0 } else { centres.1 };
        let (mut dot, mut cross) = (0.0, 0.0);
        for end in 0..2 {
            let x = at(p, end) - centre(end);
            let y = at(reference, end) - centre(end);
            dot += x.dot(&y);
            cross += x[0] * y[1] - x[1] * y[0];
        }
        let (s, c) = cross.atan2(dot).sin_cos();
        let turn = Matrix2::new(c, -s, s, c);
        for end in 0..2 {
            let turned = centre(end) + turn * (at(p, end) - centre(end));
            out[4 * j + 2 * end] = turned[0];
            out[4 * j + 2 * end + 1] = turned[1];
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::arm::ElbowBranch;

    #[test]
    fn turning_a_single_joint_muscle_about_its_joint_changes_no_length() {
        let arm = Arm::paper();
        let nominal = Arrangement::paper(arm.links[0].length);
        let p0 = nominal.coordinates();
        // Turn m1..m4 by different angles by hand, then let the projection
        // turn them back.
        let mut p = p0;
        for (j, alpha) in [0.03, -0.02, 0.05, 0.01].into_iter().enumerate() {
            let (s, c) = f64::sin_cos(alpha);
            let turn = Matrix2::new(c, -s, s, c);
            let centre = [
                joint(
                    &arm,
                    nominal.muscles[j].origin.body,
                    nominal.muscles[j].insertion.body,
                )
                .unwrap()
                .0,
                Vector2::zeros(),
            ];
            for end in 0..2 {
                let x = Vector2::new(p0[4 * j + 2 * end], p0[4 * j + 2 * end + 1]) - centre[end];
                let y = centre[end] + turn * x;
                p[4 * j + 2 * end] = y[0];
                p[4 * j + 2 * end + 1] = y[1];
            }
        }
        let turned = nominal.with_coordinates(&p);
        for x in [[0.2, 0.4], [-0.2, 0.2], [-0.3, 0.4], [0.0, 0.3]] {
            let th = arm
                .inverse(&Vector2::from(x), ElbowBranch::Positive)
                .unwrap();
            let (q0, q) = (nominal.lengths(&arm, &th), turned.lengths(&arm, &th));
            assert!((q0 - q).amax() < 1e-15, "{x:?}");
            let dw = (nominal.moment_arms(&arm, &th) - turned.moment_arms(&arm, &th)).amax();
            assert!(dw < 1e-15, "{x:?}: {dw:e}");
        }
        assert!((p - p0).amax() > 1e-3);
        let back = nearest_on_orbits(&arm, &nominal, &p, &p0);
        assert!((back - p0).amax() < 1e-15, "{:e}", (back - p0).amax());
        // Biarticular muscles have no such freedom and are left alone.
        let mut q = p0;
        q[16] += 1e-3;
        assert_eq!(nearest_on_orbits(&arm, &nominal, &q, &p0)[16], q[16]);
    }
}
