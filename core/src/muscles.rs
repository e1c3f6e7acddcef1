//! The six straight-line muscles (paper Fig. 1, Eqs. 1–3) and the default
//! arrangement reconstructed from Table 2 (docs/model.md §6).
//!
//! A muscle runs from an *origin* on a proximal body to an *insertion* on a
//! distal body; bodies are 0 = base, 1 = link 1 (frame at the shoulder,
//! rotated by θ1), 2 = link 2 (frame at the elbow, rotated by θ1 + θ2).
//! Its length is `q_j = |insertion − origin|` (Eq. 1) and its tension pulls
//! the two points together, so the joint torque is `τ = W α` with
//! `W = −(∂q/∂θ)ᵀ` (Eqs. 2–3).

use nalgebra::{Matrix2, SMatrix, SVector, Vector2, Vector6};

use crate::arm::{Arm, Pose};
use crate::error::ModelError;

/// `W(θ)`: 2 joints × 6 muscles.
pub type Matrix2x6 = SMatrix<f64, 2, 6>;

/// Shortest muscle we accept \[m\]: a zero-length wire has no pull direction.
pub const MIN_LENGTH: f64 = 1e-4;

/// Number of attachment coordinates: four per muscle (origin x, y and
/// insertion x, y in their body frames), m1..m6.
pub const ATTACHMENT_COORDINATES: usize = 24;

/// The attachment coordinates of an arrangement, muscle j in entries
/// `4j..4j+4`: origin x, origin y, insertion x, insertion y, each in its
/// body's frame \[m\] (the order [`Arrangement::moment_arm_gradients`]
/// differentiates in).
pub type Coordinates = SVector<f64, ATTACHMENT_COORDINATES>;

/// The name of attachment coordinate `i` of [`Coordinates`]:
/// `m3.origin.x` for muscle m3's origin, first coordinate (`along`).
pub fn coordinate_name(i: usize) -> String {
    let end = if i % 4 < 2 { "origin" } else { "insertion" };
    let axis = if i.is_multiple_of(2) { "x" } else { "y" };
    format!("m{}.{end}.{axis}", i / 4 + 1)
}

/// Largest attachment coordinate we accept \[m\]; anything larger is a unit
/// mistake (millimetres sent as metres), not a rig.
pub const MAX_COORDINATE: f64 = 10.0;

/// The rigid bodies a muscle can attach to.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Body {
    /// The fixed base (world frame).
    Base = 0,
    /// Link 1 (upper arm).
    Link1 = 1,
    /// Link 2 (forearm).
    Link2 = 2,
}

impl Body {
    /// From the wire's body number.
    pub fn from_index(index: u8) -> Option<Body> {
        match index {
            0 => Some(Body::Base),
            1 => Some(Body::Link1),
            2 => Some(Body::Link2),
            _ => None,
        }
    }
}

/// A point fixed on a body, `[along, perpendicular]` in the body's frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Attachment {
    /// The body the point is fixed on.
    pub body: Body,
    /// Coordinates in that body's frame \[m\].
    pub at: Vector2<f64>,
}

/// One muscle (wire).
#[derive(Debug, Clone, PartialEq)]
pub struct Muscle {
    /// Display name (`m1`..`m6` by default).
    pub name: String,
    /// Proximal attachment.
    pub origin: Attachment,
    /// Distal attachment.
    pub insertion: Attachment,
}

/// The six muscles, in the order m1..m6 of Fig. 1: shoulder flexor/extensor,
/// elbow flexor/extensor, biarticular flexor/extensor.
#[derive(Debug, Clone, PartialEq)]
pub struct Arrangement {
    /// m1..m6.
    pub muscles: [Muscle; 6],
}

/// The bodies each muscle must span (origin body, insertion body).
pub const ROLES: [(Body, Body); 6] = [
    (Body::Base, Body::Link1),
    (Body::Base, Body::Link1),
    (Body::Link1, Body::Link2),
    (Body::Link1, Body::Link2),
    (Body::Base, Body::Link2),
    (Body::Base, Body::Link2),
];

/// `perp(r)`: `r` rotated by +90°, i.e. `∂(R(φ) r)/∂φ` for a point `r`
/// rotating about the origin.
fn perp(r: Vector2<f64>) -> Vector2<f64> {
    Vector2::new(-r[1], r[0])
}

/// The rotations of a pose, evaluated once for every attachment point:
/// `R(θ1)`, `R(θ1 + θ2)` and the elbow. The trigonometry is most of the cost
/// of `q(θ)` and `W(θ)` (two sines and cosines per pose instead of one pair
/// per point); it comes from the shared [`Pose`], whose calls are exactly
/// those a per-point evaluation makes, so the results are bit-for-bit the
/// same.
struct Frames {
    /// `(sin φ, cos φ)` of each body's rotation φ: 0, θ1 and θ1 + θ2.
    rotations: [(f64, f64); 3],
    /// The elbow, origin of body 2.
    elbow: Vector2<f64>,
}

impl Frames {
    fn new(arm: &Arm, pose: &Pose) -> Self {
        Frames {
            // The base's entry is never used for a position (a base point is
            // its own coordinates); it only keeps the lookup free of branches.
            rotations: [(0.0, 1.0), pose.r1, pose.r12],
            elbow: arm.elbow_at(pose),
        }
    }

    /// World position `p` of a point `at` on `body`, and its offset `rel`
    /// from the joint that carries the body (the point rotated by the body's
    /// angle; unused for the base).
    #[inline(always)]
    fn place(&self, body: Body, at: &Vector2<f64>) -> (Vector2<f64>, Vector2<f64>) {
        let (s, c) = self.rotations[body as usize];
        let rel = Matrix2::new(c, -s, s, c) * at;
        let p = match body {
            Body::Base => *at,
            Body::Link1 => rel,
            Body::Link2 => self.elbow + rel,
        };
        (p, rel)
    }

    /// Column `j` of `W = −(∂q/∂θ)ᵀ` (Eq. 2) for muscle `m`, whose origin
    /// and insertion are on `bodies`: its moment arm about each joint, the
    /// (negated) projection of the insertion's velocity relative to the
    /// origin onto the unit pull direction. Exactly zero for a joint the
    /// muscle does not cross, and for a wire of (near) zero length, which has
    /// no pull direction (pose checks refuse such poses before planning).
    ///
    /// For a joint it crosses, the origin is at rest (it sits proximal to
    /// the joint), so the relative velocity is that of the insertion alone:
    /// `perp(p)` about the shoulder, `perp(rel)` about the elbow
    /// ([`Frames::point`]). The column is returned whole, never stored entry
    /// by entry, so that it stays in registers: a store of each entry and a
    /// load of both stalls the store forwarding, in what is the inner loop of
    /// the dynamics.
    #[inline(always)]
    fn moment_arm(&self, m: &Muscle, bodies: (Body, Body)) -> Vector2<f64> {
        let (o, _) = self.place(bodies.0, &m.origin.at);
        let (i, rel) = self.place(bodies.1, &m.insertion.at);
        let r = i - o;
        let q = r.norm();
        if q < MIN_LENGTH {
            return Vector2::zeros();
        }
        let u = r / q;
        let (w0, w1) = (-u.dot(&perp(i)), -u.dot(&perp(rel)));
        Vector2::new(
            if spans(bodies, 0) { w0 } else { 0.0 },
            if spans(bodies, 1) { w1 } else { 0.0 },
        )
    }

    /// All six columns of `W`. Every validated arrangement has the bodies of
    /// [`ROLES`]; for those they are passed as constants, so that the
    /// branching on them is compiled away (a tenth of the cost of a
    /// simulation). Any other arrangement takes its own bodies: the same
    /// arithmetic, decided at run time.
    #[inline(always)]
    fn moment_arms(&self, muscles: &[Muscle; 6]) -> [Vector2<f64>; 6] {
        let m = muscles;
        if m.iter().zip(&ROLES).all(|(m, &roles)| bodies(m) == roles) {
            [
                self.moment_arm(&m[0], ROLES[0]),
                self.moment_arm(&m[1], ROLES[1]),
                self.moment_arm(&m[2], ROLES[2]),
                self.moment_arm(&m[3], ROLES[3]),
                self.moment_arm(&m[4], ROLES[4]),
                self.moment_arm(&m[5], ROLES[5]),
            ]
        } else {
            let mut columns = [Vector2::zeros(); 6];
            for (w, m) in columns.iter_mut().zip(m) {
                *w = self.moment_arm(m, bodies(m));
            }
            columns
        }
    }

    /// World position of a point on a body, with its first and second
    /// derivatives. Inlined so that callers needing only `p` (or `p` and
    /// `∂p/∂θ`) do not compute the rest.
    #[inline(always)]
    fn point(&self, a: &Attachment) -> PointKinematics {
        let zero = Vector2::zeros();
        let (p, rel) = self.place(a.body, &a.at);
        match a.body {
            Body::Base => PointKinematics {
                p,
                d: [zero; 2],
                dd: [[zero; 2]; 2],
            },
            // Rotation about the shoulder: ∂p/∂θ1 = perp(p), ∂²p/∂θ1² = −p.
            Body::Link1 => PointKinematics {
                p,
                d: [perp(p), zero],
                dd: [[-p, zero], [zero, zero]],
            },
            // θ1 rotates the point about the shoulder, θ2 about the elbow;
            // every second derivative is −(p − centre) of the inner rotation.
            Body::Link2 => PointKinematics {
                p,
                d: [perp(p), perp(rel)],
                dd: [[-p, -rel], [-rel, -rel]],
            },
        }
    }
}

/// World position of a point on a body, together with its first
/// derivatives `∂p/∂θ_k` (columns) and second derivatives.
struct PointKinematics {
    p: Vector2<f64>,
    d: [Vector2<f64>; 2],
    dd: [[Vector2<f64>; 2]; 2],
}

/// Whether muscle `m` crosses joint `k` (0 = shoulder, 1 = elbow): only
/// then does `q` depend on `θ_k`. Joints it does not cross move both ends
/// rigidly together, so their entries are exactly zero (not round-off).
fn crosses(m: &Muscle, k: usize) -> bool {
    spans(bodies(m), k)
}

/// `(origin body, insertion body)` of a muscle.
fn bodies(m: &Muscle) -> (Body, Body) {
    (m.origin.body, m.insertion.body)
}

/// Whether a muscle between `bodies` crosses joint `k` ([`crosses`]).
#[inline(always)]
fn spans(bodies: (Body, Body), k: usize) -> bool {
    (bodies.0 as usize) <= k && k < (bodies.1 as usize)
}

impl Arrangement {
    /// The default arrangement: docs/model.md §6's reconstruction of Table 2
    /// (`a` = 120 mm, `d` = 20 mm, `h` = 50 mm, `s` = 10 mm). `l1` is the
    /// length of link 1 (the elbow muscles' origin sits `a` back from the
    /// elbow).
    pub fn paper(l1: f64) -> Self {
        let (a, d, h, s) = (0.120, 0.020, 0.050, 0.010);
        let m = |name: &str, ob, o: [f64; 2], ib, i: [f64; 2]| Muscle {
            name: name.to_string(),
            origin: Attachment {
                body: ob,
                at: Vector2::from(o),
            },
            insertion: Attachment {
                body: ib,
                at: Vector2::from(i),
            },
        };
        use Body::{Base, Link1, Link2};
        Arrangement {
            muscles: [
                m("m1", Base, [-a, -d], Link1, [d, s]),
                m("m2", Base, [a, -d], Link1, [d, -s]),
                m("m3", Link1, [l1 - a, -s], Link2, [d, s]),
                m("m4", Link1, [l1 - a, -s], Link2, [-d, -s]),
                m("m5", Base, [-h, s], Link2, [h, d]),
                m("m6", Base, [h, s], Link2, [-h, d]),
            ],
        }
    }

    /// The 24 attachment coordinates ([`Coordinates`]).
    pub fn coordinates(&self) -> Coordinates {
        Coordinates::from_fn(|i, _| {
            let m = &self.muscles[i / 4];
            let end = if i % 4 < 2 { &m.origin } else { &m.insertion };
            end.at[i % 2]
        })
    }

    /// This arrangement with its attachment points moved to `p`
    /// ([`Coordinates`]); names and bodies are kept.
    pub fn with_coordinates(&self, p: &Coordinates) -> Arrangement {
        let mut out = self.clone();
        for (j, m) in out.muscles.iter_mut().enumerate() {
            m.origin.at = Vector2::new(p[4 * j], p[4 * j + 1]);
            m.insertion.at = Vector2::new(p[4 * j + 2], p[4 * j + 3]);
        }
        out
    }

    /// Static checks: finite coordinates of a sane size, and each muscle
    /// spanning the bodies of its role (Fig. 1). Pose-dependent checks
    /// (non-zero length, moment-arm signs) are [`Arrangement::check_pose`].
    pub fn validate(&self) -> Result<(), ModelError> {
        for (j, (muscle, &(ob, ib))) in self.muscles.iter().zip(ROLES.iter()).enumerate() {
            for (what, att) in [("origin", &muscle.origin), ("insertion", &muscle.insertion)] {
                if !att
                    .at
                    .iter()
                    .all(|c| c.is_finite() && c.abs() <= MAX_COORDINATE)
                {
                    return Err(ModelError::InvalidMuscle {
                        muscle: j,
                        reason: format!(
                            "{what} coordinates must be finite and within ±{MAX_COORDINATE} m"
                        ),
                    });
                }
            }
            if muscle.origin.body != ob || muscle.insertion.body != ib {
                return Err(ModelError::InvalidMuscle {
                    muscle: j,
                    reason: format!(
                        "must run from body {} to body {} (got {} to {})",
                        ob as u8, ib as u8, muscle.origin.body as u8, muscle.insertion.body as u8
                    ),
                });
            }
        }
        Ok(())
    }

    /// Checks that no muscle has (near) zero length at `theta`, where its
    /// pull direction and hence `W` would be undefined.
    pub fn check_pose(&self, arm: &Arm, theta: &Vector2<f64>) -> Result<(), ModelError> {
        let q = self.lengths(arm, theta);
        match q.iter().position(|&l| l < MIN_LENGTH) {
            Some(j) => Err(ModelError::InvalidMuscle {
                muscle: j,
                reason: format!(
                    "has length {:.2e} m at θ = [{:.4}, {:.4}] (its attachment points meet)",
                    q[j], theta[0], theta[1]
                ),
            }),
            None => Ok(()),
        }
    }

    /// World positions `(origin, insertion)` of each muscle's two
    /// attachment points at pose `theta`, m1..m6 \[m\]: the straight wire of
    /// Eq. (1) runs between them (for drawing the arm, Fig. 1).
    pub fn endpoints(&self, arm: &Arm, theta: &Vector2<f64>) -> [(Vector2<f64>, Vector2<f64>); 6] {
        let f = Frames::new(arm, &Pose::new(theta));
        std::array::from_fn(|j| {
            let m = &self.muscles[j];
            (f.point(&m.origin).p, f.point(&m.insertion).p)
        })
    }

    /// Muscle lengths `q = g(θ)`, Eq. (1).
    pub fn lengths(&self, arm: &Arm, theta: &Vector2<f64>) -> Vector6<f64> {
        let f = Frames::new(arm, &Pose::new(theta));
        Vector6::from_fn(|j, _| {
            let m = &self.muscles[j];
            (f.point(&m.insertion).p - f.point(&m.origin).p).norm()
        })
    }

    /// Moment-arm matrix `W(θ) = −(∂q/∂θ)ᵀ` of Eq. (2), so that `τ = Wα`
    /// (Eq. 3). Column `j` is muscle j's moment arm about each joint: the
    /// (negated) projection of the insertion's velocity relative to the
    /// origin onto the unit pull direction.
    pub fn moment_arms(&self, arm: &Arm, theta: &Vector2<f64>) -> Matrix2x6 {
        self.moment_arms_at(arm, &Pose::new(theta))
    }

    /// [`Arrangement::moment_arms`] from the pose's shared trigonometry.
    pub fn moment_arms_at(&self, arm: &Arm, pose: &Pose) -> Matrix2x6 {
        Matrix2x6::from_columns(&Frames::new(arm, pose).moment_arms(&self.muscles))
    }

    /// The joint torque `τ = W(θ)α` of Eq. (3) at `pose` [N m], without
    /// building `W`: the sum `Σ_j α_j w_j` in muscle order, the same products
    /// added in the same order as `moment_arms(θ) * tension`, so the same
    /// value (up to the sign of an exactly zero torque).
    #[inline]
    pub fn torque_at(&self, arm: &Arm, pose: &Pose, tension: &Vector6<f64>) -> Vector2<f64> {
        let columns = Frames::new(arm, pose).moment_arms(&self.muscles);
        let mut tau = Vector2::zeros();
        for (w, alpha) in columns.iter().zip(tension.iter()) {
            tau += w * *alpha;
        }
        tau
    }

    /// Hessians `∇²q_j(θ)` of each muscle length (exact second derivative
    /// of `|r(θ)|`): `(r_k·r_l − (u·r_k)(u·r_l))/q + u·r_kl`.
    pub fn length_hessians(&self, arm: &Arm, theta: &Vector2<f64>) -> [Matrix2<f64>; 6] {
        let f = Frames::new(arm, &Pose::new(theta));
        std::array::from_fn(|j| {
            let m = &self.muscles[j];
            let o = f.point(&m.origin);
            let i = f.point(&m.insertion);
            let r = i.p - o.p;
            let q = r.norm();
            if q < MIN_LENGTH {
                return Matrix2::zeros();
            }
            let u = r / q;
            let rk = [i.d[0] - o.d[0], i.d[1] - o.d[1]];
            Matrix2::from_fn(|k, l| {
                if !(crosses(m, k) && crosses(m, l)) {
                    return 0.0;
                }
                let rkl = i.dd[k][l] - o.dd[k][l];
                (rk[k].dot(&rk[l]) - u.dot(&rk[k]) * u.dot(&rk[l])) / q + u.dot(&rkl)
            })
        })
    }

    /// Derivatives of each moment-arm column with respect to the muscle's
    /// own attachment coordinates, `∂w_j/∂p_j` (2 joints × 4), with
    /// `p_j = [origin x, origin y, insertion x, insertion y]` in their body
    /// frames (docs/model.md §19). Exact: the moment arm of Eq. (2) is
    /// `w_k = −u·r_k` with `r = p_ins − p_org` (Eq. 1), `u = r/q` and
    /// `r_k = ∂r/∂θ_k`; a body point `c + R a` gives `∂r/∂a_ins = R_ins`,
    /// `∂r/∂a_org = −R_org`, and `∂r_k/∂a = ±P R` (P the +90° rotation) for
    /// an end that turns with joint k, so
    ///
    /// `∂w_k/∂a_ins = −r_kᵀ (I − u uᵀ) R_ins / q − [ins turns with k] uᵀ P R_ins`,
    /// `∂w_k/∂a_org = +r_kᵀ (I − u uᵀ) R_org / q + [org turns with k] uᵀ P R_org`.
    ///
    /// Rows of joints the muscle does not cross are exactly zero (their
    /// `w_k` is identically zero, Eq. 3), as is a wire of (near) zero length.
    /// Tested against central differences of [`Arrangement::moment_arms`].
    pub fn moment_arm_gradients(&self, arm: &Arm, theta: &Vector2<f64>) -> [SMatrix<f64, 2, 4>; 6] {
        let f = Frames::new(arm, &Pose::new(theta));
        let rotation = |body: Body| {
            let (s, c) = f.rotations[body as usize];
            Matrix2::new(c, -s, s, c)
        };
        let quarter = Matrix2::new(0.0, -1.0, 1.0, 0.0);
        std::array::from_fn(|j| {
            let m = &self.muscles[j];
            let mut g = SMatrix::<f64, 2, 4>::zeros();
            let o = f.point(&m.origin);
            let i = f.point(&m.insertion);
            let r = i.p - o.p;
            let q = r.norm();
            if q < MIN_LENGTH {
                return g;
            }
            let u = r / q;
            let proj = (Matrix2::identity() - u * u.transpose()) / q;
            let (r_org, r_ins) = (rotation(m.origin.body), rotation(m.insertion.body));
            let turns = |body: Body, k: usize| (body as usize) > k;
            for k in 0..2 {
                if !crosses(m, k) {
                    continue;
                }
                let rk = i.d[k] - o.d[k];
                let lever = (proj * rk).transpose();
                let mut d_org = lever * r_org;
                if turns(m.origin.body, k) {
                    d_org += u.transpose() * quarter * r_org;
                }
                let mut d_ins = -lever * r_ins;
                if turns(m.insertion.body, k) {
                    d_ins -= u.transpose() * quarter * r_ins;
                }
                g.fixed_view_mut::<1, 2>(k, 0).copy_from(&d_org);
                g.fixed_view_mut::<1, 2>(k, 2).copy_from(&d_ins);
            }
            g
        })
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::arm::ElbowBranch;

    /// Joint poses covering the paper's workspace: the Fig. 4 segment and the
    /// disc of radius 0.15 m around [−0.2, 0.3] (docs/model.md §6).
    pub(crate) fn workspace_poses(arm: &Arm) -> Vec<Vector2<f64>> {
        let mut pts = Vec::new();
        for i in 0..=40 {
            let s = i as f64 / 40.0;
            pts.push(Vector2::new(0.2, 0.4) + s * Vector2::new(-0.4, -0.2));
        }
        for ri in 0..=6 {
            for ai in 0..24 {
                let r = 0.15 * ri as f64 / 6.0;
                let a = std::f64::consts::TAU * ai as f64 / 24.0;
                pts.push(Vector2::new(-0.2 + r * a.cos(), 0.3 + r * a.sin()));
            }
        }
        pts.iter()
            .map(|x| arm.inverse(x, ElbowBranch::Positive).unwrap())
            .collect()
    }

    fn random_poses() -> Vec<Vector2<f64>> {
        // A fixed low-discrepancy sweep over both joints.
        (0..200)
            .map(|k| {
                let a = (k as f64 * 0.618_033_988_75).fract();
                let b = (k as f64 * 0.754_877_666_2).fract();
                Vector2::new(-3.1 + 6.2 * a, -2.8 + 5.6 * b)
            })
            .collect()
    }

    #[test]
    fn analytic_w_matches_central_differences_of_q() {
        let arm = Arm::paper();
        let mus = Arrangement::paper(arm.links[0].length);
        let h = 1e-6;
        for th in random_poses() {
            let w = mus.moment_arms(&arm, &th);
            for k in 0..2 {
                let mut e = Vector2::zeros();
                e[k] = h;
                let fd = -(mus.lengths(&arm, &(th + e)) - mus.lengths(&arm, &(th - e))) / (2.0 * h);
                for j in 0..6 {
                    let err = (fd[j] - w[(k, j)]).abs();
                    assert!(
                        err <= 1e-7 * w[(k, j)].abs().max(1e-3),
                        "θ={th:?} k={k} j={j}: {} vs {}",
                        fd[j],
                        w[(k, j)]
                    );
                }
            }
        }
    }

    #[test]
    fn analytic_attachment_gradients_match_central_differences_of_w() {
        let arm = Arm::paper();
        let mus = Arrangement::paper(arm.links[0].length);
        let h = 1e-6;
        let mut poses = workspace_poses(&arm);
        poses.extend(random_poses());
        let mut worst: f64 = 0.0;
        for th in poses {
            let g = mus.moment_arm_gradients(&arm, &th);
            for j in 0..6 {
                for c in 0..4 {
                    let shifted = |d: f64| {
                        let mut m = mus.clone();
                        let a = if c < 2 {
                            &mut m.muscles[j].origin
                        } else {
                            &mut m.muscles[j].insertion
                        };
                        a.at[c % 2] += d;
                        m.moment_arms(&arm, &th)
                    };
                    let fd = (shifted(h) - shifted(-h)) / (2.0 * h);
                    // Only muscle j's column depends on its own attachments.
                    for other in (0..6).filter(|&o| o != j) {
                        assert_eq!(fd.column(other).norm(), 0.0);
                    }
                    for k in 0..2 {
                        let (num, exact) = (fd[(k, j)], g[j][(k, c)]);
                        let rel = (num - exact).abs() / exact.abs().max(1e-3);
                        worst = worst.max(rel);
                        assert!(
                            rel < 1e-6,
                            "θ={th:?} m{} coordinate {c} joint {k}: {num} vs {exact}",
                            j + 1
                        );
                        if !crosses(&mus.muscles[j], k) {
                            assert_eq!(exact, 0.0);
                        }
                    }
                }
            }
        }
        assert!(
            worst > 0.0 && worst < 1e-6,
            "worst relative error {worst:e}"
        );
    }

    /// `q`, `W` and `∇²q` evaluated point by point, each attachment
    /// computing its own sines and cosines: the reference that the code
    /// hoisting them out of the muscle loop through [`Frames`] must
    /// reproduce.
    pub(crate) mod per_point {
        use super::super::*;

        fn point_kinematics(arm: &Arm, a: &Attachment, theta: &Vector2<f64>) -> PointKinematics {
            let zero = Vector2::zeros();
            match a.body {
                Body::Base => PointKinematics {
                    p: a.at,
                    d: [zero; 2],
                    dd: [[zero; 2]; 2],
                },
                Body::Link1 => {
                    let (s, c) = theta[0].sin_cos();
                    let p = Matrix2::new(c, -s, s, c) * a.at;
                    PointKinematics {
                        p,
                        d: [perp(p), zero],
                        dd: [[-p, zero], [zero, zero]],
                    }
                }
                Body::Link2 => {
                    let (s, c) = (theta[0] + theta[1]).sin_cos();
                    let e = arm.elbow(theta);
                    let rel = Matrix2::new(c, -s, s, c) * a.at;
                    let p = e + rel;
                    PointKinematics {
                        p,
                        d: [perp(p), perp(rel)],
                        dd: [[-p, -rel], [-rel, -rel]],
                    }
                }
            }
        }

        pub fn lengths(mus: &Arrangement, arm: &Arm, theta: &Vector2<f64>) -> Vector6<f64> {
            Vector6::from_fn(|j, _| {
                let m = &mus.muscles[j];
                (point_kinematics(arm, &m.insertion, theta).p
                    - point_kinematics(arm, &m.origin, theta).p)
                    .norm()
            })
        }

        pub fn moment_arms(mus: &Arrangement, arm: &Arm, theta: &Vector2<f64>) -> Matrix2x6 {
            let mut w = Matrix2x6::zeros();
            for (j, m) in mus.muscles.iter().enumerate() {
                let o = point_kinematics(arm, &m.origin, theta);
                let i = point_kinematics(arm, &m.insertion, theta);
                let r = i.p - o.p;
                let q = r.norm();
                if q < MIN_LENGTH {
                    continue;
                }
                let u = r / q;
                for k in (0..2).filter(|&k| crosses(m, k)) {
                    w[(k, j)] = -u.dot(&(i.d[k] - o.d[k]));
                }
            }
            w
        }

        pub fn length_hessians(
            mus: &Arrangement,
            arm: &Arm,
            theta: &Vector2<f64>,
        ) -> [Matrix2<f64>; 6] {
            std::array::from_fn(|j| {
                let m = &mus.muscles[j];
                let o = point_kinematics(arm, &m.origin, theta);
                let i = point_kinematics(arm, &m.insertion, theta);
                let r = i.p - o.p;
                let q = r.norm();
                if q < MIN_LENGTH {
                    return Matrix2::zeros();
                }
                let u = r / q;
                let rk = [i.d[0] - o.d[0], i.d[1] - o.d[1]];
                Matrix2::from_fn(|k, l| {
                    if !(crosses(m, k) && crosses(m, l)) {
                        return 0.0;
                    }
                    let rkl = i.dd[k][l] - o.dd[k][l];
                    (rk[k].dot(&rk[l]) - u.dot(&rk[k]) * u.dot(&rk[l])) / q + u.dot(&rkl)
                })
            })
        }
    }

    /// Tension `n` of a fixed sweep: 0 to 500 N per muscle, some muscles
    /// slack (exactly 0 N) and some nearly so (as an interior-point solution
    /// leaves them).
    fn tensions(n: usize) -> Vector6<f64> {
        Vector6::from_fn(|j, _| {
            let x = ((n * 6 + j) as f64 * 0.618_033_988_75).fract();
            match (n + j) % 7 {
                0 => 0.0,
                1 => 1e-7 * x,
                _ => 500.0 * x,
            }
        })
    }

    #[test]
    fn shared_frames_reproduce_the_per_point_evaluation_exactly() {
        // Hoisting the trigonometry must not change results (the performance
        // targets, docs/benchmarks.md, allow < 1e-12 relative); it reuses the
        // very same sin/cos calls, so it is exact.
        let arm = Arm::paper();
        let mut arrangements = vec![Arrangement::paper(arm.links[0].length)];
        // A rig of its own: every attachment moved, so no coordinate is special.
        let mut custom = Arrangement::paper(arm.links[0].length);
        for (j, m) in custom.muscles.iter_mut().enumerate() {
            m.origin.at += Vector2::new(0.003 * j as f64, -0.002);
            m.insertion.at += Vector2::new(-0.001, 0.004 * j as f64);
        }
        arrangements.push(custom);
        // Bodies other than those of `ROLES` (refused by `validate`, but
        // still evaluated the same way, on the path that decides the bodies
        // at run time): m1 from link 1 to link 2, m3 from the base, m5 from
        // link 2 back to the base (it crosses no joint).
        let mut swapped = Arrangement::paper(arm.links[0].length);
        swapped.muscles[0].origin.body = Body::Link1;
        swapped.muscles[0].insertion.body = Body::Link2;
        swapped.muscles[2].origin.body = Body::Base;
        swapped.muscles[4].origin.body = Body::Link2;
        swapped.muscles[4].insertion.body = Body::Base;
        arrangements.push(swapped);
        let poses: Vec<_> = workspace_poses(&arm)
            .into_iter()
            .chain(random_poses())
            .collect();
        assert!(poses.len() >= 400);
        for mus in &arrangements {
            for (n, th) in poses.iter().enumerate() {
                // `τ = Wα` without building `W`: the same products summed in
                // the same order as the matrix product (equal up to the sign
                // of an exactly zero torque, which `==` does not tell apart).
                let tension = tensions(n);
                assert_eq!(
                    mus.torque_at(&arm, &Pose::new(th), &tension),
                    per_point::moment_arms(mus, &arm, th) * tension,
                    "{th:?} {tension:?}"
                );
                assert_eq!(mus.lengths(&arm, th), per_point::lengths(mus, &arm, th));
                assert_eq!(
                    mus.moment_arms(&arm, th),
                    per_point::moment_arms(mus, &arm, th)
                );
                assert_eq!(
                    mus.length_hessians(&arm, th),
                    per_point::length_hessians(mus, &arm, th)
                );
            }
        }
    }

    #[test]
    fn analytic_hessians_match_finite_differences_of_w() {
        let arm = Arm::paper();
        let mus = Arrangement::paper(arm.links[0].length);
        let h = 1e-6;
        for th in random_poses() {
            let hs = mus.length_hessians(&arm, &th);
            for l in 0..2 {
                let mut e = Vector2::zeros();
                e[l] = h;
                let dw = -(mus.moment_arms(&arm, &(th + e)) - mus.moment_arms(&arm, &(th - e)))
                    / (2.0 * h);
                for j in 0..6 {
                    for k in 0..2 {
                        assert!((dw[(k, j)] - hs[j][(k, l)]).abs() < 1e-6, "θ={th:?}");
                    }
                    assert_eq!(hs[j][(0, 1)], hs[j][(1, 0)]);
                }
            }
        }
    }

    #[test]
    fn default_moment_arms_keep_their_signs_over_the_paper_workspace() {
        let arm = Arm::paper();
        let mus = Arrangement::paper(arm.links[0].length);
        let mut smallest = f64::INFINITY;
        for th in workspace_poses(&arm) {
            let w = mus.moment_arms(&arm, &th);
            for j in 0..6 {
                let sign = if j % 2 == 0 { 1.0 } else { -1.0 };
                let spans = [ROLES[j].0 == Body::Base, ROLES[j].1 == Body::Link2];
                for (k, &crosses) in spans.iter().enumerate() {
                    if crosses {
                        assert!(
                            sign * w[(k, j)] >= 6e-3,
                            "m{} joint {} at {th:?}: {}",
                            j + 1,
                            k + 1,
                            w[(k, j)]
                        );
                        smallest = smallest.min(sign * w[(k, j)]);
                    } else {
                        assert_eq!(w[(k, j)], 0.0, "m{} must not act on joint {}", j + 1, k + 1);
                    }
                }
            }
        }
        assert!(
            smallest < 0.02,
            "the sweep should reach the small arms: {smallest}"
        );
    }

    #[test]
    fn validation_rejects_wrong_bodies_and_bad_numbers() {
        let arm = Arm::paper();
        let mut mus = Arrangement::paper(arm.links[0].length);
        mus.muscles[2].origin.body = Body::Base;
        let err = mus.validate().unwrap_err();
        assert!(
            matches!(err, ModelError::InvalidMuscle { muscle: 2, .. }),
            "{err}"
        );
        assert!(err.to_string().contains("m3"));
        let mut mus = Arrangement::paper(arm.links[0].length);
        mus.muscles[5].insertion.at[1] = f64::INFINITY;
        assert!(matches!(
            mus.validate(),
            Err(ModelError::InvalidMuscle { muscle: 5, .. })
        ));
    }

    #[test]
    fn endpoints_are_the_attachment_points_rotated_with_their_bodies() {
        let arm = Arm::paper();
        let (l1, l2) = (arm.links[0].length, arm.links[1].length);
        let mus = Arrangement::paper(l1);
        // θ1 = 90°, θ2 = 90°: link 1 points along +y, link 2 along −x, so a
        // body point [along, perp] is at (−perp, along) on link 1 and at
        // (−along, l1 − perp) on link 2 — worked out by hand, not by the
        // rotation code under test.
        let theta = Vector2::new(std::f64::consts::FRAC_PI_2, std::f64::consts::FRAC_PI_2);
        let world = |a: &Attachment| match a.body {
            Body::Base => a.at,
            Body::Link1 => Vector2::new(-a.at[1], a.at[0]),
            Body::Link2 => Vector2::new(-a.at[0], l1 - a.at[1]),
        };
        let ends = mus.endpoints(&arm, &theta);
        for (j, m) in mus.muscles.iter().enumerate() {
            assert!(
                (ends[j].0 - world(&m.origin)).norm() < 1e-12,
                "m{} origin",
                j + 1
            );
            assert!(
                (ends[j].1 - world(&m.insertion)).norm() < 1e-12,
                "m{} insertion",
                j + 1
            );
        }
        // m3's origin is `a` = 0.12 m back from the elbow along link 1.
        assert!((ends[2].0 - Vector2::new(0.010, l1 - 0.120)).norm() < 1e-12);
        assert!((arm.forward(&theta) - Vector2::new(-l2, l1)).norm() < 1e-12);
        // At any pose the wire between the endpoints has the length of Eq. (1).
        for th in random_poses() {
            let q = mus.lengths(&arm, &th);
            for (j, (o, i)) in mus.endpoints(&arm, &th).iter().enumerate() {
                assert!(((i - o).norm() - q[j]).abs() < 1e-14);
            }
        }
    }

    #[test]
    fn coordinates_round_trip_in_the_order_of_the_gradients() {
        let arm = Arm::paper();
        let mus = Arrangement::paper(arm.links[0].length);
        let p = mus.coordinates();
        assert_eq!(mus.with_coordinates(&p), mus);
        // m3's insertion x is coordinate 4·2 + 2.
        assert_eq!(p[10], mus.muscles[2].insertion.at[0]);
        assert_eq!(coordinate_name(10), "m3.insertion.x");
        assert_eq!(coordinate_name(1), "m1.origin.y");
        let mut q = p;
        q[23] += 1e-3;
        let moved = mus.with_coordinates(&q);
        assert_eq!(moved.muscles[5].insertion.at[1], p[23] + 1e-3);
        assert_eq!(moved.coordinates(), q);
    }

    #[test]
    fn zero_length_muscle_is_refused_at_the_pose() {
        let arm = Arm::paper();
        let mut mus = Arrangement::paper(arm.links[0].length);
        // Put m1's origin where its insertion is at θ1 = 0.
        mus.muscles[0].origin.at = mus.muscles[0].insertion.at;
        let err = mus.check_pose(&arm, &Vector2::new(0.0, 1.0)).unwrap_err();
        assert!(matches!(err, ModelError::InvalidMuscle { muscle: 0, .. }));
        assert!(mus.check_pose(&arm, &Vector2::new(0.5, 1.0)).is_ok());
    }
}
