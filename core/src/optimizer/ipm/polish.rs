//! Active-set Newton polish of an interior-point iterate: where the
//! interior-point method's own accuracy ends (its scalings' condition number
//! grows like μ⁻²), the constraints its iterate marks as active are imposed
//! as equalities and the KKT conditions on them are solved by Newton's
//! method, with the duals in closed form.

use nalgebra::{DMatrix, DVector, Matrix2, Matrix4, Vector3, Vector4};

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
/// interior) enter as the equalities `A_k z = b_k` instead.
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
pub(in crate::optimizer) fn polish(
    p: &ConeProgram,
    out: &Outcome,
) -> Option<(Vector4<f64>, Vec<f64>)> {
    let (m, nk, n) = (p.lp_c.len(), p.soc_g.len(), p.epigraph);
    if p.least_norm || out.slack.len() != m + 3 * nk || out.dual.len() != m + 3 * nk {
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
