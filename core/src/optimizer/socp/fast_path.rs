//! The fast path: the dense interior-point method of `ipm`, specialised
//! to this program, for both stages; an answer is kept only with its
//! certificate.

use std::time::Instant;

use nalgebra::Vector4;

use super::SocpOptions;
use super::clip::finish;
use super::program::Program;
use crate::optimizer::ipm;
use crate::optimizer::{Backend, ShapingProblem, Solution, Status};

/// Stopping tolerance of the dense interior-point method on the relative
/// gap and the residuals (the options' tolerances when those are tighter).
/// Tighter than Clarabel's default 1e-10 because the optimum is flat along
/// some tensions (v is only fixed to about √tolerance of the force scale),
/// and the extra iterations cost a few microseconds here.
pub const IPM_TOLERANCE: f64 = 1e-12;

/// Newton-step cap of the dense interior-point method (the options' cap if
/// lower); converged solves take about 10–20.
pub const IPM_MAX_ITER: u32 = 60;

/// Relative gap to which the least-tension stage's norm is certified on
/// the fast path. Its optimum is one point at the end of a thin sliver of
/// Eq. (17) values, where the dual residual stalls near 1e-8 and the bound
/// over the box loses about that much times the tensions; 1e-6 is a
/// thousand times inside the least-tension slack ε and keeps the fast path.
pub const LEAST_NORM_TOLERANCE: f64 = 1e-6;

/// Where the least-tension stage's dense run stops (relative gap and
/// residuals): a thousandth of [`LEAST_NORM_TOLERANCE`], which its
/// certificate then checks; tighter stops are rarely reached (the dual
/// residual stalls near 1e-8) and cost the step cap.
const LEAST_NORM_STOP: f64 = 1e-9;

/// The settings of a dense interior-point run to [`IPM_TOLERANCE`] (or the
/// options, if tighter).
fn tight(opts: &SocpOptions) -> ipm::Settings {
    ipm::Settings {
        max_iter: opts.max_iter.min(IPM_MAX_ITER),
        gap_abs: opts.tol_gap_abs.min(IPM_TOLERANCE),
        gap_rel: opts.tol_gap_rel.min(IPM_TOLERANCE),
        feas: opts.tol_feas.min(IPM_TOLERANCE),
    }
}

/// The least-tension stage (`stage`, a program with its cap) on the dense
/// interior point: its best `z`, kept only when the certificate of its
/// duals ([`Program::least_norm_lower_bound`]) puts `‖z‖ = ‖Bz‖` within
/// [`LEAST_NORM_TOLERANCE`]`·(1 + ‖z‖)` of the least norm; `None` to fall
/// back.
pub(in crate::optimizer) fn dense_least_norm(
    stage: &Program,
    first: &Vector4<f64>,
    opts: &SocpOptions,
) -> Option<Vector4<f64>> {
    let settings = ipm::Settings {
        max_iter: opts.max_iter.min(IPM_MAX_ITER),
        gap_abs: LEAST_NORM_STOP,
        gap_rel: LEAST_NORM_STOP,
        feas: LEAST_NORM_STOP,
    };
    let out = if stage.drift.is_some() {
        least_norm_run::<5>(stage, first, &settings)
    } else {
        least_norm_run::<4>(stage, first, &settings)
    }?;
    let lower = stage.least_norm_lower_bound(&stage.drift_layout(&out.dual))?;
    let norm = out.z.norm();
    let certified = norm - lower <= LEAST_NORM_TOLERANCE * (1.0 + norm);
    (certified && norm.is_finite()).then_some(out.z)
}

/// The least-tension stage's dense run over `D` free coordinates, from the
/// first stage's `z`.
fn least_norm_run<const D: usize>(
    stage: &Program,
    first: &Vector4<f64>,
    settings: &ipm::Settings,
) -> Option<ipm::Outcome> {
    let cone = stage.cone_program::<D>()?;
    let mut solver = ipm::Ipm::new(&cone);
    solver.warm_start(&stage.free_point::<D>(first));
    let converged = solver.run(settings);
    Some(solver.outcome(converged))
}

/// The fast path: the dense interior-point method, or `None` to fall back.
pub(in crate::optimizer) fn dense_ipm(
    problem: &ShapingProblem,
    program: &Program,
    opts: &SocpOptions,
    start: Instant,
) -> Option<Solution> {
    if program.drift.is_some() {
        dense_run::<5>(problem, program, opts, start)
    } else {
        dense_run::<4>(problem, program, opts, start)
    }
}

/// [`dense_ipm`] over `D` free coordinates (`z`, then `κ` with a drift
/// bound).
fn dense_run<const D: usize>(
    problem: &ShapingProblem,
    program: &Program,
    opts: &SocpOptions,
    start: Instant,
) -> Option<Solution> {
    let cone = program.cone_program::<D>()?;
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
        tight(opts),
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
                &program.drift_layout(dual),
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
