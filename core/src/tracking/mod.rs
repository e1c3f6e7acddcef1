//! Path tracking by a time-varying tension (docs/model.md §22).
//!
//! The paper's input is one constant tension, so its path can only be
//! shaped. Here the tension varies along the desired path: at command
//! instants `t_k = k·Δ` (the last exactly at `T`) the tension `α_k`
//! produces the computed torque of the desired path (Eq. 26) at
//! `θd(t_k)`, within the bounds and with the stiffness floor applied to the
//! instantaneous `K(α_k) = Σ_j α_{k,j} ∇²q_j(θd(t_k))`
//! ([`instant`]); between instants the command is linear in time. From `T`
//! on it is a constant internal force `v_f` of the goal (the shaped or
//! conventional tension), so convergence to the goal rests on the potential
//! field of Eqs. (10)–(14) alone, exactly as in the paper.
//!
//! Every instant's tension is the one closest to `v_f` among those of
//! least residual: a projection that moves continuously with the path, so
//! the command is smooth where the bounds are not active, and arrives at
//! `T` near the tension it then holds.

pub mod instant;

use nalgebra::Vector6;

use crate::arm::{Arm, ElbowBranch};
use crate::error::ModelError;
use crate::muscles::Arrangement;
use crate::trajectory::DesiredPath;
use instant::{InstantError, InstantProblem};

/// The simulation's input signal, which a tracking plan produces: named
/// here too for the callers that plan and send commands.
pub use crate::simulation::TensionCommand;

/// Shortest command step \[s\].
pub const MIN_COMMAND_DT: f64 = 1e-3;
/// Longest command step \[s\].
pub const MAX_COMMAND_DT: f64 = 0.1;
/// Default command step \[s\].
pub const DEFAULT_COMMAND_DT: f64 = 0.01;
/// Residual [N m] above which an instant with a tension at a bound counts
/// as saturated.
pub const SATURATION_RESIDUAL: f64 = 1e-6;

/// What a tracking plan needs besides the arm.
#[derive(Debug, Clone, Copy)]
pub struct TrackingSpec<'a> {
    /// The desired path.
    pub path: &'a DesiredPath,
    /// Its inverse-kinematics branch.
    pub branch: ElbowBranch,
    /// Command step `Δ` \[s\], validated by the caller.
    pub command_dt: f64,
    /// Tension bounds \[N\].
    pub lower: Vector6<f64>,
    /// Upper bounds \[N\].
    pub upper: Vector6<f64>,
    /// The stiffness floor of every instant [N m/rad], if any.
    pub min_stiffness: Option<f64>,
    /// The terminal tension `v_f`, also every instant's reference \[N\].
    pub terminal: Vector6<f64>,
}

/// A tracking command and how well each instant met its torque.
#[derive(Debug, Clone, PartialEq)]
pub struct TrackingPlan {
    /// The command.
    pub command: TensionCommand,
    /// `‖W(θd(t_k)) α_k − τ_d(t_k)‖` per instant [N m].
    pub residuals: Vec<f64>,
    /// Per instant: [`is_saturated`].
    pub saturated: Vec<bool>,
}

/// Why no tracking command was found.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum TrackingError {
    /// The desired path leaves the workspace at an instant.
    #[error("at t = {t} s: {source}")]
    Path {
        /// The instant \[s\].
        t: f64,
        /// Why.
        source: ModelError,
    },
    /// An instant has no tension.
    #[error("at t = {t} s: {source}")]
    Instant {
        /// The instant \[s\].
        t: f64,
        /// Why.
        source: InstantError,
    },
    /// The computation's token was set (checked once per instant).
    #[error(transparent)]
    Cancelled(#[from] crate::cancel::Cancelled),
}

/// The command instants: `k·Δ` for `k < K` and exactly `T` last, `K` the
/// number of whole steps in `T` (a remainder within 1e-9 of a whole step
/// is snapped away; otherwise the last step is shorter).
pub fn instants(arrival_time: f64, command_dt: f64) -> Vec<f64> {
    let ratio = arrival_time / command_dt;
    let whole = ratio.round();
    let steps = if (ratio - whole).abs() <= 1e-9 * whole.max(1.0) {
        whole
    } else {
        ratio.ceil()
    };
    let steps = (steps as usize).max(1);
    (0..steps)
        .map(|k| k as f64 * command_dt)
        .chain(std::iter::once(arrival_time))
        .collect()
}

/// Distance to a bound \[N\] within which a tension counts as at the bound:
/// the cone solver's answers stop about 1e-8 N inside the box.
pub const AT_BOUND: f64 = 1e-6;

/// Whether an instant is saturated: some tension within [`AT_BOUND`] of a
/// bound and a residual above [`SATURATION_RESIDUAL`] (the bounds, not the
/// solver, keep it from the computed torque).
pub fn is_saturated(
    tension: &Vector6<f64>,
    residual: f64,
    lower: &Vector6<f64>,
    upper: &Vector6<f64>,
) -> bool {
    let at_bound =
        (0..6).any(|j| tension[j] - lower[j] <= AT_BOUND || upper[j] - tension[j] <= AT_BOUND);
    at_bound && residual > SATURATION_RESIDUAL
}

/// Plans the tracking command of `spec` on `arm` + `muscles`.
pub fn plan(
    arm: &Arm,
    muscles: &Arrangement,
    spec: &TrackingSpec<'_>,
) -> Result<TrackingPlan, TrackingError> {
    let t = instants(spec.path.arrival_time, spec.command_dt);
    let mut tension = Vec::with_capacity(t.len());
    let mut residuals = Vec::with_capacity(t.len());
    let mut saturated = Vec::with_capacity(t.len());
    for &tk in &t {
        crate::cancel::checkpoint()?;
        let sample = spec
            .path
            .sample_at(arm, spec.branch, tk)
            .map_err(|source| TrackingError::Path { t: tk, source })?;
        let problem = InstantProblem {
            w: muscles.moment_arms(arm, &sample.theta),
            torque: sample.torque,
            hessians: muscles.length_hessians(arm, &sample.theta),
            lower: spec.lower,
            upper: spec.upper,
            min_stiffness: spec.min_stiffness,
            reference: spec.terminal,
        };
        let answer = problem
            .solve()
            .map_err(|source| TrackingError::Instant { t: tk, source })?;
        saturated.push(is_saturated(
            &answer.tension,
            answer.residual,
            &spec.lower,
            &spec.upper,
        ));
        residuals.push(answer.residual);
        tension.push(answer.tension);
    }
    Ok(TrackingPlan {
        command: TensionCommand {
            t,
            tension,
            terminal: spec.terminal,
        },
        residuals,
        saturated,
    })
}
