//! Experiment design: which tensions to apply so that their rest poses
//! determine the arrangement best (docs/calibration.md §5).
//!
//! Candidates come from random goals: for a goal `θ_c` drawn in the region
//! and a random `k` within the bounds, `v = N(θ_c) k` (Eq. 5) makes `θ_c` an
//! equilibrium of the nominal model (Eq. 12) with no rest point to solve
//! for; a candidate is kept when `v` is within the bounds, `θ_c` is stiff
//! enough to stay a stable rest pose on a slightly different rig, and no
//! wire collapses there. From the candidates, a greedy D-optimal design
//! picks one at a time the one that most increases
//! `log det(Σ J_mᵀ J_m + I/σ_p²)`, the information of the whitened
//! residuals of [`residual`](super::residual) with the prior.

use musculoplan_api::calibration::DEFAULT_MIN_STIFFNESS;
use nalgebra::{Matrix2, SMatrix, Vector2, Vector6};

use super::CalibrationError;
use super::information::{posterior_std, stack};
use super::residual::{Balance, PoseNoise};
use crate::cancel::{Cancelled, checkpoint};
use crate::equilibrium::{least_eigenvalue, stiffness};
use crate::error::Num;
use crate::internal_force::NullSpace;
use crate::muscles::{ATTACHMENT_COORDINATES, Coordinates};
use crate::planner::Model;
use crate::robustness::sampling::Rng;

/// Draws per requested candidate before the generator gives up: a region
/// or bounds that admit less than one draw in this many are refused.
pub const DRAWS_PER_CANDIDATE: usize = 50;

/// How far inside the reachable annulus a candidate's rest pose must lie
/// \[m\], beyond the inverse kinematics' own 1 mm: a rig 1 mm off its model
/// rests some 20–30 mm from the predicted pose (docs/model.md §19), and a
/// pose closer to the rim may end on it, where the arm is singular and a
/// measured point has no inverse kinematics.
pub const RIM_CLEARANCE: f64 = 0.025;

/// Slack on the tension bounds [N]: `N k` carries round-off of ~1e-13 N
/// (as for a conventional `k_e`, docs/model.md §9).
const BOUND_TOLERANCE: f64 = 1e-9;

/// A task-space box \[m\].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Region {
    /// `[x_min, x_max]`.
    pub x: [f64; 2],
    /// `[y_min, y_max]`.
    pub y: [f64; 2],
}

impl Region {
    /// The bounding box of the paper's workspace (docs/model.md §6): the
    /// Fig. 4 segment and the disc of radius 0.15 m about [−0.2, 0.3].
    pub const PAPER: Region = Region {
        x: [-0.35, 0.2],
        y: [0.15, 0.45],
    };
}

/// Settings of a design.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DesignOptions {
    /// Tensions to choose.
    pub count: usize,
    /// Valid candidates to choose them from.
    pub candidates: usize,
    /// Lower bound of each tension \[N\].
    pub lower: Vector6<f64>,
    /// Upper bound of each tension \[N\].
    pub upper: Vector6<f64>,
    /// Where the rest poses must lie.
    pub region: Region,
    /// Seed of the candidate generator.
    pub seed: u64,
    /// Least eigenvalue of `K` at every rest pose [N m/rad].
    pub min_stiffness: f64,
    /// How the poses will be measured.
    pub noise: PoseNoise,
    /// σ of the prior on each coordinate \[m\].
    pub prior_sigma: f64,
}

/// A tension and its rest pose on the nominal model.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Candidate {
    /// `v` \[N\].
    pub tension: Vector6<f64>,
    /// Its rest pose `θ` \[rad\].
    pub theta: Vector2<f64>,
    /// The rest pose's end point \[m\].
    pub point: Vector2<f64>,
}

/// The chosen tensions, in the order chosen.
#[derive(Debug, Clone, PartialEq)]
pub struct Design {
    /// Most informative first: each adds the most to those before it.
    pub chosen: Vec<Candidate>,
    /// Posterior σ of each coordinate a fit of their rest poses would have \[m\].
    pub predicted_std: Coordinates,
    /// Valid candidates they were chosen from.
    pub candidates: usize,
}

/// Up to `options.candidates` valid candidates, in draw order; each draw
/// takes eight uniforms (goal x, y, then `k_1..k_6`) from SplitMix64 seeded
/// with `options.seed`, so the same options give the same candidates. The
/// computation's token is checked once per draw.
pub fn candidates(model: &Model, options: &DesignOptions) -> Result<Vec<Candidate>, Cancelled> {
    draw(model, options).map(|(pool, _)| pool)
}

/// [`candidates`], with how far the draws got through the checks of
/// [`candidate`].
fn draw(model: &Model, options: &DesignOptions) -> Result<(Vec<Candidate>, Tally), Cancelled> {
    let mut rng = Rng::new(options.seed);
    let lerp = |[lo, hi]: [f64; 2], u: f64| lo + (hi - lo) * u;
    let mut out = Vec::with_capacity(options.candidates);
    let mut tally = Tally::default();
    for _ in 0..DRAWS_PER_CANDIDATE * options.candidates {
        if out.len() == options.candidates {
            break;
        }
        checkpoint()?;
        let x = Vector2::new(
            lerp(options.region.x, rng.uniform()),
            lerp(options.region.y, rng.uniform()),
        );
        let k = Vector6::from_fn(|j, _| lerp([options.lower[j], options.upper[j]], rng.uniform()));
        tally.draws += 1;
        match candidate(model, &x, &k, options) {
            Ok(c) => {
                tally.passed(Check::Stiffness);
                tally.stiffest = tally.stiffest.max(c.stiffness);
                out.push(c.candidate);
            }
            Err(Rejected::Workspace) => {}
            Err(Rejected::Bounds) => tally.passed(Check::Workspace),
            Err(Rejected::Stiffness(eigenvalue)) => {
                tally.passed(Check::Bounds);
                tally.stiffest = tally.stiffest.max(eigenvalue);
            }
        }
    }
    Ok((out, tally))
}

/// The checks of [`candidate`], in the order it makes them.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
enum Check {
    /// The goal reachable, clear of the rim, with no collapsed wire and a
    /// null space.
    Workspace,
    /// `v = N k` within the bounds.
    Bounds,
    /// The rest pose stable and at least `min_stiffness` stiff.
    Stiffness,
}

/// Why a draw is no candidate: the first check it fails.
enum Rejected {
    Workspace,
    Bounds,
    /// With the least eigenvalue of its stiffness [N m/rad].
    Stiffness(f64),
}

/// A valid candidate and its stiffness.
struct Accepted {
    candidate: Candidate,
    /// Least eigenvalue of `K` at its rest pose [N m/rad].
    stiffness: f64,
}

/// How many draws passed each check, and the stiffest rest pose within
/// the bounds.
#[derive(Debug, Clone, Copy)]
struct Tally {
    draws: usize,
    /// Draws past [`Check::Workspace`], [`Check::Bounds`] and
    /// [`Check::Stiffness`].
    past: [usize; 3],
    /// Largest least eigenvalue of `K` of a draw within the bounds [N m/rad].
    stiffest: f64,
}

impl Default for Tally {
    fn default() -> Self {
        Tally {
            draws: 0,
            past: [0; 3],
            stiffest: f64::NEG_INFINITY,
        }
    }
}

impl Tally {
    /// A draw passed `check` and every check before it.
    fn passed(&mut self, check: Check) {
        for n in &mut self.past[..=check as usize] {
            *n += 1;
        }
    }

    /// The constraint that leaves fewer than `needed` candidates: the first
    /// check fewer than `needed` draws pass. Each check only sees the draws
    /// the earlier ones let through, so relaxing an earlier constraint could
    /// not help without this one also passing more. Where too few rest
    /// poses are stiff enough, two fields could be changed: a floor above
    /// the default [`DEFAULT_MIN_STIFFNESS`] is the request's own demand and
    /// is named; at or below it, the floor is what any design needs, and the
    /// tensions the band allows are too weak to meet it, so `v_max` is named
    /// (a rest pose's stiffness grows with its tensions, §8).
    fn emptied(&self, needed: usize, options: &DesignOptions) -> Emptied {
        let [inside, within, stiff] = self.past;
        if inside < needed {
            Emptied::Region {
                inside,
                draws: self.draws,
            }
        } else if within < needed {
            Emptied::Bounds {
                within,
                inside,
                lower: options.lower.into(),
                upper: options.upper.into(),
            }
        } else {
            Emptied::Stiffness {
                field: if options.min_stiffness > DEFAULT_MIN_STIFFNESS {
                    "min_stiffness"
                } else {
                    "v_max"
                },
                stiff,
                within,
                min_stiffness: options.min_stiffness,
                stiffest: self.stiffest,
                lower: options.lower.into(),
                upper: options.upper.into(),
            }
        }
    }
}

/// The constraint of a design that admits too few candidates, with the
/// numbers that show it; [`Emptied::field`] names its request field.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum Emptied {
    /// Too few goals drawn in the region are poses of the arm.
    #[error(
        "only {inside} of the {draws} goals drawn in the region are rest poses the arm can take \
         (reachable {RIM_CLEARANCE} m clear of the workspace's rim, no wire collapsed): move the \
         region into the workspace"
    )]
    Region {
        /// Draws that are.
        inside: usize,
        /// Draws made.
        draws: usize,
    },
    /// Too few internal forces keep within the bounds.
    #[error(
        "v_max {}: only {within} of the {inside} internal forces N(θ) k drawn (k within the \
         bounds) keep every tension within [v_min, v_max]; the band is too narrow for the \
         tensions that hold a pose (raise v_max, or lower v_min)",
        Band(.lower, .upper)
    )]
    Bounds {
        /// Internal forces within the bounds.
        within: usize,
        /// Draws in the workspace.
        inside: usize,
        /// `v_min` \[N\].
        lower: [f64; 6],
        /// `v_max` \[N\].
        upper: [f64; 6],
    },
    /// Too few rest poses within the bounds are stiff enough.
    #[error(
        "{}",
        stiffness_message(field, *stiff, *within, *min_stiffness, *stiffest, Band(lower, upper))
    )]
    Stiffness {
        /// The field to change: `min_stiffness` or `v_max` (the tally's rule).
        field: &'static str,
        /// Rest poses that do.
        stiff: usize,
        /// Rest poses within the bounds.
        within: usize,
        /// The floor asked for \[N m/rad\].
        min_stiffness: f64,
        /// The largest least eigenvalue of `K` among them \[N m/rad\].
        stiffest: f64,
        /// `v_min` \[N\].
        lower: [f64; 6],
        /// `v_max` \[N\].
        upper: [f64; 6],
    },
}

/// The message of [`Emptied::Stiffness`], led by the field it names.
fn stiffness_message(
    field: &str,
    stiff: usize,
    within: usize,
    min_stiffness: f64,
    stiffest: f64,
    band: Band<'_>,
) -> String {
    let shortfall = format!(
        "only {stiff} of the {within} rest poses with tensions within {band} N reach \
         min_stiffness {} N·m/rad (a stable rest pose needs more than 0); the most found is {} \
         N·m/rad",
        Num(min_stiffness),
        Num(stiffest)
    );
    if field == "v_max" {
        format!(
            "v_max {band}: {shortfall}, and a rest pose's stiffness grows with its tensions \
             (raise v_max, or lower min_stiffness)"
        )
    } else {
        format!(
            "min_stiffness {} N·m/rad: {shortfall} (lower min_stiffness, or raise v_max)",
            Num(min_stiffness)
        )
    }
}

impl Emptied {
    /// The request field to change: `region`, `v_max` or `min_stiffness`.
    pub fn field(&self) -> &'static str {
        match self {
            Emptied::Region { .. } => "region",
            Emptied::Bounds { .. } => "v_max",
            Emptied::Stiffness { field, .. } => field,
        }
    }
}

/// Tension bounds for a message: `[10, 300]` when every muscle has the
/// same, else both six-vectors.
struct Band<'a>(&'a [f64; 6], &'a [f64; 6]);

impl std::fmt::Display for Band<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let (lo, hi) = (self.0, self.1);
        if lo.iter().all(|&v| v == lo[0]) && hi.iter().all(|&v| v == hi[0]) {
            write!(f, "[{}, {}]", Num(lo[0]), Num(hi[0]))
        } else {
            write!(f, "[{lo:?}, {hi:?}]")
        }
    }
}

/// The candidate of goal `x` and arbitrary vector `k`, if it is valid.
fn candidate(
    model: &Model,
    x: &Vector2<f64>,
    k: &Vector6<f64>,
    options: &DesignOptions,
) -> Result<Accepted, Rejected> {
    let (arm, muscles) = (&model.arm, &model.muscles);
    let (l1, l2) = (arm.links[0].length, arm.links[1].length);
    let r = x.norm();
    if r < (l1 - l2).abs() + RIM_CLEARANCE || r > l1 + l2 - RIM_CLEARANCE {
        return Err(Rejected::Workspace);
    }
    let theta = arm
        .inverse(x, model.branch)
        .map_err(|_| Rejected::Workspace)?;
    muscles
        .check_pose(arm, &theta)
        .map_err(|_| Rejected::Workspace)?;
    let null_space = NullSpace::at(&muscles.moment_arms(arm, &theta), &theta)
        .map_err(|_| Rejected::Workspace)?;
    let v = null_space.internal_force(k);
    let within = (0..6).all(|j| {
        v[j] >= options.lower[j] - BOUND_TOLERANCE && v[j] <= options.upper[j] + BOUND_TOLERANCE
    });
    if !within {
        return Err(Rejected::Bounds);
    }
    let tension = v.zip_zip_map(&options.lower, &options.upper, |v, lo, hi| v.clamp(lo, hi));
    let eigenvalue = least_eigenvalue(&stiffness(arm, muscles, &theta, &tension));
    if !(eigenvalue > 0.0 && eigenvalue >= options.min_stiffness) {
        return Err(Rejected::Stiffness(eigenvalue));
    }
    Ok(Accepted {
        candidate: Candidate {
            tension,
            theta,
            point: *x,
        },
        stiffness: eigenvalue,
    })
}

/// The whitened Jacobian a measurement of each candidate's rest pose would
/// have on the nominal model (zero, no information, where its stiffness is
/// singular; a valid candidate is stiff).
fn rows(
    model: &Model,
    chosen: &[Candidate],
    noise: PoseNoise,
) -> Vec<SMatrix<f64, 2, ATTACHMENT_COORDINATES>> {
    chosen
        .iter()
        .map(|c| {
            Balance::new(&model.arm, &model.muscles, &c.theta, &c.tension, noise)
                .map_or_else(SMatrix::zeros, |b| b.jacobian(&model.arm, &model.muscles))
        })
        .collect()
}

/// Posterior σ of each coordinate \[m\] that a fit of measurements of these
/// rest poses (with `noise`) and the prior would have, to first order.
pub fn predicted_std(
    model: &Model,
    chosen: &[Candidate],
    noise: PoseNoise,
    prior_sigma: f64,
) -> Coordinates {
    posterior_std(&stack(&rows(model, chosen, noise)), prior_sigma)
}

/// Chooses `options.count` of the candidates by greedy D-optimal design.
/// Errors when fewer valid candidates than `count` exist.
pub fn design(model: &Model, options: &DesignOptions) -> Result<Design, CalibrationError> {
    let (pool, tally) = draw(model, options)?;
    if pool.len() < options.count {
        return Err(CalibrationError::TooFewCandidates {
            found: pool.len(),
            needed: options.count,
            draws: tally.draws,
            emptied: Box::new(tally.emptied(options.count, options)),
        });
    }
    let rows = rows(model, &pool, options.noise);
    let picked = greedy(&rows, options.count, options.prior_sigma)?;
    let chosen: Vec<Candidate> = picked.iter().map(|&i| pool[i]).collect();
    Ok(Design {
        predicted_std: predicted_std(model, &chosen, options.noise, options.prior_sigma),
        chosen,
        candidates: pool.len(),
    })
}

/// Greedy D-optimal choice of `count` rows (each at most once): adding row
/// `J_c` to the information `A` multiplies `det A` by
/// `det(I + J_c A⁻¹ J_cᵀ)`, so each step takes the candidate maximising that
/// 2 × 2 determinant (the first of equals) and updates `P = A⁻¹` by the
/// Woodbury identity, `P ← P − P J_cᵀ (I + J_c P J_cᵀ)⁻¹ J_c P`, starting
/// from the prior's `σ_p² I`. The computation's token is checked once per
/// pick.
fn greedy(
    rows: &[SMatrix<f64, 2, ATTACHMENT_COORDINATES>],
    count: usize,
    prior_sigma: f64,
) -> Result<Vec<usize>, Cancelled> {
    let mut p = SMatrix::<f64, ATTACHMENT_COORDINATES, ATTACHMENT_COORDINATES>::identity()
        * prior_sigma.powi(2);
    let mut used = vec![false; rows.len()];
    let mut picked = Vec::with_capacity(count);
    for _ in 0..count {
        checkpoint()?;
        let mut best: Option<(usize, f64)> = None;
        for (i, j) in rows.iter().enumerate().filter(|&(i, _)| !used[i]) {
            let gain = (Matrix2::identity() + j * p * j.transpose()).determinant();
            if best.is_none_or(|(_, g)| gain > g) {
                best = Some((i, gain));
            }
        }
        let Some((i, _)) = best else {
            break;
        };
        used[i] = true;
        picked.push(i);
        let pj = p * rows[i].transpose();
        // I + J P Jᵀ has eigenvalues ≥ 1: always invertible.
        if let Some(m_inv) = (Matrix2::identity() + rows[i] * pj).try_inverse() {
            p -= pj * m_inv * pj.transpose();
            // Keep P exactly symmetric against the downdates' round-off.
            p = (p + p.transpose()) * 0.5;
        }
    }
    Ok(picked)
}
