//! Second-order cone algebra of the dense interior-point method, for
//! SOC(m) blocks of any fixed dimension `m` and non-negative rays: the
//! J-norm, the Jordan product and its inverse, Nesterov–Todd scaling, the
//! largest step that stays in the cone, and the shift of a point into the
//! cone's interior.
//!
//! Every block of the shaping program has a small fixed dimension (SOC(3)
//! per sample and for the stiffness floor, SOC(5) for `‖z‖ ≤ s` of the
//! least-tension stage and for the drift bound's `‖R z‖ ≤ c κ`), so all of
//! it is closed form on `SVector<f64, M>`:
//! no factorisation, no allocation.

use nalgebra::{SMatrix, SVector, Vector3, Vector5};

/// `√(a² + b²)`: libm's `hypot` (overflow-safe, ~30 ns) dominated the
/// iteration; the values here are far from overflow, and an overflow would
/// only produce a non-finite merit, on which the fast path declines.
pub(super) fn norm2(a: f64, b: f64) -> f64 {
    (a * a + b * b).sqrt()
}

/// `‖x₁‖` of `x = (x₀, x₁)`.
fn tail_norm<const M: usize>(x: &SVector<f64, M>) -> f64 {
    x.iter().skip(1).map(|v| v * v).sum::<f64>().sqrt()
}

/// `√(x₀² − ‖x₁‖²)` for `x` in the interior of SOC(m), factored as
/// `(x₀ − ‖x₁‖)(x₀ + ‖x₁‖)` to limit cancellation; `None` outside.
pub(super) fn j_norm<const M: usize>(x: &SVector<f64, M>) -> Option<f64> {
    let r = tail_norm(x);
    let d = (x[0] - r) * (x[0] + r);
    (x[0] > r && d > 0.0).then(|| d.sqrt())
}

/// `J x` with `J = diag(1, −1, …, −1)`.
fn j<const M: usize>(x: &SVector<f64, M>) -> SVector<f64, M> {
    let mut y = -x;
    y[0] = x[0];
    y
}

/// `diag(0, 1, …, 1)`: the projection onto the tail `x₁`.
fn tail<const M: usize>() -> SMatrix<f64, M, M> {
    let mut d = SMatrix::<f64, M, M>::identity();
    d[(0, 0)] = 0.0;
    d
}

/// Nesterov–Todd scaling of one SOC(m) block: the symmetric `W` with
/// `W λ = W⁻¹ s` (`lh`, the scaled point): `W⁻¹`, and what the normal equations
/// need of `W⁻²` (never formed: its condition number exceeds double
/// precision near the optimum).
#[derive(Debug, Clone, Copy)]
pub(super) struct SocScaling<const M: usize> {
    pub(super) winv: SMatrix<f64, M, M>,
    pub(super) lh: SVector<f64, M>,
    /// `P`, the Schur complement of `(W⁻²)₀₀` in `W⁻²`, embedded in the
    /// full block (its row and column 0 are zero).
    pub(super) p: SMatrix<f64, M, M>,
    /// `W⁻²e₀ = W⁻¹(W⁻¹e₀)`.
    pub(super) v_e0: SVector<f64, M>,
    /// `(W⁻²)₀₀ = ‖W⁻¹e₀‖²`.
    pub(super) v00: f64,
}

/// The scaling of the sample and stiffness cones.
pub(super) type Soc3Scaling = SocScaling<3>;
/// The scaling of the least-tension stage's cone `‖z‖ ≤ s` and of the
/// drift bound's `‖R z‖ ≤ c κ`.
pub(super) type Soc5Scaling = SocScaling<5>;

impl<const M: usize> SocScaling<M> {
    /// `W = I` (the initial-point least-squares problems).
    pub(super) fn identity() -> Self {
        let mut e0 = SVector::<f64, M>::zeros();
        e0[0] = 1.0;
        SocScaling {
            winv: SMatrix::identity(),
            lh: e0,
            p: tail(),
            v_e0: e0,
            v00: 1.0,
        }
    }

    /// Vandenberghe (2010) §4.2 / CVXOPT's `compute_scaling`: with
    /// `s̄ = s/‖s‖_J`, `λ̄ = λ/‖λ‖_J`, `γ = √((1 + s̄ᵀλ̄)/2)`, the scaling point
    /// `w̄ = (s̄ + Jλ̄)/(2γ)` (`w̄ᵀJw̄ = 1`) and `β = (‖s‖_J/‖λ‖_J)^{1/2}`:
    /// `W² = β²(2w̄w̄ᵀ − J)` (so `W²λ = s`); its square root is
    /// `W = β(2vvᵀ − J)` with `v = (w̄ + e)/√(2(w̄₀ + 1))`, and
    /// `W⁻¹ = β⁻¹(2Jvvᵀ J − J)`. None of it depends on the dimension.
    pub(super) fn new(s: &SVector<f64, M>, l: &SVector<f64, M>) -> Option<Self> {
        let sn = j_norm(s)?;
        let ln = j_norm(l)?;
        let sb = s / sn;
        let lb = l / ln;
        let gamma = (0.5 * (1.0 + sb.dot(&lb))).sqrt();
        let wb = (sb + j(&lb)) / (2.0 * gamma);
        let beta = (sn / ln).sqrt();
        let mut v = wb;
        v[0] += 1.0;
        v /= (2.0 * (wb[0] + 1.0)).sqrt();
        let mut jm = -SMatrix::<f64, M, M>::identity();
        jm[(0, 0)] = 1.0;
        let w = (v * v.transpose() * 2.0 - jm) * beta;
        let jv = j(&v);
        let winv = (jv * jv.transpose() * 2.0 - jm) / beta;
        // Eliminating t from an epigraph cone needs the Schur complement of
        // V₀₀ = β⁻²(2w̄₀² − 1) in V = W⁻² = β⁻²(2Jw̄w̄ᵀJ − J),
        // `P = V₁₁ − V₁₀V₀₁/V₀₀`. Near the optimum w̄₀ grows like μ^{-1/2} and
        // the subtraction cancels catastrophically; in closed form
        // (w̄₀² − ‖w̄₁‖² = 1) it is `P = β⁻²((I − ŵŵᵀ) + ŵŵᵀ/(2w̄₀² − 1))`,
        // ŵ = w̄₁/‖w̄₁‖.
        let mut w1 = wb;
        w1[0] = 0.0;
        let r = w1.norm();
        let along = 1.0 / (2.0 * wb[0] * wb[0] - 1.0);
        let b2 = beta * beta;
        let p = if r > 0.0 {
            let u = w1 / r;
            (tail::<M>() + u * u.transpose() * (along - 1.0)) / b2
        } else {
            tail::<M>() / b2
        };
        let c = winv.column(0).into_owned();
        Some(SocScaling {
            winv,
            lh: w * l,
            p,
            v_e0: winv * c,
            v00: c.norm_squared(),
        })
    }
}

/// Jordan product of SOC(m): `u ∘ v = (uᵀv, u₀v₁ + v₀u₁)`.
pub(super) fn jordan<const M: usize>(u: &SVector<f64, M>, v: &SVector<f64, M>) -> SVector<f64, M> {
    let mut y = v * u[0] + u * v[0];
    y[0] = u.dot(v);
    y
}

/// Solves `λ ∘ q = r` for `λ` in the interior of SOC(m) (the arrow matrix
/// `[[λ₀, λ₁ᵀ], [λ₁, λ₀I]]` inverted in closed form).
pub(super) fn jordan_solve<const M: usize>(
    l: &SVector<f64, M>,
    r: &SVector<f64, M>,
) -> SVector<f64, M> {
    let n1 = tail_norm(l);
    let det = (l[0] - n1) * (l[0] + n1);
    let q0 = l.dot(&j(r)) / det;
    let mut q = (r - l * q0) / l[0];
    q[0] = q0;
    q
}

/// Largest `α` with `x + α d ∈ SOC(m)` for `x` interior (∞ if every α ≥ 0
/// works): `x` is mapped to the identity by a hyperbolic rotation (an
/// automorphism of the cone), after which the step is limited by
/// `1 + αρ₀ ≥ α‖ρ₁‖` (the formula of ECOS' line search).
pub(super) fn soc_max_step<const M: usize>(x: &SVector<f64, M>, d: &SVector<f64, M>) -> f64 {
    let Some(xn) = j_norm(x) else {
        return 0.0;
    };
    let xb = x / xn;
    let rho0 = xb.dot(&j(d)) / xn;
    let factor = (rho0 + d[0] / xn) / (xb[0] + 1.0);
    let mut r1 = d / xn - xb * factor;
    r1[0] = 0.0;
    let sigma = r1.norm() - rho0;
    if sigma > 0.0 {
        1.0 / sigma
    } else {
        f64::INFINITY
    }
}

/// Largest `α` with `x + α d ≥ 0` for `x > 0`.
pub(super) fn lp_max_step(x: f64, d: f64) -> f64 {
    if d < 0.0 { -x / d } else { f64::INFINITY }
}

/// Moves a point into the interior of `K` the way CVXOPT's initialisation
/// does: if `α = max_b(−λ_min(x_b)) ≥ −1e-8·max(1, ‖x‖)`, add `(1 + α) e`.
/// `soc5` is the least-tension stage's block, `drift` the drift bound's,
/// if any.
pub(super) fn shift_into_cone(
    lp: &mut [f64],
    soc: &mut [Vector3<f64>],
    soc5: Option<&mut Vector5<f64>>,
    drift: Option<&mut Vector5<f64>>,
) {
    let worst = lp
        .iter()
        .map(|&x| -x)
        .chain(soc.iter().map(|x| tail_norm(x) - x[0]))
        .chain(soc5.iter().map(|x| tail_norm(*x) - x[0]))
        .chain(drift.iter().map(|x| tail_norm(*x) - x[0]))
        .fold(f64::NEG_INFINITY, f64::max);
    let norm = (lp.iter().map(|x| x * x).sum::<f64>()
        + soc.iter().map(|x| x.norm_squared()).sum::<f64>()
        + soc5.iter().map(|x| x.norm_squared()).sum::<f64>()
        + drift.iter().map(|x| x.norm_squared()).sum::<f64>())
    .sqrt();
    if worst >= -1e-8 * norm.max(1.0) {
        let shift = 1.0 + worst;
        lp.iter_mut().for_each(|x| *x += shift);
        soc.iter_mut().for_each(|x| x[0] += shift);
        if let Some(x) = soc5 {
            x[0] += shift;
        }
        if let Some(x) = drift {
            x[0] += shift;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::optimizer::testkit::Rng;

    /// A random point of the interior of SOC(3) at relative depth `depth`.
    fn interior(rng: &mut Rng, depth: f64) -> Vector3<f64> {
        let (a, b) = (rng.normal(), rng.normal());
        let r = norm2(a, b);
        let scale = rng.uniform(0.1, 10.0);
        Vector3::new(r * (1.0 + depth), a, b) * scale
    }

    /// The scaling of `(s, λ)` and its `W`, checked: `W λ = W⁻¹ s = λ̂`.
    fn scaled<const M: usize>(
        s: &SVector<f64, M>,
        l: &SVector<f64, M>,
        depth: f64,
        trial: i32,
    ) -> (SocScaling<M>, SMatrix<f64, M, M>) {
        let sc = SocScaling::new(s, l).unwrap();
        let w = sc.winv.try_inverse().unwrap();
        let tol = 1e-9 / depth;
        assert!((w * l - sc.lh).norm() <= tol * sc.lh.norm(), "{trial}");
        assert!(
            (sc.winv * s - sc.lh).norm() <= tol * sc.lh.norm(),
            "{trial}"
        );
        (sc, w)
    }

    #[test]
    fn nt_scaling_identities() {
        let mut rng = Rng::new(31);
        for trial in 0..200 {
            // From well inside to close to the boundary.
            let depth = 10f64.powi(-(trial % 6));
            let s = interior(&mut rng, depth);
            let l = interior(&mut rng, depth);
            let (sc, w) = scaled(&s, &l, depth, trial);
            let tol = 1e-9 / depth;
            assert!((sc.winv - sc.winv.transpose()).amax() <= 1e-12 * sc.winv.amax());
            // W⁻¹ scales the J-norm uniformly (an automorphism up to β), so
            // it maps the cone onto itself: ‖W⁻¹x‖_J ‖Wx‖_J = ‖x‖_J².
            let x = interior(&mut rng, 0.5);
            let (a, b) = (j_norm(&(sc.winv * x)).unwrap(), j_norm(&(w * x)).unwrap());
            let jx = j_norm(&x).unwrap();
            assert!((a * b - jx * jx).abs() <= tol * jx * jx, "{trial}");
            // What the normal equations use of W⁻² = W⁻¹W⁻¹.
            let v = sc.winv * sc.winv;
            assert!((sc.v_e0 - v.column(0)).norm() <= 1e-12 * v.amax());
            assert!((sc.v00 - v[(0, 0)]).abs() <= 1e-12 * v.amax());
            if trial % 6 < 2 {
                // Well conditioned: the closed-form Schur complement equals
                // the one formed by subtraction.
                let direct = v.fixed_view::<2, 2>(1, 1).into_owned()
                    - v.fixed_view::<2, 1>(1, 0) * v.fixed_view::<1, 2>(0, 1) / v[(0, 0)];
                assert!(
                    (direct - sc.p.fixed_view::<2, 2>(1, 1)).amax() <= 1e-9 * v.amax(),
                    "{trial}"
                );
                assert_eq!(sc.p.row(0).amax(), 0.0);
            }
        }
    }

    #[test]
    fn jordan_solve_inverts_the_product() {
        let mut rng = Rng::new(32);
        for _ in 0..200 {
            let l = interior(&mut rng, 0.3);
            let r = Vector3::new(rng.normal(), rng.normal(), rng.normal());
            let q = jordan_solve(&l, &r);
            assert!((jordan(&l, &q) - r).norm() <= 1e-10 * (1.0 + r.norm()));
        }
        // The identity e = (1, 0, 0) is neutral.
        let u = Vector3::new(0.3, -1.0, 2.0);
        assert_eq!(jordan(&Vector3::new(1.0, 0.0, 0.0), &u), u);
    }

    #[test]
    fn max_step_reaches_the_boundary() {
        let mut rng = Rng::new(33);
        let mut limited = 0;
        for _ in 0..300 {
            let x = interior(&mut rng, 0.2);
            let d = Vector3::new(rng.normal(), rng.normal(), rng.normal()) * 5.0;
            let a = soc_max_step(&x, &d);
            if a.is_infinite() {
                // Every step stays inside: d itself is in the cone.
                assert!(d[0] >= norm2(d[1], d[2]) - 1e-12);
                continue;
            }
            limited += 1;
            let inside = x + d * (0.999 * a);
            assert!(inside[0] > norm2(inside[1], inside[2]));
            let edge = x + d * a;
            let gap = edge[0] - norm2(edge[1], edge[2]);
            assert!(gap.abs() <= 1e-9 * edge.norm(), "{gap}");
        }
        assert!(limited > 100);
        assert_eq!(lp_max_step(2.0, -4.0), 0.5);
        assert!(lp_max_step(2.0, 1.0).is_infinite());
    }

    /// The SOC(5) block of the least-tension stage: the same identities.
    #[test]
    fn soc5_scaling_and_jordan_identities() {
        let mut rng = Rng::new(34);
        for trial in 0..200 {
            let depth = 10f64.powi(-(trial % 5));
            let point = |rng: &mut Rng| {
                let tail =
                    Vector5::new(0.0, rng.normal(), rng.normal(), rng.normal(), rng.normal());
                let mut x = tail * rng.uniform(0.1, 10.0);
                x[0] = x.norm() * (1.0 + depth);
                x
            };
            let (s, l) = (point(&mut rng), point(&mut rng));
            let (sc, _) = scaled(&s, &l, depth, trial);
            let v = sc.winv * sc.winv;
            assert!((sc.v_e0 - v.column(0)).norm() <= 1e-12 * v.amax());
            if trial % 5 < 2 {
                let direct = v - v.column(0) * v.row(0) / v[(0, 0)];
                assert!((direct - sc.p).amax() <= 1e-9 * v.amax(), "{trial}");
            }
            let r = Vector5::new(rng.normal(), rng.normal(), rng.normal(), rng.normal(), 0.5);
            let q = jordan_solve(&l, &r);
            assert!((jordan(&l, &q) - r).norm() <= 1e-9 * (1.0 + r.norm()) / depth);
            let d = point(&mut rng) - s * 3.0;
            let a = soc_max_step(&s, &d);
            if a.is_infinite() {
                continue;
            }
            let edge = s + d * a;
            assert!(j_norm(&(s + d * (0.999 * a))).is_some());
            assert!(
                (edge[0] - tail_norm(&edge)).abs() <= 1e-9 * edge.norm(),
                "{trial}"
            );
        }
    }
}
