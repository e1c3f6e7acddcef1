//! The least-tension stage by a primal active-set method: the fast path's
//! first try, ahead of the dense interior point.
//!
//! The stage is `min ½‖z‖²` over `F(z) = Σ_i ‖b_i − A_i z‖ ≤ a` (Eq. 17
//! under its cap), the bound rows `c_rᵀz ≤ d_r` (Eqs. 19–21) and the
//! stiffness floor `λ_min(H(z)) ≥ k_min`. Its feasible set is a thin sliver
//! of Eq. (17) values above the first stage's optimum, where an interior
//! point's steps stay short; its answer, though, is pinned by a handful of
//! constraints that the first stage's answer already shows: the bound rows
//! it holds at equality, the samples whose torque it matches exactly
//! (`b_i = A_i z`, a kink of `F`), the cap and perhaps the floor.
//!
//! The method keeps a working set `𝒲` of such members. On the face of its
//! linear members (bound rows and kinks, [`Face`]) it solves the stage with
//! the nonlinear ones (cap, floor) at equality: with the cap alone by the
//! weight `w = 1/μ` at which the minimiser of `F + (w/2)‖z‖²` meets the cap
//! (a monotone one-dimensional search around a strongly convex Newton
//! solve), otherwise by Newton's method on the KKT conditions. It steps
//! from the current point towards that solution until a constraint off `𝒲`
//! blocks (which joins it), and at the face's solution drops a member whose
//! multiplier has the wrong sign (`ω_r < 0` for a bound row, `‖ω_i‖ > μ`
//! for a kink, `μ < 0` or `ν < 0`). Every point it steps to is feasible:
//! the feasible set is convex. A kink met on the way joins `𝒲`.
//!
//! A drift bound stays out of the working set: an answer that keeps it is
//! the stage's answer too (its duals zero in the certificate).
//!
//! An answer is kept only if it is feasible and the duals built from its
//! multipliers pass the certificate of [`Program::least_norm_lower_bound`];
//! anything else (no convergence, a degenerate face, a cycle) returns
//! `None` and the interior point takes over, so the method only ever buys
//! speed: Fig. 4 and eight of the nine presets, and about three in four
//! seeded random stages (the others mostly end on the floor and the cap at
//! once, where the KKT iteration has no good start).

mod constraints;
mod face;
mod face_solve;

use nalgebra::{Vector2, Vector4};

use super::fast_path::LEAST_NORM_TOLERANCE;
use super::program::{DRIFT_ROWS, Program};
use constraints::Stage;
use face::Face;

/// Newton steps the whole method may take (face solves and their inner
/// minimisations): Fig. 4 takes 20 and the other presets 1–42; seeded
/// random stages a median of 24, nine in ten at most 67.
const NEWTON_BUDGET: u32 = 200;

/// Working-set changes after which the method gives up (each is one face
/// solve; the presets need two or three).
const MAX_FACES: usize = 24;

/// A face solve that round-off stops short of its own stopping rule keeps
/// its answer when its residual (relative) is at most this, ten thousand
/// times inside what the certificate asks of the norm; answers may exceed
/// the cap by as much.
pub(super) const NEWTON_ACCEPT: f64 = 1e-10;

/// A working-set member leaves when its multiplier's sign condition fails
/// by more than this (relative; see the active-set loop).
const SIGN_TOLERANCE: f64 = 1e-9;

/// A bound row holds at equality at the first stage's answer when its slack
/// is at most this times `1 + |d_r|` (N): the interior point's answers end
/// a few 1e-8 N from their active bounds.
const ACTIVE_SLACK: f64 = 1e-6;

/// The floor is on the working set at the first stage's answer when
/// `λ_min(H) − k_min` is at most this times `max(1, k_min)` (N·m/rad); an
/// answer may fall short of the floor by as much (round-off).
const ACTIVE_FLOOR: f64 = 1e-9;

/// A sample's torque is matched (a kink of `F`) at the first stage's
/// answer when `‖b_i − A_i z‖` is at most this times `1 + ‖b_i‖` (N·m).
const KINK_RESIDUAL: f64 = 1e-8;

/// A member of the working set.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) enum Member {
    /// Bound row `r` at equality: `c_rᵀz = d_r`.
    Bound(usize),
    /// Sample `i` matched: `A_i z = b_i` (two rows).
    Kink(usize),
    /// The cap at equality: `F(z) = a`.
    Cap,
    /// The stiffness floor at equality: `λ_min(H(z)) = k_min`.
    Floor,
}

/// The two nonlinear members, in the order of their multipliers.
pub(super) const NONLINEAR: [Member; 2] = [Member::Cap, Member::Floor];

/// The least-tension stage's answer by the active-set method, from the
/// first stage's answer `z1`; `None` to leave it to the interior point.
pub(in crate::optimizer) fn active_set_least_norm(
    stage: &Program,
    z1: &Vector4<f64>,
) -> Option<Vector4<f64>> {
    let cap = stage.cap?;
    // Equality rows are left to the other backends.
    if stage.equalities > 0 {
        return None;
    }
    let red = stage.red;
    let n = red.a.len();
    let bounds: Vec<(Vector4<f64>, f64)> = stage
        .bound_rows
        .iter()
        .map(|row| (stage.bound_coefficients(row), row.rhs))
        .collect();
    let data = Stage {
        program: stage,
        cap,
        kink_floor: KINK_RESIDUAL * red.b.iter().map(|b| b.norm()).fold(1.0, f64::max),
        met: std::cell::Cell::new(None),
        budget: std::cell::Cell::new(NEWTON_BUDGET),
    };
    // The working set at `z1`: its active bound rows and matched samples,
    // the cap (the answer lies on it unless its multiplier says otherwise)
    // and the floor if `z1` is on it.
    let mut members: Vec<Member> = vec![Member::Cap];
    if let Some(st) = &red.stiffness
        && data.violation(Member::Floor, z1) >= -ACTIVE_FLOOR * st.k_min.max(1.0)
    {
        members.push(Member::Floor);
    }
    for (r, (c, d)) in bounds.iter().enumerate() {
        if d - c.dot(z1) <= ACTIVE_SLACK * (1.0 + d.abs()) {
            members.push(Member::Bound(r));
        }
    }
    let mut kinks = vec![false; n];
    for (i, (a, b)) in red.a.iter().zip(&red.b).enumerate() {
        if (b - a * z1).norm() <= KINK_RESIDUAL * (1.0 + b.norm()) {
            kinks[i] = true;
            members.push(Member::Kink(i));
        }
    }
    let rows_of = |members: &[Member]| -> Vec<(Member, usize, Vector4<f64>, f64)> {
        let mut rows = Vec::with_capacity(2 * members.len());
        for &m in members {
            match m {
                Member::Bound(r) => rows.push((m, 0, bounds[r].0, bounds[r].1)),
                Member::Kink(i) => {
                    for k in 0..2 {
                        rows.push((m, k, red.a[i].row(k).transpose(), red.b[i][k]));
                    }
                }
                Member::Cap | Member::Floor => {}
            }
        }
        rows
    };
    // From `z1` itself: the face it starts on need not hold it exactly
    // (the steps below only need their ends feasible).
    let mut z = *z1;
    for _ in 0..MAX_FACES {
        let face = Face::new(&rows_of(&members))?;
        let active = NONLINEAR.map(|m| members.contains(&m));
        let Some((target, mu)) = data.solve_face(&face, &z, active, &kinks) else {
            // A kink met on the way joins the working set (the face it
            // makes need not hold `z`: the step below only needs `z` and
            // the target feasible); anything else ends the method.
            let i = data.met.take()?;
            if kinks[i] {
                return None;
            }
            kinks[i] = true;
            members.push(Member::Kink(i));
            continue;
        };
        // Step towards the face's solution until a constraint off the
        // working set blocks.
        let dz = target - z;
        let mut alpha = 1.0;
        let mut blocking = None;
        for (r, (c, d)) in bounds.iter().enumerate() {
            let rate = c.dot(&dz);
            if rate > 0.0 && !members.contains(&Member::Bound(r)) {
                let reach = ((d - c.dot(&z)) / rate).max(0.0);
                if reach < alpha {
                    alpha = reach;
                    blocking = Some(Member::Bound(r));
                }
            }
        }
        for m in NONLINEAR {
            if !members.contains(&m) {
                let reach = data.reach(m, &z, &dz);
                if reach < alpha {
                    alpha = reach;
                    blocking = Some(m);
                }
            }
        }
        if let Some(m) = blocking {
            z += dz * alpha;
            members.push(m);
            continue;
        }
        z = target;
        // Multipliers at the face's solution: z + Σ μ_k ∇c_k + Eᵀω = 0.
        let mut stationarity = z;
        for (k, &m) in NONLINEAR.iter().enumerate() {
            if active[k] {
                stationarity += data.local(m, &z, &kinks)?.gradient * mu[k];
            }
        }
        let omega = face.multipliers(&stationarity);
        let of = |member: Member, k: usize| {
            (0..face.rank)
                .find(|&j| face.rows[j] == (member, k))
                .map_or(0.0, |j| omega[j])
        };
        // Each sign condition's excess, relative to the size of what it
        // compares: a kink's `‖ω_i‖ ≤ μ` holds numbers of the cap's
        // multiplier, up to 1e7 on a thin sliver.
        let size = z.norm().max(1.0);
        let worst = members
            .iter()
            .map(|&m| match m {
                Member::Bound(r) => (m, -of(Member::Bound(r), 0) / size),
                Member::Kink(_) => {
                    let w = Vector2::new(of(m, 0), of(m, 1)).norm();
                    (m, (w - mu[0]) / (size + mu[0]))
                }
                Member::Cap => (m, -mu[0] / size),
                Member::Floor => (m, -mu[1] / size),
            })
            .filter(|&(_, excess)| excess > SIGN_TOLERANCE)
            // Bound rows leave first: a kink attracts the Eq. (17) term it
            // zeroes, and one dropped while a bound row still pins the face
            // is met again on the next face.
            .max_by(|a, b| {
                let bound = |m: &Member| matches!(m, Member::Bound(_));
                bound(&a.0).cmp(&bound(&b.0)).then(a.1.total_cmp(&b.1))
            });
        if let Some((m, _)) = worst {
            members.retain(|&x| x != m);
            if let Member::Kink(i) = m {
                kinks[i] = false;
            }
            continue;
        }
        let multipliers = Multipliers {
            cap: mu[0],
            floor: mu[1],
            rows: &|m, k| of(m, k),
        };
        return certified(stage, &z, &members, &multipliers);
    }
    None
}

/// The multipliers of an answer (of `½‖z‖²`'s Lagrangian).
struct Multipliers<'f> {
    cap: f64,
    floor: f64,
    /// A linear member's row `k`.
    rows: &'f dyn Fn(Member, usize) -> f64,
}

/// `z` if it is feasible (to round-off) and the duals built from its
/// multipliers certify its norm to [`LEAST_NORM_TOLERANCE`].
fn certified(
    stage: &Program,
    z: &Vector4<f64>,
    members: &[Member],
    mult: &Multipliers,
) -> Option<Vector4<f64>> {
    let red = stage.red;
    let cap = stage.cap?;
    // The drift bound is left out of the working set: an answer that keeps
    // it answers the stage with it (its duals zero in the certificate).
    let drift_kept = red.drift.as_ref().is_none_or(|d| d.excess(z) <= 0.0);
    let floor_kept = red
        .stiffness
        .as_ref()
        .is_none_or(|st| st.lambda_min(z) >= st.k_min - ACTIVE_FLOOR * st.k_min.max(1.0));
    let in_box = stage
        .bound_rows
        .iter()
        .all(|row| stage.bound_coefficients(row).dot(z) <= row.rhs + ACTIVE_SLACK);
    if !(drift_kept && floor_kept && in_box && red.f(z) <= cap + NEWTON_ACCEPT * cap.max(1.0)) {
        return None;
    }
    let norm = z.norm();
    if !(norm.is_finite() && norm > 0.0) {
        return None;
    }
    // The duals of the stage's conic program (objective ‖z‖, so each
    // multiplier of ½‖z‖² divided by ‖z‖), in its row layout.
    let mut dual = vec![0.0; stage.rows()];
    for &m in members {
        if let Member::Bound(r) = m {
            dual[r] = (mult.rows)(m, 0) / norm;
        }
    }
    let offset = stage.bound_rows.len();
    for (i, (a, b)) in red.a.iter().zip(&red.b).enumerate() {
        let row = offset + 3 * i;
        let kink = Member::Kink(i);
        let w = if members.contains(&kink) {
            Vector2::new((mult.rows)(kink, 0), (mult.rows)(kink, 1))
        } else {
            let r = b - a * z;
            -r * (mult.cap / r.norm())
        };
        dual[row] = mult.cap / norm;
        dual[row + 1] = w[0] / norm;
        dual[row + 2] = w[1] / norm;
    }
    let mut cap_row = offset + 3 * red.a.len();
    if let Some(st) = &red.stiffness {
        // The floor's cone rows `[a + c − 2k; 2b; a − c]`: its dual is
        // antipodal to the slack, with `Gᵀσ = ν ∇(k − λ_min) / ‖z‖`.
        let (a, b, c) = (st.alpha.dot(z), st.beta.dot(z), st.gamma.dot(z));
        let tail = Vector2::new(2.0 * b, a - c);
        let tau = mult.floor / (2.0 * norm);
        if tail.norm() > 0.0 {
            dual[cap_row] = tau;
            dual[cap_row + 1] = -tau * tail[0] / tail.norm();
            dual[cap_row + 2] = -tau * tail[1] / tail.norm();
        }
        cap_row += 3;
    }
    if red.drift.is_some() {
        cap_row += DRIFT_ROWS;
    }
    dual[cap_row] = mult.cap / norm;
    dual[cap_row + 1] = 1.0;
    for k in 0..4 {
        dual[cap_row + 2 + k] = -z[k] / norm;
    }
    let lower = stage.least_norm_lower_bound(&dual)?;
    (norm - lower <= LEAST_NORM_TOLERANCE * (1.0 + norm)).then_some(*z)
}
