//! Muscular internal force (Eqs. 4–5, 10–12): the part of the tension that
//! produces no joint torque at the goal, `v = (I₆ − W(θd)⁺W(θd)) k_e`.

use nalgebra::{Matrix6, SMatrix, Vector2, Vector6};

use crate::error::ModelError;
use crate::muscles::Matrix2x6;

/// Orthonormal basis of the 4-dimensional null space of `W(θd)`.
pub type Matrix6x4 = SMatrix<f64, 6, 4>;

/// Singular values below this fraction of the largest are treated as zero
/// in the pseudo-inverse (and make the goal rank-deficient).
pub const RANK_TOLERANCE: f64 = 1e-9;

/// The arbitrary vector of the conventional PTP method, Eq. (28).
pub fn conventional_k_e() -> Vector6<f64> {
    Vector6::repeat(50.0)
}

/// The null-space projector of the goal pose and an orthonormal basis of
/// its range.
#[derive(Debug, Clone, PartialEq)]
pub struct NullSpace {
    /// `N(θd) = I₆ − W(θd)⁺W(θd)` (Eq. 5): symmetric and idempotent.
    pub projector: Matrix6<f64>,
    /// `B` with `BᵀB = I₄`, `N = BBᵀ`, `W(θd)B = 0`.
    pub basis: Matrix6x4,
}

impl NullSpace {
    /// Builds `N(θd)` from `W(θd)` by an SVD of `W(θd)ᵀ`, whose left
    /// singular vectors span the row space; the basis completes them to an
    /// orthonormal frame of R⁶. `theta` only labels the error.
    pub fn at(w: &Matrix2x6, theta: &Vector2<f64>) -> Result<Self, ModelError> {
        if !w.iter().all(|x| x.is_finite()) {
            return Err(ModelError::NonFinite { what: "W(θd)" });
        }
        // Full eigen-decomposition of WᵀW (6×6, symmetric) gives all six
        // right singular vectors at once; eigenvalues are σ².
        let eig = (w.transpose() * w).symmetric_eigen();
        let mut order: [usize; 6] = std::array::from_fn(|i| i);
        order.sort_by(|&a, &b| eig.eigenvalues[b].total_cmp(&eig.eigenvalues[a]));
        let s_max = eig.eigenvalues[order[0]].max(0.0).sqrt();
        let s_min = eig.eigenvalues[order[1]].max(0.0).sqrt();
        if s_max == 0.0 || s_min <= RANK_TOLERANCE * s_max {
            return Err(ModelError::RankDeficient {
                theta: [theta[0], theta[1]],
                sigma_min: s_min,
            });
        }
        // N = I − QQᵀ with Wᵀ = QR (Householder): Q has orthonormal columns
        // to rounding, so N is idempotent to a few ε and W N = Rᵀ(Qᵀ − QᵀQQᵀ)
        // vanishes to ε‖W‖, at every pose. The textbook I − W⁺W inherits the
        // accuracy of the SVD behind W⁺, and nalgebra's SVD of some 2×6
        // moment-arm matrices stops with a reconstruction error of 1e-11
        // relative (whatever their conditioning: κ ≤ 3 at the worst such
        // pose found), which left N idempotent only to 4e-12.
        // QQᵀ sums the same products in the same order for (i, j) and
        // (j, i), so N is exactly symmetric.
        let q = w.transpose().qr().q();
        let projector = Matrix6::identity() - q * q.transpose();
        let mut basis = Matrix6x4::from_fn(|r, c| eig.eigenvectors[(r, order[c + 2])]);
        // One Gram–Schmidt pass through N cleans the basis to the same
        // precision as the projector.
        for c in 0..4 {
            let mut col = projector * basis.column(c);
            for p in 0..c {
                let prev = basis.column(p).into_owned();
                col -= prev * prev.dot(&col);
            }
            let norm = col.norm();
            basis.set_column(c, &(col / norm));
        }
        Ok(NullSpace { projector, basis })
    }

    /// The internal force `v = N(θd) k_e`, Eq. (5); used as the constant
    /// tension command `α = v` (Eqs. 10–11).
    pub fn internal_force(&self, k_e: &Vector6<f64>) -> Vector6<f64> {
        self.projector * k_e
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::arm::{Arm, ElbowBranch};
    use crate::muscles::Arrangement;

    fn goals() -> Vec<Vector2<f64>> {
        let mut g = vec![Vector2::new(-0.2, 0.2)];
        for (x, y) in [
            (-0.094, 0.406),
            (-0.200, 0.450),
            (-0.306, 0.406),
            (-0.350, 0.300),
            (-0.306, 0.194),
            (-0.200, 0.150),
            (-0.094, 0.194),
            (-0.050, 0.300),
        ] {
            g.push(Vector2::new(x, y));
        }
        g
    }

    #[test]
    fn projector_annihilates_w_and_is_symmetric_idempotent() {
        let arm = Arm::paper();
        let mus = Arrangement::paper(arm.links[0].length);
        for x in goals() {
            let th = arm.inverse(&x, ElbowBranch::Positive).unwrap();
            let w = mus.moment_arms(&arm, &th);
            let ns = NullSpace::at(&w, &th).unwrap();
            let n = ns.projector;
            assert!((w * n).abs().max() < 1e-15, "W N = {}", w * n);
            assert!((n * n - n).abs().max() < 1e-14);
            assert!((n - n.transpose()).abs().max() == 0.0);
            assert!(
                (ns.basis.transpose() * ns.basis - nalgebra::Matrix4::identity())
                    .abs()
                    .max()
                    < 1e-14
            );
            assert!((ns.basis * ns.basis.transpose() - n).abs().max() < 1e-14);
            // Eq. (12): the internal force produces no torque at the goal.
            let v = ns.internal_force(&conventional_k_e());
            assert!((w * v).norm() < 1e-12);
            // trace N = 6 − rank W = 4.
            assert!((n.trace() - 4.0).abs() < 1e-12);
        }
    }

    #[test]
    fn conventional_internal_force_is_tensile_at_every_paper_goal() {
        let arm = Arm::paper();
        let mus = Arrangement::paper(arm.links[0].length);
        for x in goals() {
            let th = arm.inverse(&x, ElbowBranch::Positive).unwrap();
            let ns = NullSpace::at(&mus.moment_arms(&arm, &th), &th).unwrap();
            let v = ns.internal_force(&conventional_k_e());
            assert!(v.min() > 0.0, "goal {x:?}: v = {v}");
        }
    }

    #[test]
    fn rank_deficient_w_is_refused() {
        let th = Vector2::new(0.1, 0.2);
        let mut w = Matrix2x6::zeros();
        w[(0, 0)] = 0.02;
        w[(0, 1)] = -0.02;
        let err = NullSpace::at(&w, &th).unwrap_err();
        assert!(matches!(err, ModelError::RankDeficient { .. }));
        assert!(matches!(
            NullSpace::at(&Matrix2x6::zeros(), &th),
            Err(ModelError::RankDeficient { .. })
        ));
        w[(1, 3)] = f64::NAN;
        assert!(matches!(
            NullSpace::at(&w, &th),
            Err(ModelError::NonFinite { .. })
        ));
    }
}
