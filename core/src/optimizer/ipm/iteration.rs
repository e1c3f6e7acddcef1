//! One iteration of the interior-point method: the iterate, its residuals
//! and merit, and Mehrotra's predictor–corrector step.
//!
//! The step scales every cone at the current point (Nesterov–Todd), solves
//! the linearised KKT system twice with one factorisation (affine predictor,
//! then the centred corrector with its second-order term) and moves to
//! [`STEP_FRACTION`] of the way to the cone boundary.

use nalgebra::{SVector, Vector3, Vector5};

use super::cones::{Soc3Scaling, Soc5Scaling, jordan};
use super::kkt::{Kkt, Targets};
use super::{ConeProgram, Ipm};

/// Fraction of the step to the cone boundary taken (keeps iterates interior).
const STEP_FRACTION: f64 = 0.99;

/// One iterate `(x, s, λ)`, `x = [y; t; r]` (`r` the least-tension
/// stage's `s ≥ ‖z‖`, named apart from the slacks).
#[derive(Debug, Clone)]
pub(super) struct Point<const D: usize> {
    pub(super) y: SVector<f64, D>,
    pub(super) t: Vec<f64>,
    pub(super) r: f64,
    pub(super) s_norm: Vector5<f64>,
    pub(super) l_norm: Vector5<f64>,
    pub(super) s_drift: Vector5<f64>,
    pub(super) l_drift: Vector5<f64>,
    pub(super) s_lp: Vec<f64>,
    pub(super) l_lp: Vec<f64>,
    pub(super) s_soc: Vec<Vector3<f64>>,
    pub(super) l_soc: Vec<Vector3<f64>>,
}

impl<const D: usize> Point<D> {
    pub(super) fn sized(p: &ConeProgram<D>) -> Self {
        let (m, k) = (p.lp_c.len(), p.soc_g.len());
        Point {
            y: SVector::zeros(),
            t: vec![0.0; p.epigraph],
            r: 0.0,
            s_norm: Vector5::zeros(),
            l_norm: Vector5::zeros(),
            s_drift: Vector5::zeros(),
            l_drift: Vector5::zeros(),
            s_lp: vec![0.0; m],
            l_lp: vec![0.0; m],
            s_soc: vec![Vector3::zeros(); k],
            l_soc: vec![Vector3::zeros(); k],
        }
    }

    /// Copies `other` without allocating.
    pub(super) fn assign(&mut self, other: &Point<D>) {
        self.y = other.y;
        self.t.copy_from_slice(&other.t);
        self.r = other.r;
        self.s_norm = other.s_norm;
        self.l_norm = other.l_norm;
        self.s_drift = other.s_drift;
        self.l_drift = other.l_drift;
        self.s_lp.copy_from_slice(&other.s_lp);
        self.l_lp.copy_from_slice(&other.l_lp);
        self.s_soc.copy_from_slice(&other.s_soc);
        self.l_soc.copy_from_slice(&other.l_soc);
    }
}

/// `G_k [y; t]` for SOC block `k`.
pub(super) fn soc_gx<const D: usize>(
    p: &ConeProgram<D>,
    k: usize,
    y: &SVector<f64, D>,
    t: &[f64],
) -> Vector3<f64> {
    let mut v = p.soc_g[k] * y;
    if k < p.epigraph {
        v[0] -= t[k];
    }
    v
}

/// `G [y; r]` for the least-tension stage's block `[r; z] ∈ SOC(5)`
/// (`h = 0`, so the slack is `−G x = [r; z]`).
pub(super) fn norm_gx<const D: usize>(y: &SVector<f64, D>, r: f64) -> Vector5<f64> {
    -Vector5::new(r, y[0], y[1], y[2], y[3])
}

/// `G_yᵀ w` of that block (`G_z = [0; −I]`, no `κ` part).
pub(super) fn norm_gtz<const D: usize>(w: &Vector5<f64>) -> SVector<f64, D> {
    let mut v = SVector::zeros();
    for i in 0..4 {
        v[i] = -w[i + 1];
    }
    v
}

/// Residuals `r_p = Gx + s − h`, `r_d = c + Gᵀλ` of a point.
pub(super) struct Residuals<const D: usize> {
    pub(super) rd_y: SVector<f64, D>,
    pub(super) rd_t: Vec<f64>,
    pub(super) rd_r: f64,
    pub(super) rp_norm: Vector5<f64>,
    pub(super) rp_drift: Vector5<f64>,
    pub(super) rp_lp: Vec<f64>,
    pub(super) rp_soc: Vec<Vector3<f64>>,
}

impl<const D: usize> Residuals<D> {
    pub(super) fn sized(p: &ConeProgram<D>) -> Self {
        Residuals {
            rd_y: SVector::zeros(),
            rd_t: vec![0.0; p.epigraph],
            rd_r: 0.0,
            rp_norm: Vector5::zeros(),
            rp_drift: Vector5::zeros(),
            rp_lp: vec![0.0; p.lp_c.len()],
            rp_soc: vec![Vector3::zeros(); p.soc_g.len()],
        }
    }
}

impl<const D: usize> Ipm<'_, D> {
    /// Residuals and merit of the current iterate; records the best.
    /// Returns `(pres, dres, gap, rel_gap)`.
    pub(super) fn evaluate(&mut self) -> (f64, f64, f64, f64) {
        let (p, x, res) = (self.p, &self.x, &mut self.res);
        let (m, nk, n) = (p.lp_c.len(), p.soc_g.len(), p.epigraph);
        let (mut gap, mut pres2, mut dres2) = (0.0, 0.0, 0.0);
        res.rd_y = SVector::zeros();
        let t_sum: f64 = x.t.iter().sum();
        for r in 0..m {
            res.rp_lp[r] = p.lp_c[r].dot(&x.y) + x.s_lp[r] - p.lp_d[r];
            res.rd_y += p.lp_c[r] * x.l_lp[r];
            gap += x.s_lp[r] * x.l_lp[r];
        }
        // The cap row's Σ t_k, and its dual in every t_k's residual.
        let cap_dual = p.cap_row().map_or(0.0, |r| {
            res.rp_lp[r] += t_sum;
            x.l_lp[r]
        });
        pres2 += res.rp_lp.iter().map(|r| r * r).sum::<f64>();
        for k in 0..nk {
            res.rp_soc[k] = soc_gx(p, k, &x.y, &x.t) + x.s_soc[k] - p.soc_h[k];
            pres2 += res.rp_soc[k].norm_squared();
            res.rd_y += p.soc_g[k].transpose() * x.l_soc[k];
            if k < n {
                res.rd_t[k] = p.t_cost() - x.l_soc[k][0] + cap_dual;
                dres2 += res.rd_t[k] * res.rd_t[k];
            }
            gap += x.s_soc[k].dot(&x.l_soc[k]);
        }
        if let Some(g) = &p.drift_g {
            res.rp_drift = g * x.y + x.s_drift;
            pres2 += res.rp_drift.norm_squared();
            res.rd_y += g.transpose() * x.l_drift;
            gap += x.s_drift.dot(&x.l_drift);
        }
        let mut pcost = p.t_cost() * t_sum;
        if p.least_norm {
            res.rp_norm = norm_gx(&x.y, x.r) + x.s_norm;
            pres2 += res.rp_norm.norm_squared();
            res.rd_y += norm_gtz::<D>(&x.l_norm);
            res.rd_r = 1.0 - x.l_norm[0];
            dres2 += res.rd_r * res.rd_r;
            gap += x.s_norm.dot(&x.l_norm);
            pcost += x.r;
        }
        dres2 += res.rd_y.norm_squared();
        let pres = pres2.sqrt() / self.h_norm;
        let dres = dres2.sqrt() / self.c_norm;
        let rel_gap = gap / pcost.abs().max(1.0);
        let merit = pres.max(dres).max(rel_gap);
        self.merit = if merit.is_finite() {
            merit
        } else {
            f64::INFINITY
        };
        if self.merit < self.best_merit {
            self.best_merit = self.merit;
            self.best.assign(&self.x);
        }
        (pres, dres, gap, rel_gap)
    }

    /// Nesterov–Todd scalings of every cone at the current iterate and the
    /// factored normal matrix; `false` on a non-interior point or a
    /// singular system.
    fn scale(&mut self) -> bool {
        let (p, x) = (self.p, &self.x);
        for r in 0..p.lp_c.len() {
            let (s, l) = (x.s_lp[r], x.l_lp[r]);
            if !(s > 0.0 && l > 0.0) {
                return false;
            }
            self.lp_w[r] = (s / l).sqrt();
            self.lp_lh[r] = (s * l).sqrt();
        }
        for k in 0..p.soc_g.len() {
            match Soc3Scaling::new(&x.s_soc[k], &x.l_soc[k]) {
                Some(sc) => self.soc_sc[k] = sc,
                None => return false,
            }
        }
        if p.least_norm {
            match Soc5Scaling::new(&x.s_norm, &x.l_norm) {
                Some(sc) => self.norm_sc = sc,
                None => return false,
            }
        }
        if p.drift_g.is_some() {
            match Soc5Scaling::new(&x.s_drift, &x.l_drift) {
                Some(sc) => self.drift_sc = sc,
                None => return false,
            }
        }
        self.normal
            .factor(p, &self.lp_w, &self.soc_sc, &self.norm_sc, &self.drift_sc)
    }

    /// One predictor–corrector step; `false` on a numerical failure.
    pub(super) fn step(&mut self, gap: f64) -> bool {
        if !self.scale() {
            return false;
        }
        let p = self.p;
        let (m, nk) = (p.lp_c.len(), p.soc_g.len());
        let mu = gap / self.degree;
        let kkt = Kkt {
            p,
            lp_w: &self.lp_w,
            lp_lh: &self.lp_lh,
            soc: &self.soc_sc,
            norm: &self.norm_sc,
            drift: &self.drift_sc,
            normal: &self.normal,
            res: &self.res,
        };
        let dir = &mut self.dir;
        let rc = Targets {
            lp: &mut self.rc_lp,
            soc: &mut self.rc_soc,
            norm: &mut self.rc_norm,
            drift: &mut self.rc_drift,
        };
        let mut u = (&mut self.u_soc[..], &mut self.u_norm, &mut self.u_drift);

        // Predictor: λ̂ ∘ (Δs̃ + Δλ̃) = −λ̂ ∘ λ̂.
        for (rc, lh) in rc.lp.iter_mut().zip(kkt.lp_lh) {
            *rc = -lh * lh;
        }
        for (rc, sc) in rc.soc.iter_mut().zip(kkt.soc) {
            *rc = -jordan(&sc.lh, &sc.lh);
        }
        *rc.norm = -jordan(&kkt.norm.lh, &kkt.norm.lh);
        *rc.drift = -jordan(&kkt.drift.lh, &kkt.drift.lh);
        kkt.direction(&rc, &mut u, dir);
        let alpha_aff = kkt.max_step(dir).min(1.0);
        let mut gap_aff = 0.0;
        for r in 0..m {
            let lh = kkt.lp_lh[r];
            gap_aff += (lh + alpha_aff * dir.sds_lp[r]) * (lh + alpha_aff * dir.sdl_lp[r]);
        }
        for k in 0..nk {
            let lh = kkt.soc[k].lh;
            gap_aff += (lh + dir.sds_soc[k] * alpha_aff).dot(&(lh + dir.sdl_soc[k] * alpha_aff));
        }
        if p.least_norm {
            let lh = kkt.norm.lh;
            gap_aff += (lh + dir.sds_norm * alpha_aff).dot(&(lh + dir.sdl_norm * alpha_aff));
        }
        if p.drift_g.is_some() {
            let lh = kkt.drift.lh;
            gap_aff += (lh + dir.sds_drift * alpha_aff).dot(&(lh + dir.sdl_drift * alpha_aff));
        }
        let sigma = (gap_aff / gap).clamp(0.0, 1.0).powi(3);

        // Corrector: λ̂ ∘ (Δs̃ + Δλ̃) = −λ̂ ∘ λ̂ − Δs̃ₐ ∘ Δλ̃ₐ + σμe.
        for ((rc, ds), dl) in rc.lp.iter_mut().zip(&dir.sds_lp).zip(&dir.sdl_lp) {
            *rc += -ds * dl + sigma * mu;
        }
        for ((rc, ds), dl) in rc.soc.iter_mut().zip(&dir.sds_soc).zip(&dir.sdl_soc) {
            *rc -= jordan(ds, dl);
            rc[0] += sigma * mu;
        }
        *rc.norm -= jordan(&dir.sds_norm, &dir.sdl_norm);
        rc.norm[0] += sigma * mu;
        *rc.drift -= jordan(&dir.sds_drift, &dir.sdl_drift);
        rc.drift[0] += sigma * mu;
        kkt.direction(&rc, &mut u, dir);
        let alpha = (STEP_FRACTION * kkt.max_step(dir)).min(1.0);
        if alpha.is_nan() || alpha <= 0.0 {
            return false;
        }
        let x = &mut self.x;
        x.y += dir.dy * alpha;
        for (v, d) in x.t.iter_mut().zip(&dir.dt) {
            *v += alpha * d;
        }
        if p.least_norm {
            x.r += alpha * dir.dr;
            x.s_norm += dir.ds_norm * alpha;
            x.l_norm += dir.dl_norm * alpha;
        }
        if p.drift_g.is_some() {
            x.s_drift += dir.ds_drift * alpha;
            x.l_drift += dir.dl_drift * alpha;
        }
        for r in 0..m {
            x.s_lp[r] += alpha * dir.ds_lp[r];
            x.l_lp[r] += alpha * dir.dl_lp[r];
        }
        for k in 0..nk {
            x.s_soc[k] += dir.ds_soc[k] * alpha;
            x.l_soc[k] += dir.dl_soc[k] * alpha;
        }
        true
    }
}
