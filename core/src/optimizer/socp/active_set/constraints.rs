//! The stage's nonlinear constraints (the cap on Eq. 17 and the stiffness
//! floor): values, gradients and Hessians, and where a step along a segment
//! meets them.

use std::cell::Cell;

use nalgebra::{Matrix4, Vector4};

use super::Member;
use super::face::Face;
use crate::optimizer::socp::program::Program;

/// A sample whose residual is at most this times `1 + ‖b_i‖` (N·m) where a
/// face solve stalls is taken for a kink the solve was heading to.
const KINK_NEAR: f64 = 1e-4;

/// A nonlinear member's constraint `c(z) ≤ 0` near `z`: its value,
/// gradient and Hessian (both convex, so the Hessian is positive
/// semidefinite).
pub(super) struct Local {
    pub(super) value: f64,
    pub(super) gradient: Vector4<f64>,
    pub(super) hessian: Matrix4<f64>,
    /// The sum of the gradient's terms' norms: the cap's gradient is a
    /// sum over samples that cancels near the first stage's optimum, so
    /// its round-off is relative to this, not to its own norm.
    pub(super) scale: f64,
}

impl Local {
    /// The same constraint in the coordinates `y` of `face` (`z = zp + q y`).
    pub(super) fn on(self, face: &Face) -> Local {
        let q = &face.q;
        Local {
            gradient: q.transpose() * self.gradient,
            hessian: q.transpose() * self.hessian * q,
            ..self
        }
    }
}

/// The stage's data: the program and its cap `a`.
pub(super) struct Stage<'p, 'a> {
    pub(super) program: &'p Program<'a>,
    pub(super) cap: f64,
    /// Residual (N·m) below which a sample off the working set is a kink
    /// met on the way, where `F` has no Hessian: the face solve gives up
    /// there and records the sample in `met`, for the working set.
    pub(super) kink_floor: f64,
    pub(super) met: Cell<Option<usize>>,
    /// Newton steps left to the whole method (each costs `O(n)`), so that
    /// a stage it cannot answer costs a bounded detour before the interior
    /// point.
    pub(super) budget: Cell<u32>,
}

impl Stage<'_, '_> {
    /// Takes one Newton step from the budget; `None` once it is spent.
    pub(super) fn spend(&self) -> Option<()> {
        let left = self.budget.get().checked_sub(1)?;
        self.budget.set(left);
        Some(())
    }

    /// `c(z)` of a nonlinear member, kinks and all: `F(z) − a` for the cap,
    /// `k_min − λ_min(H(z))` for the floor.
    pub(super) fn violation(&self, member: Member, z: &Vector4<f64>) -> f64 {
        match (member, &self.program.red.stiffness) {
            (Member::Cap, _) => self.program.red.f(z) - self.cap,
            (Member::Floor, Some(st)) => st.k_min - st.lambda_min(z),
            _ => f64::NEG_INFINITY,
        }
    }

    /// [`Local`] of a nonlinear member at `z`, the samples flagged in
    /// `kinks` left out of `F` (zero on the face); `None` at another kink,
    /// or for the floor where `H`'s eigenvalues meet (no gradient there).
    pub(super) fn local(&self, member: Member, z: &Vector4<f64>, kinks: &[bool]) -> Option<Local> {
        let red = self.program.red;
        let mut local = Local {
            value: 0.0,
            gradient: Vector4::zeros(),
            hessian: Matrix4::zeros(),
            scale: 0.0,
        };
        match member {
            Member::Cap => {
                local.value = -self.cap;
                for (i, (a, b)) in red.a.iter().zip(&red.b).enumerate() {
                    if kinks[i] {
                        continue;
                    }
                    let r = b - a * z;
                    let norm = r.norm();
                    if norm <= self.kink_floor {
                        self.met.set(Some(i));
                        return None;
                    }
                    let au = a.transpose() * (r / norm);
                    local.value += norm;
                    local.gradient -= au;
                    local.scale += au.norm();
                    local.hessian += (a.transpose() * a - au * au.transpose()) / norm;
                }
            }
            Member::Floor => {
                // λ_min = (a + c)/2 − ρ, ρ = √(p² + b²), p = (a − c)/2.
                let st = red.stiffness.as_ref()?;
                let (a, b, c) = (st.alpha.dot(z), st.beta.dot(z), st.gamma.dot(z));
                let p = 0.5 * (a - c);
                let rho = p.hypot(b);
                if rho <= 1e-12 * st.scale * z.norm().max(1.0) {
                    return None;
                }
                let dp = (st.alpha - st.gamma) * 0.5;
                let w = (dp * p + st.beta * b) / rho;
                local.value = st.k_min - (0.5 * (a + c) - rho);
                local.gradient = w - (st.alpha + st.gamma) * 0.5;
                local.scale = w.norm() + 0.5 * (st.alpha + st.gamma).norm();
                local.hessian =
                    (dp * dp.transpose() + st.beta * st.beta.transpose() - w * w.transpose()) / rho;
            }
            Member::Bound(_) | Member::Kink(_) => return None,
        }
        Some(local)
    }

    /// Records in `met` the sample off the working set nearest to a kink at
    /// `z`, if its residual is within [`KINK_NEAR`] of one: Newton's method
    /// crawls towards a kink (the Hessian grows like `1/‖r_i‖`) and stalls
    /// before the residual reaches the floor.
    pub(super) fn note_nearest_kink(&self, z: &Vector4<f64>, kinks: &[bool]) {
        if self.met.get().is_some() {
            return;
        }
        let red = self.program.red;
        let nearest = (0..red.a.len())
            .filter(|&i| !kinks[i])
            .map(|i| {
                (
                    i,
                    (red.b[i] - red.a[i] * z).norm() / (1.0 + red.b[i].norm()),
                )
            })
            .min_by(|a, b| a.1.total_cmp(&b.1));
        if let Some((i, r)) = nearest
            && r <= KINK_NEAR
        {
            self.met.set(Some(i));
        }
    }

    /// The largest step `α ≤ 1` from `z` along `dz` keeping
    /// `c(z + α dz) ≤ 0` for a nonlinear member off the working set (`c`
    /// convex, so one crossing), on the feasible side of the crossing.
    pub(super) fn reach(&self, member: Member, z: &Vector4<f64>, dz: &Vector4<f64>) -> f64 {
        let g = |s: f64| self.violation(member, &(z + dz * s));
        if g(1.0) <= 0.0 {
            return 1.0;
        }
        crossing(g, 0.0, 1.0)
    }
}

/// The root of a convex `g` with `g(lo) ≤ 0 < g(hi)`, by regula falsi
/// (Illinois), returned on its feasible side.
pub(super) fn crossing(g: impl Fn(f64) -> f64, mut lo: f64, mut hi: f64) -> f64 {
    let (mut g_lo, mut g_hi) = (g(lo), g(hi));
    let mut side = 0;
    for _ in 0..100 {
        let s = (lo * g_hi - hi * g_lo) / (g_hi - g_lo);
        if !(s > lo && s < hi) {
            break;
        }
        let gs = g(s);
        if gs <= 0.0 {
            lo = s;
            g_lo = gs;
            if side == -1 {
                g_hi *= 0.5;
            }
            side = -1;
            if gs >= -1e-15 * (1.0 + g_hi.abs()) {
                break;
            }
        } else {
            hi = s;
            g_hi = gs;
            if side == 1 {
                g_lo *= 0.5;
            }
            side = 1;
        }
        if hi - lo <= 1e-15 {
            break;
        }
    }
    lo
}
