//! The stage on one face: Newton's method on its KKT conditions, and for
//! the cap alone a search over the weight of the norm.

use nalgebra::{Matrix4, Matrix6, Vector4, Vector6};

use super::constraints::{Local, Stage, crossing};
use super::face::Face;
use super::{Member, NEWTON_ACCEPT, NONLINEAR};

/// Newton steps of one face solve.
const MAX_NEWTON: usize = 40;

/// A face solve stops when the KKT residual (stationarity relative to
/// `max(1, ‖z‖)` plus the cap's relative to `max(1, cap)`) is at most this,
/// and keeps its answer if round-off stops it at [`NEWTON_ACCEPT`].
const NEWTON_STOP: f64 = 1e-14;

/// The cap's equation `φ(y(w)) = a` is solved to this relative to
/// `max(1, a)`: its error moves `‖z‖` by `μ/‖z‖` times as much, a few
/// 1e-9 N on the presets.
const CAP_TOLERANCE: f64 = 1e-12;

/// Where round-off stalls the inner minimisation of a face solve (relative
/// gradient): near a small residual `‖r_i‖` its direction carries
/// `ε‖A_i z‖/‖r_i‖` of error; the certificate has the last word.
const STALL_ACCEPT: f64 = 1e-8;

impl Stage<'_, '_> {
    /// The stage on `face` from `z` (feasible), with the nonlinear members
    /// `active` at equality: its solution and the members' multipliers
    /// (cap, floor) in `½‖z‖²`'s Lagrangian, of either sign.
    ///
    /// The cap alone goes to [`Stage::cap_face`]. Otherwise Newton's method
    /// on the KKT conditions in the face's coordinates `y`; with the cap
    /// active they are written `w y + ∇φ + λ ∇c = 0`, `φ = a`, `c = 0`
    /// (`φ` the cap's `F`, `c` the floor's, `w = 1/μ`, `λ = ν/μ`): on a
    /// thin sliver of Eq. (17) values `μ` runs to 1e7 while `w` stays a
    /// tame small number. With the floor alone: `y + ν ∇c = 0`, `c = 0`.
    pub(super) fn solve_face(
        &self,
        face: &Face,
        z: &Vector4<f64>,
        active: [bool; 2],
        kinks: &[bool],
    ) -> Option<(Vector4<f64>, [f64; 2])> {
        // The face's least-norm point, if it keeps the active members, is
        // the answer (their multipliers zero).
        let keeps = |z: &Vector4<f64>| {
            NONLINEAR
                .iter()
                .zip(active)
                .all(|(&m, a)| !a || self.violation(m, z) <= 0.0)
        };
        if keeps(&face.zp) {
            return Some((face.zp, [0.0; 2]));
        }
        let at = |y: &Vector4<f64>| face.zp + face.q * y;
        let y0 = face.q.transpose() * (z - face.zp);
        // Start where the segment from `z` to the face's least-norm point
        // meets the cap's boundary (or the floor's, without the cap): not
        // at `z` itself, which may be the first stage's optimum, where the
        // members' gradients are parallel and Newton's system singular.
        let lead = if active[0] {
            Member::Cap
        } else {
            Member::Floor
        };
        let g = |s: f64| self.violation(lead, &at(&(y0 * (1.0 - s))));
        let s_start = if g(1.0) > 0.0 {
            crossing(g, 0.0, 1.0)
        } else {
            0.0
        };
        let mut y = y0 * (1.0 - s_start.min(1.0));
        if active == [true, false] {
            return self.cap_face(face, &y, kinks);
        }
        let cap_active = active[0];
        let scales = [
            self.cap.max(1.0),
            self.program
                .red
                .stiffness
                .as_ref()
                .map_or(1.0, |st| st.k_min.max(1.0)),
        ];
        // The members' values, gradients and Hessians in `y`.
        let locals = |y: &Vector4<f64>| -> Option<[Option<Local>; 2]> {
            let mut out = [None, None];
            for (k, &m) in NONLINEAR.iter().enumerate() {
                if active[k] {
                    out[k] = Some(self.local(m, &at(y), kinks)?.on(face));
                }
            }
            Some(out)
        };
        // Unknowns `y` and `p = (w, λ)` (cap active) or `(·, ν)` (floor
        // alone); `p`'s unused entries are held at 0.
        let stationarity = |y: &Vector4<f64>, p: &[f64; 2], l: &[Option<Local>; 2]| {
            let floor = l[1]
                .as_ref()
                .map_or(Vector4::zeros(), |f| f.gradient * p[1]);
            match &l[0] {
                Some(cap) => y * p[0] + cap.gradient + floor,
                None => y + floor,
            }
        };
        // The initial `p` by least squares on the stationarity.
        let start = locals(&y)?;
        let mut p = [0.0; 2];
        match (&start[0], &start[1]) {
            (Some(cap), Some(floor)) => {
                let m = nalgebra::Matrix4x2::from_columns(&[y, floor.gradient]);
                let sol = (m.transpose() * m)
                    .lu()
                    .solve(&(-(m.transpose() * cap.gradient)))?;
                p = [sol[0], sol[1]];
            }
            (Some(cap), None) => p[0] = -cap.gradient.dot(&y) / y.norm_squared(),
            (None, Some(floor)) => p[1] = -floor.gradient.dot(&y) / floor.gradient.norm_squared(),
            (None, None) => return None,
        }
        if !p.iter().all(|x| x.is_finite()) {
            return None;
        }
        // Stationarity is measured against the size of its terms at the
        // start (`‖∇φ‖` with the cap, `‖y‖` without).
        let s1 = match &start[0] {
            Some(cap) => cap.gradient.norm(),
            None => y.norm(),
        }
        .max(f64::MIN_POSITIVE);
        let merit = |y: &Vector4<f64>, p: &[f64; 2]| {
            let l = locals(y)?;
            let r1 = stationarity(y, p, &l);
            let r2 = [0, 1].map(|k| l[k].as_ref().map_or(0.0, |x| x.value));
            let m = r1.norm() / s1 + r2[0].abs() / scales[0] + r2[1].abs() / scales[1];
            Some((m, r1, r2, l))
        };
        let (mut m, mut r1, mut r2, mut l) = merit(&y, &p)?;
        let mut converged = false;
        for _ in 0..MAX_NEWTON {
            self.spend()?;
            if m <= NEWTON_STOP {
                converged = true;
                break;
            }
            let mut jac = Matrix6::zeros();
            let mut hess = if cap_active {
                Matrix4::identity() * p[0]
            } else {
                Matrix4::identity()
            };
            if let Some(cap) = &l[0] {
                hess += cap.hessian;
                jac.fixed_view_mut::<4, 1>(0, 4).copy_from(&y);
                jac.fixed_view_mut::<1, 4>(4, 0)
                    .copy_from(&cap.gradient.transpose());
            } else {
                jac[(4, 4)] = 1.0;
            }
            if let Some(floor) = &l[1] {
                hess += floor.hessian * p[1];
                jac.fixed_view_mut::<4, 1>(0, 5).copy_from(&floor.gradient);
                jac.fixed_view_mut::<1, 4>(5, 0)
                    .copy_from(&floor.gradient.transpose());
            } else {
                jac[(5, 5)] = 1.0;
            }
            jac.fixed_view_mut::<4, 4>(0, 0).copy_from(&hess);
            let rhs = -Vector6::new(r1[0], r1[1], r1[2], r1[3], r2[0], r2[1]);
            let step = jac.lu().solve(&rhs)?;
            let dy = step.fixed_rows::<4>(0).into_owned();
            let mut alpha = 1.0;
            let mut accepted = None;
            for _ in 0..30 {
                let yn = y + dy * alpha;
                let pn = [p[0] + step[4] * alpha, p[1] + step[5] * alpha];
                if let Some(next) = merit(&yn, &pn)
                    && next.0 < m
                {
                    accepted = Some((yn, pn, next));
                    break;
                }
                alpha *= 0.5;
            }
            // No decrease: round-off has the last word; keep what it left.
            let Some((yn, pn, next)) = accepted else {
                break;
            };
            (y, p) = (yn, pn);
            (m, r1, r2, l) = next;
        }
        if !(converged || m <= NEWTON_ACCEPT) {
            return None;
        }
        let mu = if cap_active {
            [1.0 / p[0], p[1] / p[0]]
        } else {
            [0.0, p[1]]
        };
        mu.iter().all(|x| x.is_finite()).then(|| (at(&y), mu))
    }

    /// The stage on `face` with the cap alone active, from `y` (on or
    /// inside the cap's boundary): the minimiser `y(w)` of
    /// `φ(y) + (w/2)‖y‖²` (strongly convex: damped Newton) for the weight
    /// `w = 1/μ` at which `φ(y(w)) = a`, found by a safeguarded Newton
    /// iteration in `ln w` (`φ(y(w))` increases with `w`, from the face's
    /// least `φ ≤ f* < a` towards `φ(zp) > a`).
    fn cap_face(
        &self,
        face: &Face,
        y: &Vector4<f64>,
        kinks: &[bool],
    ) -> Option<(Vector4<f64>, [f64; 2])> {
        let at = |y: &Vector4<f64>| face.zp + face.q * y;
        let local = |y: &Vector4<f64>| Some(self.local(Member::Cap, &at(y), kinks)?.on(face));
        // `y(w)` from `y`, with `ψ(w) = φ(y(w)) − a` (the cap's `c`) and
        // `dψ/d ln w`.
        let inner = |w: f64, mut y: Vector4<f64>| -> Option<(Vector4<f64>, f64, f64)> {
            let objective =
                |y: &Vector4<f64>| self.program.red.f(&at(y)) + 0.5 * w * y.norm_squared();
            let mut previous = f64::INFINITY;
            for _ in 0..MAX_NEWTON {
                self.spend()?;
                let Local {
                    value,
                    gradient: g,
                    hessian: h,
                    scale,
                } = local(&y)?;
                let grad = g + y * w;
                let chol = (h + Matrix4::identity() * w).cholesky()?;
                // Relative to the terms that cancel at the minimiser; done
                // at the stop, or where round-off stalls the decrease.
                let rel = grad.norm() / (scale + w * y.norm());
                if rel <= NEWTON_STOP || (rel <= STALL_ACCEPT && rel >= 0.5 * previous) {
                    let slope = w * w * y.dot(&chol.solve(&y));
                    return Some((y, value, slope));
                }
                previous = rel;
                let d = -chol.solve(&grad);
                let (f0, decrease) = (objective(&y), grad.dot(&d));
                let mut alpha = 1.0;
                while objective(&(y + d * alpha)) > f0 + 1e-4 * alpha * decrease {
                    alpha *= 0.5;
                    if alpha < 1e-12 {
                        return None;
                    }
                }
                y += d * alpha;
            }
            None
        };
        let g = local(y)?.gradient;
        let mut w = (-g.dot(y) / y.norm_squared()).max(f64::MIN_POSITIVE);
        let mut y = *y;
        // A bracket [lo, hi] of ln w (ψ < 0 below, > 0 above), widened
        // from the start by decades.
        let (mut lo, mut hi) = (f64::NEG_INFINITY, f64::INFINITY);
        let tol = CAP_TOLERANCE * self.cap.max(1.0);
        for _ in 0..4 * MAX_NEWTON {
            let Some((yw, value, slope)) = inner(w, y) else {
                self.note_nearest_kink(&at(&y), kinks);
                return None;
            };
            y = yw;
            let psi = value;
            if psi.abs() <= tol {
                return Some((at(&y), [1.0 / w, 0.0]));
            }
            let t = w.ln();
            if psi < 0.0 {
                lo = t;
            } else {
                hi = t;
            }
            let newton = t - psi / slope;
            let next = if newton > lo && newton < hi && newton.is_finite() {
                newton
            } else if hi.is_infinite() {
                t + std::f64::consts::LN_10
            } else if lo.is_infinite() {
                t - std::f64::consts::LN_10
            } else {
                0.5 * (lo + hi)
            };
            // Round-off in `y(w)` leaves `ψ` noisy by about STALL_ACCEPT
            // times the cap; a bracket shut on that noise ends the search,
            // kept if under the cap (or over it by round-off).
            if hi - lo <= 1e-15 * t.abs().max(1.0) {
                return (psi <= NEWTON_ACCEPT * self.cap.max(1.0))
                    .then(|| (at(&y), [1.0 / w, 0.0]));
            }
            w = next.exp();
        }
        None
    }
}
