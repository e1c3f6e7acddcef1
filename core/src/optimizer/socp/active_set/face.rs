//! The face of a working set's linear members: the affine set where its
//! bound rows and kinks hold at equality, in orthonormal coordinates.

use nalgebra::{Matrix4, Vector4};

use super::Member;

/// The face `{z : E z = e}` of a working set: an orthonormal basis `u` of
/// the rows' span with `E = L U` (rows dependent on earlier ones are left
/// out, their multipliers zero), the least-norm point `zp` and an
/// orthonormal basis `q` of the directions along the face (columns past
/// `4 − rank` zero).
pub(super) struct Face {
    pub(super) rank: usize,
    pub(super) u: Matrix4<f64>,
    pub(super) l: Matrix4<f64>,
    /// For each independent row (in the order of `l`): its member and
    /// which of the member's rows it is.
    pub(super) rows: [(Member, usize); 4],
    pub(super) zp: Vector4<f64>,
    pub(super) q: Matrix4<f64>,
}

impl Face {
    /// `None` when the rows are inconsistent (no point meets them all).
    pub(super) fn new(rows: &[(Member, usize, Vector4<f64>, f64)]) -> Option<Face> {
        let mut face = Face {
            rank: 0,
            u: Matrix4::zeros(),
            l: Matrix4::zeros(),
            rows: [(Member::Bound(0), 0); 4],
            zp: Vector4::zeros(),
            q: Matrix4::zeros(),
        };
        // β: coordinates of zp in u (zp = Uᵀβ), by forward substitution.
        let mut beta = Vector4::zeros();
        for &(member, k, e, d) in rows {
            let mut resid = e;
            let mut coef = Vector4::zeros();
            for j in 0..face.rank {
                let uj = face.u.row(j).transpose();
                coef[j] = uj.dot(&e);
                resid -= uj * coef[j];
            }
            let predicted: f64 = (0..face.rank).map(|j| coef[j] * beta[j]).sum();
            let norm = resid.norm();
            if norm <= 1e-9 * e.norm() || face.rank == 4 {
                if (d - predicted).abs() > 1e-8 * (1.0 + d.abs()) {
                    return None;
                }
                continue;
            }
            let r = face.rank;
            coef[r] = norm;
            face.u.set_row(r, &(resid / norm).transpose());
            face.l.set_row(r, &coef.transpose());
            face.rows[r] = (member, k);
            beta[r] = (d - predicted) / norm;
            face.rank += 1;
        }
        face.zp = face.u.transpose() * beta;
        let mut found = 0;
        for axis in 0..4 {
            if face.rank + found == 4 {
                break;
            }
            let mut x = Vector4::zeros();
            x[axis] = 1.0;
            for j in 0..face.rank {
                let uj = face.u.row(j).transpose();
                x -= uj * uj.dot(&x);
            }
            for c in 0..found {
                let qc = face.q.column(c).into_owned();
                x -= qc * qc.dot(&x);
            }
            let norm = x.norm();
            if norm > 0.5 {
                face.q.set_column(found, &(x / norm));
                found += 1;
            }
        }
        Some(face)
    }

    /// The multipliers `ω` of the independent rows with `Eᵀω = −s` for a
    /// stationarity vector `s` in the rows' span: `Lᵀω = −U s`.
    pub(super) fn multipliers(&self, s: &Vector4<f64>) -> Vector4<f64> {
        let rhs = -(self.u * s);
        let mut w = Vector4::zeros();
        for r in (0..self.rank).rev() {
            let tail: f64 = (r + 1..self.rank).map(|k| self.l[(k, r)] * w[k]).sum();
            w[r] = (rhs[r] - tail) / self.l[(r, r)];
        }
        w
    }
}
