//! Clarabel's constraint matrix `A` assembled as (row, column, value)
//! triplets: one builder for the shaping problem's cone programs
//! ([`solve_socp`](super::solve_socp)) and a tracking instant's
//! ([`instant`](crate::tracking::instant)). Which zeros the matrix stores
//! is the caller's [`Sparsity`], so each program keeps its own structure.

use clarabel::algebra::CscMatrix;

/// Which entries pushed by [`Triplets::push`] the matrix stores.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Sparsity {
    /// Every entry pushed, zeros included: the structure is the one the
    /// assembly writes down.
    Structural,
    /// Non-zero values only: a zero pushed is left out.
    NonZero,
}

/// Clarabel's `A` under construction.
#[derive(Debug, Clone)]
pub(crate) struct Triplets {
    sparsity: Sparsity,
    rows: Vec<usize>,
    cols: Vec<usize>,
    vals: Vec<f64>,
}

impl Triplets {
    /// An empty matrix with room for `capacity` entries.
    pub(crate) fn new(sparsity: Sparsity, capacity: usize) -> Self {
        Triplets {
            sparsity,
            rows: Vec::with_capacity(capacity),
            cols: Vec::with_capacity(capacity),
            vals: Vec::with_capacity(capacity),
        }
    }

    /// `A[r, c] = value`, stored by the [`Sparsity`] rule.
    pub(crate) fn push(&mut self, r: usize, c: usize, value: f64) {
        if value == 0.0 && self.sparsity == Sparsity::NonZero {
            return;
        }
        self.rows.push(r);
        self.cols.push(c);
        self.vals.push(value);
    }

    /// `A[r, k] = values[k]` from column 0, the non-zeros only under either
    /// rule: the zeros of a dense row of coefficients are no structure.
    pub(crate) fn push_row<'a>(&mut self, r: usize, values: impl IntoIterator<Item = &'a f64>) {
        for (c, &value) in values.into_iter().enumerate() {
            if value != 0.0 {
                self.rows.push(r);
                self.cols.push(c);
                self.vals.push(value);
            }
        }
    }

    /// The stored entries `(row, column, value)`, in the order pushed.
    #[cfg(test)]
    pub(crate) fn entries(&self) -> impl Iterator<Item = (usize, usize, f64)> {
        self.rows
            .iter()
            .zip(&self.cols)
            .zip(&self.vals)
            .map(|((&r, &c), &v)| (r, c, v))
    }

    /// The `m × n` matrix in Clarabel's compressed-column form.
    pub(crate) fn into_csc(self, m: usize, n: usize) -> CscMatrix<f64> {
        CscMatrix::new_from_triplets(m, n, self.rows, self.cols, self.vals)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_sparsity_rule_decides_which_pushed_zeros_are_stored() {
        for sparsity in [Sparsity::Structural, Sparsity::NonZero] {
            let mut t = Triplets::new(sparsity, 4);
            t.push(0, 0, 0.0);
            t.push(0, 1, -1.5);
            t.push_row(1, &[2.0, 0.0, 3.0]);
            let entries: Vec<_> = t.entries().collect();
            let mut expected = vec![(0, 1, -1.5), (1, 0, 2.0), (1, 2, 3.0)];
            if sparsity == Sparsity::Structural {
                expected.insert(0, (0, 0, 0.0));
            }
            assert_eq!(entries, expected, "{sparsity:?}");
            let a = t.into_csc(2, 3);
            assert_eq!(a.nnz(), expected.len(), "{sparsity:?}");
        }
    }
}
