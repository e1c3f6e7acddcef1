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

use nalgebra::{DMatrix, DVector, Matrix2, Matrix3, Matrix3x4, Matrix4, Vector3, Vector4};

/// Fraction of the step to the cone boundary taken (keeps iterates interior).
const STEP_FRACTION: f64 = 0.99;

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

/// `√(a² + b²)`: libm's `hypot` (overflow-safe, ~30 ns) dominated the
/// iteration; the values here are far from overflow, and an overflow would
/// only produce a non-finite merit, on which the fast path declines.
fn norm2(a: f64, b: f64) -> f64 {
    (a * a + b * b).sqrt()
}

/// `√(x₀² − ‖x₁‖²)` for `x` in the interior of SOC(3), factored as
/// `(x₀ − ‖x₁‖)(x₀ + ‖x₁‖)` to limit cancellation; `None` outside.
fn j_norm(x: &Vector3<f64>) -> Option<f64> {
    let r = norm2(x[1], x[2]);
    let d = (x[0] - r) * (x[0] + r);
    (x[0] > r && d > 0.0).then(|| d.sqrt())
}

/// `J x` with `J = diag(1, −1, −1)`.
fn j(x: &Vector3<f64>) -> Vector3<f64> {
    Vector3::new(x[0], -x[1], -x[2])
}

/// Nesterov–Todd scaling of one SOC(3) block: the symmetric `W` with
/// `W λ = W⁻¹ s` (`lh`, the scaled point): `W⁻¹`, and what the normal equations
/// need of `W⁻²` (never formed: its condition number exceeds double
/// precision near the optimum).
#[derive(Debug, Clone, Copy)]
struct SocScaling {
    winv: Matrix3<f64>,
    lh: Vector3<f64>,
    /// `P`, the Schur complement of `(W⁻²)₀₀` in `W⁻²`.
    p: Matrix2<f64>,
    /// `W⁻²e₀ = W⁻¹(W⁻¹e₀)`.
    v_e0: Vector3<f64>,
    /// `(W⁻²)₀₀ = ‖W⁻¹e₀‖²`.
    v00: f64,
}

impl SocScaling {
    /// `W = I` (the initial-point least-squares problems).
    fn identity() -> Self {
        SocScaling {
            winv: Matrix3::identity(),
            lh: Vector3::new(1.0, 0.0, 0.0),
            p: Matrix2::identity(),
            v_e0: Vector3::new(1.0, 0.0, 0.0),
            v00: 1.0,
        }
    }

    /// Vandenberghe (2010) §4.2 / CVXOPT's `compute_scaling`: with
    /// `s̄ = s/‖s‖_J`, `λ̄ = λ/‖λ‖_J`, `γ = √((1 + s̄ᵀλ̄)/2)`, the scaling point
    /// `w̄ = (s̄ + Jλ̄)/(2γ)` (`w̄ᵀJw̄ = 1`) and `β = (‖s‖_J/‖λ‖_J)^{1/2}`:
    /// `W² = β²(2w̄w̄ᵀ − J)` (so `W²λ = s`); its square root is
    /// `W = β(2vvᵀ − J)` with `v = (w̄ + e)/√(2(w̄₀ + 1))`, and
    /// `W⁻¹ = β⁻¹(2Jvvᵀ J − J)`.
    fn new(s: &Vector3<f64>, l: &Vector3<f64>) -> Option<Self> {
        let sn = j_norm(s)?;
        let ln = j_norm(l)?;
        let sb = s / sn;
        let lb = l / ln;
        let gamma = (0.5 * (1.0 + sb.dot(&lb))).sqrt();
        let wb = (sb + j(&lb)) / (2.0 * gamma);
        let beta = (sn / ln).sqrt();
        let mut v = wb;
        v[0] += 1.0;
        v /= (2.0 * (wb[0] + 1.0)).sqrt();
        let jm = Matrix3::from_diagonal(&Vector3::new(1.0, -1.0, -1.0));
        let w = (v * v.transpose() * 2.0 - jm) * beta;
        let jv = j(&v);
        let winv = (jv * jv.transpose() * 2.0 - jm) / beta;
        // Eliminating t from an epigraph cone needs the Schur complement of
        // V₀₀ = β⁻²(2w̄₀² − 1) in V = W⁻² = β⁻²(2Jw̄w̄ᵀJ − J),
        // `P = V₁₁ − V₁₀V₀₁/V₀₀`. Near the optimum w̄₀ grows like μ^{-1/2} and
        // the subtraction cancels catastrophically; in closed form
        // (w̄₀² − ‖w̄₁‖² = 1) it is `P = β⁻²((I − ŵŵᵀ) + ŵŵᵀ/(2w̄₀² − 1))`,
        // ŵ = w̄₁/‖w̄₁‖.
        let w1 = nalgebra::Vector2::new(wb[1], wb[2]);
        let r = w1.norm();
        let along = 1.0 / (2.0 * wb[0] * wb[0] - 1.0);
        let b2 = beta * beta;
        let p = if r > 0.0 {
            let u = w1 / r;
            (Matrix2::identity() + u * u.transpose() * (along - 1.0)) / b2
        } else {
            Matrix2::identity() / b2
        };
        let c = winv.column(0).into_owned();
        Some(SocScaling {
            winv,
            lh: w * l,
            p,
            v_e0: winv * c,
            v00: c.norm_squared(),
        })
    }
}

/// Jordan product of SOC(3): `u ∘ v = (uᵀv, u₀v₁ + v₀u₁)`.
fn jordan(u: &Vector3<f64>, v: &Vector3<f64>) -> Vector3<f64> {
    Vector3::new(
        u.dot(v),
        u[0] * v[1] + v[0] * u[1],
        u[0] * v[2] + v[0] * u[2],
    )
}

/// Solves `λ ∘ q = r` for `λ` in the interior of SOC(3) (the arrow matrix
/// `[[λ₀, λ₁ᵀ], [λ₁, λ₀I]]` inverted in closed form).
fn jordan_solve(l: &Vector3<f64>, r: &Vector3<f64>) -> Vector3<f64> {
    let n1 = norm2(l[1], l[2]);
    let det = (l[0] - n1) * (l[0] + n1);
    let q0 = (l[0] * r[0] - l[1] * r[1] - l[2] * r[2]) / det;
    Vector3::new(q0, (r[1] - q0 * l[1]) / l[0], (r[2] - q0 * l[2]) / l[0])
}

/// Largest `α` with `x + α d ∈ SOC(3)` for `x` interior (∞ if every α ≥ 0
/// works): `x` is mapped to the identity by a hyperbolic rotation (an
/// automorphism of the cone), after which the step is limited by
/// `1 + αρ₀ ≥ α‖ρ₁‖` (the formula of ECOS' line search).
fn soc_max_step(x: &Vector3<f64>, d: &Vector3<f64>) -> f64 {
    let Some(xn) = j_norm(x) else {
        return 0.0;
    };
    let xb = x / xn;
    let rho0 = (xb[0] * d[0] - xb[1] * d[1] - xb[2] * d[2]) / xn;
    let factor = (rho0 + d[0] / xn) / (xb[0] + 1.0);
    let r1 = d[1] / xn - factor * xb[1];
    let r2 = d[2] / xn - factor * xb[2];
    let sigma = norm2(r1, r2) - rho0;
    if sigma > 0.0 {
        1.0 / sigma
    } else {
        f64::INFINITY
    }
}

/// Largest `α` with `x + α d ≥ 0` for `x > 0`.
fn lp_max_step(x: f64, d: f64) -> f64 {
    if d < 0.0 { -x / d } else { f64::INFINITY }
}

/// One iterate `(z, t, s, λ)`.
#[derive(Debug, Clone)]
struct Point {
    z: Vector4<f64>,
    t: Vec<f64>,
    s_lp: Vec<f64>,
    l_lp: Vec<f64>,
    s_soc: Vec<Vector3<f64>>,
    l_soc: Vec<Vector3<f64>>,
}

impl Point {
    fn sized(p: &ConeProgram) -> Self {
        let (m, k) = (p.lp_c.len(), p.soc_g.len());
        Point {
            z: Vector4::zeros(),
            t: vec![0.0; p.epigraph],
            s_lp: vec![0.0; m],
            l_lp: vec![0.0; m],
            s_soc: vec![Vector3::zeros(); k],
            l_soc: vec![Vector3::zeros(); k],
        }
    }

    /// Copies `other` without allocating.
    fn assign(&mut self, other: &Point) {
        self.z = other.z;
        self.t.copy_from_slice(&other.t);
        self.s_lp.copy_from_slice(&other.s_lp);
        self.l_lp.copy_from_slice(&other.l_lp);
        self.s_soc.copy_from_slice(&other.s_soc);
        self.l_soc.copy_from_slice(&other.l_soc);
    }
}

/// A search direction: `Δx`, `Δs`, `Δλ` and the scaled `Δs̃ = W⁻¹Δs`,
/// `Δλ̃ = WΔλ` (in which the line search and the corrector are computed:
/// the scaled point `λ̂` is well centred, the unscaled `s`, `λ` are not).
#[derive(Debug, Clone)]
struct Direction {
    dz: Vector4<f64>,
    dt: Vec<f64>,
    ds_lp: Vec<f64>,
    dl_lp: Vec<f64>,
    ds_soc: Vec<Vector3<f64>>,
    dl_soc: Vec<Vector3<f64>>,
    sds_lp: Vec<f64>,
    sdl_lp: Vec<f64>,
    sds_soc: Vec<Vector3<f64>>,
    sdl_soc: Vec<Vector3<f64>>,
}

impl Direction {
    fn sized(p: &ConeProgram) -> Self {
        let (m, k) = (p.lp_c.len(), p.soc_g.len());
        Direction {
            dz: Vector4::zeros(),
            dt: vec![0.0; p.epigraph],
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

/// The factored normal matrix `Gᵀ W⁻² G`: per epigraph block the `t_k`
/// pivot `d_k = (W⁻²)₀₀` and the coupling `m_k = −G_kᵀ W⁻² e₀`, and the
/// Cholesky factor of the Schur complement
/// `S = Σ (Gᵀ W⁻² G)|_zz − Σ m_k m_kᵀ / d_k`.
struct Normal {
    m: Vec<Vector4<f64>>,
    d: Vec<f64>,
    /// `None` until a factorisation succeeded.
    chol: Option<nalgebra::Cholesky<f64, nalgebra::U4>>,
}

impl Normal {
    fn factor(&mut self, p: &ConeProgram, lp_w: &[f64], soc: &[SocScaling]) -> bool {
        let mut s = Matrix4::zeros();
        for (c, &w) in p.lp_c.iter().zip(lp_w) {
            s.ger(1.0 / (w * w), c, c, 1.0);
        }
        self.m.clear();
        self.d.clear();
        for (k, (g, sc)) in p.soc_g.iter().zip(soc).enumerate() {
            if k < p.epigraph {
                // Eliminating t_k leaves W⁻² − W⁻²e₀e₀ᵀW⁻²/(W⁻²)₀₀ =
                // [[0, 0], [0, P]] between G_kᵀ and G_k: row 0 drops out.
                if sc.v00.is_nan() || sc.v00 <= 0.0 {
                    return false;
                }
                let g12 = g.fixed_rows::<2>(1);
                s += g12.transpose() * sc.p * g12;
                self.m.push(-(g.transpose() * sc.v_e0));
                self.d.push(sc.v00);
            } else {
                let wg = sc.winv * g;
                s += wg.transpose() * wg;
            }
        }
        self.chol = nalgebra::Cholesky::new(s);
        self.chol.is_some()
    }

    /// Solves `Gᵀ W⁻² G [Δz; Δt] = [rz; rt]` (`rt` overwritten by `Δt`);
    /// zero without a factorisation (callers check [`Normal::factor`]).
    fn solve(&self, rz: &Vector4<f64>, rt: &mut [f64]) -> Vector4<f64> {
        let mut rhs = *rz;
        for ((m, d), r) in self.m.iter().zip(&self.d).zip(rt.iter()) {
            rhs -= m * (r / d);
        }
        let dz = self
            .chol
            .as_ref()
            .map_or(Vector4::zeros(), |c| c.solve(&rhs));
        for ((m, d), r) in self.m.iter().zip(&self.d).zip(rt.iter_mut()) {
            *r = (*r - m.dot(&dz)) / d;
        }
        dz
    }
}

/// Moves a point into the interior of `K` the way CVXOPT's initialisation
/// does: if `α = max_b(−λ_min(x_b)) ≥ −1e-8·max(1, ‖x‖)`, add `(1 + α) e`.
fn shift_into_cone(lp: &mut [f64], soc: &mut [Vector3<f64>]) {
    let worst = lp
        .iter()
        .map(|&x| -x)
        .chain(soc.iter().map(|x| norm2(x[1], x[2]) - x[0]))
        .fold(f64::NEG_INFINITY, f64::max);
    let norm = (lp.iter().map(|x| x * x).sum::<f64>()
        + soc.iter().map(|x| x.norm_squared()).sum::<f64>())
    .sqrt();
    if worst >= -1e-8 * norm.max(1.0) {
        let shift = 1.0 + worst;
        lp.iter_mut().for_each(|x| *x += shift);
        soc.iter_mut().for_each(|x| x[0] += shift);
    }
}

/// `G_k [z; t]` for SOC block `k`.
fn soc_gx(p: &ConeProgram, k: usize, z: &Vector4<f64>, t: &[f64]) -> Vector3<f64> {
    let mut y = p.soc_g[k] * z;
    if k < p.epigraph {
        y[0] -= t[k];
    }
    y
}

/// Residuals `r_p = Gx + s − h`, `r_d = c + Gᵀλ` of a point.
struct Residuals {
    rd_z: Vector4<f64>,
    rd_t: Vec<f64>,
    rp_lp: Vec<f64>,
    rp_soc: Vec<Vector3<f64>>,
}

impl Residuals {
    fn sized(p: &ConeProgram) -> Self {
        Residuals {
            rd_z: Vector4::zeros(),
            rd_t: vec![0.0; p.epigraph],
            rp_lp: vec![0.0; p.lp_c.len()],
            rp_soc: vec![Vector3::zeros(); p.soc_g.len()],
        }
    }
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

    /// Residuals and merit of the current iterate; records the best.
    /// Returns `(pres, dres, gap, rel_gap)`.
    fn evaluate(&mut self) -> (f64, f64, f64, f64) {
        let (p, x, res) = (self.p, &self.x, &mut self.res);
        let (m, nk, n) = (p.lp_c.len(), p.soc_g.len(), p.epigraph);
        let (mut gap, mut pres2, mut dres2) = (0.0, 0.0, 0.0);
        res.rd_z = Vector4::zeros();
        for r in 0..m {
            res.rp_lp[r] = p.lp_c[r].dot(&x.z) + x.s_lp[r] - p.lp_d[r];
            pres2 += res.rp_lp[r] * res.rp_lp[r];
            res.rd_z += p.lp_c[r] * x.l_lp[r];
            gap += x.s_lp[r] * x.l_lp[r];
        }
        for k in 0..nk {
            res.rp_soc[k] = soc_gx(p, k, &x.z, &x.t) + x.s_soc[k] - p.soc_h[k];
            pres2 += res.rp_soc[k].norm_squared();
            res.rd_z += p.soc_g[k].transpose() * x.l_soc[k];
            if k < n {
                res.rd_t[k] = 1.0 - x.l_soc[k][0];
                dres2 += res.rd_t[k] * res.rd_t[k];
            }
            gap += x.s_soc[k].dot(&x.l_soc[k]);
        }
        dres2 += res.rd_z.norm_squared();
        let pcost: f64 = x.t.iter().sum();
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

    /// One predictor–corrector step; `false` on a numerical failure.
    fn step(&mut self, gap: f64) -> bool {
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
            match SocScaling::new(&x.s_soc[k], &x.l_soc[k]) {
                Some(sc) => self.soc_sc[k] = sc,
                None => return false,
            }
        }
        if !self.normal.factor(p, &self.lp_w, &self.soc_sc) {
            return false;
        }
        let kkt = Kkt {
            p,
            lp_w: &self.lp_w,
            lp_lh: &self.lp_lh,
            soc: &self.soc_sc,
            normal: &self.normal,
            res: &self.res,
        };
        let (rc_lp, rc_soc, dir) = (&mut self.rc_lp, &mut self.rc_soc, &mut self.dir);

        // Predictor: λ̂ ∘ (Δs̃ + Δλ̃) = −λ̂ ∘ λ̂.
        for (rc, lh) in rc_lp.iter_mut().zip(kkt.lp_lh) {
            *rc = -lh * lh;
        }
        for (rc, sc) in rc_soc.iter_mut().zip(kkt.soc) {
            *rc = -jordan(&sc.lh, &sc.lh);
        }
        kkt.direction(rc_lp, rc_soc, &mut self.u_soc, dir);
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
        let sigma = (gap_aff / gap).clamp(0.0, 1.0).powi(3);

        // Corrector: λ̂ ∘ (Δs̃ + Δλ̃) = −λ̂ ∘ λ̂ − Δs̃ₐ ∘ Δλ̃ₐ + σμe.
        for ((rc, ds), dl) in rc_lp.iter_mut().zip(&dir.sds_lp).zip(&dir.sdl_lp) {
            *rc += -ds * dl + sigma * mu;
        }
        for ((rc, ds), dl) in rc_soc.iter_mut().zip(&dir.sds_soc).zip(&dir.sdl_soc) {
            *rc -= jordan(ds, dl);
            rc[0] += sigma * mu;
        }
        kkt.direction(rc_lp, rc_soc, &mut self.u_soc, dir);
        let alpha = (STEP_FRACTION * kkt.max_step(dir)).min(1.0);
        if alpha.is_nan() || alpha <= 0.0 {
            return false;
        }
        x.z += dir.dz * alpha;
        for (v, d) in x.t.iter_mut().zip(&dir.dt) {
            *v += alpha * d;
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

/// The linearised KKT system at one iterate.
struct Kkt<'a> {
    p: &'a ConeProgram,
    lp_w: &'a [f64],
    lp_lh: &'a [f64],
    soc: &'a [SocScaling],
    normal: &'a Normal,
    res: &'a Residuals,
}

impl Kkt<'_> {
    /// Solves `Gᵀ Δλ = −r_d`, `G Δx + Δs = −r_p`,
    /// `λ̂ ∘ (W⁻¹Δs + WΔλ) = r_c`. With `q = λ̂ \ r_c` the last is
    /// `Δλ̃ = q − Δs̃`, so `Δλ = W⁻²(GΔx + r_p) + W⁻¹q` and
    /// `Gᵀ W⁻² G Δx = −r_d − Gᵀ W⁻¹(W⁻¹r_p + q)`; `Δs = −r_p − GΔx`.
    fn direction(
        &self,
        rc_lp: &[f64],
        rc_soc: &[Vector3<f64>],
        u_soc: &mut [Vector3<f64>],
        dir: &mut Direction,
    ) {
        let (p, res) = (self.p, self.res);
        let mut rz = -res.rd_z;
        // The scaled complementarity targets q are kept in the scaled-Δλ
        // slots until Δs̃ is known.
        for (r, rc) in rc_lp.iter().enumerate() {
            let w = self.lp_w[r];
            let q = rc / self.lp_lh[r];
            dir.sdl_lp[r] = q;
            rz -= p.lp_c[r] * ((res.rp_lp[r] / w + q) / w);
        }
        for k in 0..p.soc_g.len() {
            let sc = &self.soc[k];
            let q = jordan_solve(&sc.lh, &rc_soc[k]);
            dir.sdl_soc[k] = q;
            u_soc[k] = sc.winv * (sc.winv * res.rp_soc[k] + q);
            rz -= p.soc_g[k].transpose() * u_soc[k];
        }
        for ((dt, rd), u) in dir.dt.iter_mut().zip(&res.rd_t).zip(u_soc.iter()) {
            *dt = -rd + u[0];
        }
        dir.dz = self.normal.solve(&rz, &mut dir.dt);
        for r in 0..p.lp_c.len() {
            let w = self.lp_w[r];
            let ds = -res.rp_lp[r] - p.lp_c[r].dot(&dir.dz);
            let sds = ds / w;
            let sdl = dir.sdl_lp[r] - sds;
            dir.ds_lp[r] = ds;
            dir.sds_lp[r] = sds;
            dir.sdl_lp[r] = sdl;
            dir.dl_lp[r] = sdl / w;
        }
        for k in 0..p.soc_g.len() {
            let sc = &self.soc[k];
            let ds = -res.rp_soc[k] - soc_gx(p, k, &dir.dz, &dir.dt);
            let sds = sc.winv * ds;
            let sdl = dir.sdl_soc[k] - sds;
            dir.ds_soc[k] = ds;
            dir.sds_soc[k] = sds;
            dir.sdl_soc[k] = sdl;
            dir.dl_soc[k] = sc.winv * sdl;
        }
    }

    /// Largest common step keeping `λ̂ + αΔs̃` and `λ̂ + αΔλ̃` in `K` (the
    /// same as for `s`, `λ`, since `W` is an automorphism of `K`, but
    /// computed where the point is well centred).
    fn max_step(&self, dir: &Direction) -> f64 {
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
        a
    }
}

/// Newton steps of [`polish`] (it converges quadratically from an iterate of
/// merit ≤ [`POLISH_MERIT`]; the cap only bounds degenerate cases).
const POLISH_STEPS: usize = 8;

/// Active-set Newton polish of an interior-point iterate.
///
/// The interior-point method's accuracy is limited by its scalings (their
/// condition number grows like μ⁻²), and the optimum of Eq. (17) is flat
/// along some tensions, so its last iterates certify a gap of only ~1e-10
/// relative. Here the constraints the iterate marks as active (bound rows
/// with `s_r λ̄ < λ_r s̄`, i.e. relatively smaller slack than multiplier, and
/// non-epigraph cones likewise) are imposed as equalities — the stiffness
/// cone as its smooth boundary `φ(z) = ‖s₁(z)‖ − s₀(z) = 0` — and the KKT
/// conditions of `min f(z) = Σ_k ‖b_k − A_k z‖ (+ linear part)` on them are
/// solved by Newton's method (SVD least-squares steps, so flat directions
/// are left alone). The duals follow in closed form: `λ_k = (1, −r̂_k)` for
/// the epigraph cones, the Newton multipliers for the rest (`κ(1, −ŝ₁)` for
/// an active cone).
///
/// Samples the iterate marks as fitted exactly (`s_k` at the apex, `λ_k`
/// interior) enter as the equalities `A_k z = b_k` instead.
///
/// Returns `(z, λ)` in the row layout of [`ConeProgram`], or `None` when the
/// objective is not smooth at the iterate (a residual `r_k ≈ 0` of a sample
/// not marked exact), an active
/// cone sits at its apex, an inactive one is left, or the Newton steps do
/// not converge (a wrong active set typically makes them wander). The
/// caller accepts the result only if the certified gap of these duals is
/// within tolerance, so a wrong active set can cost the fast path but never
/// the answer.
pub(super) fn polish(p: &ConeProgram, out: &Outcome) -> Option<(Vector4<f64>, Vec<f64>)> {
    let (m, nk, n) = (p.lp_c.len(), p.soc_g.len(), p.epigraph);
    if out.slack.len() != m + 3 * nk || out.dual.len() != m + 3 * nk {
        return None;
    }
    let block =
        |v: &[f64], k: usize| Vector3::new(v[m + 3 * k], v[m + 3 * k + 1], v[m + 3 * k + 2]);
    // Scales of slacks and multipliers, to compare them without units:
    // bound slacks are of the box size, multipliers of Σ‖A_k‖.
    let s_scale = p.lp_d.iter().fold(1.0f64, |a, d| a.max(d.abs()));
    let l_scale = p.soc_g[..n]
        .iter()
        .map(|g| g.norm())
        .sum::<f64>()
        .max(f64::MIN_POSITIVE);
    let active_lp: Vec<usize> = (0..m)
        .filter(|&r| out.slack[r] * l_scale < out.dual[r] * s_scale)
        .collect();
    let cone_active = |k: usize| {
        let (s, l) = (block(&out.slack, k), block(&out.dual, k));
        let g = p.soc_g[k].norm().max(f64::MIN_POSITIVE);
        let sk = (p.soc_h[k].norm() + g * out.z.norm()).max(1.0);
        (s[0] - norm2(s[1], s[2])) * (l_scale / g) < l[0] * sk
    };
    let active_cones: Vec<usize> = (n..nk).filter(|&k| cone_active(k)).collect();
    // Samples fitted exactly at the optimum (common: Σ‖r_k‖ favours zero
    // residuals like an L1 norm) sit at the apex of their cone with the dual
    // interior; there f is not smooth, so `A_k z = b_k` is imposed instead,
    // with multiplier ν_k (dual `λ_k = (1, ν_k)`, ‖ν_k‖ ≤ 1 checked by the
    // certificate).
    let apex: Vec<usize> = (0..n)
        .filter(|&k| {
            let (s, l) = (block(&out.slack, k), block(&out.dual, k));
            let scale =
                (p.soc_h[k].norm() + p.soc_g[k].norm() * out.z.norm()).max(f64::MIN_POSITIVE);
            s[0] / scale < l[0] - norm2(l[1], l[2])
        })
        .collect();
    let (na, nc, nx) = (active_lp.len(), active_cones.len(), apex.len());
    let dim = 4 + na + nc + 2 * nx;

    let mut z = out.z;
    let mut mu = vec![0.0; na];
    let mut nu_apex = vec![nalgebra::Vector2::zeros(); nx];
    let mut kappa: Vec<f64> = active_cones
        .iter()
        .map(|&k| block(&out.dual, k)[0])
        .collect();
    let mut kkt = DMatrix::<f64>::zeros(dim, dim);
    let mut rhs = DVector::<f64>::zeros(dim);
    let mut converged = false;
    for _ in 0..POLISH_STEPS {
        let mut grad = Vector4::zeros();
        let mut lag = Matrix4::zeros();
        for k in (0..n).filter(|k| !apex.contains(k)) {
            let g = &p.soc_g[k];
            let g12 = g.fixed_rows::<2>(1);
            let b = nalgebra::Vector2::new(p.soc_h[k][1], p.soc_h[k][2]);
            let r = b - g12 * z;
            let rho = r.norm();
            // Also catches NaN: `f` is not smooth at an exact fit.
            if rho.is_nan() || rho <= 1e-9 * (b.norm() + (g12 * z).norm()) {
                return None;
            }
            let u = r / rho;
            // t_k = ‖b − A z‖ − (h₀ − G₀ z) at the optimum.
            grad += g.row(0).transpose() - g12.transpose() * u;
            lag += g12.transpose() * (Matrix2::identity() - u * u.transpose()) * g12 / rho;
        }
        kkt.fill(0.0);
        rhs.fill(0.0);
        for (a, &r) in active_lp.iter().enumerate() {
            let c = &p.lp_c[r];
            for i in 0..4 {
                kkt[(4 + a, i)] = c[i];
                kkt[(i, 4 + a)] = c[i];
            }
            rhs[4 + a] = p.lp_d[r] - c.dot(&z);
        }
        for (a, &k) in active_cones.iter().enumerate() {
            let g = &p.soc_g[k];
            let g12 = g.fixed_rows::<2>(1);
            let s = p.soc_h[k] - g * z;
            let s1 = nalgebra::Vector2::new(s[1], s[2]);
            let nu = s1.norm();
            if nu.is_nan() || nu <= 1e-9 * s.norm() {
                return None;
            }
            let u = s1 / nu;
            let dphi: Vector4<f64> = g.row(0).transpose() - g12.transpose() * u;
            lag +=
                g12.transpose() * (Matrix2::identity() - u * u.transpose()) * g12 * (kappa[a] / nu);
            let row = 4 + na + a;
            for i in 0..4 {
                kkt[(row, i)] = dphi[i];
                kkt[(i, row)] = dphi[i];
            }
            rhs[row] = s[0] - nu;
        }
        for (a, &k) in apex.iter().enumerate() {
            let g12 = p.soc_g[k].fixed_rows::<2>(1);
            let b = nalgebra::Vector2::new(p.soc_h[k][1], p.soc_h[k][2]);
            let r = b - g12 * z;
            for row in 0..2 {
                let at = 4 + na + nc + 2 * a + row;
                for i in 0..4 {
                    kkt[(at, i)] = g12[(row, i)];
                    kkt[(i, at)] = g12[(row, i)];
                }
                rhs[at] = r[row];
            }
        }
        for i in 0..4 {
            for j in 0..4 {
                kkt[(i, j)] = lag[(i, j)];
            }
            rhs[i] = -grad[i];
        }
        // KKT test at the current point and multipliers: stationarity
        // ∇f + Cᵀμ + Σ κ∇φ = 0 and the active rows/cones held.
        let mut stationarity = grad;
        let apex_y = nu_apex.iter().flat_map(|v| v.iter());
        for (a, &y) in mu.iter().chain(&kappa).chain(apex_y).enumerate() {
            for i in 0..4 {
                stationarity[i] += kkt[(4 + a, i)] * y;
            }
        }
        let held = rhs.rows(4, na + nc + 2 * nx).amax() <= 1e-12 * s_scale;
        if stationarity.amax() <= 1e-12 * l_scale && held {
            converged = true;
            break;
        }
        // LU first (cheap); SVD least squares where the KKT matrix is
        // singular (more active rows than the face needs, or f flat along
        // the face), which leaves the undetermined directions alone.
        let step = match kkt.clone().lu().solve(&rhs) {
            Some(step) if step.iter().all(|x| x.is_finite()) => step,
            _ => {
                let svd = kkt.clone().svd(true, true);
                let eps = 1e-13 * svd.singular_values.max();
                svd.solve(&rhs, eps).ok()?
            }
        };
        if !step.iter().all(|x| x.is_finite()) {
            return None;
        }
        // A singular system solved in the least-squares sense may leave the
        // stationarity rows unsatisfied (the active set is then wrong).
        let residual = &kkt * &step - &rhs;
        if residual.rows(0, 4).amax() > 1e-10 * l_scale {
            return None;
        }
        z += Vector4::new(step[0], step[1], step[2], step[3]);
        mu.iter_mut()
            .zip(step.iter().skip(4))
            .for_each(|(m, s)| *m = *s);
        kappa
            .iter_mut()
            .zip(step.iter().skip(4 + na))
            .for_each(|(k, s)| *k = *s);
        for (a, v) in nu_apex.iter_mut().enumerate() {
            let at = 4 + na + nc + 2 * a;
            *v = nalgebra::Vector2::new(step[at], step[at + 1]);
        }
    }
    if !converged {
        return None;
    }

    let mut dual = vec![0.0; m + 3 * nk];
    for (a, &r) in active_lp.iter().enumerate() {
        dual[r] = mu[a];
    }
    for (a, &k) in apex.iter().enumerate() {
        dual[m + 3 * k] = 1.0;
        dual[m + 3 * k + 1] = nu_apex[a][0];
        dual[m + 3 * k + 2] = nu_apex[a][1];
    }
    for k in (0..n).filter(|k| !apex.contains(k)) {
        let g12 = p.soc_g[k].fixed_rows::<2>(1);
        let r = nalgebra::Vector2::new(p.soc_h[k][1], p.soc_h[k][2]) - g12 * z;
        let u = r / r.norm();
        dual[m + 3 * k] = 1.0;
        dual[m + 3 * k + 1] = -u[0];
        dual[m + 3 * k + 2] = -u[1];
    }
    for k in n..nk {
        let s = p.soc_h[k] - p.soc_g[k] * z;
        let nu = norm2(s[1], s[2]);
        match active_cones.iter().position(|&c| c == k) {
            Some(a) => {
                dual[m + 3 * k] = kappa[a];
                dual[m + 3 * k + 1] = -kappa[a] * s[1] / nu;
                dual[m + 3 * k + 2] = -kappa[a] * s[2] / nu;
            }
            // An inactive cone must still hold (the Newton steps ignored it).
            None if nu > s[0] => return None,
            None => {}
        }
    }
    z.iter().all(|x| x.is_finite()).then_some((z, dual))
}

#[cfg(test)]
mod tests {
    use super::super::testkit::Rng;
    use super::*;

    /// A random point of the interior of SOC(3) at relative depth `depth`.
    fn interior(rng: &mut Rng, depth: f64) -> Vector3<f64> {
        let (a, b) = (rng.normal(), rng.normal());
        let r = norm2(a, b);
        let scale = rng.uniform(0.1, 10.0);
        Vector3::new(r * (1.0 + depth), a, b) * scale
    }

    #[test]
    fn nt_scaling_identities() {
        let mut rng = Rng::new(31);
        for trial in 0..200 {
            // From well inside to close to the boundary.
            let depth = 10f64.powi(-(trial % 6));
            let s = interior(&mut rng, depth);
            let l = interior(&mut rng, depth);
            let sc = SocScaling::new(&s, &l).unwrap();
            let w = sc.winv.try_inverse().unwrap();
            let tol = 1e-9 / depth;
            // W λ = W⁻¹ s = λ̂, W symmetric.
            assert!((w * l - sc.lh).norm() <= tol * sc.lh.norm(), "{trial}");
            assert!(
                (sc.winv * s - sc.lh).norm() <= tol * sc.lh.norm(),
                "{trial}"
            );
            assert!((sc.winv - sc.winv.transpose()).amax() <= 1e-12 * sc.winv.amax());
            // W⁻¹ scales the J-norm uniformly (an automorphism up to β), so
            // it maps the cone onto itself: ‖W⁻¹x‖_J ‖Wx‖_J = ‖x‖_J².
            let x = interior(&mut rng, 0.5);
            let (a, b) = (j_norm(&(sc.winv * x)).unwrap(), j_norm(&(w * x)).unwrap());
            let jx = j_norm(&x).unwrap();
            assert!((a * b - jx * jx).abs() <= tol * jx * jx, "{trial}");
            // What the normal equations use of W⁻² = W⁻¹W⁻¹.
            let v = sc.winv * sc.winv;
            assert!((sc.v_e0 - v.column(0)).norm() <= 1e-12 * v.amax());
            assert!((sc.v00 - v[(0, 0)]).abs() <= 1e-12 * v.amax());
            if trial % 6 < 2 {
                // Well conditioned: the closed-form Schur complement equals
                // the one formed by subtraction.
                let direct = v.fixed_view::<2, 2>(1, 1).into_owned()
                    - v.fixed_view::<2, 1>(1, 0) * v.fixed_view::<1, 2>(0, 1) / v[(0, 0)];
                assert!((direct - sc.p).amax() <= 1e-9 * v.amax(), "{trial}");
            }
        }
    }

    #[test]
    fn jordan_solve_inverts_the_product() {
        let mut rng = Rng::new(32);
        for _ in 0..200 {
            let l = interior(&mut rng, 0.3);
            let r = Vector3::new(rng.normal(), rng.normal(), rng.normal());
            let q = jordan_solve(&l, &r);
            assert!((jordan(&l, &q) - r).norm() <= 1e-10 * (1.0 + r.norm()));
        }
        // The identity e = (1, 0, 0) is neutral.
        let u = Vector3::new(0.3, -1.0, 2.0);
        assert_eq!(jordan(&Vector3::new(1.0, 0.0, 0.0), &u), u);
    }

    #[test]
    fn max_step_reaches_the_boundary() {
        let mut rng = Rng::new(33);
        let mut limited = 0;
        for _ in 0..300 {
            let x = interior(&mut rng, 0.2);
            let d = Vector3::new(rng.normal(), rng.normal(), rng.normal()) * 5.0;
            let a = soc_max_step(&x, &d);
            if a.is_infinite() {
                // Every step stays inside: d itself is in the cone.
                assert!(d[0] >= norm2(d[1], d[2]) - 1e-12);
                continue;
            }
            limited += 1;
            let inside = x + d * (0.999 * a);
            assert!(inside[0] > norm2(inside[1], inside[2]));
            let edge = x + d * a;
            let gap = edge[0] - norm2(edge[1], edge[2]);
            assert!(gap.abs() <= 1e-9 * edge.norm(), "{gap}");
        }
        assert!(limited > 100);
        assert_eq!(lp_max_step(2.0, -4.0), 0.5);
        assert!(lp_max_step(2.0, 1.0).is_infinite());
    }
}
