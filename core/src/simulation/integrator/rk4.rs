//! Classical fixed-step fourth-order Runge–Kutta, resampled to the output
//! grid by cubic Hermite interpolation: a second, independent integrator
//! against which the adaptive one is cross-checked.

use nalgebra::SVector;

use super::{Grid, IntegrationError, Output, Trajectory, is_finite, whole_intervals};

/// Integrates over `grid` with classical RK4 at the largest uniform step
/// not above `step` that lands on the end (see
/// [`Integrator::Rk4`](super::Integrator::Rk4)); `step` is validated by the
/// caller.
///
/// Piece `k` of the right-hand side, `f(k, t, y)`, holds between
/// `breaks[k − 1]` and `breaks[k]` (increasing, inside the horizon): each
/// piece gets the largest uniform step not above `step` that lands on its
/// end, and starts with its own slope.
pub(super) fn solve<const N: usize, F: FnMut(usize, f64, &SVector<f64, N>) -> SVector<f64, N>>(
    mut f: F,
    breaks: &[f64],
    y0: SVector<f64, N>,
    grid: &Grid,
    step: f64,
    max_steps: usize,
) -> Result<Trajectory<N>, IntegrationError> {
    let t_end = grid.duration;
    let ends: Vec<f64> = breaks
        .iter()
        .copied()
        .chain(std::iter::once(t_end))
        .collect();
    // Every piece is at least one step; `None` only for absurdly small steps.
    let counts: Vec<usize> = ends
        .iter()
        .scan(0.0, |start, &end| {
            let n = whole_intervals(end - *start, step).unwrap_or(usize::MAX / 2);
            *start = end;
            Some(n)
        })
        .collect();
    let total = counts.iter().fold(0usize, |a, &n| a.saturating_add(n));
    if total > max_steps {
        return Err(IntegrationError::StepLimit {
            limit: max_steps,
            t: max_steps as f64 * (t_end / total as f64),
        });
    }
    let mut out = Output::new(grid, y0);
    let mut evaluations = 0;
    let mut y = y0;
    let mut eval = |piece: usize, s: f64, ys: &SVector<f64, N>, evaluations: &mut usize| {
        *evaluations += 1;
        let k = f(piece, s, ys);
        if is_finite(&k) && is_finite(ys) {
            Ok(k)
        } else {
            Err(IntegrationError::NonFinite { t: s })
        }
    };
    let mut start = 0.0;
    for (piece, (&end, &n_steps)) in ends.iter().zip(&counts).enumerate() {
        let h = (end - start) / n_steps as f64;
        let mut f0 = eval(piece, start, &y, &mut evaluations)?;
        for i in 0..n_steps {
            let t = start + i as f64 * h;
            if crate::cancel::checkpoint().is_err() {
                return Err(IntegrationError::Cancelled { t });
            }
            let t_new = if i + 1 == n_steps {
                end
            } else {
                start + (i + 1) as f64 * h
            };
            let k1 = f0;
            let k2 = eval(piece, t + 0.5 * h, &(y + k1 * (0.5 * h)), &mut evaluations)?;
            let k3 = eval(piece, t + 0.5 * h, &(y + k2 * (0.5 * h)), &mut evaluations)?;
            let k4 = eval(piece, t + h, &(y + k3 * h), &mut evaluations)?;
            let y_new = y + (k1 + (k2 + k3) * 2.0 + k4) * (h / 6.0);
            // f at the new point: the Hermite end slope and the next step's k1.
            let f_new = eval(piece, t_new, &y_new, &mut evaluations)?;
            if out.next_time().is_some_and(|ts| ts <= t_new) {
                let (y_old, f_old) = (y, k1);
                out.fill(t_new, &y_new, |s| {
                    // Cubic Hermite basis on [t, t_new] in σ = (s−t)/h.
                    let sg = (s - t) / h;
                    let sg1 = 1.0 - sg;
                    let h00 = (1.0 + 2.0 * sg) * sg1 * sg1;
                    let h10 = sg * sg1 * sg1;
                    let h01 = sg * sg * (3.0 - 2.0 * sg);
                    let h11 = -sg * sg * sg1;
                    y_old * h00 + f_old * (h10 * h) + y_new * h01 + f_new * (h11 * h)
                });
            }
            y = y_new;
            f0 = f_new;
        }
        start = end;
    }
    Ok(out.finish(total, 0, evaluations))
}

#[cfg(test)]
mod tests {
    use super::super::testkit::*;
    use super::super::{Integrator, integrate};

    #[test]
    fn rk4_is_fourth_order() {
        // End-point error, and the worst Hermite-interpolated sample on a grid
        // not commensurate with the step, both shrink 16-fold per halving.
        let y0 = y0_osc();
        let errors = |step: f64| {
            let tr =
                integrate(oscillators, y0, &opts(3.0, 0.001, Integrator::Rk4 { step })).unwrap();
            let end = max_abs(&(tr.y.last().unwrap() - oscillators_exact(3.0, &y0)));
            let dense =
                tr.t.iter()
                    .zip(&tr.y)
                    .map(|(&t, y)| max_abs(&(y - oscillators_exact(t, &y0))))
                    .fold(0.0, f64::max);
            (end, dense, tr.steps)
        };
        let (e1, d1, n1) = errors(0.03);
        let (e2, d2, n2) = errors(0.015);
        let (e3, d3, n3) = errors(0.0075);
        assert_eq!((n1, n2, n3), (100, 200, 400));
        for (a, b) in [(e1, e2), (e2, e3), (d1, d2), (d2, d3)] {
            let ratio = a / b;
            assert!((14.0..18.0).contains(&ratio), "ratio {ratio} ({a:e}/{b:e})");
        }
    }

    #[test]
    fn rk4_step_is_shrunk_to_land_on_the_end() {
        // 1.0 / 0.3 → 4 steps of 0.25 s: the solution must equal 4 steps of
        // exactly 0.25 s.
        let y0 = y0_osc();
        let a = integrate(
            oscillators,
            y0,
            &opts(1.0, 0.25, Integrator::Rk4 { step: 0.3 }),
        )
        .unwrap();
        let b = integrate(
            oscillators,
            y0,
            &opts(1.0, 0.25, Integrator::Rk4 { step: 0.25 }),
        )
        .unwrap();
        assert_eq!(a.steps, 4);
        assert_eq!(a.y, b.y);
    }
}
