//! The certified duality gap: a rigorous lower bound on the optimum of
//! Eq. (17) from either backend's (possibly inexact) dual variables.

use nalgebra::{SVector, Vector2, Vector3, Vector4, Vector6};

use super::program::Program;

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
        let mut value = 0.0;
        let mut g = Vector4::zeros();
        for (r, (row, &mu)) in self.bound_rows.iter().zip(dual).enumerate() {
            let mu = if r < self.equalities { mu } else { mu.max(0.0) };
            g += self.bound_coefficients(row) * mu;
            value -= mu * row.rhs;
        }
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
        let mut kappa_slack = 0.0;
        if let Some(d) = &self.drift {
            let sigma_k = project_soc(&Vector3::from_column_slice(&dual[r0..r0 + 3]));
            let sigma_d = project_soc(&SVector::<f64, 7>::from_column_slice(
                &dual[r0 + 3..r0 + 10],
            ));
            let mu = dual[r0 + 10].max(0.0);
            g += d.k_z.transpose() * sigma_k + d.d_z.transpose() * sigma_d;
            let g_kappa = 2.0 * sigma_k[0] - d.ratio * sigma_d[0] - mu;
            value += mu * d.kappa_min;
            kappa_slack = (d.kappa_min * g_kappa).min(d.kappa_max * g_kappa);
        }
        let h: Vector6<f64> = red.basis * g;
        let slack: f64 = (0..6)
            .map(|j| (red.lower[j] * h[j]).min(red.upper[j] * h[j]))
            .sum();
        Some(value + slack + kappa_slack)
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
