//! The linearised KKT system of one interior-point iterate and its solution.
//!
//! The scaled Newton equations reduce to the normal equations
//! `Gᵀ W⁻² G Δx = r`. Each epigraph variable `t_k` enters only its own cone,
//! so that matrix is an arrow: eliminating every `t_k` (a scalar pivot
//! `(W_k⁻²)₀₀ > 0`) leaves a D×D Schur complement in the free coordinates
//! `y` (`z`, and `κ` with the drift bound), factored by Cholesky
//! ([`Normal`]); the least-tension stage's `s` is eliminated the same way,
//! and its cap row `Σ t_k ≤ cap` (`ρ 11ᵀ` in the `t` block) by
//! Sherman–Morrison. [`Kkt::direction`] recovers `Δs`, `Δλ` and their
//! scaled forms from `Δx`; [`Kkt::max_step`] is the line search.

use nalgebra::{Const, SMatrix, SVector, Vector3, Vector5};

use super::ConeProgram;
use super::cones::{Soc3Scaling, Soc5Scaling, SocScaling, jordan_solve, lp_max_step, soc_max_step};
use super::iteration::{Residuals, norm_gtz, norm_gx, soc_gx};

/// A search direction: `Δx`, `Δs`, `Δλ` and the scaled `Δs̃ = W⁻¹Δs`,
/// `Δλ̃ = WΔλ` (in which the line search and the corrector are computed:
/// the scaled point `λ̂` is well centred, the unscaled `s`, `λ` are not).
#[derive(Debug, Clone)]
pub(super) struct Direction<const D: usize> {
    pub(super) dy: SVector<f64, D>,
    pub(super) dt: Vec<f64>,
    pub(super) dr: f64,
    pub(super) ds_norm: Vector5<f64>,
    pub(super) dl_norm: Vector5<f64>,
    pub(super) sds_norm: Vector5<f64>,
    pub(super) sdl_norm: Vector5<f64>,
    pub(super) ds_drift: Vector5<f64>,
    pub(super) dl_drift: Vector5<f64>,
    pub(super) sds_drift: Vector5<f64>,
    pub(super) sdl_drift: Vector5<f64>,
    pub(super) ds_lp: Vec<f64>,
    pub(super) dl_lp: Vec<f64>,
    pub(super) ds_soc: Vec<Vector3<f64>>,
    pub(super) dl_soc: Vec<Vector3<f64>>,
    pub(super) sds_lp: Vec<f64>,
    pub(super) sdl_lp: Vec<f64>,
    pub(super) sds_soc: Vec<Vector3<f64>>,
    pub(super) sdl_soc: Vec<Vector3<f64>>,
}

impl<const D: usize> Direction<D> {
    pub(super) fn sized(p: &ConeProgram<D>) -> Self {
        let (m, k) = (p.lp_c.len(), p.soc_g.len());
        Direction {
            dy: SVector::zeros(),
            dt: vec![0.0; p.epigraph],
            dr: 0.0,
            ds_norm: Vector5::zeros(),
            dl_norm: Vector5::zeros(),
            sds_norm: Vector5::zeros(),
            sdl_norm: Vector5::zeros(),
            ds_drift: Vector5::zeros(),
            dl_drift: Vector5::zeros(),
            sds_drift: Vector5::zeros(),
            sdl_drift: Vector5::zeros(),
            ds_lp: vec![0.0; m],
            dl_lp: vec![0.0; m],
            ds_soc: vec![Vector3::zeros(); k],
            dl_soc: vec![Vector3::zeros(); k],
            sds_lp: vec![0.0; m],
            sdl_lp: vec![0.0; m],
            sds_soc: vec![Vector3::zeros(); k],
            sdl_soc: vec![Vector3::zeros(); k],
        }
    }
}

/// The complementarity targets `r_c` of one solve, per block.
pub(super) struct Targets<'a> {
    pub(super) lp: &'a mut [f64],
    pub(super) soc: &'a mut [Vector3<f64>],
    pub(super) norm: &'a mut Vector5<f64>,
    pub(super) drift: &'a mut Vector5<f64>,
}

/// The factored normal matrix `Gᵀ W⁻² G`: per epigraph block the `t_k`
/// pivot `d_k = (W⁻²)₀₀` and the coupling `m_k = −G_kᵀ W⁻² e₀` (likewise
/// `d_s`, `m_s` for the least-tension stage's `s`), the cap row's
/// Sherman–Morrison terms, and the Cholesky factor of the Schur complement
/// `S = Σ (Gᵀ W⁻² G)|_yy − Σ m_k m_kᵀ / d_k − m_s m_sᵀ / d_s + γ u uᵀ`.
///
/// The cap row `Σ t_k ≤ cap` (scaling `w`, `ρ = w⁻²`) makes the `t` block
/// `A = D + ρ11ᵀ`, `D = diag(d_k)`; with `σ = Σ 1/d_k`,
/// `A⁻¹ = D⁻¹ − γ D⁻¹11ᵀD⁻¹`, `γ = ρ/(1 + ρσ)`, so eliminating `t` adds
/// `γ u uᵀ`, `u = Σ m_k/d_k`, to the Schur complement.
pub(super) struct Normal<const D: usize> {
    pub(super) m: Vec<SVector<f64, D>>,
    pub(super) d: Vec<f64>,
    m_s: SVector<f64, D>,
    d_s: f64,
    gamma: f64,
    /// `None` until a factorisation succeeded.
    pub(super) chol: Option<nalgebra::Cholesky<f64, Const<D>>>,
}

impl<const D: usize> Normal<D> {
    pub(super) fn sized(n: usize) -> Self {
        Normal {
            m: Vec::with_capacity(n),
            d: Vec::with_capacity(n),
            m_s: SVector::zeros(),
            d_s: 1.0,
            gamma: 0.0,
            chol: None,
        }
    }

    pub(super) fn factor(
        &mut self,
        p: &ConeProgram<D>,
        lp_w: &[f64],
        soc: &[Soc3Scaling],
        norm: &Soc5Scaling,
        drift: &Soc5Scaling,
    ) -> bool {
        let mut s = SMatrix::<f64, D, D>::zeros();
        for (c, &w) in p.lp_c.iter().zip(lp_w) {
            s.ger(1.0 / (w * w), c, c, 1.0);
        }
        self.m.clear();
        self.d.clear();
        for (k, (g, sc)) in p.soc_g.iter().zip(soc).enumerate() {
            if k < p.epigraph {
                // Eliminating t_k leaves W⁻² − W⁻²e₀e₀ᵀW⁻²/(W⁻²)₀₀ = P
                // (row and column 0 zero) between G_kᵀ and G_k.
                if sc.v00.is_nan() || sc.v00 <= 0.0 {
                    return false;
                }
                s += g.transpose() * sc.p * g;
                self.m.push(-(g.transpose() * sc.v_e0));
                self.d.push(sc.v00);
            } else {
                let wg = sc.winv * g;
                s += wg.transpose() * wg;
            }
        }
        if let Some(g) = &p.drift_g {
            let wg = drift.winv * g;
            s += wg.transpose() * wg;
        }
        if p.least_norm {
            // `s` is eliminated like a t_k; `G_z = [0; −I]`, so `G_zᵀ P G_z`
            // is P's trailing 4×4 block, in the `z` block of `y`.
            if norm.v00.is_nan() || norm.v00 <= 0.0 {
                return false;
            }
            let mut zz = s.fixed_view_mut::<4, 4>(0, 0);
            zz += norm.p.fixed_view::<4, 4>(1, 1);
            self.m_s = -norm_gtz::<D>(&norm.v_e0);
            self.d_s = norm.v00;
        }
        self.gamma = 0.0;
        if let Some(r) = p.cap_row() {
            let rho = 1.0 / (lp_w[r] * lp_w[r]);
            let sigma: f64 = self.d.iter().map(|d| 1.0 / d).sum();
            let u: SVector<f64, D> = self.m.iter().zip(&self.d).map(|(m, d)| m / *d).sum();
            self.gamma = rho / (1.0 + rho * sigma);
            s.ger(self.gamma, &u, &u, 1.0);
        }
        self.chol = nalgebra::Cholesky::new(s);
        self.chol.is_some()
    }

    /// Solves `Gᵀ W⁻² G [Δy; Δt; Δs] = [ry; rt; rs]` (`rt`, `rs` overwritten
    /// by `Δt`, `Δs`; `rs` is ignored without the least-tension block); zero
    /// without a factorisation (callers check [`Normal::factor`]).
    pub(super) fn solve(
        &self,
        ry: &SVector<f64, D>,
        rt: &mut [f64],
        rs: &mut f64,
    ) -> SVector<f64, D> {
        let mut rhs = *ry;
        let mut tilt = 0.0;
        for ((m, d), r) in self.m.iter().zip(&self.d).zip(rt.iter()) {
            rhs -= m * (r / d);
            tilt += r / d;
        }
        if self.gamma != 0.0 {
            let u: SVector<f64, D> = self.m.iter().zip(&self.d).map(|(m, d)| m / *d).sum();
            rhs += u * (self.gamma * tilt);
        }
        rhs -= self.m_s * (*rs / self.d_s);
        let dy = self
            .chol
            .as_ref()
            .map_or(SVector::zeros(), |c| c.solve(&rhs));
        let mut tilt = 0.0;
        for ((m, d), r) in self.m.iter().zip(&self.d).zip(rt.iter_mut()) {
            *r -= m.dot(&dy);
            tilt += *r / d;
        }
        for (d, r) in self.d.iter().zip(rt.iter_mut()) {
            *r = (*r - self.gamma * tilt) / d;
        }
        *rs = (*rs - self.m_s.dot(&dy)) / self.d_s;
        dy
    }
}

/// `[Δs, Δs̃, Δλ̃, Δλ]` of one SOC(M) block from its `Δs` and the scaled
/// complementarity target `q` (`Δλ̃ = q − Δs̃`).
fn scaled_step<const M: usize>(
    sc: &SocScaling<M>,
    ds: SVector<f64, M>,
    q: &SVector<f64, M>,
) -> [SVector<f64, M>; 4] {
    let sds = sc.winv * ds;
    let sdl = q - sds;
    [ds, sds, sdl, sc.winv * sdl]
}

/// The linearised KKT system at one iterate.
pub(super) struct Kkt<'a, const D: usize> {
    pub(super) p: &'a ConeProgram<D>,
    pub(super) lp_w: &'a [f64],
    pub(super) lp_lh: &'a [f64],
    pub(super) soc: &'a [Soc3Scaling],
    pub(super) norm: &'a Soc5Scaling,
    pub(super) drift: &'a Soc5Scaling,
    pub(super) normal: &'a Normal<D>,
    pub(super) res: &'a Residuals<D>,
}

impl<const D: usize> Kkt<'_, D> {
    /// Solves `Gᵀ Δλ = −r_d`, `G Δx + Δs = −r_p`,
    /// `λ̂ ∘ (W⁻¹Δs + WΔλ) = r_c`. With `q = λ̂ \ r_c` the last is
    /// `Δλ̃ = q − Δs̃`, so `Δλ = W⁻²(GΔx + r_p) + W⁻¹q` and
    /// `Gᵀ W⁻² G Δx = −r_d − Gᵀ W⁻¹(W⁻¹r_p + q)`; `Δs = −r_p − GΔx`.
    /// `u` holds `W⁻¹(W⁻¹r_p + q)` of the SOC(3) and SOC(5) blocks.
    pub(super) fn direction(
        &self,
        rc: &Targets,
        u: &mut (&mut [Vector3<f64>], &mut Vector5<f64>, &mut Vector5<f64>),
        dir: &mut Direction<D>,
    ) {
        let (p, res) = (self.p, self.res);
        let (u_soc, u_norm, u_drift) = u;
        let mut ry = -res.rd_y;
        // The cap row's `Gᵀ W⁻¹(W⁻¹r_p + q)`, on every t_k.
        let mut cap = 0.0;
        // The scaled complementarity targets q are kept in the scaled-Δλ
        // slots until Δs̃ is known.
        for (r, rc) in rc.lp.iter().enumerate() {
            let w = self.lp_w[r];
            let q = rc / self.lp_lh[r];
            dir.sdl_lp[r] = q;
            let e = (res.rp_lp[r] / w + q) / w;
            ry -= p.lp_c[r] * e;
            if p.cap_row() == Some(r) {
                cap = e;
            }
        }
        for k in 0..p.soc_g.len() {
            let sc = &self.soc[k];
            let q = jordan_solve(&sc.lh, &rc.soc[k]);
            dir.sdl_soc[k] = q;
            u_soc[k] = sc.winv * (sc.winv * res.rp_soc[k] + q);
            ry -= p.soc_g[k].transpose() * u_soc[k];
        }
        for ((dt, rd), u) in dir.dt.iter_mut().zip(&res.rd_t).zip(u_soc.iter()) {
            *dt = -rd + u[0] - cap;
        }
        if let Some(g) = &p.drift_g {
            let sc = self.drift;
            let q = jordan_solve(&sc.lh, rc.drift);
            dir.sdl_drift = q;
            **u_drift = sc.winv * (sc.winv * res.rp_drift + q);
            ry -= g.transpose() * **u_drift;
        }
        dir.dr = 0.0;
        if p.least_norm {
            let sc = self.norm;
            let q = jordan_solve(&sc.lh, rc.norm);
            dir.sdl_norm = q;
            **u_norm = sc.winv * (sc.winv * res.rp_norm + q);
            ry -= norm_gtz::<D>(u_norm);
            dir.dr = -res.rd_r + u_norm[0];
        }
        dir.dy = self.normal.solve(&ry, &mut dir.dt, &mut dir.dr);
        let dt_sum: f64 = dir.dt.iter().sum();
        for r in 0..p.lp_c.len() {
            let w = self.lp_w[r];
            let mut ds = -res.rp_lp[r] - p.lp_c[r].dot(&dir.dy);
            if p.cap_row() == Some(r) {
                ds -= dt_sum;
            }
            let sds = ds / w;
            let sdl = dir.sdl_lp[r] - sds;
            dir.ds_lp[r] = ds;
            dir.sds_lp[r] = sds;
            dir.sdl_lp[r] = sdl;
            dir.dl_lp[r] = sdl / w;
        }
        for k in 0..p.soc_g.len() {
            let sc = &self.soc[k];
            let ds = -res.rp_soc[k] - soc_gx(p, k, &dir.dy, &dir.dt);
            let sds = sc.winv * ds;
            let sdl = dir.sdl_soc[k] - sds;
            dir.ds_soc[k] = ds;
            dir.sds_soc[k] = sds;
            dir.sdl_soc[k] = sdl;
            dir.dl_soc[k] = sc.winv * sdl;
        }
        if let Some(g) = &p.drift_g {
            let ds = -res.rp_drift - g * dir.dy;
            [dir.ds_drift, dir.sds_drift, dir.sdl_drift, dir.dl_drift] =
                scaled_step(self.drift, ds, &dir.sdl_drift);
        }
        if p.least_norm {
            let ds = -res.rp_norm - norm_gx(&dir.dy, dir.dr);
            [dir.ds_norm, dir.sds_norm, dir.sdl_norm, dir.dl_norm] =
                scaled_step(self.norm, ds, &dir.sdl_norm);
        }
    }

    /// Largest common step keeping `λ̂ + αΔs̃` and `λ̂ + αΔλ̃` in `K` (the
    /// same as for `s`, `λ`, since `W` is an automorphism of `K`, but
    /// computed where the point is well centred).
    pub(super) fn max_step(&self, dir: &Direction<D>) -> f64 {
        let mut a = f64::INFINITY;
        for r in 0..self.lp_lh.len() {
            a = a
                .min(lp_max_step(self.lp_lh[r], dir.sds_lp[r]))
                .min(lp_max_step(self.lp_lh[r], dir.sdl_lp[r]));
        }
        for (k, sc) in self.soc.iter().enumerate() {
            a = a
                .min(soc_max_step(&sc.lh, &dir.sds_soc[k]))
                .min(soc_max_step(&sc.lh, &dir.sdl_soc[k]));
        }
        if self.p.least_norm {
            a = a
                .min(soc_max_step(&self.norm.lh, &dir.sds_norm))
                .min(soc_max_step(&self.norm.lh, &dir.sdl_norm));
        }
        if self.p.drift_g.is_some() {
            a = a
                .min(soc_max_step(&self.drift.lh, &dir.sds_drift))
                .min(soc_max_step(&self.drift.lh, &dir.sdl_drift));
        }
        a
    }
}
