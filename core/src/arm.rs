//! The planar two-link arm (paper §"Relationship between task and joint
//! spaces", Eqs. 6–9; parameters of Table 1).
//!
//! Conventions (docs/model.md §2): shoulder at the origin, `θ1` from the +x
//! axis, `θ2` relative to link 1, counter-clockwise positive; horizontal
//! plane, so there is no gravity term.

use nalgebra::{Matrix2, Vector2};

use crate::error::ModelError;

/// How close (in metres) a point may come to the edge of the reachable
/// annulus. At the edge `det J = l1 l2 sin θ2 = 0`, so `θ̇ = J⁻¹ẋ` blows up;
/// 1 mm keeps `|sin θ2|` above ≈ 0.1 for the paper's arm.
pub const REACH_MARGIN: f64 = 1e-3;

/// Physical parameters of one link (Table 1).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Link {
    /// Mass `m` \[kg\].
    pub mass: f64,
    /// Length `l` \[m\].
    pub length: f64,
    /// Distance `lg` of the centre of gravity from the proximal joint \[m\].
    pub com: f64,
    /// Moment of inertia `I` about the centre of gravity [kg m²].
    pub inertia: f64,
    /// Joint viscosity `D` [N m s/rad].
    pub viscosity: f64,
}

/// Which of the two inverse-kinematics solutions to take.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ElbowBranch {
    /// `θ2 > 0`: the paper's workspace.
    #[default]
    Positive,
    /// `θ2 < 0`.
    Negative,
}

/// The sines and cosines of one pose `θ`, evaluated once and shared by
/// everything needed there: the kinematics (Eqs. 6–7), `M` and `h` of Eq. (9)
/// and the muscle frames of Eq. (1). The trigonometry is most of the cost of
/// one evaluation of the dynamics; each function still makes exactly the
/// calls it made on its own (`sin`/`cos` of `θ1`, `θ2` and `θ1 + θ2`), so
/// the shared values are bit-for-bit those of the separate evaluations.
/// Functions given only `θ` build a `Pose` and use what they need (the
/// unused calls are pure and compiled away).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pose {
    /// `(sin θ1, cos θ1)`: the rotation of body 1.
    pub r1: (f64, f64),
    /// `(sin θ2, cos θ2)`: the elbow angle, in `M` and `h`.
    pub r2: (f64, f64),
    /// `(sin(θ1 + θ2), cos(θ1 + θ2))`: the rotation of body 2.
    pub r12: (f64, f64),
}

impl Pose {
    /// The trigonometry of the pose `theta = [θ1, θ2]`.
    #[inline]
    pub fn new(theta: &Vector2<f64>) -> Self {
        Pose {
            r1: theta[0].sin_cos(),
            r2: theta[1].sin_cos(),
            r12: (theta[0] + theta[1]).sin_cos(),
        }
    }
}

/// The two-link arm.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Arm {
    /// Link 1 (upper arm) and link 2 (forearm).
    pub links: [Link; 2],
}

impl Arm {
    /// The simulated arm of the paper's Table 1.
    pub fn paper() -> Self {
        Arm {
            links: [
                Link {
                    mass: 1.678,
                    length: 0.315,
                    com: 0.1575,
                    inertia: 0.011,
                    viscosity: 1.0,
                },
                Link {
                    mass: 0.95,
                    length: 0.234,
                    com: 0.117,
                    inertia: 0.004,
                    viscosity: 1.0,
                },
            ],
        }
    }

    /// Checks that every parameter is finite and physically meaningful.
    pub fn validate(&self) -> Result<(), ModelError> {
        for (i, link) in self.links.iter().enumerate() {
            let checks = [
                (
                    "mass",
                    link.mass,
                    link.mass > 0.0,
                    "must be > 0 kg".to_string(),
                ),
                (
                    "length",
                    link.length,
                    link.length > 0.0 && link.length <= 10.0,
                    "must be in (0, 10] m".to_string(),
                ),
                (
                    "com",
                    link.com,
                    link.com >= 0.0 && link.com <= link.length,
                    format!(
                        "must satisfy 0 ≤ com ≤ length = {} m",
                        crate::error::Num(link.length)
                    ),
                ),
                (
                    "inertia",
                    link.inertia,
                    link.inertia >= 0.0,
                    "must be ≥ 0 kg m²".to_string(),
                ),
                (
                    "viscosity",
                    link.viscosity,
                    link.viscosity >= 0.0,
                    "must be ≥ 0 N m s/rad".to_string(),
                ),
            ];
            for (name, value, ok, valid) in checks {
                if !value.is_finite() || !ok {
                    return Err(ModelError::InvalidLink {
                        link: i,
                        parameter: name,
                        value,
                        valid,
                    });
                }
            }
        }
        Ok(())
    }

    fn l1(&self) -> f64 {
        self.links[0].length
    }

    fn l2(&self) -> f64 {
        self.links[1].length
    }

    /// Elbow position: the origin of body 2.
    pub fn elbow(&self, theta: &Vector2<f64>) -> Vector2<f64> {
        self.elbow_at(&Pose::new(theta))
    }

    /// [`Arm::elbow`] from the pose's shared trigonometry.
    pub fn elbow_at(&self, pose: &Pose) -> Vector2<f64> {
        let (s1, c1) = pose.r1;
        self.l1() * Vector2::new(c1, s1)
    }

    /// End-point position, Eq. (6).
    pub fn forward(&self, theta: &Vector2<f64>) -> Vector2<f64> {
        self.forward_at(&Pose::new(theta))
    }

    /// [`Arm::forward`] (Eq. 6) from the pose's shared trigonometry.
    pub fn forward_at(&self, pose: &Pose) -> Vector2<f64> {
        let (s12, c12) = pose.r12;
        self.elbow_at(pose) + self.l2() * Vector2::new(c12, s12)
    }

    /// Closed-form inverse of Eq. (6) on the requested elbow branch.
    ///
    /// Points outside the annulus `|l1 − l2| ≤ r ≤ l1 + l2`, or within
    /// [`REACH_MARGIN`] of its edge (where `J` is singular), are refused.
    pub fn inverse(
        &self,
        x: &Vector2<f64>,
        branch: ElbowBranch,
    ) -> Result<Vector2<f64>, ModelError> {
        let (l1, l2) = (self.l1(), self.l2());
        if !(x[0].is_finite() && x[1].is_finite()) {
            return Err(ModelError::NonFinite { what: "point" });
        }
        let r = x.norm();
        let (inner, outer) = ((l1 - l2).abs() + REACH_MARGIN, l1 + l2 - REACH_MARGIN);
        if r < inner || r > outer {
            return Err(ModelError::Unreachable {
                point: [x[0], x[1]],
                radius: r,
                inner,
                outer,
            });
        }
        let c2 = ((r * r - l1 * l1 - l2 * l2) / (2.0 * l1 * l2)).clamp(-1.0, 1.0);
        let mut t2 = c2.acos();
        if branch == ElbowBranch::Negative {
            t2 = -t2;
        }
        let t1 = x[1].atan2(x[0]) - (l2 * t2.sin()).atan2(l1 + l2 * t2.cos());
        Ok(Vector2::new(t1, t2))
    }

    /// End-point Jacobian `J = ∂x/∂θ`, Eq. (7).
    pub fn jacobian(&self, theta: &Vector2<f64>) -> Matrix2<f64> {
        self.jacobian_at(&Pose::new(theta))
    }

    /// [`Arm::jacobian`] (Eq. 7) from the pose's shared trigonometry.
    pub fn jacobian_at(&self, pose: &Pose) -> Matrix2<f64> {
        let (l1, l2) = (self.l1(), self.l2());
        let (s1, c1) = pose.r1;
        let (s12, c12) = pose.r12;
        Matrix2::new(-l1 * s1 - l2 * s12, -l2 * s12, l1 * c1 + l2 * c12, l2 * c12)
    }

    /// Time derivative of the Jacobian, `J̇(θ, θ̇)`, used in Eq. (8).
    pub fn jacobian_dot(&self, theta: &Vector2<f64>, theta_dot: &Vector2<f64>) -> Matrix2<f64> {
        let (l1, l2) = (self.l1(), self.l2());
        let w1 = theta_dot[0];
        let w12 = theta_dot[0] + theta_dot[1];
        let pose = Pose::new(theta);
        let (s1, c1) = pose.r1;
        let (s12, c12) = pose.r12;
        Matrix2::new(
            -l1 * c1 * w1 - l2 * c12 * w12,
            -l2 * c12 * w12,
            -l1 * s1 * w1 - l2 * s12 * w12,
            -l2 * s12 * w12,
        )
    }

    /// Inertia matrix `M(θ)` of Eq. (9) (docs/model.md §3).
    pub fn mass_matrix(&self, theta: &Vector2<f64>) -> Matrix2<f64> {
        self.mass_matrix_at(&Pose::new(theta))
    }

    /// [`Arm::mass_matrix`] from the pose's shared trigonometry.
    pub fn mass_matrix_at(&self, pose: &Pose) -> Matrix2<f64> {
        let [a, b] = &self.links;
        let c2 = pose.r2.1;
        let m11 = a.mass * a.com * a.com
            + a.inertia
            + b.mass * (a.length * a.length + b.com * b.com + 2.0 * a.length * b.com * c2)
            + b.inertia;
        let m12 = b.mass * (b.com * b.com + a.length * b.com * c2) + b.inertia;
        let m22 = b.mass * b.com * b.com + b.inertia;
        Matrix2::new(m11, m12, m12, m22)
    }

    /// Centrifugal and Coriolis terms `h(θ, θ̇)` of Eq. (9).
    pub fn velocity_terms(&self, theta: &Vector2<f64>, theta_dot: &Vector2<f64>) -> Vector2<f64> {
        self.velocity_terms_at(&Pose::new(theta), theta_dot)
    }

    /// [`Arm::velocity_terms`] from the pose's shared trigonometry.
    pub fn velocity_terms_at(&self, pose: &Pose, theta_dot: &Vector2<f64>) -> Vector2<f64> {
        let [a, b] = &self.links;
        let k = b.mass * a.length * b.com * pose.r2.0;
        let (w1, w2) = (theta_dot[0], theta_dot[1]);
        Vector2::new(-k * (2.0 * w1 * w2 + w2 * w2), k * w1 * w1)
    }

    /// Joint viscosity matrix `D = diag(D1, D2)` of Eq. (9).
    pub fn damping(&self) -> Matrix2<f64> {
        Matrix2::new(self.links[0].viscosity, 0.0, 0.0, self.links[1].viscosity)
    }

    /// Kinetic energy `½ θ̇ᵀ M(θ) θ̇`.
    pub fn kinetic_energy(&self, theta: &Vector2<f64>, theta_dot: &Vector2<f64>) -> f64 {
        0.5 * theta_dot.dot(&(self.mass_matrix(theta) * theta_dot))
    }

    /// Joint velocity and acceleration for an end-point motion
    /// (inverse of Eqs. 7–8): `θ̇ = J⁻¹ẋ`, `θ̈ = J⁻¹(ẍ − J̇θ̇)`.
    pub fn joint_motion(
        &self,
        theta: &Vector2<f64>,
        x_dot: &Vector2<f64>,
        x_ddot: &Vector2<f64>,
    ) -> Result<(Vector2<f64>, Vector2<f64>), ModelError> {
        let j = self.jacobian(theta);
        let lu = j.lu();
        let theta_dot = lu.solve(x_dot).ok_or(ModelError::Singular {
            theta: [theta[0], theta[1]],
        })?;
        let rhs = x_ddot - self.jacobian_dot(theta, &theta_dot) * theta_dot;
        let theta_ddot = lu.solve(&rhs).ok_or(ModelError::Singular {
            theta: [theta[0], theta[1]],
        })?;
        Ok((theta_dot, theta_ddot))
    }

    /// Joint torque of the computed torque method, Eq. (26):
    /// `τ = M(θ)θ̈ + h(θ, θ̇) + Dθ̇`.
    pub fn inverse_dynamics(
        &self,
        theta: &Vector2<f64>,
        theta_dot: &Vector2<f64>,
        theta_ddot: &Vector2<f64>,
    ) -> Vector2<f64> {
        self.mass_matrix(theta) * theta_ddot
            + self.velocity_terms(theta, theta_dot)
            + self.damping() * theta_dot
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// The kinematics and dynamics evaluated call by call, each computing its
    /// own sines and cosines: the reference that the code sharing them
    /// through [`Pose`] must reproduce.
    pub(crate) mod per_call {
        use super::super::*;

        pub fn elbow(arm: &Arm, theta: &Vector2<f64>) -> Vector2<f64> {
            arm.l1() * Vector2::new(theta[0].cos(), theta[0].sin())
        }

        pub fn forward(arm: &Arm, theta: &Vector2<f64>) -> Vector2<f64> {
            let s = theta[0] + theta[1];
            elbow(arm, theta) + arm.l2() * Vector2::new(s.cos(), s.sin())
        }

        pub fn jacobian(arm: &Arm, theta: &Vector2<f64>) -> Matrix2<f64> {
            let (l1, l2) = (arm.l1(), arm.l2());
            let s = theta[0] + theta[1];
            let (s1, c1) = theta[0].sin_cos();
            let (s12, c12) = s.sin_cos();
            Matrix2::new(-l1 * s1 - l2 * s12, -l2 * s12, l1 * c1 + l2 * c12, l2 * c12)
        }

        pub fn jacobian_dot(
            arm: &Arm,
            theta: &Vector2<f64>,
            theta_dot: &Vector2<f64>,
        ) -> Matrix2<f64> {
            let (l1, l2) = (arm.l1(), arm.l2());
            let s = theta[0] + theta[1];
            let w1 = theta_dot[0];
            let w12 = theta_dot[0] + theta_dot[1];
            let (s1, c1) = theta[0].sin_cos();
            let (s12, c12) = s.sin_cos();
            Matrix2::new(
                -l1 * c1 * w1 - l2 * c12 * w12,
                -l2 * c12 * w12,
                -l1 * s1 * w1 - l2 * s12 * w12,
                -l2 * s12 * w12,
            )
        }

        pub fn mass_matrix(arm: &Arm, theta: &Vector2<f64>) -> Matrix2<f64> {
            let [a, b] = &arm.links;
            let c2 = theta[1].cos();
            let m11 = a.mass * a.com * a.com
                + a.inertia
                + b.mass * (a.length * a.length + b.com * b.com + 2.0 * a.length * b.com * c2)
                + b.inertia;
            let m12 = b.mass * (b.com * b.com + a.length * b.com * c2) + b.inertia;
            let m22 = b.mass * b.com * b.com + b.inertia;
            Matrix2::new(m11, m12, m12, m22)
        }

        pub fn velocity_terms(
            arm: &Arm,
            theta: &Vector2<f64>,
            theta_dot: &Vector2<f64>,
        ) -> Vector2<f64> {
            let [a, b] = &arm.links;
            let k = b.mass * a.length * b.com * theta[1].sin();
            let (w1, w2) = (theta_dot[0], theta_dot[1]);
            Vector2::new(-k * (2.0 * w1 * w2 + w2 * w2), k * w1 * w1)
        }
    }

    /// 400 poses from a fixed low-discrepancy sweep over both joints (wider
    /// than the workspace: θ1 and θ2 each over more than a turn), and joint
    /// velocities of either sign.
    pub(crate) fn sweep() -> Vec<(Vector2<f64>, Vector2<f64>)> {
        (0..400)
            .map(|k| {
                let k = k as f64;
                let f = |a: f64| (k * a).fract();
                (
                    Vector2::new(
                        -4.0 + 8.0 * f(0.618_033_988_75),
                        -3.5 + 7.0 * f(0.754_877_666_2),
                    ),
                    Vector2::new(
                        -6.0 + 12.0 * f(0.569_840_290_9),
                        -6.0 + 12.0 * f(0.412_454_034_1),
                    ),
                )
            })
            .collect()
    }

    #[test]
    fn shared_pose_reproduces_the_per_call_evaluation_exactly() {
        // Performance work may change results by < 1e-12 relative (the
        // performance targets, docs/benchmarks.md); the shared `Pose` makes
        // the very same sin/cos calls, so every result is identical to the bit.
        let mut arms = vec![Arm::paper()];
        let mut other = Arm::paper();
        other.links[0].length = 0.29;
        other.links[1].com = 0.2;
        other.links[1].mass = 1.3;
        arms.push(other);
        for arm in &arms {
            for (th, w) in sweep() {
                let pose = Pose::new(&th);
                let bits = |m: &[f64]| m.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
                assert_eq!(
                    bits(arm.elbow(&th).as_slice()),
                    bits(per_call::elbow(arm, &th).as_slice())
                );
                assert_eq!(
                    bits(arm.forward_at(&pose).as_slice()),
                    bits(per_call::forward(arm, &th).as_slice())
                );
                assert_eq!(
                    bits(arm.forward(&th).as_slice()),
                    bits(per_call::forward(arm, &th).as_slice())
                );
                assert_eq!(
                    bits(arm.jacobian_at(&pose).as_slice()),
                    bits(per_call::jacobian(arm, &th).as_slice())
                );
                assert_eq!(
                    bits(arm.jacobian_dot(&th, &w).as_slice()),
                    bits(per_call::jacobian_dot(arm, &th, &w).as_slice())
                );
                assert_eq!(
                    bits(arm.mass_matrix_at(&pose).as_slice()),
                    bits(per_call::mass_matrix(arm, &th).as_slice())
                );
                assert_eq!(
                    bits(arm.velocity_terms_at(&pose, &w).as_slice()),
                    bits(per_call::velocity_terms(arm, &th, &w).as_slice())
                );
                assert_eq!(
                    bits(arm.inverse_dynamics(&th, &w, &(w * 0.3)).as_slice()),
                    bits(
                        (per_call::mass_matrix(arm, &th) * (w * 0.3)
                            + per_call::velocity_terms(arm, &th, &w)
                            + arm.damping() * w)
                            .as_slice()
                    )
                );
            }
        }
    }

    fn poses() -> Vec<Vector2<f64>> {
        let mut out = Vec::new();
        for i in 0..12 {
            for j in 1..10 {
                let t1 = -3.0 + 0.5 * i as f64;
                let t2 = -2.9 + 0.6 * j as f64;
                out.push(Vector2::new(t1, t2));
            }
        }
        out
    }

    #[test]
    fn ik_inverts_fk_on_both_branches() {
        let arm = Arm::paper();
        for th in poses() {
            if th[1].sin().abs() < 0.2 {
                continue;
            }
            let x = arm.forward(&th);
            let branch = if th[1] > 0.0 {
                ElbowBranch::Positive
            } else {
                ElbowBranch::Negative
            };
            let back = arm.inverse(&x, branch).unwrap();
            assert!((arm.forward(&back) - x).norm() < 1e-12);
            // Same pose up to 2π wrapping of θ1.
            let d1 = (back[0] - th[0]).rem_euclid(std::f64::consts::TAU);
            assert!(
                d1 < 1e-9 || (std::f64::consts::TAU - d1) < 1e-9,
                "{th:?} {back:?}"
            );
            assert!((back[1] - th[1]).abs() < 1e-9);
            assert_eq!(back[1] > 0.0, th[1] > 0.0);
        }
    }

    #[test]
    fn ik_refuses_unreachable_and_singular_points() {
        let arm = Arm::paper();
        let far = arm.inverse(&Vector2::new(0.6, 0.0), ElbowBranch::Positive);
        assert!(matches!(far, Err(ModelError::Unreachable { .. })));
        let edge = arm.inverse(&Vector2::new(0.5485, 0.0), ElbowBranch::Positive);
        assert!(
            matches!(edge, Err(ModelError::Unreachable { .. })),
            "{edge:?}"
        );
        let near = arm.inverse(&Vector2::new(0.05, 0.0), ElbowBranch::Positive);
        assert!(matches!(near, Err(ModelError::Unreachable { .. })));
        let nan = arm.inverse(&Vector2::new(f64::NAN, 0.0), ElbowBranch::Positive);
        assert!(matches!(nan, Err(ModelError::NonFinite { .. })));
    }

    #[test]
    fn jacobian_and_its_derivative_match_finite_differences() {
        let arm = Arm::paper();
        let h = 1e-6;
        for th in poses() {
            let mut fd = Matrix2::zeros();
            for k in 0..2 {
                let mut e = Vector2::zeros();
                e[k] = h;
                fd.set_column(
                    k,
                    &((arm.forward(&(th + e)) - arm.forward(&(th - e))) / (2.0 * h)),
                );
            }
            assert!((fd - arm.jacobian(&th)).norm() < 1e-8);
            let w = Vector2::new(0.7, -1.3);
            let fd_dot = (arm.jacobian(&(th + w * h)) - arm.jacobian(&(th - w * h))) / (2.0 * h);
            assert!((fd_dot - arm.jacobian_dot(&th, &w)).norm() < 1e-8);
        }
    }

    #[test]
    fn mass_matrix_is_symmetric_positive_definite() {
        let arm = Arm::paper();
        for th in poses() {
            let m = arm.mass_matrix(&th);
            assert_eq!(m[(0, 1)], m[(1, 0)]);
            let eig = m.symmetric_eigenvalues();
            assert!(eig.min() > 1e-3, "{eig}");
        }
    }

    /// Independent check of M and h: the Euler–Lagrange equations computed by
    /// finite differences of the Lagrangian built from first principles
    /// (point kinematics of each centre of gravity plus rotational energy).
    #[test]
    fn inverse_dynamics_matches_lagrangian_finite_differences() {
        let arm = Arm::paper();
        let [a, b] = arm.links;
        let kinetic = |th: &Vector2<f64>, w: &Vector2<f64>| {
            let (s1, c1) = th[0].sin_cos();
            let (s12, c12) = (th[0] + th[1]).sin_cos();
            let v1 = a.com * w[0] * Vector2::new(-s1, c1);
            let v2 = a.length * w[0] * Vector2::new(-s1, c1)
                + b.com * (w[0] + w[1]) * Vector2::new(-s12, c12);
            0.5 * a.mass * v1.norm_squared()
                + 0.5 * a.inertia * w[0] * w[0]
                + 0.5 * b.mass * v2.norm_squared()
                + 0.5 * b.inertia * (w[0] + w[1]).powi(2)
        };
        assert!(
            (kinetic(&Vector2::new(0.3, 1.1), &Vector2::new(0.4, -0.9))
                - arm.kinetic_energy(&Vector2::new(0.3, 1.1), &Vector2::new(0.4, -0.9)))
            .abs()
                < 1e-14
        );
        let h = 1e-5;
        // Path θ(t) = θ0 + w t + ½ a t²; Euler–Lagrange at t = 0.
        let th0 = Vector2::new(0.4, 1.2);
        let w = Vector2::new(0.8, -1.5);
        let acc = Vector2::new(-2.0, 3.0);
        let path = |t: f64| (th0 + w * t + acc * (0.5 * t * t), w + acc * t);
        let dl_dw = |t: f64, k: usize| {
            let (th, om) = path(t);
            let mut e = Vector2::zeros();
            e[k] = h;
            (kinetic(&th, &(om + e)) - kinetic(&th, &(om - e))) / (2.0 * h)
        };
        let mut tau = Vector2::zeros();
        for k in 0..2 {
            let ddt = (dl_dw(h, k) - dl_dw(-h, k)) / (2.0 * h);
            let mut e = Vector2::zeros();
            e[k] = h;
            let dl_dth = (kinetic(&(th0 + e), &w) - kinetic(&(th0 - e), &w)) / (2.0 * h);
            tau[k] = ddt - dl_dth;
        }
        tau += arm.damping() * w;
        let model = arm.inverse_dynamics(&th0, &w, &acc);
        assert!((tau - model).norm() < 1e-5, "{tau} vs {model}");
    }

    #[test]
    fn validate_names_the_bad_parameter() {
        let mut arm = Arm::paper();
        arm.links[1].com = 0.5;
        match arm.validate() {
            Err(ModelError::InvalidLink {
                link, parameter, ..
            }) => {
                assert_eq!((link, parameter), (1, "com"));
            }
            other => panic!("{other:?}"),
        }
        arm.links[1].com = 0.117;
        arm.links[0].mass = f64::NAN;
        assert!(matches!(
            arm.validate(),
            Err(ModelError::InvalidLink {
                link: 0,
                parameter: "mass",
                ..
            })
        ));
    }
}
