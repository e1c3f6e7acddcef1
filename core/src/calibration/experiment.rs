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

use nalgebra::{Matrix2, SMatrix, Vector2, Vector6};

use super::CalibrationError;
use super::information::{posterior_std, stack};
use super::residual::{Balance, PoseNoise};
use crate::cancel::{Cancelled, checkpoint};
use crate::equilibrium::{least_eigenvalue, stiffness};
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
    let mut rng = Rng::new(options.seed);
    let lerp = |[lo, hi]: [f64; 2], u: f64| lo + (hi - lo) * u;
    let mut out = Vec::with_capacity(options.candidates);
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
        out.extend(candidate(model, &x, &k, options));
    }
    Ok(out)
}

/// The candidate of goal `x` and arbitrary vector `k`, if it is valid.
fn candidate(
    model: &Model,
    x: &Vector2<f64>,
    k: &Vector6<f64>,
    options: &DesignOptions,
) -> Option<Candidate> {
    let (arm, muscles) = (&model.arm, &model.muscles);
    let (l1, l2) = (arm.links[0].length, arm.links[1].length);
    let r = x.norm();
    if r < (l1 - l2).abs() + RIM_CLEARANCE || r > l1 + l2 - RIM_CLEARANCE {
        return None;
    }
    let theta = arm.inverse(x, model.branch).ok()?;
    muscles.check_pose(arm, &theta).ok()?;
    let null_space = NullSpace::at(&muscles.moment_arms(arm, &theta), &theta).ok()?;
    let v = null_space.internal_force(k);
    let within = (0..6).all(|j| {
        v[j] >= options.lower[j] - BOUND_TOLERANCE && v[j] <= options.upper[j] + BOUND_TOLERANCE
    });
    if !within {
        return None;
    }
    let tension = v.zip_zip_map(&options.lower, &options.upper, |v, lo, hi| v.clamp(lo, hi));
    let eigenvalue = least_eigenvalue(&stiffness(arm, muscles, &theta, &tension));
    (eigenvalue > 0.0 && eigenvalue >= options.min_stiffness).then_some(Candidate {
        tension,
        theta,
        point: *x,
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
    let pool = candidates(model, options)?;
    if pool.len() < options.count {
        return Err(CalibrationError::TooFewCandidates {
            found: pool.len(),
            needed: options.count,
            draws: DRAWS_PER_CANDIDATE * options.candidates,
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
