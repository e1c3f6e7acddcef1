//! The cost model: what a request will cost, in one unit, computed from the
//! request alone before any of it runs (docs/model.md §24).
//!
//! The unit is one **integrator step** — one attempt of Dormand–Prince 5(4)
//! or one RK4 step, seven or five evaluations of the equation of motion
//! (Eq. 9) — and every other kind of work is counted in step equivalents:
//! a potential cell, a tracking instant, a calibration measurement, an
//! experiment draw. A [`Cost`] is a sum of [`Term`]s, each charged to the
//! request field that scales it, so a request over a server's bound is
//! refused naming the field to reduce.
//!
//! The simulation term is a true bound, not an estimate: the planner gives
//! each simulation exactly [`simulation_steps`] as its step budget
//! (`SimOptions::max_steps`). RK4's count is known in advance and always
//! within it; Dormand–Prince's adaptive steps do not depend on the output
//! step `dt` (samples come from the dense output), only on the dynamics, and
//! are budgeted at one per [`DP_REFERENCE_STEP`] of simulated time, the RK4
//! step — the presets and random plans of `core/tests/cost.rs` take 100–300
//! per simulated second, so the budget leaves a factor of 30 or more for
//! stiffer plans — and a simulation that would need more stops with a
//! step-limit error instead of running past its cost.
//!
//! Every factor is clamped to the limit its validation enforces, so a
//! request outside a limit costs at most what the limit allows and is
//! refused by that limit's own, more specific error.

use musculoplan_api::calibration::{CalibrateRequest, ExperimentRequest};
use musculoplan_api::{GridSpec, IntegratorKind, Method, PlanRequest, Simulate};

use crate::calibration::{MAX_CANDIDATES, MAX_COUNT, MAX_MEASUREMENTS, experiment, fit};
use crate::error::{Error, ErrorCode};
use crate::planner::{
    MAX_ARRIVAL_TIME, MAX_SAMPLES, MIN_ARRIVAL_TIME, RK4_STEP, simulation_options,
};
use crate::potential::MAX_GRID_CELLS;
use crate::robustness::MAX_STUDY_SAMPLES;
use crate::simulation::{Integrator, MAX_DURATION};
use crate::tracking::{DEFAULT_COMMAND_DT, MAX_COMMAND_DT, MIN_COMMAND_DT};

/// Simulated time per budgeted Dormand–Prince step \[s\]: the adaptive
/// integrator is given `duration / DP_REFERENCE_STEP` steps (plus one per
/// input piece and [`STARTUP_STEPS`]). The same as the RK4 step, so both
/// integrators cost 10⁴ steps per simulated second.
pub const DP_REFERENCE_STEP: f64 = 1e-4;

/// Steps added to every simulation's budget for the controller's start:
/// Hairer's initial step may be as small as 1 µs and grows at most tenfold
/// per step, so a handful of steps reach the working step size.
pub const STARTUP_STEPS: u64 = 16;

/// Step equivalents of one plan's fixed work: validation, null space,
/// stability and drift sensitivity (docs/model.md §§7–9).
pub const PLAN_UNITS: u64 = 1_000;

/// Step equivalents of one desired-path sample of the shaping problem
/// (Eqs. 15–21: a block of the cone program per sample).
pub const SHAPING_SAMPLE_UNITS: u64 = 100;

/// Step equivalents of one tracking instant: a small projected problem of
/// at most 50 iterations on six tensions (docs/model.md §22).
pub const INSTANT_UNITS: u64 = 100;

/// Step equivalents of one potential cell: an inverse kinematics and one
/// evaluation of `P` (Eq. 14), cheaper than a step; counted as one.
pub const CELL_UNITS: u64 = 1;

/// Step equivalents of one measurement in one Levenberg–Marquardt iteration
/// of a calibration (its torque-balance residual and Jacobian row block).
pub const FIT_ROW_UNITS: u64 = 10;

/// Step equivalents of one experiment draw: a null space and a Newton rest
/// point on the model.
pub const DRAW_UNITS: u64 = 100;

/// The bound a server applies by default \[steps\]: just above the largest
/// study the study's own limit admits (5,000 plants × 2 methods × 5 s,
/// 50,000 simulated seconds: 5.0·10⁸ steps), so no request valid under
/// the other limits is refused by default.
pub const DEFAULT_MAX_COST: u64 = 600_000_000;

/// The pseudo-field of a request's fixed work, which no field reduces.
const FIXED: &str = "request";

/// One part of a request's cost, charged to the field that scales it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Term {
    /// Request field path (`simulate.duration`, `requests[3].command_dt`).
    pub field: String,
    /// Its cost \[steps\].
    pub units: u64,
}

/// A request's predicted cost: a sum of [`Term`]s.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Cost {
    terms: Vec<Term>,
}

impl Cost {
    fn add(&mut self, field: impl Into<String>, units: u64) {
        let field = field.into();
        match self.terms.iter_mut().find(|t| t.field == field) {
            Some(t) => t.units = t.units.saturating_add(units),
            None => self.terms.push(Term { field, units }),
        }
    }

    /// Adds `other`'s terms under `prefix`; the fixed work stays one term
    /// of its own, which no field reduces.
    fn extend(&mut self, other: Cost, prefix: &str) {
        for t in other.terms {
            if t.field == FIXED {
                self.add(FIXED, t.units);
            } else {
                self.add(format!("{prefix}{}", t.field), t.units);
            }
        }
    }

    /// The same cost charged to the fields under `prefix` (`plan.`: a plan
    /// nested in another request).
    pub fn under(self, prefix: &str) -> Cost {
        let mut cost = Cost::default();
        cost.extend(self, prefix);
        cost
    }

    /// The total \[steps\].
    pub fn units(&self) -> u64 {
        self.terms.iter().fold(0, |a, t| a.saturating_add(t.units))
    }

    /// The terms, largest first.
    pub fn terms(&self) -> Vec<&Term> {
        let mut terms: Vec<&Term> = self.terms.iter().collect();
        terms.sort_by_key(|t| std::cmp::Reverse(t.units));
        terms
    }

    /// The field that dominates the cost, if any.
    pub fn dominant(&self) -> Option<&str> {
        self.terms().first().map(|t| t.field.as_str())
    }

    /// The terms a client can reduce (every term but a plan's fixed work),
    /// largest first: the fields to name in a message.
    pub fn reducible(&self) -> Vec<&Term> {
        let mut terms = self.terms();
        terms.retain(|t| t.field != FIXED);
        terms
    }

    /// What the request costs: the total and its largest reducible terms,
    /// for a message (`5.0e8 steps (robustness.samples 5.0e8, samples 2000)`).
    pub fn summary(&self) -> String {
        let parts: Vec<String> = self
            .reducible()
            .iter()
            .take(3)
            .map(|t| format!("{} {}", t.field, sci(t.units)))
            .collect();
        format!("{} steps ({})", sci(self.units()), parts.join(", "))
    }

    /// `Ok` within `bound`; else the 422 (`out_of_range`) naming the
    /// dominant field, with the cost and the bound in the message.
    pub fn check(&self, bound: u64) -> Result<(), Error> {
        if self.units() <= bound {
            return Ok(());
        }
        Err(Error::field(
            ErrorCode::OutOfRange,
            self.dominant().unwrap_or(FIXED),
            format!(
                "the request would cost {}, over this server's bound of {} steps (docs/model.md §24); reduce the first of these fields",
                self.summary(),
                sci(bound)
            ),
        ))
    }
}

/// `u` in the message's short form: exact below 10⁴, else `1.2e7`.
fn sci(u: u64) -> String {
    if u < 10_000 {
        u.to_string()
    } else {
        format!("{:.1e}", u as f64)
    }
}

/// `ceil(span / unit)` for finite positive values, clamped to `u64`.
fn intervals(span: f64, unit: f64) -> u64 {
    let r = (span / unit).ceil();
    if r.is_finite() && r > 0.0 {
        r.min(1e18) as u64
    } else {
        1
    }
}

/// The step budget of one simulation of `duration` with `integrator` and an
/// input of `pieces` pieces (one per break of a tracking command, plus the
/// last): `⌈duration / h⌉ + pieces + STARTUP_STEPS`, `h` the RK4 step or
/// [`DP_REFERENCE_STEP`]. RK4 takes `Σ ⌈piece / h⌉ ≤ ⌈duration / h⌉ +
/// pieces` steps, within it by construction; the planner hands it to
/// Dormand–Prince as its step limit.
pub fn simulation_steps(duration: f64, integrator: &Integrator, pieces: usize) -> u64 {
    let h = match integrator {
        Integrator::DormandPrince45 { .. } => DP_REFERENCE_STEP,
        Integrator::Rk4 { step } => *step,
    };
    intervals(duration.clamp(0.0, MAX_DURATION), h)
        .saturating_add(pieces.max(1) as u64)
        .saturating_add(STARTUP_STEPS)
}

fn integrator(kind: IntegratorKind) -> Integrator {
    match kind {
        IntegratorKind::Dp45 => Integrator::default(),
        IntegratorKind::Rk4 => Integrator::Rk4 { step: RK4_STEP },
    }
}

/// Command instants of a tracking request: `⌈T / Δ⌉ + 1`.
pub(crate) fn instants(req: &PlanRequest) -> u64 {
    let arrival = if req.arrival_time.is_finite() {
        req.arrival_time.clamp(MIN_ARRIVAL_TIME, MAX_ARRIVAL_TIME)
    } else {
        MAX_ARRIVAL_TIME
    };
    let dt = req.command_dt.unwrap_or(DEFAULT_COMMAND_DT);
    let dt = if dt.is_finite() {
        dt.clamp(MIN_COMMAND_DT, MAX_COMMAND_DT)
    } else {
        MIN_COMMAND_DT
    };
    intervals(arrival, dt) + 1
}

/// Cells of a potential grid, clamped to [`MAX_GRID_CELLS`].
pub(crate) fn cells(g: &GridSpec) -> u64 {
    let cells = u64::from(g.resolution[0]).saturating_mul(u64::from(g.resolution[1]));
    cells.min(MAX_GRID_CELLS as u64)
}

/// The cost of one simulation of `req`'s input, charged to
/// `simulate.duration` (None without a simulation).
fn simulation_cost(req: &PlanRequest) -> Option<u64> {
    let o = simulation_options(req)?;
    let duration = if o.duration.is_finite() {
        o.duration
    } else {
        MAX_DURATION
    };
    let pieces = match req.method {
        Method::Tracking => instants(req) as usize,
        _ => 1,
    };
    Some(simulation_steps(
        duration,
        &integrator(o.integrator),
        pieces,
    ))
}

/// The cost of `req`'s plan without its simulation.
fn planning(req: &PlanRequest) -> Cost {
    let mut cost = Cost::default();
    cost.add(FIXED, PLAN_UNITS);
    if req.method == Method::Shaped {
        let samples = u64::from(req.samples.min(MAX_SAMPLES));
        cost.add("samples", samples * SHAPING_SAMPLE_UNITS);
    }
    if req.method == Method::Tracking {
        cost.add("command_dt", instants(req) * INSTANT_UNITS);
    }
    if let Some(g) = &req.potential {
        cost.add("potential.resolution", cells(g) * CELL_UNITS);
    }
    cost
}

/// `POST /v1/plan` (and `/v1/potential`): the plan and its simulation.
pub fn plan(req: &PlanRequest) -> Cost {
    let mut cost = planning(req);
    if let Some(steps) = simulation_cost(req) {
        cost.add("simulate.duration", steps);
    }
    cost
}

/// `POST /v1/batch`: the sum of its plans, each term charged to
/// `requests[i].<field>`.
pub fn batch(reqs: &[PlanRequest]) -> Cost {
    let mut cost = Cost::default();
    for (i, r) in reqs.iter().enumerate() {
        cost.extend(plan(r), &format!("requests[{i}]."));
    }
    cost
}

/// Several variants of one request (a figure's comparison of methods): the
/// sum of their plans, each term charged to the request's own field.
pub fn comparison(reqs: &[PlanRequest]) -> Cost {
    let mut cost = Cost::default();
    for r in reqs {
        cost.extend(plan(r), "");
    }
    cost
}

/// `POST /v1/robustness`: one plan per studied method
/// ([`robustness::scope::methods`](crate::robustness::scope::methods); none
/// for a list the study refuses), then every plant runs every method's
/// input for the request's simulation (by default the planner's horizon,
/// [`default_duration`](crate::planner::default_duration)), charged to
/// `robustness.samples`.
pub fn study(req: &PlanRequest) -> Cost {
    let spec = req.robustness.clone().unwrap_or_default();
    let samples = u64::from(spec.samples.clamp(1, MAX_STUDY_SAMPLES));
    let mut cost = Cost::default();
    let simulated = PlanRequest {
        simulate: match req.simulate {
            Some(Simulate::Options(o)) => Some(Simulate::Options(o)),
            _ => None,
        },
        ..req.clone()
    };
    let methods = crate::robustness::scope::methods(req).unwrap_or_default();
    for method in methods {
        let r = crate::planner::for_method(&simulated, method);
        cost.extend(planning(&r), "");
        let steps = simulation_cost(&r).unwrap_or(0);
        cost.add("robustness.samples", samples.saturating_mul(steps));
    }
    cost
}

/// `POST /v1/calibrate`: every measurement in every iteration of every
/// reweighting pass, at most.
pub fn calibrate(req: &CalibrateRequest) -> Cost {
    let rows = req.measurements.len().min(MAX_MEASUREMENTS) as u64;
    let mut cost = Cost::default();
    cost.add(FIXED, PLAN_UNITS);
    let per_row = (fit::MAX_PASSES * fit::MAX_ITERATIONS) as u64 * FIT_ROW_UNITS + DRAW_UNITS;
    cost.add("measurements", rows * per_row);
    cost
}

/// `POST /v1/calibrate/experiment`: every draw for the candidates, then
/// the greedy choice (`count` passes over the candidates).
pub fn experiment(req: &ExperimentRequest) -> Cost {
    let candidates = (req.candidates as usize).min(MAX_CANDIDATES) as u64;
    let count = (req.count as usize).min(MAX_COUNT) as u64;
    let mut cost = Cost::default();
    cost.add(FIXED, PLAN_UNITS);
    let draws = experiment::DRAWS_PER_CANDIDATE as u64 * candidates;
    cost.add("candidates", draws * DRAW_UNITS);
    cost.add("count", count * candidates);
    cost
}

#[cfg(test)]
mod tests {
    use super::*;
    use musculoplan_api::SimulateOptions;
    use musculoplan_api::robustness::RobustnessSpec;

    fn plan_request(simulate: Option<Simulate>) -> PlanRequest {
        PlanRequest {
            simulate,
            ..PlanRequest::new([0.2, 0.4], [-0.2, 0.2])
        }
    }

    #[test]
    fn a_default_plan_costs_its_five_second_simulation() {
        let c = plan(&plan_request(None));
        assert_eq!(c.dominant(), Some("simulate.duration"));
        let sim = 50_000 + 1 + STARTUP_STEPS;
        assert!(c.units() > sim && c.units() < sim + 10_000, "{c:?}");
        let off = plan(&plan_request(Some(Simulate::Enabled(false))));
        assert!(off.units() < 10_000);
    }

    #[test]
    fn a_default_simulation_costs_the_horizon_the_planner_runs() {
        // A 60 s tracking motion runs the 60 s horizon (T + settling,
        // capped), not the paper's 5 s.
        let mut req = plan_request(None);
        req.method = Method::Tracking;
        req.arrival_time = 60.0;
        let steps = simulation_cost(&req).unwrap();
        let pieces = instants(&req) as usize;
        let horizon = crate::planner::default_duration(60.0);
        assert_eq!(horizon, MAX_DURATION);
        assert_eq!(
            steps,
            simulation_steps(horizon, &Integrator::default(), pieces)
        );
        // 60 s at the 0.1 ms reference step, 6,001 command pieces and the
        // startup allowance (the paper's 5 s horizon charged 56,017).
        assert_eq!(steps, 600_000 + 6_001 + STARTUP_STEPS);
        assert_eq!(STARTUP_STEPS, 16);
    }

    #[test]
    fn the_documented_largest_study_is_at_the_edge_of_the_default_bound() {
        let mut req = plan_request(Some(Simulate::Options(SimulateOptions {
            duration: 5.0,
            dt: 1e-4,
            ..SimulateOptions::default()
        })));
        req.robustness = Some(RobustnessSpec {
            samples: 5_000,
            ..RobustnessSpec::default()
        });
        let c = study(&req);
        assert_eq!(c.dominant(), Some("robustness.samples"));
        assert!(c.units() >= 500_000_000, "{}", c.summary());
        assert_eq!(c.check(DEFAULT_MAX_COST), Ok(()));
        // Twice the plants (beyond the study's own limit) would be refused.
        let e = c.check(c.units() - 1).unwrap_err();
        assert_eq!(e.code, ErrorCode::OutOfRange);
        assert_eq!(e.field.as_deref(), Some("robustness.samples"));
        assert!(e.message.contains("5.0e8"), "{}", e.message);
    }

    #[test]
    fn a_batch_names_the_item_that_dominates() {
        let mut long = plan_request(None);
        long.simulate = Some(Simulate::Options(SimulateOptions {
            duration: 60.0,
            dt: 0.01,
            ..SimulateOptions::default()
        }));
        let c = batch(&[plan_request(Some(Simulate::Enabled(false))), long.clone()]);
        assert_eq!(c.dominant(), Some("requests[1].simulate.duration"));
        let e = c.check(1_000).unwrap_err();
        assert_eq!(e.field.as_deref(), Some("requests[1].simulate.duration"));
        // The items' fixed work is one term, never named as a field.
        let fixed: Vec<&str> = c.terms().iter().map(|t| t.field.as_str()).collect();
        assert_eq!(fixed.iter().filter(|f| f.ends_with(FIXED)).count(), 1);
        assert!(c.reducible().iter().all(|t| t.field != FIXED));
        assert_eq!(
            c.terms().iter().find(|t| t.field == FIXED).unwrap().units,
            2 * PLAN_UNITS
        );
        // A nested plan's fields are under its prefix.
        let nested = plan(&long).under("plan.");
        assert_eq!(nested.dominant(), Some("plan.simulate.duration"));
        assert_eq!(nested.units(), plan(&long).units());
    }

    #[test]
    fn factors_beyond_their_limits_cost_what_the_limit_allows() {
        let mut req = plan_request(Some(Simulate::Options(SimulateOptions {
            duration: 1e9,
            ..SimulateOptions::default()
        })));
        let capped = plan(&req).units();
        req.simulate = Some(Simulate::Options(SimulateOptions {
            duration: MAX_DURATION,
            ..SimulateOptions::default()
        }));
        assert_eq!(capped, plan(&req).units());
    }

    #[test]
    fn rk4_steps_are_within_their_budget() {
        // ⌈0.30001 / 1e-4⌉ = 3001 steps; two pieces may add one each.
        let rk4 = Integrator::Rk4 { step: 1e-4 };
        assert_eq!(simulation_steps(0.30001, &rk4, 2), 3001 + 2 + STARTUP_STEPS);
    }
}
