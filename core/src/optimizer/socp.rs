//! Second-order cone formulation of Eqs. (17)–(21), solved by the dense
//! interior-point method of the `ipm` module (fast path) or Clarabel (fallback).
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
//! are `s = [t_i; b_i − A_i z]`. An optional stiffness requirement adds
//! `s = [a + c − 2k_min; 2b; a − c] ∈ SOC(3)` with `H(Bz) = [[a, b], [b, c]]`
//! (`λ_min(H) ≥ k_min` ⇔ `√((a − c)² + 4b²) ≤ a + c − 2k_min`). An optional
//! drift bound (`super::drift`) adds a variable `κ` after `t`, the cones
//! `[a + c − 2κ; 2b; a − c] ∈ SOC(3)` and `[c κ; diag(g) B z] ∈ SOC(7)` and
//! the row `κ ≥ k_min`; those programs go to Clarabel.

use std::time::Instant;

use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSettings, DefaultSolver, IPSolver, SolverStatus, SupportedConeT};
use nalgebra::{Matrix3x4, SMatrix, SVector, Vector2, Vector3, Vector4, Vector6};

use super::drift::ReducedDrift;
use super::ipm;
use super::{
    Backend, CLIP_TOLERANCE, OptimizerError, Reduced, ReducedStiffness, ShapingProblem, Solution,
    Status, drift_report, least_tension_aim, least_tension_cap, max_violation, objective, reduce,
    stiffness_report,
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
    /// Absolute duality-gap tolerance, N·m (default 1e-10: the optimum is flat along some tensions, so a looser stop leaves v up to 0.06 N from the optimum, see docs/python-comparison.md).
    pub tol_gap_abs: f64,
    /// Relative duality-gap tolerance (default 1e-10).
    pub tol_gap_rel: f64,
    /// Primal/dual feasibility tolerance (default 1e-10).
    pub tol_feas: f64,
    /// Run the least-tension stage after the first (default `true`); off,
    /// the answer is the Eq. (17) optimum the interior point stopped at.
    pub least_tension: bool,
}

impl Default for SocpOptions {
    fn default() -> Self {
        SocpOptions {
            max_iter: 200,
            time_limit_seconds: 1.0,
            tol_gap_abs: 1e-10,
            tol_gap_rel: 1e-10,
            tol_feas: 1e-10,
            least_tension: true,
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
        if self.time_limit_seconds.is_nan() || self.time_limit_seconds <= 0.0 {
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
pub(super) struct BoundRow {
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
/// [`objective`], the backend's iteration count and a certified duality gap
/// (see [`Solution::gap`]). Bound violations up to [`CLIP_TOLERANCE`] left by
/// the interior-point method are clipped back into the box; larger ones are
/// left and reported in `max_violation`.
///
/// Two backends ([`Solution::backend`]): a dense interior-point method
/// specialised to this program ([`Backend::DenseIpm`], O(n) per iteration) is tried
/// first; its answer is used only if it converged to
/// [`IPM_TOLERANCE`] (or the options, if tighter), lies in the box and its
/// certified gap is at most `tol_gap_abs + tol_gap_rel·f`. Otherwise — and
/// always when some muscle has `lower = upper` — Clarabel solves the program
/// ([`Backend::Clarabel`]) and alone decides infeasibility.
///
/// With a [`Stiffness`](super::Stiffness) the program gets one more cone,
/// `[a + c − 2k_min; 2b; a − c] ∈ SOC(3)` for `H(Bz) = [[a, b], [b, c]]`, i.e.
/// `λ_min(H(v)) ≥ k_min`, and the gap certifies the optimum of that problem.
///
/// Errors: invalid input (see [`OptimizerError`]), [`OptimizerError::Infeasible`]
/// when no `v ∈ ker W(θd)` fits the bounds, [`OptimizerError::StiffnessInfeasible`]
/// when some do but none is stiff enough (decided by a second solve without
/// the stiffness cone), [`OptimizerError::SolverFailed`] for numerical
/// failures. Iteration and time caps return `Ok` with
/// [`Status::MaxIterations`] / [`Status::MaxTime`] and the last iterate.
pub fn solve_socp(
    problem: &ShapingProblem,
    opts: &SocpOptions,
) -> Result<Solution, OptimizerError> {
    let start = Instant::now();
    opts.validate()?;
    let red = reduce(problem)?;
    red.check_constant_rows()?;

    let program = Program::new(&red, red.stiffness.as_ref(), red.drift.as_ref());
    let first = match dense_ipm(problem, &program, opts, start) {
        Some(sol) => sol,
        None => clarabel(problem, &program, opts, start)?,
    };
    Ok(least_tension(problem, &program, opts, first, start))
}

/// The least-tension stage: among tensions with Eq. (17) at most
/// `f*·(1 + ε) + δ` (plus the bounds and the stiffness cone of the first
/// stage), the one of least `‖v‖ = ‖z‖`, solved by Clarabel as
///
/// ```text
/// min s  s.t.  ‖z‖ ≤ s,  ‖b_i − A_i z‖ ≤ t_i,  Σ t_i ≤ cap,  bounds,  stiffness
/// ```
///
/// over `[z; t; s]`, with the cap moved inwards by `δ/2`. A solved answer,
/// after the round-off clip of the first stage, replaces `first` by the
/// acceptance rule both solvers share ([`Solution::adopt_least_tension`]).
/// Skipped unless the first stage is (almost) optimal.
fn least_tension(
    problem: &ShapingProblem,
    program: &Program,
    opts: &SocpOptions,
    mut first: Solution,
    start: Instant,
) -> Solution {
    first.first_stage_objective = first.objective;
    first.first_stage_v = first.v;
    if !opts.least_tension || !matches!(first.status, Status::Optimal | Status::AlmostOptimal) {
        return first;
    }
    let stage = Program {
        cap: Some(least_tension_aim(least_tension_cap(first.objective))),
        ..program.clone()
    };
    if let Ok(solver) = stage.solve(opts)
        && solver.solution.status == SolverStatus::Solved
    {
        let z = Vector4::from_column_slice(&solver.solution.x[..4]);
        if z.iter().all(|x| x.is_finite()) {
            first.adopt_least_tension(problem, clip(program.red, &(program.red.basis * z)));
        }
    }
    first.solve_seconds = start.elapsed().as_secs_f64();
    first
}

/// `v` with interior-point round-off (≤ [`CLIP_TOLERANCE`]) clipped into the box.
fn clip(red: &Reduced, raw_v: &Vector6<f64>) -> Vector6<f64> {
    let mut v = *raw_v;
    for j in 0..6 {
        let (lo, up) = (red.lower[j], red.upper[j]);
        if v[j] < lo && lo - v[j] <= CLIP_TOLERANCE {
            v[j] = lo;
        } else if v[j] > up && v[j] - up <= CLIP_TOLERANCE {
            v[j] = up;
        }
    }
    v
}

/// Stopping tolerance of the dense interior-point method on the relative
/// gap and the residuals (the options' tolerances when those are tighter).
/// Tighter than Clarabel's default 1e-10 because the optimum is flat along
/// some tensions (v is only fixed to about √tolerance of the force scale),
/// and the extra iterations cost a few microseconds here.
pub const IPM_TOLERANCE: f64 = 1e-12;

/// Newton-step cap of the dense interior-point method (the options' cap if
/// lower); converged solves take about 10–20.
pub const IPM_MAX_ITER: u32 = 60;

/// The fast path: the dense interior-point method, or `None` to fall back.
pub(super) fn dense_ipm(
    problem: &ShapingProblem,
    program: &Program,
    opts: &SocpOptions,
    start: Instant,
) -> Option<Solution> {
    let cone = program.cone_program()?;
    let max_iter = opts.max_iter.min(IPM_MAX_ITER);
    // Stage 1 stops early and polishes; stage 2 resumes to the tight
    // tolerance if no polished point was certified.
    let stages = [
        ipm::Settings {
            max_iter,
            gap_abs: IPM_POLISH_TOLERANCE,
            gap_rel: IPM_POLISH_TOLERANCE,
            feas: IPM_POLISH_TOLERANCE,
        },
        ipm::Settings {
            max_iter,
            gap_abs: opts.tol_gap_abs.min(IPM_TOLERANCE),
            gap_rel: opts.tol_gap_rel.min(IPM_TOLERANCE),
            feas: opts.tol_feas.min(IPM_TOLERANCE),
        },
    ];
    let mut solver = ipm::Ipm::new(&cone);
    for settings in &stages {
        let converged = solver.run(settings);
        let out = solver.outcome(converged);
        if !(out.converged || out.merit <= ipm::POLISH_MERIT) {
            continue;
        }
        // The polished point first (more accurate where the optimum is
        // flat), then the iterate itself; each only with its certificate.
        let polished = ipm::polish(&cone, &out);
        let candidates = polished
            .iter()
            .map(|(z, dual)| (z, dual.as_slice()))
            .chain(std::iter::once((&out.z, out.dual.as_slice())));
        for (z, dual) in candidates {
            if !z.iter().all(|x| x.is_finite()) {
                continue;
            }
            let sol = finish(
                problem,
                program,
                z,
                dual,
                Status::Optimal,
                out.iterations,
                Backend::DenseIpm,
                start,
            );
            let certified = sol.gap.is_some_and(|gap| {
                gap <= opts.tol_gap_abs + opts.tol_gap_rel * sol.objective.abs()
            });
            if certified && sol.max_violation == 0.0 {
                return Some(sol);
            }
        }
    }
    None
}

/// Tolerance at which the dense interior-point method first stops to
/// polish (see `ipm::polish`); resumed to [`IPM_TOLERANCE`] only if no
/// polished point is certified.
pub const IPM_POLISH_TOLERANCE: f64 = 1e-9;

/// The general path: Clarabel, which also classifies infeasibility.
pub(super) fn clarabel(
    problem: &ShapingProblem,
    program: &Program,
    opts: &SocpOptions,
    start: Instant,
) -> Result<Solution, OptimizerError> {
    let red = program.red;
    let solver = program.solve(opts)?;
    let sol = &solver.solution;
    let iterations = sol.iterations;
    let status = match sol.status {
        SolverStatus::Solved => Status::Optimal,
        SolverStatus::AlmostSolved => Status::AlmostOptimal,
        SolverStatus::MaxIterations => Status::MaxIterations,
        SolverStatus::MaxTime => Status::MaxTime,
        SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible => {
            return Err(infeasibility(red, opts));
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
    Ok(finish(
        problem,
        program,
        &z,
        &sol.z,
        status,
        iterations,
        Backend::Clarabel,
        start,
    ))
}

/// The [`Solution`] of a backend's `z` and duals: `v = Bz` with round-off
/// clipped into the box, Eq. (17) recomputed, the certified gap.
#[allow(clippy::too_many_arguments)]
fn finish(
    problem: &ShapingProblem,
    program: &Program,
    z: &Vector4<f64>,
    dual: &[f64],
    status: Status,
    iterations: u32,
    backend: Backend,
    start: Instant,
) -> Solution {
    let red = program.red;
    let raw_v = red.basis * z;
    let v = clip(red, &raw_v);
    let f = objective(problem, &v);
    let lb = program.dual_lower_bound(dual);
    let (min_eigenvalue, stiffness_shortfall) = stiffness_report(problem, &v);
    let (drift_ratio, drift_excess) = drift_report(problem, &v);
    Solution {
        v,
        k_e: v,
        objective: f,
        first_stage_objective: f,
        first_stage_v: v,
        least_tension: false,
        status,
        iterations,
        evaluations: 0,
        max_violation: max_violation(problem, &v),
        min_eigenvalue,
        stiffness_shortfall,
        drift_ratio,
        drift_excess,
        gap: lb.map(|lb| (f - lb).max(0.0)),
        repaired: v != raw_v,
        backend,
        solve_seconds: start.elapsed().as_secs_f64(),
    }
}

/// Which constraint made the program infeasible, peeled off from the last
/// added: the drift bound ([`OptimizerError::DriftInfeasible`]) when the box
/// and the stiffness cone alone are feasible, else the stiffness cone
/// ([`OptimizerError::StiffnessInfeasible`]) when the box alone is, else the
/// box ([`OptimizerError::Infeasible`]); each decided by re-solving without
/// the constraint. A re-solve that fails numerically counts as infeasible,
/// so the box is the answer of last resort.
fn infeasibility(red: &Reduced, opts: &SocpOptions) -> OptimizerError {
    let feasible = |program: Program| {
        program.solve(opts).is_ok_and(|solver| {
            matches!(
                solver.solution.status,
                SolverStatus::Solved
                    | SolverStatus::AlmostSolved
                    | SolverStatus::MaxIterations
                    | SolverStatus::MaxTime
            )
        })
    };
    if let Some(d) = &red.drift
        && feasible(Program::new(red, red.stiffness.as_ref(), None))
    {
        return red.drift_infeasible(d.max_ratio);
    }
    match &red.stiffness {
        Some(st) if feasible(Program::new(red, None, None)) => red.stiffness_infeasible(st.k_min),
        _ => red.infeasible(),
    }
}

/// The drift bound's two cones as rows of `G x + s = 0` (`x = [z; …; κ]`):
/// `[a + c − 2κ; 2b; a − c] ∈ SOC(3)` (`K(Bz) ⪰ κ I`) with `z`-part
/// `k_z` (the stiffness cone's rows at `k_min = 0`) and `κ` coefficient
/// `+2` in its first row, and `[c κ; diag(g) B z] ∈ SOC(7)` with `z`-part
/// `−diag(g) B` and `κ` coefficient `−c` in its first row; then the
/// NonnegativeCone row `κ − k_min ≥ 0` (`κ` coefficient `−1`, `h = −k_min`),
/// without which `z = 0, κ = 0` would meet both cones.
#[derive(Clone, Copy)]
pub(super) struct DriftCones {
    k_z: Matrix3x4<f64>,
    d_z: SMatrix<f64, 7, 4>,
    ratio: f64,
    kappa_min: f64,
    kappa_max: f64,
}

/// Constraint rows of [`DriftCones`]: SOC(3), SOC(7) and one nonnegative row.
const DRIFT_ROWS: usize = 11;

impl DriftCones {
    fn new(d: &ReducedDrift) -> Self {
        let mut d_z = SMatrix::<f64, 7, 4>::zeros();
        d_z.fixed_rows_mut::<6>(1).copy_from(&(-d.gains));
        DriftCones {
            k_z: stiffness_cone(&d.stiffness).0,
            d_z,
            ratio: d.max_ratio,
            kappa_min: d.stiffness.k_min,
            kappa_max: d.kappa_max,
        }
    }
}

/// The stiffness cone as rows of `G z + s = e`: `s = e − G z =
/// [a + c − 2k_min; 2b; a − c]` with `a = αᵀz`, `b = βᵀz`, `c = γᵀz`.
fn stiffness_cone(st: &ReducedStiffness) -> (Matrix3x4<f64>, Vector3<f64>) {
    let g = Matrix3x4::from_rows(&[
        (-(st.alpha + st.gamma)).transpose(),
        (st.beta * -2.0).transpose(),
        (-(st.alpha - st.gamma)).transpose(),
    ]);
    (g, Vector3::new(-2.0 * st.k_min, 0.0, 0.0))
}

/// The conic program of one solve, shared by both backends and the dual bound.
///
/// Constraint rows (`G x + s = h`, `x = [z; t]`): equalities first
/// (ZeroCone), then inequalities (NonnegativeCone), then one SOC(3)
/// `s = [t_i; b_i − A_i z]` per sample, then the stiffness SOC(3) if any,
/// then the drift bound's SOC(3) and SOC(7) if any ([`DriftCones`], with
/// `κ` appended to `x`). Constant rows (B_j ≈ 0) were checked by the caller
/// and are left out: they would be all-zero rows.
///
/// With `cap` (the least-tension stage) the variables are `x = [z; t; κ?; s]`,
/// the objective is `s`, and two cones follow the rows above: one
/// NonnegativeCone row `cap − Σ t_i ≥ 0` and `[s; z] ∈ SOC(5)`. Only
/// Clarabel solves that program, and it has no dual bound.
#[derive(Clone)]
pub(super) struct Program<'a> {
    pub(super) red: &'a Reduced,
    stiffness: Option<(Matrix3x4<f64>, Vector3<f64>)>,
    drift: Option<DriftCones>,
    pub(super) bound_rows: Vec<BoundRow>,
    equalities: usize,
    cap: Option<f64>,
}

impl<'a> Program<'a> {
    pub(super) fn new(
        red: &'a Reduced,
        stiffness: Option<&'a ReducedStiffness>,
        drift: Option<&'a ReducedDrift>,
    ) -> Self {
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
        let n_eq = equalities.len();
        Program {
            red,
            stiffness: stiffness.map(stiffness_cone),
            drift: drift.map(DriftCones::new),
            bound_rows: equalities.into_iter().chain(inequalities).collect(),
            equalities: n_eq,
            cap: None,
        }
    }

    /// Number of constraint rows.
    fn rows(&self) -> usize {
        self.bound_rows.len()
            + 3 * self.red.a.len()
            + if self.stiffness.is_some() { 3 } else { 0 }
            + if self.drift.is_some() { DRIFT_ROWS } else { 0 }
            + if self.cap.is_some() { 6 } else { 0 }
    }

    /// Column of `κ` (after `z` and `t`), with a drift bound.
    fn kappa_column(&self) -> Option<usize> {
        self.drift.map(|_| 4 + self.red.a.len())
    }

    /// Number of variables: `z`, `t`, then `κ` and `s` when present.
    fn columns(&self) -> usize {
        4 + self.red.a.len() + usize::from(self.drift.is_some()) + usize::from(self.cap.is_some())
    }

    /// `c_r` of a bound row: `c_rᵀ z ≤ rhs` (or `=`).
    fn bound_coefficients(&self, row: &BoundRow) -> Vector4<f64> {
        self.red.basis.row(row.muscle).transpose() * row.sign
    }

    /// The program in the dense IPM's form, same row layout; `None` with
    /// equality rows, the least-tension cap or a drift bound, which the
    /// dense method does not handle.
    pub(super) fn cone_program(&self) -> Option<ipm::ConeProgram> {
        if self.equalities > 0 || self.cap.is_some() || self.drift.is_some() {
            return None;
        }
        let red = self.red;
        let n = red.a.len();
        let k = n + usize::from(self.stiffness.is_some());
        let mut cone = ipm::ConeProgram {
            lp_c: Vec::with_capacity(self.bound_rows.len()),
            lp_d: Vec::with_capacity(self.bound_rows.len()),
            soc_g: Vec::with_capacity(k),
            soc_h: Vec::with_capacity(k),
            epigraph: n,
        };
        for row in &self.bound_rows {
            cone.lp_c.push(self.bound_coefficients(row));
            cone.lp_d.push(row.rhs);
        }
        for (a, b) in red.a.iter().zip(&red.b) {
            let mut g = Matrix3x4::zeros();
            g.fixed_rows_mut::<2>(1).copy_from(a);
            cone.soc_g.push(g);
            cone.soc_h.push(Vector3::new(0.0, b[0], b[1]));
        }
        if let Some((g, e)) = self.stiffness {
            cone.soc_g.push(g);
            cone.soc_h.push(e);
        }
        Some(cone)
    }

    /// Clarabel's `A` (as triplets, in the row layout of [`Program`]) and `b`.
    pub(super) fn clarabel_data(&self) -> (Triplets, Vec<f64>) {
        let red = self.red;
        let n = red.a.len();
        let m = self.rows();
        // Clarabel's `A` as triplets (non-zeros only) and `b`.
        let cap = 4 * self.bound_rows.len() + 9 * n + 12;
        let mut t = Triplets {
            rows: Vec::with_capacity(cap),
            cols: Vec::with_capacity(cap),
            vals: Vec::with_capacity(cap),
        };
        let mut b = Vec::with_capacity(m);
        for (r, row) in self.bound_rows.iter().enumerate() {
            t.push_z_row(r, &self.bound_coefficients(row));
            b.push(row.rhs);
        }
        let offset = self.bound_rows.len();
        for (i, (a, bi)) in red.a.iter().zip(&red.b).enumerate() {
            let r0 = offset + 3 * i;
            t.push(r0, 4 + i, -1.0);
            b.push(0.0);
            for k in 0..2 {
                t.push_z_row(r0 + 1 + k, &a.row(k).transpose());
                b.push(bi[k]);
            }
        }
        if let Some((g, e)) = &self.stiffness {
            let r0 = offset + 3 * n;
            for k in 0..3 {
                t.push_z_row(r0 + k, &g.row(k).transpose());
            }
            b.extend(e.iter());
        }
        if let (Some(d), Some(kappa)) = (&self.drift, self.kappa_column()) {
            let r0 = b.len();
            for k in 0..3 {
                t.push_z_row(r0 + k, &d.k_z.row(k).transpose());
            }
            t.push(r0, kappa, 2.0);
            for k in 0..7 {
                t.push_z_row(r0 + 3 + k, &d.d_z.row(k).transpose());
            }
            t.push(r0 + 3, kappa, -d.ratio);
            t.push(r0 + 10, kappa, -1.0);
            b.extend([0.0; 10]);
            b.push(-d.kappa_min);
        }
        if let Some(cap) = self.cap {
            // cap − Σ t_i ≥ 0, then s_cone = [s; z] ∈ SOC(5).
            let r0 = b.len();
            for i in 0..n {
                t.push(r0, 4 + i, 1.0);
            }
            b.push(cap);
            t.push(r0 + 1, self.columns() - 1, -1.0);
            for k in 0..4 {
                t.push(r0 + 2 + k, k, -1.0);
            }
            b.extend([0.0; 5]);
        }
        (t, b)
    }

    fn solve(&self, opts: &SocpOptions) -> Result<DefaultSolver, OptimizerError> {
        let n = self.red.a.len();
        let nx = self.columns();
        let (t, b) = self.clarabel_data();
        let a_mat = CscMatrix::new_from_triplets(b.len(), nx, t.rows, t.cols, t.vals);
        let p_mat = CscMatrix::<f64>::zeros((nx, nx));
        let mut q = vec![0.0; nx];
        if self.cap.is_some() {
            q[nx - 1] = 1.0;
        } else {
            q[4..4 + n].fill(1.0);
        }

        let inequalities = self.bound_rows.len() - self.equalities;
        let mut cones = Vec::with_capacity(3 + n);
        if self.equalities > 0 {
            cones.push(SupportedConeT::ZeroConeT(self.equalities));
        }
        if inequalities > 0 {
            cones.push(SupportedConeT::NonnegativeConeT(inequalities));
        }
        cones.extend(std::iter::repeat_n(SupportedConeT::SecondOrderConeT(3), n));
        if self.stiffness.is_some() {
            cones.push(SupportedConeT::SecondOrderConeT(3));
        }
        if self.drift.is_some() {
            cones.push(SupportedConeT::SecondOrderConeT(3));
            cones.push(SupportedConeT::SecondOrderConeT(7));
            cones.push(SupportedConeT::NonnegativeConeT(1));
        }
        if self.cap.is_some() {
            cones.push(SupportedConeT::NonnegativeConeT(1));
            cones.push(SupportedConeT::SecondOrderConeT(5));
        }

        let settings = DefaultSettings {
            verbose: false,
            max_iter: opts.max_iter,
            time_limit: opts.time_limit_seconds,
            tol_gap_abs: opts.tol_gap_abs,
            tol_gap_rel: opts.tol_gap_rel,
            tol_feas: opts.tol_feas,
            ..DefaultSettings::default()
        };
        let mut solver =
            DefaultSolver::new(&p_mat, &q, &a_mat, &b, &cones, settings).map_err(|e| {
                OptimizerError::SolverSetup {
                    reason: e.to_string(),
                }
            })?;
        solver.solve();
        Ok(solver)
    }

    /// Lower bound on the optimum from (possibly inexact) dual variables of
    /// either backend (both use the row layout of [`Program`], with Clarabel's
    /// sign convention `G x + s = h`, `λ ∈ K*`).
    ///
    /// Lagrangian duality for `min Σ‖b_i − A_i z‖ s.t. C z ≤ d` (plus
    /// equalities, plus the stiffness cone `s(z) = e − G z ∈ SOC`): for any
    /// `‖y_i‖ ≤ 1`, `μ ≥ 0` on inequality rows (free on equality rows),
    /// `σ ∈ SOC` (self-dual) and every feasible `z`,
    /// `f(z) ≥ Σ y_iᵀ(b_i − A_i z) − μᵀ(d − C z) − σᵀ(e − G z)`
    /// `     = Σ y_iᵀ b_i − μᵀ d − σᵀ e + zᵀ g`, `g = Cᵀμ + Gᵀσ − Σ A_iᵀ y_i`,
    /// since each subtracted product is ≥ 0 on the feasible set.
    /// The SOC duals are `[η_i; w_i]` with `y_i = −w_i`; `g` is only
    /// zero to solver tolerance, so `zᵀ g` is bounded below over the box
    /// through `v = B z`: `zᵀ g = vᵀ (B g) ≥ Σ_j min(lower_j h_j, upper_j h_j)`,
    /// `h = B g` (valid because the stiff feasible set lies inside the box).
    /// With a drift bound the cones also involve `κ`, whose coefficient
    /// `g_κ` is bounded over `k_min ≤ κ ≤ κ_max` (every feasible `z` has a
    /// feasible `κ` there) by `min(k_min g_κ, κ_max g_κ)`.
    /// Because this holds for whatever duals are plugged in (they are first
    /// made feasible: `μ` clamped at 0, `y_i` scaled into the unit ball, `σ`
    /// projected onto the cone), the bound is rigorous up to floating-point
    /// round-off.
    fn dual_lower_bound(&self, dual: &[f64]) -> Option<f64> {
        let red = self.red;
        if self.cap.is_some() || dual.len() != self.rows() || !dual.iter().all(|x| x.is_finite()) {
            return None;
        }
        let mut value = 0.0;
        let mut g = Vector4::zeros();
        for (r, (row, &mu)) in self.bound_rows.iter().zip(dual).enumerate() {
            let mu = if r < self.equalities { mu } else { mu.max(0.0) };
            g += self.bound_coefficients(row) * mu;
            value -= mu * row.rhs;
        }
        let offset = self.bound_rows.len();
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
        let mut r0 = offset + 3 * red.a.len();
        if let Some((gs, e)) = &self.stiffness {
            let sigma = project_soc(&Vector3::from_column_slice(&dual[r0..r0 + 3]));
            g += gs.transpose() * sigma;
            value -= e.dot(&sigma);
            r0 += 3;
        }
        let mut kappa_slack = 0.0;
        if let Some(d) = &self.drift {
            let sigma_k = project_soc(&Vector3::from_column_slice(&dual[r0..r0 + 3]));
            let sigma_d = project_soc(&SVector::<f64, 7>::from_column_slice(
                &dual[r0 + 3..r0 + 10],
            ));
            let mu = dual[r0 + 10].max(0.0);
            g += d.k_z.transpose() * sigma_k + d.d_z.transpose() * sigma_d;
            let g_kappa = 2.0 * sigma_k[0] - d.ratio * sigma_d[0] - mu;
            value += mu * d.kappa_min;
            kappa_slack = (d.kappa_min * g_kappa).min(d.kappa_max * g_kappa);
        }
        let h: Vector6<f64> = red.basis * g;
        let slack: f64 = (0..6)
            .map(|j| (red.lower[j] * h[j]).min(red.upper[j] * h[j]))
            .sum();
        Some(value + slack + kappa_slack)
    }
}

/// Clarabel's constraint matrix under construction.
pub(super) struct Triplets {
    pub(super) rows: Vec<usize>,
    pub(super) cols: Vec<usize>,
    pub(super) vals: Vec<f64>,
}

impl Triplets {
    fn push(&mut self, r: usize, c: usize, value: f64) {
        self.rows.push(r);
        self.cols.push(c);
        self.vals.push(value);
    }

    /// Appends `A[r, 0..4] = coefficients` (non-zeros only).
    fn push_z_row(&mut self, r: usize, coefficients: &Vector4<f64>) {
        for (c, &value) in coefficients.iter().enumerate() {
            if value != 0.0 {
                self.push(r, c, value);
            }
        }
    }
}

/// Euclidean projection onto `SOC(D) = {(t, u) : ‖u‖ ≤ t}`.
fn project_soc<const D: usize>(x: &SVector<f64, D>) -> SVector<f64, D> {
    let t = x[0];
    let r = x.rows(1, D - 1).norm();
    if r <= t {
        *x
    } else if r <= -t {
        SVector::zeros()
    } else {
        let k = 0.5 * (t + r);
        let mut p = x * (k / r);
        p[0] = k;
        p
    }
}

#[cfg(test)]
mod tests {
    use super::super::testkit::*;
    use super::*;
    use nalgebra::DMatrix;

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
        for trial in 0..3000i32 {
            let d = Vector4::from_fn(|_, _| rng.normal());
            let d = if trial % 2 == 0 { face * d } else { d };
            if d.norm() < 1e-12 {
                continue;
            }
            let d = d / d.norm();
            let h = p.upper.amax() * 10f64.powi(-(trial % 7));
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
            let sol = solve_socp(&p, &first_stage_socp()).unwrap();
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
                checked >= 30,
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
            let sol = solve_socp(&p, &first_stage_socp()).unwrap();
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
            let sol = solve_socp(&p, &first_stage_socp()).unwrap();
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
        let sol = solve_socp(&p, &first_stage_socp()).unwrap();
        assert!(sol.objective <= 1e-7, "{}", sol.objective);
        assert!(sol.max_violation <= 1e-9);
    }

    #[test]
    fn equal_bounds_pin_the_muscle() {
        let mut rng = Rng::new(17);
        for k in 0..5 {
            let (lo, up) = paper_bounds();
            let mut p = realistic(&mut rng, 10, lo, up);
            let relaxed = solve_socp(&p, &first_stage_socp()).unwrap();
            let vf = interior_internal_force(&mut rng, &p, 20.0);
            let j = k % 6;
            p.lower[j] = vf[j];
            p.upper[j] = vf[j];
            let sol = solve_socp(&p, &first_stage_socp()).unwrap();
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
        let err = solve_socp(&p, &first_stage_socp()).unwrap_err();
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
            solve_socp(&p, &first_stage_socp()).unwrap_err(),
            OptimizerError::Infeasible { .. }
        ));
    }

    #[test]
    fn invalid_inputs_and_options_are_errors() {
        let mut rng = Rng::new(4);
        let (lo, up) = paper_bounds();
        let base = realistic(&mut rng, 4, lo, up);
        let opts = first_stage_socp();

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

    fn lam(p: &ShapingProblem, v: &Vector6<f64>) -> f64 {
        let st = p.stiffness.as_ref().unwrap();
        super::super::min_eigenvalue_2x2(&super::super::stiffness_matrix(&st.hessians, v))
    }

    /// Local optimality under the stiffness constraint, checked by convexity:
    /// no box-feasible, stiff-enough point along random directions at scales
    /// 10⁻⁶…1 of the force scale, nor on the segments from `sol` towards the
    /// given stiff feasible points (feasible by convexity, so these probe
    /// every feasible direction class even when several constraints are
    /// tight), beats `sol`. Returns the number compared.
    fn never_beaten_stiff(
        p: &ShapingProblem,
        sol: &Solution,
        stiff: &[&Vector6<f64>],
        rng: &mut Rng,
    ) -> usize {
        let k_min = p.stiffness.as_ref().unwrap().min_eigenvalue;
        let z0 = p.null_basis.transpose() * sol.v;
        let mut checked = 0;
        for target in stiff.iter().take(50) {
            for e in 1..=6 {
                let v = sol.v + (*target - sol.v) * 10f64.powi(-e);
                checked += 1;
                let f = objective(p, &v);
                assert!(
                    f >= sol.objective - 1e-7 * (1.0 + sol.objective),
                    "point towards a stiff sample beats SOCP: {f} < {}",
                    sol.objective
                );
            }
        }
        for trial in 0..2000i32 {
            let d = Vector4::from_fn(|_, _| rng.normal()).normalize();
            let v = p.null_basis * (z0 + d * (p.upper.amax() * 10f64.powi(-(trial % 7))));
            if max_violation(p, &v) > 0.0 || lam(p, &v) < k_min {
                continue;
            }
            checked += 1;
            let f = objective(p, &v);
            assert!(
                f >= sol.objective - 1e-6 * (1.0 + sol.objective),
                "stiff feasible point beats SOCP: {f} < {}",
                sol.objective
            );
        }
        checked
    }

    #[test]
    fn stiffness_constraint_is_met_and_optimal_when_active() {
        let mut rng = Rng::new(77);
        let (mut cases, mut unstable, mut costly, mut k) = (0, 0, 0, 0);
        while cases < 24 {
            assert!(k < 200, "only {cases} usable problems in {k}");
            let Some((p, free, points)) = active_stiffness_problem(&mut rng, k) else {
                k += 1;
                continue;
            };
            k += 1;
            cases += 1;
            let k_min = p.stiffness.as_ref().unwrap().min_eigenvalue;
            if lam(&p, &free.v) < 0.0 {
                unstable += 1;
            }
            let sol = solve_socp(&p, &first_stage_socp()).unwrap();
            assert_eq!(sol.status, Status::Optimal, "case {k}");
            let l = lam(&p, &sol.v);
            assert!(l >= k_min - 1e-6, "case {k}: λ_min {l} < {k_min}");
            assert_eq!(sol.min_eigenvalue, Some(l));
            assert_eq!(sol.stiffness_shortfall, (k_min - l).max(0.0));
            assert!(sol.stiffness_shortfall <= 1e-6);
            assert!(sol.max_violation <= 1e-6, "case {k}: {}", sol.max_violation);
            assert!((p.projector * sol.v - sol.v).amax() < 1e-8);
            // A smaller feasible set never does better than the paper's optimum.
            assert!(sol.objective >= free.objective - 1e-7 * (1.0 + free.objective));
            if sol.objective > free.objective + 1e-6 * (1.0 + free.objective) {
                costly += 1;
                // The unconstrained optimum is too soft, so the constraint is tight.
                assert!(
                    l <= k_min + 1e-5 * (1.0 + k_min),
                    "case {k}: λ_min {l} vs {k_min}"
                );
            }
            let gap = sol.gap.expect("dual certificate");
            assert!(gap <= 1e-6 * (1.0 + sol.objective), "case {k}: gap {gap}");
            let lb = sol.objective - gap;
            // Independent check: every sampled stiff point is no better than
            // the SOCP and no better than its certified lower bound.
            let stiff: Vec<_> = points.iter().filter(|v| lam(&p, v) >= k_min).collect();
            assert!(!stiff.is_empty());
            for v in &stiff {
                let f = objective(&p, v);
                assert!(f >= sol.objective - 1e-7 * (1.0 + f), "case {k}: {f}");
                assert!(f >= lb - 1e-9 * (1.0 + lb));
            }
            let checked = never_beaten_stiff(&p, &sol, &stiff, &mut rng);
            assert!(checked >= 6, "case {k}: only {checked} local comparisons");
        }
        assert!(
            unstable >= 8,
            "only {unstable} unstable unconstrained optima"
        );
        assert!(
            costly >= 16,
            "only {costly} cases where the constraint costs"
        );
    }

    #[test]
    fn inactive_stiffness_constraint_changes_nothing() {
        let mut rng = Rng::new(78);
        let mut cases = 0;
        // Tight tolerances: near-flat optima (several muscles at 0 N) make v
        // itself only as accurate as √tolerance.
        let tight = SocpOptions {
            tol_gap_abs: 1e-10,
            tol_gap_rel: 1e-10,
            tol_feas: 1e-10,
            ..first_stage_socp()
        };
        for k in 0..200 {
            if cases == 10 {
                break;
            }
            let (lo, up) = paper_bounds();
            let mut p = realistic(&mut rng, 4 + k % 12, lo, up);
            let hessians = arm_hessians(&mut rng);
            let free = solve_socp(&p, &tight).unwrap();
            let l0 = super::super::min_eigenvalue_2x2(&super::super::stiffness_matrix(
                &hessians, &free.v,
            ));
            // Clearly stable (the Hessian scale here is ~0.01 m/rad × 100 N).
            if l0 <= 0.05 {
                continue;
            }
            cases += 1;
            p.stiffness = Some(super::super::Stiffness {
                hessians,
                min_eigenvalue: 0.5 * l0,
            });
            let sol = solve_socp(&p, &tight).unwrap();
            assert!(matches!(
                sol.status,
                Status::Optimal | Status::AlmostOptimal
            ));
            assert!(
                (sol.objective - free.objective).abs() <= 1e-8 * (1.0 + free.objective),
                "{} vs {}",
                sol.objective,
                free.objective
            );
            // Equal to solver accuracy: the optimum is unique but can be flat to
            // ~1e-5 of the force scale when several muscles sit at 0 N.
            assert!((sol.v - free.v).amax() <= 5e-3, "{} vs {}", sol.v, free.v);
            assert!(sol.min_eigenvalue.unwrap() >= 0.5 * l0 + 1e-3);
            assert_eq!(sol.stiffness_shortfall, 0.0);
            assert!(free.min_eigenvalue.is_none() && free.stiffness_shortfall == 0.0);
        }
        assert_eq!(cases, 10);
    }

    #[test]
    fn unreachable_stiffness_is_reported() {
        let mut rng = Rng::new(79);
        let (lo, up) = paper_bounds();
        let mut p = realistic(&mut rng, 6, lo, up);
        let hessians = arm_hessians(&mut rng);
        // |λ(H(v))| ≤ Σ_j |v_j| ‖H_j‖₂ ≤ 500 Σ_j ‖H_j‖_F over the box, so twice
        // that is provably out of reach.
        let reach: f64 = hessians.iter().map(|h| 500.0 * h.norm()).sum();
        let k_min = 2.0 * reach;
        p.stiffness = Some(super::super::Stiffness {
            hessians,
            min_eigenvalue: k_min,
        });
        let err = solve_socp(&p, &first_stage_socp()).unwrap_err();
        assert_eq!(
            err,
            OptimizerError::StiffnessInfeasible {
                min_eigenvalue: k_min,
                lower: lo.into(),
                upper: up.into()
            }
        );
        assert!(err.to_string().contains("no tension within the bounds"));

        // A box that is infeasible on its own stays `Infeasible`.
        let mut p = infeasible_problem();
        p.stiffness = Some(super::super::Stiffness {
            hessians,
            min_eigenvalue: 0.1,
        });
        assert!(matches!(
            solve_socp(&p, &first_stage_socp()).unwrap_err(),
            OptimizerError::Infeasible { .. }
        ));
    }

    /// λ_min of the potential's Hessian at goal E, computed independently by
    /// `PotentialField::stability` (nalgebra's symmetric eigen-solver).
    fn goal_e_lambda(v: &Vector6<f64>) -> f64 {
        use crate::arm::{Arm, ElbowBranch};
        use crate::muscles::Arrangement;
        use crate::potential::PotentialField;
        let arm = Arm::paper();
        let muscles = Arrangement::paper(arm.links[0].length);
        let theta_d = arm
            .inverse(&Vector2::new(-0.306, 0.194), ElbowBranch::Positive)
            .unwrap();
        PotentialField::new(&arm, &muscles, &theta_d, *v)
            .stability(&theta_d)
            .eigenvalues[0]
    }

    #[test]
    fn goal_e_is_unstable_unless_stiffness_is_required() {
        // The finding: the paper's optimum for goal E is a saddle of P.
        let free = solve_socp(&goal_e_problem(None), &first_stage_socp()).unwrap();
        assert_eq!(free.status, Status::Optimal);
        let l_free = goal_e_lambda(&free.v);
        assert!(l_free < 0.0, "λ_min {l_free} (expected unstable)");
        assert!(free.min_eigenvalue.is_none());

        let p = goal_e_problem(Some(0.5));
        let stiff = solve_socp(&p, &first_stage_socp()).unwrap();
        assert_eq!(stiff.status, Status::Optimal);
        let l_stiff = goal_e_lambda(&stiff.v);
        assert!(l_stiff >= 0.5 - 1e-6, "λ_min {l_stiff}");
        assert!((stiff.min_eigenvalue.unwrap() - l_stiff).abs() <= 1e-9 * (1.0 + l_stiff));
        assert!(stiff.max_violation <= 1e-6 && stiff.stiffness_shortfall <= 1e-6);
        let gap = stiff.gap.unwrap();
        assert!(gap <= 1e-6 * (1.0 + stiff.objective), "gap {gap}");
        // Stability costs torque fit, but the fit is still certified optimal.
        assert!(stiff.objective >= free.objective);
        // And the paper's solver agrees.
        let nm = super::super::solve_nelder_mead(&p, &first_stage_nm()).unwrap();
        assert!(goal_e_lambda(&nm.v) >= 0.5 - 1e-6);
        assert!(nm.objective >= stiff.objective - gap - 1e-9);
        assert!(nm.objective <= 1.02 * stiff.objective + 1e-6);
    }
}
