//! Second-order cone formulation of Eqs. (17)–(21), solved by Clarabel.
//!
//! With `v = B z` (`B` orthonormal basis of `ker W(θd)`), `A_i = W(θ_i) B` and
//! `b_i = τ_d,i`, the epigraph form over `x = [z; t] ∈ R^{4+n}` is
//!
//! ```text
//! min 1ᵀt   s.t.  ‖b_i − A_i z‖ ≤ t_i         (one SOC(3) per sample)
//!                 lower_j ≤ (B z)_j ≤ upper_j  (NonnegativeCone, or ZeroCone
//!                                               when lower_j = upper_j)
//! ```
//!
//! Clarabel's convention is `A x + s = b`, `s ∈ K`; for a sample the cone rows
//! are `s = [t_i; b_i − A_i z]`.

use std::time::Instant;

use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSettings, DefaultSolver, IPSolver, SolverStatus, SupportedConeT};
use nalgebra::{Vector2, Vector4, Vector6};

use super::{
    CLIP_TOLERANCE, OptimizerError, Reduced, ShapingProblem, Solution, Status, max_violation,
    objective, reduce,
};

/// Settings of [`solve_socp`]. Defaults are Clarabel's own tolerances with a
/// bounded iteration count and time limit so a pathological input cannot hang
/// a request.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SocpOptions {
    /// Interior-point iteration cap (default 200; typical solves take 8–20).
    pub max_iter: u32,
    /// Wall-clock limit in seconds (default 1.0).
    pub time_limit_seconds: f64,
    /// Absolute duality-gap tolerance, N·m (default 1e-8).
    pub tol_gap_abs: f64,
    /// Relative duality-gap tolerance (default 1e-8).
    pub tol_gap_rel: f64,
    /// Primal/dual feasibility tolerance (default 1e-8).
    pub tol_feas: f64,
}

impl Default for SocpOptions {
    fn default() -> Self {
        SocpOptions {
            max_iter: 200,
            time_limit_seconds: 1.0,
            tol_gap_abs: 1e-8,
            tol_gap_rel: 1e-8,
            tol_feas: 1e-8,
        }
    }
}

impl SocpOptions {
    fn validate(&self) -> Result<(), OptimizerError> {
        if self.max_iter == 0 {
            return Err(OptimizerError::InvalidOption {
                name: "max_iter",
                value: 0.0,
                reason: "must be at least 1",
            });
        }
        // Infinity is a legitimate "no time limit"; NaN and non-positive are not.
        if !(self.time_limit_seconds > 0.0) {
            return Err(OptimizerError::InvalidOption {
                name: "time_limit_seconds",
                value: self.time_limit_seconds,
                reason: "must be positive",
            });
        }
        for (name, value) in [
            ("tol_gap_abs", self.tol_gap_abs),
            ("tol_gap_rel", self.tol_gap_rel),
            ("tol_feas", self.tol_feas),
        ] {
            if !(value.is_finite() && value > 0.0) {
                return Err(OptimizerError::InvalidOption {
                    name,
                    value,
                    reason: "must be positive and finite",
                });
            }
        }
        Ok(())
    }
}

/// One bound row of the conic program: `c_jᵀ z ≤ d` (or `= d`).
#[derive(Debug, Clone, Copy)]
struct BoundRow {
    muscle: usize,
    /// +1 for `(Bz)_j ≤ upper_j`, −1 for `−(Bz)_j ≤ −lower_j`.
    sign: f64,
    rhs: f64,
}

fn status_str(status: SolverStatus) -> &'static str {
    match status {
        SolverStatus::Unsolved => "unsolved",
        SolverStatus::Solved => "solved",
        SolverStatus::PrimalInfeasible => "primal_infeasible",
        SolverStatus::DualInfeasible => "dual_infeasible",
        SolverStatus::AlmostSolved => "almost_solved",
        SolverStatus::AlmostPrimalInfeasible => "almost_primal_infeasible",
        SolverStatus::AlmostDualInfeasible => "almost_dual_infeasible",
        SolverStatus::MaxIterations => "max_iterations",
        SolverStatus::MaxTime => "max_time",
        SolverStatus::NumericalError => "numerical_error",
        SolverStatus::InsufficientProgress => "insufficient_progress",
        SolverStatus::CallbackTerminated => "callback_terminated",
    }
}

/// Solves Eqs. (17)–(21) as a second-order cone program (the default solver).
///
/// Returns the global optimum `v` (and `k_e = v`), the objective recomputed by
/// [`objective`], Clarabel's iteration count and a certified duality gap
/// (see [`Solution::gap`]). Bound violations up to [`CLIP_TOLERANCE`] left by
/// the interior-point method are clipped back into the box; larger ones are
/// left and reported in `max_violation`.
///
/// Errors: invalid input (see [`OptimizerError`]), [`OptimizerError::Infeasible`]
/// when no `v ∈ ker W(θd)` fits the bounds, [`OptimizerError::SolverFailed`]
/// for numerical failures. Iteration and time caps return `Ok` with
/// [`Status::MaxIterations`] / [`Status::MaxTime`] and the last iterate.
pub fn solve_socp(
    problem: &ShapingProblem,
    opts: &SocpOptions,
) -> Result<Solution, OptimizerError> {
    let start = Instant::now();
    opts.validate()?;
    let red = reduce(problem)?;
    red.check_constant_rows()?;
    let n = red.a.len();
    let nx = 4 + n;

    // Constraint rows: equalities first (ZeroCone), then inequalities
    // (NonnegativeCone), then one SOC(3) per sample. Constant rows (B_j ≈ 0)
    // were checked above and are left out: they would be all-zero rows.
    let mut equalities = Vec::new();
    let mut inequalities = Vec::new();
    for j in 0..6 {
        if red.is_constant_row(j) {
            continue;
        }
        if red.lower[j] == red.upper[j] {
            equalities.push(BoundRow {
                muscle: j,
                sign: 1.0,
                rhs: red.upper[j],
            });
        } else {
            inequalities.push(BoundRow {
                muscle: j,
                sign: 1.0,
                rhs: red.upper[j],
            });
            inequalities.push(BoundRow {
                muscle: j,
                sign: -1.0,
                rhs: -red.lower[j],
            });
        }
    }
    let bound_rows: Vec<BoundRow> = equalities.iter().chain(&inequalities).copied().collect();
    let m = bound_rows.len() + 3 * n;

    let mut rows = Vec::with_capacity(4 * bound_rows.len() + 9 * n);
    let mut cols = Vec::with_capacity(rows.capacity());
    let mut vals = Vec::with_capacity(rows.capacity());
    let mut b = Vec::with_capacity(m);
    for (r, row) in bound_rows.iter().enumerate() {
        for c in 0..4 {
            let value = row.sign * red.basis[(row.muscle, c)];
            if value != 0.0 {
                rows.push(r);
                cols.push(c);
                vals.push(value);
            }
        }
        b.push(row.rhs);
    }
    for i in 0..n {
        let r0 = bound_rows.len() + 3 * i;
        rows.push(r0);
        cols.push(4 + i);
        vals.push(-1.0);
        b.push(0.0);
        for k in 0..2 {
            for c in 0..4 {
                let value = red.a[i][(k, c)];
                if value != 0.0 {
                    rows.push(r0 + 1 + k);
                    cols.push(c);
                    vals.push(value);
                }
            }
            b.push(red.b[i][k]);
        }
    }
    let a_mat = CscMatrix::new_from_triplets(m, nx, rows, cols, vals);
    let p_mat = CscMatrix::<f64>::zeros((nx, nx));
    let mut q = vec![0.0; nx];
    q[4..].fill(1.0);

    let mut cones = Vec::with_capacity(2 + n);
    if !equalities.is_empty() {
        cones.push(SupportedConeT::ZeroConeT(equalities.len()));
    }
    if !inequalities.is_empty() {
        cones.push(SupportedConeT::NonnegativeConeT(inequalities.len()));
    }
    cones.extend(std::iter::repeat_n(SupportedConeT::SecondOrderConeT(3), n));

    let settings = DefaultSettings {
        verbose: false,
        max_iter: opts.max_iter,
        time_limit: opts.time_limit_seconds,
        tol_gap_abs: opts.tol_gap_abs,
        tol_gap_rel: opts.tol_gap_rel,
        tol_feas: opts.tol_feas,
        ..DefaultSettings::default()
    };
    let mut solver = DefaultSolver::new(&p_mat, &q, &a_mat, &b, &cones, settings).map_err(|e| {
        OptimizerError::SolverSetup {
            reason: e.to_string(),
        }
    })?;
    solver.solve();
    let sol = &solver.solution;
    let iterations = sol.iterations;
    let status = match sol.status {
        SolverStatus::Solved => Status::Optimal,
        SolverStatus::AlmostSolved => Status::AlmostOptimal,
        SolverStatus::MaxIterations => Status::MaxIterations,
        SolverStatus::MaxTime => Status::MaxTime,
        SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible => {
            return Err(red.infeasible());
        }
        other => {
            return Err(OptimizerError::SolverFailed {
                status: status_str(other),
                iterations,
            });
        }
    };
    let z = Vector4::from_column_slice(&sol.x[..4]);
    if !z.iter().all(|x| x.is_finite()) {
        return Err(OptimizerError::SolverFailed {
            status: "non_finite_iterate",
            iterations,
        });
    }

    let raw_v = red.basis * z;
    let mut v = raw_v;
    for j in 0..6 {
        let (lo, up) = (red.lower[j], red.upper[j]);
        if v[j] < lo && lo - v[j] <= CLIP_TOLERANCE {
            v[j] = lo;
        } else if v[j] > up && v[j] - up <= CLIP_TOLERANCE {
            v[j] = up;
        }
    }
    let f = objective(problem, &v);
    let lb = dual_lower_bound(&red, &bound_rows, &sol.z);
    Ok(Solution {
        v,
        k_e: v,
        objective: f,
        status,
        iterations,
        evaluations: 0,
        max_violation: max_violation(problem, &v),
        gap: lb.map(|lb| (f - lb).max(0.0)),
        repaired: v != raw_v,
        solve_seconds: start.elapsed().as_secs_f64(),
    })
}

/// Lower bound on the optimum from (possibly inexact) dual variables.
///
/// Lagrangian duality for `min Σ‖b_i − A_i z‖ s.t. C z ≤ d` (plus equalities):
/// for any `‖y_i‖ ≤ 1`, `μ ≥ 0` on inequality rows (free on equality rows) and
/// every feasible `z`,
/// `f(z) ≥ Σ y_iᵀ b_i − μᵀ d + zᵀ g`, with `g = Cᵀμ − Σ A_iᵀ y_i`.
/// Clarabel's SOC duals are `[η_i; w_i]` with `y_i = −w_i`; its `g` is only
/// zero to solver tolerance, so `zᵀ g` is bounded below over the box through
/// `v = B z`: `zᵀ g = vᵀ (B g) ≥ Σ_j min(lower_j h_j, upper_j h_j)`, `h = B g`.
/// Because this holds for whatever duals are plugged in (they are first made
/// feasible: `μ` clamped at 0, `y_i` scaled into the unit ball), the bound is
/// rigorous up to floating-point round-off.
fn dual_lower_bound(red: &Reduced, bound_rows: &[BoundRow], dual: &[f64]) -> Option<f64> {
    if !dual.iter().all(|x| x.is_finite()) {
        return None;
    }
    let mut value = 0.0;
    let mut g = Vector4::zeros();
    for (row, &mu) in bound_rows.iter().zip(dual) {
        let equality = red.lower[row.muscle] == red.upper[row.muscle];
        let mu = if equality { mu } else { mu.max(0.0) };
        let c: Vector4<f64> = red.basis.row(row.muscle).transpose() * row.sign;
        g += c * mu;
        value -= mu * row.rhs;
    }
    let offset = bound_rows.len();
    for (i, (a, b)) in red.a.iter().zip(&red.b).enumerate() {
        let w = Vector2::new(dual[offset + 3 * i + 1], dual[offset + 3 * i + 2]);
        let mut y = -w;
        let norm = y.norm();
        if norm > 1.0 {
            y /= norm;
        }
        value += y.dot(b);
        g -= a.transpose() * y;
    }
    let h: Vector6<f64> = red.basis * g;
    let slack: f64 = (0..6)
        .map(|j| (red.lower[j] * h[j]).min(red.upper[j] * h[j]))
        .sum();
    Some(value + slack)
}

#[cfg(test)]
mod tests {
    use super::super::testkit::*;
    use super::*;
    use nalgebra::DMatrix;

    /// A strictly positive internal force in ker W(θd): N p for random p,
    /// resampled until it lies inside [margin, 500 − margin].
    fn interior_internal_force(rng: &mut Rng, p: &ShapingProblem, margin: f64) -> Vector6<f64> {
        loop {
            let q = Vector6::from_fn(|_, _| rng.uniform(100.0, 400.0));
            let v = p.projector * q;
            if v.iter().all(|&x| x > margin && x < 500.0 - margin) {
                return v;
            }
        }
    }

    /// Problems whose bounds are active at the optimum in many cases: either
    /// the paper's [0, 500] with large torques, or a per-muscle box built
    /// around a known feasible point (so it is never empty).
    fn cross_check_problem(rng: &mut Rng, k: usize) -> ShapingProblem {
        let (lo, up) = paper_bounds();
        let n = 3 + k % 17;
        let mut p = realistic(rng, n, lo, up);
        match k % 3 {
            0 => {}
            1 => {
                // Large torques: the unconstrained fit needs forces beyond 500 N.
                for t in &mut p.tau_d {
                    *t *= 4.0;
                }
            }
            _ => {
                let vf = interior_internal_force(rng, &p, 1.0);
                for j in 0..6 {
                    p.lower[j] = (vf[j] - rng.uniform(0.0, 1.0) * vf[j]).max(0.0);
                    p.upper[j] = vf[j] + rng.uniform(5.0, 150.0);
                }
            }
        }
        p
    }

    /// Independent optimality test by convexity: if no feasible point near
    /// the optimum (along random directions, and along the face of active
    /// bounds) nor any random feasible point of the box does better, the
    /// point is the global minimum. Returns how many feasible points were
    /// compared, so the check cannot pass vacuously.
    fn never_beaten(p: &ShapingProblem, sol: &Solution, rng: &mut Rng) -> usize {
        let b = p.null_basis;
        let z0 = b.transpose() * sol.v;
        let f0 = sol.objective;
        let feasible = |v: &Vector6<f64>| max_violation(p, v) <= 0.0;
        // Rows of active bounds, in z-space.
        let active: Vec<usize> = (0..6)
            .filter(|&j| {
                (sol.v[j] - p.lower[j]).abs() < 1e-6 || (sol.v[j] - p.upper[j]).abs() < 1e-6
            })
            .collect();
        let face = if active.is_empty() {
            nalgebra::Matrix4::identity()
        } else {
            let c = DMatrix::from_fn(active.len(), 4, |r, k| b[(active[r], k)]);
            let pinv = c.clone().pseudo_inverse(1e-12).unwrap();
            let proj = DMatrix::<f64>::identity(4, 4) - pinv * c;
            nalgebra::Matrix4::from_fn(|r, k| proj[(r, k)])
        };
        let mut checked = 0;
        for trial in 0..3000 {
            let d = Vector4::from_fn(|_, _| rng.normal());
            let d = if trial % 2 == 0 { face * d } else { d };
            if d.norm() < 1e-12 {
                continue;
            }
            let d = d / d.norm();
            let h = p.upper.amax() * 10f64.powi(-(trial % 7) as i32);
            let v = b * (z0 + d * h);
            if !feasible(&v) {
                continue;
            }
            checked += 1;
            let f = objective(p, &v);
            assert!(
                f >= f0 - 1e-6 * (1.0 + f0),
                "feasible point beats SOCP: {f} < {f0}"
            );
        }
        // Global random feasible points (rejection sampling in the box).
        for _ in 0..3000 {
            let q = Vector6::from_fn(|j, _| rng.uniform(p.lower[j], p.upper[j]));
            let v = p.projector * q;
            if feasible(&v) {
                checked += 1;
                assert!(objective(p, &v) >= f0 - 1e-6 * (1.0 + f0));
            }
        }
        checked
    }

    #[test]
    fn socp_optimum_is_certified_and_never_beaten() {
        let mut rng = Rng::new(2024);
        let mut with_active = 0;
        for k in 0..24 {
            let p = cross_check_problem(&mut rng, k);
            let sol = solve_socp(&p, &SocpOptions::default()).unwrap();
            assert_eq!(sol.status, Status::Optimal, "problem {k}");
            assert!(
                sol.max_violation <= 1e-6,
                "problem {k}: {}",
                sol.max_violation
            );
            assert_eq!(sol.k_e, sol.v);
            assert!((p.projector * sol.v - sol.v).amax() < 1e-8);
            assert!((objective(&p, &sol.k_e) - sol.objective).abs() < 1e-12);
            let gap = sol.gap.expect("dual certificate");
            assert!(
                gap <= 1e-6 * (1.0 + sol.objective),
                "problem {k}: gap {gap}"
            );
            let checked = never_beaten(&p, &sol, &mut rng);
            assert!(
                checked >= 100,
                "problem {k}: only {checked} feasible comparisons"
            );
            if (0..6).any(|j| sol.v[j] - p.lower[j] < 1e-6 || p.upper[j] - sol.v[j] < 1e-6) {
                with_active += 1;
            }
        }
        assert!(
            with_active >= 8,
            "only {with_active} problems with active bounds"
        );
    }

    #[test]
    fn dual_bound_is_below_every_feasible_point() {
        // Weak duality: f(v) − gap is a lower bound, so no feasible point of
        // the box may fall below it.
        let mut rng = Rng::new(99);
        for k in 0..6 {
            let p = cross_check_problem(&mut rng, k);
            let sol = solve_socp(&p, &SocpOptions::default()).unwrap();
            let lb = sol.objective - sol.gap.unwrap();
            for _ in 0..2000 {
                let q = Vector6::from_fn(|j, _| rng.uniform(p.lower[j], p.upper[j]));
                let v = p.projector * q;
                if max_violation(&p, &v) <= 0.0 {
                    assert!(objective(&p, &v) >= lb - 1e-9 * (1.0 + lb));
                }
            }
        }
    }

    #[test]
    fn interior_exact_fit_is_recovered() {
        let mut rng = Rng::new(5);
        for _ in 0..10 {
            let (lo, up) = paper_bounds();
            let mut p = realistic(&mut rng, 12, lo, up);
            let v_star = interior_internal_force(&mut rng, &p, 20.0);
            p.tau_d = p.w_samples.iter().map(|w| w * v_star).collect();
            let sol = solve_socp(&p, &SocpOptions::default()).unwrap();
            let scale: f64 = p.tau_d.iter().map(|t| t.norm()).sum();
            assert!(sol.objective <= 1e-7 * scale, "objective {}", sol.objective);
            assert!((sol.v - v_star).amax() <= 1e-4, "{} vs {}", sol.v, v_star);
            assert_eq!(sol.max_violation, 0.0);
        }
    }

    #[test]
    fn zero_torque_gives_zero_objective() {
        let mut rng = Rng::new(3);
        let (lo, up) = paper_bounds();
        let mut p = realistic(&mut rng, 6, lo, up);
        for t in &mut p.tau_d {
            *t = Vector2::zeros();
        }
        let sol = solve_socp(&p, &SocpOptions::default()).unwrap();
        assert!(sol.objective <= 1e-7, "{}", sol.objective);
        assert!(sol.max_violation <= 1e-9);
    }

    #[test]
    fn equal_bounds_pin_the_muscle() {
        let mut rng = Rng::new(17);
        for k in 0..5 {
            let (lo, up) = paper_bounds();
            let mut p = realistic(&mut rng, 10, lo, up);
            let relaxed = solve_socp(&p, &SocpOptions::default()).unwrap();
            let vf = interior_internal_force(&mut rng, &p, 20.0);
            let j = k % 6;
            p.lower[j] = vf[j];
            p.upper[j] = vf[j];
            let sol = solve_socp(&p, &SocpOptions::default()).unwrap();
            assert!(matches!(
                sol.status,
                Status::Optimal | Status::AlmostOptimal
            ));
            assert!(
                (sol.v[j] - vf[j]).abs() <= 1e-6,
                "{} vs {}",
                sol.v[j],
                vf[j]
            );
            assert!(sol.max_violation <= 1e-6);
            // Pinning shrinks the feasible set: never better than relaxed.
            assert!(sol.objective >= relaxed.objective - 1e-6 * (1.0 + relaxed.objective));
        }
    }

    /// Flexors (muscles 0, 4 on the shoulder) forced ≥ 400 N, extensors (1, 5)
    /// ≤ 1 N: the shoulder torque W(θd)v cannot vanish, so no internal force
    /// exists.
    fn infeasible_problem() -> ShapingProblem {
        let mut rng = Rng::new(1);
        let (mut lo, mut up) = paper_bounds();
        lo[0] = 400.0;
        lo[4] = 400.0;
        up[1] = 1.0;
        up[5] = 1.0;
        realistic(&mut rng, 5, lo, up)
    }

    #[test]
    fn infeasible_bounds_are_reported() {
        let p = infeasible_problem();
        let err = solve_socp(&p, &SocpOptions::default()).unwrap_err();
        assert!(matches!(err, OptimizerError::Infeasible { .. }), "{err:?}");
        assert!(err.to_string().contains("lower"));

        // Every muscle pinned to a force outside ker W(θd).
        let mut rng = Rng::new(2);
        let (lo, up) = paper_bounds();
        let mut p = realistic(&mut rng, 5, lo, up);
        let c =
            Vector6::repeat(100.0) - p.projector * Vector6::repeat(100.0) + Vector6::repeat(1.0);
        let c = c - p.projector * c;
        p.lower = c;
        p.upper = c;
        assert!(matches!(
            solve_socp(&p, &SocpOptions::default()).unwrap_err(),
            OptimizerError::Infeasible { .. }
        ));
    }

    #[test]
    fn invalid_inputs_and_options_are_errors() {
        let mut rng = Rng::new(4);
        let (lo, up) = paper_bounds();
        let base = realistic(&mut rng, 4, lo, up);
        let opts = SocpOptions::default();

        let mut p = base.clone();
        p.w_samples.clear();
        p.tau_d.clear();
        assert_eq!(
            solve_socp(&p, &opts).unwrap_err(),
            OptimizerError::EmptyProblem
        );

        let mut p = base.clone();
        p.lower[2] = 10.0;
        p.upper[2] = 5.0;
        assert!(matches!(
            solve_socp(&p, &opts).unwrap_err(),
            OptimizerError::InvertedBounds { muscle: 2, .. }
        ));

        let mut p = base.clone();
        p.projector[(0, 0)] = f64::NAN;
        assert!(matches!(
            solve_socp(&p, &opts).unwrap_err(),
            OptimizerError::NonFinite {
                field: "projector",
                ..
            }
        ));

        for bad in [
            SocpOptions {
                max_iter: 0,
                ..opts
            },
            SocpOptions {
                time_limit_seconds: 0.0,
                ..opts
            },
            SocpOptions {
                time_limit_seconds: f64::NAN,
                ..opts
            },
            SocpOptions {
                tol_feas: -1.0,
                ..opts
            },
        ] {
            assert!(matches!(
                solve_socp(&base, &bad).unwrap_err(),
                OptimizerError::InvalidOption { .. }
            ));
        }
        // An unreachable iteration cap is a status, not an error.
        let sol = solve_socp(
            &base,
            &SocpOptions {
                max_iter: 1,
                ..opts
            },
        )
        .unwrap();
        assert_eq!(sol.status, Status::MaxIterations);
        assert_eq!(sol.iterations, 1);
    }
}
