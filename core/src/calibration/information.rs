//! What a set of rest poses tells about the attachment coordinates: the
//! Gauss–Newton information `JᵀJ` of their whitened residuals, combined
//! with the prior `N(p_nominal, σ_p² I)` into posterior standard
//! deviations, the singular values of `J` alone (observability), its rank,
//! and how many distinct poses a set of tensions measures.

use nalgebra::{DMatrix, SMatrix, Vector6};

use crate::muscles::{ATTACHMENT_COORDINATES, Coordinates};

/// A coordinate whose posterior σ exceeds this fraction of the prior σ is
/// effectively unobserved: the measurements shrank its uncertainty by less
/// than 10 %.
pub const UNOBSERVED_RATIO: f64 = 0.9;

/// The whitened Jacobians of rest poses stacked into one matrix
/// (`2n × 24`, pose i in rows `2i, 2i + 1`).
pub fn stack(rows: &[SMatrix<f64, 2, ATTACHMENT_COORDINATES>]) -> DMatrix<f64> {
    let mut j = DMatrix::zeros(2 * rows.len(), ATTACHMENT_COORDINATES);
    for (i, r) in rows.iter().enumerate() {
        j.fixed_view_mut::<2, ATTACHMENT_COORDINATES>(2 * i, 0)
            .copy_from(r);
    }
    j
}

/// Posterior σ of each coordinate \[m\]: the square roots of the diagonal of
/// `(JᵀJ + I/σ_p²)⁻¹`, from the triangular factor of `[J; I/σ_p]` (never
/// forming `JᵀJ`, whose condition number is the square of `J`'s).
pub fn posterior_std(jacobian: &DMatrix<f64>, prior_sigma: f64) -> Coordinates {
    let n = ATTACHMENT_COORDINATES;
    let mut a = DMatrix::zeros(jacobian.nrows() + n, n);
    a.rows_mut(0, jacobian.nrows()).copy_from(jacobian);
    a.rows_mut(jacobian.nrows(), n)
        .fill_diagonal(1.0 / prior_sigma);
    let r = a.qr().r();
    // cov = R⁻¹ R⁻ᵀ: σ_i is the norm of row i of R⁻¹. R is invertible: the
    // prior rows alone have full rank.
    let r_inv = r
        .solve_upper_triangular(&DMatrix::identity(n, n))
        .unwrap_or_else(|| DMatrix::from_element(n, n, f64::NAN));
    Coordinates::from_fn(|i, _| r_inv.row(i).norm())
}

/// Singular values of `J` (the measurements without the prior), descending.
pub fn singular_values(jacobian: &DMatrix<f64>) -> Vec<f64> {
    let mut s: Vec<f64> = if jacobian.nrows() == 0 {
        Vec::new()
    } else {
        jacobian.singular_values().iter().copied().collect()
    };
    s.resize(ATTACHMENT_COORDINATES, 0.0);
    s.sort_by(|a, b| b.total_cmp(a));
    s
}

/// Indices of the coordinates whose posterior σ exceeds
/// [`UNOBSERVED_RATIO`] × the prior σ.
pub fn unobserved(std: &Coordinates, prior_sigma: f64) -> Vec<usize> {
    (0..ATTACHMENT_COORDINATES)
        .filter(|&i| std[i] > UNOBSERVED_RATIO * prior_sigma)
        .collect()
}

/// A singular value of `J` below this fraction of the largest is round-off:
/// an exactly undetermined direction (the turns of
/// [`symmetry`](super::symmetry) sit at ~10⁻¹⁷, the weakest data direction
/// of a designed experiment at ~10⁻⁴).
pub const RANK_TOLERANCE: f64 = 1e-12;

/// How many directions of the coordinates the measurements determine at
/// all: the numerical rank of `J` from its descending singular values.
pub fn determined_directions(singular_values: &[f64]) -> usize {
    let largest = singular_values.first().copied().unwrap_or(0.0);
    singular_values
        .iter()
        .filter(|&&s| s > RANK_TOLERANCE * largest)
        .count()
}

/// Tensions closer than this (each scaled to unit length, largest
/// difference) are the same tension.
pub const SAME_TENSION: f64 = 1e-9;

/// How many distinct poses the tensions measure. The rest poses of `v` and
/// of `s v` (`s > 0`) are the same (`W(θ) v = 0` is homogeneous in `v`), and
/// so are their whitened residuals (`K` scales with `v` too): repeated or
/// proportional tensions give the same two equations, and count once.
pub fn distinct_poses(tensions: &[Vector6<f64>]) -> usize {
    let directions: Vec<Vector6<f64>> = tensions
        .iter()
        .map(|v| {
            let n = v.norm();
            if n > 0.0 { v / n } else { *v }
        })
        .collect();
    directions
        .iter()
        .enumerate()
        .filter(|(i, d)| {
            directions[..*i]
                .iter()
                .all(|e| (*d - e).amax() > SAME_TENSION)
        })
        .count()
}
