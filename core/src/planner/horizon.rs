//! The simulation a request asks for, and its horizon (docs/model.md §14):
//! the horizon must cover the motion. The motion of every method lasts the
//! request's `arrival_time` `T`: the desired path (Eq. 22) the metrics
//! measure the run against ends at `T`, and a tracking command (§22)
//! follows it until `T`. So the default horizon is `T` plus
//! [`SETTLING_TIME`], never less than the paper's 5 s, and an explicit
//! `simulate.duration` shorter than `T` is refused.

use musculoplan_api::{IntegratorKind, PlanRequest, Simulate, SimulateOptions};

use super::validate::out_of_range;
use crate::error::{Error, Num};
use crate::simulation::{self, IntegrationError, Integrator, MAX_DURATION, SimOptions};

/// Fixed RK4 step \[s\] of `"integrator": "rk4"` (docs/model.md §14's comparison).
pub const RK4_STEP: f64 = 1e-4;

/// Time a default simulation runs past the motion's end \[s\]. A tracking
/// command ends on the path, at rest at the goal, and holds its terminal
/// tension from there: the Fig. 4 motion stretched to `T` = 4, 10, 30 and
/// 58 s ends within 1 µm of the goal, at rest (below 1 mm/s), by `T + 2 s`.
/// The paper's 5 s horizon already leaves this much after every preset
/// (`T ≤ 1.4 s`), so their simulations are unchanged.
pub const SETTLING_TIME: f64 = 2.0;

/// The default horizon of a motion of `arrival_time` \[s\]: the paper's 5 s
/// where that covers `T` + [`SETTLING_TIME`], else `T` + [`SETTLING_TIME`],
/// capped at the longest simulation ([`MAX_DURATION`], which is also the
/// longest `T`, so the motion itself is always covered).
pub fn default_duration(arrival_time: f64) -> f64 {
    let paper = SimulateOptions::default().duration;
    let covering = arrival_time + SETTLING_TIME;
    if covering <= paper {
        paper
    } else {
        covering.min(MAX_DURATION)
    }
}

/// The simulation options of `req` as the planner reads them: omitted or
/// `true` → the defaults with the horizon [`default_duration`] of the
/// request's `arrival_time`, `false` → none, an object as given. The cost
/// model charges exactly this horizon.
pub fn simulation_options(req: &PlanRequest) -> Option<SimulateOptions> {
    match req.simulate {
        None | Some(Simulate::Enabled(true)) => Some(SimulateOptions {
            duration: default_duration(req.arrival_time),
            ..SimulateOptions::default()
        }),
        Some(Simulate::Enabled(false)) => None,
        Some(Simulate::Options(o)) => Some(o),
    }
}

/// The simulation of a request whose `arrival_time` is valid, checked:
/// finite options, a horizon covering the motion (at least `T`) and the
/// integrator's own grid rule. `None` for `"simulate": false`.
pub(super) fn sim_options(req: &PlanRequest) -> Result<Option<SimOptions>, Error> {
    let Some(o) = simulation_options(req) else {
        return Ok(None);
    };
    super::finite("simulate.duration", &[o.duration])?;
    super::finite("simulate.dt", &[o.dt])?;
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
    // count of the samples would refuse 60 s at 0.6 ms, exactly 100,001).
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
    if o.duration < req.arrival_time {
        return Err(out_of_range(
            "simulate.duration",
            format!(
                "{} s ends before the motion does (arrival_time = {} s): the horizon must \
                 cover the motion; give a duration ≥ arrival_time, or omit `simulate` \
                 for the default horizon, arrival_time + {SETTLING_TIME} s (at least 5 s, at \
                 most {MAX_DURATION} s)",
                Num(o.duration),
                Num(req.arrival_time)
            ),
        ));
    }
    Ok(Some(opts))
}
