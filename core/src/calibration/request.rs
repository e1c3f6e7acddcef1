//! The wire requests of calibration: validation naming the field, then the
//! numerics of [`fit`](super::fit) and [`experiment`](super::experiment).

use musculoplan_api::calibration::{
    AttachmentStd, CalibrateRequest, CalibrateResponse, ExperimentRequest, ExperimentResponse,
    FitSpec, FitStatus, Measurement as WireMeasurement, NoiseSpec, Observability, Outlier,
    Rejected, Residual, RestPose,
};
use musculoplan_api::calibration_run::CalibrationRunRequest;
use nalgebra::{Vector2, Vector6};

use super::experiment::{self, DesignOptions, Region};
use super::fit::{self, FitOptions, Measurement, Noise, Observed};
use super::plausibility::Implausible;
use super::residual::PoseNoise;
use super::{CalibrationError, MAX_CANDIDATES, MAX_COUNT, MAX_MEASUREMENTS, MIN_MEASUREMENTS};
use crate::error::{Error, ErrorCode, Num};
use crate::muscles::{Arrangement, Coordinates, coordinate_name};
use crate::planner::{
    MAX_STIFFNESS, MAX_TENSION, Model, finite, out_of_range, span, tension_bounds,
};

/// Largest prior σ accepted [m]: a wider prior is no model of the rig.
pub const MAX_PRIOR_SIGMA: f64 = 0.1;
/// Least prior σ accepted [m], 1 µm: no rig is built closer to its model,
/// and a smaller σ weighs the prior rows `I/σ_p` of the fit (and of its
/// posterior σ) towards overflow — `5e-324` made them infinite and the
/// posterior σ NaN.
pub const MIN_PRIOR_SIGMA: f64 = 1e-6;
/// Least measurement noise accepted, of joint angles [rad] and end points
/// [m] alike: 0.1 µrad / 0.1 µm, below any encoder's or tracker's
/// resolution; the whitened residuals and Jacobian scale with `1/σ`, which
/// must stay finite.
pub const MIN_NOISE: f64 = 1e-7;
/// Largest joint-angle noise accepted [rad]: beyond, the linearised
/// weighting of the residual does not hold.
pub const MAX_JOINT_NOISE: f64 = 0.1;
/// Largest end-point noise accepted [m].
pub const MAX_POINT_NOISE: f64 = 0.05;
/// The accepted range of `prior_sigma` [m].
const PRIOR_SIGMA: (f64, f64) = (MIN_PRIOR_SIGMA, MAX_PRIOR_SIGMA);
/// The joint noise a design assumes when the request gives none: 0.1° [rad].
pub const DEFAULT_JOINT_NOISE: f64 = 0.1 * std::f64::consts::PI / 180.0;

/// A finite, positive value no larger than `max`.
fn positive(field: &str, value: f64, max: f64, unit: &str) -> Result<f64, Error> {
    finite(field, &[value])?;
    if !(value > 0.0 && value <= max) {
        return Err(out_of_range(
            field,
            format!("must be in (0, {}] {unit}, got {}", Num(max), Num(value)),
        ));
    }
    Ok(value)
}

/// A finite standard deviation in `[min, max]` (`min > 0`: the fit divides
/// by it).
fn sigma(field: &str, value: f64, (min, max): (f64, f64), unit: &str) -> Result<f64, Error> {
    finite(field, &[value])?;
    if !(min..=max).contains(&value) {
        return Err(out_of_range(
            field,
            format!(
                "must be in [{}, {}] {unit}, got {}",
                Num(min),
                Num(max),
                Num(value)
            ),
        ));
    }
    Ok(value)
}

/// Checks one measurement and converts it (its joints or its point).
fn measurement(i: usize, m: &WireMeasurement) -> Result<Measurement, Error> {
    let field = format!("measurements[{i}]");
    let tension_field = format!("{field}.tension");
    finite(&tension_field, &m.tension)?;
    if let Some(j) = (0..6).find(|&j| !(0.0..=MAX_TENSION).contains(&m.tension[j])) {
        return Err(out_of_range(
            &tension_field,
            format!(
                "m{} tension must be in [0, {MAX_TENSION}] N (muscles only pull), got {}",
                j + 1,
                Num(m.tension[j])
            ),
        ));
    }
    let pose = match (m.joints, m.point) {
        (Some(theta), None) => {
            finite(&format!("{field}.joints"), &theta)?;
            Observed::Joints(Vector2::from(theta))
        }
        (None, Some(x)) => {
            finite(&format!("{field}.point"), &x)?;
            Observed::Point(Vector2::from(x))
        }
        _ => {
            return Err(Error::field(
                ErrorCode::InvalidRequest,
                field,
                "give exactly one of `joints` [rad] and `point` [m]",
            ));
        }
    };
    Ok(Measurement {
        tension: Vector6::from(m.tension),
        pose,
    })
}

/// The noise of each kind of pose the measurements use; a kind given but
/// not used is refused rather than ignored.
fn noise(spec: &NoiseSpec, measurements: &[Measurement]) -> Result<Noise, Error> {
    let uses = |joints: bool| {
        measurements
            .iter()
            .any(|m| matches!(m.pose, Observed::Joints(_)) == joints)
    };
    let kind = |name: &str, value: Option<f64>, used: bool, max: f64, unit: &str| {
        let field = format!("noise.{name}");
        match (value, used) {
            (Some(v), true) => sigma(&field, v, (MIN_NOISE, max), unit).map(Some),
            (None, false) => Ok(None),
            (None, true) => Err(Error::field(
                ErrorCode::InvalidRequest,
                field,
                format!("is required: some measurements give their {name} [{unit}]"),
            )),
            (Some(_), false) => Err(Error::field(
                ErrorCode::InvalidRequest,
                field,
                format!("no measurement gives its {name}: drop noise.{name}"),
            )),
        }
    };
    Ok(Noise {
        joints: kind("joints", spec.joints, uses(true), MAX_JOINT_NOISE, "rad")?,
        point: kind("point", spec.point, uses(false), MAX_POINT_NOISE, "m")?,
    })
}

/// A calibration error attributed to its request field.
fn calibration_error(e: CalibrationError, measurements: &[Measurement]) -> Error {
    match &e {
        CalibrationError::Pose { index, error } => {
            let kind = match measurements[*index].pose {
                Observed::Joints(_) => "joints",
                Observed::Point(_) => "point",
            };
            Error::model(format!("measurements[{index}].{kind}"), error)
        }
        CalibrationError::MissingNoise { kind, .. } => Error::field(
            ErrorCode::InvalidRequest,
            format!("noise.{kind}"),
            e.to_string(),
        ),
        CalibrationError::TooFewUsable { .. }
        | CalibrationError::TooFewDistinct { .. }
        | CalibrationError::Unobservable { .. } => {
            Error::field(ErrorCode::OutOfRange, "measurements", e.to_string())
        }
        CalibrationError::TooFewCandidates { emptied, .. } => {
            Error::field(ErrorCode::Infeasible, emptied.field(), e.to_string())
        }
        CalibrationError::Cancelled(c) => Error::cancelled(*c),
    }
}

/// Each muscle's σ of its four coordinates, named as in `muscles`.
fn attachment_std(muscles: &Arrangement, std: &Coordinates) -> Vec<AttachmentStd> {
    muscles
        .muscles
        .iter()
        .enumerate()
        .map(|(j, m)| AttachmentStd {
            name: m.name.clone(),
            origin: [std[4 * j], std[4 * j + 1]],
            insertion: [std[4 * j + 2], std[4 * j + 3]],
        })
        .collect()
}

fn pair(v: &Vector2<f64>) -> [f64; 2] {
    [v[0], v[1]]
}

fn fit_spec(fit: &FitSpec) -> Result<(), Error> {
    if fit.links {
        return Err(Error::field(
            ErrorCode::InvalidRequest,
            "fit.links",
            "fitting the link lengths is not supported: they are held at arm.links; \
             measure them directly and send them there",
        ));
    }
    if !fit.attachments {
        return Err(Error::field(
            ErrorCode::InvalidRequest,
            "fit.attachments",
            "must be true: the attachment coordinates are the only parameters a fit can adjust",
        ));
    }
    Ok(())
}

/// Most distinct readings averaged per pose of a calibration run.
pub const MAX_SAMPLES_PER_POSE: u32 = 100;
/// Longest settle time of a calibration run's pose [s].
pub const MAX_SETTLE: f64 = 120.0;

/// `POST /v1/calibrations`: what a calibration run through the bridge
/// fixes before it measures anything — its tensions (when given), its rest
/// criterion and pacing, the fit's arm, prior and settings, and the noise
/// of one reading (exactly one kind) — checked at once, so that a bad
/// request is refused before the rig moves, not after its last pose. The
/// rig's own limits are the bridge's to check.
pub fn check_run(req: &CalibrationRunRequest) -> Result<(), Error> {
    match (&req.experiment, &req.tensions) {
        (Some(_), None) => {}
        (None, Some(tensions)) => {
            let n = tensions.len();
            if !(MIN_MEASUREMENTS..=MAX_COUNT).contains(&n) {
                return Err(out_of_range(
                    "tensions",
                    format!(
                        "needs {MIN_MEASUREMENTS} to {MAX_COUNT} tensions (a fit needs at least \
                         {MIN_MEASUREMENTS} rest poses), got {n}"
                    ),
                ));
            }
            for (k, t) in tensions.iter().enumerate() {
                let field = format!("tensions[{k}]");
                finite(&field, t)?;
                if let Some(j) = (0..6).find(|&j| !(0.0..=MAX_TENSION).contains(&t[j])) {
                    return Err(out_of_range(
                        &field,
                        format!(
                            "m{} tension must be in [0, {MAX_TENSION}] N, got {}",
                            j + 1,
                            Num(t[j])
                        ),
                    ));
                }
            }
        }
        _ => {
            return Err(Error::field(
                ErrorCode::InvalidRequest,
                "tensions",
                "give exactly one of `experiment` (designed on the server) and `tensions`",
            ));
        }
    }
    positive("settle", req.settle, MAX_SETTLE, "s")?;
    if !(1..=MAX_SAMPLES_PER_POSE).contains(&req.samples_per_pose) {
        return Err(out_of_range(
            "samples_per_pose",
            format!(
                "must be in 1..={MAX_SAMPLES_PER_POSE}, got {}",
                req.samples_per_pose
            ),
        ));
    }
    positive("rest_speed", req.rest_speed, 1.0, "rad/s")?;
    for (field, value) in [("ramp", req.ramp), ("release", req.release)] {
        finite(field, &[value])?;
        if !(0.0..=60.0).contains(&value) {
            return Err(out_of_range(
                field,
                format!("must be in [0, 60] s, got {}", Num(value)),
            ));
        }
    }
    finite("rate_hz", &[req.rate_hz])?;
    if !(1.0..=1000.0).contains(&req.rate_hz) {
        return Err(out_of_range(
            "rate_hz",
            format!("must be in [1, 1000] Hz, got {}", Num(req.rate_hz)),
        ));
    }
    fit_spec(&req.fit)?;
    sigma("prior_sigma", req.prior_sigma, PRIOR_SIGMA, "m")?;
    Model::from_spec(req.arm.as_ref())?;
    design_noise(Some(&req.noise))?;
    Ok(())
}

/// `POST /v1/calibrate`: fits the attachment coordinates of `arm` to the
/// measured rest poses (docs/calibration.md). Errors name the field.
pub fn calibrate(req: &CalibrateRequest) -> Result<CalibrateResponse, Error> {
    fit_spec(&req.fit)?;
    let prior_sigma = sigma("prior_sigma", req.prior_sigma, PRIOR_SIGMA, "m")?;
    let model = Model::from_spec(req.arm.as_ref())?;
    let n = req.measurements.len();
    if !(MIN_MEASUREMENTS..=MAX_MEASUREMENTS).contains(&n) {
        return Err(out_of_range(
            "measurements",
            format!(
                "needs {MIN_MEASUREMENTS} to {MAX_MEASUREMENTS} rest poses, got {n}: 2 equations \
                 per pose determine the 20 of the 24 attachment coordinates that rest poses \
                 can determine"
            ),
        ));
    }
    let measurements = req
        .measurements
        .iter()
        .enumerate()
        .map(|(i, m)| measurement(i, m))
        .collect::<Result<Vec<_>, _>>()?;
    let options = FitOptions {
        prior_sigma,
        noise: noise(&req.noise, &measurements)?,
    };
    let fit = fit::fit(&model, &measurements, &options)
        .map_err(|e| calibration_error(e, &measurements))?;
    let fitted = Model {
        muscles: fit.muscles.clone(),
        ..model
    };
    Ok(CalibrateResponse {
        arm: fitted.to_spec(),
        std: attachment_std(&fit.muscles, &fit.std),
        observability: Observability {
            singular_values: fit.singular_values,
            unobserved: fit.unobserved.iter().map(|&i| coordinate_name(i)).collect(),
        },
        residuals: fit
            .residuals
            .iter()
            .map(|r| Residual {
                torque: pair(&r.torque),
                joints: r.pose.map(|(theta, _)| pair(&theta)),
                point: r.pose.map(|(_, x)| pair(&x)),
            })
            .collect(),
        rejected: fit
            .rejected
            .iter()
            .map(|(i, why)| Rejected {
                index: *i as u32,
                reason: why.to_string(),
            })
            .collect(),
        outliers: fit
            .outliers
            .iter()
            .map(|o| Outlier {
                index: o.index as u32,
                residual: o.residual,
                reason: o.to_string(),
            })
            .collect(),
        iterations: fit.iterations as u32,
        status: match (&fit.implausible, fit.converged) {
            (Some(Implausible::Collapsed { .. }), _) => FitStatus::Collapsed,
            (Some(Implausible::FarFromPrior { .. }), _) => FitStatus::FarFromPrior,
            (None, true) => FitStatus::Converged,
            (None, false) => FitStatus::MaxIterations,
        },
        reason: fit.implausible.as_ref().map(ToString::to_string),
    })
}

/// The one kind of noise a design assumes.
fn design_noise(spec: Option<&NoiseSpec>) -> Result<PoseNoise, Error> {
    match spec {
        None => Ok(PoseNoise::Joints(DEFAULT_JOINT_NOISE)),
        Some(NoiseSpec {
            joints: Some(s),
            point: None,
        }) => sigma("noise.joints", *s, (MIN_NOISE, MAX_JOINT_NOISE), "rad").map(PoseNoise::Joints),
        Some(NoiseSpec {
            joints: None,
            point: Some(s),
        }) => sigma("noise.point", *s, (MIN_NOISE, MAX_POINT_NOISE), "m").map(PoseNoise::Point),
        Some(_) => Err(Error::field(
            ErrorCode::InvalidRequest,
            "noise",
            "give exactly one of `joints` [rad] and `point` [m]: how the rest poses will be measured",
        )),
    }
}

/// `POST /v1/calibrate/experiment`: chooses `count` tensions whose rest
/// poses on `arm` determine the arrangement best. Errors name the field.
pub fn design_experiment(req: &ExperimentRequest) -> Result<ExperimentResponse, Error> {
    let count = req.count as usize;
    if !(MIN_MEASUREMENTS..=MAX_COUNT).contains(&count) {
        return Err(out_of_range(
            "count",
            format!(
                "must be in {MIN_MEASUREMENTS}..={MAX_COUNT} (a fit needs at least \
                 {MIN_MEASUREMENTS} rest poses), got {count}"
            ),
        ));
    }
    let candidates = req.candidates as usize;
    if !(count..=MAX_CANDIDATES).contains(&candidates) {
        return Err(out_of_range(
            "candidates",
            format!(
                "must be in count..={MAX_CANDIDATES} = {count}..={MAX_CANDIDATES}, got {candidates}"
            ),
        ));
    }
    let (lower, upper) = tension_bounds(&req.v_min, &req.v_max)?;
    let region = match &req.region {
        Some(r) => {
            finite("region.x", &r.x)?;
            finite("region.y", &r.y)?;
            span("region.x", &r.x)?;
            span("region.y", &r.y)?;
            Region { x: r.x, y: r.y }
        }
        None => Region::PAPER,
    };
    finite("min_stiffness", &[req.min_stiffness])?;
    if !(0.0..=MAX_STIFFNESS).contains(&req.min_stiffness) {
        return Err(out_of_range(
            "min_stiffness",
            format!(
                "must be in [0, {MAX_STIFFNESS}] N m/rad, got {}",
                Num(req.min_stiffness)
            ),
        ));
    }
    let options = DesignOptions {
        count,
        candidates,
        lower: Vector6::from(lower),
        upper: Vector6::from(upper),
        region,
        seed: req.seed,
        min_stiffness: req.min_stiffness,
        noise: design_noise(req.noise.as_ref())?,
        prior_sigma: sigma("prior_sigma", req.prior_sigma, PRIOR_SIGMA, "m")?,
    };
    let model = Model::from_spec(req.arm.as_ref())?;
    let design = experiment::design(&model, &options).map_err(|e| calibration_error(e, &[]))?;
    Ok(ExperimentResponse {
        tensions: design
            .chosen
            .iter()
            .map(|c| std::array::from_fn(|j| c.tension[j]))
            .collect(),
        rest_poses: design
            .chosen
            .iter()
            .map(|c| RestPose {
                joints: pair(&c.theta),
                point: pair(&c.point),
            })
            .collect(),
        predicted_std: attachment_std(&model.muscles, &design.predicted_std),
        candidates: design.candidates as u32,
    })
}
