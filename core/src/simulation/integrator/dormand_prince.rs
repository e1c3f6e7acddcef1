//! The Dormand–Prince 5(4) pair with Hairer's PI step-size control and
//! Shampine's continuous extension: the default integrator, accurate to
//! its tolerance and with samples on the output grid at no cost in step
//! size.

use nalgebra::SVector;

use super::{Grid, IntegrationError, Output, Trajectory, is_finite};

// Dormand–Prince 5(4) tableau (Dormand & Prince 1980; Hairer, Nørsett &
// Wanner, Solving ODEs I, Table II.5.2).
const C2: f64 = 1.0 / 5.0;
const C3: f64 = 3.0 / 10.0;
const C4: f64 = 4.0 / 5.0;
const C5: f64 = 8.0 / 9.0;
const A21: f64 = 1.0 / 5.0;
const A31: f64 = 3.0 / 40.0;
const A32: f64 = 9.0 / 40.0;
const A41: f64 = 44.0 / 45.0;
const A42: f64 = -56.0 / 15.0;
const A43: f64 = 32.0 / 9.0;
const A51: f64 = 19372.0 / 6561.0;
const A52: f64 = -25360.0 / 2187.0;
const A53: f64 = 64448.0 / 6561.0;
const A54: f64 = -212.0 / 729.0;
const A61: f64 = 9017.0 / 3168.0;
const A62: f64 = -355.0 / 33.0;
const A63: f64 = 46732.0 / 5247.0;
const A64: f64 = 49.0 / 176.0;
const A65: f64 = -5103.0 / 18656.0;
// Fifth-order weights; also row 7 of the tableau (first same as last).
const B1: f64 = 35.0 / 384.0;
const B3: f64 = 500.0 / 1113.0;
const B4: f64 = 125.0 / 192.0;
const B5: f64 = -2187.0 / 6784.0;
const B6: f64 = 11.0 / 84.0;
// Fifth- minus fourth-order weights: the local error estimate.
const E1: f64 = 71.0 / 57600.0;
const E3: f64 = -71.0 / 16695.0;
const E4: f64 = 71.0 / 1920.0;
const E5: f64 = -17253.0 / 339200.0;
const E6: f64 = 22.0 / 525.0;
const E7: f64 = -1.0 / 40.0;
// Shampine's 4th-order continuous extension (Hairer's DOPRI5 `contd5`).
const D1: f64 = -12715105075.0 / 11282082432.0;
const D3: f64 = 87487479700.0 / 32700410799.0;
const D4: f64 = -10690763975.0 / 1880347072.0;
const D5: f64 = 701980252875.0 / 199316789632.0;
const D6: f64 = -1453857185.0 / 822651844.0;
const D7: f64 = 69997945.0 / 29380423.0;

// Step-size controller (Hairer's DOPRI5 defaults): safety factor, bounds on
// the step ratio, and the PI stabilisation exponent β, which damps the
// accept/reject oscillation of the plain controller.
const SAFETY: f64 = 0.9;
/// Largest step decrease per step: h_new ≥ h / FAC_SHRINK.
const FAC_SHRINK: f64 = 5.0;
/// Largest step increase per step: h_new ≤ h · FAC_GROW.
const FAC_GROW: f64 = 10.0;
const BETA: f64 = 0.04;
/// Exponent of the current error: 1/5 for a 4th-order estimate, less 0.75β.
const EXPO1: f64 = 0.2 - BETA * 0.75;

/// RMS of the component errors scaled by `atol + rtol·max(|y|, |y_new|)`.
fn error_norm<const N: usize>(
    err: &SVector<f64, N>,
    y: &SVector<f64, N>,
    y_new: &SVector<f64, N>,
    rtol: f64,
    atol: f64,
) -> f64 {
    let mut sum = 0.0;
    for i in 0..N {
        let sk = atol + rtol * y[i].abs().max(y_new[i].abs());
        let r = err[i] / sk;
        sum += r * r;
    }
    (sum / N as f64).sqrt()
}

/// Initial step of Hairer's `hinit`: a first guess from `|y|/|f|`, refined by
/// an estimate of the second derivative so that the first step's local error
/// is near the tolerance.
fn initial_step<const N: usize, F: FnMut(f64, &SVector<f64, N>) -> SVector<f64, N>>(
    f: &mut F,
    y0: &SVector<f64, N>,
    f0: &SVector<f64, N>,
    rtol: f64,
    atol: f64,
    hmax: f64,
    evaluations: &mut usize,
) -> f64 {
    let (mut dnf, mut dny) = (0.0, 0.0);
    for i in 0..N {
        let sk = atol + rtol * y0[i].abs();
        dnf += (f0[i] / sk).powi(2);
        dny += (y0[i] / sk).powi(2);
    }
    let mut h = if dnf <= 1e-10 || dny <= 1e-10 {
        1e-6
    } else {
        (dny / dnf).sqrt() * 0.01
    };
    h = h.min(hmax);
    let y1 = y0 + f0 * h;
    let f1 = f(h, &y1);
    *evaluations += 1;
    if !is_finite(&f1) {
        // The main loop will shrink further if needed.
        return h;
    }
    let mut der2 = 0.0;
    for i in 0..N {
        let sk = atol + rtol * y0[i].abs();
        der2 += ((f1[i] - f0[i]) / sk).powi(2);
    }
    let der2 = der2.sqrt() / h;
    let der12 = der2.max(dnf.sqrt());
    let h1 = if der12 <= 1e-15 {
        (h * 1e-3).max(1e-6)
    } else {
        (0.01 / der12).powf(0.2)
    };
    (100.0 * h).min(h1).min(hmax)
}

/// Integrates over `grid` with the adaptive Dormand–Prince 5(4) pair (see
/// [`Integrator::DormandPrince45`](super::Integrator::DormandPrince45));
/// `rtol`, `atol` and `max_steps` are validated by the caller.
///
/// Piece `k` of the right-hand side, `f(k, t, y)`, holds between
/// `breaks[k − 1]` and `breaks[k]` (increasing, inside the horizon): steps
/// end exactly on every break, and the first stage after one is evaluated
/// afresh with the next piece, so no step straddles a kink or a jump of the
/// input.
pub(super) fn solve<const N: usize, F: FnMut(usize, f64, &SVector<f64, N>) -> SVector<f64, N>>(
    mut f: F,
    breaks: &[f64],
    y0: SVector<f64, N>,
    grid: &Grid,
    rtol: f64,
    atol: f64,
    max_steps: usize,
) -> Result<Trajectory<N>, IntegrationError> {
    let t_end = grid.duration;
    let hmax = t_end;
    let mut out = Output::new(grid, y0);
    let mut evaluations = 1;
    let mut piece = 0;
    let mut k1 = f(piece, 0.0, &y0);
    if !is_finite(&k1) {
        return Err(IntegrationError::NonFinite { t: 0.0 });
    }
    let mut h = initial_step(
        &mut |t, y| f(0, t, y),
        &y0,
        &k1,
        rtol,
        atol,
        hmax,
        &mut evaluations,
    );
    let mut t = 0.0;
    let mut y = y0;
    let (mut steps, mut rejected, mut attempts) = (0usize, 0usize, 0usize);
    let mut facold: f64 = 1e-4;
    let mut last_rejected = false;
    // Time of the latest non-finite evaluation since the last accepted step:
    // if the step then underflows, that (not the underflow) is the cause.
    let mut non_finite_at: Option<f64> = None;

    while t < t_end {
        if attempts >= max_steps {
            return Err(IntegrationError::StepLimit {
                limit: max_steps,
                t,
            });
        }
        if h.is_nan() || h <= 10.0 * f64::EPSILON * t.abs().max(1.0) {
            return Err(match non_finite_at {
                Some(t) => IntegrationError::NonFinite { t },
                None => IntegrationError::StepSizeUnderflow { t, h },
            });
        }
        if crate::cancel::checkpoint().is_err() {
            return Err(IntegrationError::Cancelled { t });
        }
        attempts += 1;
        // Stretch the step by up to 1% to reach the end of the piece rather
        // than leave a sliver; the last step ends exactly there.
        let piece_end = breaks.get(piece).copied().unwrap_or(t_end);
        let last = t + 1.01 * h >= piece_end;
        if last {
            h = piece_end - t;
        }
        let t_new = if last { piece_end } else { t + h };

        let mut f_piece = |s: f64, y: &SVector<f64, N>| f(piece, s, y);
        let Some(stages) = dp_stages(&mut f_piece, t, &y, &k1, h, &mut evaluations) else {
            // A non-finite stage: the trial step left the region where `f` is
            // finite. Retry with the largest permitted decrease.
            non_finite_at = Some(t + h);
            h /= FAC_SHRINK;
            rejected += 1;
            last_rejected = true;
            continue;
        };
        let [k3, k4, k5, k6, y_new, k7] = stages;
        let err_vec = (k1 * E1 + k3 * E3 + k4 * E4 + k5 * E5 + k6 * E6 + k7 * E7) * h;
        let err = error_norm(&err_vec, &y, &y_new, rtol, atol);
        if !err.is_finite() {
            non_finite_at = Some(t_new);
            h /= FAC_SHRINK;
            rejected += 1;
            last_rejected = true;
            continue;
        }

        let fac11 = err.powf(EXPO1);
        if err <= 1.0 {
            // Accepted: PI controller h_new = h · safety · err^-α · err_old^β.
            let fac = (fac11 / facold.powf(BETA) / SAFETY).clamp(1.0 / FAC_GROW, FAC_SHRINK);
            let mut h_new = h / fac;
            if last_rejected {
                // Do not grow straight after a rejection.
                h_new = h_new.min(h);
            }
            facold = err.max(1e-4);

            if out.next_time().is_some_and(|ts| ts <= t_new) {
                let dense = DenseStep::new(t, h, &y, &y_new, &k1, &[k3, k4, k5, k6, k7]);
                out.fill(t_new, &y_new, |s| dense.at(s));
            }
            steps += 1;
            t = t_new;
            y = y_new;
            k1 = k7;
            h = h_new.min(hmax);
            if last && t < t_end {
                // A break: the next piece starts with its own slope.
                piece += 1;
                k1 = f(piece, t, &y);
                evaluations += 1;
                if !is_finite(&k1) {
                    return Err(IntegrationError::NonFinite { t });
                }
            }
            last_rejected = false;
            non_finite_at = None;
        } else {
            h /= FAC_SHRINK.min(fac11 / SAFETY);
            rejected += 1;
            last_rejected = true;
        }
    }
    Ok(out.finish(steps, rejected, evaluations))
}

/// Shampine's 4th-order continuous extension of one accepted Dormand–Prince
/// step (Hairer's DOPRI5 `contd5`): a quartic in `θ = (s − t)/h` that matches
/// `y` and `y_new` and the slopes `k1` and `k7` at the ends, with local error
/// `O(h⁵)` inside the step.
struct DenseStep<const N: usize> {
    t: f64,
    h: f64,
    y: SVector<f64, N>,
    ydiff: SVector<f64, N>,
    bspl: SVector<f64, N>,
    r4: SVector<f64, N>,
    r5: SVector<f64, N>,
}

impl<const N: usize> DenseStep<N> {
    /// `k = [k3, k4, k5, k6, k7]` of the step.
    fn new(
        t: f64,
        h: f64,
        y: &SVector<f64, N>,
        y_new: &SVector<f64, N>,
        k1: &SVector<f64, N>,
        k: &[SVector<f64, N>; 5],
    ) -> Self {
        let [k3, k4, k5, k6, k7] = k;
        let ydiff = y_new - y;
        let bspl = k1 * h - ydiff;
        let r4 = ydiff - k7 * h - bspl;
        let r5 = (k1 * D1 + k3 * D3 + k4 * D4 + k5 * D5 + k6 * D6 + k7 * D7) * h;
        DenseStep {
            t,
            h,
            y: *y,
            ydiff,
            bspl,
            r4,
            r5,
        }
    }

    fn at(&self, s: f64) -> SVector<f64, N> {
        let th = (s - self.t) / self.h;
        let th1 = 1.0 - th;
        self.y + (self.ydiff + (self.bspl + (self.r4 + self.r5 * th1) * th) * th1) * th
    }
}

/// Stages 2–7 of one Dormand–Prince step from `(t, y)` with `k1 = f(t, y)`:
/// returns `[k3, k4, k5, k6, y_new, k7]` (`k2` has weight zero in the
/// solution, the error estimate and the dense output), or `None` as soon as a
/// stage or the new state is not finite.
fn dp_stages<const N: usize, F: FnMut(f64, &SVector<f64, N>) -> SVector<f64, N>>(
    f: &mut F,
    t: f64,
    y: &SVector<f64, N>,
    k1: &SVector<f64, N>,
    h: f64,
    evaluations: &mut usize,
) -> Option<[SVector<f64, N>; 6]> {
    let mut eval = |s: f64, ys: SVector<f64, N>| {
        *evaluations += 1;
        let k = f(s, &ys);
        is_finite(&k).then_some(k)
    };
    let k2 = eval(t + C2 * h, y + k1 * (h * A21))?;
    let k3 = eval(t + C3 * h, y + (k1 * A31 + k2 * A32) * h)?;
    let k4 = eval(t + C4 * h, y + (k1 * A41 + k2 * A42 + k3 * A43) * h)?;
    let k5 = eval(
        t + C5 * h,
        y + (k1 * A51 + k2 * A52 + k3 * A53 + k4 * A54) * h,
    )?;
    let k6 = eval(
        t + h,
        y + (k1 * A61 + k2 * A62 + k3 * A63 + k4 * A64 + k5 * A65) * h,
    )?;
    let y_new = y + (k1 * B1 + k3 * B3 + k4 * B4 + k5 * B5 + k6 * B6) * h;
    if !is_finite(&y_new) {
        return None;
    }
    let k7 = eval(t + h, y_new)?;
    Some([k3, k4, k5, k6, y_new, k7])
}

#[cfg(test)]
mod tests {
    use super::super::testkit::*;
    use super::super::{Integrator, integrate};
    use super::*;

    #[test]
    fn dp45_matches_analytic_oscillators_at_end_and_between_steps() {
        let y0 = y0_osc();
        let o = opts(3.0, 0.001, Integrator::default());
        let tr = integrate(oscillators, y0, &o).unwrap();
        let end = *tr.y.last().unwrap();
        let end_err = max_abs(&(end - oscillators_exact(3.0, &y0)));
        assert!(end_err < 1e-8, "end error {end_err:e}");
        // Far fewer steps than samples, so almost every sample comes from the
        // continuous extension in the interior of a step.
        assert!(tr.steps * 5 < tr.t.len(), "steps {}", tr.steps);
        let dense_err =
            tr.t.iter()
                .zip(&tr.y)
                .map(|(&t, y)| max_abs(&(y - oscillators_exact(t, &y0))))
                .fold(0.0, f64::max);
        assert!(dense_err < 1e-8, "dense-output error {dense_err:e}");
    }

    #[test]
    fn dp45_error_follows_the_tolerance() {
        // The controller must actually control: a looser tolerance gives a
        // proportionally larger error with fewer steps.
        let y0 = y0_osc();
        let run = |rtol: f64| {
            let o = opts(3.0, 0.01, Integrator::DormandPrince45 { rtol, atol: rtol });
            let tr = integrate(oscillators, y0, &o).unwrap();
            let err = max_abs(&(tr.y.last().unwrap() - oscillators_exact(3.0, &y0)));
            (err, tr.steps)
        };
        let (e6, s6) = run(1e-6);
        let (e10, s10) = run(1e-10);
        assert!(e6 > 30.0 * e10, "errors {e6:e} vs {e10:e}");
        assert!(e6 < 1e-4 && e10 < 1e-8, "errors {e6:e} {e10:e}");
        assert!(s6 * 3 < s10, "steps {s6} vs {s10}");
    }

    #[test]
    fn continuous_extension_is_fourth_order_inside_a_step() {
        // One Dormand–Prince step of size h: the quartic interpolant's error
        // at interior points is O(h⁵), so it falls ~32-fold per halving of h
        // (a wrong coefficient would leave an O(h²)–O(h⁴) term); at the ends it
        // reproduces the step's own end points.
        let y0 = y0_osc();
        let k1 = oscillators(0.0, &y0);
        let interior_errors = |h: f64| {
            let mut evals = 0;
            let [k3, k4, k5, k6, y_new, k7] =
                dp_stages(&mut oscillators, 0.0, &y0, &k1, h, &mut evals).unwrap();
            let dense = DenseStep::new(0.0, h, &y0, &y_new, &k1, &[k3, k4, k5, k6, k7]);
            assert_eq!(dense.at(0.0), y0);
            assert!(max_abs(&(dense.at(h) - y_new)) < 1e-15);
            [0.3, 0.5, 0.8].map(|th| max_abs(&(dense.at(th * h) - oscillators_exact(th * h, &y0))))
        };
        let e1 = interior_errors(0.04);
        let e2 = interior_errors(0.02);
        let e3 = interior_errors(0.01);
        for i in 0..3 {
            for (a, b) in [(e1[i], e2[i]), (e2[i], e3[i])] {
                let ratio = a / b;
                assert!((24.0..40.0).contains(&ratio), "ratio {ratio} ({a:e}/{b:e})");
            }
        }
    }

    #[test]
    fn finite_time_blow_up_underflows_the_step() {
        // ẏ = y² from y(0) = 1 has y = 1/(1 − t): the adaptive step shrinks
        // with the distance to t = 1 until it can no longer advance t.
        let blow_up = |_t: f64, y: &State| State::new(y[0] * y[0], 0.0, 0.0, 0.0);
        match integrate(
            blow_up,
            State::new(1.0, 0.0, 0.0, 0.0),
            &opts(2.0, 0.01, Integrator::default()),
        ) {
            Err(IntegrationError::StepSizeUnderflow { t, h }) => {
                assert!((t - 1.0).abs() < 1e-6, "t = {t}");
                assert!(h < 1e-14, "h = {h}");
            }
            other => panic!("{other:?}"),
        }
    }
}
