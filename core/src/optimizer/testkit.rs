//! Deterministic synthetic problems for the optimiser tests.

use super::*;
use nalgebra::Matrix2;
use nalgebra::SymmetricEigen;

/// Options of the first stage alone: the optimality tests (certified
/// gap, weak duality, agreement between solvers) are about the Eq. (17)
/// optimum, which the least-tension stage leaves by design.
pub fn first_stage_socp() -> SocpOptions {
    SocpOptions {
        least_tension: false,
        ..SocpOptions::default()
    }
}

/// [`first_stage_socp`] for Nelder–Mead.
pub fn first_stage_nm() -> NelderMeadOptions {
    NelderMeadOptions {
        least_tension: false,
        ..NelderMeadOptions::default()
    }
}

/// SplitMix64: tiny, deterministic, good enough for test data.
pub struct Rng(u64);

impl Rng {
    pub fn new(seed: u64) -> Self {
        Rng(seed)
    }
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in [lo, hi).
    pub fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        let u = (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64;
        lo + (hi - lo) * u
    }
    pub fn normal(&mut self) -> f64 {
        // Box–Muller.
        let u1 = self.uniform(f64::MIN_POSITIVE, 1.0);
        let u2 = self.uniform(0.0, 1.0);
        (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
    }
}

/// Orthonormal basis of ker W and the projector I − W⁺W, from the
/// eigen-decomposition of the projector (eigenvalues 1 on the kernel).
pub fn null_space(w: &Matrix2x6) -> (Matrix6<f64>, Matrix6x4) {
    let pinv = w.pseudo_inverse(1e-12).expect("pseudo-inverse");
    let p = Matrix6::identity() - pinv * w;
    let p = (p + p.transpose()) * 0.5;
    let eig = SymmetricEigen::new(p);
    let mut idx: Vec<usize> = (0..6).collect();
    idx.sort_by(|&a, &b| eig.eigenvalues[b].total_cmp(&eig.eigenvalues[a]));
    let mut basis = Matrix6x4::zeros();
    for (c, &k) in idx.iter().take(4).enumerate() {
        basis.set_column(c, &eig.eigenvectors.column(k));
    }
    (basis * basis.transpose(), basis)
}

/// Arm-like W: muscles 1–2 act on the shoulder, 3–4 on the elbow, 5–6 are
/// biarticular; flexors positive, extensors negative; moment arms in
/// [0.01, 0.03] m.
pub fn arm_w(rng: &mut Rng) -> Matrix2x6 {
    let mut w = Matrix2x6::zeros();
    let pattern = [
        [1.0, -1.0, 0.0, 0.0, 1.0, -1.0],
        [0.0, 0.0, 1.0, -1.0, 1.0, -1.0],
    ];
    for r in 0..2 {
        for c in 0..6 {
            w[(r, c)] = pattern[r][c] * rng.uniform(0.01, 0.03);
        }
    }
    w
}

/// Realistic problem: W(θ_i) a ±30 % perturbation of W(θd), torques of
/// 1–10 N·m in random directions, bounds [0, 500] N unless given.
pub fn realistic(
    rng: &mut Rng,
    n: usize,
    lower: Vector6<f64>,
    upper: Vector6<f64>,
) -> ShapingProblem {
    let wd = arm_w(rng);
    let (projector, null_basis) = null_space(&wd);
    let mut w_samples = Vec::with_capacity(n);
    let mut tau_d = Vec::with_capacity(n);
    for _ in 0..n {
        let w = wd.map(|x| x * rng.uniform(0.7, 1.3));
        w_samples.push(w);
        let mag = rng.uniform(1.0, 10.0);
        let ang = rng.uniform(0.0, 2.0 * std::f64::consts::PI);
        tau_d.push(Vector2::new(mag * ang.cos(), mag * ang.sin()));
    }
    ShapingProblem {
        w_samples,
        tau_d,
        projector,
        null_basis,
        lower,
        upper,
        stiffness: None,
        drift: None,
    }
}

pub fn paper_bounds() -> (Vector6<f64>, Vector6<f64>) {
    (Vector6::zeros(), Vector6::repeat(500.0))
}

/// A strictly positive internal force in ker W(θd): N p for random p,
/// resampled until it lies inside [margin, 500 − margin].
pub fn interior_internal_force(rng: &mut Rng, p: &ShapingProblem, margin: f64) -> Vector6<f64> {
    loop {
        let q = Vector6::from_fn(|_, _| rng.uniform(100.0, 400.0));
        let v = p.projector * q;
        if v.iter().all(|&x| x > margin && x < 500.0 - margin) {
            return v;
        }
    }
}

/// Length Hessians `∇²q_j` [m/rad] shaped like an arm's: entry (k, l) is
/// non-zero only if muscle j crosses joints k and l (the pattern of
/// [`arm_w`]), magnitudes log-uniform in [0.001, 0.05] m/rad, each entry
/// negative with probability 0.4 so that many unconstrained optima are
/// unstable.
pub fn arm_hessians(rng: &mut Rng) -> [Matrix2<f64>; 6] {
    let crosses = [
        [true, false],
        [true, false],
        [false, true],
        [false, true],
        [true, true],
        [true, true],
    ];
    let entry = |rng: &mut Rng| {
        let mag = (rng.uniform(0.001f64.ln(), 0.05f64.ln())).exp();
        if rng.uniform(0.0, 1.0) < 0.4 {
            -mag
        } else {
            mag
        }
    };
    std::array::from_fn(|j| {
        let c = crosses[j];
        let d0 = if c[0] { entry(rng) } else { 0.0 };
        let d1 = if c[1] { entry(rng) } else { 0.0 };
        let o = if c[0] && c[1] { entry(rng) } else { 0.0 };
        Matrix2::new(d0, o, o, d1)
    })
}

/// `count` attempts at internal forces inside the box (rejection sampling
/// of `N q`, `q` uniform in the box); returns the feasible ones.
pub fn feasible_points(rng: &mut Rng, p: &ShapingProblem, count: usize) -> Vec<Vector6<f64>> {
    (0..count)
        .filter_map(|_| {
            let q = Vector6::from_fn(|j, _| rng.uniform(p.lower[j], p.upper[j]));
            let v = p.projector * q;
            (max_violation(p, &v) <= 0.0).then_some(v)
        })
        .collect()
}

/// A problem whose stiffness requirement is *active*: `k_min` halfway
/// between `max(0, λ_min)` at the unconstrained optimum and the stiffest
/// of many sampled box-feasible points (so it is attainable). Also returns
/// the unconstrained solution and the sampled points. `None` when no
/// sample is stiffer than the unconstrained optimum.
pub fn active_stiffness_problem(
    rng: &mut Rng,
    k: usize,
) -> Option<(ShapingProblem, Solution, Vec<Vector6<f64>>)> {
    let (lo, mut up) = paper_bounds();
    if k % 4 == 3 {
        // Tighter box: bounds and stiffness active together.
        up = Vector6::repeat(300.0);
    }
    let mut p = realistic(rng, 4 + k % 12, lo, up);
    let free = super::solve_socp(&p, &super::SocpOptions::default()).ok()?;
    let hessians = arm_hessians(rng);
    let lam = |v: &Vector6<f64>| min_eigenvalue_2x2(&stiffness_matrix(&hessians, v));
    let points = feasible_points(rng, &p, 4000);
    let best = points.iter().map(lam).fold(f64::NEG_INFINITY, f64::max);
    let floor = lam(&free.v).max(0.0);
    if best.is_nan() || best <= floor + 1e-3 {
        return None;
    }
    p.stiffness = Some(Stiffness {
        hessians,
        min_eigenvalue: floor + 0.5 * (best - floor),
    });
    Some((p, free, points))
}

/// Problems whose bounds are active at the optimum in many cases: the
/// paper's [0, 500] for every third one, otherwise a per-muscle box.
pub fn cross_check_problem(rng: &mut Rng, k: usize) -> ShapingProblem {
    let (lo, up) = paper_bounds();
    let n = 3 + k % 17;
    let mut p = realistic(rng, n, lo, up);
    if k.is_multiple_of(3) {
        return p;
    }
    // Per-muscle box around a known internal force: never empty, and
    // narrow enough (1–30 N above it in every other problem) that the
    // optimum sits on several faces.
    let vf = interior_internal_force(rng, &p, 1.0);
    let width = if k % 3 == 1 { 30.0 } else { 150.0 };
    for j in 0..6 {
        p.lower[j] = (vf[j] - rng.uniform(0.0, 1.0) * vf[j]).max(0.0);
        p.upper[j] = vf[j] + rng.uniform(1.0, width);
    }
    if k % 3 == 1 {
        // Large torques: the unconstrained fit wants forces beyond the box.
        for t in &mut p.tau_d {
            *t *= 4.0;
        }
    }
    p
}

/// The shaping problem of a shaped request (the paper's nine presets,
/// docs/model.md §16, `crate::scenarios`, or any request with scalar
/// bounds and the request's arm, by default the paper's), built as the
/// planner builds it.
pub fn preset_problem(req: &musculoplan_api::PlanRequest) -> ShapingProblem {
    use crate::internal_force::NullSpace;
    use crate::planner::Model;
    use crate::trajectory::DesiredPath;
    use musculoplan_api::Bound;
    let model = Model::from_spec(req.arm.as_ref()).expect("a valid arm");
    let (arm, muscles, branch) = (&model.arm, &model.muscles, model.branch);
    let goal = Vector2::from(req.goal);
    let theta_d = arm.inverse(&goal, branch).unwrap();
    let ns = NullSpace::at(&muscles.moment_arms(arm, &theta_d), &theta_d).unwrap();
    let path = DesiredPath::cubic(Vector2::from(req.start), goal, req.arrival_time);
    let samples = path.samples(arm, branch, req.samples as usize).unwrap();
    let (Bound::Scalar(lo), Bound::Scalar(up)) = (&req.v_min, &req.v_max) else {
        panic!("scalar bounds only");
    };
    ShapingProblem {
        w_samples: samples
            .iter()
            .map(|x| muscles.moment_arms(arm, &x.theta))
            .collect(),
        tau_d: samples.iter().map(|x| x.torque).collect(),
        projector: ns.projector,
        null_basis: ns.basis,
        lower: Vector6::repeat(*lo),
        upper: Vector6::repeat(*up),
        stiffness: req.min_stiffness.map(|k| Stiffness {
            hessians: muscles.length_hessians(arm, &theta_d),
            min_eigenvalue: k,
        }),
        drift: None,
    }
}

/// Goal E of Table 3 on the paper's arm, built as the planner does:
/// start [−0.2, 0.3], goal [−0.306, 0.194], T = 1.4 s, n = 4, [0, 500] N
/// (the `table3-e` preset), with the given stiffness floor.
pub fn goal_e_problem(min_stiffness: Option<f64>) -> ShapingProblem {
    let mut req = crate::scenarios::get("table3-e").expect("table3-e preset");
    req.min_stiffness = min_stiffness;
    preset_problem(&req)
}
