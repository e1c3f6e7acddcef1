//! The tension of one command instant (docs/model.md §22): the least
//! torque residual first, then the tension closest to a reference.
//!
//! At instant `t_k` the arm should be at `θ_k = θd(t_k)` and need the
//! computed torque `τ_k` (Eq. 26). Among tensions `α` with
//! `lower ≤ α ≤ upper` and, with a floor, `λ_min(Σ_j α_j ∇²q_j(θ_k)) ≥
//! k_min`, the instant's tension minimises `‖W(θ_k) α − τ_k‖` first and,
//! among the minimisers (to a slack), `‖α − r‖` for the reference `r`.
//!
//! Fast path (the usual case, where `τ_k` is exactly reachable): the
//! projection `min ½‖α − r‖²` s.t. `W α = τ_k`, box, solved through its
//! two-dimensional dual by a semi-smooth Newton method, `α(y) =
//! clip(r + Wᵀ y)`; kept when it meets `W α = τ_k` and the floor. Otherwise
//! Clarabel solves the two stages as cone programs.

use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSettings, DefaultSolver, IPSolver, SolverStatus, SupportedConeT};
use nalgebra::{Matrix2, Vector2, Vector6};

use crate::optimizer::triplets::{Sparsity, Triplets};
use crate::optimizer::{Matrix2x6, min_eigenvalue_2x2, stiffness_matrix};

/// Torque residual [N m] below which `τ_k` counts as reached exactly.
pub const EXACT_RESIDUAL: f64 = 1e-9;

/// Slack of the second stage [N m]: its residual may exceed the first
/// stage's least residual by this (absolute) plus a millionth (relative),
/// above the cone solver's accuracy.
pub const RESIDUAL_SLACK: f64 = 1e-7;

/// One instant's problem.
#[derive(Debug, Clone, Copy)]
pub struct InstantProblem {
    /// `W(θ_k)` \[m\].
    pub w: Matrix2x6,
    /// `τ_k` [N m].
    pub torque: Vector2<f64>,
    /// `∇²q_j(θ_k)` [m/rad].
    pub hessians: [Matrix2<f64>; 6],
    /// Lower and upper tension bounds \[N\].
    pub lower: Vector6<f64>,
    /// Upper bounds \[N\].
    pub upper: Vector6<f64>,
    /// The stiffness floor `k_min` [N m/rad], if any.
    pub min_stiffness: Option<f64>,
    /// The reference tension `r` \[N\].
    pub reference: Vector6<f64>,
}

/// One instant's answer.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct InstantTension {
    /// `α_k` \[N\].
    pub tension: Vector6<f64>,
    /// `‖W(θ_k) α_k − τ_k‖` [N m].
    pub residual: f64,
}

/// Why an instant has no tension.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum InstantError {
    /// No tension within the bounds meets the stiffness floor.
    #[error("no tension within the bounds makes the pose stiff enough (λ_min ≥ {0} N m/rad)")]
    NotStiff(f64),
    /// The cone solver stopped without an answer.
    #[error("the cone solver stopped with status {0}")]
    Solver(&'static str),
}

impl InstantProblem {
    fn residual(&self, alpha: &Vector6<f64>) -> f64 {
        (self.w * alpha - self.torque).norm()
    }

    fn stiff_enough(&self, alpha: &Vector6<f64>) -> bool {
        self.min_stiffness
            .is_none_or(|k| min_eigenvalue_2x2(&stiffness_matrix(&self.hessians, alpha)) >= k)
    }

    /// The instant's tension.
    pub fn solve(&self) -> Result<InstantTension, InstantError> {
        if let Some(alpha) = self.projection()
            && self.stiff_enough(&alpha)
        {
            return Ok(self.answer(alpha));
        }
        let least = self.cone_stage(None)?;
        let cap = self.residual(&least) * (1.0 + 1e-6) + RESIDUAL_SLACK;
        // The second stage only moves the answer towards the reference; if
        // it fails, the first stage's tension is still the least residual.
        let alpha = self.cone_stage(Some(cap)).unwrap_or(least);
        Ok(self.answer(alpha))
    }

    fn answer(&self, tension: Vector6<f64>) -> InstantTension {
        InstantTension {
            residual: self.residual(&tension),
            tension,
        }
    }

    /// `argmin ½‖α − r‖²` s.t. `W α = τ`, `lower ≤ α ≤ upper`, by Newton's
    /// method on the concave dual `d(y) = ½‖α(y) − r‖² + yᵀ(τ − W α(y))`,
    /// `α(y) = clip(r + Wᵀ y)`, whose gradient is `τ − W α(y)` and whose
    /// generalised Hessian is `−Σ_free w_j w_jᵀ` (the muscles not at a
    /// bound). `None` when `τ` is not reachable in the box (the dual is
    /// unbounded), the free muscles do not span both joints, or Newton
    /// stalls: the cone stages decide then.
    fn projection(&self) -> Option<Vector6<f64>> {
        let alpha_of = |y: &Vector2<f64>| {
            let raw = self.reference + self.w.transpose() * y;
            Vector6::from_fn(|j, _| raw[j].clamp(self.lower[j], self.upper[j]))
        };
        let dual = |y: &Vector2<f64>, a: &Vector6<f64>| {
            0.5 * (a - self.reference).norm_squared() + y.dot(&(self.torque - self.w * a))
        };
        let tolerance = EXACT_RESIDUAL * (1.0 + self.torque.norm());
        let mut y = Vector2::zeros();
        let mut alpha = alpha_of(&y);
        let mut value = dual(&y, &alpha);
        for _ in 0..PROJECTION_ITERATIONS {
            let gradient = self.torque - self.w * alpha;
            if gradient.norm() <= tolerance {
                return Some(alpha);
            }
            let raw = self.reference + self.w.transpose() * y;
            let mut hessian = Matrix2::zeros();
            for j in 0..6 {
                if raw[j] > self.lower[j] && raw[j] < self.upper[j] {
                    let w = self.w.column(j);
                    hessian += w * w.transpose();
                }
            }
            let step = hessian.try_inverse()? * gradient;
            // Backtracking on the dual (it is concave, so the Newton
            // direction ascends; a kink of the clip may need a shorter step).
            let mut s = 1.0;
            loop {
                let candidate = y + step * s;
                let a = alpha_of(&candidate);
                let v = dual(&candidate, &a);
                if v >= value + 1e-4 * s * gradient.dot(&step) {
                    (y, alpha, value) = (candidate, a, v);
                    break;
                }
                s *= 0.5;
                if s < 1e-10 {
                    return None;
                }
            }
        }
        None
    }

    /// A cone program over `x = [α; e]`: without `cap`, `min e` s.t.
    /// `‖τ − W α‖ ≤ e` (the least residual); with `cap`, `min e` s.t.
    /// `‖α − r‖ ≤ e` and `‖τ − W α‖ ≤ cap`. Both keep the box and the
    /// stiffness cone `[a + c − 2k_min; 2b; a − c] ∈ SOC(3)` of
    /// `K(α) = [[a, b], [b, c]]`. Returns `α`, clipped into the box (the
    /// interior point's round-off).
    fn cone_stage(&self, cap: Option<f64>) -> Result<Vector6<f64>, InstantError> {
        let mut t = Triplets::new(Sparsity::NonZero, 0);
        let mut b = Vec::new();
        let mut cones = Vec::new();
        // Box: α_j ≤ upper_j, −α_j ≤ −lower_j.
        for j in 0..6 {
            t.push(b.len(), j, 1.0);
            b.push(self.upper[j]);
            t.push(b.len(), j, -1.0);
            b.push(-self.lower[j]);
        }
        cones.push(SupportedConeT::NonnegativeConeT(12));
        // The residual cone: s = [e or cap; τ − W α].
        let r0 = b.len();
        match cap {
            None => {
                t.push(r0, 6, -1.0);
                b.push(0.0);
            }
            Some(cap) => b.push(cap),
        }
        for k in 0..2 {
            for j in 0..6 {
                t.push(r0 + 1 + k, j, self.w[(k, j)]);
            }
            b.push(self.torque[k]);
        }
        cones.push(SupportedConeT::SecondOrderConeT(3));
        if cap.is_some() {
            // s = [e; α − r] ∈ SOC(7).
            let r0 = b.len();
            t.push(r0, 6, -1.0);
            b.push(0.0);
            for j in 0..6 {
                t.push(r0 + 1 + j, j, -1.0);
                b.push(-self.reference[j]);
            }
            cones.push(SupportedConeT::SecondOrderConeT(7));
        }
        if let Some(k_min) = self.min_stiffness {
            let r0 = b.len();
            for (j, h) in self.hessians.iter().enumerate() {
                let off = 0.5 * (h[(0, 1)] + h[(1, 0)]);
                t.push(r0, j, -(h[(0, 0)] + h[(1, 1)]));
                t.push(r0 + 1, j, -2.0 * off);
                t.push(r0 + 2, j, -(h[(0, 0)] - h[(1, 1)]));
            }
            b.extend([-2.0 * k_min, 0.0, 0.0]);
            cones.push(SupportedConeT::SecondOrderConeT(3));
        }
        let a = t.into_csc(b.len(), 7);
        let p = CscMatrix::<f64>::zeros((7, 7));
        let q = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0];
        let settings = DefaultSettings {
            verbose: false,
            ..DefaultSettings::default()
        };
        let mut solver = DefaultSolver::new(&p, &q, &a, &b, &cones, settings)
            .map_err(|_| InstantError::Solver("setup"))?;
        solver.solve();
        let x = &solver.solution.x;
        match solver.solution.status {
            SolverStatus::Solved | SolverStatus::AlmostSolved
                if x.iter().all(|v| v.is_finite()) =>
            {
                Ok(Vector6::from_fn(|j, _| {
                    x[j].clamp(self.lower[j], self.upper[j])
                }))
            }
            SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible => {
                Err(InstantError::NotStiff(self.min_stiffness.unwrap_or(0.0)))
            }
            _ => Err(InstantError::Solver("no solution")),
        }
    }
}

/// Newton iterations of the projection; converged ones take 2–6.
const PROJECTION_ITERATIONS: usize = 50;
