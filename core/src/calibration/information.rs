//! What a set of rest poses tells about the attachment coordinates: the
//! Gauss–Newton information `JᵀJ` of their whitened residuals, combined
//! with the prior `N(p_nominal, σ_p² I)` into posterior standard
//! deviations, and the singular values of `J` alone (observability).

use nalgebra::{DMatrix, SMatrix};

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
