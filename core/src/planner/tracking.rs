//! The planner's part of the tracking method (docs/model.md §22): its
//! request fields, and the command on the wire.

use musculoplan_api::{CommandReport, Method, PlanRequest, Terminal, TerminalMethod};
use nalgebra::Vector6;

use super::six;
use super::validate::{Setup, finite, out_of_range};
use crate::error::{Error, ErrorCode, Num};
use crate::tracking::{
    self, DEFAULT_COMMAND_DT, MAX_COMMAND_DT, MIN_COMMAND_DT, TrackingError, TrackingPlan,
    TrackingSpec,
};

/// `command_dt` and `terminal`: read by the tracking method only (refused
/// otherwise, never ignored); `command_dt` finite, in
/// [[`MIN_COMMAND_DT`], [`MAX_COMMAND_DT`]] and at most `T/2` (two
/// instants at least); a `terminal` `k_e` finite (its bounds are checked
/// once the goal's null space is known).
pub(super) fn check_fields(req: &PlanRequest) -> Result<(), Error> {
    if req.method != Method::Tracking {
        for (field, given) in [
            ("command_dt", req.command_dt.is_some()),
            ("terminal", req.terminal.is_some()),
        ] {
            if given {
                return Err(Error::field(
                    ErrorCode::InvalidRequest,
                    field,
                    "is used only by \"method\": \"tracking\" (drop it, or ask for tracking)",
                ));
            }
        }
        return Ok(());
    }
    if let Some(dt) = req.command_dt {
        finite("command_dt", &[dt])?;
        let most = MAX_COMMAND_DT.min(0.5 * req.arrival_time);
        if !(MIN_COMMAND_DT..=most).contains(&dt) {
            return Err(out_of_range(
                "command_dt",
                format!(
                    "must be in [{MIN_COMMAND_DT}, {MAX_COMMAND_DT}] s and at most \
                     arrival_time / 2 = {} s, got {}",
                    Num(0.5 * req.arrival_time),
                    Num(dt)
                ),
            ));
        }
    } else if DEFAULT_COMMAND_DT > 0.5 * req.arrival_time {
        return Err(out_of_range(
            "arrival_time",
            format!(
                "the default command_dt = {DEFAULT_COMMAND_DT} s needs arrival_time ≥ {} s; \
                 give a smaller command_dt",
                2.0 * DEFAULT_COMMAND_DT
            ),
        ));
    }
    if let Some(Terminal::KE(k)) = &req.terminal {
        finite("terminal", k)?;
    }
    Ok(())
}

/// Which tension a tracking plan ends on.
pub(super) fn terminal(req: &PlanRequest) -> Terminal {
    req.terminal
        .unwrap_or(Terminal::Method(TerminalMethod::Shaped))
}

/// The tracking command of a validated request, ending on `v_f`.
pub(super) fn command(
    req: &PlanRequest,
    s: &Setup,
    v_f: &Vector6<f64>,
) -> Result<TrackingPlan, Error> {
    let spec = TrackingSpec {
        path: &s.path,
        branch: s.model.branch,
        command_dt: req.command_dt.unwrap_or(DEFAULT_COMMAND_DT),
        lower: s.lower,
        upper: s.upper,
        min_stiffness: req.min_stiffness,
        terminal: *v_f,
    };
    tracking::plan(&s.model.arm, &s.model.muscles, &spec).map_err(|e| match e {
        TrackingError::Path { .. } => Error::field(
            ErrorCode::Unreachable,
            "goal",
            format!("the desired path leaves the workspace {e}"),
        ),
        TrackingError::Instant { .. } => Error::field(
            ErrorCode::Infeasible,
            "min_stiffness",
            format!("{e}; raise v_max, or lower min_stiffness"),
        ),
        TrackingError::Cancelled(c) => Error::cancelled(c),
    })
}

/// The command on the wire.
pub(super) fn report(plan: &TrackingPlan) -> CommandReport {
    CommandReport {
        t: plan.command.t.clone(),
        tension: plan.command.tension.iter().map(six).collect(),
        hold: "linear".to_string(),
        terminal: six(&plan.command.terminal),
        residual: plan.residuals.clone(),
    }
}

/// `max_torque_residual` and `saturated_fraction` of a plan.
pub(super) fn quality(plan: &TrackingPlan) -> (f64, f64) {
    fraction(&plan.residuals, &plan.saturated)
}

/// [`quality`] of a command as it came over the wire, against the bounds
/// of the request that runs it.
pub(super) fn wire_quality(c: &CommandReport, s: &Setup) -> (f64, f64) {
    let saturated: Vec<bool> = c
        .tension
        .iter()
        .zip(&c.residual)
        .map(|(a, &r)| tracking::is_saturated(&Vector6::from(*a), r, &s.lower, &s.upper))
        .collect();
    fraction(&c.residual, &saturated)
}

fn fraction(residuals: &[f64], saturated: &[bool]) -> (f64, f64) {
    let worst = residuals.iter().copied().fold(0.0, f64::max);
    let count = saturated.iter().filter(|&&s| s).count();
    (worst, count as f64 / saturated.len().max(1) as f64)
}
