//! The potential field of the internal force (Eqs. 13–14):
//! `P(θ) = (q(θ) − q(θd))ᵀ v`. With the constant tension `α = v` the joint
//! torque is `W(θ)v = −∇P(θ)`, so the goal is a stable equilibrium when the
//! Hessian `Σ_j v_j ∇²q_j(θd)` is positive definite.

use nalgebra::{Matrix2, Vector2, Vector6};

use crate::arm::{Arm, ElbowBranch};
use crate::cancel::{Cancelled, checkpoint};
use crate::muscles::Arrangement;

/// Largest grid the service evaluates (cells).
pub const MAX_GRID_CELLS: usize = 1_000_000;

/// The field `P` of one internal force about one goal.
#[derive(Debug, Clone)]
pub struct PotentialField<'a> {
    arm: &'a Arm,
    muscles: &'a Arrangement,
    q_goal: Vector6<f64>,
    v: Vector6<f64>,
}

/// The local shape of `P` at the goal.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Stability {
    /// `∇²P(θd) = Σ_j v_j ∇²q_j(θd)` [N m/rad].
    pub hessian: Matrix2<f64>,
    /// Its eigenvalues, ascending.
    pub eigenvalues: [f64; 2],
    /// Whether `θd` is a strict local minimum (both eigenvalues > 0).
    pub stable: bool,
}

impl<'a> PotentialField<'a> {
    /// The field of internal force `v` about the goal pose `theta_d`.
    pub fn new(
        arm: &'a Arm,
        muscles: &'a Arrangement,
        theta_d: &Vector2<f64>,
        v: Vector6<f64>,
    ) -> Self {
        PotentialField {
            arm,
            muscles,
            q_goal: muscles.lengths(arm, theta_d),
            v,
        }
    }

    /// `P(θ)`, Eq. (14) \[J\].
    pub fn at(&self, theta: &Vector2<f64>) -> f64 {
        (self.muscles.lengths(self.arm, theta) - self.q_goal).dot(&self.v)
    }

    /// Hessian of `P` at `theta` and, when evaluated at the goal, the
    /// stability verdict.
    pub fn stability(&self, theta: &Vector2<f64>) -> Stability {
        let hs = self.muscles.length_hessians(self.arm, theta);
        let hessian = hs
            .iter()
            .zip(self.v.iter())
            .fold(Matrix2::zeros(), |acc, (h, &vj)| acc + h * vj);
        let e = hessian.symmetric_eigenvalues();
        let (lo, hi) = if e[0] <= e[1] {
            (e[0], e[1])
        } else {
            (e[1], e[0])
        };
        Stability {
            hessian,
            eigenvalues: [lo, hi],
            stable: lo > 0.0,
        }
    }

    /// `P` over a task-space grid: row `r` is `y[r]`, column `c` is `x[c]`;
    /// `None` where the point cannot be reached on `branch` (docs/model.md §8).
    /// The computation's [`Cancel`](crate::cancel::Cancel) token is checked
    /// once per row.
    pub fn grid(
        &self,
        xs: &[f64],
        ys: &[f64],
        branch: ElbowBranch,
    ) -> Result<Vec<Vec<Option<f64>>>, Cancelled> {
        ys.iter()
            .map(|&y| {
                checkpoint()?;
                Ok(xs
                    .iter()
                    .map(|&x| {
                        self.arm
                            .inverse(&Vector2::new(x, y), branch)
                            .ok()
                            .map(|th| self.at(&th))
                    })
                    .collect())
            })
            .collect()
    }
}

/// `count` evenly spaced values from `lo` to `hi` inclusive.
pub fn linspace(lo: f64, hi: f64, count: usize) -> Vec<f64> {
    match count {
        0 => Vec::new(),
        1 => vec![lo],
        _ => (0..count)
            .map(|i| lo + (hi - lo) * i as f64 / (count - 1) as f64)
            .collect(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::internal_force::{NullSpace, conventional_k_e};

    fn setup(goal: Vector2<f64>) -> (Arm, Arrangement, Vector2<f64>, Vector6<f64>) {
        let arm = Arm::paper();
        let mus = Arrangement::paper(arm.links[0].length);
        let th = arm.inverse(&goal, ElbowBranch::Positive).unwrap();
        let v = NullSpace::at(&mus.moment_arms(&arm, &th), &th)
            .unwrap()
            .internal_force(&conventional_k_e());
        (arm, mus, th, v)
    }

    #[test]
    fn potential_is_zero_with_zero_gradient_at_the_goal() {
        let (arm, mus, th, v) = setup(Vector2::new(-0.2, 0.2));
        let p = PotentialField::new(&arm, &mus, &th, v);
        assert_eq!(p.at(&th), 0.0);
        // −∇P = W v (Eq. 13) vanishes at the goal (Eq. 12).
        let h = 1e-6;
        for k in 0..2 {
            let mut e = Vector2::zeros();
            e[k] = h;
            let g = (p.at(&(th + e)) - p.at(&(th - e))) / (2.0 * h);
            assert!(g.abs() < 1e-8, "∂P/∂θ{} = {g}", k + 1);
        }
    }

    #[test]
    fn gradient_is_minus_the_muscle_torque_everywhere() {
        let (arm, mus, th, v) = setup(Vector2::new(-0.2, 0.2));
        let p = PotentialField::new(&arm, &mus, &th, v);
        let h = 1e-6;
        for d in [
            Vector2::new(0.3, -0.2),
            Vector2::new(-0.4, 0.5),
            Vector2::new(0.1, 0.1),
        ] {
            let t = th + d;
            let tau = mus.moment_arms(&arm, &t) * v;
            for k in 0..2 {
                let mut e = Vector2::zeros();
                e[k] = h;
                let g = (p.at(&(t + e)) - p.at(&(t - e))) / (2.0 * h);
                assert!((g + tau[k]).abs() < 1e-7, "{g} vs {}", -tau[k]);
            }
        }
    }

    #[test]
    fn hessian_matches_second_differences_of_p() {
        let (arm, mus, th, v) = setup(Vector2::new(-0.2, 0.2));
        let p = PotentialField::new(&arm, &mus, &th, v);
        let hs = p.stability(&th).hessian;
        let h = 1e-4;
        let e = [Vector2::new(h, 0.0), Vector2::new(0.0, h)];
        for k in 0..2 {
            for l in 0..2 {
                let fd = (p.at(&(th + e[k] + e[l]))
                    - p.at(&(th + e[k] - e[l]))
                    - p.at(&(th - e[k] + e[l]))
                    + p.at(&(th - e[k] - e[l])))
                    / (4.0 * h * h);
                assert!(
                    (fd - hs[(k, l)]).abs() < 1e-5 * hs.norm(),
                    "({k},{l}) {fd} vs {}",
                    hs[(k, l)]
                );
            }
        }
    }

    #[test]
    fn every_paper_goal_is_a_stable_minimum_of_the_conventional_field() {
        let goals = [
            (-0.2, 0.2),
            (-0.094, 0.406),
            (-0.200, 0.450),
            (-0.306, 0.406),
            (-0.350, 0.300),
            (-0.306, 0.194),
            (-0.200, 0.150),
            (-0.094, 0.194),
            (-0.050, 0.300),
        ];
        let mut smallest = f64::INFINITY;
        for (x, y) in goals {
            let (arm, mus, th, v) = setup(Vector2::new(x, y));
            let p = PotentialField::new(&arm, &mus, &th, v);
            let s = p.stability(&th);
            assert!(s.stable, "goal ({x}, {y}): {:?}", s.eigenvalues);
            smallest = smallest.min(s.eigenvalues[0]);
            // A strict local minimum: P > 0 on a small ring around θd.
            for a in 0..16 {
                let ang = a as f64 * std::f64::consts::TAU / 16.0;
                let t = th + 0.02 * Vector2::new(ang.cos(), ang.sin());
                assert!(p.at(&t) > 0.0);
            }
        }
        // docs/model.md §6 quotes ≈ 0.76 N·m/rad for the least stiff goal.
        assert!((0.5..1.0).contains(&smallest), "{smallest}");
    }

    #[test]
    fn grid_marks_unreachable_cells_and_matches_pointwise_values() {
        let (arm, mus, th, v) = setup(Vector2::new(-0.2, 0.2));
        let p = PotentialField::new(&arm, &mus, &th, v);
        let xs = linspace(-0.6, 0.6, 13);
        let ys = linspace(0.0, 0.5, 6);
        let g = p.grid(&xs, &ys, ElbowBranch::Positive).unwrap();
        assert_eq!(g.len(), 6);
        assert!(g.iter().all(|row| row.len() == 13));
        assert_eq!(g[0][0], None); // (−0.6, 0) is out of reach
        let x = Vector2::new(xs[4], ys[3]);
        let expect = p.at(&arm.inverse(&x, ElbowBranch::Positive).unwrap());
        assert_eq!(g[3][4], Some(expect));
    }
}
