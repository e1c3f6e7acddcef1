//! Wire types of `POST /v1/calibrations`: a calibration experiment run on a
//! connected rig through the motor bridge (each tension held until the rig
//! reports rest, its pose averaged, released), then fitted like
//! `POST /v1/calibrate`; docs/calibration.md.

use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

use crate::ArmSpec;
use crate::calibration::{CalibrateResponse, ExperimentRequest, FitSpec, NoiseSpec};

/// A calibration to run on a rig: the tensions to apply (given, or
/// designed on the server from `experiment`), how to decide the rig is at
/// rest, and the fit's prior and noise.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
#[schema(example = json!({"rig": "rig-1", "experiment": {"count": 24, "v_min": 10, "v_max": 300, "seed": 1},
    "noise": {"joints": 0.0017}, "settle": 10, "samples_per_pose": 5}))]
pub struct CalibrationRunRequest {
    /// Rig id (its controller PC must be connected and report its pose).
    pub rig: String,
    /// The nominal arm: the prior of the fit, and the arm `experiment`
    /// designs on when it has no `arm` of its own; omitted → the default arm.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub arm: Option<ArmSpec>,
    /// Design the tensions on the server (as `POST /v1/calibrate/experiment`
    /// would); exactly one of `experiment` and `tensions`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub experiment: Option<ExperimentRequest>,
    /// The tensions to apply, in order, m1..m6 [N], 10 to 200 of them,
    /// each within the rig's limits.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tensions: Option<Vec<[f64; 6]>>,
    /// Longest hold of one tension before its pose is taken anyway [s]; a
    /// pose taken before the rig came to rest is reported and left out of
    /// the fit.
    #[serde(default = "default_settle")]
    #[schema(default = 10.0, exclusive_minimum = 0.0, maximum = 120.0)]
    pub settle: f64,
    /// Distinct readings of the rig's pose averaged per rest pose, once it
    /// is at rest.
    #[serde(default = "default_samples")]
    #[schema(default = 5, minimum = 1, maximum = 100)]
    pub samples_per_pose: u32,
    /// Joint speed below which the rig counts as at rest [rad/s]; three
    /// readings in a row below it start the sampling.
    #[serde(default = "default_rest_speed")]
    #[schema(default = 0.005, exclusive_minimum = 0.0, maximum = 1.0)]
    pub rest_speed: f64,
    /// Noise of one reading of the rig's pose: exactly one of `joints`
    /// [rad] (the fit uses the reported joints) and `point` [m] (the
    /// reported end point); the fit divides it by √`samples_per_pose`.
    #[serde(default = "default_noise")]
    pub noise: NoiseSpec,
    /// σ of the prior on every attachment coordinate [m], in [1e-6, 0.1].
    #[serde(default = "default_prior_sigma")]
    #[schema(default = 0.002, minimum = 1e-6, maximum = 0.1)]
    pub prior_sigma: f64,
    /// What to fit.
    #[serde(default)]
    pub fit: FitSpec,
    /// Ramp to each tension [s].
    #[serde(default = "default_ramp")]
    #[schema(default = 0.3, minimum = 0.0, maximum = 60.0)]
    pub ramp: f64,
    /// Release after each pose [s]: the release scales the tension
    /// towards the safe set-point.
    #[serde(default = "default_release")]
    #[schema(default = 0.3, minimum = 0.0, maximum = 60.0)]
    pub release: f64,
    /// Set-point rate of each pose's execution [Hz].
    #[serde(default = "default_rate")]
    #[schema(default = 100.0, minimum = 1.0, maximum = 1000.0)]
    pub rate_hz: f64,
}

fn default_settle() -> f64 {
    10.0
}
fn default_samples() -> u32 {
    5
}
fn default_rest_speed() -> f64 {
    5e-3
}
fn default_noise() -> NoiseSpec {
    NoiseSpec {
        joints: Some(0.1 * std::f64::consts::PI / 180.0),
        point: None,
    }
}
fn default_prior_sigma() -> f64 {
    0.002
}
fn default_ramp() -> f64 {
    0.3
}
fn default_release() -> f64 {
    0.3
}
fn default_rate() -> f64 {
    100.0
}

impl CalibrationRunRequest {
    /// A run of `tensions` on `rig` with every default.
    pub fn with_tensions(rig: impl Into<String>, tensions: Vec<[f64; 6]>) -> Self {
        CalibrationRunRequest {
            rig: rig.into(),
            arm: None,
            experiment: None,
            tensions: Some(tensions),
            settle: default_settle(),
            samples_per_pose: default_samples(),
            rest_speed: default_rest_speed(),
            noise: default_noise(),
            prior_sigma: default_prior_sigma(),
            fit: FitSpec::default(),
            ramp: default_ramp(),
            release: default_release(),
            rate_hz: default_rate(),
        }
    }
}

/// Where a calibration run is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum CalibrationState {
    /// Accepted, not yet holding its first tension.
    Pending,
    /// Applying the tensions and measuring the rest poses.
    Measuring,
    /// Every pose measured; the fit runs.
    Fitting,
    /// Fitted: `result` holds the fitted arm.
    Completed,
    /// Stopped on request (the current pose released smoothly); no fit.
    Stopped,
    /// Ended by the rig or the server (e-stop, disconnection, shutdown, a
    /// pose's execution aborted); no fit.
    Aborted,
    /// Measured, but the fit refused the measurements (`reason` says why).
    Failed,
}

impl CalibrationState {
    /// Whether the run has ended.
    pub fn is_terminal(self) -> bool {
        !matches!(
            self,
            CalibrationState::Pending | CalibrationState::Measuring | CalibrationState::Fitting
        )
    }

    /// The wire name.
    pub fn as_str(self) -> &'static str {
        match self {
            CalibrationState::Pending => "pending",
            CalibrationState::Measuring => "measuring",
            CalibrationState::Fitting => "fitting",
            CalibrationState::Completed => "completed",
            CalibrationState::Stopped => "stopped",
            CalibrationState::Aborted => "aborted",
            CalibrationState::Failed => "failed",
        }
    }
}

/// One pose as the rig reported it under one tension.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct MeasuredPose {
    /// The tension applied [N].
    pub tension: [f64; 6],
    /// The execution that held it (its frames are in the journal).
    pub execution: u64,
    /// Mean of the readings' joint angles [rad].
    pub joints: [f64; 2],
    /// Mean of the readings' end points [m].
    pub point: [f64; 2],
    /// Readings averaged.
    pub samples: u32,
    /// Whether the rig was at rest; a pose taken when `settle` ran out is
    /// not, and is left out of the fit.
    pub at_rest: bool,
    /// Time from reaching the tension to the first averaged reading [s].
    pub settle_time: f64,
}

/// A calibration run: its progress, the poses measured so far, and the
/// fit once completed.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct CalibrationRunStatus {
    /// Calibration id.
    pub id: u64,
    /// Rig id.
    pub rig: String,
    /// Where it is.
    pub state: CalibrationState,
    /// Why it ended, when it did not complete.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reason: Option<String>,
    /// Created [s since the Unix epoch].
    pub created: f64,
    /// Ended [s since the Unix epoch].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ended: Option<f64>,
    /// The tensions to apply, in order.
    pub tensions: Vec<[f64; 6]>,
    /// The execution holding the current pose.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub execution: Option<u64>,
    /// The poses measured so far, in the order of `tensions`.
    pub poses: Vec<MeasuredPose>,
    /// The fit of the poses at rest (`POST /v1/calibrate`'s answer), once
    /// completed.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub result: Option<CalibrateResponse>,
}

/// `GET /v1/calibrations`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct CalibrationList {
    /// Newest first.
    pub calibrations: Vec<CalibrationRunStatus>,
}
