//! The certified duality gap: a rigorous lower bound on the optimum of
//! Eq. (17) from either backend's (possibly inexact) dual variables.

use nalgebra::{SVector, Vector2, Vector3, Vector4, Vector6};

use super::program::{DRIFT_ROWS, Program};

impl Program<'_> {
    /// Lower bound on the optimum from (possibly inexact) dual variables of
    /// either backend (both use the row layout of [`Program`], with Clarabel's
    /// sign convention `G x + s = h`, `λ ∈ K*`).
    ///
    /// Lagrangian duality for `min Σ‖b_i − A_i z‖ s.t. C z ≤ d` (plus
    /// equalities, plus the stiffness cone `s(z) = e − G z ∈ SOC`): for any
    /// `‖y_i‖ ≤ 1`, `μ ≥ 0` on inequality rows (free on equality rows),
    /// `σ ∈ SOC` (self-dual) and every feasible `z`,
    /// `f(z) ≥ Σ y_iᵀ(b_i − A_i z) − μᵀ(d − C z) − σᵀ(e − G z)`
    /// `     = Σ y_iᵀ b_i − μᵀ d − σᵀ e + zᵀ g`, `g = Cᵀμ + Gᵀσ − Σ A_iᵀ y_i`,
    /// since each subtracted product is ≥ 0 on the feasible set.
    /// The SOC duals are `[η_i; w_i]` with `y_i = −w_i`; `g` is only
    /// zero to solver tolerance, so `zᵀ g` is bounded below over the box
    /// through `v = B z`: `zᵀ g = vᵀ (B g) ≥ Σ_j min(lower_j h_j, upper_j h_j)`,
    /// `h = B g` (valid because the stiff feasible set lies inside the box).
    /// With a drift bound the cones also involve `κ`, whose coefficient
    /// `g_κ` is bounded over `k_min ≤ κ ≤ κ_max` (every feasible `z` has a
    /// feasible `κ` there) by `min(k_min g_κ, κ_max g_κ)`.
    /// Because this holds for whatever duals are plugged in (they are first
    /// made feasible: `μ` clamped at 0, `y_i` scaled into the unit ball, `σ`
    /// projected onto the cone), the bound is rigorous up to floating-point
    /// round-off.
    pub(super) fn dual_lower_bound(&self, dual: &[f64]) -> Option<f64> {
        let red = self.red;
        if self.cap.is_some() || dual.len() != self.rows() || !dual.iter().all(|x| x.is_finite()) {
            return None;
        }
        let (mut value, mut g) = self.bound_terms(dual);
        let offset = self.bound_rows.len();
        for (i, (a, b)) in red.a.iter().zip(&red.b).enumerate() {
            let w = Vector2::new(dual[offset + 3 * i + 1], dual[offset + 3 * i + 2]);
            let mut y = -w;
            let norm = y.norm();
            if norm > 1.0 {
                y /= norm;
            }
            value += y.dot(b);
            g -= a.transpose() * y;
        }
        let mut r0 = offset + 3 * red.a.len();
        if let Some((gs, e)) = &self.stiffness {
            let sigma = project_soc(&Vector3::from_column_slice(&dual[r0..r0 + 3]));
            g += gs.transpose() * sigma;
            value -= e.dot(&sigma);
            r0 += 3;
        }
        let (_, kappa_slack) = self.drift_terms(dual, r0, &mut value, &mut g);
        Some(value + self.box_minimum(&g) + kappa_slack)
    }

    /// The drift bound's part of either bound, from its rows at `r0`
    /// (SOC(3), SOC(7), then `κ ≥ k_min`): adds `−λᵀh` to `value` and the
    /// `z` part of `Gᵀλ` to `g`, and returns the row after them and the
    /// least of `κ g_κ` over `k_min ≤ κ ≤ κ_max` (every feasible `z` has a
    /// feasible `κ` there); `(r0, 0)` without a drift bound.
    fn drift_terms(
        &self,
        dual: &[f64],
        r0: usize,
        value: &mut f64,
        g: &mut Vector4<f64>,
    ) -> (usize, f64) {
        let Some(d) = &self.drift else {
            return (r0, 0.0);
        };
        let sigma_k = project_soc(&Vector3::from_column_slice(&dual[r0..r0 + 3]));
        let sigma_d = project_soc(&SVector::<f64, 7>::from_column_slice(
            &dual[r0 + 3..r0 + 10],
        ));
        let mu = dual[r0 + 10].max(0.0);
        *g += d.k_z.transpose() * sigma_k + d.d_z.transpose() * sigma_d;
        let g_kappa = 2.0 * sigma_k[0] - d.ratio * sigma_d[0] - mu;
        *value += mu * d.kappa_min;
        let slack = (d.kappa_min * g_kappa).min(d.kappa_max * g_kappa);
        (r0 + DRIFT_ROWS, slack)
    }

    /// Lower bound on the least-tension stage's optimum `min ‖z‖` (`= ‖v‖`,
    /// `B` orthonormal) from (possibly inexact) duals of either backend in
    /// the row layout of [`Program`] with `cap`.
    ///
    /// For every feasible `x = [z; t; s]` and `λ ∈ K*`,
    /// `s ≥ s − λᵀ(h − G x) = −λᵀh + (c + Gᵀλ)ᵀx` (`c = e_s`). The duals are
    /// first made feasible (`μ` and the cap row's `η` clamped at 0, every
    /// cone block projected onto its cone); the residual `c + Gᵀλ` is then
    /// bounded below over a range that holds every optimum: `v = B z` in
    /// the box, `0 ≤ t_k ≤ cap`, `0 ≤ s = ‖z‖ ≤ max_box ‖v‖` and, with a
    /// drift bound, `k_min ≤ κ ≤ κ_max` (as in [`Program::dual_lower_bound`]).
    pub(in crate::optimizer) fn least_norm_lower_bound(&self, dual: &[f64]) -> Option<f64> {
        let red = self.red;
        let cap = self.cap?;
        if dual.len() != self.rows() || !dual.iter().all(|x| x.is_finite()) {
            return None;
        }
        let (mut value, mut g) = self.bound_terms(dual);
        let offset = self.bound_rows.len();
        let mut r0 = offset + 3 * red.a.len();
        let drift_rows = if self.drift.is_some() { DRIFT_ROWS } else { 0 };
        let cap_row = r0 + if self.stiffness.is_some() { 3 } else { 0 } + drift_rows;
        let eta = dual[cap_row].max(0.0);
        let mut t_slack = 0.0;
        for (i, (a, b)) in red.a.iter().zip(&red.b).enumerate() {
            // Rows [−t_i; A_i z], h = [0; b_i].
            let r = offset + 3 * i;
            let lam = project_soc(&Vector3::from_column_slice(&dual[r..r + 3]));
            let w = Vector2::new(lam[1], lam[2]);
            value -= w.dot(b);
            g += a.transpose() * w;
            t_slack += ((eta - lam[0]) * cap).min(0.0);
        }
        if let Some((gs, e)) = &self.stiffness {
            let sigma = project_soc(&Vector3::from_column_slice(&dual[r0..r0 + 3]));
            g += gs.transpose() * sigma;
            value -= e.dot(&sigma);
            r0 += 3;
        }
        let (r0, kappa_slack) = self.drift_terms(dual, r0, &mut value, &mut g);
        // The cap row `Σ t_i ≤ cap`, then `[s; z] ∈ SOC(5)`: rows
        // `[−s; −z]`, h = 0.
        value -= eta * cap;
        let r0 = r0 + 1;
        let nu = project_soc(&SVector::<f64, 5>::from_column_slice(&dual[r0..r0 + 5]));
        g -= nu.fixed_rows::<4>(1);
        let s_max = (0..6)
            .map(|j| red.lower[j].abs().max(red.upper[j].abs()).powi(2))
            .sum::<f64>()
            .sqrt();
        let s_slack = ((1.0 - nu[0]) * s_max).min(0.0);
        Some(value + self.box_minimum(&g) + t_slack + s_slack + kappa_slack)
    }

    /// The bound rows' part of either bound: `−μᵀd` and `Cᵀμ`, with `μ`
    /// clamped at 0 on inequality rows (free on equality rows).
    fn bound_terms(&self, dual: &[f64]) -> (f64, Vector4<f64>) {
        let mut value = 0.0;
        let mut g = Vector4::zeros();
        for (r, (row, &mu)) in self.bound_rows.iter().zip(dual).enumerate() {
            let mu = if r < self.equalities { mu } else { mu.max(0.0) };
            g += self.bound_coefficients(row) * mu;
            value -= mu * row.rhs;
        }
        (value, g)
    }

    /// `min zᵀg` over `v = B z` in the box: `Σ_j min(lower_j h_j, upper_j h_j)`,
    /// `h = B g`.
    fn box_minimum(&self, g: &Vector4<f64>) -> f64 {
        let red = self.red;
        let h: Vector6<f64> = red.basis * g;
        (0..6)
            .map(|j| (red.lower[j] * h[j]).min(red.upper[j] * h[j]))
            .sum()
    }
}

/// Euclidean projection onto `SOC(D) = {(t, u) : ‖u‖ ≤ t}`.
fn project_soc<const D: usize>(x: &SVector<f64, D>) -> SVector<f64, D> {
    let t = x[0];
    let r = x.rows(1, D - 1).norm();
    if r <= t {
        *x
    } else if r <= -t {
        SVector::zeros()
    } else {
        let k = 0.5 * (t + r);
        let mut p = x * (k / r);
        p[0] = k;
        p
    }
}
