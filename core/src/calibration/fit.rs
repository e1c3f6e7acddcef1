//! The fit: the 24 attachment coordinates that make the measured rest
//! poses rest poses of the model (Eq. 12), by Levenberg–Marquardt on the
//! whitened torque balances of [`residual`](super::residual) with the prior
//! `N(p_nominal, σ_p² I)` as 24 regularisation rows (docs/calibration.md).
//!
//! The whitening depends on the model (`K(θ_m)`), so the fit runs in
//! passes: each pass screens the measurements on its reference model (the
//! nominal one first, then the previous pass's fit), whitens the usable ones
//! there and runs Levenberg–Marquardt with those weights held fixed, so the
//! Jacobian is exact. A pose is usable when it is a stable rest pose of the
//! reference: `K(θ_m)` positive definite and, from the first fit on (the
//! nominal model's rest points may be centimetres from the rig's), Newton's
//! method from `θ_m` reaching a stable rest point. The passes stop when the refreshed weights no longer
//! move the fit (by 1 % of its posterior σ) and the screening of the fit
//! keeps the same measurements: the answer is then the weighted least
//! squares fit with weights evaluated at the answer, and every measurement
//! it rests on is a stable rest pose of it.
//!
//! Least squares does not survive one outlying pose: moving every insertion
//! onto its joint meets every torque balance and costs only the prior's
//! penalty. The passes are therefore run twice (docs/calibration.md §4.2):
//! first with Cauchy's loss ([`robust`](super::robust)), to find the poses
//! whose residual the noise cannot explain, then as least squares on the
//! others from the prior, so the answer is exactly the fit of the poses the
//! outliers are not; [`plausibility`] then flags an
//! answer far from the prior or without stiffness at its own rest poses.

use nalgebra::{DMatrix, DVector, Vector2, Vector6};

use super::information::{
    determined_directions, distinct_poses, posterior_std, singular_values, stack, unobserved,
};
use super::plausibility::{self, Implausible};
use super::residual::{Balance, PoseNoise};
use super::robust::{Outlier, cauchy_weight, outlying};
use super::symmetry::{nearest_on_orbits, turns};
use super::{CalibrationError, MIN_MEASUREMENTS};
use crate::arm::{Arm, Pose};
use crate::cancel::{Cancelled, checkpoint};
use crate::equilibrium::{self, RestPointError, least_eigenvalue, rest_point};
use crate::error::{ModelError, Num};
use crate::muscles::{ATTACHMENT_COORDINATES, Arrangement, Coordinates};
use crate::planner::Model;

/// Most Levenberg–Marquardt iterations of one pass.
pub const MAX_ITERATIONS: usize = 100;

/// Most reweighting passes of the least-squares fit.
pub const MAX_PASSES: usize = 5;

/// Most reweighting passes of the robust fit that finds the outliers: from
/// the prior every pose starts as far out as an outlier (the nominal model
/// is centimetres off the rig), and the Cauchy weights let the poses back in
/// over a few more passes than least squares needs.
pub const MAX_ROBUST_PASSES: usize = 30;

/// Most rounds of least-squares fit and outlier screening on it.
pub const MAX_OUTLIER_ROUNDS: usize = 3;

/// A pass has converged when its step is below this fraction of the prior σ
/// in every coordinate (0.2 pm at the default 2 mm): far below any rig's
/// tolerance, far above the round-off of coordinates of ~0.1 m.
pub const STEP_TOLERANCE: f64 = 1e-10;

/// The reweighting has settled when a pass moves no coordinate by more than
/// this fraction of its posterior σ.
pub const REWEIGHT_TOLERANCE: f64 = 0.01;

/// How a rest pose was measured.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Observed {
    /// Joint angles `θ` \[rad\].
    Joints(Vector2<f64>),
    /// End point `x` \[m\], converted to joints by the model's inverse
    /// kinematics on its elbow branch (link lengths as in the model).
    Point(Vector2<f64>),
}

/// One rest pose: the tension applied and the pose measured at rest.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Measurement {
    /// `v_m` \[N\], finite and ≥ 0.
    pub tension: Vector6<f64>,
    /// The measured pose.
    pub pose: Observed,
}

/// σ of the measurement noise, per kind of pose; each kind the
/// measurements use must have one.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Noise {
    /// σ of each joint angle \[rad\].
    pub joints: Option<f64>,
    /// σ of each end-point coordinate \[m\].
    pub point: Option<f64>,
}

/// Settings of a fit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FitOptions {
    /// σ of the prior on each coordinate about the nominal one \[m\].
    pub prior_sigma: f64,
    /// The measurement noise.
    pub noise: Noise,
}

/// Why a measured pose is not a stable rest pose of a model (and so is
/// left out of the fit).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum Unusable {
    /// A wire is (nearly) of zero length at the pose, or at the rest point
    /// Newton's method finds from it.
    #[error("{error} ({})",
        if *.at_rest { "at the rest point near the measured pose" } else { "at the measured pose" })]
    CollapsedWire {
        /// What [`Arrangement::check_pose`] found.
        error: ModelError,
        /// At the rest point rather than at the measured pose.
        at_rest: bool,
    },
    /// `K(θ_m)` is not positive definite: the pose cannot be a stable
    /// equilibrium of the model (Eq. 14).
    #[error("not a stable equilibrium of the model: the stiffness K at the measured pose has eigenvalue {} N m/rad", Num(*.eigenvalue))]
    NotStable {
        /// The least eigenvalue of `K(θ_m)` [N m/rad].
        eigenvalue: f64,
    },
    /// Newton's method finds no rest point from the measured pose.
    #[error("no rest point near the measured pose: {0}")]
    NoRestPoint(RestPointError),
    /// The rest point Newton's method finds from the measured pose is a
    /// saddle or maximum of the potential.
    #[error("the rest point near the measured pose, θ = [{:.6}, {:.6}], is not stable", .theta[0], .theta[1])]
    Saddle {
        /// The rest point \[rad\].
        theta: [f64; 2],
    },
}

/// How one measurement fits the fitted model.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Residual {
    /// `W(θ_m) v_m` on the fitted model [N m].
    pub torque: Vector2<f64>,
    /// Predicted rest pose minus measured, as joints \[rad\] and as end
    /// points \[m\]; `None` when the fitted model has no stable rest point
    /// near the measured pose.
    pub pose: Option<(Vector2<f64>, Vector2<f64>)>,
}

/// The fitted arrangement and how well it is determined.
#[derive(Debug, Clone, PartialEq)]
pub struct Fit {
    /// The fitted arrangement (names and bodies of the nominal one).
    pub muscles: Arrangement,
    /// Posterior σ of each coordinate \[m\] (prior included).
    pub std: Coordinates,
    /// Singular values of the whitened Jacobian of the usable measurements,
    /// without the prior, descending [1/m].
    pub singular_values: Vec<f64>,
    /// Coordinates whose posterior σ exceeds 0.9 × the prior σ.
    pub unobserved: Vec<usize>,
    /// One per measurement, in order.
    pub residuals: Vec<Residual>,
    /// Measurements left out (index, reason), by the screening of the fit.
    pub rejected: Vec<(usize, Unusable)>,
    /// Measurements left out because their residual is too large for the
    /// noise ([`outlying`]), on the fitted model, by index.
    pub outliers: Vec<Outlier>,
    /// Why the fit is not to be trusted although it converged, if it is not
    /// ([`plausibility::check`]).
    pub implausible: Option<Implausible>,
    /// Levenberg–Marquardt iterations over all passes, robust and final.
    pub iterations: usize,
    /// The last pass converged and the reweighting settled.
    pub converged: bool,
}

/// A measurement in joints: the pose the fit uses, the measured end point
/// and the noise of the kind it was measured in.
struct Resolved {
    theta: Vector2<f64>,
    point: Vector2<f64>,
    noise: PoseNoise,
}

/// Each measurement's joint pose and noise. A point the arm cannot reach
/// (docs/model.md §2) or a pose where a wire of the nominal model has zero
/// length is an error, not a rejection: it is no rest pose of any arm like
/// it.
fn resolve(
    model: &Model,
    measurements: &[Measurement],
    noise: &Noise,
) -> Result<Vec<Resolved>, CalibrationError> {
    let arm = &model.arm;
    measurements
        .iter()
        .enumerate()
        .map(|(index, m)| {
            let pose_error = |error| CalibrationError::Pose { index, error };
            let missing = |kind| CalibrationError::MissingNoise { index, kind };
            let (theta, point, noise) = match m.pose {
                Observed::Joints(theta) => {
                    let point = arm.forward(&theta);
                    let sigma = noise.joints.ok_or_else(|| missing("joints"))?;
                    (theta, point, PoseNoise::Joints(sigma))
                }
                Observed::Point(point) => {
                    let theta = arm.inverse(&point, model.branch).map_err(pose_error)?;
                    let sigma = noise.point.ok_or_else(|| missing("point"))?;
                    (theta, point, PoseNoise::Point(sigma))
                }
            };
            model.muscles.check_pose(arm, &theta).map_err(pose_error)?;
            Ok(Resolved {
                theta,
                point,
                noise,
            })
        })
        .collect()
}

/// The whitened balance of a measurement on `muscles`, if its pose can be
/// a stable rest pose of a model near it: no collapsed wire and `K(θ_m)`
/// positive definite (the linearised noise `K Σθ Kᵀ` is then a covariance).
fn whiten(
    arm: &Arm,
    muscles: &Arrangement,
    m: &Resolved,
    tension: &Vector6<f64>,
) -> Result<Balance, Unusable> {
    muscles
        .check_pose(arm, &m.theta)
        .map_err(|error| Unusable::CollapsedWire {
            error,
            at_rest: false,
        })?;
    let eigenvalue = least_eigenvalue(&equilibrium::stiffness(arm, muscles, &m.theta, tension));
    if eigenvalue.is_nan() || eigenvalue <= 0.0 {
        return Err(Unusable::NotStable { eigenvalue });
    }
    Balance::new(arm, muscles, &m.theta, tension, m.noise).ok_or(Unusable::NotStable { eigenvalue })
}

/// [`whiten`], if the pose is a stable rest pose of `muscles` itself: also
/// Newton's method from `θ_m` reaches a stable rest point with no collapsed
/// wire.
fn screen(
    arm: &Arm,
    muscles: &Arrangement,
    m: &Resolved,
    tension: &Vector6<f64>,
) -> Result<Balance, Unusable> {
    let balance = whiten(arm, muscles, m, tension)?;
    let rest = rest_point(arm, muscles, tension, &m.theta).map_err(Unusable::NoRestPoint)?;
    if !rest.stable {
        return Err(Unusable::Saddle {
            theta: [rest.theta[0], rest.theta[1]],
        });
    }
    muscles
        .check_pose(arm, &rest.theta)
        .map_err(|error| Unusable::CollapsedWire {
            error,
            at_rest: true,
        })?;
    Ok(balance)
}

/// The least-squares problem of one pass: the whitened balances (weights
/// fixed) and the prior rows `(p − p_nominal)/σ_p`.
struct Problem<'a> {
    arm: &'a Arm,
    template: &'a Arrangement,
    rows: Vec<Balance>,
    prior: Coordinates,
    prior_sigma: f64,
}

impl Problem<'_> {
    /// The whitened residuals (`2n`) and their Jacobian (`2n × 24`) at `p`.
    fn evaluate(&self, p: &Coordinates) -> (DVector<f64>, DMatrix<f64>) {
        let muscles = self.template.with_coordinates(p);
        let mut e = DVector::zeros(2 * self.rows.len());
        let mut jacobians = Vec::with_capacity(self.rows.len());
        for (i, b) in self.rows.iter().enumerate() {
            e.fixed_rows_mut::<2>(2 * i)
                .copy_from(&b.residual(self.arm, &muscles));
            jacobians.push(b.jacobian(self.arm, &muscles));
        }
        (e, stack(&jacobians))
    }

    /// `½ (‖e‖² + ‖(p − p_nominal)/σ_p‖²)`.
    fn cost(&self, e: &DVector<f64>, p: &Coordinates) -> f64 {
        0.5 * (e.norm_squared() + ((p - self.prior) / self.prior_sigma).norm_squared())
    }
}

/// Where a pass ended.
struct Outcome {
    p: Coordinates,
    iterations: usize,
    converged: bool,
}

/// Least squares `min ‖A x − b‖` by Householder QR (`A` of full column rank).
fn least_squares(a: DMatrix<f64>, mut b: DVector<f64>) -> DVector<f64> {
    let n = a.ncols();
    let qr = a.qr();
    qr.q_tr_mul(&mut b);
    qr.r()
        .solve_upper_triangular(&b.rows(0, n).into_owned())
        .unwrap_or_else(|| DVector::from_element(n, f64::NAN))
}

/// Levenberg–Marquardt from `start` (Marquardt's diagonal scaling, Nielsen's
/// damping update), converged when the Gauss–Newton step is below
/// [`STEP_TOLERANCE`] × σ_p in every coordinate. Each iteration reduces `[J; I/σ_p] δ ≈ −[e; (p − p₀)/σ_p]`
/// to a triangular `R δ ≈ c` by QR, so the damped steps `[R; √(μD)] δ ≈ [c; 0]`
/// never square the condition number (it reaches 10⁹ with precise poses).
///
/// The computation's token is checked once per iteration.
fn levenberg_marquardt(problem: &Problem, start: Coordinates) -> Result<Outcome, Cancelled> {
    let n = ATTACHMENT_COORDINATES;
    let inv_sigma = 1.0 / problem.prior_sigma;
    let tolerance = STEP_TOLERANCE * problem.prior_sigma;
    let mut p = start;
    let (mut e, mut jac) = problem.evaluate(&p);
    let mut cost = problem.cost(&e, &p);
    let mut mu: Option<f64> = None;
    let mut nu = 2.0;
    for iteration in 1..=MAX_ITERATIONS {
        checkpoint()?;
        let m = jac.nrows();
        let mut a = DMatrix::zeros(m + n, n);
        a.rows_mut(0, m).copy_from(&jac);
        a.rows_mut(m, n).fill_diagonal(inv_sigma);
        let mut b = DVector::zeros(m + n);
        b.rows_mut(0, m).copy_from(&(-&e));
        b.rows_mut(m, n)
            .copy_from(&((problem.prior - p) * inv_sigma));
        let qr = a.qr();
        qr.q_tr_mul(&mut b);
        let r = qr.r();
        let c = b.rows(0, n).into_owned();
        // At a stationary point the Gauss–Newton step R⁻¹c vanishes (R is
        // invertible: the prior rows have full rank).
        let gauss_newton = r
            .solve_upper_triangular(&c)
            .map_or(f64::INFINITY, |step| step.amax());
        if gauss_newton <= tolerance {
            return Ok(Outcome {
                p,
                iterations: iteration,
                converged: true,
            });
        }
        // Marquardt's scaling: the squared column norms of [J; I/σ_p], so
        // the damping μ is relative to each coordinate's own curvature.
        let d = DVector::from_fn(n, |k, _| r.column(k).norm_squared());
        let mu = mu.get_or_insert(1e-3);
        loop {
            let mut damped = DMatrix::zeros(2 * n, n);
            damped.rows_mut(0, n).copy_from(&r);
            for k in 0..n {
                damped[(n + k, k)] = (*mu * d[k]).sqrt();
            }
            let mut rhs = DVector::zeros(2 * n);
            rhs.rows_mut(0, n).copy_from(&c);
            let delta = least_squares(damped, rhs);
            if !delta.iter().all(|x| x.is_finite()) {
                // Only an overflowing damping gets here: give up the pass.
                return Ok(Outcome {
                    p,
                    iterations: iteration,
                    converged: false,
                });
            }
            if delta.amax() <= tolerance {
                // μ has grown until the step vanished and no step reduces
                // the cost: p is stationary to round-off.
                return Ok(Outcome {
                    p,
                    iterations: iteration,
                    converged: true,
                });
            }
            let predicted = 0.5 * (c.norm_squared() - (&c - &r * &delta).norm_squared());
            // Turned to the prior's point of its orbits: the same residuals,
            // no larger a prior penalty ([`symmetry`](super::symmetry)).
            let candidate = nearest_on_orbits(
                problem.arm,
                problem.template,
                &(p + Coordinates::from_column_slice(delta.as_slice())),
                &problem.prior,
            );
            let (e_new, jac_new) = problem.evaluate(&candidate);
            let cost_new = problem.cost(&e_new, &candidate);
            let rho = (cost - cost_new) / predicted;
            if rho > 0.0 && cost_new.is_finite() {
                (p, e, jac, cost) = (candidate, e_new, jac_new, cost_new);
                *mu *= (1.0 - (2.0 * rho - 1.0).powi(3)).max(1.0 / 3.0);
                nu = 2.0;
                break;
            }
            *mu *= nu;
            nu *= 2.0;
        }
    }
    Ok(Outcome {
        p,
        iterations: MAX_ITERATIONS,
        converged: false,
    })
}

/// The measurements of one fit, resolved to joints, with the model they
/// are fitted on.
struct Data<'a> {
    arm: &'a Arm,
    template: &'a Arrangement,
    prior: Coordinates,
    prior_sigma: f64,
    resolved: Vec<Resolved>,
    tensions: Vec<Vector6<f64>>,
}

impl Data<'_> {
    /// Each measurement's screening on the arrangement `p`: its whitened
    /// balance there, or why it is no stable rest pose of it. Only the local
    /// test ([`whiten`]) unless `rest_points`; `None` for a measurement not
    /// `included`.
    fn screen_all(
        &self,
        p: &Coordinates,
        included: &[bool],
        rest_points: bool,
    ) -> Vec<Option<Result<Balance, Unusable>>> {
        let muscles = self.template.with_coordinates(p);
        let test = if rest_points { screen } else { whiten };
        self.resolved
            .iter()
            .zip(&self.tensions)
            .zip(included)
            .map(|((r, v), &inc)| inc.then(|| test(self.arm, &muscles, r, v)))
            .collect()
    }

    /// The outliers on the arrangement `p` ([`outlying`]) among the
    /// measurements that are stable rest poses of it.
    fn outliers(&self, p: &Coordinates) -> Vec<Outlier> {
        let muscles = self.template.with_coordinates(p);
        let every = vec![true; self.resolved.len()];
        let norms: Vec<Option<f64>> = self
            .screen_all(p, &every, true)
            .into_iter()
            .map(|s| s?.ok().map(|b| b.residual(self.arm, &muscles).norm()))
            .collect();
        outlying(&norms)
    }
}

/// The loss a run of passes minimises over the whitened residuals `e_m`.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Loss {
    /// `½ Σ ‖e_m‖²`: the fit itself.
    Squares,
    /// Cauchy's `½ c² Σ ln(1 + ‖e_m‖²/c²)` by iteratively reweighted least
    /// squares ([`robust`](super::robust)): the search for outliers.
    Cauchy,
}

/// Where a run of passes ended.
struct Passes {
    p: Coordinates,
    /// The whitened Jacobian of the poses used, at `p`.
    jacobian: DMatrix<f64>,
    std: Coordinates,
    iterations: usize,
    /// The last pass converged and the reweighting settled.
    converged: bool,
}

/// Reweighting passes from the prior mean over the `included`
/// measurements (module doc): each screens them on its reference model,
/// whitens the usable ones there (and, for [`Loss::Cauchy`], scales each by
/// the square root of its robust weight at the reference) and runs
/// Levenberg–Marquardt with those weights fixed; at most `max_passes`.
fn passes(
    data: &Data,
    included: &[bool],
    loss: Loss,
    max_passes: usize,
) -> Result<Passes, CalibrationError> {
    let (arm, template, sigma) = (data.arm, data.template, data.prior_sigma);
    let mut p = data.prior;
    let mut iterations = 0;
    let mut last_pass_converged = false;
    let mut settled = false;
    // The previous pass: the measurements it used, its reference model, and
    // the Jacobian and posterior σ at its answer `p`.
    let mut previous: Option<(Vec<bool>, Coordinates, DMatrix<f64>, Coordinates)> = None;
    for pass in 0..max_passes {
        let screened = data.screen_all(&p, included, pass > 0);
        let used: Vec<bool> = screened.iter().map(|s| matches!(s, Some(Ok(_)))).collect();
        if let Some((prev_used, reference, _, std)) = &previous {
            let moved = (p - reference).component_div(std).amax();
            if *prev_used == used && moved <= REWEIGHT_TOLERANCE {
                settled = true;
                break;
            }
        }
        let rejected: Vec<(usize, Unusable)> = screened
            .iter()
            .enumerate()
            .filter_map(|(i, s)| match s {
                Some(Err(e)) => Some((i, e.clone())),
                _ => None,
            })
            .collect();
        let mut rows: Vec<Balance> = screened.into_iter().flatten().flatten().collect();
        if rows.len() < MIN_MEASUREMENTS {
            return Err(CalibrationError::TooFewUsable {
                usable: rows.len(),
                rejected,
            });
        }
        if loss == Loss::Cauchy {
            let muscles = template.with_coordinates(&p);
            for b in &mut rows {
                b.weight *= cauchy_weight(b.residual(arm, &muscles).norm()).sqrt();
            }
        }
        let problem = Problem {
            arm,
            template,
            rows,
            prior: data.prior,
            prior_sigma: sigma,
        };
        let outcome = levenberg_marquardt(&problem, p)?;
        iterations += outcome.iterations;
        last_pass_converged = outcome.converged;
        let (_, jac) = problem.evaluate(&outcome.p);
        let std = posterior_std(&jac, sigma);
        previous = Some((used, p, jac, std));
        p = outcome.p;
    }
    let Some((_, _, jacobian, std)) = previous else {
        unreachable!("max_passes ≥ 1: at least one pass runs");
    };
    Ok(Passes {
        p,
        jacobian,
        std,
        iterations,
        converged: settled && last_pass_converged,
    })
}

/// Fits the attachment coordinates of `model.muscles` (the prior mean and
/// the starting point) to `measurements`; the links stay `model.arm`'s.
/// Tensions must be finite and non-negative (the request layer checks).
///
/// A robust fit (Cauchy loss) first finds the outliers
/// ([`outlying`]); the answer is then the least-squares fit of the
/// others, exactly as if the outliers had not been measured, and the
/// outliers are judged again on it until the set no longer changes.
/// Errors: a pose the arm cannot take, a kind of pose without its noise,
/// fewer than [`MIN_MEASUREMENTS`] distinct or usable rest poses, or rest
/// poses that leave a direction other than the turns of [`symmetry`]
/// undetermined.
///
/// [`symmetry`]: super::symmetry
pub fn fit(
    model: &Model,
    measurements: &[Measurement],
    options: &FitOptions,
) -> Result<Fit, CalibrationError> {
    let resolved = resolve(model, measurements, &options.noise)?;
    let tensions: Vec<Vector6<f64>> = measurements.iter().map(|m| m.tension).collect();
    let distinct = distinct_poses(&tensions);
    if distinct < MIN_MEASUREMENTS {
        return Err(CalibrationError::TooFewDistinct {
            distinct,
            total: measurements.len(),
        });
    }
    let data = Data {
        arm: &model.arm,
        template: &model.muscles,
        prior: model.muscles.coordinates(),
        prior_sigma: options.prior_sigma,
        resolved,
        tensions,
    };
    let every = vec![true; measurements.len()];
    let robust = passes(&data, &every, Loss::Cauchy, MAX_ROBUST_PASSES)?;
    let mut iterations = robust.iterations;
    let mut outliers = data.outliers(&robust.p);
    let mut rounds = 0;
    let (fitted, settled) = loop {
        let included: Vec<bool> = (0..measurements.len())
            .map(|i| outliers.iter().all(|o| o.index != i))
            .collect();
        let fitted = passes(&data, &included, Loss::Squares, MAX_PASSES)?;
        iterations += fitted.iterations;
        let again = data.outliers(&fitted.p);
        rounds += 1;
        let same = again
            .iter()
            .map(|o| o.index)
            .eq(outliers.iter().map(|o| o.index));
        outliers = again;
        if same || rounds == MAX_OUTLIER_ROUNDS {
            break (fitted, same);
        }
    };
    let (arm, template, sigma) = (data.arm, data.template, data.prior_sigma);
    let muscles = template.with_coordinates(&fitted.p);
    let singular_values = singular_values(&fitted.jacobian);
    let needed = ATTACHMENT_COORDINATES - turns(arm, template);
    let determined = determined_directions(&singular_values);
    if determined < needed {
        return Err(CalibrationError::Unobservable {
            determined,
            needed,
            unobserved: unobserved(&fitted.std, sigma),
        });
    }
    let screened = data.screen_all(&fitted.p, &every, true);
    let rejected = screened
        .iter()
        .enumerate()
        .filter(|(i, _)| outliers.iter().all(|o| o.index != *i))
        .filter_map(|(i, s)| match s {
            Some(Err(e)) => Some((i, e.clone())),
            _ => None,
        })
        .collect();
    let rested_on: Vec<(usize, Vector2<f64>, Vector6<f64>)> = screened
        .iter()
        .zip(&data.resolved)
        .zip(&data.tensions)
        .enumerate()
        .filter(|(i, _)| outliers.iter().all(|o| o.index != *i))
        .filter_map(|(i, ((s, r), v))| matches!(s, Some(Ok(_))).then_some((i, r.theta, *v)))
        .collect();
    let implausible = plausibility::check(arm, template, &muscles, sigma, &rested_on);
    let residuals = data
        .resolved
        .iter()
        .zip(&data.tensions)
        .map(|(r, v)| residual(arm, &muscles, r, v))
        .collect();
    Ok(Fit {
        unobserved: unobserved(&fitted.std, sigma),
        singular_values,
        std: fitted.std,
        muscles,
        residuals,
        rejected,
        outliers,
        implausible,
        iterations,
        converged: settled && fitted.converged,
    })
}

/// The torque balance and the rest-pose error of a measurement on the
/// fitted model.
fn residual(arm: &Arm, muscles: &Arrangement, m: &Resolved, tension: &Vector6<f64>) -> Residual {
    let torque = muscles.torque_at(arm, &Pose::new(&m.theta), tension);
    let pose = rest_point(arm, muscles, tension, &m.theta)
        .ok()
        .filter(|rest| rest.stable && muscles.check_pose(arm, &rest.theta).is_ok())
        .map(|rest| (rest.theta - m.theta, rest.point - m.point));
    Residual { torque, pose }
}
