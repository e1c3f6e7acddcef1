//! The simulation report of a plan: its input run on the plant (or the
//! model) from the start pose (Eqs. 9–11, or the tracking command of
//! docs/model.md §22), the path on the output grid, and the metrics
//! measured on a grid of at most [`METRIC_DT`].

use musculoplan_api::{Metrics, PlanRequest, PlanResponse, SimulationReport};
use nalgebra::{Vector2, Vector6};

use super::horizon::sim_options;
use super::validate::{Setup, setup};
use super::{pair, tracking};
use crate::arm::Pose;
use crate::cancel::Cancelled;
use crate::cost;
use crate::error::{Error, ErrorCode};
use crate::path_metrics::path_metrics;
use crate::simulation::{self, IntegrationError, SimError, SimOptions, TensionCommand};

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

/// What a plan feeds the arm: one constant tension, or a tracking command.
#[derive(Clone, Copy)]
pub(super) enum Input<'a> {
    Constant(&'a Vector6<f64>),
    Command(&'a TensionCommand),
}

impl Input<'_> {
    /// The tension at `t`.
    pub(super) fn at(&self, t: f64) -> Vector6<f64> {
        match self {
            Input::Constant(v) => **v,
            Input::Command(c) => c.at(t),
        }
    }
}

/// Runs the forward simulation of a plan and measures its path.
pub(super) fn simulate(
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
    // The step budget is the cost model's (docs/model.md §24), so a
    // request's predicted cost bounds the steps it really takes.
    let pieces = match input {
        Input::Constant(_) => 1,
        Input::Command(c) => c.breaks().len() + 1,
    };
    let budget = cost::simulation_steps(opts.duration, &opts.integrator, pieces);
    let fine = SimOptions {
        dt: opts.dt / m as f64,
        max_steps: usize::try_from(budget).unwrap_or(usize::MAX),
        ..*opts
    };
    let traj = match input {
        Input::Constant(v) => simulation::simulate(arm, &model.muscles, v, theta0, &fine),
        Input::Command(c) => simulation::simulate_command(arm, &model.muscles, c, theta0, &fine),
    }
    .map_err(|e| match e {
        SimError::Integration(IntegrationError::Cancelled { .. }) => Error::cancelled(Cancelled),
        e => Error::field(ErrorCode::SimulationFailed, "simulate", e.to_string()),
    })?;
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

/// One run of a plan's input on a plant ([`run_plan`]).
#[derive(Debug, Clone, PartialEq)]
pub struct PlanRun {
    /// The metrics, as [`plan`](super::plan) reports them for that plant.
    pub metrics: Metrics,
    /// The end point at the end of the run \[m\], the last sample of the
    /// simulation [`plan`](super::plan) would report: where the arm came to rest (or
    /// was when the horizon ended). `metrics.final_error` is its distance
    /// to the goal; a study keeps this instead of the whole trace.
    pub end_point: [f64; 2],
}

/// Runs a plan's input (its `command` when it has one, else its constant
/// `tension`) on the request's `plant` (or `arm`) exactly as [`plan`](super::plan)
/// simulates it: the same validation, start pose and simulation, without
/// planning. For studies that run one plan on many plants; with
/// `planned = plan(req)` the metrics equal `planned.metrics` and the end
/// point the last of `planned.simulation.x`, bit for bit.
pub fn run_plan(req: &PlanRequest, planned: &PlanResponse) -> Result<PlanRun, Error> {
    let s = setup(req)?;
    let opts = sim_options(req)?.ok_or_else(|| {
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
