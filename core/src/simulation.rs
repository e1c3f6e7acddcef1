//! Time integration of the arm's forward dynamics (design.md §5).
//!
//! The equation of motion Eq. (9), `τ = M(θ) θ̈ + h(θ, θ̇) + D θ̇`, with the
//! constant muscle input of Eqs. (10)–(11) is a smooth first-order system in the
//! state `[θ1, θ2, θ̇1, θ̇2]`. This module integrates any such system
//! `ẏ = f(t, y)`:
//!
//! * [`Integrator::DormandPrince45`] — the adaptive explicit Runge–Kutta pair of
//!   Dormand and Prince (order 5 with an embedded order-4 error estimate, FSAL),
//!   with Hairer's PI step-size controller and Shampine's 4th-order continuous
//!   extension, so that output samples land exactly on the requested grid
//!   without constraining the step sizes;
//! * [`Integrator::Rk4`] — classical fixed-step Runge–Kutta, resampled to the
//!   output grid by cubic Hermite interpolation, kept as an independent second
//!   solver for cross-checks.
//!
//! [`dynamics`] and [`simulate`] apply them to the arm under a constant
//! tension; [`energy`] and [`dissipation`] give the energy balance
//! `d/dt (½θ̇ᵀMθ̇ + P) = −θ̇ᵀDθ̇` that checks the model end to end.
//!
//! Every input is validated and every failure is a [`SimError`]; nothing here
//! panics.

use nalgebra::{Matrix2, SVector, Vector2, Vector6};
use thiserror::Error;

use crate::arm::{Arm, Pose};
use crate::muscles::Arrangement;
use crate::potential::PotentialField;

/// Arm state `[θ1, θ2, θ̇1, θ̇2]` (rad, rad/s).
pub type State = SVector<f64, 4>;

/// Longest simulated horizon \[s\]; bounds the work of one request.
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

impl Default for SimOptions {
    /// 5 s horizon (design.md §7: long enough to judge 5% settling under the
    /// conventional input), 1 ms output step, Dormand–Prince 5(4) with
    /// `rtol = 1e-9`, `atol = 1e-12`, at most 2 000 000 steps.
    fn default() -> Self {
        SimOptions {
            duration: 5.0,
            dt: 0.001,
            integrator: Integrator::default(),
            max_steps: DEFAULT_MAX_STEPS,
        }
    }
}

/// Result of an integration.
#[derive(Debug, Clone, PartialEq)]
pub struct Trajectory {
    /// Output times: `0`, `dt`, `2dt`, …, exactly `duration` last.
    pub t: Vec<f64>,
    /// State at each output time.
    pub y: Vec<State>,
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
pub enum SimError {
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
        /// Index of the component in `[θ1, θ2, θ̇1, θ̇2]`.
        index: usize,
        /// Its value.
        value: f64,
    },
    /// A component of the muscle tension is not finite.
    #[error("tension of muscle {index} is not finite ({value})")]
    Tension {
        /// Index of the muscle (0 = m1).
        index: usize,
        /// Its value \[N\].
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
/// The options are validated first (see [`SimError`] for every limit); a
/// derivative that is not finite is an error (the adaptive integrator first
/// retries with smaller steps, since an over-long trial step can leave the
/// region where `f` is defined).
pub fn integrate<F: FnMut(f64, &State) -> State>(
    f: F,
    y0: State,
    opts: &SimOptions,
) -> Result<Trajectory, SimError> {
    let grid = Grid::new(opts.duration, opts.dt)?;
    if opts.max_steps < 1 {
        return Err(SimError::MaxSteps {
            value: opts.max_steps,
            min: 1,
        });
    }
    if let Some((index, &value)) = y0.iter().enumerate().find(|(_, v)| !v.is_finite()) {
        return Err(SimError::InitialState { index, value });
    }
    match opts.integrator {
        Integrator::DormandPrince45 { rtol, atol } => {
            if !(MIN_RTOL..=1.0).contains(&rtol) {
                return Err(SimError::RelativeTolerance {
                    value: rtol,
                    min: MIN_RTOL,
                    max: 1.0,
                });
            }
            if !(atol.is_finite() && atol > 0.0) {
                return Err(SimError::AbsoluteTolerance { value: atol });
            }
            dormand_prince(f, y0, &grid, rtol, atol, opts.max_steps)
        }
        Integrator::Rk4 { step } => {
            if !(step.is_finite() && step > 0.0 && step <= opts.duration) {
                return Err(SimError::FixedStep {
                    value: step,
                    max: opts.duration,
                });
            }
            rk4(f, y0, &grid, step, opts.max_steps)
        }
    }
}

/// Forward dynamics of Eq. (9) with the joint torque `τ = W(θ)α` of Eq. (3)
/// and a constant tension `α` (the step input `α = v` of Eqs. 10–11):
/// `θ̈ = M(θ)⁻¹ (W(θ)α − h(θ, θ̇) − Dθ̇)`, as a first-order system in
/// `[θ, θ̇]`.
///
/// `M` is solved in closed form (2×2). For a degenerate arm whose `M` is
/// singular (zero inertia and zero centre-of-gravity offset) the derivative
/// is non-finite, which [`integrate`] reports as [`SimError::NonFinite`].
pub fn dynamics<'a>(
    arm: &'a Arm,
    muscles: &'a Arrangement,
    tension: Vector6<f64>,
) -> impl Fn(f64, &State) -> State + 'a {
    let damping = arm.damping();
    move |_t, y| {
        let theta = Vector2::new(y[0], y[1]);
        let theta_dot = Vector2::new(y[2], y[3]);
        // One set of sines and cosines for M, h and W (most of the cost).
        let pose = Pose::new(&theta);
        let m = arm.mass_matrix_at(&pose);
        let rhs = muscles.torque_at(arm, &pose, &tension)
            - arm.velocity_terms_at(&pose, &theta_dot)
            - damping * theta_dot;
        let acc = accelerations(&m, &rhs);
        State::new(theta_dot[0], theta_dot[1], acc[0], acc[1])
    }
}

/// `θ̈ = M⁻¹ rhs` of Eq. (9) by Cramer's rule: exact for the symmetric 2×2
/// `M`, no allocation; NaN when `M` is singular.
fn accelerations(m: &Matrix2<f64>, rhs: &Vector2<f64>) -> Vector2<f64> {
    let det = m[(0, 0)] * m[(1, 1)] - m[(0, 1)] * m[(1, 0)];
    if det > 0.0 {
        Vector2::new(
            (m[(1, 1)] * rhs[0] - m[(0, 1)] * rhs[1]) / det,
            (m[(0, 0)] * rhs[1] - m[(1, 0)] * rhs[0]) / det,
        )
    } else {
        Vector2::repeat(f64::NAN)
    }
}

/// Simulates the arm from rest at `theta0` under the constant muscle tension
/// `tension` (Eqs. 9–11), sampled on the output grid of `opts`.
///
/// The arm and arrangement are taken as given (validate them with
/// `Arm::validate` / `Arrangement::validate` first); a non-finite `theta0`
/// or `tension` is refused.
pub fn simulate(
    arm: &Arm,
    muscles: &Arrangement,
    tension: &Vector6<f64>,
    theta0: Vector2<f64>,
    opts: &SimOptions,
) -> Result<Trajectory, SimError> {
    if let Some((index, &value)) = tension.iter().enumerate().find(|(_, v)| !v.is_finite()) {
        return Err(SimError::Tension { index, value });
    }
    let y0 = State::new(theta0[0], theta0[1], 0.0, 0.0);
    integrate(dynamics(arm, muscles, *tension), y0, opts)
}

/// Mechanical energy at `state`: kinetic energy `½θ̇ᵀM(θ)θ̇` plus the
/// potential `P(θ)` of Eq. (14) \[J\].
///
/// With a constant tension `α`, `τ = Wα = −∇(qᵀα)` (Eqs. 2–3), so when
/// `field` is the potential of the simulated tension (`PotentialField::new`
/// with `v = α`) the equation of motion (9) gives the energy balance
/// `d/dt energy = −θ̇ᵀDθ̇` ([`dissipation`]); a field of another tension does
/// not satisfy it.
pub fn energy(arm: &Arm, field: &PotentialField<'_>, state: &State) -> f64 {
    let theta = Vector2::new(state[0], state[1]);
    let theta_dot = Vector2::new(state[2], state[3]);
    arm.kinetic_energy(&theta, &theta_dot) + field.at(&theta)
}

/// Power dissipated by the joint viscosity at `state`, `θ̇ᵀDθ̇` \[W\] (Eq. 9's
/// `Dθ̇` term): the rate at which [`energy`] decreases.
pub fn dissipation(arm: &Arm, state: &State) -> f64 {
    let theta_dot = Vector2::new(state[2], state[3]);
    theta_dot.dot(&(arm.damping() * theta_dot))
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

/// The output grid `t_k = k·dt` (`k < n`), `t_n = duration`.
struct Grid {
    duration: f64,
    dt: f64,
    /// Number of intervals; the grid has `n + 1` samples.
    n: usize,
}

impl Grid {
    fn new(duration: f64, dt: f64) -> Result<Self, SimError> {
        if !(duration.is_finite() && duration > 0.0 && duration <= MAX_DURATION) {
            return Err(SimError::Duration {
                value: duration,
                max: MAX_DURATION,
            });
        }
        if !(dt.is_finite() && dt >= MIN_DT && dt <= duration) {
            return Err(SimError::OutputStep {
                value: dt,
                min: MIN_DT,
                max: duration,
            });
        }
        // duration ≤ 60 and dt ≥ 1e-4 keep the count far below 1e15.
        let n = whole_intervals(duration, dt).unwrap_or(usize::MAX - 1);
        if n + 1 > MAX_SAMPLES {
            return Err(SimError::TooManySamples {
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
struct Output<'g> {
    grid: &'g Grid,
    t: Vec<f64>,
    y: Vec<State>,
}

impl<'g> Output<'g> {
    fn new(grid: &'g Grid, y0: State) -> Self {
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
    fn fill(&mut self, t_new: f64, y_new: &State, mut interp: impl FnMut(f64) -> State) {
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

    fn finish(self, steps: usize, rejected: usize, evaluations: usize) -> Trajectory {
        Trajectory {
            t: self.t,
            y: self.y,
            steps,
            rejected,
            evaluations,
        }
    }
}

fn is_finite(y: &State) -> bool {
    y.iter().all(|v| v.is_finite())
}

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
fn error_norm(err: &State, y: &State, y_new: &State, rtol: f64, atol: f64) -> f64 {
    let mut sum = 0.0;
    for i in 0..4 {
        let sk = atol + rtol * y[i].abs().max(y_new[i].abs());
        let r = err[i] / sk;
        sum += r * r;
    }
    (sum / 4.0).sqrt()
}

/// Initial step of Hairer's `hinit`: a first guess from `|y|/|f|`, refined by
/// an estimate of the second derivative so that the first step's local error
/// is near the tolerance.
fn initial_step<F: FnMut(f64, &State) -> State>(
    f: &mut F,
    y0: &State,
    f0: &State,
    rtol: f64,
    atol: f64,
    hmax: f64,
    evaluations: &mut usize,
) -> f64 {
    let (mut dnf, mut dny) = (0.0, 0.0);
    for i in 0..4 {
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
    for i in 0..4 {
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

fn dormand_prince<F: FnMut(f64, &State) -> State>(
    mut f: F,
    y0: State,
    grid: &Grid,
    rtol: f64,
    atol: f64,
    max_steps: usize,
) -> Result<Trajectory, SimError> {
    let t_end = grid.duration;
    let hmax = t_end;
    let mut out = Output::new(grid, y0);
    let mut evaluations = 1;
    let mut k1 = f(0.0, &y0);
    if !is_finite(&k1) {
        return Err(SimError::NonFinite { t: 0.0 });
    }
    let mut h = initial_step(&mut f, &y0, &k1, rtol, atol, hmax, &mut evaluations);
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
            return Err(SimError::StepLimit {
                limit: max_steps,
                t,
            });
        }
        if h.is_nan() || h <= 10.0 * f64::EPSILON * t.abs().max(1.0) {
            return Err(match non_finite_at {
                Some(t) => SimError::NonFinite { t },
                None => SimError::StepSizeUnderflow { t, h },
            });
        }
        attempts += 1;
        // Stretch the step by up to 1% to reach the end rather than leave a
        // sliver; the last step ends exactly at `t_end`.
        let last = t + 1.01 * h >= t_end;
        if last {
            h = t_end - t;
        }
        let t_new = if last { t_end } else { t + h };

        let Some(stages) = dp_stages(&mut f, t, &y, &k1, h, &mut evaluations) else {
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
struct DenseStep {
    t: f64,
    h: f64,
    y: State,
    ydiff: State,
    bspl: State,
    r4: State,
    r5: State,
}

impl DenseStep {
    /// `k = [k3, k4, k5, k6, k7]` of the step.
    fn new(t: f64, h: f64, y: &State, y_new: &State, k1: &State, k: &[State; 5]) -> Self {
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

    fn at(&self, s: f64) -> State {
        let th = (s - self.t) / self.h;
        let th1 = 1.0 - th;
        self.y + (self.ydiff + (self.bspl + (self.r4 + self.r5 * th1) * th) * th1) * th
    }
}

/// Stages 2–7 of one Dormand–Prince step from `(t, y)` with `k1 = f(t, y)`:
/// returns `[k3, k4, k5, k6, y_new, k7]` (`k2` has weight zero in the
/// solution, the error estimate and the dense output), or `None` as soon as a
/// stage or the new state is not finite.
fn dp_stages<F: FnMut(f64, &State) -> State>(
    f: &mut F,
    t: f64,
    y: &State,
    k1: &State,
    h: f64,
    evaluations: &mut usize,
) -> Option<[State; 6]> {
    let mut eval = |s: f64, ys: State| {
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

fn rk4<F: FnMut(f64, &State) -> State>(
    mut f: F,
    y0: State,
    grid: &Grid,
    step: f64,
    max_steps: usize,
) -> Result<Trajectory, SimError> {
    let t_end = grid.duration;
    // `step ≤ duration` (validated), so the count is at least 1 and at most
    // duration / step; `None` only for absurdly small steps.
    let n_steps = whole_intervals(t_end, step).unwrap_or(usize::MAX);
    let h = t_end / n_steps as f64;
    if n_steps > max_steps {
        return Err(SimError::StepLimit {
            limit: max_steps,
            t: max_steps as f64 * h,
        });
    }
    let mut out = Output::new(grid, y0);
    let mut evaluations = 1;
    let mut y = y0;
    let mut f0 = f(0.0, &y0);
    if !is_finite(&f0) {
        return Err(SimError::NonFinite { t: 0.0 });
    }
    let mut eval = |s: f64, ys: &State, evaluations: &mut usize| {
        *evaluations += 1;
        let k = f(s, ys);
        if is_finite(&k) && is_finite(ys) {
            Ok(k)
        } else {
            Err(SimError::NonFinite { t: s })
        }
    };
    for i in 0..n_steps {
        let t = i as f64 * h;
        let t_new = if i + 1 == n_steps {
            t_end
        } else {
            (i + 1) as f64 * h
        };
        let k1 = f0;
        let k2 = eval(t + 0.5 * h, &(y + k1 * (0.5 * h)), &mut evaluations)?;
        let k3 = eval(t + 0.5 * h, &(y + k2 * (0.5 * h)), &mut evaluations)?;
        let k4 = eval(t + h, &(y + k3 * h), &mut evaluations)?;
        let y_new = y + (k1 + (k2 + k3) * 2.0 + k4) * (h / 6.0);
        // f at the new point: the Hermite end slope and the next step's k1.
        let f_new = eval(t_new, &y_new, &mut evaluations)?;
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
    Ok(out.finish(n_steps, 0, evaluations))
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    /// Two uncoupled oscillators `ẍ_i + 2ζ_i ω_i ẋ_i + ω_i² x_i = 0` in the
    /// 4-state form `[x1, x2, ẋ1, ẋ2]`: (ω, ζ) = (2π·0.8, 0) and (3, 0.1).
    const OSC: [(f64, f64); 2] = [(2.0 * PI * 0.8, 0.0), (3.0, 0.1)];

    fn oscillators(_t: f64, y: &State) -> State {
        let mut d = State::zeros();
        for (i, (w, z)) in OSC.iter().enumerate() {
            d[i] = y[i + 2];
            d[i + 2] = -w * w * y[i] - 2.0 * z * w * y[i + 2];
        }
        d
    }

    /// Closed-form underdamped solution of the oscillators from `y0`.
    fn oscillators_exact(t: f64, y0: &State) -> State {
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

    fn y0_osc() -> State {
        State::new(0.7, -0.3, 0.2, 1.1)
    }

    fn opts(duration: f64, dt: f64, integrator: Integrator) -> SimOptions {
        SimOptions {
            duration,
            dt,
            integrator,
            ..SimOptions::default()
        }
    }

    fn max_abs(a: &State) -> f64 {
        a.amax()
    }

    #[test]
    fn defaults_are_documented_values() {
        let o = SimOptions::default();
        assert_eq!(o.duration, 5.0);
        assert_eq!(o.dt, 0.001);
        assert_eq!(o.max_steps, DEFAULT_MAX_STEPS);
        assert_eq!(
            o.integrator,
            Integrator::DormandPrince45 {
                rtol: 1e-9,
                atol: 1e-12
            }
        );
    }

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
                Err(SimError::Duration { value, max }) => {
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
                matches!(err, Err(SimError::OutputStep { min, max, .. }) if min == 1e-4 && max == 3.0),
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
            Err(SimError::TooManySamples {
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
                matches!(err, Err(SimError::RelativeTolerance { .. })),
                "{err:?}"
            );
        }
        for atol in [0.0, -1e-9, f64::INFINITY] {
            let err = integrate(oscillators, y0_osc(), &opts(1.0, 0.01, dp(1e-9, atol)));
            assert!(
                matches!(err, Err(SimError::AbsoluteTolerance { .. })),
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
                matches!(err, Err(SimError::FixedStep { max, .. }) if max == 1.0),
                "{err:?}"
            );
        }
        let o = SimOptions {
            max_steps: 0,
            ..SimOptions::default()
        };
        assert_eq!(
            integrate(oscillators, y0_osc(), &o),
            Err(SimError::MaxSteps { value: 0, min: 1 })
        );
        let bad = State::new(0.0, 0.0, f64::INFINITY, 0.0);
        assert!(matches!(
            integrate(oscillators, bad, &SimOptions::default()),
            Err(SimError::InitialState { index: 2, .. })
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
                Err(SimError::NonFinite { t }) => assert!(t > 1.0 && t < 1.01, "t = {t}"),
                other => panic!("{integrator:?}: {other:?}"),
            }
        }
        let always_nan = |_t: f64, _y: &State| State::repeat(f64::NAN);
        assert_eq!(
            integrate(always_nan, y0_osc(), &SimOptions::default()),
            Err(SimError::NonFinite { t: 0.0 })
        );
    }

    #[test]
    fn step_budget_is_enforced() {
        let o = SimOptions {
            max_steps: 20,
            ..opts(3.0, 0.01, Integrator::default())
        };
        match integrate(oscillators, y0_osc(), &o) {
            Err(SimError::StepLimit { limit: 20, t }) => assert!(t > 0.0 && t < 3.0),
            other => panic!("{other:?}"),
        }
        let o = SimOptions {
            max_steps: 100,
            ..opts(3.0, 0.01, Integrator::Rk4 { step: 1e-3 })
        };
        match integrate(oscillators, y0_osc(), &o) {
            Err(SimError::StepLimit { limit: 100, t }) => assert!((t - 0.1).abs() < 1e-12),
            other => panic!("{other:?}"),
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
            Err(SimError::StepSizeUnderflow { t, h }) => {
                assert!((t - 1.0).abs() < 1e-6, "t = {t}");
                assert!(h < 1e-14, "h = {h}");
            }
            other => panic!("{other:?}"),
        }
    }
}

#[cfg(test)]
mod arm_tests {
    use super::*;
    use crate::arm::ElbowBranch;
    use crate::internal_force::{NullSpace, conventional_k_e};
    use crate::path_metrics::path_metrics;
    use crate::trajectory::CubicPath;

    /// The paper's arm and default arrangement, Fig. 4's start and goal, and
    /// the conventional input `v = N(θd)·50·1` (Eq. 28).
    struct Setup {
        arm: Arm,
        muscles: Arrangement,
        x0: Vector2<f64>,
        xf: Vector2<f64>,
        theta0: Vector2<f64>,
        theta_d: Vector2<f64>,
        v: Vector6<f64>,
    }

    fn fig4() -> Setup {
        let arm = Arm::paper();
        let muscles = Arrangement::paper(arm.links[0].length);
        let x0 = Vector2::new(0.2, 0.4);
        let xf = Vector2::new(-0.2, 0.2);
        let theta0 = arm.inverse(&x0, ElbowBranch::Positive).unwrap();
        let theta_d = arm.inverse(&xf, ElbowBranch::Positive).unwrap();
        let v = NullSpace::at(&muscles.moment_arms(&arm, &theta_d), &theta_d)
            .unwrap()
            .internal_force(&conventional_k_e());
        Setup {
            arm,
            muscles,
            x0,
            xf,
            theta0,
            theta_d,
            v,
        }
    }

    fn end_point(arm: &Arm, y: &State) -> Vector2<f64> {
        arm.forward(&Vector2::new(y[0], y[1]))
    }

    #[test]
    fn energy_balance_holds_along_the_motion() {
        // E(t) + ∫₀ᵗ θ̇ᵀDθ̇ dt = E(0): a check of M, h, D, W and q against each
        // other (W = −(∂q/∂θ)ᵀ, h from M) and of the integrator. The
        // dissipation integral is Simpson's rule on the 1e-4 s dense output
        // (quadrature error ~1e-13 here), checked at every even sample.
        let s = fig4();
        let field = PotentialField::new(&s.arm, &s.muscles, &s.theta_d, s.v);
        let opts = SimOptions {
            duration: 3.0,
            dt: 1e-4,
            ..SimOptions::default()
        };
        let tr = simulate(&s.arm, &s.muscles, &s.v, s.theta0, &opts).unwrap();
        let e: Vec<f64> = tr.y.iter().map(|y| energy(&s.arm, &field, y)).collect();
        let p: Vec<f64> = tr.y.iter().map(|y| dissipation(&s.arm, y)).collect();
        let h = opts.dt;
        let mut dissipated = 0.0;
        let mut worst: f64 = 0.0;
        for k in (2..tr.y.len()).step_by(2) {
            dissipated += h / 3.0 * (p[k - 2] + 4.0 * p[k - 1] + p[k]);
            worst = worst.max((e[k] + dissipated - e[0]).abs());
        }
        assert!(worst < 1e-7, "energy balance error {worst:e}");
        // Not vacuous: most of the initial energy is dissipated.
        assert!(
            e[0] > 0.1 && e[e.len() - 1] < 0.1 * e[0],
            "E: {} → {}",
            e[0],
            e[e.len() - 1]
        );
        assert!((e[0] - e[e.len() - 1] - dissipated).abs() < 1e-7);
    }

    #[test]
    fn energy_balance_fails_for_a_mismatched_potential() {
        // The identity is specific to the simulated tension: with the field of
        // a different internal force it is violated by far more than 1e-7.
        let s = fig4();
        let other = s.v * 1.1;
        let field = PotentialField::new(&s.arm, &s.muscles, &s.theta_d, other);
        let opts = SimOptions {
            duration: 1.0,
            dt: 1e-3,
            ..SimOptions::default()
        };
        let tr = simulate(&s.arm, &s.muscles, &s.v, s.theta0, &opts).unwrap();
        let e0 = energy(&s.arm, &field, &tr.y[0]);
        let mut dissipated = 0.0;
        let mut worst: f64 = 0.0;
        for k in (2..tr.y.len()).step_by(2) {
            let pk = |i: usize| dissipation(&s.arm, &tr.y[i]);
            dissipated += opts.dt / 3.0 * (pk(k - 2) + 4.0 * pk(k - 1) + pk(k));
            worst = worst.max((energy(&s.arm, &field, &tr.y[k]) + dissipated - e0).abs());
        }
        assert!(worst > 1e-3, "{worst:e}");
    }

    #[test]
    fn rk4_and_dp45_agree_on_the_arm() {
        let s = fig4();
        let run = |integrator| {
            let opts = SimOptions {
                duration: 3.0,
                dt: 1e-3,
                integrator,
                ..SimOptions::default()
            };
            simulate(&s.arm, &s.muscles, &s.v, s.theta0, &opts).unwrap()
        };
        let dp = run(Integrator::default());
        let rk = run(Integrator::Rk4 { step: 1e-4 });
        let gap = (end_point(&s.arm, dp.y.last().unwrap())
            - end_point(&s.arm, rk.y.last().unwrap()))
        .norm();
        assert!(gap < 1e-6, "end-point gap {gap:e} m");
        let worst =
            dp.y.iter()
                .zip(&rk.y)
                .map(|(a, b)| (end_point(&s.arm, a) - end_point(&s.arm, b)).norm())
                .fold(0.0, f64::max);
        assert!(worst < 1e-6, "largest gap along the path {worst:e} m");
    }

    #[test]
    fn conventional_input_converges_to_the_goal() {
        let s = fig4();
        let opts = SimOptions {
            duration: 10.0,
            dt: 1e-3,
            ..SimOptions::default()
        };
        let tr = simulate(&s.arm, &s.muscles, &s.v, s.theta0, &opts).unwrap();
        // Starts at rest at x0.
        assert!((end_point(&s.arm, &tr.y[0]) - s.x0).norm() < 1e-12);
        assert_eq!((tr.y[0][2], tr.y[0][3]), (0.0, 0.0));
        let x: Vec<_> = tr.y.iter().map(|y| end_point(&s.arm, y)).collect();
        let desired = CubicPath {
            start: s.x0,
            goal: s.xf,
            arrival_time: 0.5,
        };
        let m = path_metrics(&tr.t, &x, s.x0, s.xf, |t| desired.position(t), 1e-3).unwrap();
        assert!(m.final_error < 1e-3, "final error {} m", m.final_error);
        assert!(m.converged);
        // design.md §2 for the default arrangement under `k_e = 50·1`: 5%
        // settling within 1.6–2.9 s, and Fig. 4's conventional bulge ≈ 65 mm.
        let settle = m.settling_time.unwrap();
        assert!((1.6..2.9).contains(&settle), "settling time {settle} s");
        assert!(
            (0.060..0.070).contains(&m.max_deviation),
            "max deviation {} m",
            m.max_deviation
        );
        // And comes to rest: the joint velocities have died out.
        let last = tr.y.last().unwrap();
        assert!(last[2].abs() < 1e-3 && last[3].abs() < 1e-3);
    }

    /// The right-hand side as it was before the shared [`Pose`] and the
    /// fused `τ = Wα` (issue 8): `M`, `h` and `W` from the verbatim per-call
    /// formulas, `W` built whole and multiplied by the tension.
    fn reference_dynamics<'a>(
        arm: &'a Arm,
        muscles: &'a Arrangement,
        tension: Vector6<f64>,
    ) -> impl Fn(f64, &State) -> State + 'a {
        use crate::arm::tests::per_call;
        use crate::muscles::tests::per_point;
        let damping = arm.damping();
        move |_t, y| {
            let theta = Vector2::new(y[0], y[1]);
            let theta_dot = Vector2::new(y[2], y[3]);
            let m = per_call::mass_matrix(arm, &theta);
            let rhs = per_point::moment_arms(muscles, arm, &theta) * tension
                - per_call::velocity_terms(arm, &theta, &theta_dot)
                - damping * theta_dot;
            // The solve for θ̈ did not change; only M, h and Wα are the reference.
            let acc = accelerations(&m, &rhs);
            State::new(theta_dot[0], theta_dot[1], acc[0], acc[1])
        }
    }

    #[test]
    fn fast_dynamics_reproduce_the_reference_trajectory() {
        // Issue 8: optimisations may change results by at most 1e-12
        // relative. The shared trigonometry and the fused torque make the
        // same floating-point operations as the reference, so the whole 3 s
        // Fig. 4 run (shaped and conventional tension) is identical to the
        // bit: same steps, same rejections, same samples.
        let s = fig4();
        let mut request = crate::scenarios::get("fig4").unwrap();
        request.simulate = Some(musculoplan_api::Simulate::Enabled(false));
        let shaped = Vector6::from(crate::planner::plan(&request).unwrap().tension);
        let opts = SimOptions {
            duration: 3.0,
            dt: 1e-3,
            ..SimOptions::default()
        };
        let y0 = State::new(s.theta0[0], s.theta0[1], 0.0, 0.0);
        for tension in [shaped, s.v] {
            let fast = simulate(&s.arm, &s.muscles, &tension, s.theta0, &opts).unwrap();
            let reference =
                integrate(reference_dynamics(&s.arm, &s.muscles, tension), y0, &opts).unwrap();
            assert_eq!(
                (fast.steps, fast.rejected, fast.evaluations),
                (reference.steps, reference.rejected, reference.evaluations)
            );
            assert_eq!(fast.t, reference.t);
            let worst = fast
                .y
                .iter()
                .zip(&reference.y)
                .map(|(a, b)| (a - b).amax() / b.amax())
                .fold(0.0, f64::max);
            assert!(worst <= 1e-12, "largest relative difference {worst:e}");
            assert_eq!(fast.y, reference.y);
            // The right-hand side itself at every sampled state (moving, so
            // `h` and `Dθ̇` are exercised too), to the bit.
            let f = dynamics(&s.arm, &s.muscles, tension);
            let g = reference_dynamics(&s.arm, &s.muscles, tension);
            for y in &fast.y {
                let (a, b) = (f(0.0, y), g(0.0, y));
                assert!(
                    a.iter().zip(&b).all(|(p, q)| p.to_bits() == q.to_bits()),
                    "{a} vs {b}"
                );
            }
            // Not vacuous: the arm moves through the whole Fig. 4 path (into
            // the 5% band around the goal).
            let left = (end_point(&s.arm, fast.y.last().unwrap()) - s.xf).norm();
            assert!(left < 0.05 * (s.xf - s.x0).norm(), "{left} m from the goal");
        }
    }

    #[test]
    fn zero_tension_from_rest_stays_at_rest() {
        // Without tension and from rest nothing moves (no gravity, Eq. 9).
        let s = fig4();
        let tr = simulate(
            &s.arm,
            &s.muscles,
            &Vector6::zeros(),
            s.theta0,
            &SimOptions::default(),
        )
        .unwrap();
        for y in &tr.y {
            assert_eq!(*y, tr.y[0]);
        }
    }

    #[test]
    fn non_finite_inputs_are_refused() {
        let s = fig4();
        let mut bad = s.v;
        bad[4] = f64::NAN;
        assert!(matches!(
            simulate(&s.arm, &s.muscles, &bad, s.theta0, &SimOptions::default()),
            Err(SimError::Tension { index: 4, .. })
        ));
        assert!(matches!(
            simulate(
                &s.arm,
                &s.muscles,
                &s.v,
                Vector2::new(f64::INFINITY, 0.0),
                &SimOptions::default()
            ),
            Err(SimError::InitialState { index: 0, .. })
        ));
    }
}
