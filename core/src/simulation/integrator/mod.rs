//! General-purpose time integration of `ẏ = f(t, y)` for a state of any
//! fixed dimension `N`, sampled on a uniform output grid. Nothing here knows
//! about arms: [`super::simulate`] applies it to the equation of motion.
//!
//! * [`Integrator::DormandPrince45`] — the adaptive explicit Runge–Kutta pair of
//!   Dormand and Prince (order 5 with an embedded order-4 error estimate, FSAL),
//!   with Hairer's PI step-size controller and Shampine's 4th-order continuous
//!   extension, so that output samples land exactly on the requested grid
//!   without constraining the step sizes (`dormand_prince`);
//! * [`Integrator::Rk4`] — classical fixed-step Runge–Kutta, resampled to the
//!   output grid by cubic Hermite interpolation, kept as an independent second
//!   solver for cross-checks (`rk4`).
//!
//! This file holds what both share: the limits and options, their
//! validation in [`integrate`], the output grid and the error type. Every
//! failure is an [`IntegrationError`]; nothing here panics.

use nalgebra::SVector;
use thiserror::Error;

mod dormand_prince;
mod rk4;

/// Longest integration horizon \[s\]; bounds the work of one call.
pub const MAX_DURATION: f64 = 60.0;
/// Smallest output step \[s\].
pub const MIN_DT: f64 = 1e-4;
/// Largest number of output samples (including `t = 0` and `t = duration`).
pub const MAX_SAMPLES: usize = 100_001;
/// Default cap on integrator steps (accepted plus rejected).
pub const DEFAULT_MAX_STEPS: usize = 2_000_000;
/// Default relative tolerance of the adaptive integrator.
pub const DEFAULT_RTOL: f64 = 1e-9;
/// Default absolute tolerance of the adaptive integrator.
pub const DEFAULT_ATOL: f64 = 1e-12;
/// Smallest accepted relative tolerance: below ~100 ulp the error estimate is
/// dominated by rounding and the controller cannot make progress.
pub const MIN_RTOL: f64 = 1e-13;

/// Choice of time integrator.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Integrator {
    /// Adaptive Dormand–Prince 5(4). The local error estimate of component
    /// `i` is scaled by `atol + rtol·max(|y_i|, |y_i,new|)`; a step is accepted
    /// when the RMS of the scaled errors is at most 1.
    DormandPrince45 {
        /// Relative tolerance, in `[MIN_RTOL, 1]`.
        rtol: f64,
        /// Absolute tolerance, finite and `> 0` (a zero `atol` would make the
        /// scale vanish for a component that is exactly zero, such as the
        /// initial velocity of a start from rest).
        atol: f64,
    },
    /// Classical fixed-step RK4. The step actually used is
    /// `duration / ceil(duration / step)` (never larger than `step`, uniform,
    /// and landing exactly on `duration`); `step` itself needs no relation to
    /// the output step, because samples between steps are filled by cubic
    /// Hermite interpolation from the states and derivatives at the two
    /// neighbouring step points (interpolation error `O(h⁴)`, matching RK4's
    /// global order).
    Rk4 {
        /// Requested step \[s\], in `(0, duration]`.
        step: f64,
    },
}

impl Default for Integrator {
    /// Dormand–Prince 5(4) with `rtol = 1e-9`, `atol = 1e-12`.
    fn default() -> Self {
        Integrator::DormandPrince45 {
            rtol: DEFAULT_RTOL,
            atol: DEFAULT_ATOL,
        }
    }
}

/// What to integrate over and how.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SimOptions {
    /// Horizon \[s\], in `(0, MAX_DURATION]`.
    pub duration: f64,
    /// Output step \[s\], in `[MIN_DT, duration]`. Samples are taken at
    /// `t_k = k·dt` for every `k·dt < duration`, plus a last sample exactly at
    /// `duration`. When `duration` is an integer multiple of `dt` (to a
    /// relative 1e-9) that is `round(duration/dt) + 1` samples on a uniform
    /// grid; otherwise the last interval is shorter than `dt`.
    pub dt: f64,
    /// Integrator and its parameters.
    pub integrator: Integrator,
    /// Cap on integrator steps (accepted plus rejected), at least 1.
    pub max_steps: usize,
}

/// Result of an integration.
#[derive(Debug, Clone, PartialEq)]
pub struct Trajectory<const N: usize> {
    /// Output times: `0`, `dt`, `2dt`, …, exactly `duration` last.
    pub t: Vec<f64>,
    /// SVector<f64, N> at each output time.
    pub y: Vec<SVector<f64, N>>,
    /// Accepted integrator steps.
    pub steps: usize,
    /// Rejected integrator steps (always 0 for RK4).
    pub rejected: usize,
    /// Right-hand-side evaluations.
    pub evaluations: usize,
}

/// Why an integration was refused or failed.
#[derive(Debug, Clone, Copy, PartialEq, Error)]
#[non_exhaustive]
pub enum IntegrationError {
    /// The breaks of a piecewise right-hand side are not finite, negative,
    /// or not strictly increasing.
    #[error(
        "break {index} at t = {value} s is not finite, negative, or not after the previous one"
    )]
    Breaks {
        /// 0-based index of the offending break.
        index: usize,
        /// Its time \[s\].
        value: f64,
    },
    /// The horizon is not a finite value in `(0, max]`.
    #[error("duration {value} s is outside (0, {max}] s")]
    Duration {
        /// Offending duration \[s\].
        value: f64,
        /// Largest allowed duration \[s\].
        max: f64,
    },
    /// The output step is not a finite value in `[min, max]`.
    #[error("output step dt = {value} s is outside [{min}, {max}] s")]
    OutputStep {
        /// Offending output step \[s\].
        value: f64,
        /// Smallest allowed output step \[s\].
        min: f64,
        /// Largest allowed output step (the duration) \[s\].
        max: f64,
    },
    /// The output grid would hold more samples than allowed.
    #[error("{samples} output samples exceed the limit of {limit}")]
    TooManySamples {
        /// Samples the grid would hold.
        samples: usize,
        /// Largest allowed number of samples.
        limit: usize,
    },
    /// The relative tolerance is not a finite value in `[min, max]`.
    #[error("relative tolerance {value} is outside [{min}, {max}]")]
    RelativeTolerance {
        /// Offending tolerance.
        value: f64,
        /// Smallest allowed tolerance.
        min: f64,
        /// Largest allowed tolerance.
        max: f64,
    },
    /// The absolute tolerance is not finite and positive.
    #[error("absolute tolerance {value} must be finite and > 0")]
    AbsoluteTolerance {
        /// Offending tolerance.
        value: f64,
    },
    /// The RK4 step is not a finite value in `(0, max]`.
    #[error("RK4 step {value} s is outside (0, {max}] s")]
    FixedStep {
        /// Offending step \[s\].
        value: f64,
        /// Largest allowed step (the duration) \[s\].
        max: f64,
    },
    /// `max_steps` is below the minimum.
    #[error("max_steps = {value} is below the minimum of {min}")]
    MaxSteps {
        /// Offending value.
        value: usize,
        /// Smallest allowed value.
        min: usize,
    },
    /// A component of the initial state is not finite.
    #[error("initial state component {index} is not finite ({value})")]
    InitialState {
        /// Index of the component in the state vector.
        index: usize,
        /// Its value.
        value: f64,
    },
    /// The step budget ran out before the horizon was reached.
    #[error("step limit of {limit} steps reached at t = {t} s")]
    StepLimit {
        /// The cap (`SimOptions::max_steps`).
        limit: usize,
        /// Time reached when the budget ran out \[s\] (for RK4, whose step count
        /// is known in advance, the time at which it would run out).
        t: f64,
    },
    /// The right-hand side returned a non-finite derivative, or the state
    /// became non-finite, and (for the adaptive integrator) shrinking the step
    /// did not avoid it.
    #[error("non-finite state or derivative at t = {t} s")]
    NonFinite {
        /// Time of the offending evaluation \[s\].
        t: f64,
    },
    /// The computation's [`Cancel`](crate::cancel::Cancel) token was set:
    /// both integrators check it once per step.
    #[error("integration cancelled at t = {t} s")]
    Cancelled {
        /// Time reached \[s\].
        t: f64,
    },
    /// The adaptive step size fell below the resolution of `t`.
    #[error("step size {h} s underflowed at t = {t} s")]
    StepSizeUnderflow {
        /// Time reached \[s\].
        t: f64,
        /// The step size proposed by the controller \[s\].
        h: f64,
    },
}

/// Integrates `ẏ = f(t, y)` from `y(0) = y0` over `[0, opts.duration]` and
/// returns the solution sampled on the output grid of [`SimOptions::dt`].
///
/// The options are validated first (see [`IntegrationError`] for every limit); a
/// derivative that is not finite is an error (the adaptive integrator first
/// retries with smaller steps, since an over-long trial step can leave the
/// region where `f` is defined).
pub fn integrate<const N: usize, F: FnMut(f64, &SVector<f64, N>) -> SVector<f64, N>>(
    mut f: F,
    y0: SVector<f64, N>,
    opts: &SimOptions,
) -> Result<Trajectory<N>, IntegrationError> {
    integrate_piecewise(|_, t, y| f(t, y), &[], y0, opts)
}

/// [`integrate`] for a right-hand side given in pieces: piece `k`,
/// `f(k, t, y)`, holds from `breaks[k − 1]` (0 for the first) to
/// `breaks[k]` (the horizon for the last). Every integrator step ends on
/// each break and the next piece starts with a fresh slope, so an input
/// with kinks or jumps at the breaks is integrated exactly as if the
/// integrator were restarted there, never smoothed across. Breaks must be
/// finite and strictly increasing; those at or after `opts.duration` are
/// ignored (the run ends before them), as is a break at 0.
pub fn integrate_piecewise<
    const N: usize,
    F: FnMut(usize, f64, &SVector<f64, N>) -> SVector<f64, N>,
>(
    mut f: F,
    breaks: &[f64],
    y0: SVector<f64, N>,
    opts: &SimOptions,
) -> Result<Trajectory<N>, IntegrationError> {
    let grid = Grid::new(opts.duration, opts.dt)?;
    let mut previous = f64::NEG_INFINITY;
    for (index, &value) in breaks.iter().enumerate() {
        if !(value.is_finite() && value >= 0.0 && value > previous) {
            return Err(IntegrationError::Breaks { index, value });
        }
        previous = value;
    }
    // A break at 0 starts the first piece with no length: skip its piece.
    let skipped = usize::from(breaks.first() == Some(&0.0));
    let inside = breaks[skipped..].partition_point(|&b| b < opts.duration);
    let breaks = &breaks[skipped..skipped + inside];
    let f = move |k: usize, t: f64, y: &SVector<f64, N>| f(k + skipped, t, y);
    if opts.max_steps < 1 {
        return Err(IntegrationError::MaxSteps {
            value: opts.max_steps,
            min: 1,
        });
    }
    if let Some((index, &value)) = y0.iter().enumerate().find(|(_, v)| !v.is_finite()) {
        return Err(IntegrationError::InitialState { index, value });
    }
    match opts.integrator {
        Integrator::DormandPrince45 { rtol, atol } => {
            if !(MIN_RTOL..=1.0).contains(&rtol) {
                return Err(IntegrationError::RelativeTolerance {
                    value: rtol,
                    min: MIN_RTOL,
                    max: 1.0,
                });
            }
            if !(atol.is_finite() && atol > 0.0) {
                return Err(IntegrationError::AbsoluteTolerance { value: atol });
            }
            dormand_prince::solve(f, breaks, y0, &grid, rtol, atol, opts.max_steps)
        }
        Integrator::Rk4 { step } => {
            if !(step.is_finite() && step > 0.0 && step <= opts.duration) {
                return Err(IntegrationError::FixedStep {
                    value: step,
                    max: opts.duration,
                });
            }
            rk4::solve(f, breaks, y0, &grid, step, opts.max_steps)
        }
    }
}

/// Number of whole `unit`s in `span`, snapping to the nearest integer when
/// within a relative 1e-9 (so that `3.0 / 0.001` counts 3000, not 3001), and
/// otherwise rounding up. `None` when the count is not representable.
fn whole_intervals(span: f64, unit: f64) -> Option<usize> {
    let r = span / unit;
    if !r.is_finite() || r > 1e15 {
        return None;
    }
    let nearest = r.round();
    let n = if (r - nearest).abs() <= 1e-9 * nearest.max(1.0) {
        nearest
    } else {
        r.ceil()
    };
    // `n` is a non-negative integer below 1e15, so the conversion is exact.
    Some((n as usize).max(1))
}

/// The number of output samples of a simulation of `duration` at output
/// step `dt` (`t = 0` and `t = duration` included), or why that grid is
/// refused. The planner validates requests with this very function, so a
/// request is accepted exactly when the integrator accepts its grid.
pub fn output_samples(duration: f64, dt: f64) -> Result<usize, IntegrationError> {
    Grid::new(duration, dt).map(|g| g.len())
}

/// The output grid `t_k = k·dt` (`k < n`), `t_n = duration`.
struct Grid {
    duration: f64,
    dt: f64,
    /// Number of intervals; the grid has `n + 1` samples.
    n: usize,
}

impl Grid {
    fn new(duration: f64, dt: f64) -> Result<Self, IntegrationError> {
        if !(duration.is_finite() && duration > 0.0 && duration <= MAX_DURATION) {
            return Err(IntegrationError::Duration {
                value: duration,
                max: MAX_DURATION,
            });
        }
        if !(dt.is_finite() && dt >= MIN_DT && dt <= duration) {
            return Err(IntegrationError::OutputStep {
                value: dt,
                min: MIN_DT,
                max: duration,
            });
        }
        // duration ≤ 60 and dt ≥ 1e-4 keep the count far below 1e15.
        let n = whole_intervals(duration, dt).unwrap_or(usize::MAX - 1);
        if n + 1 > MAX_SAMPLES {
            return Err(IntegrationError::TooManySamples {
                samples: n + 1,
                limit: MAX_SAMPLES,
            });
        }
        Ok(Grid { duration, dt, n })
    }

    fn len(&self) -> usize {
        self.n + 1
    }

    /// Sample time `k`: an exact multiple of `dt` (not an accumulated sum, so
    /// no drift), and exactly `duration` for the last sample.
    fn time(&self, k: usize) -> f64 {
        if k >= self.n {
            self.duration
        } else {
            k as f64 * self.dt
        }
    }
}

/// Collects output samples in a preallocated buffer.
struct Output<'g, const N: usize> {
    grid: &'g Grid,
    t: Vec<f64>,
    y: Vec<SVector<f64, N>>,
}

impl<'g, const N: usize> Output<'g, N> {
    fn new(grid: &'g Grid, y0: SVector<f64, N>) -> Self {
        let mut t = Vec::with_capacity(grid.len());
        let mut y = Vec::with_capacity(grid.len());
        t.push(0.0);
        y.push(y0);
        Output { grid, t, y }
    }

    /// Time of the next sample still to be filled, if any.
    fn next_time(&self) -> Option<f64> {
        let k = self.t.len();
        (k < self.grid.len()).then(|| self.grid.time(k))
    }

    /// Fills every pending sample with time `≤ t_new` (and `< t_new` unless
    /// `t_new` is the end of the horizon, whose sample is the step's end state
    /// itself) using `interp(t)`.
    fn fill(
        &mut self,
        t_new: f64,
        y_new: &SVector<f64, N>,
        mut interp: impl FnMut(f64) -> SVector<f64, N>,
    ) {
        while let Some(ts) = self.next_time() {
            if ts > t_new {
                break;
            }
            // The last step ends exactly at `duration` (see the step clipping),
            // so this comparison is exact there; elsewhere a sample that
            // coincides with a step end gets the end state without rounding.
            let ys = if ts == t_new { *y_new } else { interp(ts) };
            self.t.push(ts);
            self.y.push(ys);
        }
    }

    fn finish(self, steps: usize, rejected: usize, evaluations: usize) -> Trajectory<N> {
        Trajectory {
            t: self.t,
            y: self.y,
            steps,
            rejected,
            evaluations,
        }
    }
}

fn is_finite<const N: usize>(y: &SVector<f64, N>) -> bool {
    y.iter().all(|v| v.is_finite())
}

#[cfg(test)]
pub(super) mod testkit {
    //! Test problems with closed-form solutions, shared by the integrators'
    //! tests.
    use super::*;
    use std::f64::consts::PI;

    /// The integrators' test state: four components like the arm's.
    pub type State = nalgebra::Vector4<f64>;

    /// Two uncoupled oscillators `ẍ_i + 2ζ_i ω_i ẋ_i + ω_i² x_i = 0` in the
    /// 4-state form `[x1, x2, ẋ1, ẋ2]`: (ω, ζ) = (2π·0.8, 0) and (3, 0.1).
    pub const OSC: [(f64, f64); 2] = [(2.0 * PI * 0.8, 0.0), (3.0, 0.1)];

    pub fn oscillators(_t: f64, y: &State) -> State {
        let mut d = State::zeros();
        for (i, (w, z)) in OSC.iter().enumerate() {
            d[i] = y[i + 2];
            d[i + 2] = -w * w * y[i] - 2.0 * z * w * y[i + 2];
        }
        d
    }

    /// Closed-form underdamped solution of the oscillators from `y0`.
    pub fn oscillators_exact(t: f64, y0: &State) -> State {
        let mut y = State::zeros();
        for (i, &(w, z)) in OSC.iter().enumerate() {
            let (x0, v0) = (y0[i], y0[i + 2]);
            let wd = w * (1.0 - z * z).sqrt();
            let e = (-z * w * t).exp();
            let (s, c) = (wd * t).sin_cos();
            y[i] = e * (x0 * c + (v0 + z * w * x0) / wd * s);
            y[i + 2] = e * (v0 * c - (z * w * v0 + w * w * x0) / wd * s);
        }
        y
    }

    pub fn y0_osc() -> State {
        State::new(0.7, -0.3, 0.2, 1.1)
    }

    pub fn opts(duration: f64, dt: f64, integrator: Integrator) -> SimOptions {
        SimOptions {
            duration,
            dt,
            integrator,
            ..SimOptions::default()
        }
    }

    pub fn max_abs(a: &State) -> f64 {
        a.amax()
    }
}

#[cfg(test)]
mod tests {
    use super::testkit::*;
    use super::*;

    #[test]
    fn output_grid_is_exact() {
        for &(duration, dt) in &[(3.0, 0.001), (5.0, 0.001), (1.0, 0.1), (0.5, 1e-4)] {
            for integrator in [Integrator::default(), Integrator::Rk4 { step: 1e-3 }] {
                let tr = integrate(oscillators, y0_osc(), &opts(duration, dt, integrator)).unwrap();
                let n = (duration / dt).round() as usize;
                assert_eq!(tr.t.len(), n + 1);
                assert_eq!(tr.y.len(), n + 1);
                assert_eq!(tr.t[0], 0.0);
                assert_eq!(tr.y[0], y0_osc());
                assert_eq!(*tr.t.last().unwrap(), duration);
                for (k, &t) in tr.t.iter().enumerate().take(n) {
                    assert_eq!(t, k as f64 * dt);
                }
            }
        }
    }

    #[test]
    fn output_grid_with_a_shorter_last_interval() {
        // 1.0 / 0.3: samples 0, 0.3, 0.6, 0.9 and then exactly 1.0.
        let tr = integrate(
            oscillators,
            y0_osc(),
            &opts(1.0, 0.3, Integrator::default()),
        )
        .unwrap();
        assert_eq!(tr.t, vec![0.0, 0.3, 0.6, 0.3 * 3.0, 1.0]);
        let err = max_abs(&(tr.y[4] - oscillators_exact(1.0, &y0_osc())));
        assert!(err < 1e-8);
    }

    /// Two pendulums coupled by a spring: strongly nonlinear at these
    /// amplitudes and conservative, with energy
    /// `½(ω1² + ω2²) + (1 − cos θ1) + (1 − cos θ2) + ½k(θ1 − θ2)²`.
    const K_SPRING: f64 = 0.7;

    fn pendulums(_t: f64, y: &State) -> State {
        let c = K_SPRING * (y[0] - y[1]);
        State::new(y[2], y[3], -y[0].sin() - c, -y[1].sin() + c)
    }

    fn pendulum_energy(y: &State) -> f64 {
        0.5 * (y[2] * y[2] + y[3] * y[3])
            + (1.0 - y[0].cos())
            + (1.0 - y[1].cos())
            + 0.5 * K_SPRING * (y[0] - y[1]).powi(2)
    }

    #[test]
    fn dp45_conserves_energy_and_agrees_with_rk4_on_a_nonlinear_system() {
        let y0 = State::new(2.5, -1.0, 0.0, 0.8);
        let e0 = pendulum_energy(&y0);
        let dp = integrate(pendulums, y0, &opts(3.0, 0.001, Integrator::default())).unwrap();
        let drift =
            dp.y.iter()
                .map(|y| (pendulum_energy(y) - e0).abs())
                .fold(0.0, f64::max);
        assert!(drift < 1e-8, "energy drift {drift:e}");
        let rk = integrate(
            pendulums,
            y0,
            &opts(3.0, 0.001, Integrator::Rk4 { step: 1e-4 }),
        )
        .unwrap();
        assert_eq!(rk.t, dp.t);
        let diff =
            dp.y.iter()
                .zip(&rk.y)
                .map(|(a, b)| max_abs(&(a - b)))
                .fold(0.0, f64::max);
        assert!(diff < 1e-6, "DP45 vs RK4 difference {diff:e}");
        // The motion is not small: the first angle swings through a wide range.
        let (lo, hi) = dp.y.iter().fold((f64::MAX, f64::MIN), |(lo, hi), y| {
            (lo.min(y[0]), hi.max(y[0]))
        });
        assert!(hi - lo > 3.0);
    }

    #[test]
    fn invalid_durations_are_rejected() {
        for d in [0.0, -1.0, 61.0, f64::NAN, f64::INFINITY] {
            let err = integrate(
                oscillators,
                y0_osc(),
                &opts(d, 0.001, Integrator::default()),
            );
            match err {
                Err(IntegrationError::Duration { value, max }) => {
                    assert!(value.to_bits() == d.to_bits());
                    assert_eq!(max, 60.0);
                }
                other => panic!("duration {d}: {other:?}"),
            }
        }
        // The bounds themselves are accepted.
        assert!(
            integrate(
                oscillators,
                y0_osc(),
                &opts(60.0, 0.01, Integrator::default())
            )
            .is_ok()
        );
    }

    #[test]
    fn invalid_output_steps_are_rejected() {
        for dt in [1e-5, 0.0, -0.1, 3.5, f64::NAN] {
            let err = integrate(oscillators, y0_osc(), &opts(3.0, dt, Integrator::default()));
            assert!(
                matches!(err, Err(IntegrationError::OutputStep { min, max, .. }) if min == 1e-4 && max == 3.0),
                "dt {dt}: {err:?}"
            );
        }
    }

    #[test]
    fn too_many_samples_are_rejected() {
        let err = integrate(
            oscillators,
            y0_osc(),
            &opts(60.0, 1e-4, Integrator::default()),
        );
        assert_eq!(
            err,
            Err(IntegrationError::TooManySamples {
                samples: 600_001,
                limit: 100_001
            })
        );
        // Exactly at the limit is fine.
        let tr = integrate(
            oscillators,
            y0_osc(),
            &opts(10.0, 1e-4, Integrator::default()),
        )
        .unwrap();
        assert_eq!(tr.t.len(), 100_001);
    }

    #[test]
    fn invalid_tolerances_steps_and_initial_states_are_rejected() {
        let dp = |rtol, atol| Integrator::DormandPrince45 { rtol, atol };
        for rtol in [0.0, 1e-16, 2.0, f64::NAN] {
            let err = integrate(oscillators, y0_osc(), &opts(1.0, 0.01, dp(rtol, 1e-12)));
            assert!(
                matches!(err, Err(IntegrationError::RelativeTolerance { .. })),
                "{err:?}"
            );
        }
        for atol in [0.0, -1e-9, f64::INFINITY] {
            let err = integrate(oscillators, y0_osc(), &opts(1.0, 0.01, dp(1e-9, atol)));
            assert!(
                matches!(err, Err(IntegrationError::AbsoluteTolerance { .. })),
                "{err:?}"
            );
        }
        for step in [0.0, -1e-3, 1.5, f64::NAN] {
            let err = integrate(
                oscillators,
                y0_osc(),
                &opts(1.0, 0.01, Integrator::Rk4 { step }),
            );
            assert!(
                matches!(err, Err(IntegrationError::FixedStep { max, .. }) if max == 1.0),
                "{err:?}"
            );
        }
        let o = SimOptions {
            max_steps: 0,
            ..SimOptions::default()
        };
        assert_eq!(
            integrate(oscillators, y0_osc(), &o),
            Err(IntegrationError::MaxSteps { value: 0, min: 1 })
        );
        let bad = State::new(0.0, 0.0, f64::INFINITY, 0.0);
        assert!(matches!(
            integrate(oscillators, bad, &SimOptions::default()),
            Err(IntegrationError::InitialState { index: 2, .. })
        ));
    }

    #[test]
    fn nan_derivative_is_reported_where_it_appears() {
        let nan_after_one = |t: f64, y: &State| {
            if t > 1.0 {
                State::repeat(f64::NAN)
            } else {
                oscillators(t, y)
            }
        };
        for integrator in [Integrator::default(), Integrator::Rk4 { step: 1e-3 }] {
            match integrate(nan_after_one, y0_osc(), &opts(3.0, 0.01, integrator)) {
                Err(IntegrationError::NonFinite { t }) => assert!(t > 1.0 && t < 1.01, "t = {t}"),
                other => panic!("{integrator:?}: {other:?}"),
            }
        }
        let always_nan = |_t: f64, _y: &State| State::repeat(f64::NAN);
        assert_eq!(
            integrate(always_nan, y0_osc(), &SimOptions::default()),
            Err(IntegrationError::NonFinite { t: 0.0 })
        );
    }

    #[test]
    fn step_budget_is_enforced() {
        let o = SimOptions {
            max_steps: 20,
            ..opts(3.0, 0.01, Integrator::default())
        };
        match integrate(oscillators, y0_osc(), &o) {
            Err(IntegrationError::StepLimit { limit: 20, t }) => assert!(t > 0.0 && t < 3.0),
            other => panic!("{other:?}"),
        }
        let o = SimOptions {
            max_steps: 100,
            ..opts(3.0, 0.01, Integrator::Rk4 { step: 1e-3 })
        };
        match integrate(oscillators, y0_osc(), &o) {
            Err(IntegrationError::StepLimit { limit: 100, t }) => assert!((t - 0.1).abs() < 1e-12),
            other => panic!("{other:?}"),
        }
    }
}
