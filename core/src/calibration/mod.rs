//! Calibration of the muscle arrangement from rest poses (docs/calibration.md,
//! docs/model.md §24).
//!
//! Sensor-less positioning is only as good as the arrangement model: the
//! rest point drifts about 20 mm per mm of attachment error (§19). A lab
//! applies known constant tensions, lets the arm come to rest, measures each
//! rest pose once, and fits the 24 attachment coordinates `p` so that every
//! measured pose is a rest point of the model, `W(θ_m; p) v_m = 0` (Eqs. 3
//! and 12; the minimum of the potential of Eqs. 10–14).
//!
//! - [`residual`]: one rest pose's torque balance, whitened by its
//!   linearised noise, and its analytic Jacobian;
//! - [`information`]: posterior σ and observability of a set of rest poses,
//!   and how many distinct poses they are;
//! - [`symmetry`]: the four directions (one turn per single-joint muscle)
//!   no rest pose can determine;
//! - [`fit`]: Levenberg–Marquardt with the prior as regularisation, in
//!   reweighting passes that screen out poses that are not stable rest
//!   poses of the model;
//! - [`robust`]: the Cauchy loss of the robust fit and the residual test
//!   that names outlying poses, left out of the answer;
//! - [`plausibility`]: the checks that flag a converged fit far from the
//!   prior or without stiffness at its own rest poses (the collapse);
//! - [`experiment`]: the choice of the tensions (greedy D-optimal design
//!   over seeded candidates);
//! - [`calibrate`] and [`design_experiment`]: the wire requests of
//!   `POST /v1/calibrate` and `POST /v1/calibrate/experiment`, validated
//!   naming the field; [`check_run`], the same checks for a run on a rig
//!   before it measures anything.
//!
//! The numerics need nothing but a model and a list of (tension, measured
//! pose) pairs ([`fit::fit`]), wherever the poses come from.

pub mod experiment;
pub mod fit;
pub mod information;
pub mod plausibility;
mod request;
pub mod residual;
pub mod robust;
pub mod symmetry;

pub use request::{calibrate, check_run, design_experiment};

use crate::error::ModelError;
use crate::muscles::coordinate_name;
use fit::Unusable;

/// Fewest usable rest poses a fit needs: 24 coordinates less the 4 that no
/// rest pose can determine ([`symmetry`]), at 2 equations per pose.
pub const MIN_MEASUREMENTS: usize = 10;

/// Most rest poses one fit takes.
pub const MAX_MEASUREMENTS: usize = 1_000;

/// Most tensions one design chooses.
pub const MAX_COUNT: usize = 200;

/// Most candidates one design draws: with [`MAX_COUNT`], about 8·10⁹
/// floating-point operations of greedy search, a few seconds.
pub const MAX_CANDIDATES: usize = 20_000;

/// Why a calibration or a design cannot be computed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum CalibrationError {
    /// A measured pose the arm cannot take.
    #[error("measurement {index}: {error}")]
    Pose {
        /// Index of the measurement.
        index: usize,
        /// What is wrong with the pose.
        error: ModelError,
    },
    /// A measurement of a kind of pose whose noise was not given.
    #[error("measurement {index} gives {kind}, but the noise of {kind} is not given")]
    MissingNoise {
        /// Index of the measurement.
        index: usize,
        /// `joints` or `point`.
        kind: &'static str,
    },
    /// Too few measurements are stable rest poses of the model.
    #[error(
        "only {usable} rest poses are stable equilibria of the model; a fit needs at least {MIN_MEASUREMENTS}{}",
        rejections(.rejected)
    )]
    TooFewUsable {
        /// How many are.
        usable: usize,
        /// The others, with the reason.
        rejected: Vec<(usize, Unusable)>,
    },
    /// Too few of the measurements are distinct poses.
    #[error(
        "only {distinct} of the {total} rest poses are distinct (a repeated tension, or one \
         proportional to another, rests at the same pose and gives the same equations); a fit \
         needs at least {MIN_MEASUREMENTS}"
    )]
    TooFewDistinct {
        /// Distinct tensions (up to scale).
        distinct: usize,
        /// Measurements given.
        total: usize,
    },
    /// The usable rest poses leave directions of the coordinates that
    /// rest poses can determine undetermined.
    #[error(
        "the rest poses determine only {determined} of the {needed} directions of the attachment \
         coordinates that rest poses can determine; unobserved: {}",
        .unobserved.iter().map(|&i| coordinate_name(i)).collect::<Vec<_>>().join(", ")
    )]
    Unobservable {
        /// The rank of the whitened Jacobian.
        determined: usize,
        /// 24 less the turns of the single-joint muscles.
        needed: usize,
        /// Coordinates whose posterior σ stayed near the prior's.
        unobserved: Vec<usize>,
    },
    /// The region, bounds and stiffness floor admit too few candidates.
    #[error(
        "{emptied}; {found} of {draws} random goals and tensions are candidates, {needed} are needed"
    )]
    TooFewCandidates {
        /// Valid candidates found.
        found: usize,
        /// Tensions asked for.
        needed: usize,
        /// Draws made.
        draws: usize,
        /// The constraint that leaves too few.
        emptied: Box<experiment::Emptied>,
    },
    /// The computation's token was set (checked once per candidate, per
    /// greedy pick and per fit iteration).
    #[error(transparent)]
    Cancelled(#[from] crate::cancel::Cancelled),
}

/// The first few rejections, for a message.
fn rejections(rejected: &[(usize, Unusable)]) -> String {
    const SHOWN: usize = 3;
    let mut text: String = rejected
        .iter()
        .take(SHOWN)
        .map(|(i, why)| format!("; measurements[{i}]: {why}"))
        .collect();
    if rejected.len() > SHOWN {
        text += &format!("; and {} more", rejected.len() - SHOWN);
    }
    text
}
