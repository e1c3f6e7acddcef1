//! The shaping problem validated and reduced to null-space coordinates
//! `v = B z`, `z ∈ R⁴` (`B` an orthonormal basis of `ker W(θd)`, so
//! `N(θd) = B Bᵀ`, Eq. 5): the form both solvers work on.

use nalgebra::{Matrix2, Vector2, Vector4, Vector6};

use super::drift::{self, ReducedDrift};
use super::{
    BASIS_TOLERANCE, Matrix2x4, Matrix6x4, OptimizerError, SYMMETRY_TOLERANCE, ShapingProblem,
    Stiffness, min_eigenvalue_2x2,
};

/// The stiffness requirement in null-space coordinates: with `v = B z` the
/// entries of `H(Bz) = [[a, b], [b, c]]` are linear, `a = αᵀz`, `b = βᵀz`,
/// `c = γᵀz`.
#[derive(Debug, Clone, Copy)]
pub(crate) struct ReducedStiffness {
    pub alpha: Vector4<f64>,
    pub beta: Vector4<f64>,
    pub gamma: Vector4<f64>,
    /// `k_min` [N·m/rad].
    pub k_min: f64,
    /// Hessian scale [m/rad] for relative tolerances: largest |entry| of any
    /// `∇²q_j`, or 1 if all vanish.
    pub scale: f64,
}

impl ReducedStiffness {
    /// `H(Bz)`.
    pub fn matrix(&self, z: &Vector4<f64>) -> Matrix2<f64> {
        let b = self.beta.dot(z);
        Matrix2::new(self.alpha.dot(z), b, b, self.gamma.dot(z))
    }

    /// `λ_min(H(Bz))`, concave in `z`.
    pub fn lambda_min(&self, z: &Vector4<f64>) -> f64 {
        min_eigenvalue_2x2(&self.matrix(z))
    }

    /// A supergradient of `λ_min(H(Bz))` in `z` (the gradient where the two
    /// eigenvalues differ): `∂λ/∂z = eᵀ (∂H/∂z) e` for the unit eigenvector
    /// `e` of `λ_min`.
    pub fn lambda_min_gradient(&self, z: &Vector4<f64>) -> Vector4<f64> {
        let h = self.matrix(z);
        let (a, b, c) = (h[(0, 0)], h[(0, 1)], h[(1, 1)]);
        // Eigenvector of the smaller eigenvalue at angle φ with
        // tan 2φ = 2b/(a − c), shifted by π/2 to the minimum.
        let phi = 0.5 * (2.0 * b).atan2(a - c) + std::f64::consts::FRAC_PI_2;
        let (s, co) = phi.sin_cos();
        self.alpha * (co * co) + self.beta * (2.0 * s * co) + self.gamma * (s * s)
    }
}

/// Validated problem in null-space coordinates `v = B z`, shared by both solvers.
#[derive(Debug, Clone)]
pub(crate) struct Reduced {
    /// `A_i = W(θ_i) B`.
    pub a: Vec<Matrix2x4>,
    /// `b_i = τ_d,i`.
    pub b: Vec<Vector2<f64>>,
    pub basis: Matrix6x4,
    pub lower: Vector6<f64>,
    pub upper: Vector6<f64>,
    /// Force scale (N) for relative tolerances: largest |bound|, at least 1.
    pub scale: f64,
    pub stiffness: Option<ReducedStiffness>,
    pub drift: Option<ReducedDrift>,
}

impl Reduced {
    /// Eq. (17) in null-space coordinates: `Σ_i ‖b_i − A_i z‖`.
    pub fn f(&self, z: &Vector4<f64>) -> f64 {
        self.a
            .iter()
            .zip(&self.b)
            .map(|(a, b)| (b - a * z).norm())
            .sum()
    }

    /// Bound rows whose basis row is numerically zero: `v_j ≡ 0` on the whole
    /// feasible subspace, so the row is a constant and must hold at 0.
    pub fn is_constant_row(&self, j: usize) -> bool {
        self.basis.row(j).norm() <= 1e-12
    }

    /// Constant rows decide feasibility on their own (`lower_j ≤ 0 ≤ upper_j`).
    pub fn check_constant_rows(&self) -> Result<(), OptimizerError> {
        let bad = (0..6)
            .any(|j| self.is_constant_row(j) && !(self.lower[j] <= 0.0 && 0.0 <= self.upper[j]));
        if bad { Err(self.infeasible()) } else { Ok(()) }
    }

    pub fn infeasible(&self) -> OptimizerError {
        OptimizerError::Infeasible {
            lower: self.lower.into(),
            upper: self.upper.into(),
        }
    }

    /// The error for "box feasible, but not stiff enough".
    pub fn stiffness_infeasible(&self, k_min: f64) -> OptimizerError {
        OptimizerError::StiffnessInfeasible {
            min_eigenvalue: k_min,
            lower: self.lower.into(),
            upper: self.upper.into(),
        }
    }

    /// The error for "box (and stiffness) feasible, but the drift too large".
    pub fn drift_infeasible(&self, max_ratio: f64) -> OptimizerError {
        OptimizerError::DriftInfeasible {
            max_ratio,
            lower: self.lower.into(),
            upper: self.upper.into(),
        }
    }
}

/// `values` of the problem input `field` all finite, or the flattened
/// index of the first that is not.
pub(super) fn check_finite<'a>(
    field: &'static str,
    values: impl IntoIterator<Item = &'a f64>,
) -> Result<(), OptimizerError> {
    match values.into_iter().position(|x| !x.is_finite()) {
        Some(index) => Err(OptimizerError::NonFinite { field, index }),
        None => Ok(()),
    }
}

/// Validates a problem (finiteness first, so no NaN reaches a solver) and
/// reduces it to null-space coordinates.
pub(crate) fn reduce(problem: &ShapingProblem) -> Result<Reduced, OptimizerError> {
    let n = problem.w_samples.len();
    if n != problem.tau_d.len() {
        return Err(OptimizerError::LengthMismatch {
            w_samples: n,
            tau_d: problem.tau_d.len(),
        });
    }
    if n == 0 {
        return Err(OptimizerError::EmptyProblem);
    }
    // Index = flattened position (12 entries per W, 2 per τ) so the caller can
    // locate the offending sample: sample = index / 12 or index / 2.
    check_finite("w_samples", problem.w_samples.iter().flat_map(|w| w.iter()))?;
    check_finite("tau_d", problem.tau_d.iter().flat_map(|t| t.iter()))?;
    check_finite("projector", problem.projector.iter())?;
    check_finite("null_basis", problem.null_basis.iter())?;
    check_finite("lower", problem.lower.iter())?;
    check_finite("upper", problem.upper.iter())?;
    for j in 0..6 {
        if problem.lower[j] > problem.upper[j] {
            return Err(OptimizerError::InvertedBounds {
                muscle: j,
                lower: problem.lower[j],
                upper: problem.upper[j],
            });
        }
    }
    let basis = problem.null_basis;
    let deviation = (basis.transpose() * basis - nalgebra::Matrix4::identity()).amax();
    if deviation > BASIS_TOLERANCE {
        return Err(OptimizerError::NullBasisNotOrthonormal {
            deviation,
            tolerance: BASIS_TOLERANCE,
        });
    }
    let deviation = (basis * basis.transpose() - problem.projector).amax();
    if deviation > BASIS_TOLERANCE {
        return Err(OptimizerError::ProjectorMismatch {
            deviation,
            tolerance: BASIS_TOLERANCE,
        });
    }
    let scale = problem.lower.amax().max(problem.upper.amax()).max(1.0);
    let stiffness = problem
        .stiffness
        .as_ref()
        .map(|st| reduce_stiffness(st, &basis))
        .transpose()?;
    let drift = problem
        .drift
        .as_ref()
        .map(|d| {
            let floor = problem.stiffness.as_ref().zip(stiffness.as_ref());
            drift::reduce_drift(d, floor, &basis, &problem.lower, &problem.upper)
        })
        .transpose()?;
    Ok(Reduced {
        a: problem.w_samples.iter().map(|w| w * basis).collect(),
        b: problem.tau_d.clone(),
        basis,
        lower: problem.lower,
        upper: problem.upper,
        scale,
        stiffness,
        drift,
    })
}

/// Validates a [`Stiffness`] and maps it to `z`: `a(z) = Σ_j (Bz)_j H_j,00`,
/// i.e. `α = Bᵀ [H_j,00]_j`, and likewise for `b`, `c`.
fn reduce_stiffness(st: &Stiffness, basis: &Matrix6x4) -> Result<ReducedStiffness, OptimizerError> {
    // Flattened index 4j + (column-major entry) locates muscle j.
    check_finite(
        "stiffness.hessians",
        st.hessians.iter().flat_map(|h| h.iter()),
    )?;
    check_finite("stiffness.min_eigenvalue", [&st.min_eigenvalue])?;
    if st.min_eigenvalue < 0.0 {
        return Err(OptimizerError::NegativeStiffness {
            min_eigenvalue: st.min_eigenvalue,
        });
    }
    for (muscle, h) in st.hessians.iter().enumerate() {
        let deviation = (h[(0, 1)] - h[(1, 0)]).abs();
        if deviation > SYMMETRY_TOLERANCE * h.amax() {
            return Err(OptimizerError::AsymmetricHessian {
                muscle,
                deviation,
                tolerance: SYMMETRY_TOLERANCE,
            });
        }
    }
    let entry = |k: usize, l: usize| {
        let per_muscle =
            Vector6::from_fn(|j, _| 0.5 * (st.hessians[j][(k, l)] + st.hessians[j][(l, k)]));
        basis.transpose() * per_muscle
    };
    let largest = st.hessians.iter().map(|h| h.amax()).fold(0.0, f64::max);
    Ok(ReducedStiffness {
        alpha: entry(0, 0),
        beta: entry(0, 1),
        gamma: entry(1, 1),
        k_min: st.min_eigenvalue,
        scale: if largest > 0.0 { largest } else { 1.0 },
    })
}

#[cfg(test)]
mod tests {
    use super::super::testkit::*;
    use super::super::{objective, stiffness_matrix};
    use super::*;

    #[test]
    fn objective_is_invariant_along_range_of_w_transpose() {
        // k_e and k_e + W(θd)ᵀ y give the same v, hence the same Eq. (17).
        let mut rng = Rng::new(7);
        let (lo, up) = paper_bounds();
        let p = realistic(&mut rng, 8, lo, up);
        let k = Vector6::from_fn(|_, _| rng.uniform(0.0, 500.0));
        // W(θd)ᵀ y spans the orthogonal complement of ker W(θd) = range(B).
        let y = Vector6::from_fn(|_, _| rng.uniform(-100.0, 100.0));
        let perp = y - p.projector * y;
        let f0 = objective(&p, &k);
        let f1 = objective(&p, &(k + perp));
        assert!((f0 - f1).abs() <= 1e-9 * f0.max(1.0), "{f0} vs {f1}");
        // And the reduced form agrees with Eq. (17).
        let r = reduce(&p).unwrap();
        let z = p.null_basis.transpose() * k;
        assert!((r.f(&z) - f0).abs() <= 1e-9 * f0.max(1.0));
    }

    #[test]
    fn validation_errors() {
        let mut rng = Rng::new(11);
        let (lo, up) = paper_bounds();
        let base = realistic(&mut rng, 5, lo, up);

        let mut p = base.clone();
        p.w_samples.clear();
        p.tau_d.clear();
        assert_eq!(reduce(&p).unwrap_err(), OptimizerError::EmptyProblem);

        let mut p = base.clone();
        p.tau_d.pop();
        assert!(matches!(
            reduce(&p).unwrap_err(),
            OptimizerError::LengthMismatch {
                w_samples: 5,
                tau_d: 4
            }
        ));

        let mut p = base.clone();
        p.tau_d[2][1] = f64::NAN;
        assert_eq!(
            reduce(&p).unwrap_err(),
            OptimizerError::NonFinite {
                field: "tau_d",
                index: 5
            }
        );

        let mut p = base.clone();
        p.w_samples[1][(0, 3)] = f64::INFINITY;
        assert!(matches!(
            reduce(&p).unwrap_err(),
            OptimizerError::NonFinite {
                field: "w_samples",
                ..
            }
        ));

        let mut p = base.clone();
        p.upper[4] = f64::NAN;
        assert_eq!(
            reduce(&p).unwrap_err(),
            OptimizerError::NonFinite {
                field: "upper",
                index: 4
            }
        );

        let mut p = base.clone();
        p.lower[3] = 600.0;
        let err = reduce(&p).unwrap_err();
        assert_eq!(
            err,
            OptimizerError::InvertedBounds {
                muscle: 3,
                lower: 600.0,
                upper: 500.0
            }
        );
        assert!(err.to_string().contains("muscle 3"));

        let mut p = base.clone();
        p.null_basis[(0, 0)] += 0.1;
        assert!(matches!(
            reduce(&p).unwrap_err(),
            OptimizerError::NullBasisNotOrthonormal { .. }
        ));

        let mut p = base;
        p.projector[(1, 2)] += 1e-3;
        assert!(matches!(
            reduce(&p).unwrap_err(),
            OptimizerError::ProjectorMismatch { .. }
        ));
    }

    #[test]
    fn closed_form_min_eigenvalue_and_gradient() {
        let mut rng = Rng::new(21);
        for _ in 0..200 {
            let (a, b, c) = (rng.normal(), rng.normal(), rng.normal());
            let h = Matrix2::new(a, b, b, c);
            let e = h.symmetric_eigenvalues();
            let reference = e[0].min(e[1]);
            assert!((min_eigenvalue_2x2(&h) - reference).abs() <= 1e-12 * (1.0 + h.norm()));
        }
        // ∇_z λ_min(H(Bz)) against central differences.
        let (lo, up) = paper_bounds();
        let p = realistic(&mut rng, 5, lo, up);
        let hessians = arm_hessians(&mut rng);
        let st = reduce_stiffness(
            &Stiffness {
                hessians,
                min_eigenvalue: 0.0,
            },
            &p.null_basis,
        )
        .unwrap();
        for _ in 0..50 {
            let z = Vector4::from_fn(|_, _| rng.uniform(-300.0, 300.0));
            let g = st.lambda_min_gradient(&z);
            let h = 1e-4;
            for c in 0..4 {
                let mut d = Vector4::zeros();
                d[c] = h;
                let fd = (st.lambda_min(&(z + d)) - st.lambda_min(&(z - d))) / (2.0 * h);
                assert!((fd - g[c]).abs() <= 1e-6, "{fd} vs {}", g[c]);
            }
            // And H(Bz) is Σ_j (Bz)_j ∇²q_j.
            let direct = stiffness_matrix(&hessians, &(p.null_basis * z));
            assert!((direct - st.matrix(&z)).amax() <= 1e-9 * (1.0 + direct.amax()));
        }
    }

    #[test]
    fn stiffness_validation_errors() {
        let mut rng = Rng::new(23);
        let (lo, up) = paper_bounds();
        let mut base = realistic(&mut rng, 5, lo, up);
        base.stiffness = Some(Stiffness {
            hessians: arm_hessians(&mut rng),
            min_eigenvalue: 0.5,
        });
        assert!(reduce(&base).unwrap().stiffness.is_some());
        let edit = |f: &dyn Fn(&mut Stiffness)| {
            let mut p = base.clone();
            f(p.stiffness.as_mut().unwrap());
            reduce(&p).unwrap_err()
        };
        assert_eq!(
            edit(&|s| s.hessians[2][(1, 1)] = f64::NAN),
            OptimizerError::NonFinite {
                field: "stiffness.hessians",
                index: 11
            }
        );
        assert_eq!(
            edit(&|s| s.min_eigenvalue = f64::INFINITY),
            OptimizerError::NonFinite {
                field: "stiffness.min_eigenvalue",
                index: 0
            }
        );
        let err = edit(&|s| s.min_eigenvalue = -0.1);
        assert_eq!(
            err,
            OptimizerError::NegativeStiffness {
                min_eigenvalue: -0.1
            }
        );
        assert!(err.to_string().contains("≥ 0"));
        let err = edit(&|s| s.hessians[4][(0, 1)] += 1e-3);
        assert!(
            matches!(err, OptimizerError::AsymmetricHessian { muscle: 4, .. }),
            "{err:?}"
        );
        // Round-off asymmetry is accepted (and symmetrised).
        let mut p = base.clone();
        let h = &mut p.stiffness.as_mut().unwrap().hessians[4];
        h[(0, 1)] *= 1.0 + 1e-13;
        assert!(reduce(&p).is_ok());
    }
}
