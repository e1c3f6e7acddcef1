//! Validation of a plan request: every check names the request field it
//! refuses (docs/model.md §11), and a valid request becomes its [`Setup`]:
//! the model, the plant, the start and goal poses, the goal's null space
//! (Eq. 5), the desired path and the tension bounds.
//!
//! The field checks ([`finite`], [`out_of_range`], [`tension_bounds`],
//! [`span`]) are shared with the calibration requests.

use musculoplan_api::{
    ArmSpec, Bound, GridSpec, Method, PlanRequest, SensitivityBound, Terminal, TerminalMethod,
};
use nalgebra::{Vector2, Vector6};

use super::model::{Model, muscle_error};
use super::{leverage, tracking};
use crate::arm::ElbowBranch;
use crate::error::{Error, ErrorCode, Num};
use crate::internal_force::NullSpace;
use crate::potential::{MAX_GRID_CELLS, linspace};
use crate::trajectory::DesiredPath;

/// Largest `samples` (`n` of Eq. 23) a request may ask for.
pub const MAX_SAMPLES: u32 = 1000;
/// Shortest arrival time `T` \[s\] (the documented minimum): the computed
/// torques of Eq. (26) grow as 1/T², and below this they leave the range
/// where Eq. (17) can be evaluated (at T ≈ 1e-104 s they overflow).
pub const MIN_ARRIVAL_TIME: f64 = 1e-3;
/// Longest arrival time `T` \[s\].
pub const MAX_ARRIVAL_TIME: f64 = 60.0;
/// Largest `max_sensitivity.absolute` [m per mm]: a metre of drift per mm
/// of error bounds nothing, so a larger value is a unit mistake.
pub const MAX_SENSITIVITY_ABSOLUTE: f64 = 1.0;
/// Largest `max_sensitivity.relative` (times the conventional tension's).
pub const MAX_SENSITIVITY_RELATIVE: f64 = 1000.0;
/// Largest tension bound accepted \[N\]: far above any wire rig, it only
/// catches unit mistakes and keeps the optimiser well scaled.
pub const MAX_TENSION: f64 = 1e6;

/// Largest `min_stiffness` accepted [N m/rad].
pub const MAX_STIFFNESS: f64 = 1000.0;

/// `values` of the request field `field` all finite, or a
/// [`ErrorCode::NotFinite`] naming it.
pub(crate) fn finite(field: &str, values: &[f64]) -> Result<(), Error> {
    if values.iter().all(|v| v.is_finite()) {
        Ok(())
    } else {
        Err(Error::field(
            ErrorCode::NotFinite,
            field,
            "must be finite numbers",
        ))
    }
}

/// An [`ErrorCode::OutOfRange`] naming the request field `field`.
pub(crate) fn out_of_range(field: &str, message: String) -> Error {
    Error::field(ErrorCode::OutOfRange, field, message)
}

/// The per-muscle tension bounds `(v_min, v_max)` of a request (§11):
/// finite, `0 < v_max ≤ MAX_TENSION`, `0 ≤ v_min ≤ v_max`; errors name
/// `v_min` or `v_max`.
pub(crate) fn tension_bounds(v_min: &Bound, v_max: &Bound) -> Result<([f64; 6], [f64; 6]), Error> {
    let upper = v_max.per_muscle();
    let lower = v_min.per_muscle();
    finite("v_max", &upper)?;
    finite("v_min", &lower)?;
    for j in 0..6 {
        if !(upper[j] > 0.0 && upper[j] <= MAX_TENSION) {
            return Err(out_of_range(
                "v_max",
                format!(
                    "m{} bound must be in (0, {MAX_TENSION}] N, got {}",
                    j + 1,
                    Num(upper[j])
                ),
            ));
        }
        if lower[j] < 0.0 {
            return Err(out_of_range(
                "v_min",
                format!(
                    "m{} bound must be ≥ 0 N (muscles only pull), got {}",
                    j + 1,
                    Num(lower[j])
                ),
            ));
        }
        if lower[j] > upper[j] {
            return Err(out_of_range(
                "v_min",
                format!(
                    "m{}: v_min = {} N exceeds v_max = {} N",
                    j + 1,
                    Num(lower[j]),
                    Num(upper[j])
                ),
            ));
        }
    }
    Ok((lower, upper))
}

/// A request after validation, with its model and the goal's null space.
pub(super) struct Setup {
    pub(super) model: Model,
    /// The arm the simulation runs on and its start pose: `plant`, or the
    /// model itself (docs/model.md §19).
    pub(super) plant: Option<(Model, Vector2<f64>)>,
    pub(super) theta0: Vector2<f64>,
    pub(super) theta_d: Vector2<f64>,
    pub(super) null_space: NullSpace,
    pub(super) path: DesiredPath,
    pub(super) lower: Vector6<f64>,
    pub(super) upper: Vector6<f64>,
}

/// Checks the request and builds the model; every failure names its field.
pub(super) fn setup(req: &PlanRequest) -> Result<Setup, Error> {
    if req.robustness.is_some() {
        return Err(Error::field(
            ErrorCode::InvalidRequest,
            "robustness",
            "is read by POST /v1/robustness (musculoplan robustness), not by a plan",
        ));
    }
    finite("start", &req.start)?;
    finite("goal", &req.goal)?;
    if !(req.arrival_time.is_finite()) {
        return Err(Error::field(
            ErrorCode::NotFinite,
            "arrival_time",
            "must be a finite number",
        ));
    }
    if !(MIN_ARRIVAL_TIME..=MAX_ARRIVAL_TIME).contains(&req.arrival_time) {
        return Err(out_of_range(
            "arrival_time",
            format!(
                "must be in [{MIN_ARRIVAL_TIME}, {MAX_ARRIVAL_TIME}] s, got {}",
                Num(req.arrival_time)
            ),
        ));
    }
    if !(1..=MAX_SAMPLES).contains(&req.samples) {
        return Err(out_of_range(
            "samples",
            format!("must be in 1..={MAX_SAMPLES}, got {}", req.samples),
        ));
    }
    let (lower, upper) = tension_bounds(&req.v_min, &req.v_max)?;
    if let Some(k) = &req.k_e {
        finite("k_e", k)?;
        if req.method != Method::Conventional {
            // Never ignore a field the user typed: the other methods
            // compute k_e, so a given one would silently not be used.
            return Err(Error::field(
                ErrorCode::InvalidRequest,
                "k_e",
                "is used only by \"method\": \"conventional\"; the shaped and tracking methods \
                 compute k_e themselves (drop k_e, or ask for the conventional method; a \
                 tracking plan takes its end tension as `terminal`)",
            ));
        }
    }
    tracking::check_fields(req)?;
    if let Some(k) = req.min_stiffness {
        finite("min_stiffness", &[k])?;
        if !(0.0..=MAX_STIFFNESS).contains(&k) {
            return Err(out_of_range(
                "min_stiffness",
                format!(
                    "must be in [0, {MAX_STIFFNESS}] N m/rad (or null), got {}",
                    Num(k)
                ),
            ));
        }
    }
    if let Some(bound) = &req.max_sensitivity {
        check_sensitivity_bound(optimised(req), bound)?;
        if !req.min_stiffness.is_some_and(|k| k > 0.0) {
            return Err(Error::field(
                ErrorCode::InvalidRequest,
                "max_sensitivity",
                "needs min_stiffness > 0: the certified drift ‖diag(g) v‖ / λ_min(K(v)) is \
                 homogeneous in v, and without a stiffness floor the bound would admit \
                 tensions too slack to hold the goal at all",
            ));
        }
    }
    let model = Model::from_spec(req.arm.as_ref())?;
    let (arm, muscles) = (&model.arm, &model.muscles);
    let start = Vector2::from(req.start);
    let goal = Vector2::from(req.goal);
    let theta0 = arm
        .inverse(&start, model.branch)
        .map_err(|e| Error::model("start", &e))?;
    let theta_d = arm
        .inverse(&goal, model.branch)
        .map_err(|e| Error::model("goal", &e))?;
    muscles
        .check_pose(arm, &theta0)
        .map_err(|e| muscle_error("arm", "start", &e))?;
    muscles
        .check_pose(arm, &theta_d)
        .map_err(|e| muscle_error("arm", "goal", &e))?;
    leverage::check(&model, &theta_d, &upper, "arm", "the goal")?;
    let null_space = NullSpace::at(&muscles.moment_arms(arm, &theta_d), &theta_d)
        .map_err(|e| Error::model("goal", &e))?;
    let plant = req
        .plant
        .as_ref()
        .map(|spec| plant_setup(spec, model.branch, &start, &goal, &upper))
        .transpose()?;
    Ok(Setup {
        plant,
        path: DesiredPath {
            start,
            goal,
            arrival_time: req.arrival_time,
            shape: req.path,
        },
        model,
        theta0,
        theta_d,
        null_space,
        lower: Vector6::from(lower),
        upper: Vector6::from(upper),
    })
}

/// Whether the request's (terminal) tension is the shaped optimum: the
/// shaped method, or tracking ending on it.
pub(super) fn optimised(req: &PlanRequest) -> bool {
    match req.method {
        Method::Shaped => true,
        Method::Conventional => false,
        Method::Tracking => tracking::terminal(req) == Terminal::Method(TerminalMethod::Shaped),
    }
}

/// `max_sensitivity`: an optimised tension only (a conventional `k_e` is
/// not optimised, so the bound would silently not apply), finite, positive
/// and below its cap.
fn check_sensitivity_bound(optimised: bool, bound: &SensitivityBound) -> Result<(), Error> {
    if !optimised {
        return Err(Error::field(
            ErrorCode::InvalidRequest,
            "max_sensitivity",
            "bounds the optimised tension of \"method\": \"shaped\" (or of tracking ending \
             on it); the conventional method uses k_e as given (drop max_sensitivity, or ask \
             for the shaped method)",
        ));
    }
    let (field, value, cap, unit) = match *bound {
        SensitivityBound::Absolute(x) => (
            "max_sensitivity.absolute",
            x,
            MAX_SENSITIVITY_ABSOLUTE,
            " m per mm",
        ),
        SensitivityBound::Relative(x) => (
            "max_sensitivity.relative",
            x,
            MAX_SENSITIVITY_RELATIVE,
            " (times the conventional tension's certified drift)",
        ),
    };
    finite(field, &[value])?;
    if !(value > 0.0 && value <= cap) {
        return Err(out_of_range(
            field,
            format!("must be in (0, {cap}]{unit}, got {}", Num(value)),
        ));
    }
    Ok(())
}

/// The plant of a request and its start pose: the plant's inverse
/// kinematics of `start` on the planning model's elbow branch. Its muscles
/// must hold their joints ([`leverage`]) at the goal, or at the start
/// where the plant cannot reach the goal.
fn plant_setup(
    spec: &ArmSpec,
    branch: ElbowBranch,
    start: &Vector2<f64>,
    goal: &Vector2<f64>,
    upper: &[f64; 6],
) -> Result<(Model, Vector2<f64>), Error> {
    let mut plant = Model::from_spec_at(Some(spec), "plant")?;
    if spec.elbow.is_some() && plant.branch != branch {
        // Never ignore a field the user typed: the simulation starts on the
        // plan's branch, so a different one would silently not be used.
        return Err(Error::field(
            ErrorCode::InvalidRequest,
            "plant.elbow",
            "must equal arm.elbow: the plant runs the plan from the same elbow branch (drop plant.elbow)",
        ));
    }
    plant.branch = branch;
    let theta0 = plant.arm.inverse(start, branch).map_err(|e| {
        Error::model("plant", &e).with_context("the start cannot be reached on the plant")
    })?;
    plant
        .muscles
        .check_pose(&plant.arm, &theta0)
        .map_err(|e| muscle_error("plant", "plant", &e).with_context("at the start"))?;
    match plant.arm.inverse(goal, branch) {
        Ok(theta_d) => leverage::check(&plant, &theta_d, upper, "plant", "the goal")?,
        Err(_) => leverage::check(&plant, &theta0, upper, "plant", "the start")?,
    }
    Ok((plant, theta0))
}

/// A task-space interval `[min, max]` of finite bounds: `min < max`, at
/// most 100 m long.
pub(crate) fn span(field: &str, r: &[f64; 2]) -> Result<(), Error> {
    if r[0] >= r[1] || (r[1] - r[0]) > 100.0 {
        return Err(out_of_range(
            field,
            format!("must be [min, max] with min < max (span ≤ 100 m), got {r:?}"),
        ));
    }
    Ok(())
}

/// Validates a potential grid spec.
pub(super) fn grid_axes(spec: &GridSpec) -> Result<(Vec<f64>, Vec<f64>), Error> {
    finite("potential.x", &spec.x)?;
    finite("potential.y", &spec.y)?;
    span("potential.x", &spec.x)?;
    span("potential.y", &spec.y)?;
    let [nx, ny] = spec.resolution;
    let cells = nx as u64 * ny as u64;
    if nx < 2 || ny < 2 || cells > MAX_GRID_CELLS as u64 {
        return Err(out_of_range(
            "potential.resolution",
            format!(
                "needs ≥ 2 points per axis and at most {MAX_GRID_CELLS} cells, got {nx}×{ny} = {cells}"
            ),
        ));
    }
    Ok((
        linspace(spec.x[0], spec.x[1], nx as usize),
        linspace(spec.y[0], spec.y[1], ny as usize),
    ))
}
