//! What a shaping solve returns: the [`Solution`], its [`Status`] and
//! [`LeastTensionOutcome`], and the acceptance rule of the least-tension
//! stage both solvers share.

use nalgebra::Vector6;

use super::{
    Backend, LEAST_TENSION_SLACK, LeastTension, LeastTensionSkip, ShapingProblem, drift_report,
    least_tension_aim, least_tension_cap, max_violation, objective, stiffness_report,
};

/// Termination status of a solve, with stable wire strings ([`Status::as_str`]).
#[non_exhaustive]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Status {
    /// SOCP: solved to the requested tolerances (certified global optimum).
    Optimal,
    /// SOCP: solved to Clarabel's reduced-accuracy tolerances.
    AlmostOptimal,
    /// Iteration cap hit (SOCP: interior-point iterations; Nelder–Mead: outer
    /// augmented-Lagrangian iterations) before the tolerances were met.
    MaxIterations,
    /// SOCP: time limit hit before the tolerances were met.
    MaxTime,
    /// Nelder–Mead: augmented Lagrangian met its feasibility/complementarity
    /// tolerance and the inner simplex collapsed. No optimality certificate.
    Converged,
    /// Nelder–Mead: the objective-evaluation cap was hit.
    MaxEvaluations,
}

impl Status {
    /// Wire string: `"optimal"`, `"almost_optimal"`, `"max_iterations"`,
    /// `"max_time"`, `"converged"`, `"max_evaluations"`.
    pub fn as_str(self) -> &'static str {
        match self {
            Status::Optimal => "optimal",
            Status::AlmostOptimal => "almost_optimal",
            Status::MaxIterations => "max_iterations",
            Status::MaxTime => "max_time",
            Status::Converged => "converged",
            Status::MaxEvaluations => "max_evaluations",
        }
    }
}

impl std::fmt::Display for Status {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// What the least-tension stage did with a first-stage answer; its wire
/// form is [`LeastTension`] and, when skipped, [`LeastTensionSkip`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LeastTensionOutcome {
    /// Its answer, of smaller norm, replaced the first stage's.
    Applied,
    /// Its answer passed the acceptance rule but was not smaller in norm.
    NotNeeded,
    /// No answer to compare, for this reason.
    Skipped(LeastTensionSkip),
}

impl LeastTensionOutcome {
    /// The wire value of the optimiser report's `least_tension`.
    pub fn stage(self) -> LeastTension {
        match self {
            LeastTensionOutcome::Applied => LeastTension::Applied,
            LeastTensionOutcome::NotNeeded => LeastTension::NotNeeded,
            LeastTensionOutcome::Skipped(_) => LeastTension::Skipped,
        }
    }

    /// The reason of a skip (the report's `least_tension_skipped`).
    pub fn skip_reason(self) -> Option<LeastTensionSkip> {
        match self {
            LeastTensionOutcome::Skipped(reason) => Some(reason),
            _ => None,
        }
    }
}

/// Result of a shaping solve.
#[derive(Debug, Clone, PartialEq)]
pub struct Solution {
    /// Optimal internal force `v = N(θd) k_e` (N).
    pub v: Vector6<f64>,
    /// Minimum-norm arbitrary vector giving `v`; equal to `v` since `N v = v`.
    pub k_e: Vector6<f64>,
    /// Eq. (17) recomputed with [`objective`] at `k_e` (N·m): the value of
    /// the returned tension, i.e. after the least-tension stage.
    pub objective: f64,
    /// The first-stage optimum `f*` of Eq. (17) (N·m), before the
    /// least-tension stage; `objective ≤ f*·(1 + ε) + δ`
    /// ([`LEAST_TENSION_REL`](super::LEAST_TENSION_REL), [`LEAST_TENSION_ABS`](super::LEAST_TENSION_ABS)).
    pub first_stage_objective: f64,
    /// The first-stage answer (N); equal to `v` unless the least-tension stage
    /// found a feasible tension of smaller norm (`least_tension`).
    pub first_stage_v: Vector6<f64>,
    /// What the least-tension stage did: [`LeastTensionOutcome::Applied`]
    /// when its answer replaced the first stage's, `NotNeeded` when it found
    /// no smaller norm, `Skipped` (with the reason) when it gave no answer
    /// to compare.
    pub least_tension: LeastTensionOutcome,
    /// How the solve ended.
    pub status: Status,
    /// SOCP: interior-point iterations of the first-stage backend (see
    /// `backend`; the least-tension stage is not counted); Nelder–Mead: outer
    /// augmented-Lagrangian iterations of both stages.
    pub iterations: u32,
    /// Objective evaluations (Nelder–Mead); 0 for the SOCP, which never
    /// evaluates Eq. (17) pointwise.
    pub evaluations: u32,
    /// Largest positive part of the twelve inequalities of Eq. (19)
    /// (generalised to `lower`/`upper`), in N, after any clip or repair.
    pub max_violation: f64,
    /// `λ_min(H(v))` [N·m/rad] at the answer when a [`Stiffness`](super::Stiffness) was given.
    pub min_eigenvalue: Option<f64>,
    /// `max(0, k_min − λ_min(H(v)))` [N·m/rad]; 0 without a [`Stiffness`](super::Stiffness).
    /// Kept apart from `max_violation` because the units differ.
    pub stiffness_shortfall: f64,
    /// The certified ratio `ρ(v)` [rad/m] at the answer when a
    /// [`DriftBound`](super::DriftBound) was given ([`certified_ratio`](super::certified_ratio)).
    pub drift_ratio: Option<f64>,
    /// `max(0, ρ(v) − c)` [rad/m]; 0 without a [`DriftBound`](super::DriftBound).
    pub drift_excess: f64,
    /// SOCP: certified duality gap `f*₁ − LB` of the *first stage*, where
    /// `f*₁` is `first_stage_objective` and `LB` a lower bound on the optimum
    /// of Eq. (17) built from the solver's dual variables (N·m). The returned
    /// `v` is then within `gap + ε·f* + δ` of the optimum. `None` for
    /// Nelder–Mead.
    pub gap: Option<f64>,
    /// `true` when `v` was moved after the solver returned: an interior-point
    /// round-off clip (≤ [`CLIP_TOLERANCE`](super::CLIP_TOLERANCE)) for the SOCP, a feasibility repair
    /// for Nelder–Mead.
    pub repaired: bool,
    /// Which solver produced the first-stage answer: [`Backend::DenseIpm`]
    /// (the SOCP's specialised interior-point fast path), [`Backend::Clarabel`]
    /// (the SOCP's general fallback) or [`Backend::NelderMead`]. The SOCP's
    /// least-tension stage has its own order: the active set, the dense
    /// interior point, then Clarabel.
    pub backend: Backend,
    /// Wall-clock time of the solve, both stages (s).
    pub solve_seconds: f64,
}

impl Solution {
    /// Takes `v`, the least-tension stage's answer, in place of this
    /// first-stage answer (after [`Solution::pulled_into_cap`], which
    /// moves a `v` just over the cap back under it) when it keeps the
    /// bounds, the stiffness floor and
    /// the drift bound to [`LEAST_TENSION_SLACK`] (the drift bound
    /// relatively; or no worse than the first stage), stays
    /// within [`least_tension_cap`] of `first_stage_objective` (recomputed
    /// with [`objective`], 1e-9 N·m of round-off) and carries less tension.
    /// The status, certificate, backend and counts stay the first stage's.
    /// Records and returns the outcome: `Applied` when `v` was taken,
    /// `NotNeeded` when it keeps the rule but is not smaller in norm,
    /// `Skipped(Rejected)` when it breaks the rule. Both solvers' second
    /// stages end here.
    pub(super) fn adopt_least_tension(
        &mut self,
        problem: &ShapingProblem,
        v: Vector6<f64>,
    ) -> LeastTensionOutcome {
        let v = self.pulled_into_cap(problem, v);
        let violation = max_violation(problem, &v);
        let (min_eigenvalue, shortfall) = stiffness_report(problem, &v);
        let (drift_ratio, drift_excess) = drift_report(problem, &v);
        let drift_slack = problem
            .drift
            .map_or(0.0, |d| LEAST_TENSION_SLACK * d.max_ratio);
        let f = objective(problem, &v);
        let admissible = violation <= LEAST_TENSION_SLACK.max(self.max_violation)
            && shortfall <= LEAST_TENSION_SLACK.max(self.stiffness_shortfall)
            && drift_excess <= drift_slack.max(self.drift_excess)
            && f <= least_tension_cap(self.first_stage_objective) + 1e-9;
        self.least_tension = if !admissible {
            LeastTensionOutcome::Skipped(LeastTensionSkip::Rejected)
        } else if v.norm() < self.v.norm() {
            LeastTensionOutcome::Applied
        } else {
            LeastTensionOutcome::NotNeeded
        };
        if self.least_tension == LeastTensionOutcome::Applied {
            self.v = v;
            self.k_e = v;
            self.objective = f;
            self.max_violation = violation;
            self.min_eigenvalue = min_eigenvalue;
            self.stiffness_shortfall = shortfall;
            self.drift_ratio = drift_ratio;
            self.drift_excess = drift_excess;
        }
        self.least_tension
    }

    /// `v` moved along the segment to the first-stage answer `v₁` until
    /// Eq. (17) is at most [`least_tension_aim`] of the cap (unchanged if
    /// it already is). A solver's round-off on the cap row is absolute
    /// while `f*` may be hundreds of N·m, so a stage-2 answer can end a
    /// few 1e-8 N·m over the cap. `f` is convex, so at `v₁ + λ(v − v₁)` it
    /// is at most `(1 − λ) f* + λ f(v)`, which `λ = (aim − f*)/(f(v) − f*)`
    /// brings to the aim; the box, the stiffness floor and the drift bound
    /// are convex sets holding both ends, and `‖·‖` is convex, so the
    /// point keeps them and gives up only the fraction `1 − λ` of the
    /// norm's reduction.
    fn pulled_into_cap(&self, problem: &ShapingProblem, v: Vector6<f64>) -> Vector6<f64> {
        let (f_star, v1) = (self.first_stage_objective, self.first_stage_v);
        let aim = least_tension_aim(least_tension_cap(f_star));
        let f = objective(problem, &v);
        if f <= aim || !f.is_finite() {
            return v;
        }
        let lambda = (aim - f_star) / (f - f_star);
        v1 + (v - v1) * lambda
    }

    /// Records that the least-tension stage gave no answer, and why.
    pub(super) fn skip_least_tension(&mut self, reason: LeastTensionSkip) {
        self.least_tension = LeastTensionOutcome::Skipped(reason);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn status_wire_strings() {
        assert_eq!(Status::Optimal.as_str(), "optimal");
        assert_eq!(Status::AlmostOptimal.as_str(), "almost_optimal");
        assert_eq!(Status::MaxIterations.as_str(), "max_iterations");
        assert_eq!(Status::MaxTime.to_string(), "max_time");
        assert_eq!(Status::Converged.as_str(), "converged");
        assert_eq!(Status::MaxEvaluations.as_str(), "max_evaluations");
    }
}
