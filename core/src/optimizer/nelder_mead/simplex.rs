//! The inner minimiser of the augmented Lagrangian: a deterministic
//! Nelder–Mead simplex on `R⁴` under an evaluation budget shared by every
//! inner solve of both stages.

use nalgebra::Vector4;

/// Evaluation budget shared by all inner solves.
pub(super) struct Budget {
    pub(super) used: u32,
    pub(super) cap: u32,
}

impl Budget {
    pub(super) fn exhausted(&self) -> bool {
        self.used >= self.cap
    }
}

/// Deterministic Nelder–Mead on R⁴ with the adaptive coefficients of Gao & Han
/// (2012), which for n = 4 are reflection 1, expansion 1.5, contraction 0.625,
/// shrink 0.75 (less prone to premature collapse than 1, 2, ½, ½ beyond n = 2).
/// Returns the best vertex, its value, and whether the simplex converged
/// (as opposed to running out of budget).
pub(super) fn nelder_mead(
    f: &mut impl FnMut(&Vector4<f64>) -> f64,
    x0: Vector4<f64>,
    f0: f64,
    step: f64,
    f_tol: f64,
    x_tol: f64,
    budget: &mut Budget,
) -> (Vector4<f64>, f64, bool) {
    const N: f64 = 4.0;
    const ALPHA: f64 = 1.0;
    const BETA: f64 = 1.0 + 2.0 / N;
    const GAMMA: f64 = 0.75 - 1.0 / (2.0 * N);
    const DELTA: f64 = 1.0 - 1.0 / N;

    let mut eval = |x: &Vector4<f64>, budget: &mut Budget| {
        // The cap is hard: past it a trial point ranks worst without being
        // evaluated, and the loop below returns the best evaluated vertex.
        if budget.exhausted() {
            return f64::INFINITY;
        }
        budget.used += 1;
        let value = f(x);
        // A non-finite value (overflow far outside the box) ranks worst.
        if value.is_finite() {
            value
        } else {
            f64::INFINITY
        }
    };

    let mut xs = [x0; 5];
    let mut fs = [f0; 5];
    for k in 0..4 {
        if budget.exhausted() {
            return (x0, f0, false);
        }
        xs[k + 1][k] += step;
        fs[k + 1] = eval(&xs[k + 1], budget);
    }
    loop {
        // Order vertices best → worst (insertion sort keeps ties stable, so the
        // run is deterministic).
        for i in 1..5 {
            let mut k = i;
            while k > 0 && fs[k] < fs[k - 1] {
                fs.swap(k, k - 1);
                xs.swap(k, k - 1);
                k -= 1;
            }
        }
        let diameter = (1..5).map(|k| (xs[k] - xs[0]).amax()).fold(0.0, f64::max);
        if diameter <= x_tol || fs[4] - fs[0] <= f_tol {
            return (xs[0], fs[0], true);
        }
        if budget.exhausted() {
            return (xs[0], fs[0], false);
        }
        let centroid = (xs[0] + xs[1] + xs[2] + xs[3]) / N;
        let xr = centroid + (centroid - xs[4]) * ALPHA;
        let fr = eval(&xr, budget);
        if fr < fs[0] {
            let xe = centroid + (xr - centroid) * BETA;
            let fe = eval(&xe, budget);
            if fe < fr {
                (xs[4], fs[4]) = (xe, fe);
            } else {
                (xs[4], fs[4]) = (xr, fr);
            }
            continue;
        }
        if fr < fs[3] {
            (xs[4], fs[4]) = (xr, fr);
            continue;
        }
        // Outside contraction if the reflection beat the worst, inside otherwise.
        let (xc, fc, accept) = if fr < fs[4] {
            let xc = centroid + (xr - centroid) * GAMMA;
            let fc = eval(&xc, budget);
            (xc, fc, fc <= fr)
        } else {
            let xc = centroid + (xs[4] - centroid) * GAMMA;
            let fc = eval(&xc, budget);
            (xc, fc, fc < fs[4])
        };
        if accept {
            (xs[4], fs[4]) = (xc, fc);
            continue;
        }
        for k in 1..5 {
            if budget.exhausted() {
                break;
            }
            xs[k] = xs[0] + (xs[k] - xs[0]) * DELTA;
            fs[k] = eval(&xs[k], budget);
        }
    }
}
