//! Requests built on [`plan`]: many in parallel, one for another method
//! (a comparison of methods), and the potential grid alone.

use musculoplan_api::{Method, PlanRequest, PlanResponse, PotentialGrid, Simulate};
use rayon::prelude::*;

use super::plan;
use crate::cancel::Cancel;
use crate::error::{Error, ErrorCode};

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
    req.simulate = Some(Simulate::Enabled(false));
    req.potential = Some(*spec);
    plan(&req)?
        .potential
        .ok_or_else(|| Error::field(ErrorCode::OutOfRange, "potential", "no grid was computed"))
}

/// Plans many requests in parallel (rayon), results in request order; each
/// runs under the caller's [`Cancel`] token.
pub fn batch(reqs: &[PlanRequest]) -> Vec<Result<PlanResponse, Error>> {
    let cancel = Cancel::current();
    reqs.par_iter().map(|r| cancel.scope(|| plan(r))).collect()
}
