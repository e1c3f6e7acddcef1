//! The conic program of one solve (Eqs. 17–21 in epigraph form, with the
//! optional stiffness cone and drift bound): its row layout, the dense
//! interior point's form and Clarabel's.

use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSettings, DefaultSolver, IPSolver, SupportedConeT};
use std::borrow::Cow;

use nalgebra::{Matrix3x4, Matrix4, SMatrix, SVector, Vector3, Vector4};

use super::SocpOptions;
use crate::optimizer::drift::ReducedDrift;
use crate::optimizer::ipm;
use crate::optimizer::triplets::{Sparsity, Triplets};
use crate::optimizer::{
    Matrix6x4, OptimizerError, Reduced, ReducedStiffness, least_tension_aim, least_tension_cap,
};

/// One bound row of the conic program: `c_jᵀ z ≤ d` (or `= d`).
#[derive(Debug, Clone, Copy)]
pub(in crate::optimizer) struct BoundRow {
    pub(super) muscle: usize,
    /// +1 for `(Bz)_j ≤ upper_j`, −1 for `−(Bz)_j ≤ −lower_j`.
    pub(super) sign: f64,
    pub(super) rhs: f64,
}

/// The drift bound's two cones as rows of `G x + s = 0` (`x = [z; …; κ]`):
/// `[a + c − 2κ; 2b; a − c] ∈ SOC(3)` (`K(Bz) ⪰ κ I`) with `z`-part
/// `k_z` (the stiffness cone's rows at `k_min = 0`) and `κ` coefficient
/// `+2` in its first row, and `[c κ; diag(g) B z] ∈ SOC(7)` with `z`-part
/// `−diag(g) B` and `κ` coefficient `−c` in its first row; then the
/// NonnegativeCone row `κ − k_min ≥ 0` (`κ` coefficient `−1`, `h = −k_min`),
/// without which `z = 0, κ = 0` would meet both cones.
///
/// `diag(g) B` (6×4) has rank at most 4: with its factorisation `Q R`
/// (`Q` orthonormal columns, `R` 4×4), `‖diag(g) B z‖ = ‖R z‖`, so the
/// dense method carries the SOC(7) as the SOC(5) `[c κ; R z]`; its slack
/// and dual `[x₀; x₁]` are the SOC(7)'s `[x₀; Q x₁]` (the same norms, and
/// `(diag(g) B)ᵀ Q x₁ = Rᵀ x₁`).
#[derive(Clone, Copy)]
pub(super) struct DriftCones {
    pub(super) k_z: Matrix3x4<f64>,
    pub(super) d_z: SMatrix<f64, 7, 4>,
    pub(super) q: Matrix6x4,
    pub(super) r: Matrix4<f64>,
    pub(super) ratio: f64,
    pub(super) kappa_min: f64,
    pub(super) kappa_max: f64,
}

/// Constraint rows of [`DriftCones`]: SOC(3), SOC(7) and one nonnegative row.
pub(super) const DRIFT_ROWS: usize = 11;

impl DriftCones {
    fn new(d: &ReducedDrift) -> Self {
        let mut d_z = SMatrix::<f64, 7, 4>::zeros();
        d_z.fixed_rows_mut::<6>(1).copy_from(&(-d.gains));
        let qr = d.gains.qr();
        DriftCones {
            k_z: stiffness_cone(&d.stiffness).0,
            d_z,
            q: qr.q(),
            r: qr.r(),
            ratio: d.max_ratio,
            kappa_min: d.stiffness.k_min,
            kappa_max: d.kappa_max,
        }
    }
}

/// The stiffness cone as rows of `G z + s = e`: `s = e − G z =
/// [a + c − 2k_min; 2b; a − c]` with `a = αᵀz`, `b = βᵀz`, `c = γᵀz`.
fn stiffness_cone(st: &ReducedStiffness) -> (Matrix3x4<f64>, Vector3<f64>) {
    let g = Matrix3x4::from_rows(&[
        (-(st.alpha + st.gamma)).transpose(),
        (st.beta * -2.0).transpose(),
        (-(st.alpha - st.gamma)).transpose(),
    ]);
    (g, Vector3::new(-2.0 * st.k_min, 0.0, 0.0))
}

/// `g` with zero columns appended: a block of `z` as a block of `y = [z; κ]`.
fn widen<const R: usize, const D: usize>(g: &SMatrix<f64, R, 4>) -> SMatrix<f64, R, D> {
    let mut w = SMatrix::<f64, R, D>::zeros();
    w.fixed_view_mut::<R, 4>(0, 0).copy_from(g);
    w
}

/// `z` with zeros appended (a point or row of `y = [z; κ]`).
fn pad<const D: usize>(z: &Vector4<f64>) -> SVector<f64, D> {
    let mut y = SVector::<f64, D>::zeros();
    y.fixed_rows_mut::<4>(0).copy_from(z);
    y
}

/// The conic program of one solve, shared by both backends and the dual bound.
///
/// Constraint rows (`G x + s = h`, `x = [z; t]`): equalities first
/// (ZeroCone), then inequalities (NonnegativeCone), then one SOC(3)
/// `s = [t_i; b_i − A_i z]` per sample, then the stiffness SOC(3) if any,
/// then the drift bound's SOC(3) and SOC(7) if any ([`DriftCones`], with
/// `κ` appended to `x`). Constant rows (B_j ≈ 0) were checked by the caller
/// and are left out: they would be all-zero rows.
///
/// With `cap` (the least-tension stage) the variables are `x = [z; t; κ?; s]`,
/// the objective is `s`, and two cones follow the rows above: one
/// NonnegativeCone row `cap − Σ t_i ≥ 0` and `[s; z] ∈ SOC(5)`; its dual
/// bound is [`Program::least_norm_lower_bound`].
#[derive(Clone)]
pub(in crate::optimizer) struct Program<'a> {
    pub(in crate::optimizer) red: &'a Reduced,
    pub(super) stiffness: Option<(Matrix3x4<f64>, Vector3<f64>)>,
    pub(super) drift: Option<DriftCones>,
    pub(in crate::optimizer) bound_rows: Vec<BoundRow>,
    pub(super) equalities: usize,
    pub(in crate::optimizer) cap: Option<f64>,
}

impl<'a> Program<'a> {
    pub(in crate::optimizer) fn new(
        red: &'a Reduced,
        stiffness: Option<&'a ReducedStiffness>,
        drift: Option<&'a ReducedDrift>,
    ) -> Self {
        let mut equalities = Vec::new();
        let mut inequalities = Vec::new();
        for j in 0..6 {
            if red.is_constant_row(j) {
                continue;
            }
            if red.lower[j] == red.upper[j] {
                equalities.push(BoundRow {
                    muscle: j,
                    sign: 1.0,
                    rhs: red.upper[j],
                });
            } else {
                inequalities.push(BoundRow {
                    muscle: j,
                    sign: 1.0,
                    rhs: red.upper[j],
                });
                inequalities.push(BoundRow {
                    muscle: j,
                    sign: -1.0,
                    rhs: -red.lower[j],
                });
            }
        }
        let n_eq = equalities.len();
        Program {
            red,
            stiffness: stiffness.map(stiffness_cone),
            drift: drift.map(DriftCones::new),
            bound_rows: equalities.into_iter().chain(inequalities).collect(),
            equalities: n_eq,
            cap: None,
        }
    }

    /// The least-tension stage after a first stage that reached `f_star`:
    /// these rows with the cap row and `‖z‖ ≤ s`, the cap given to the
    /// solvers `least_tension_aim(least_tension_cap(f_star))`.
    pub(in crate::optimizer) fn least_tension_stage(&self, f_star: f64) -> Program<'a> {
        Program {
            cap: Some(least_tension_aim(least_tension_cap(f_star))),
            ..self.clone()
        }
    }

    /// Number of constraint rows.
    pub(super) fn rows(&self) -> usize {
        self.bound_rows.len()
            + 3 * self.red.a.len()
            + if self.stiffness.is_some() { 3 } else { 0 }
            + if self.drift.is_some() { DRIFT_ROWS } else { 0 }
            + if self.cap.is_some() { 6 } else { 0 }
    }

    /// Column of `κ` (after `z` and `t`), with a drift bound.
    pub(super) fn kappa_column(&self) -> Option<usize> {
        self.drift.map(|_| 4 + self.red.a.len())
    }

    /// Number of variables: `z`, `t`, then `κ` and `s` when present.
    pub(super) fn columns(&self) -> usize {
        4 + self.red.a.len() + usize::from(self.drift.is_some()) + usize::from(self.cap.is_some())
    }

    /// `c_r` of a bound row: `c_rᵀ z ≤ rhs` (or `=`).
    pub(super) fn bound_coefficients(&self, row: &BoundRow) -> Vector4<f64> {
        self.red.basis.row(row.muscle).transpose() * row.sign
    }

    /// The program in the dense IPM's form, same row layout, over the free
    /// coordinates `y = z` (`D = 4`) or, with a drift bound, `y = [z; κ]`
    /// (`D = 5`): its SOC(3) `K(Bz) ⪰ κ I` in place of the stiffness cone
    /// (which it implies with `κ ≥ k_min`), its SOC(7) as the SOC(5)
    /// `[c κ; R z]` and its row `κ ≥ k_min` (see [`DriftCones`];
    /// [`Program::drift_layout`] maps the dense duals back). `None` with
    /// equality rows, which the dense method does not handle, or when `D`
    /// is not this program's.
    pub(in crate::optimizer) fn cone_program<const D: usize>(&self) -> Option<ipm::ConeProgram<D>> {
        if self.equalities > 0 || D != 4 + usize::from(self.drift.is_some()) {
            return None;
        }
        let red = self.red;
        let n = red.a.len();
        let k = n + 1;
        let mut cone = ipm::ConeProgram {
            lp_c: Vec::with_capacity(self.bound_rows.len() + 2),
            lp_d: Vec::with_capacity(self.bound_rows.len() + 2),
            soc_g: Vec::with_capacity(k),
            soc_h: Vec::with_capacity(k),
            drift_g: None,
            epigraph: n,
            least_norm: self.cap.is_some(),
        };
        for row in &self.bound_rows {
            cone.lp_c.push(pad(&self.bound_coefficients(row)));
            cone.lp_d.push(row.rhs);
        }
        for (a, b) in red.a.iter().zip(&red.b) {
            let mut g = SMatrix::<f64, 3, D>::zeros();
            g.fixed_view_mut::<2, 4>(1, 0).copy_from(a);
            cone.soc_g.push(g);
            cone.soc_h.push(Vector3::new(0.0, b[0], b[1]));
        }
        // With a drift bound the stiffness cone is implied (`λ_min ≥ κ ≥
        // k_min`) and left out.
        if let (Some((g, e)), None) = (self.stiffness, &self.drift) {
            cone.soc_g.push(widen(&g));
            cone.soc_h.push(e);
        }
        if let Some(d) = &self.drift {
            // κ is the fifth coordinate: `+2κ` in the first row of
            // `G x = −[a + c − 2κ; …]`, `−c κ` in the SOC(5)'s, and the row
            // `−κ ≤ −k_min`.
            let mut g = widen(&d.k_z);
            g[(0, 4)] = 2.0;
            cone.soc_g.push(g);
            cone.soc_h.push(Vector3::zeros());
            let mut g5 = SMatrix::<f64, 5, D>::zeros();
            g5.fixed_view_mut::<4, 4>(1, 0).copy_from(&(-d.r));
            g5[(0, 4)] = -d.ratio;
            cone.drift_g = Some(g5);
            let mut c = SVector::<f64, D>::zeros();
            c[4] = -1.0;
            cone.lp_c.push(c);
            cone.lp_d.push(-d.kappa_min);
        }
        if let Some(cap) = self.cap {
            cone.lp_c.push(SVector::zeros());
            cone.lp_d.push(cap);
        }
        Some(cone)
    }

    /// `z` as a point of [`Program::cone_program`]'s free coordinates: with
    /// a drift bound `κ` is appended, midway between its least value
    /// `max(k_min, ‖diag(g) B z‖ / c)` and its greatest, `λ_min(K(Bz))`
    /// (the middle of its feasible interval when it has one).
    pub(in crate::optimizer) fn free_point<const D: usize>(
        &self,
        z: &Vector4<f64>,
    ) -> SVector<f64, D> {
        let mut y = pad(z);
        if let Some(d) = &self.drift {
            let k = -(d.k_z * z);
            let lambda = 0.5 * (k[0] - k.fixed_rows::<2>(1).norm());
            let least = d.kappa_min.max((d.d_z * z).norm() / d.ratio);
            y[4] = 0.5 * (least + lambda);
        }
        y
    }

    /// Duals of [`Program::cone_program`] in the row layout of [`Program`]:
    /// with a drift bound the stiffness cone's are zero (the dense program
    /// leaves it out) and the SOC(5) `[λ₀; λ₁]` becomes the SOC(7)
    /// `[λ₀; Q λ₁]` (see [`DriftCones`]); borrowed as they are without one.
    pub(in crate::optimizer) fn drift_layout<'v>(&self, dense: &'v [f64]) -> Cow<'v, [f64]> {
        let Some(d) = &self.drift else {
            return Cow::Borrowed(dense);
        };
        // The samples' cones end at `at`; the bound's SOC(3) follows, then
        // its SOC(5).
        let at = self.bound_rows.len() + 3 * self.red.a.len();
        let tail = d.q * Vector4::from_column_slice(&dense[at + 4..at + 8]);
        let mut out = Vec::with_capacity(dense.len() + 5);
        out.extend_from_slice(&dense[..at]);
        if self.stiffness.is_some() {
            out.extend([0.0; 3]);
        }
        out.extend_from_slice(&dense[at..at + 4]);
        out.extend(tail.iter());
        out.extend_from_slice(&dense[at + 8..]);
        Cow::Owned(out)
    }

    /// Clarabel's `A` (as triplets, in the row layout of [`Program`]) and `b`.
    pub(in crate::optimizer) fn clarabel_data(&self) -> (Triplets, Vec<f64>) {
        let red = self.red;
        let n = red.a.len();
        let m = self.rows();
        // Clarabel's `A` as triplets (non-zeros only) and `b`.
        let cap = 4 * self.bound_rows.len() + 9 * n + 12;
        let mut t = Triplets::new(Sparsity::Structural, cap);
        let mut b = Vec::with_capacity(m);
        for (r, row) in self.bound_rows.iter().enumerate() {
            t.push_row(r, self.bound_coefficients(row).iter());
            b.push(row.rhs);
        }
        let offset = self.bound_rows.len();
        for (i, (a, bi)) in red.a.iter().zip(&red.b).enumerate() {
            let r0 = offset + 3 * i;
            t.push(r0, 4 + i, -1.0);
            b.push(0.0);
            for k in 0..2 {
                t.push_row(r0 + 1 + k, a.row(k).transpose().iter());
                b.push(bi[k]);
            }
        }
        if let Some((g, e)) = &self.stiffness {
            let r0 = offset + 3 * n;
            for k in 0..3 {
                t.push_row(r0 + k, g.row(k).transpose().iter());
            }
            b.extend(e.iter());
        }
        if let (Some(d), Some(kappa)) = (&self.drift, self.kappa_column()) {
            let r0 = b.len();
            for k in 0..3 {
                t.push_row(r0 + k, d.k_z.row(k).transpose().iter());
            }
            t.push(r0, kappa, 2.0);
            for k in 0..7 {
                t.push_row(r0 + 3 + k, d.d_z.row(k).transpose().iter());
            }
            t.push(r0 + 3, kappa, -d.ratio);
            t.push(r0 + 10, kappa, -1.0);
            b.extend([0.0; 10]);
            b.push(-d.kappa_min);
        }
        if let Some(cap) = self.cap {
            // cap − Σ t_i ≥ 0, then s_cone = [s; z] ∈ SOC(5).
            let r0 = b.len();
            for i in 0..n {
                t.push(r0, 4 + i, 1.0);
            }
            b.push(cap);
            t.push(r0 + 1, self.columns() - 1, -1.0);
            for k in 0..4 {
                t.push(r0 + 2 + k, k, -1.0);
            }
            b.extend([0.0; 5]);
        }
        (t, b)
    }

    /// Solves the program with Clarabel; `equilibrate` is Clarabel's row
    /// and column scaling (on for every first stage; see
    /// `least_tension` for when the second stage goes without).
    pub(in crate::optimizer) fn solve(
        &self,
        opts: &SocpOptions,
        equilibrate: bool,
    ) -> Result<DefaultSolver, OptimizerError> {
        let n = self.red.a.len();
        let nx = self.columns();
        let (t, b) = self.clarabel_data();
        let a_mat = t.into_csc(b.len(), nx);
        let p_mat = CscMatrix::<f64>::zeros((nx, nx));
        let mut q = vec![0.0; nx];
        if self.cap.is_some() {
            q[nx - 1] = 1.0;
        } else {
            q[4..4 + n].fill(1.0);
        }

        let inequalities = self.bound_rows.len() - self.equalities;
        let mut cones = Vec::with_capacity(3 + n);
        if self.equalities > 0 {
            cones.push(SupportedConeT::ZeroConeT(self.equalities));
        }
        if inequalities > 0 {
            cones.push(SupportedConeT::NonnegativeConeT(inequalities));
        }
        cones.extend(std::iter::repeat_n(SupportedConeT::SecondOrderConeT(3), n));
        if self.stiffness.is_some() {
            cones.push(SupportedConeT::SecondOrderConeT(3));
        }
        if self.drift.is_some() {
            cones.push(SupportedConeT::SecondOrderConeT(3));
            cones.push(SupportedConeT::SecondOrderConeT(7));
            cones.push(SupportedConeT::NonnegativeConeT(1));
        }
        if self.cap.is_some() {
            cones.push(SupportedConeT::NonnegativeConeT(1));
            cones.push(SupportedConeT::SecondOrderConeT(5));
        }

        let settings = DefaultSettings {
            verbose: false,
            max_iter: opts.max_iter,
            time_limit: opts.time_limit_seconds,
            tol_gap_abs: opts.tol_gap_abs,
            tol_gap_rel: opts.tol_gap_rel,
            tol_feas: opts.tol_feas,
            equilibrate_enable: equilibrate,
            ..DefaultSettings::default()
        };
        let mut solver =
            DefaultSolver::new(&p_mat, &q, &a_mat, &b, &cones, settings).map_err(|e| {
                OptimizerError::SolverSetup {
                    reason: e.to_string(),
                }
            })?;
        solver.solve();
        Ok(solver)
    }
}
