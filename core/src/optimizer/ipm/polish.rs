//! Active-set Newton polish of an interior-point iterate: where the
//! interior-point method's own accuracy ends (its scalings' condition number
//! grows like μ⁻²), the constraints its iterate marks as active are imposed
//! as equalities and the KKT conditions on them are solved by Newton's
//! method, with the duals in closed form.

use nalgebra::{DMatrix, DVector, Matrix2, Matrix3x4, Matrix4, SMatrix, Vector3, Vector4, Vector5};

use super::cones::norm2;
use super::{ConeProgram, Outcome};

/// Newton steps of [`polish`] (it converges quadratically from an iterate of
/// merit ≤ [`POLISH_MERIT`](super::POLISH_MERIT); the cap only bounds degenerate cases).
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
/// interior) enter as the equalities `A_k z = b_k` instead. The drift
/// bound's two cones (docs/model.md §21), active when its SOC(5) is, enter
/// as one smooth convex equality in `z`, `κ` eliminated ([`DriftPair`]);
/// its `κ ≥ k_min` row is never active here (`None` when it is).
///
/// Only for the first stage. Returns `(z, λ)` in the row layout of
/// [`ConeProgram`], or `None` for the least-tension stage, or when the
/// objective is not smooth at the iterate (a residual `r_k ≈ 0` of a sample
/// not marked exact), an active
/// cone sits at its apex, an inactive one is left, or the Newton steps do
/// not converge (a wrong active set typically makes them wander). The
/// caller accepts the result only if the certified gap of these duals is
/// within tolerance, so a wrong active set can cost the fast path but never
/// the answer.
pub(in crate::optimizer) fn polish<const D: usize>(
    p: &ConeProgram<D>,
    out: &Outcome,
) -> Option<(Vector4<f64>, Vec<f64>)> {
    // With the drift bound the last linear row is `κ ≥ k_min` and the last
    // SOC(3) block the bound's (see [`DriftPair`]): `m` and `plain` count
    // the rest.
    let drift = p.drift_g.map(|g5| DriftPair::new(p, &g5));
    let m = p.lp_c.len() - usize::from(drift.is_some());
    let (nk, n) = (p.soc_g.len(), p.epigraph);
    let plain = nk - usize::from(drift.is_some());
    let rows = m + 3 * nk + if drift.is_some() { 6 } else { 0 };
    if p.least_norm || out.slack.len() != rows || out.dual.len() != rows {
        return None;
    }
    // The blocks' `z` columns (the others are the drift bound's `κ`).
    let lp_c: Vec<Vector4<f64>> = p.lp_c[..m]
        .iter()
        .map(|c| c.fixed_rows::<4>(0).into_owned())
        .collect();
    let soc_g: Vec<Matrix3x4<f64>> = p
        .soc_g
        .iter()
        .map(|g| g.fixed_columns::<4>(0).into_owned())
        .collect();
    let block =
        |v: &[f64], k: usize| Vector3::new(v[m + 3 * k], v[m + 3 * k + 1], v[m + 3 * k + 2]);
    // Scales of slacks and multipliers, to compare them without units:
    // bound slacks are of the box size, multipliers of Σ‖A_k‖.
    let s_scale = p.lp_d[..m].iter().fold(1.0f64, |a, d| a.max(d.abs()));
    let l_scale = soc_g[..n]
        .iter()
        .map(|g| g.norm())
        .sum::<f64>()
        .max(f64::MIN_POSITIVE);
    let active_lp: Vec<usize> = (0..m)
        .filter(|&r| out.slack[r] * l_scale < out.dual[r] * s_scale)
        .collect();
    let cone_active = |k: usize| {
        let (s, l) = (block(&out.slack, k), block(&out.dual, k));
        let g = soc_g[k].norm().max(f64::MIN_POSITIVE);
        let sk = (p.soc_h[k].norm() + g * out.z.norm()).max(1.0);
        (s[0] - norm2(s[1], s[2])) * (l_scale / g) < l[0] * sk
    };
    let active_cones: Vec<usize> = (n..plain).filter(|&k| cone_active(k)).collect();
    // The drift bound's cones, active when its SOC(5) is (relatively
    // less slack than multiplier). Its `κ ≥ k_min` row active as well
    // would pin `κ` apart from the cones: not handled.
    let at = m + 3 * nk;
    let drift_active = match &drift {
        Some(_) if out.slack[at + 5] * l_scale < out.dual[at + 5] * s_scale => return None,
        Some(_) => {
            let s5 = Vector5::from_column_slice(&out.slack[at..at + 5]);
            let gap = s5[0] - s5.rows(1, 4).norm();
            gap * l_scale < out.dual[at] * s5[0]
        }
        None => false,
    };
    // Samples fitted exactly at the optimum (common: Σ‖r_k‖ favours zero
    // residuals like an L1 norm) sit at the apex of their cone with the dual
    // interior; there f is not smooth, so `A_k z = b_k` is imposed instead,
    // with multiplier ν_k (dual `λ_k = (1, ν_k)`, ‖ν_k‖ ≤ 1 checked by the
    // certificate).
    let apex: Vec<usize> = (0..n)
        .filter(|&k| {
            let (s, l) = (block(&out.slack, k), block(&out.dual, k));
            let scale = (p.soc_h[k].norm() + soc_g[k].norm() * out.z.norm()).max(f64::MIN_POSITIVE);
            s[0] / scale < l[0] - norm2(l[1], l[2])
        })
        .collect();
    let (na, nc, nx) = (active_lp.len(), active_cones.len(), apex.len());
    let nd = usize::from(drift_active);
    let dim = 4 + na + nc + 2 * nx + nd;

    let mut z = out.z;
    let mut mu = vec![0.0; na];
    let mut nu_apex = vec![nalgebra::Vector2::zeros(); nx];
    let mut kappa: Vec<f64> = active_cones
        .iter()
        .map(|&k| block(&out.dual, k)[0])
        .collect();
    // The drift bound's multiplier ω (its SOC(5) dual is `ω(1, −u₅)`).
    let mut omega: Vec<f64> = (0..nd).map(|_| out.dual[at]).collect();
    let mut kkt = DMatrix::<f64>::zeros(dim, dim);
    let mut rhs = DVector::<f64>::zeros(dim);
    let mut converged = false;
    for _ in 0..POLISH_STEPS {
        let mut grad = Vector4::zeros();
        let mut lag = Matrix4::zeros();
        for k in (0..n).filter(|k| !apex.contains(k)) {
            let g = &soc_g[k];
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
            let c = &lp_c[r];
            for i in 0..4 {
                kkt[(4 + a, i)] = c[i];
                kkt[(i, 4 + a)] = c[i];
            }
            rhs[4 + a] = p.lp_d[r] - c.dot(&z);
        }
        for (a, &k) in active_cones.iter().enumerate() {
            let g = &soc_g[k];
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
            let g12 = soc_g[k].fixed_rows::<2>(1);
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
        if let (Some(pair), true) = (&drift, drift_active) {
            let (psi, dpsi, hess) = pair.excess(&z)?;
            lag += hess * omega[0];
            let row = dim - 1;
            for i in 0..4 {
                kkt[(row, i)] = dpsi[i];
                kkt[(i, row)] = dpsi[i];
            }
            rhs[row] = -psi;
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
        for (a, &y) in mu
            .iter()
            .chain(&kappa)
            .chain(apex_y)
            .chain(&omega)
            .enumerate()
        {
            for i in 0..4 {
                stationarity[i] += kkt[(4 + a, i)] * y;
            }
        }
        let held = rhs.rows(4, na + nc + 2 * nx + nd).amax() <= 1e-12 * s_scale;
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
        if drift_active {
            omega[0] = step[dim - 1];
        }
    }
    if !converged {
        return None;
    }

    let mut dual = vec![0.0; rows];
    for (a, &r) in active_lp.iter().enumerate() {
        dual[r] = mu[a];
    }
    for (a, &k) in apex.iter().enumerate() {
        dual[m + 3 * k] = 1.0;
        dual[m + 3 * k + 1] = nu_apex[a][0];
        dual[m + 3 * k + 2] = nu_apex[a][1];
    }
    for k in (0..n).filter(|k| !apex.contains(k)) {
        let g12 = soc_g[k].fixed_rows::<2>(1);
        let r = nalgebra::Vector2::new(p.soc_h[k][1], p.soc_h[k][2]) - g12 * z;
        let u = r / r.norm();
        dual[m + 3 * k] = 1.0;
        dual[m + 3 * k + 1] = -u[0];
        dual[m + 3 * k + 2] = -u[1];
    }
    for k in n..plain {
        let s = p.soc_h[k] - soc_g[k] * z;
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
    if let Some(pair) = &drift {
        let (psi, _, _) = pair.excess(&z)?;
        match omega.first() {
            Some(&w) => pair.duals(&z, w, &mut dual[m + 3 * plain..at + 6]),
            // An inactive bound must still hold.
            None if psi > 0.0 => return None,
            None => {}
        }
    }
    z.iter().all(|x| x.is_finite()).then_some((z, dual))
}

/// The drift bound's two cones in `z` alone: `s₃ = −G₃ z − a₃ κ e₀ ∈ SOC(3)`
/// (`a₃ = 2`: `[a + c − 2κ; 2b; a − c]`) and `s₅ = a₅ κ e₀ − G₅ z ∈ SOC(5)`
/// (`a₅ = c`: `[c κ; R z]`). Both on their boundary, `κ` is eliminated:
/// `κ = ‖s₅,₁‖ / a₅` and `ψ(z) = φ₅(z) + (a₅/a₃) φ₃(z) = 0`, with
/// `φ(z) = ‖s₁(z)‖ − s₀(z)` of each block's `z` part (`ψ = ‖diag(g) B z‖ −
/// c λ_min(K(Bz))`, convex). With multiplier `ω` of `ψ`, stationarity in
/// `κ` gives the cones' duals `ω(1, −u₅)` and `ω (a₅/a₃)(1, −u₃)`, `u` the
/// unit tails of the slacks, and `0` on the `κ` row.
struct DriftPair {
    g3: Matrix3x4<f64>,
    g5: SMatrix<f64, 5, 4>,
    /// `a₅ / a₃`.
    weight: f64,
}

impl DriftPair {
    fn new<const D: usize>(p: &ConeProgram<D>, g5: &SMatrix<f64, 5, D>) -> Self {
        let g3 = &p.soc_g[p.soc_g.len() - 1];
        DriftPair {
            g3: g3.fixed_columns::<4>(0).into_owned(),
            g5: g5.fixed_columns::<4>(0).into_owned(),
            weight: -g5[(0, 4)] / g3[(0, 4)],
        }
    }

    /// `ψ(z)`, its gradient and Hessian; `None` where it is not smooth.
    fn excess(&self, z: &Vector4<f64>) -> Option<(f64, Vector4<f64>, Matrix4<f64>)> {
        let (f5, d5, h5) = boundary(&self.g5, z)?;
        let (f3, d3, h3) = boundary(&self.g3, z)?;
        let w = self.weight;
        Some((f5 + w * f3, d5 + d3 * w, h5 + h3 * w))
    }

    /// Writes the duals of the SOC(3), the SOC(5) and the `κ` row (in this
    /// order, 9 entries) for multiplier `ω`.
    fn duals(&self, z: &Vector4<f64>, omega: f64, out: &mut [f64]) {
        let s3 = -(self.g3 * z);
        let s5 = -(self.g5 * z);
        let (r3, r5) = (s3.rows(1, 2).norm(), s5.rows(1, 4).norm());
        let w3 = omega * self.weight;
        out[0] = w3;
        for i in 1..3 {
            out[i] = -w3 * s3[i] / r3;
        }
        out[3] = omega;
        for i in 1..5 {
            out[3 + i] = -omega * s5[i] / r5;
        }
        out[8] = 0.0;
    }
}

/// `φ(z) = ‖s₁‖ − s₀` of a cone block `s = −G z ∈ SOC(M)`, its gradient
/// `G₀ᵀ − G₁ᵀu` and Hessian `G₁ᵀ(I − uuᵀ)G₁ / ‖s₁‖` (`u = s₁/‖s₁‖`); `None`
/// at (or near) `s₁ = 0`, where it is not smooth.
fn boundary<const M: usize>(
    g: &SMatrix<f64, M, 4>,
    z: &Vector4<f64>,
) -> Option<(f64, Vector4<f64>, Matrix4<f64>)> {
    let s = -(g * z);
    let mut u = s;
    u[0] = 0.0;
    let r = u.norm();
    if r.is_nan() || r <= 1e-9 * s.norm() {
        return None;
    }
    u /= r;
    let mut t = SMatrix::<f64, M, M>::identity() - u * u.transpose();
    t[(0, 0)] = 0.0;
    let grad = g.row(0).transpose() - g.transpose() * u;
    Some((r - s[0], grad, g.transpose() * t * g / r))
}
