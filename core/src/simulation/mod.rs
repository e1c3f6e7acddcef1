//! Time integration of the arm's forward dynamics (docs/model.md §14).
//!
//! The equation of motion Eq. (9), `τ = M(θ) θ̈ + h(θ, θ̇) + D θ̇`, with the
//! constant muscle input of Eqs. (10)–(11) is a smooth first-order system in the
//! state `[θ1, θ2, θ̇1, θ̇2]` ([`dynamics`]). [`simulate`] integrates it from
//! rest with one of the general-purpose integrators of [`integrator`]
//! (Dormand–Prince 5(4) with dense output, or fixed-step RK4, which know
//! nothing about arms); [`energy`] and [`dissipation`] give the energy
//! balance `d/dt (½θ̇ᵀMθ̇ + P) = −θ̇ᵀDθ̇` that checks the model end to end.
//! [`simulate_command`] integrates under a time-varying input instead, a
//! [`TensionCommand`] (values at instants, linear between them, then a
//! constant tension), which the tracking method produces.
//!
//! Every input is validated and every failure is a [`SimError`]; nothing here
//! panics.

use nalgebra::{SVector, Vector2, Vector6};
use thiserror::Error;

use crate::arm::Arm;
use crate::muscles::Arrangement;
use crate::potential::PotentialField;

mod command;
mod dynamics;
pub mod integrator;

pub use command::TensionCommand;
pub use dynamics::{dynamics, dynamics_piecewise};
pub use integrator::{
    DEFAULT_ATOL, DEFAULT_MAX_STEPS, DEFAULT_RTOL, IntegrationError, Integrator, MAX_DURATION,
    MAX_SAMPLES, MIN_DT, MIN_RTOL, SimOptions, integrate, integrate_piecewise, output_samples,
};

/// Arm state `[θ1, θ2, θ̇1, θ̇2]` (rad, rad/s).
pub type State = SVector<f64, 4>;

/// A simulated motion: the arm's state on the output grid.
pub type Trajectory = integrator::Trajectory<4>;

/// Why a simulation was refused or failed.
#[derive(Debug, Clone, Copy, PartialEq, Error)]
#[non_exhaustive]
pub enum SimError {
    /// The options, the initial state or the integration itself (see
    /// [`IntegrationError`]).
    #[error(transparent)]
    Integration(#[from] IntegrationError),
    /// A component of the muscle tension is not finite.
    #[error("tension of muscle {index} is not finite ({value})")]
    Tension {
        /// Index of the muscle (0 = m1).
        index: usize,
        /// Its value \[N\].
        value: f64,
    },
}

impl Default for SimOptions {
    /// The arm's simulation defaults (docs/model.md §14): 5 s horizon (long
    /// enough to judge 5% settling under the conventional input), 1 ms output
    /// step, Dormand–Prince 5(4) with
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
    Ok(integrate(dynamics(arm, muscles, *tension), y0, opts)?)
}

/// Simulates the arm from rest at `theta0` under a time-varying `command`
/// (docs/model.md §22): linear between the command instants, then the
/// terminal tension. Each segment between instants, and the terminal hold,
/// is a piece of `integrate_piecewise`, so the integrator never steps
/// across a kink of the input or across the step at `T`.
pub fn simulate_command(
    arm: &Arm,
    muscles: &Arrangement,
    command: &TensionCommand,
    theta0: Vector2<f64>,
    opts: &SimOptions,
) -> Result<Trajectory, SimError> {
    let values = command
        .tension
        .iter()
        .chain(std::iter::once(&command.terminal));
    for alpha in values {
        if let Some((index, &value)) = alpha.iter().enumerate().find(|(_, v)| !v.is_finite()) {
            return Err(SimError::Tension { index, value });
        }
    }
    let y0 = State::new(theta0[0], theta0[1], 0.0, 0.0);
    let f = dynamics_piecewise(arm, muscles, |k, t| command.on_piece(k, t));
    Ok(integrate_piecewise(f, command.breaks(), y0, opts)?)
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

#[cfg(test)]
pub(crate) mod testkit {
    //! The Fig. 4 set-up shared by the simulation tests.
    use super::*;
    use crate::arm::ElbowBranch;
    use crate::internal_force::{NullSpace, conventional_k_e};

    /// The paper's arm and default arrangement, Fig. 4's start and goal, and
    /// the conventional input `v = N(θd)·50·1` (Eq. 28).
    pub struct Setup {
        pub arm: Arm,
        pub muscles: Arrangement,
        pub x0: Vector2<f64>,
        pub xf: Vector2<f64>,
        pub theta0: Vector2<f64>,
        pub theta_d: Vector2<f64>,
        pub v: Vector6<f64>,
    }

    pub fn fig4() -> Setup {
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

    pub fn end_point(arm: &Arm, y: &State) -> Vector2<f64> {
        arm.forward(&Vector2::new(y[0], y[1]))
    }
}

#[cfg(test)]
mod tests {
    use super::testkit::*;
    use super::*;
    use crate::path_metrics::path_metrics;
    use crate::trajectory::DesiredPath;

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
        let desired = DesiredPath::cubic(s.x0, s.xf, 0.5);
        let m = path_metrics(&tr.t, &x, s.x0, s.xf, |t| desired.position(t), 1e-3).unwrap();
        assert!(m.final_error < 1e-3, "final error {} m", m.final_error);
        assert!(m.converged);
        // docs/model.md §6 for the default arrangement under `k_e = 50·1`: 5%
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
            Err(SimError::Integration(IntegrationError::InitialState {
                index: 0,
                ..
            }))
        ));
    }
}
