//! Dense primal–dual interior-point method for the cone program of
//! Eqs. (17)–(21), the fast path of [`solve_socp`](super::solve_socp).
//!
//! The program has a fixed, tiny shape: `x = [y; t] ∈ R^{D+n}`, minimise
//! `cᵀx` subject to `G x + s = h`, `s ∈ K`, where `K` is a product of
//! non-negative rays (the bound rows `c_rᵀ z ≤ d_r`, Eqs. 19–21) and SOC(3)s
//! (one epigraph cone `‖b_i − A_i z‖ ≤ t_i` per sample, Eq. 17, plus the
//! optional stiffness cone). `y` are the free coordinates: `y = z ∈ R⁴`,
//! or with the drift bound (docs/model.md §21) `y = [z; κ] ∈ R⁵`, whose
//! cones are one more SOC(3) `K(Bz) ⪰ κ I`, an SOC(5) `‖R z‖ ≤ c κ`
//! (`‖diag(g) B z‖ ≤ c κ` with `diag(g) B = Q R`) and the linear row
//! `κ ≥ k_min`; `D` is a const generic, so the plain program keeps its 4×4
//! algebra. The first stage minimises `1ᵀt`. The least-tension stage appends a variable `s` (`x = [z; t; s]`), the row
//! `Σ t_i ≤ cap` and the SOC(5) `‖z‖ ≤ s`, and minimises `s`. A generic
//! sparse solver spends most of its time on symbolic machinery; here the
//! Newton system is solved in O(n) by hand.
//!
//! Method (L. Vandenberghe, "The CVXOPT linear and quadratic cone program
//! solvers", 2010, §§ 4–5, without the homogeneous embedding): infeasible-start
//! path following with Nesterov–Todd scaling per cone and Mehrotra's
//! predictor–corrector, stepping to 0.99 of the cone boundary. The scaled
//! Newton equations reduce to the normal equations `Gᵀ W⁻² G Δx = r`. `t_i`
//! enters only cone `i` (and `s` only the SOC(5)), so that matrix is an
//! arrow: eliminating each `t_i` (a scalar pivot `(W_i⁻²)₀₀ > 0`) leaves a
//! D×D Schur complement in `y`, factored by Cholesky. The cap row adds
//! `ρ 11ᵀ` to the `t` block, eliminated by Sherman–Morrison as one more
//! rank-one term of the Schur complement.
//!
//! The method never decides infeasibility: without an interior it simply
//! fails to converge, and the caller falls back to Clarabel, which does.
//!
//! Layout: this file holds the program, the settings, the outcome and the
//! solve loop ([`Ipm`]); [`cones`] the SOC(m) algebra and scaling,
//! [`kkt`] the Newton system and its D×D Schur complement, [`iteration`]
//! the residuals and the predictor–corrector step, [`polish`](mod@polish) the
//! active-set Newton polish of the final iterate.

use nalgebra::{SMatrix, SVector, Vector3, Vector4, Vector5};

mod cones;
#[cfg(test)]
mod cross_checks;
mod iteration;
mod kkt;
mod polish;

use cones::{Soc3Scaling, Soc5Scaling, norm2, shift_into_cone};
use iteration::{Point, Residuals, norm_gx, soc_gx};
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

/// The cone program `min cᵀx s.t. G x + s = h, s ∈ K` in dense blocks,
/// `x = [y; t]` (`c = [0; 1]`) or, with [`ConeProgram::least_norm`],
/// `x = [y; t; s]` (`c = [0; 0; 1]`); `y ∈ R^D` are the free coordinates
/// (`z`, then `κ` with the drift bound).
///
/// Row layout (also of [`Outcome::dual`]): the bound rows first, then
/// three rows per SOC(3) block, in order, then the drift bound's SOC(5)
/// and its `κ` row (the caller's program has the SOC(7)
/// `[c κ; diag(g) B z]` there, whose rows are `[s₀; Q s₁]` with
/// `diag(g) B = Q R`); with `least_norm` then the cap row and the five rows of
/// `[s; z] ∈ SOC(5)` (the layout of the caller's program). Internally the
/// `κ` row and the cap row are the last linear rows, in this order.
#[derive(Debug, Clone)]
pub(super) struct ConeProgram<const D: usize> {
    /// Linear rows: `s_r = d_r − c_rᵀ y ≥ 0`; with `least_norm` the last
    /// is the cap row `s = cap − Σ t_k ≥ 0` (its `c_r` zero, `d_r` the cap).
    pub lp_c: Vec<SVector<f64, D>>,
    /// Right-hand sides `d_r`.
    pub lp_d: Vec<f64>,
    /// SOC(3) blocks: `s_k = h_k − G_k y (+ t_k e₀ for k < epigraph) ∈ SOC(3)`.
    pub soc_g: Vec<SMatrix<f64, 3, D>>,
    /// Their `h_k`.
    pub soc_h: Vec<Vector3<f64>>,
    /// The drift bound's block `s = −G y = [c κ; R z] ∈ SOC(5)` (`h = 0`,
    /// `R` the triangular factor of `diag(g) B`, so `‖R z‖ = ‖diag(g) B z‖`);
    /// with it, the linear row before the cap row (the last without one)
    /// is `κ ≥ k_min`.
    pub drift_g: Option<SMatrix<f64, 5, D>>,
    /// Number of leading SOC blocks carrying an epigraph variable `t_k` (the
    /// samples); `t` has this length.
    pub epigraph: usize,
    /// The least-tension stage: the last linear row is `Σ t_k ≤ cap`, the
    /// variable `s` and the cone `‖z‖ ≤ s` are appended and the objective
    /// is `s`; otherwise it is `Σ t_k`.
    pub least_norm: bool,
}

impl<const D: usize> ConeProgram<D> {
    /// The objective's coefficient of each `t_k`.
    pub(super) fn t_cost(&self) -> f64 {
        if self.least_norm { 0.0 } else { 1.0 }
    }

    /// Index of the cap row among the linear rows, with `least_norm`.
    pub(super) fn cap_row(&self) -> Option<usize> {
        self.least_norm.then(|| self.lp_c.len() - 1)
    }

    /// Number of linear rows the row layout places after the cone blocks
    /// (the `κ` row, the cap row): the last ones of `lp_c`.
    fn trailing_rows(&self) -> usize {
        usize::from(self.drift_g.is_some()) + usize::from(self.least_norm)
    }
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
    /// The `z` part of `y`.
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
pub(super) struct Ipm<'a, const D: usize> {
    p: &'a ConeProgram<D>,
    degree: f64,
    h_norm: f64,
    c_norm: f64,
    normal: Normal<D>,
    lp_w: Vec<f64>,
    lp_lh: Vec<f64>,
    soc_sc: Vec<Soc3Scaling>,
    norm_sc: Soc5Scaling,
    drift_sc: Soc5Scaling,
    x: Point<D>,
    best: Point<D>,
    res: Residuals<D>,
    rc_lp: Vec<f64>,
    rc_soc: Vec<Vector3<f64>>,
    u_soc: Vec<Vector3<f64>>,
    rc_norm: Vector5<f64>,
    u_norm: Vector5<f64>,
    rc_drift: Vector5<f64>,
    u_drift: Vector5<f64>,
    dir: Direction<D>,
    iterations: u32,
    best_merit: f64,
    /// Merit of the current iterate `x`.
    merit: f64,
    /// `false` once a step failed (non-interior point, singular system):
    /// the state is then final.
    alive: bool,
}

impl<'a, const D: usize> Ipm<'a, D> {
    /// The initial point (CVXOPT): `x = argmin ‖Gx − h‖`, `s = h − Gx` and
    /// `λ = argmin ‖λ‖ s.t. Gᵀλ = −c`, both shifted into `K` (i.e. the
    /// normal equations with `W = I`). Allocates every buffer once.
    pub(super) fn new(p: &'a ConeProgram<D>) -> Self {
        let (m, nk, n) = (p.lp_c.len(), p.soc_g.len(), p.epigraph);
        let h_norm = (p.lp_d.iter().map(|x| x * x).sum::<f64>()
            + p.soc_h.iter().map(|x| x.norm_squared()).sum::<f64>())
        .sqrt()
        .max(1.0);
        let degree = m + nk + usize::from(p.least_norm) + usize::from(p.drift_g.is_some());
        let mut ipm = Ipm {
            p,
            degree: degree as f64,
            h_norm,
            c_norm: (p.t_cost() * n as f64).sqrt().max(1.0),
            normal: Normal::sized(n),
            lp_w: vec![1.0; m],
            lp_lh: vec![1.0; m],
            soc_sc: vec![Soc3Scaling::identity(); nk],
            norm_sc: Soc5Scaling::identity(),
            drift_sc: Soc5Scaling::identity(),
            x: Point::sized(p),
            best: Point::sized(p),
            res: Residuals::sized(p),
            rc_lp: vec![0.0; m],
            rc_soc: vec![Vector3::zeros(); nk],
            u_soc: vec![Vector3::zeros(); nk],
            rc_norm: Vector5::zeros(),
            u_norm: Vector5::zeros(),
            rc_drift: Vector5::zeros(),
            u_drift: Vector5::zeros(),
            dir: Direction::sized(p),
            iterations: 0,
            best_merit: f64::INFINITY,
            merit: f64::INFINITY,
            alive: true,
        };
        if !ipm
            .normal
            .factor(p, &ipm.lp_w, &ipm.soc_sc, &ipm.norm_sc, &ipm.drift_sc)
        {
            ipm.alive = false;
            return ipm;
        }
        let x = &mut ipm.x;
        let mut ry = SVector::<f64, D>::zeros();
        for (c, d) in p.lp_c.iter().zip(&p.lp_d) {
            ry += c * *d;
        }
        // Gᵀh: the cap row's `d` enters every `t_k`; `[s; z]`'s and the
        // drift SOC(5)'s h are zero.
        let cap = p.cap_row().map_or(0.0, |r| p.lp_d[r]);
        for (k, (g, h)) in p.soc_g.iter().zip(&p.soc_h).enumerate() {
            ry += g.transpose() * h;
            if k < n {
                x.t[k] = -h[0] + cap;
            }
        }
        x.r = 0.0;
        x.y = ipm.normal.solve(&ry, &mut x.t, &mut x.r);
        let t_sum: f64 = x.t.iter().sum();
        for r in 0..m {
            x.s_lp[r] = p.lp_d[r] - p.lp_c[r].dot(&x.y);
        }
        if let Some(r) = p.cap_row() {
            x.s_lp[r] -= t_sum;
        }
        for k in 0..nk {
            x.s_soc[k] = p.soc_h[k] - soc_gx(p, k, &x.y, &x.t);
        }
        x.s_norm = -norm_gx(&x.y, x.r);
        if let Some(g) = &p.drift_g {
            x.s_drift = -(g * x.y);
        }
        let norm = p.least_norm.then_some(&mut x.s_norm);
        let drift = p.drift_g.is_some().then_some(&mut x.s_drift);
        shift_into_cone(&mut x.s_lp, &mut x.s_soc, norm, drift);
        // The dual least-squares solution `λ = G w`, `GᵀG w = −c`, reuses the
        // t buffer of `best`.
        let xt = &mut ipm.best.t;
        xt.fill(-p.t_cost());
        let mut xr = -1.0;
        let xy = ipm.normal.solve(&SVector::zeros(), xt, &mut xr);
        let xt_sum: f64 = xt.iter().sum();
        for r in 0..m {
            x.l_lp[r] = p.lp_c[r].dot(&xy);
        }
        if let Some(r) = p.cap_row() {
            x.l_lp[r] += xt_sum;
        }
        for k in 0..nk {
            x.l_soc[k] = soc_gx(p, k, &xy, xt);
        }
        x.l_norm = norm_gx(&xy, xr);
        if let Some(g) = &p.drift_g {
            x.l_drift = g * xy;
        }
        let norm = p.least_norm.then_some(&mut x.l_norm);
        let drift = p.drift_g.is_some().then_some(&mut x.l_drift);
        shift_into_cone(&mut x.l_lp, &mut x.l_soc, norm, drift);
        ipm.evaluate();
        ipm
    }

    /// Moves the primal iterate to `y0` (the least-tension stage starts
    /// from the first stage's optimum, inside its thin feasible set, which
    /// an infeasible start approaches too slowly): each `t_k` a margin `τ`
    /// above its least value `‖s_k,1‖ − s_k,0` at `t_k = 0`, `τ` taking half
    /// the cap row's slack, and `s = ‖z0‖ + τ`. A slack left on or outside
    /// its cone is moved in by `1e-8·‖h‖`; the dual iterate is kept.
    pub(super) fn warm_start(&mut self, y0: &SVector<f64, D>) {
        let p = self.p;
        let (m, nk, n) = (p.lp_c.len(), p.soc_g.len(), p.epigraph);
        let floor = 1e-8 * self.h_norm;
        let x = &mut self.x;
        x.y = *y0;
        let least = |k: usize| {
            let s = p.soc_h[k] - p.soc_g[k] * y0;
            norm2(s[1], s[2]) - s[0]
        };
        let fit: f64 = (0..n).map(least).sum();
        let tau = p.cap_row().map_or(floor, |r| {
            (0.5 * (p.lp_d[r] - fit) / n.max(1) as f64).max(floor)
        });
        for k in 0..n {
            x.t[k] = least(k) + tau;
        }
        x.r = y0.fixed_rows::<4>(0).norm() + tau;
        let t_sum: f64 = x.t.iter().sum();
        for r in 0..m {
            x.s_lp[r] = p.lp_d[r] - p.lp_c[r].dot(y0);
            if p.cap_row() == Some(r) {
                x.s_lp[r] -= t_sum;
            }
            x.s_lp[r] = x.s_lp[r].max(floor);
        }
        for k in 0..nk {
            let mut s = p.soc_h[k] - soc_gx(p, k, y0, &x.t);
            s[0] = s[0].max(norm2(s[1], s[2]) + floor);
            x.s_soc[k] = s;
        }
        x.s_norm = -norm_gx(y0, x.r);
        if let Some(g) = &p.drift_g {
            let mut s = -(g * y0);
            s[0] = s[0].max(s.rows(1, 4).norm() + floor);
            x.s_drift = s;
        }
        self.best_merit = f64::INFINITY;
        self.evaluate();
    }
    /// Steps without halving the merit after which a run far from the
    /// optimum gives up: `3·STALL_STEPS`, except for the least-tension
    /// stage, whose warm start lies in a thin feasible set off the central
    /// path, so its first steps are short and the merit may take tens of
    /// them to halve (only the step cap ends it).
    fn patience(&self) -> u32 {
        if self.p.least_norm {
            u32::MAX
        } else {
            3 * STALL_STEPS
        }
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
                || stalled >= self.patience();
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
        // The row layout of [`ConeProgram`]: the `κ` and cap rows after
        // the cones.
        let bounds = self.p.lp_c.len() - self.p.trailing_rows();
        let norm = if self.p.least_norm { 5 } else { 0 };
        let drift = if self.p.drift_g.is_some() { 5 } else { 0 };
        let layout =
            |lp: &[f64], soc: &[Vector3<f64>], wide: &Vector5<f64>, last: &Vector5<f64>| {
                lp[..bounds]
                    .iter()
                    .chain(soc.iter().flat_map(|v| v.iter()))
                    .chain(wide.iter().take(drift))
                    .chain(&lp[bounds..])
                    .chain(last.iter().take(norm))
                    .copied()
                    .collect()
            };
        Outcome {
            z: last.y.fixed_rows::<4>(0).into_owned(),
            #[cfg(test)]
            t: last.t.clone(),
            slack: layout(&last.s_lp, &last.s_soc, &last.s_drift, &last.s_norm),
            dual: layout(&last.l_lp, &last.l_soc, &last.l_drift, &last.l_norm),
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
