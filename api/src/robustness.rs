//! Wire types of `POST /v1/robustness`: a Monte Carlo study of a plan on
//! random plants, the rig as it may really be (docs/model.md §20).

use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

use crate::{ArmSpec, Method, Metrics};

/// What a study draws and runs; the `robustness` field of a request to
/// `POST /v1/robustness`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct RobustnessSpec {
    /// Random plants to draw, 1–5,000.
    #[serde(default = "default_samples")]
    #[schema(default = 500, minimum = 1, maximum = 5000)]
    pub samples: u32,
    /// Seed of the generator (SplitMix64, documented in docs/model.md §20):
    /// the same seed gives the same plants on every run and platform.
    #[serde(default)]
    pub seed: u64,
    /// Standard deviations of the plant's errors against `arm`.
    #[serde(default)]
    pub perturbation: PerturbationSpec,
    /// Methods to plan and run on every plant, each at most once; the
    /// request's `method` must be among them. Omitted → the request's
    /// `method` and the default methods (`conventional`, `shaped`), so a
    /// tracking request studies all three.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub methods: Option<Vec<Method>>,
    /// Also return every plant (in `arm` format) with each method's metrics
    /// and end point, so any sample can be replayed through `POST /v1/plan`
    /// with `plant`.
    #[serde(default)]
    pub include_samples: bool,
}

fn default_samples() -> u32 {
    500
}

impl Default for RobustnessSpec {
    fn default() -> Self {
        RobustnessSpec {
            samples: default_samples(),
            seed: 0,
            perturbation: PerturbationSpec::default(),
            methods: None,
            include_samples: false,
        }
    }
}

/// Gaussian errors of a plant against the model, each parameter independent,
/// each σ bounded so that a plant stays a physical arm (docs/model.md §20,
/// "Bounds on σ").
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields, default)]
pub struct PerturbationSpec {
    /// σ of each of the 24 attachment coordinates [m] (default 0.001), at
    /// most 5 % of `arm`'s shortest link (0.0117 m on the default arm).
    #[schema(default = 0.001, minimum = 0.0)]
    pub attachment: f64,
    /// σ of each link mass, relative (0.1 = 10 %; default 0), at most 0.25.
    #[schema(default = 0.0, minimum = 0.0, maximum = 0.25)]
    pub mass: f64,
    /// σ of each link inertia, relative (default 0), at most 0.25.
    #[schema(default = 0.0, minimum = 0.0, maximum = 0.25)]
    pub inertia: f64,
    /// σ of each joint viscosity, relative (default 0), at most 0.25.
    #[schema(default = 0.0, minimum = 0.0, maximum = 0.25)]
    pub viscosity: f64,
    /// σ of each link length [m] (default 0), at most 5 % of `arm`'s
    /// shortest link; the centre of gravity keeps its fraction of the
    /// length.
    #[schema(default = 0.0, minimum = 0.0)]
    pub length: f64,
}

impl Default for PerturbationSpec {
    fn default() -> Self {
        PerturbationSpec {
            attachment: 0.001,
            mass: 0.0,
            inertia: 0.0,
            viscosity: 0.0,
            length: 0.0,
        }
    }
}

/// The answer of a study.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct RobustnessReport {
    /// Plants drawn.
    pub samples: u32,
    /// The seed used.
    pub seed: u64,
    /// One study per method asked for.
    pub methods: MethodStudies,
    /// With `include_samples`: every plant with its metrics and end points,
    /// in draw order.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub plants: Option<Vec<SampleRecord>>,
}

/// Per-method studies; a method not asked for is absent.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct MethodStudies {
    /// The conventional method.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub conventional: Option<MethodStudy>,
    /// The shaped method.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub shaped: Option<MethodStudy>,
    /// The tracking method (its command, ending on its terminal tension).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tracking: Option<MethodStudy>,
}

/// What one method's constant tension does over the random plants.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct MethodStudy {
    /// The tension planned on `arm` and run on every plant [N].
    pub tension: [f64; 6],
    /// Plants simulated: `samples` less the `failed` ones. Every statistic
    /// below is over these.
    pub simulated: u32,
    /// Fraction of the simulated plants that converged (`metrics.converged`).
    pub convergence_rate: f64,
    /// `final_error` over the simulated plants [m]; `null` if none was.
    pub final_error: Option<Percentiles>,
    /// `max_deviation` [m].
    pub max_deviation: Option<Percentiles>,
    /// `rms_path_error` [m].
    pub rms_path_error: Option<Percentiles>,
    /// `settling_time` over the plants that settled [s].
    pub settling_time: Option<Percentiles>,
    /// Plants that settled within the horizon.
    pub settled: u32,
    /// The linearised prediction on `arm`: RMS end-point drift of the rest
    /// point per mm of attachment error (`sensitivity.drift_per_mm` of the
    /// nominal plan) [m per mm].
    pub drift_per_mm: Option<f64>,
    /// The Monte Carlo counterpart: RMS over the simulated plants of the
    /// final error, divided by `perturbation.attachment` in mm [m per mm];
    /// `null` without attachment error.
    pub final_error_rms_per_mm: Option<f64>,
    /// Plants that could not be simulated (an invalid draw, a start the
    /// plant cannot reach, a simulation that failed), each with why.
    pub failed: Vec<FailedSample>,
}

/// Nearest-rank percentiles of a metric over the plants.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct Percentiles {
    /// Median.
    pub p50: f64,
    /// 90th percentile.
    pub p90: f64,
    /// 99th percentile.
    pub p99: f64,
    /// Largest value.
    pub max: f64,
}

/// A plant the study could not simulate.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct FailedSample {
    /// Index of the plant in draw order (0-based).
    pub sample: u32,
    /// The planner's error code (`out_of_range`, `simulation_failed`, …).
    pub code: String,
    /// Its message, with the field.
    pub reason: String,
}

/// One plant and what each method did on it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct SampleRecord {
    /// The plant, ready to send as a request's `plant`.
    pub plant: ArmSpec,
    /// The conventional method's metrics on it (`null` if it failed).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub conventional: Option<Metrics>,
    /// The shaped method's metrics on it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub shaped: Option<Metrics>,
    /// The tracking method's metrics on it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tracking: Option<Metrics>,
    /// Where each method's end point was at the end of the simulation.
    #[serde(default)]
    pub end_points: EndPoints,
}

/// Each method's end point at the end of the simulation on one plant [m]
/// (the last sample of `simulation.x` of the replayed plan; its distance to
/// the goal is `final_error`). Where the rest point is, not only how far: a
/// drift that always points the same way is a bias to correct, a scatter
/// is not.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct EndPoints {
    /// The conventional method's (absent if it failed or was not run).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub conventional: Option<[f64; 2]>,
    /// The shaped method's.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub shaped: Option<[f64; 2]>,
    /// The tracking method's.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tracking: Option<[f64; 2]>,
}
