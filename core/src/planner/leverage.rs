//! Every muscle must act on the joints it crosses, and the muscles about
//! each joint must be able to make the goal stiff (docs/model.md §17,
//! "Validation rules"). An arm or plant that fails either rule is refused,
//! naming a muscle.
//!
//! A muscle's hold on joint `k` at pose `θ` is its length's first and
//! second derivative in `θ_k`: the moment arm `|∂q_j/∂θ_k|` (`W`, Eq. 2),
//! its torque per newton, and the curvature `|∂²q_j/∂θ_k²|`, its share of
//! the stiffness `H(v) = Σ_j v_j ∇²q_j` (§8) per newton. For an end
//! rotating about the joint at a distance `a`, with the wire's other end a
//! distance `o` from the joint, the moment arm vanishes where the wire
//! passes through the joint, but then the curvature is `a·|a/q ± 1|`,
//! of the order of `a`; both vanish only when `a → 0` or `o → 0`: an
//! attachment on the joint's centre, where the muscle pulls with neither
//! torque nor stiffness about it, at any tension. That is the collapsed
//! arm a calibration can return (every insertion at the joint centres),
//! whose goal the planner would otherwise call stable at λ_min ≈ 1e-16.
//!
//! The stiffness about joint `k` bounds the goal's: `λ_min(H(v)) ≤
//! e_kᵀ H(v) e_k = Σ_j v_j (∇²q_j)_kk`, and within the bounds `0 ≤ v ≤
//! v_max` its size is at most the joint's capacity `C_k = Σ_j v_max,j ·
//! |(∇²q_j)_kk|` (the sum over the muscles crossing joint `k`). A joint
//! whose capacity is below [`MIN_CAPACITY_FRACTION`] of the default
//! stiffness floor cannot be held stiffly by any tension the request
//! allows. (A capacity made of negative curvatures is not refused: such a
//! goal is unstable at every tension, and the plan reports it so, §8.)

use nalgebra::{Matrix2, Matrix2x6, Vector2};

use super::model::Model;
use crate::error::{Error, ModelError, Num};
use crate::muscles::Arrangement;

/// The limit of a muscle's hold, as a fraction of link 1's length: a
/// muscle whose moment arm and curvature about a joint it crosses are both
/// below `MIN_LEVER_FRACTION · l1` (0.315 mm on Table 1's arm) is refused.
/// The default arrangement's ends sit at least 22 mm (`0.07 l1`) from the
/// joints they rotate about, and its smallest hold anywhere in the
/// reachable workspace is 14.8 mm, 47 times the limit; below it a muscle adds at
/// most `v_max · 1e-3 l1` of stiffness (0.16 N m/rad at 500 N, a third of
/// the default floor `min_stiffness` 0.5 N m/rad) and its torque has no
/// lever to speak of.
pub const MIN_LEVER_FRACTION: f64 = 1e-3;

/// The least capacity `C_k` (module docs) of a joint at the goal, as a
/// fraction of the default floor `min_stiffness` 0.5 N m/rad: below
/// 0.005 N m/rad no tension within the bounds gives the goal a stiffness
/// of even a hundredth of the floor. The default arm has at least
/// 6.19 mm per newton of `v_max` about each joint anywhere in its reachable
/// workspace (both elbow branches): 3.1 N m/rad at the default `v_max`
/// 500 N, over 600 times this limit, and still above it at 1 N.
pub const MIN_CAPACITY_FRACTION: f64 = 1e-2;

/// The default stiffness floor `min_stiffness` [N m/rad] (§12).
fn default_floor() -> f64 {
    musculoplan_api::PlanRequest::new([0.0; 2], [0.0; 2])
        .min_stiffness
        .unwrap_or_default()
}

/// The joints by name, for a message.
const JOINTS: [&str; 2] = ["shoulder (θ1)", "elbow (θ2)"];

/// Both rules of the module at `theta` with the tension bounds `upper`
/// (`v_max` \[N\]), or an [`ErrorCode::InvalidArrangement`] naming
/// `prefix.muscles[j]` (`arm` or `plant`); `pose` says which pose it is
/// (`the goal`).
///
/// [`ErrorCode::InvalidArrangement`]: crate::error::ErrorCode::InvalidArrangement
pub(super) fn check(
    model: &Model,
    theta: &Vector2<f64>,
    upper: &[f64; 6],
    prefix: &str,
    pose: &str,
) -> Result<(), Error> {
    let (arm, muscles) = (&model.arm, &model.muscles);
    let h = muscles.length_hessians(arm, theta);
    let at = format!("{pose} θ = [{:.4}, {:.4}]", theta[0], theta[1]);
    hold(model, &muscles.moment_arms(arm, theta), &h, &at)
        .and_then(|()| capacity(muscles, &h, upper, &at))
        .map_err(|(muscle, reason)| {
            let e = ModelError::InvalidMuscle { muscle, reason };
            Error::model(format!("{prefix}.muscles[{muscle}]"), &e)
        })
}

/// A refused muscle and why.
type Refusal = (usize, String);

/// The joints muscle `j` crosses: those between its origin's body and its
/// insertion's.
fn crossed(muscles: &Arrangement, j: usize) -> std::ops::Range<usize> {
    let m = &muscles.muscles[j];
    m.origin.body as usize..m.insertion.body as usize
}

/// Each muscle holds every joint it crosses (the module's first rule),
/// from the moment arms `w` and length Hessians `h` at the pose `at`.
fn hold(model: &Model, w: &Matrix2x6<f64>, h: &[Matrix2<f64>; 6], at: &str) -> Result<(), Refusal> {
    let limit = MIN_LEVER_FRACTION * model.arm.links[0].length;
    for j in 0..6 {
        for k in crossed(&model.muscles, j) {
            let (lever, curvature) = (w[(k, j)].abs(), h[j][(k, k)].abs());
            if lever < limit && curvature < limit {
                let reason = format!(
                    "has no hold on the {joint} at {at}: its moment arm |∂q/∂θ{n}| = {} m and \
                     its stiffness per newton |∂²q/∂θ{n}²| = {} m are both below {} m \
                     ({MIN_LEVER_FRACTION} × link 1's length): an attachment sits on the joint's \
                     centre, so the muscle pulls with neither torque nor stiffness about it",
                    Num(lever),
                    Num(curvature),
                    Num(limit),
                    joint = JOINTS[k],
                    n = k + 1,
                );
                return Err((j, reason));
            }
        }
    }
    Ok(())
}

/// Each joint's capacity `C_k` (the module's second rule) with the bounds
/// `upper` is at least [`MIN_CAPACITY_FRACTION`] of the default floor; the
/// refusal names the crossing muscle with the least share.
fn capacity(
    muscles: &Arrangement,
    h: &[Matrix2<f64>; 6],
    upper: &[f64; 6],
    at: &str,
) -> Result<(), Refusal> {
    let limit = MIN_CAPACITY_FRACTION * default_floor();
    for (k, joint) in JOINTS.iter().enumerate() {
        let shares: Vec<(usize, f64)> = (0..6)
            .filter(|&j| crossed(muscles, j).contains(&k))
            .map(|j| (j, upper[j] * h[j][(k, k)].abs()))
            .collect();
        let total: f64 = shares.iter().map(|&(_, s)| s).sum();
        if total >= limit {
            continue;
        }
        let Some(&(weakest, _)) = shares.iter().min_by(|a, b| a.1.total_cmp(&b.1)) else {
            continue;
        };
        let listed: Vec<String> = shares
            .iter()
            .map(|&(j, s)| format!("m{} {}", j + 1, Num(s)))
            .collect();
        let reason = format!(
            "leaves the {joint} without stiffness at {at}: the muscles crossing it can change \
             its stiffness by at most Σ v_max·|∂²q/∂θ{n}²| = {} N·m/rad ({}), below {} N·m/rad \
             ({MIN_CAPACITY_FRACTION} × the default min_stiffness), so no tension within v_max \
             holds the goal; move their attachments off the joint, or raise v_max",
            Num(total),
            listed.join(", "),
            Num(limit),
            n = k + 1,
        );
        return Err((weakest, reason));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::arm::ElbowBranch;
    use crate::error::ErrorCode;
    use crate::muscles::Body;
    use musculoplan_api::{Method, PlanRequest, Simulate};

    /// Every pose of the reachable annulus on both elbow branches (a polar
    /// grid from 2 mm inside the inner rim to 2 mm inside the outer).
    fn workspace(model: &Model) -> Vec<Vector2<f64>> {
        let (l1, l2) = (model.arm.links[0].length, model.arm.links[1].length);
        let (inner, outer) = ((l1 - l2).abs() + 2e-3, l1 + l2 - 2e-3);
        let mut poses = Vec::new();
        for branch in [ElbowBranch::Positive, ElbowBranch::Negative] {
            for i in 0..=40 {
                let r = inner + (outer - inner) * i as f64 / 40.0;
                for a in 0..180 {
                    let phi = std::f64::consts::TAU * a as f64 / 180.0;
                    let x = Vector2::new(r * phi.cos(), r * phi.sin());
                    poses.extend(model.arm.inverse(&x, branch));
                }
            }
        }
        poses
    }

    /// The smallest hold `max(|W_kj|, |∇²q_j|_kk)` of any muscle on any
    /// joint it crosses, over the workspace.
    fn weakest_hold(model: &Model) -> f64 {
        let mut weakest = f64::INFINITY;
        for theta in workspace(model) {
            let w = model.muscles.moment_arms(&model.arm, &theta);
            let h = model.muscles.length_hessians(&model.arm, &theta);
            for j in 0..6 {
                for k in crossed(&model.muscles, j) {
                    weakest = weakest.min(w[(k, j)].abs().max(h[j][(k, k)].abs()));
                }
            }
        }
        weakest
    }

    /// The smallest capacity `C_k` per newton of `v_max` (every bound
    /// 1 N) of either joint over the workspace \[m\].
    fn weakest_capacity(model: &Model) -> f64 {
        let mut weakest = f64::INFINITY;
        for theta in workspace(model) {
            let h = model.muscles.length_hessians(&model.arm, &theta);
            for k in 0..2 {
                let c: f64 = (0..6)
                    .filter(|&j| crossed(&model.muscles, j).contains(&k))
                    .map(|j| h[j][(k, k)].abs())
                    .sum();
                weakest = weakest.min(c);
            }
        }
        weakest
    }

    #[test]
    fn the_default_arm_holds_every_joint_everywhere_with_a_wide_margin() {
        let model = Model::paper();
        let limit = MIN_LEVER_FRACTION * model.arm.links[0].length;
        let weakest = weakest_hold(&model);
        // 14.8 mm, 47 times the limit (as documented).
        assert!((weakest - 14.8e-3).abs() < 0.05e-3, "{weakest}");
        assert!(weakest > 40.0 * limit, "{weakest} vs {limit}");
    }

    #[test]
    fn a_muscle_inserted_on_its_joint_is_refused_by_name() {
        // m3's insertion on the elbow's centre: no moment arm and no
        // curvature about the elbow, at every pose.
        let mut model = Model::paper();
        model.muscles.muscles[2].insertion.at = Vector2::new(1e-7, -2e-7);
        assert_eq!(model.muscles.muscles[2].insertion.body, Body::Link2);
        let theta = Vector2::new(1.0, 1.2);
        let e = check(&model, &theta, &[500.0; 6], "plant", "the goal").unwrap_err();
        assert_eq!(e.code, ErrorCode::InvalidArrangement);
        assert_eq!(e.field.as_deref(), Some("plant.muscles[2]"));
        assert!(e.message.contains("elbow"), "{}", e.message);
        assert!(e.message.contains("below 0.000315 m"), "{}", e.message);
        // 1 mm from the centre it holds the joint again.
        model.muscles.muscles[2].insertion.at = Vector2::new(1e-3, 0.0);
        assert_eq!(
            check(&model, &theta, &[500.0; 6], "plant", "the goal"),
            Ok(())
        );
    }

    #[test]
    fn the_default_arm_can_stiffen_both_joints_everywhere_at_the_default_v_max() {
        let model = Model::paper();
        let limit = MIN_CAPACITY_FRACTION * default_floor();
        assert_eq!(limit, 5e-3);
        let per_newton = weakest_capacity(&model);
        // 6.19 mm per newton (as documented).
        assert!((per_newton - 6.19e-3).abs() < 0.005e-3, "{per_newton}");
        // At the default 500 N, over 600 times the limit; at 1 N still
        // above it.
        assert!(500.0 * per_newton > 3.0, "{per_newton}");
        assert!(per_newton > limit, "{per_newton}");
    }

    #[test]
    fn a_v_max_too_small_to_stiffen_a_joint_is_refused_by_name() {
        let model = Model::paper();
        let theta = Vector2::new(1.0, 1.2);
        assert_eq!(
            check(&model, &theta, &[500.0; 6], "arm", "the goal"),
            Ok(())
        );
        // 1 mN on every muscle: the moment arms are the default's, but no
        // tension within the bounds can stiffen the goal.
        let e = check(&model, &theta, &[1e-3; 6], "arm", "the goal").unwrap_err();
        assert_eq!(e.code, ErrorCode::InvalidArrangement);
        assert!(
            e.field.as_deref().unwrap().starts_with("arm.muscles["),
            "{e:?}"
        );
        assert!(e.message.contains("without stiffness"), "{}", e.message);
        assert!(e.message.contains("raise v_max"), "{}", e.message);
    }

    #[test]
    fn a_collapsed_arm_never_plans_either_as_the_arm_or_as_the_plant() {
        // Every insertion on its body's frame origin (the joint centres):
        // no moment arms, no stiffness about the joints they turn with.
        let mut collapsed = crate::planner::defaults();
        for m in collapsed.muscles.as_mut().unwrap() {
            m.insertion.at = [0.0, 0.0];
        }
        for method in [Method::Conventional, Method::Shaped, Method::Tracking] {
            let mut req = PlanRequest::new([0.2, 0.4], [-0.2, 0.2]);
            req.method = method;
            req.simulate = Some(Simulate::Enabled(false));
            req.arm = Some(collapsed.clone());
            let e = crate::planner::plan(&req).unwrap_err();
            assert_eq!(e.code, ErrorCode::InvalidArrangement, "{e:?}");
            assert_eq!(e.field.as_deref(), Some("arm.muscles[0]"), "{e:?}");
            req.arm = None;
            req.plant = Some(collapsed.clone());
            let e = crate::planner::plan(&req).unwrap_err();
            assert_eq!(e.field.as_deref(), Some("plant.muscles[0]"), "{e:?}");
        }
    }
}
