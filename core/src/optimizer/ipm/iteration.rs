//! One iteration of the interior-point method: the iterate, its residuals
//! and merit, and Mehrotra's predictor–corrector step.
//!
//! The step scales every cone at the current point (Nesterov–Todd), solves
//! the linearised KKT system twice with one factorisation (affine predictor,
//! then the centred corrector with its second-order term) and moves to
//! [`STEP_FRACTION`] of the way to the cone boundary.

use nalgebra::{Vector3, Vector4, Vector5};

use super::cones::{Soc3Scaling, Soc5Scaling, jordan};
use super::kkt::Kkt;
use super::{ConeProgram, Ipm};

/// Fraction of the step to the cone boundary taken (keeps iterates interior).
const STEP_FRACTION: f64 = 0.99;

/// One iterate `(x, s, λ)`, `x = [z; t; r]` (`r` the least-tension
/// stage's `s ≥ ‖z‖`, named apart from the slacks).
#[derive(Debug, Clone)]
pub(super) struct Point {
    pub(super) z: Vector4<f64>,
    pub(super) t: Vec<f64>,
    pub(super) r: f64,
    pub(super) s_norm: Vector5<f64>,
    pub(super) l_norm: Vector5<f64>,
    pub(super) s_lp: Vec<f64>,
    pub(super) l_lp: Vec<f64>,
    pub(super) s_soc: Vec<Vector3<f64>>,
    pub(super) l_soc: Vec<Vector3<f64>>,
}

impl Point {
    pub(super) fn sized(p: &ConeProgram) -> Self {
        let (m, k) = (p.lp_c.len(), p.soc_g.len());
        Point {
            z: Vector4::zeros(),
            t: vec![0.0; p.epigraph],
            r: 0.0,
            s_norm: Vector5::zeros(),
            l_norm: Vector5::zeros(),
            s_lp: vec![0.0; m],
            l_lp: vec![0.0; m],
            s_soc: vec![Vector3::zeros(); k],
            l_soc: vec![Vector3::zeros(); k],
        }
    }

    /// Copies `other` without allocating.
    pub(super) fn assign(&mut self, other: &Point) {
        self.z = other.z;
        self.t.copy_from_slice(&other.t);
        self.r = other.r;
        self.s_norm = other.s_norm;
        self.l_norm = other.l_norm;
        self.s_lp.copy_from_slice(&other.s_lp);
        self.l_lp.copy_from_slice(&other.l_lp);
        self.s_soc.copy_from_slice(&other.s_soc);
        self.l_soc.copy_from_slice(&other.l_soc);
    }
}

/// `G_k [z; t]` for SOC block `k`.
pub(super) fn soc_gx(p: &ConeProgram, k: usize, z: &Vector4<f64>, t: &[f64]) -> Vector3<f64> {
    let mut y = p.soc_g[k] * z;
    if k < p.epigraph {
        y[0] -= t[k];
    }
    y
}

/// `G [z; r]` for the least-tension stage's block `[r; z] ∈ SOC(5)`
/// (`h = 0`, so the slack is `−G x = [r; z]`).
pub(super) fn norm_gx(z: &Vector4<f64>, r: f64) -> Vector5<f64> {
    -Vector5::new(r, z[0], z[1], z[2], z[3])
}

/// `G_zᵀ y` of that block (`G_z = [0; −I]`).
pub(super) fn norm_gtz(y: &Vector5<f64>) -> Vector4<f64> {
    -Vector4::new(y[1], y[2], y[3], y[4])
}

/// Residuals `r_p = Gx + s − h`, `r_d = c + Gᵀλ` of a point.
pub(super) struct Residuals {
    pub(super) rd_z: Vector4<f64>,
    pub(super) rd_t: Vec<f64>,
    pub(super) rd_r: f64,
    pub(super) rp_norm: Vector5<f64>,
    pub(super) rp_lp: Vec<f64>,
    pub(super) rp_soc: Vec<Vector3<f64>>,
}

impl Residuals {
    pub(super) fn sized(p: &ConeProgram) -> Self {
        Residuals {
            rd_z: Vector4::zeros(),
            rd_t: vec![0.0; p.epigraph],
            rd_r: 0.0,
            rp_norm: Vector5::zeros(),
            rp_lp: vec![0.0; p.lp_c.len()],
            rp_soc: vec![Vector3::zeros(); p.soc_g.len()],
        }
    }
}

impl Ipm<'_> {
    /// Residuals and merit of the current iterate; records the best.
    /// Returns `(pres, dres, gap, rel_gap)`.
    pub(super) fn evaluate(&mut self) -> (f64, f64, f64, f64) {
        let (p, x, res) = (self.p, &self.x, &mut self.res);
        let (m, nk, n) = (p.lp_c.len(), p.soc_g.len(), p.epigraph);
        let (mut gap, mut pres2, mut dres2) = (0.0, 0.0, 0.0);
        res.rd_z = Vector4::zeros();
        let t_sum: f64 = x.t.iter().sum();
        for r in 0..m {
            res.rp_lp[r] = p.lp_c[r].dot(&x.z) + x.s_lp[r] - p.lp_d[r];
            res.rd_z += p.lp_c[r] * x.l_lp[r];
            gap += x.s_lp[r] * x.l_lp[r];
        }
        // The cap row's Σ t_k, and its dual in every t_k's residual.
        let cap_dual = p.cap_row().map_or(0.0, |r| {
            res.rp_lp[r] += t_sum;
            x.l_lp[r]
        });
        pres2 += res.rp_lp.iter().map(|r| r * r).sum::<f64>();
        for k in 0..nk {
            res.rp_soc[k] = soc_gx(p, k, &x.z, &x.t) + x.s_soc[k] - p.soc_h[k];
            pres2 += res.rp_soc[k].norm_squared();
            res.rd_z += p.soc_g[k].transpose() * x.l_soc[k];
            if k < n {
                res.rd_t[k] = p.t_cost() - x.l_soc[k][0] + cap_dual;
                dres2 += res.rd_t[k] * res.rd_t[k];
            }
            gap += x.s_soc[k].dot(&x.l_soc[k]);
        }
        let mut pcost = p.t_cost() * t_sum;
        if p.least_norm {
            res.rp_norm = norm_gx(&x.z, x.r) + x.s_norm;
            pres2 += res.rp_norm.norm_squared();
            res.rd_z += norm_gtz(&x.l_norm);
            res.rd_r = 1.0 - x.l_norm[0];
            dres2 += res.rd_r * res.rd_r;
            gap += x.s_norm.dot(&x.l_norm);
            pcost += x.r;
        }
        dres2 += res.rd_z.norm_squared();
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

    /// One predictor–corrector step; `false` on a numerical failure.
    pub(super) fn step(&mut self, gap: f64) -> bool {
        let p = self.p;
        let (m, nk) = (p.lp_c.len(), p.soc_g.len());
        let x = &mut self.x;
        let mu = gap / self.degree;
        for r in 0..m {
            let (s, l) = (x.s_lp[r], x.l_lp[r]);
            if !(s > 0.0 && l > 0.0) {
                return false;
            }
            self.lp_w[r] = (s / l).sqrt();
            self.lp_lh[r] = (s * l).sqrt();
        }
        for k in 0..nk {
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
        if !self
            .normal
            .factor(p, &self.lp_w, &self.soc_sc, &self.norm_sc)
        {
            return false;
        }
        let kkt = Kkt {
            p,
            lp_w: &self.lp_w,
            lp_lh: &self.lp_lh,
            soc: &self.soc_sc,
            norm: &self.norm_sc,
            normal: &self.normal,
            res: &self.res,
        };
        let (rc_lp, rc_soc, dir) = (&mut self.rc_lp, &mut self.rc_soc, &mut self.dir);
        let rc_norm = &mut self.rc_norm;
        let mut u = (&mut self.u_soc[..], &mut self.u_norm);

        // Predictor: λ̂ ∘ (Δs̃ + Δλ̃) = −λ̂ ∘ λ̂.
        for (rc, lh) in rc_lp.iter_mut().zip(kkt.lp_lh) {
            *rc = -lh * lh;
        }
        for (rc, sc) in rc_soc.iter_mut().zip(kkt.soc) {
            *rc = -jordan(&sc.lh, &sc.lh);
        }
        *rc_norm = -jordan(&kkt.norm.lh, &kkt.norm.lh);
        kkt.direction(rc_lp, rc_soc, rc_norm, &mut u, dir);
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
        let sigma = (gap_aff / gap).clamp(0.0, 1.0).powi(3);

        // Corrector: λ̂ ∘ (Δs̃ + Δλ̃) = −λ̂ ∘ λ̂ − Δs̃ₐ ∘ Δλ̃ₐ + σμe.
        for ((rc, ds), dl) in rc_lp.iter_mut().zip(&dir.sds_lp).zip(&dir.sdl_lp) {
            *rc += -ds * dl + sigma * mu;
        }
        for ((rc, ds), dl) in rc_soc.iter_mut().zip(&dir.sds_soc).zip(&dir.sdl_soc) {
            *rc -= jordan(ds, dl);
            rc[0] += sigma * mu;
        }
        *rc_norm -= jordan(&dir.sds_norm, &dir.sdl_norm);
        rc_norm[0] += sigma * mu;
        kkt.direction(rc_lp, rc_soc, rc_norm, &mut u, dir);
        let alpha = (STEP_FRACTION * kkt.max_step(dir)).min(1.0);
        if alpha.is_nan() || alpha <= 0.0 {
            return false;
        }
        x.z += dir.dz * alpha;
        for (v, d) in x.t.iter_mut().zip(&dir.dt) {
            *v += alpha * d;
        }
        if p.least_norm {
            x.r += alpha * dir.dr;
            x.s_norm += dir.ds_norm * alpha;
            x.l_norm += dir.dl_norm * alpha;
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
