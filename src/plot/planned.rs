//! What a figure plans: the request each method is planned with, and the
//! predicted cost of planning them all (docs/model.md §24), which the
//! server checks before it draws.

use musculoplan_api::{GridSpec, PlanRequest, Simulate};

use super::{MAX_PLOT_GRID, METHODS, PlotKind, default_grid};
use crate::planner;

/// `req` as a figure of `kind` plans it with each method: a simulation for
/// the paths and time series (even if the request turned it off), none for
/// the tensions, and a potential grid (the request's, capped at
/// [`MAX_PLOT_GRID`] points per axis, or `default_grid`) for the potential.
pub(super) fn planned_request(kind: PlotKind, req: &PlanRequest) -> PlanRequest {
    let mut base = req.clone();
    base.simulate = match (kind, req.simulate) {
        (PlotKind::Tension, _) => Some(Simulate::Enabled(false)),
        (_, Some(Simulate::Enabled(false))) => Some(Simulate::Enabled(true)),
        (_, s) => s,
    };
    base.potential = match kind {
        PlotKind::Potential => Some(match req.potential {
            Some(g) => GridSpec {
                resolution: g.resolution.map(|n| n.min(MAX_PLOT_GRID)),
                ..g
            },
            None => default_grid(req.start, req.goal),
        }),
        _ => None,
    };
    base
}

/// The predicted cost of figure `kind` of `req` (docs/model.md §24): the
/// study for `robustness`, else one plan per method as [`render`](super::render) plans
/// them.
pub fn cost(kind: PlotKind, req: &PlanRequest) -> crate::cost::Cost {
    if kind == PlotKind::Robustness {
        return crate::cost::study(req);
    }
    let base = planned_request(kind, req);
    let plans: Vec<PlanRequest> = METHODS
        .iter()
        .map(|&m| planner::for_method(&base, m))
        .collect();
    crate::cost::comparison(&plans)
}
