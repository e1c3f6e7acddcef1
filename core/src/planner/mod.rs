//! The planning pipeline: a v1 request in, a v1 response out.
//!
//! This is the only module that knows both the wire types and the numerics:
//! it validates the request (naming the offending field), builds the model,
//! and runs internal force, optimiser, stability, simulation and potential
//! grid. It does no I/O, so the CLI and the HTTP layer share it unchanged.

use musculoplan_api::{
    ArmSpec, Bound, DesiredReport, GridSpec, IntegratorKind, Method, Metrics, OptimizerReport,
    PlanRequest, PlanResponse, PlantEquilibrium, PotentialGrid, Sensitivity, SensitivityBound,
    Simulate, SimulateOptions, SimulationReport, Solver, StabilityReport, Terminal, TerminalMethod,
};
use nalgebra::{Vector2, Vector6};
use rayon::prelude::*;

use crate::arm::{ElbowBranch, Pose};
use crate::equilibrium::{self, CertifiedDrift};
use crate::error::{Error, ErrorCode, Num};
use crate::internal_force::{NullSpace, conventional_k_e};
use crate::optimizer::{
    self, NelderMeadOptions, OptimizerError, ShapingProblem, SocpOptions, Stiffness,
};
use crate::path_metrics::path_metrics;
use crate::potential::{MAX_GRID_CELLS, PotentialField, linspace};
use crate::simulation::{self, IntegrationError, Integrator, SimOptions};
use crate::tracking::TensionCommand;
use crate::trajectory::DesiredPath;

mod model;
mod tracking;

use model::muscle_error;
pub use model::{Model, defaults};

/// Largest `samples` (`n` of Eq. 23) a request may ask for.
pub const MAX_SAMPLES: u32 = 1000;
/// Shortest arrival time `T` \[s\] (the documented minimum): the computed
/// torques of Eq. (26) grow as 1/T², and below this they leave the range
/// where Eq. (17) can be evaluated (at T ≈ 1e-104 s they overflow).
pub const MIN_ARRIVAL_TIME: f64 = 1e-3;
/// Longest arrival time `T` \[s\].
pub const MAX_ARRIVAL_TIME: f64 = 60.0;
/// Largest `max_sensitivity.absolute` [m per mm]: a metre of drift per mm
/// of error bounds nothing, so a larger value is a unit mistake.
pub const MAX_SENSITIVITY_ABSOLUTE: f64 = 1.0;
/// Largest `max_sensitivity.relative` (times the conventional tension's).
pub const MAX_SENSITIVITY_RELATIVE: f64 = 1000.0;
/// Largest tension bound accepted \[N\]: far above any wire rig, it only
/// catches unit mistakes and keeps the optimiser well scaled.
pub const MAX_TENSION: f64 = 1e6;

/// Largest `min_stiffness` accepted [N m/rad].
pub const MAX_STIFFNESS: f64 = 1000.0;

pub(crate) fn finite(field: &str, values: &[f64]) -> Result<(), Error> {
    if values.iter().all(|v| v.is_finite()) {
        Ok(())
    } else {
        Err(Error::field(
            ErrorCode::NotFinite,
            field,
            "must be finite numbers",
        ))
    }
}

pub(crate) fn out_of_range(field: &str, message: String) -> Error {
    Error::field(ErrorCode::OutOfRange, field, message)
}

/// The per-muscle tension bounds `(v_min, v_max)` of a request (§11):
/// finite, `0 < v_max ≤ MAX_TENSION`, `0 ≤ v_min ≤ v_max`; errors name
/// `v_min` or `v_max`.
pub(crate) fn tension_bounds(v_min: &Bound, v_max: &Bound) -> Result<([f64; 6], [f64; 6]), Error> {
    let upper = v_max.per_muscle();
    let lower = v_min.per_muscle();
    finite("v_max", &upper)?;
    finite("v_min", &lower)?;
    for j in 0..6 {
        if !(upper[j] > 0.0 && upper[j] <= MAX_TENSION) {
            return Err(out_of_range(
                "v_max",
                format!(
                    "m{} bound must be in (0, {MAX_TENSION}] N, got {}",
                    j + 1,
                    Num(upper[j])
                ),
            ));
        }
        if lower[j] < 0.0 {
            return Err(out_of_range(
                "v_min",
                format!(
                    "m{} bound must be ≥ 0 N (muscles only pull), got {}",
                    j + 1,
                    Num(lower[j])
                ),
            ));
        }
        if lower[j] > upper[j] {
            return Err(out_of_range(
                "v_min",
                format!(
                    "m{}: v_min = {} N exceeds v_max = {} N",
                    j + 1,
                    Num(lower[j]),
                    Num(upper[j])
                ),
            ));
        }
    }
    Ok((lower, upper))
}

/// A request after validation, with its model and the goal's null space.
struct Setup {
    model: Model,
    /// The arm the simulation runs on and its start pose: `plant`, or the
    /// model itself (docs/model.md §19).
    plant: Option<(Model, Vector2<f64>)>,
    theta0: Vector2<f64>,
    theta_d: Vector2<f64>,
    null_space: NullSpace,
    path: DesiredPath,
    lower: Vector6<f64>,
    upper: Vector6<f64>,
}

/// Checks the request and builds the model; every failure names its field.
fn setup(req: &PlanRequest) -> Result<Setup, Error> {
    if req.robustness.is_some() {
        return Err(Error::field(
            ErrorCode::InvalidRequest,
            "robustness",
            "is read by POST /v1/robustness (musculoplan robustness), not by a plan",
        ));
    }
    finite("start", &req.start)?;
    finite("goal", &req.goal)?;
    if !(req.arrival_time.is_finite()) {
        return Err(Error::field(
            ErrorCode::NotFinite,
            "arrival_time",
            "must be a finite number",
        ));
    }
    if !(MIN_ARRIVAL_TIME..=MAX_ARRIVAL_TIME).contains(&req.arrival_time) {
        return Err(out_of_range(
            "arrival_time",
            format!(
                "must be in [{MIN_ARRIVAL_TIME}, {MAX_ARRIVAL_TIME}] s, got {}",
                Num(req.arrival_time)
            ),
        ));
    }
    if !(1..=MAX_SAMPLES).contains(&req.samples) {
        return Err(out_of_range(
            "samples",
            format!("must be in 1..={MAX_SAMPLES}, got {}", req.samples),
        ));
    }
    let (lower, upper) = tension_bounds(&req.v_min, &req.v_max)?;
    if let Some(k) = &req.k_e {
        finite("k_e", k)?;
        if req.method != Method::Conventional {
            // Never ignore a field the user typed: the other methods
            // compute k_e, so a given one would silently not be used.
            return Err(Error::field(
                ErrorCode::InvalidRequest,
                "k_e",
                "is used only by \"method\": \"conventional\"; the shaped and tracking methods \
                 compute k_e themselves (drop k_e, or ask for the conventional method; a \
                 tracking plan takes its end tension as `terminal`)",
            ));
        }
    }
    tracking::check_fields(req)?;
    if let Some(k) = req.min_stiffness {
        finite("min_stiffness", &[k])?;
        if !(0.0..=MAX_STIFFNESS).contains(&k) {
            return Err(out_of_range(
                "min_stiffness",
                format!(
                    "must be in [0, {MAX_STIFFNESS}] N m/rad (or null), got {}",
                    Num(k)
                ),
            ));
        }
    }
    if let Some(bound) = &req.max_sensitivity {
        check_sensitivity_bound(optimised(req), bound)?;
        if !req.min_stiffness.is_some_and(|k| k > 0.0) {
            return Err(Error::field(
                ErrorCode::InvalidRequest,
                "max_sensitivity",
                "needs min_stiffness > 0: the certified drift ‖diag(g) v‖ / λ_min(K(v)) is \
                 homogeneous in v, and without a stiffness floor the bound would admit \
                 tensions too slack to hold the goal at all",
            ));
        }
    }
    let model = Model::from_spec(req.arm.as_ref())?;
    let (arm, muscles) = (&model.arm, &model.muscles);
    let start = Vector2::from(req.start);
    let goal = Vector2::from(req.goal);
    let theta0 = arm
        .inverse(&start, model.branch)
        .map_err(|e| Error::model("start", &e))?;
    let theta_d = arm
        .inverse(&goal, model.branch)
        .map_err(|e| Error::model("goal", &e))?;
    muscles
        .check_pose(arm, &theta0)
        .map_err(|e| muscle_error("arm", "start", &e))?;
    muscles
        .check_pose(arm, &theta_d)
        .map_err(|e| muscle_error("arm", "goal", &e))?;
    let null_space = NullSpace::at(&muscles.moment_arms(arm, &theta_d), &theta_d)
        .map_err(|e| Error::model("goal", &e))?;
    let plant = req
        .plant
        .as_ref()
        .map(|spec| plant_setup(spec, model.branch, &start))
        .transpose()?;
    Ok(Setup {
        plant,
        path: DesiredPath {
            start,
            goal,
            arrival_time: req.arrival_time,
            shape: req.path,
        },
        model,
        theta0,
        theta_d,
        null_space,
        lower: Vector6::from(lower),
        upper: Vector6::from(upper),
    })
}

/// Whether the request's (terminal) tension is the shaped optimum: the
/// shaped method, or tracking ending on it.
fn optimised(req: &PlanRequest) -> bool {
    match req.method {
        Method::Shaped => true,
        Method::Conventional => false,
        Method::Tracking => tracking::terminal(req) == Terminal::Method(TerminalMethod::Shaped),
    }
}

/// `max_sensitivity`: an optimised tension only (a conventional `k_e` is
/// not optimised, so the bound would silently not apply), finite, positive
/// and below its cap.
fn check_sensitivity_bound(optimised: bool, bound: &SensitivityBound) -> Result<(), Error> {
    if !optimised {
        return Err(Error::field(
            ErrorCode::InvalidRequest,
            "max_sensitivity",
            "bounds the optimised tension of \"method\": \"shaped\" (or of tracking ending \
             on it); the conventional method uses k_e as given (drop max_sensitivity, or ask \
             for the shaped method)",
        ));
    }
    let (field, value, cap, unit) = match *bound {
        SensitivityBound::Absolute(x) => (
            "max_sensitivity.absolute",
            x,
            MAX_SENSITIVITY_ABSOLUTE,
            " m per mm",
        ),
        SensitivityBound::Relative(x) => (
            "max_sensitivity.relative",
            x,
            MAX_SENSITIVITY_RELATIVE,
            " (times the conventional tension's certified drift)",
        ),
    };
    finite(field, &[value])?;
    if !(value > 0.0 && value <= cap) {
        return Err(out_of_range(
            field,
            format!("must be in (0, {cap}]{unit}, got {}", Num(value)),
        ));
    }
    Ok(())
}

/// The bound of `max_sensitivity` in m per mm at this goal: the absolute
/// value, or the relative factor times the certified drift of the
/// conventional tension `N(θd)·50·1` (Eq. 28).
fn sensitivity_bound(
    bound: &SensitivityBound,
    certified: &CertifiedDrift,
    null_space: &NullSpace,
) -> Result<f64, Error> {
    match *bound {
        SensitivityBound::Absolute(per_mm) => Ok(per_mm),
        SensitivityBound::Relative(factor) => certified
            .per_mm(&(null_space.projector * conventional_k_e()))
            .map(|reference| factor * reference)
            .ok_or_else(|| {
                Error::field(
                    ErrorCode::Infeasible,
                    "max_sensitivity.relative",
                    "the conventional tension N(θd)·50·1 leaves this goal unstable, so it \
                     gives no reference drift; give max_sensitivity.absolute instead",
                )
            }),
    }
}

/// The plant of a request and its start pose: the plant's inverse
/// kinematics of `start` on the planning model's elbow branch.
fn plant_setup(
    spec: &ArmSpec,
    branch: ElbowBranch,
    start: &Vector2<f64>,
) -> Result<(Model, Vector2<f64>), Error> {
    let mut plant = Model::from_spec_at(Some(spec), "plant")?;
    if spec.elbow.is_some() && plant.branch != branch {
        // Never ignore a field the user typed: the simulation starts on the
        // plan's branch, so a different one would silently not be used.
        return Err(Error::field(
            ErrorCode::InvalidRequest,
            "plant.elbow",
            "must equal arm.elbow: the plant runs the plan from the same elbow branch (drop plant.elbow)",
        ));
    }
    plant.branch = branch;
    let theta0 = plant.arm.inverse(start, branch).map_err(|e| {
        Error::model("plant", &e).with_context("the start cannot be reached on the plant")
    })?;
    plant
        .muscles
        .check_pose(&plant.arm, &theta0)
        .map_err(|e| muscle_error("plant", "plant", &e).with_context("at the start"))?;
    Ok((plant, theta0))
}

/// A task-space interval `[min, max]` of finite bounds: `min < max`, at
/// most 100 m long.
pub(crate) fn span(field: &str, r: &[f64; 2]) -> Result<(), Error> {
    if r[0] >= r[1] || (r[1] - r[0]) > 100.0 {
        return Err(out_of_range(
            field,
            format!("must be [min, max] with min < max (span ≤ 100 m), got {r:?}"),
        ));
    }
    Ok(())
}

/// Validates a potential grid spec.
fn grid_axes(spec: &GridSpec) -> Result<(Vec<f64>, Vec<f64>), Error> {
    finite("potential.x", &spec.x)?;
    finite("potential.y", &spec.y)?;
    span("potential.x", &spec.x)?;
    span("potential.y", &spec.y)?;
    let [nx, ny] = spec.resolution;
    let cells = nx as u64 * ny as u64;
    if nx < 2 || ny < 2 || cells > MAX_GRID_CELLS as u64 {
        return Err(out_of_range(
            "potential.resolution",
            format!(
                "needs ≥ 2 points per axis and at most {MAX_GRID_CELLS} cells, got {nx}×{ny} = {cells}"
            ),
        ));
    }
    Ok((
        linspace(spec.x[0], spec.x[1], nx as usize),
        linspace(spec.y[0], spec.y[1], ny as usize),
    ))
}

/// Fixed RK4 step \[s\] of `"integrator": "rk4"` (docs/model.md §14's comparison).
pub const RK4_STEP: f64 = 1e-4;

/// End-point distance to the goal \[m\] within which a run counts as converged.
pub const CONVERGENCE_TOLERANCE: f64 = 1e-3;

/// End-point speed [m/s] at the end of the run below which the arm counts as
/// at rest: with the distance rule alone, a heavily damped arm still moving
/// at 2 cm/s through the 1 mm disc was called converged and drifted 5 mm
/// away afterwards.
pub const REST_SPEED: f64 = 1e-3;

/// Coarsest time step \[s\] on which the metrics are measured, whatever the
/// output step: a 0.5 s output grid read the bulge as 13 mm (23 mm at 1 ms)
/// and the peak speed as 0.30 m/s (1.25 m/s). The simulation is sampled at
/// `dt / m` with `m = ⌊dt / METRIC_DT⌋` (so 1–2 ms), the response keeps every
/// `m`-th sample.
pub const METRIC_DT: f64 = 1e-3;

/// The simulation a request asks for: omitted or `true` → defaults,
/// `false` → none.
fn sim_options(spec: Option<&Simulate>) -> Result<Option<SimOptions>, Error> {
    let o = match spec {
        None | Some(Simulate::Enabled(true)) => SimulateOptions::default(),
        Some(Simulate::Enabled(false)) => return Ok(None),
        Some(Simulate::Options(o)) => *o,
    };
    finite("simulate.duration", &[o.duration])?;
    finite("simulate.dt", &[o.dt])?;
    let integrator = match o.integrator {
        IntegratorKind::Dp45 => Integrator::default(),
        IntegratorKind::Rk4 => Integrator::Rk4 { step: RK4_STEP },
    };
    let opts = SimOptions {
        duration: o.duration,
        dt: o.dt,
        integrator,
        ..SimOptions::default()
    };
    // Refuse before any work, by the integrator's own grid rule (a float
    // count here once refused 60 s at 0.6 ms, exactly 100,001 samples).
    if let Err(e) = simulation::output_samples(o.duration, o.dt) {
        let field = match e {
            IntegrationError::Duration { .. } => "simulate.duration",
            _ => "simulate.dt",
        };
        return Err(out_of_range(
            field,
            format!(
                "{e} (dt ≥ {} s, at most {} output samples)",
                simulation::MIN_DT,
                simulation::MAX_SAMPLES
            ),
        ));
    }
    Ok(Some(opts))
}

fn pair(v: &Vector2<f64>) -> [f64; 2] {
    [v[0], v[1]]
}

fn six(v: &Vector6<f64>) -> [f64; 6] {
    std::array::from_fn(|j| v[j])
}

/// `req` for `method`, as a comparison of methods plans it: the fields only
/// one method reads (`k_e` for conventional, `max_sensitivity` for shaped)
/// kept for that method and dropped for the other, which would refuse them.
pub fn for_method(req: &PlanRequest, method: Method) -> PlanRequest {
    let tracking = method == Method::Tracking;
    PlanRequest {
        method,
        k_e: req.k_e.filter(|_| method == Method::Conventional),
        max_sensitivity: req
            .max_sensitivity
            .filter(|_| method != Method::Conventional),
        command_dt: req.command_dt.filter(|_| tracking),
        terminal: req.terminal.filter(|_| tracking),
        ..req.clone()
    }
}

/// Plans one request (docs/model.md §17).
pub fn plan(req: &PlanRequest) -> Result<PlanResponse, Error> {
    let s = setup(req)?;
    let (arm, muscles) = (&s.model.arm, &s.model.muscles);
    let grid = req.potential.as_ref().map(grid_axes).transpose()?;
    let sim = sim_options(req.simulate.as_ref())?;
    let samples = s
        .path
        .samples(arm, s.model.branch, req.samples as usize)
        .map_err(|e| {
            Error::model("goal", &e)
                .with_context("the desired path from start to goal leaves the workspace")
        })?;
    let certified = CertifiedDrift::at(arm, muscles, &s.theta_d);
    let bound_per_mm = req
        .max_sensitivity
        .as_ref()
        .map(|b| sensitivity_bound(b, &certified, &s.null_space))
        .transpose()?;
    let problem = ShapingProblem {
        w_samples: samples
            .iter()
            .map(|x| muscles.moment_arms(arm, &x.theta))
            .collect(),
        tau_d: samples.iter().map(|x| x.torque).collect(),
        projector: s.null_space.projector,
        null_basis: s.null_space.basis,
        lower: s.lower,
        upper: s.upper,
        // The stiffness requirement applies to the optimised input only; a
        // given k_e is reported with its stability verdict as it is.
        stiffness: match (optimised(req), req.min_stiffness) {
            (true, Some(k_min)) => Some(Stiffness {
                hessians: muscles.length_hessians(arm, &s.theta_d),
                min_eigenvalue: k_min,
            }),
            _ => None,
        },
        drift: bound_per_mm.map(|per_mm| certified.bound(per_mm)),
    };
    let (v, optimizer) = match (req.method, tracking::terminal(req)) {
        (Method::Conventional, _) => conventional(req.k_e, "k_e", &problem)?,
        (Method::Tracking, Terminal::Method(TerminalMethod::Conventional)) => {
            conventional(None, "terminal", &problem)?
        }
        (Method::Tracking, Terminal::KE(k_e)) => conventional(Some(k_e), "terminal", &problem)?,
        _ => shaped(req.solver, &problem).map_err(|e| {
            let default_muscles = req.arm.as_ref().is_none_or(|a| a.muscles.is_none());
            if e.code == ErrorCode::Infeasible
                && default_muscles
                && s.model.branch == ElbowBranch::Negative
            {
                // The default arrangement's moment arms are laid out for
                // θ2 > 0; mirrored, the elbow wires cannot make it stiff.
                e.with_hint(
                    "the default muscle arrangement is built for the positive elbow branch \
                     (θ2 > 0); for elbow: negative send your rig's own arm.muscles",
                )
            } else {
                e
            }
        })?,
    };
    // Tracking: the command that follows the path and ends on `v`.
    let followed = (req.method == Method::Tracking)
        .then(|| tracking::command(req, &s, &v))
        .transpose()?;
    let input = match &followed {
        Some(plan) => Input::Command(&plan.command),
        None => Input::Constant(&v),
    };
    let field = PotentialField::new(arm, muscles, &s.theta_d, v);
    let stability = field.stability(&s.theta_d);
    let drift = equilibrium::sensitivity(arm, muscles, &s.theta_d, &v);
    let sensitivity = Sensitivity {
        drift_per_mm: drift.as_ref().map(|d| d.drift_per_mm),
        muscles: drift.as_ref().map(|d| d.shares),
        certified_per_mm: drift.as_ref().and_then(|_| certified.per_mm(&v)),
        bound_per_mm,
    };
    // Where the command really settles on the plant; omitted when Newton
    // finds no rest point, or one where a wire has collapsed.
    let plant_equilibrium = s.plant.as_ref().and_then(|(plant, _)| {
        let rest = equilibrium::rest_point(&plant.arm, &plant.muscles, &v, &s.theta_d).ok()?;
        plant.muscles.check_pose(&plant.arm, &rest.theta).ok()?;
        Some(PlantEquilibrium {
            joint: pair(&rest.theta),
            point: pair(&rest.point),
            stable: rest.stable,
        })
    });
    let potential = grid.map(|(xs, ys)| {
        let values = field.grid(&xs, &ys, s.model.branch);
        PotentialGrid {
            x: xs,
            y: ys,
            values,
        }
    });
    let (simulation, metrics) = match sim {
        Some(opts) => {
            let (report, mut metrics) = simulate(&s, input, &opts)?;
            if let Some(plan) = &followed {
                let (worst, saturated) = tracking::quality(plan);
                metrics.max_torque_residual = Some(worst);
                metrics.saturated_fraction = Some(saturated);
            }
            (Some(report), Some(metrics))
        }
        None => (None, None),
    };
    Ok(PlanResponse {
        method: req.method,
        // The minimum-norm k_e giving v is v itself (N v = v, docs/model.md §7).
        k_e: six(&v),
        tension: six(&v),
        goal_joint: pair(&s.theta_d),
        start_joint: pair(&s.theta0),
        optimizer,
        desired: DesiredReport {
            t: samples.iter().map(|x| x.t).collect(),
            points: samples.iter().map(|x| pair(&x.x)).collect(),
            joint: samples.iter().map(|x| pair(&x.theta)).collect(),
            torques: samples.iter().map(|x| pair(&x.torque)).collect(),
            achieved_torques: problem
                .w_samples
                .iter()
                .zip(&samples)
                .map(|(w, x)| pair(&(w * input.at(x.t))))
                .collect(),
        },
        stability: StabilityReport {
            hessian: [
                [stability.hessian[(0, 0)], stability.hessian[(0, 1)]],
                [stability.hessian[(1, 0)], stability.hessian[(1, 1)]],
            ],
            eigenvalues: stability.eigenvalues,
            stable: stability.stable,
        },
        sensitivity,
        plant_equilibrium,
        simulation,
        metrics,
        command: followed.as_ref().map(tracking::report),
        potential,
    })
}

/// What a plan feeds the arm: one constant tension, or a tracking command.
#[derive(Clone, Copy)]
enum Input<'a> {
    Constant(&'a Vector6<f64>),
    Command(&'a TensionCommand),
}

impl Input<'_> {
    /// The tension at `t`.
    fn at(&self, t: f64) -> Vector6<f64> {
        match self {
            Input::Constant(v) => **v,
            Input::Command(c) => c.at(t),
        }
    }
}

/// Runs the forward simulation of a plan and measures its path.
fn simulate(
    s: &Setup,
    input: Input<'_>,
    opts: &SimOptions,
) -> Result<(SimulationReport, Metrics), Error> {
    // The plant when there is one, else the model itself.
    let (model, theta0) = match &s.plant {
        Some((plant, theta0)) => (plant, *theta0),
        None => (&s.model, s.theta0),
    };
    let arm = &model.arm;
    // Metrics on a grid of at most 2 ms whatever the output step; at the
    // default 1 ms output (m = 1) this is the output grid itself.
    let m = ((opts.dt / METRIC_DT).floor() as usize).max(1);
    let fine = SimOptions {
        dt: opts.dt / m as f64,
        ..*opts
    };
    let traj = match input {
        Input::Constant(v) => simulation::simulate(arm, &model.muscles, v, theta0, &fine),
        Input::Command(c) => simulation::simulate_command(arm, &model.muscles, c, theta0, &fine),
    }
    .map_err(|e| Error::field(ErrorCode::SimulationFailed, "simulate", e.to_string()))?;
    let mut x = Vec::with_capacity(traj.y.len());
    let mut peak_speed: f64 = 0.0;
    let mut final_speed = 0.0;
    for y in &traj.y {
        // One set of sines and cosines per sample for Eq. (6) and Eq. (7).
        let pose = Pose::new(&Vector2::new(y[0], y[1]));
        // End-point speed |J(θ)θ̇| from the state itself: exact at every
        // sample, unlike chords between samples, which read low by O(dt²).
        final_speed = (arm.jacobian_at(&pose) * Vector2::new(y[2], y[3])).norm();
        peak_speed = peak_speed.max(final_speed);
        x.push(arm.forward_at(&pose));
    }
    let metrics = path_metrics(
        &traj.t,
        &x,
        s.path.start,
        s.path.goal,
        |t| s.path.position(t),
        CONVERGENCE_TOLERANCE,
    )
    .map_err(|e| Error::field(ErrorCode::SimulationFailed, "simulate", e.to_string()))?;
    // The output grid: every m-th fine sample (k·dt, k < n) and the last
    // one (t = duration), which is also the last fine sample.
    let last = traj.t.len() - 1;
    let keep = (0..last).step_by(m).chain(std::iter::once(last));
    let (mut t, mut theta, mut points) = (Vec::new(), Vec::new(), Vec::new());
    for i in keep {
        t.push(traj.t[i]);
        theta.push([traj.y[i][0], traj.y[i][1]]);
        points.push(pair(&x[i]));
    }
    Ok((
        SimulationReport {
            x: points,
            t,
            theta,
        },
        Metrics {
            final_error: metrics.final_error,
            settling_time: metrics.settling_time,
            max_deviation: metrics.max_deviation,
            rms_path_error: metrics.rms_path_error,
            peak_speed,
            final_speed,
            converged: metrics.converged && final_speed <= REST_SPEED,
            max_torque_residual: None,
            saturated_fraction: None,
        },
    ))
}

/// Slack on the bounds of a conventional `k_e`: the projection `N k_e`
/// carries round-off of order 1e-13 N.
const BOUND_TOLERANCE: f64 = 1e-9;

/// The conventional PTP method: `v = N(θd) k_e` with the given (or Eq. 28's)
/// `k_e`, refused (naming `field`, where the `k_e` came from) if the wires
/// would have to push or exceed their limits.
fn conventional(
    k_e: Option<[f64; 6]>,
    field: &str,
    problem: &ShapingProblem,
) -> Result<(Vector6<f64>, OptimizerReport), Error> {
    let k_e = k_e.map(Vector6::from).unwrap_or_else(conventional_k_e);
    let v = problem.projector * k_e;
    let excess = |j: usize| (problem.lower[j] - v[j]).max(v[j] - problem.upper[j]);
    let worst = (0..6)
        .filter(|&j| excess(j) > BOUND_TOLERANCE)
        .max_by(|&a, &b| excess(a).total_cmp(&excess(b)));
    if let Some(j) = worst {
        return Err(Error::field(
            ErrorCode::Infeasible,
            field,
            format!(
                "gives tension m{} = {:.4} N outside [v_min, v_max] = [{}, {}] N",
                j + 1,
                v[j],
                problem.lower[j],
                problem.upper[j]
            ),
        ));
    }
    let report = OptimizerReport {
        solver: "none".to_string(),
        backend: None,
        objective: optimizer::objective(problem, &k_e),
        first_stage_objective: None,
        status: "given".to_string(),
        iterations: 0,
        evaluations: 0,
        max_violation: optimizer::max_violation(problem, &v),
        gap: None,
        solve_seconds: 0.0,
    };
    Ok((v, report))
}

/// The proposed method: the `v` minimising Eq. (17) under Eq. (21).
fn shaped(
    solver: Solver,
    problem: &ShapingProblem,
) -> Result<(Vector6<f64>, OptimizerReport), Error> {
    let (name, result) = match solver {
        Solver::Socp => (
            "socp",
            optimizer::solve_socp(problem, &SocpOptions::default()),
        ),
        Solver::NelderMead => (
            "nelder_mead",
            optimizer::solve_nelder_mead(problem, &NelderMeadOptions::default()),
        ),
    };
    let sol = result.map_err(|e| match e {
        // The bound is what keeps the tension from reaching the floor:
        // name it, and say which two knobs there are.
        OptimizerError::StiffnessInfeasible { .. } => Error::field(
            ErrorCode::Infeasible,
            "v_max",
            format!(
                "{e}; raise v_max, or lower min_stiffness (null: no floor, the paper's problem)"
            ),
        ),
        OptimizerError::DriftInfeasible { .. } => Error::field(
            ErrorCode::Infeasible,
            "max_sensitivity",
            format!("{e}; loosen max_sensitivity, or raise v_max"),
        ),
        OptimizerError::Infeasible { .. } => {
            let field = if problem.lower.max() > 0.0 {
                "v_min"
            } else {
                "v_max"
            };
            Error::field(ErrorCode::Infeasible, field, e.to_string())
        }
        other => Error::field(
            ErrorCode::SolverFailed,
            "solver",
            format!("{name}: {other}"),
        ),
    })?;
    let report = OptimizerReport {
        solver: name.to_string(),
        backend: Some(sol.backend),
        objective: sol.objective,
        first_stage_objective: Some(sol.first_stage_objective),
        status: sol.status.as_str().to_string(),
        iterations: sol.iterations,
        evaluations: sol.evaluations,
        max_violation: sol.max_violation,
        gap: sol.gap,
        solve_seconds: sol.solve_seconds,
    };
    Ok((sol.v, report))
}

/// The potential grid of a request (its `potential` field is required).
pub fn potential(req: &PlanRequest) -> Result<PotentialGrid, Error> {
    let spec = req.potential.as_ref().ok_or_else(|| {
        Error::field(
            ErrorCode::InvalidRequest,
            "potential",
            "missing field `potential`: this route needs a grid {x, y, resolution}",
        )
    })?;
    let mut req = req.clone();
    req.simulate = Some(musculoplan_api::Simulate::Enabled(false));
    req.potential = Some(*spec);
    plan(&req)?
        .potential
        .ok_or_else(|| Error::field(ErrorCode::OutOfRange, "potential", "no grid was computed"))
}

/// One run of a plan's input on a plant ([`run_plan`]).
#[derive(Debug, Clone, PartialEq)]
pub struct PlanRun {
    /// The metrics, as [`plan`] reports them for that plant.
    pub metrics: Metrics,
    /// The end point at the end of the run \[m\], the last sample of the
    /// simulation [`plan`] would report: where the arm came to rest (or
    /// was when the horizon ended). `metrics.final_error` is its distance
    /// to the goal; a study keeps this instead of the whole trace.
    pub end_point: [f64; 2],
}

/// Runs a plan's input (its `command` when it has one, else its constant
/// `tension`) on the request's `plant` (or `arm`) exactly as [`plan`]
/// simulates it: the same validation, start pose and simulation, without
/// planning. For studies that run one plan on many plants; with
/// `planned = plan(req)` the metrics equal `planned.metrics` and the end
/// point the last of `planned.simulation.x`, bit for bit.
pub fn run_plan(req: &PlanRequest, planned: &PlanResponse) -> Result<PlanRun, Error> {
    let s = setup(req)?;
    let opts = sim_options(req.simulate.as_ref())?.ok_or_else(|| {
        Error::field(
            ErrorCode::InvalidRequest,
            "simulate",
            "running a plan needs a simulation",
        )
    })?;
    let tension = Vector6::from(planned.tension);
    let command = planned
        .command
        .as_ref()
        .map(|c| TensionCommand::from_arrays(&c.t, &c.tension, &c.terminal));
    let input = match &command {
        Some(c) => Input::Command(c),
        None => Input::Constant(&tension),
    };
    let (sim, mut metrics) = simulate(&s, input, &opts)?;
    // The command's own quality (on the model) does not depend on the plant.
    if let Some(c) = &planned.command {
        let (worst, saturated) = tracking::wire_quality(c, &s);
        metrics.max_torque_residual = Some(worst);
        metrics.saturated_fraction = Some(saturated);
    }
    // The output grid always ends with the sample at t = duration.
    let end_point = sim.x[sim.x.len() - 1];
    Ok(PlanRun { metrics, end_point })
}

/// Plans many requests in parallel (rayon), results in request order.
pub fn batch(reqs: &[PlanRequest]) -> Vec<Result<PlanResponse, Error>> {
    reqs.par_iter().map(plan).collect()
}
