//! Wire types of `POST /v1/calibrate` (fit the muscle arrangement to
//! measured rest poses) and `POST /v1/calibrate/experiment` (choose the
//! tensions to measure them with); docs/calibration.md, docs/model.md §23.

use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

use crate::{ArmSpec, Bound};

/// A calibration: measured rest poses of the rig under known constant
/// tensions, fitted for the 24 attachment coordinates of `arm.muscles`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct CalibrateRequest {
    /// The nominal arm (the model before calibration): links (held fixed),
    /// muscles (the prior mean of the fit and where it starts) and elbow
    /// branch (for converting measured points to joints); omitted → the
    /// default arm.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub arm: Option<ArmSpec>,
    /// Standard deviation of the prior on every attachment coordinate
    /// about its nominal value [m], in [1e-6, 0.1]: how well the rig was
    /// built to its model.
    #[serde(default = "default_prior_sigma")]
    #[schema(default = 0.002, minimum = 1e-6, maximum = 0.1)]
    pub prior_sigma: f64,
    /// The rest poses, 10 to 1,000: each a tension and the pose it came to
    /// rest at, measured once.
    pub measurements: Vec<Measurement>,
    /// Standard deviation of the measurement noise, one value per kind of
    /// pose the measurements give (and only for those).
    pub noise: NoiseSpec,
    /// What to fit.
    #[serde(default)]
    pub fit: FitSpec,
}

fn default_prior_sigma() -> f64 {
    0.002
}

/// One rest pose: the constant tension applied and the pose measured at
/// rest, as joint angles or as the end point (exactly one of the two).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct Measurement {
    /// The tension applied, m1..m6 [N], each in [0, 1e6].
    #[schema(min_items = 6, max_items = 6)]
    pub tension: [f64; 6],
    /// Measured joint angles `[θ1, θ2]` [rad].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schema(min_items = 2, max_items = 2)]
    pub joints: Option<[f64; 2]>,
    /// Measured end point `[x, y]` [m], converted to joints by the inverse
    /// kinematics of `arm` on its elbow branch.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schema(min_items = 2, max_items = 2)]
    pub point: Option<[f64; 2]>,
}

/// Measurement noise: independent Gaussian errors of each measured joint
/// angle or end-point coordinate.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct NoiseSpec {
    /// σ of each measured joint angle [rad], in [1e-7, 0.1].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schema(minimum = 1e-7, maximum = 0.1)]
    pub joints: Option<f64>,
    /// σ of each measured end-point coordinate [m], in [1e-7, 0.05].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schema(minimum = 1e-7, maximum = 0.05)]
    pub point: Option<f64>,
}

/// Which parameters to fit.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields, default)]
pub struct FitSpec {
    /// The 24 attachment coordinates (must be `true`).
    #[schema(default = true)]
    pub attachments: bool,
    /// The link lengths: not supported (they are held at `arm.links`;
    /// `true` is refused).
    #[schema(default = false)]
    pub links: bool,
}

impl Default for FitSpec {
    fn default() -> Self {
        FitSpec {
            attachments: true,
            links: false,
        }
    }
}

/// The fitted arrangement and how well the measurements determine it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct CalibrateResponse {
    /// The fitted arm: the request's links and elbow with the fitted
    /// muscles, ready to send as a plan's `arm`.
    pub arm: ArmSpec,
    /// Posterior standard deviation of each attachment coordinate [m], from
    /// the Gauss–Newton information of the measurements and the prior.
    pub std: Vec<AttachmentStd>,
    /// What the measurements determine, apart from the prior.
    pub observability: Observability,
    /// One per measurement, in request order (rejected ones included).
    pub residuals: Vec<Residual>,
    /// Measurements left out of the fit because their pose is not a stable
    /// rest pose of the fitted model, by index.
    pub rejected: Vec<Rejected>,
    /// Measurements left out of the fit because their residual is beyond
    /// what the noise explains (found by a robust fit; the answer is the
    /// fit of the others), by index; absent (in a stored result) means none.
    #[serde(default)]
    pub outliers: Vec<Outlier>,
    /// Levenberg–Marquardt iterations, over every pass of the robust fit
    /// and of the final one.
    pub iterations: u32,
    /// `converged`; `max_iterations` when the fit or its reweighting did not
    /// settle; `collapsed` or `far_from_prior` when it settled on an arm not
    /// to be trusted (`reason` says why).
    pub status: FitStatus,
    /// Why `status` is `collapsed` or `far_from_prior`; absent otherwise.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reason: Option<String>,
}

/// Standard deviations of one muscle's attachment coordinates.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct AttachmentStd {
    /// The muscle's name in `arm.muscles`.
    pub name: String,
    /// σ of the origin's `[along, perpendicular]` coordinates [m].
    pub origin: [f64; 2],
    /// σ of the insertion's `[along, perpendicular]` coordinates [m].
    pub insertion: [f64; 2],
}

/// Observability of the attachment coordinates by the measurements alone.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct Observability {
    /// Singular values of the noise-whitened Jacobian of the measurements
    /// without the prior, descending (24; dimensionless per metre, [1/m]).
    pub singular_values: Vec<f64>,
    /// Coordinates the measurements leave effectively undetermined
    /// (posterior σ > 0.9 × `prior_sigma`), named `m3.origin.x` (muscle
    /// m1..m6 in `arm.muscles` order, `x` = along, `y` = perpendicular).
    pub unobserved: Vec<String>,
}

/// How one measurement fits the fitted model.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct Residual {
    /// `W(θ_m) v_m` on the fitted model at the measured pose [N m]: zero for
    /// a perfect fit (Eq. 12).
    pub torque: [f64; 2],
    /// Predicted rest pose on the fitted model minus the measured one
    /// [rad]; `null` when the fitted model has no stable rest point there.
    pub joints: Option<[f64; 2]>,
    /// The same as end points [m].
    pub point: Option<[f64; 2]>,
}

/// A measurement the fit left out.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct Rejected {
    /// Index in `measurements` (0-based).
    pub index: u32,
    /// Why its pose is not a stable rest pose of the fitted model.
    pub reason: String,
}

/// A measurement the fit left out as an outlier.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct Outlier {
    /// Index in `measurements` (0-based).
    pub index: u32,
    /// Its noise-whitened residual on the fitted model, `‖K⁻¹ W v‖ / σ`
    /// (about the rest-pose error in σ of the declared noise).
    pub residual: f64,
    /// Why it is an outlier: the residual and the threshold it exceeds.
    pub reason: String,
}

/// How a fit ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum FitStatus {
    /// The step fell below tolerance and the reweighting settled.
    Converged,
    /// An iteration limit was reached first.
    MaxIterations,
    /// The fitted arm has (almost) no stiffness at a rest pose it was
    /// fitted to: its moment arms collapsed (insertions on their joints).
    Collapsed,
    /// The fit moved an attachment point by more than 5 prior σ.
    FarFromPrior,
}

/// An experiment design: which tensions to apply so that their rest poses
/// determine the arrangement best.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
#[schema(example = json!({"count": 24, "v_min": 10.0, "v_max": 300.0, "seed": 1}))]
pub struct ExperimentRequest {
    /// The nominal arm the rest poses are predicted on; omitted → the
    /// default arm.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub arm: Option<ArmSpec>,
    /// Tensions to choose, 10 to 200.
    #[schema(minimum = 10, maximum = 200)]
    pub count: u32,
    /// Lower bound on every tension [N]: one number or six.
    pub v_min: Bound,
    /// Upper bound on every tension [N]: one number or six.
    pub v_max: Bound,
    /// Task-space box the rest poses must lie in; omitted → the paper's
    /// workspace, x in [−0.35, 0.2], y in [0.15, 0.45].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub region: Option<RegionSpec>,
    /// Seed of the candidate generator (SplitMix64, docs/model.md §20).
    #[serde(default)]
    pub seed: u64,
    /// Random candidates to choose from, `count` to 20,000.
    #[serde(default = "default_candidates")]
    #[schema(default = 2000, maximum = 20000)]
    pub candidates: u32,
    /// The noise the poses will be measured with: exactly one of `joints`
    /// and `point`; omitted → `{"joints": 0.0017453292519943296}` (0.1°).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub noise: Option<NoiseSpec>,
    /// σ of the prior on every attachment coordinate [m], in [1e-6, 0.1].
    #[serde(default = "default_prior_sigma")]
    #[schema(default = 0.002, minimum = 1e-6, maximum = 0.1)]
    pub prior_sigma: f64,
    /// Least stiffness of every rest pose, `λ_min(K)` [N m/rad], so that it
    /// stays a stable rest pose on a rig that differs from the model.
    #[serde(default = "default_min_stiffness")]
    #[schema(default = 0.5, minimum = 0.0, maximum = 1000.0)]
    pub min_stiffness: f64,
}

fn default_candidates() -> u32 {
    2000
}

/// The default `min_stiffness` of an experiment design [N m/rad].
pub const DEFAULT_MIN_STIFFNESS: f64 = 0.5;

fn default_min_stiffness() -> f64 {
    DEFAULT_MIN_STIFFNESS
}

/// A task-space box.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct RegionSpec {
    /// `[x_min, x_max]` [m].
    #[schema(min_items = 2, max_items = 2)]
    pub x: [f64; 2],
    /// `[y_min, y_max]` [m].
    #[schema(min_items = 2, max_items = 2)]
    pub y: [f64; 2],
}

/// The chosen tensions, most informative first.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct ExperimentResponse {
    /// The tensions to apply, m1..m6 [N], in the order chosen (each adds the
    /// most information to those before it).
    pub tensions: Vec<[f64; 6]>,
    /// Where each comes to rest on the nominal arm.
    pub rest_poses: Vec<RestPose>,
    /// Posterior σ of each attachment coordinate a fit of these rest poses
    /// would have [m], at the request's noise and prior.
    pub predicted_std: Vec<AttachmentStd>,
    /// Valid candidates (reachable, stable, within the bounds) the tensions
    /// were chosen from.
    pub candidates: u32,
}

/// A rest pose.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct RestPose {
    /// `[θ1, θ2]` [rad].
    pub joints: [f64; 2],
    /// End point `[x, y]` [m].
    pub point: [f64; 2],
}
