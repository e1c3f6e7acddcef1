//! The Monte Carlo study of `POST /v1/robustness`: plan once per method on
//! the model, draw random plants around it, and run each method's tension
//! on each plant exactly as `POST /v1/plan` with that `plant` would.

use musculoplan_api::robustness::{
    EndPoints, FailedSample, MethodStudies, MethodStudy, Percentiles as WirePercentiles,
    RobustnessReport, RobustnessSpec, SampleRecord,
};
use musculoplan_api::{Method, Metrics, PlanRequest, PlanResponse, Simulate};
use rayon::prelude::*;

use super::sampling::{Percentiles, Rng, perturbed};
use super::scope;
use crate::cancel::{Cancel, Cancelled, checkpoint};
use crate::error::{Error, ErrorCode, Num};
use crate::planner::{self, Model, PlanRun};

/// Most plants one study may draw.
pub const MAX_STUDY_SAMPLES: u32 = 5_000;

/// Most simulated time one study may ask for, `samples × methods ×
/// duration` \[s\]: 5,000 plants × 2 methods × 5 s. A 60 s horizon therefore
/// allows about 830 plants; beyond, the request is refused before any work.
pub const MAX_SIMULATED_SECONDS: f64 = 50_000.0;

/// Runs the study `req.robustness` describes (default: 500 plants, 1 mm
/// attachment error, the request's method and the default ones; what it
/// reads and refuses: [`scope`]). Errors name the request
/// field.
pub fn study(req: &PlanRequest) -> Result<RobustnessReport, Error> {
    let default_spec = RobustnessSpec::default();
    let spec = req.robustness.as_ref().unwrap_or(&default_spec);
    if !(1..=MAX_STUDY_SAMPLES).contains(&spec.samples) {
        return Err(Error::field(
            ErrorCode::OutOfRange,
            "robustness.samples",
            format!("must be in 1..={MAX_STUDY_SAMPLES}, got {}", spec.samples),
        ));
    }
    let methods = scope::methods(req)?;
    if req.plant.is_some() {
        return Err(Error::field(
            ErrorCode::InvalidRequest,
            "plant",
            "a study draws its own plants around `arm`; send the rig's model as `arm`",
        ));
    }
    scope::refuse_unused(req)?;
    // The planner's horizon: by default `T` plus the settling time.
    let Some(simulate) = planner::simulation_options(req) else {
        return Err(Error::field(
            ErrorCode::InvalidRequest,
            "simulate",
            "a study simulates every plant: omit simulate or give its options",
        ));
    };
    let seconds = f64::from(spec.samples) * methods.len() as f64 * simulate.duration;
    if seconds > MAX_SIMULATED_SECONDS {
        return Err(Error::field(
            ErrorCode::OutOfRange,
            "robustness.samples",
            format!(
                "samples × methods × simulate.duration = {} s exceeds the {} s a study may simulate",
                Num(seconds),
                Num(MAX_SIMULATED_SECONDS)
            ),
        ));
    }
    let model = Model::from_spec(req.arm.as_ref())?;
    let pert = scope::perturbation(spec, &model)?;
    let base = PlanRequest {
        robustness: None,
        simulate: Some(Simulate::Options(simulate)),
        ..req.clone()
    };
    // The nominal plans: the request's own errors surface here, with their
    // fields, before any plant is drawn. The request's method plans the
    // request as sent, so a field it does not read is refused as by a plan;
    // the others take the fields they read.
    let nominal: Vec<(Method, PlanResponse)> = methods
        .iter()
        .map(|&m| {
            let own = if m == req.method {
                base.clone()
            } else {
                planner::for_method(&base, m)
            };
            planner::plan(&PlanRequest {
                simulate: Some(Simulate::Enabled(false)),
                ..own
            })
            .map(|r| (m, r))
        })
        .collect::<Result<_, _>>()?;
    let model = model.to_spec();
    let mut rng = Rng::new(spec.seed);
    let plants: Vec<_> = (0..spec.samples)
        .map(|_| perturbed(&model, &pert, &mut rng))
        .collect();
    // The plan is computed on `arm`, so it is the same on every plant: each
    // plant only runs the nominal tension, through the very simulation
    // `POST /v1/plan` with that plant uses (a record replays exactly).
    // Each plant runs under the caller's token (checked once per plant and
    // per integrator step); a cancelled run would read as a failed plant,
    // so the study as a whole answers `Cancelled` once the token is set.
    let cancel = Cancel::current();
    let runs: Vec<Vec<Result<PlanRun, Error>>> = plants
        .par_iter()
        .map(|plant| {
            cancel.scope(|| {
                checkpoint()?;
                Ok(nominal
                    .iter()
                    .map(|(m, plan)| {
                        let on_plant = PlanRequest {
                            plant: Some(plant.clone()),
                            ..planner::for_method(&base, *m)
                        };
                        planner::run_plan(&on_plant, plan)
                    })
                    .collect())
            })
        })
        .collect::<Result<_, Cancelled>>()
        .map_err(Error::cancelled)?;
    checkpoint().map_err(Error::cancelled)?;
    let mut studies = MethodStudies {
        conventional: None,
        shaped: None,
        tracking: None,
    };
    for (k, (method, plan)) in nominal.iter().enumerate() {
        let outcome = runs.iter().map(|r| &r[k]);
        let study = summarise(plan, outcome, pert.attachment);
        match method {
            Method::Conventional => studies.conventional = Some(study),
            Method::Shaped => studies.shaped = Some(study),
            Method::Tracking => studies.tracking = Some(study),
        }
    }
    let records = spec.include_samples.then(|| {
        plants
            .into_iter()
            .zip(&runs)
            .map(|(plant, r)| {
                let of = |m: Method| {
                    methods
                        .iter()
                        .position(|&x| x == m)
                        .and_then(|k| r[k].as_ref().ok())
                };
                let (conventional, shaped, tracking) = (
                    of(Method::Conventional),
                    of(Method::Shaped),
                    of(Method::Tracking),
                );
                SampleRecord {
                    plant,
                    conventional: conventional.map(|run| run.metrics.clone()),
                    shaped: shaped.map(|run| run.metrics.clone()),
                    tracking: tracking.map(|run| run.metrics.clone()),
                    end_points: EndPoints {
                        conventional: conventional.map(|run| run.end_point),
                        shaped: shaped.map(|run| run.end_point),
                        tracking: tracking.map(|run| run.end_point),
                    },
                }
            })
            .collect()
    });
    Ok(RobustnessReport {
        samples: spec.samples,
        seed: spec.seed,
        methods: studies,
        plants: records,
    })
}

fn summarise<'a>(
    plan: &PlanResponse,
    outcomes: impl Iterator<Item = &'a Result<PlanRun, Error>>,
    attachment: f64,
) -> MethodStudy {
    let (mut ok, mut failed) = (Vec::new(), Vec::new());
    for (i, o) in outcomes.enumerate() {
        match o {
            Ok(run) => ok.push(&run.metrics),
            Err(e) => failed.push(FailedSample {
                sample: i as u32,
                code: e.code.as_str().to_owned(),
                reason: e.to_string(),
            }),
        }
    }
    let stat = |f: fn(&Metrics) -> f64| {
        let v: Vec<f64> = ok.iter().map(|m| f(m)).collect();
        Percentiles::of(&v).map(wire)
    };
    let settled: Vec<f64> = ok.iter().filter_map(|m| m.settling_time).collect();
    let rms_final = if ok.is_empty() {
        None
    } else {
        Some((ok.iter().map(|m| m.final_error.powi(2)).sum::<f64>() / ok.len() as f64).sqrt())
    };
    MethodStudy {
        tension: plan.tension,
        simulated: ok.len() as u32,
        convergence_rate: if ok.is_empty() {
            0.0
        } else {
            ok.iter().filter(|m| m.converged).count() as f64 / ok.len() as f64
        },
        final_error: stat(|m| m.final_error),
        max_deviation: stat(|m| m.max_deviation),
        rms_path_error: stat(|m| m.rms_path_error),
        settling_time: Percentiles::of(&settled).map(wire),
        settled: settled.len() as u32,
        drift_per_mm: plan.sensitivity.drift_per_mm,
        final_error_rms_per_mm: rms_final
            .filter(|_| attachment > 0.0)
            .map(|r| r / (attachment * 1e3)),
        failed,
    }
}

fn wire(p: Percentiles) -> WirePercentiles {
    WirePercentiles {
        p50: p.p50,
        p90: p.p90,
        p99: p.p99,
        max: p.max,
    }
}
