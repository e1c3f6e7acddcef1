//! The two compute lanes (docs/reliability.md, "Lanes"): a small request
//! (a plan without a long simulation, a figure of one plan, a coarse
//! potential grid) never waits behind a study, a batch, an experiment
//! design, a calibration or a dense grid, because the two kinds run on
//! separate [`Pool`]s with workers of their own.
//!
//! [`Lane::of`] is the one place that decides, from what the request asks
//! before anything is computed: its route ([`Work`]) and, for a plan, the
//! integrator steps of its simulation, the command instants of its tracking
//! controller and the cells of its potential grid, each against a
//! documented threshold.

use musculoplan_api::{IntegratorKind, Method, PlanRequest, Simulate};
use musculoplan_core::planner;
use serde::Serialize;
use utoipa::ToSchema;

use super::pool::{Pool, PoolStats};

/// Most integrator steps a small request's simulation may take. The
/// default simulation (5 s sampled every 1 ms by Dormand–Prince, docs/model.md
/// §14) is 5,000 output samples; 20,000 allows a 20 s horizon at the
/// default sampling, or 2 s of fixed-step RK4 (0.1 ms steps). On the
/// benchmark machine of docs/benchmarks.md (release build) a 20 s plan
/// answers in 14–21 ms and the default one in 7–13 ms, response included:
/// anything beyond is a study-sized job.
pub const SMALL_STEPS: u64 = 20_000;

/// Most command instants (`arrival_time / command_dt`, one tracking QP
/// each, Eqs. 15–26 per instant) a small request may plan. The default
/// (0.5 s every 10 ms) is 50.
pub const SMALL_INSTANTS: u64 = 1_000;

/// Most cells of a small request's potential grid (Eq. 14 at every cell):
/// the page's potential figure (at most 120 × 120 points) fits.
pub const SMALL_CELLS: u64 = 20_000;

/// The fixed step of [`IntegratorKind::Rk4`] \[s\] (docs/model.md §14).
const RK4_STEP: f64 = 1e-4;

/// Default command interval of the tracking method \[s\].
const DEFAULT_COMMAND_DT: f64 = 0.01;

/// Which pool a request computes on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Lane {
    /// Requests whose compute time is bounded by the thresholds of this
    /// module: interactive work.
    Small,
    /// Everything else: studies, batches, experiment designs, calibrations,
    /// long simulations, dense grids.
    Study,
}

/// What a request asks for, as far as its lane is concerned.
#[derive(Debug, Clone, Copy)]
pub enum Work<'a> {
    /// `POST /v1/plan`, or the plan of a bridge execution.
    Plan(&'a PlanRequest),
    /// `POST /v1/plot/{kind}` of one plan: every method planned, the
    /// simulation run even when the request turns it off.
    Figure(&'a PlanRequest),
    /// `POST /v1/potential`: the grid alone.
    Potential(&'a PlanRequest),
    /// A Monte Carlo study (`/v1/robustness`, its figure), a batch, an
    /// experiment design or a calibration fit: always the study lane.
    Study,
}

impl Lane {
    /// The lane of `work`: [`Lane::Small`] when its simulation takes at most
    /// [`SMALL_STEPS`] integrator steps, its tracking command at most
    /// [`SMALL_INSTANTS`] instants and its grid at most [`SMALL_CELLS`]
    /// cells; [`Lane::Study`] otherwise and for every [`Work::Study`].
    pub fn of(work: Work<'_>) -> Lane {
        let small = match work {
            Work::Plan(r) => {
                steps(r, false) <= SMALL_STEPS
                    && (r.method != Method::Tracking || instants(r) <= SMALL_INSTANTS)
                    && cells(r) <= SMALL_CELLS
            }
            Work::Figure(r) => {
                steps(r, true) <= SMALL_STEPS
                    && instants(r) <= SMALL_INSTANTS
                    && cells(r) <= SMALL_CELLS
            }
            Work::Potential(r) => cells(r) <= SMALL_CELLS,
            Work::Study => false,
        };
        if small { Lane::Small } else { Lane::Study }
    }

    /// The lane's name on the wire (`/readyz`, logs, metrics).
    pub fn name(self) -> &'static str {
        match self {
            Lane::Small => "small",
            Lane::Study => "study",
        }
    }
}

/// Integrator steps of `r`'s simulation: its output samples
/// (`duration / dt`), or RK4's fixed steps when more. The default horizon
/// is the planner's (`T` plus the settling time, docs/model.md §14).
/// `always` simulates with the defaults even when the request says `false`
/// (a figure does).
fn steps(r: &PlanRequest, always: bool) -> u64 {
    let simulated = PlanRequest {
        simulate: match r.simulate {
            Some(Simulate::Enabled(false)) if always => None,
            s => s,
        },
        ..r.clone()
    };
    let Some(options) = planner::simulation_options(&simulated) else {
        return 0;
    };
    let samples = ratio(options.duration, options.dt);
    match options.integrator {
        IntegratorKind::Rk4 => samples.max(ratio(options.duration, RK4_STEP)),
        IntegratorKind::Dp45 => samples,
    }
}

/// Command instants of the tracking method.
fn instants(r: &PlanRequest) -> u64 {
    ratio(r.arrival_time, r.command_dt.unwrap_or(DEFAULT_COMMAND_DT))
}

/// Cells of the request's potential grid (0 without one).
fn cells(r: &PlanRequest) -> u64 {
    r.potential.map_or(0, |g| {
        u64::from(g.resolution[0]).saturating_mul(u64::from(g.resolution[1]))
    })
}

/// `a / b` rounded up, saturating: a malformed request (`dt` of 0, a
/// non-finite number) counts as huge, so it is validated on the study lane
/// and cannot slow a small one.
fn ratio(a: f64, b: f64) -> u64 {
    let r = (a / b).ceil();
    if r.is_finite() && r >= 0.0 {
        // Saturating float-to-int conversion.
        r as u64
    } else {
        u64::MAX
    }
}

/// The two pools; cheap to clone (shared).
#[derive(Debug, Clone)]
pub struct Lanes {
    small: Pool,
    study: Pool,
}

/// Occupancy of both lanes, as `/readyz` reports it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, ToSchema)]
pub struct LaneStats {
    /// The small lane (plans, figures of one plan, coarse grids).
    pub small: PoolStats,
    /// The study lane (studies, batches, experiments, calibrations, long
    /// simulations, dense grids).
    pub study: PoolStats,
}

impl Lanes {
    /// Lanes over the two pools.
    pub fn new(small: Pool, study: Pool) -> Self {
        Lanes { small, study }
    }

    /// The pool of `lane`.
    pub fn pool(&self, lane: Lane) -> &Pool {
        match lane {
            Lane::Small => &self.small,
            Lane::Study => &self.study,
        }
    }

    /// Occupancy of both.
    pub fn stats(&self) -> LaneStats {
        LaneStats {
            small: self.small.stats(),
            study: self.study.stats(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use musculoplan_api::{GridSpec, SimulateOptions};

    fn plan() -> PlanRequest {
        PlanRequest::new([0.2, 0.4], [-0.2, 0.2])
    }

    fn simulating(duration: f64, dt: f64, integrator: IntegratorKind) -> PlanRequest {
        let mut r = plan();
        r.simulate = Some(Simulate::Options(SimulateOptions {
            duration,
            dt,
            integrator,
        }));
        r
    }

    #[test]
    fn defaults_and_plans_without_simulation_are_small() {
        assert_eq!(Lane::of(Work::Plan(&plan())), Lane::Small);
        let mut r = plan();
        r.simulate = Some(Simulate::Enabled(false));
        assert_eq!(Lane::of(Work::Plan(&r)), Lane::Small);
        assert_eq!(Lane::of(Work::Figure(&r)), Lane::Small);
        r.method = Method::Tracking;
        assert_eq!(Lane::of(Work::Plan(&r)), Lane::Small);
    }

    #[test]
    fn a_long_simulation_is_a_study() {
        // A 5 s simulation sampled every 0.1 ms: 50,000 steps.
        let r = simulating(5.0, 0.0001, IntegratorKind::Dp45);
        assert_eq!(Lane::of(Work::Plan(&r)), Lane::Study);
        assert_eq!(Lane::of(Work::Figure(&r)), Lane::Study);
        // RK4's own steps count, whatever the sampling.
        let r = simulating(5.0, 0.01, IntegratorKind::Rk4);
        assert_eq!(Lane::of(Work::Plan(&r)), Lane::Study);
        let r = simulating(1.0, 0.01, IntegratorKind::Rk4);
        assert_eq!(Lane::of(Work::Plan(&r)), Lane::Small);
        // At the threshold exactly: still small.
        let r = simulating(20.0, 0.001, IntegratorKind::Dp45);
        assert_eq!(steps(&r, false), SMALL_STEPS);
        assert_eq!(Lane::of(Work::Plan(&r)), Lane::Small);
    }

    #[test]
    fn a_fine_tracking_command_is_a_study_for_its_method_only() {
        let mut r = plan();
        r.simulate = Some(Simulate::Enabled(false));
        r.arrival_time = 60.0;
        r.command_dt = Some(0.001);
        assert_eq!(Lane::of(Work::Plan(&r)), Lane::Small);
        // A figure plans every method, tracking included.
        assert_eq!(Lane::of(Work::Figure(&r)), Lane::Study);
        r.method = Method::Tracking;
        assert_eq!(Lane::of(Work::Plan(&r)), Lane::Study);
    }

    #[test]
    fn a_dense_grid_is_a_study() {
        let mut r = plan();
        r.simulate = Some(Simulate::Enabled(false));
        r.potential = Some(GridSpec {
            x: [-0.45, 0.45],
            y: [0.0, 0.55],
            resolution: [120, 120],
        });
        assert_eq!(Lane::of(Work::Potential(&r)), Lane::Small);
        assert_eq!(Lane::of(Work::Plan(&r)), Lane::Small);
        r.potential = Some(GridSpec {
            x: [-0.45, 0.45],
            y: [0.0, 0.55],
            resolution: [1000, 1000],
        });
        assert_eq!(Lane::of(Work::Potential(&r)), Lane::Study);
        assert_eq!(Lane::of(Work::Plan(&r)), Lane::Study);
    }

    #[test]
    fn studies_and_malformed_numbers_take_the_study_lane() {
        assert_eq!(Lane::of(Work::Study), Lane::Study);
        let r = simulating(5.0, 0.0, IntegratorKind::Dp45);
        assert_eq!(Lane::of(Work::Plan(&r)), Lane::Study);
        let r = simulating(f64::NAN, 0.001, IntegratorKind::Dp45);
        assert_eq!(Lane::of(Work::Plan(&r)), Lane::Study);
    }
}
