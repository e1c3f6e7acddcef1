//! TEMPORARY SHIM for the http branch until the lead's planner lands on main.
//! Deleted at the merge; never merged as is.
#![allow(missing_docs)]

use crate::error::{Error, ErrorCode};
use musculoplan_api::{
    ArmSpec, DesiredReport, Method, OptimizerReport, PlanRequest, PlanResponse, PotentialGrid,
    StabilityReport,
};

fn check(req: &PlanRequest) -> Result<(), Error> {
    for (name, p) in [("start", req.start), ("goal", req.goal)] {
        let r = (p[0] * p[0] + p[1] * p[1]).sqrt();
        if !(0.09..=0.54).contains(&r) {
            return Err(Error::field(ErrorCode::Unreachable, name, "unreachable (shim)"));
        }
    }
    if !(0.001..=60.0).contains(&req.arrival_time) {
        return Err(Error::field(ErrorCode::OutOfRange, "arrival_time", "out of range (shim)"));
    }
    Ok(())
}

pub fn plan(req: &PlanRequest) -> Result<PlanResponse, Error> {
    check(req)?;
    let potential = match &req.potential {
        Some(_) => Some(potential(req)?),
        None => None,
    };
    Ok(PlanResponse {
        method: Method::Conventional,
        k_e: [50.0; 6],
        tension: [req.goal[0], req.goal[1], 0.0, 0.0, 0.0, 0.0],
        goal_joint: req.goal,
        start_joint: req.start,
        optimizer: OptimizerReport {
            solver: "none".into(),
            objective: 0.0,
            status: "given".into(),
            iterations: 0,
            evaluations: 0,
            max_violation: 0.0,
            gap: None,
            solve_seconds: 0.0,
        },
        desired: DesiredReport {
            t: vec![],
            points: vec![],
            joint: vec![],
            torques: vec![],
            achieved_torques: vec![],
        },
        stability: StabilityReport {
            hessian: [[1.0, 0.0], [0.0, 1.0]],
            eigenvalues: [1.0, 1.0],
            stable: true,
        },
        simulation: None,
        metrics: None,
        potential,
    })
}

pub fn potential(req: &PlanRequest) -> Result<PotentialGrid, Error> {
    check(req)?;
    let g = req
        .potential
        .ok_or_else(|| Error::field(ErrorCode::OutOfRange, "potential", "required"))?;
    let xs = crate::potential::linspace(g.x[0], g.x[1], g.resolution[0] as usize);
    let ys = crate::potential::linspace(g.y[0], g.y[1], g.resolution[1] as usize);
    let values = ys
        .iter()
        .map(|y| xs.iter().map(|x| Some((x * x + y * y).sqrt().sin())).collect())
        .collect();
    Ok(PotentialGrid { x: xs, y: ys, values })
}

pub fn batch(reqs: &[PlanRequest]) -> Vec<Result<PlanResponse, Error>> {
    reqs.iter().map(plan).collect()
}

pub fn defaults() -> ArmSpec {
    ArmSpec {
        links: None,
        muscles: None,
        elbow: None,
    }
}
