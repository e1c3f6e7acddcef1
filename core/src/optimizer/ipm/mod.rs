//! Dense primal–dual interior-point method for the cone program of
//! Eqs. (17)–(21), the fast path of [`solve_socp`](super::solve_socp).
//!
//! The program has a fixed, tiny shape: `x = [z; t] ∈ R^{4+n}`, minimise
//! `1ᵀt` subject to `G x + s = h`, `s ∈ K`, where `K` is a product of
//! non-negative rays (the bound rows `c_rᵀ z ≤ d_r`, Eqs. 19–21) and SOC(3)s
//! (one epigraph cone `‖b_i − A_i z‖ ≤ t_i` per sample, Eq. 17, plus the
//! optional stiffness cone). A generic sparse solver spends most of its time
//! on symbolic machinery; here the Newton system is solved in O(n) by hand.
//!
//! Method (L. Vandenberghe, "The CVXOPT linear and quadratic cone program
//! solvers", 2010, §§ 4–5, without the homogeneous embedding): infeasible-start
//! path following with Nesterov–Todd scaling per cone and Mehrotra's
//! predictor–corrector, stepping to 0.99 of the cone boundary. The scaled
//! Newton equations reduce to the normal equations `Gᵀ W⁻² G Δx = r`. `t_i`
//! enters only cone `i`, so that matrix is an arrow: eliminating each `t_i`
//! (a scalar pivot `(W_i⁻²)₀₀ > 0`) leaves a 4×4 Schur complement in `z`,
//! factored by Cholesky.
//!
//! The method never decides infeasibility: without an interior it simply
//! fails to converge, and the caller falls back to Clarabel, which does.
//!
//! Layout: this file holds the program, the settings, the outcome and the
//! solve loop ([`Ipm`]); [`cones`] the SOC(3) algebra and scaling,
//! [`kkt`] the Newton system and its 4×4 Schur complement, [`iteration`]
//! the residuals and the predictor–corrector step, [`polish`](mod@polish) the
//! active-set Newton polish of the final iterate.

use nalgebra::{Matrix3x4, Vector3, Vector4};

mod cones;
#[cfg(test)]
mod cross_checks;
mod iteration;
mod kkt;
mod polish;

use cones::{SocScaling, shift_into_cone};
use iteration::{Point, Residuals, soc_gx};
use kkt::{Direction, Normal};
pub(super) use polish::polish;

/// The iteration stops when its merit (largest of the relative residuals and
/// gap) has not halved for this many steps: in double precision the SOC
/// blocks' scalings eventually lose accuracy (their condition number grows
/// like μ⁻²), and [`polish`] takes over from the best iterate.
const STALL_STEPS: u32 = 3;

/// [`polish`] is attempted from iterates whose merit is at most this: the
/// active set is then unambiguous (complementary products ≤ 1e-8 relative).
pub(super) const POLISH_MERIT: f64 = 1e-8;

/// The cone program `min 1ᵀt s.t. G [z; t] + s = h, s ∈ K` in dense blocks.
///
/// Row layout (also of [`Outcome::dual`]): the linear rows first, then
/// three rows per SOC(3) block, in order.
#[derive(Debug, Clone, Default)]
pub(super) struct ConeProgram {
    /// Linear rows: `s_r = d_r − c_rᵀ z ≥ 0`.
    pub lp_c: Vec<Vector4<f64>>,
    /// Right-hand sides `d_r`.
    pub lp_d: Vec<f64>,
    /// SOC(3) blocks: `s_k = h_k − G_k z (+ t_k e₀ for k < epigraph) ∈ SOC(3)`.
    pub soc_g: Vec<Matrix3x4<f64>>,
    /// Their `h_k`.
    pub soc_h: Vec<Vector3<f64>>,
    /// Number of leading SOC blocks carrying an epigraph variable `t_k` (the
    /// samples); `t` has this length and the objective is `Σ t_k`.
    pub epigraph: usize,
}

/// Stopping tolerances of [`solve`].
#[derive(Debug, Clone, Copy)]
pub(super) struct Settings {
    /// Newton-step cap.
    pub max_iter: u32,
    /// Absolute tolerance on the complementarity gap `sᵀλ`.
    pub gap_abs: f64,
    /// Relative tolerance on `sᵀλ` (to `max(1, |pcost|)`).
    pub gap_rel: f64,
    /// Tolerance on the primal and dual residuals, relative to `max(1, ‖h‖)`
    /// and `max(1, ‖c‖)`.
    pub feas: f64,
}

/// Best iterate of [`solve`] (lowest merit).
#[derive(Debug, Clone)]
pub(super) struct Outcome {
    pub z: Vector4<f64>,
    /// The epigraph variables `t_k` (the KKT tests need the full `x`).
    #[cfg(test)]
    pub t: Vec<f64>,
    /// Primal slack `s`, in the row layout of [`ConeProgram`].
    pub slack: Vec<f64>,
    /// Dual `λ ∈ K` (`Gᵀλ + c = 0` at the optimum), same layout.
    pub dual: Vec<f64>,
    /// Newton steps taken.
    pub iterations: u32,
    /// `true` when the tolerances of [`Settings`] were met.
    pub converged: bool,
    /// Largest of the relative primal residual, dual residual and gap
    /// (`sᵀλ / max(1, |pcost|)`) at this iterate; ∞ if none was computed.
    pub merit: f64,
}

/// The interior-point method's state; [`Ipm::run`] can be resumed with
/// tighter settings (the fast path first stops early and polishes).
pub(super) struct Ipm<'a> {
    p: &'a ConeProgram,
    degree: f64,
    h_norm: f64,
    c_norm: f64,
    normal: Normal,
    lp_w: Vec<f64>,
    lp_lh: Vec<f64>,
    soc_sc: Vec<SocScaling>,
    x: Point,
    best: Point,
    res: Residuals,
    rc_lp: Vec<f64>,
    rc_soc: Vec<Vector3<f64>>,
    u_soc: Vec<Vector3<f64>>,
    dir: Direction,
    iterations: u32,
    best_merit: f64,
    /// Merit of the current iterate `x`.
    merit: f64,
    /// `false` once a step failed (non-interior point, singular system):
    /// the state is then final.
    alive: bool,
}

impl<'a> Ipm<'a> {
    /// The initial point (CVXOPT): `x = argmin ‖Gx − h‖`, `s = h − Gx` and
    /// `λ = argmin ‖λ‖ s.t. Gᵀλ = −c`, both shifted into `K` (i.e. the
    /// normal equations with `W = I`). Allocates every buffer once.
    pub(super) fn new(p: &'a ConeProgram) -> Self {
        let (m, nk, n) = (p.lp_c.len(), p.soc_g.len(), p.epigraph);
        let h_norm = (p.lp_d.iter().map(|x| x * x).sum::<f64>()
            + p.soc_h.iter().map(|x| x.norm_squared()).sum::<f64>())
        .sqrt()
        .max(1.0);
        let mut ipm = Ipm {
            p,
            degree: (m + nk) as f64,
            h_norm,
            c_norm: (n as f64).sqrt().max(1.0),
            normal: Normal {
                m: Vec::with_capacity(n),
                d: Vec::with_capacity(n),
                chol: None,
            },
            lp_w: vec![1.0; m],
            lp_lh: vec![1.0; m],
            soc_sc: vec![SocScaling::identity(); nk],
            x: Point::sized(p),
            best: Point::sized(p),
            res: Residuals::sized(p),
            rc_lp: vec![0.0; m],
            rc_soc: vec![Vector3::zeros(); nk],
            u_soc: vec![Vector3::zeros(); nk],
            dir: Direction::sized(p),
            iterations: 0,
            best_merit: f64::INFINITY,
            merit: f64::INFINITY,
            alive: true,
        };
        if !ipm.normal.factor(p, &ipm.lp_w, &ipm.soc_sc) {
            ipm.alive = false;
            return ipm;
        }
        let x = &mut ipm.x;
        let mut rz = Vector4::zeros();
        for (c, d) in p.lp_c.iter().zip(&p.lp_d) {
            rz += c * *d;
        }
        for (k, (g, h)) in p.soc_g.iter().zip(&p.soc_h).enumerate() {
            rz += g.transpose() * h;
            if k < n {
                x.t[k] = -h[0];
            }
        }
        x.z = ipm.normal.solve(&rz, &mut x.t);
        for r in 0..m {
            x.s_lp[r] = p.lp_d[r] - p.lp_c[r].dot(&x.z);
        }
        for k in 0..nk {
            x.s_soc[k] = p.soc_h[k] - soc_gx(p, k, &x.z, &x.t);
        }
        shift_into_cone(&mut x.s_lp, &mut x.s_soc);
        // The dual least-squares solution reuses the t buffer of `best`.
        let xt = &mut ipm.best.t;
        xt.fill(-1.0);
        let xz = ipm.normal.solve(&Vector4::zeros(), xt);
        for r in 0..m {
            x.l_lp[r] = p.lp_c[r].dot(&xz);
        }
        for k in 0..nk {
            x.l_soc[k] = soc_gx(p, k, &xz, xt);
        }
        shift_into_cone(&mut x.l_lp, &mut x.l_soc);
        ipm.evaluate();
        ipm
    }

    /// Iterates until the tolerances of `settings` are met (returns `true`),
    /// or the step cap, a stall (see [`STALL_STEPS`]) or a numerical failure
    /// (returns `false`). May be called again with tighter settings.
    pub(super) fn run(&mut self, settings: &Settings) -> bool {
        let mut stalled = 0;
        let mut reference = self.best_merit;
        loop {
            let (pres, dres, gap, rel_gap) = self.evaluate();
            if !self.alive || !self.merit.is_finite() {
                self.alive = false;
                return false;
            }
            let gap_ok = gap <= settings.gap_abs || rel_gap <= settings.gap_rel;
            if pres <= settings.feas && dres <= settings.feas && gap_ok {
                return true;
            }
            // A step that does not halve the best merit so far is a stall.
            if self.merit <= 0.5 * reference {
                stalled = 0;
                reference = self.merit;
            } else {
                stalled += 1;
            }
            let stuck = stalled >= STALL_STEPS && self.best_merit <= POLISH_MERIT
                || stalled >= 3 * STALL_STEPS;
            if self.iterations >= settings.max_iter || stuck {
                return false;
            }
            if !self.step(gap) {
                self.alive = false;
                return false;
            }
            self.iterations += 1;
        }
    }

    /// The best iterate so far (the current one if it is as good).
    pub(super) fn outcome(&self, converged: bool) -> Outcome {
        let last = if converged { &self.x } else { &self.best };
        Outcome {
            z: last.z,
            #[cfg(test)]
            t: last.t.clone(),
            slack: last
                .s_lp
                .iter()
                .copied()
                .chain(last.s_soc.iter().flat_map(|v| v.iter().copied()))
                .collect(),
            dual: last
                .l_lp
                .iter()
                .copied()
                .chain(last.l_soc.iter().flat_map(|v| v.iter().copied()))
                .collect(),
            iterations: self.iterations,
            converged,
            merit: if converged {
                self.merit
            } else {
                self.best_merit
            },
        }
    }
}
