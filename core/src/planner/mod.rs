//! The planning pipeline: a v1 request in, a v1 response out
//! (docs/model.md §17).
//!
//! It is one of the three request pipelines, with
//! [`calibration`](crate::calibration)'s requests and
//! [`robustness`](crate::robustness), where the wire types meet the
//! numerics: the modules it calls see at most the wire's small shared
//! enums (`PathShape`, `Backend`). It does no I/O, so the CLI and the HTTP
//! layer share it unchanged. [`plan`] runs, in order:
//! - `validate`: the request checked field by field (every error names its
//!   field), then the model, plant, poses and null space it describes;
//!   `leverage` refuses an arm or plant with a muscle that has no hold on
//!   a joint it crosses, and `horizon` reads the simulation's options (its
//!   default horizon covers the motion);
//! - `method`: the tension of the request's method, conventional or
//!   shaped (Eqs. 12, 17–21);
//! - `tracking`: for the tracking method, the command that follows the
//!   desired path and ends on that tension (docs/model.md §22);
//! - stability (Eq. 14), drift sensitivity and the potential grid;
//! - `simulate`: the simulation report and its metrics, also run on its
//!   own by [`run_plan`].
//!
//! `model` turns the wire's `ArmSpec` into the arm and its muscles;
//! `batch` holds the requests built on [`plan`] ([`batch`], [`for_method`],
//! [`potential`]).

use musculoplan_api::{
    DesiredReport, Method, PlanRequest, PlanResponse, PlantEquilibrium, PotentialGrid, Sensitivity,
    StabilityReport,
};
use nalgebra::{Vector2, Vector6};

use crate::equilibrium::{self, CertifiedDrift};
use crate::error::Error;
use crate::optimizer::{ShapingProblem, Stiffness};
use crate::potential::PotentialField;

mod batch;
mod horizon;
mod leverage;
mod method;
mod model;
mod simulate;
mod tracking;
mod validate;

pub use batch::{batch, for_method, potential};
pub use horizon::{RK4_STEP, SETTLING_TIME, default_duration, simulation_options};
pub use leverage::{MIN_CAPACITY_FRACTION, MIN_LEVER_FRACTION};
pub use model::{Model, defaults};
pub use simulate::{CONVERGENCE_TOLERANCE, METRIC_DT, PlanRun, REST_SPEED, run_plan};
use simulate::{Input, simulate};
pub use validate::{
    MAX_ARRIVAL_TIME, MAX_SAMPLES, MAX_SENSITIVITY_ABSOLUTE, MAX_SENSITIVITY_RELATIVE,
    MAX_STIFFNESS, MAX_TENSION, MIN_ARRIVAL_TIME,
};
// The field checks the calibration requests share.
use horizon::sim_options;
pub(crate) use validate::{finite, out_of_range, span, tension_bounds};
use validate::{grid_axes, optimised, setup};

/// A 2-vector as the wire writes it.
fn pair(v: &Vector2<f64>) -> [f64; 2] {
    [v[0], v[1]]
}

/// A 6-vector as the wire writes it.
fn six(v: &Vector6<f64>) -> [f64; 6] {
    std::array::from_fn(|j| v[j])
}

/// Plans one request (docs/model.md §17).
pub fn plan(req: &PlanRequest) -> Result<PlanResponse, Error> {
    let s = setup(req)?;
    let (arm, muscles) = (&s.model.arm, &s.model.muscles);
    let grid = req.potential.as_ref().map(grid_axes).transpose()?;
    let sim = sim_options(req)?;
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
        .map(|b| method::sensitivity_bound(b, &certified, &s.null_space))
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
    let (v, optimizer) = method::tension(req, &s, &problem)?;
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
    let potential = grid
        .map(|(xs, ys)| {
            let values = field
                .grid(&xs, &ys, s.model.branch)
                .map_err(Error::cancelled)?;
            Ok::<_, Error>(PotentialGrid {
                x: xs,
                y: ys,
                values,
            })
        })
        .transpose()?;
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
