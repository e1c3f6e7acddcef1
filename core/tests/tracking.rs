//! The tracking method (docs/model.md §22) on the paper's nine scenarios:
//! it follows the desired path, ends on its terminal tension at the goal,
//! keeps every instant inside the bounds and above the stiffness floor, and
//! its simulation is exactly the integration of the command it returns.

use musculoplan_api::{
    Method, PathShape, PlanRequest, PlanResponse, Simulate, SimulateOptions, Terminal,
    TerminalMethod,
};
use musculoplan_core::error::ErrorCode;
use musculoplan_core::optimizer::{min_eigenvalue_2x2, stiffness_matrix};
use musculoplan_core::planner::{self, Model};
use musculoplan_core::scenarios;
use musculoplan_core::trajectory::DesiredPath;
use nalgebra::{Vector2, Vector4, Vector6};

fn tracking(base: &PlanRequest, path: PathShape) -> PlanRequest {
    PlanRequest {
        method: Method::Tracking,
        path,
        simulate: Some(Simulate::Options(SimulateOptions {
            duration: 5.0,
            dt: 0.001,
            ..SimulateOptions::default()
        })),
        ..base.clone()
    }
}

fn plan(req: &PlanRequest) -> PlanResponse {
    planner::plan(req).unwrap_or_else(|e| panic!("{e}"))
}

#[test]
fn tracking_follows_the_path_at_every_scenario_but_the_fast_one() {
    let model = Model::paper();
    for (name, base) in scenarios::all() {
        for shape in [PathShape::Cubic, PathShape::Quintic] {
            let req = tracking(&base, shape);
            let p = plan(&req);
            let m = p.metrics.as_ref().unwrap();
            let c = p.command.as_ref().unwrap();
            let label = format!("{name} {shape:?}");
            println!(
                "{label}: rms {:.4} mm, bulge {:.4} mm, final {:.4} mm, residual {:.2e}, saturated {:.3}",
                m.rms_path_error * 1e3,
                m.max_deviation * 1e3,
                m.final_error * 1e3,
                m.max_torque_residual.unwrap(),
                m.saturated_fraction.unwrap()
            );
            // Every instant within the bounds and above the floor.
            let path = DesiredPath {
                start: Vector2::from(req.start),
                goal: Vector2::from(req.goal),
                arrival_time: req.arrival_time,
                shape,
            };
            for (t, alpha) in c.t.iter().zip(&c.tension) {
                assert!(alpha.iter().all(|&a| (0.0..=500.0).contains(&a)), "{label}");
                let sample = path.sample_at(&model.arm, model.branch, *t).unwrap();
                let k = stiffness_matrix(
                    &model.muscles.length_hessians(&model.arm, &sample.theta),
                    &Vector6::from(*alpha),
                );
                assert!(min_eigenvalue_2x2(&k) >= 0.5 - 1e-6, "{label} at {t}");
            }
            assert_eq!(c.terminal, p.tension);
            assert_eq!(c.t.len(), (req.arrival_time / 0.01).round() as usize + 1);
            // Convergence rests on the terminal tension: the goal is reached.
            assert!(m.final_error <= 1e-3, "{label}: final {}", m.final_error);
            if name == "table3-b" {
                // T = 0.08 s needs torques the bounds cannot give: reported.
                assert!(m.saturated_fraction.unwrap() > 0.0, "{label}");
            } else {
                assert!(
                    m.rms_path_error <= 0.5e-3,
                    "{label}: rms {}",
                    m.rms_path_error
                );
                assert!(
                    m.max_deviation <= 1e-3,
                    "{label}: bulge {}",
                    m.max_deviation
                );
                assert_eq!(m.saturated_fraction, Some(0.0), "{label}");
            }
        }
    }
}

/// An independent integration of the returned command: classical RK4 at
/// 0.1 ms, written here, with the tension interpolated from the wire
/// (linear between instants, the terminal after `T`) and the arm's own
/// dynamics; it must reproduce the planner's simulation to 1e-6 m.
#[test]
fn the_simulation_is_the_integration_of_the_returned_command() {
    let model = Model::paper();
    let base = scenarios::get("table3-g").unwrap();
    let p = plan(&PlanRequest {
        simulate: Some(Simulate::Options(SimulateOptions {
            duration: 2.0,
            dt: 0.01,
            ..SimulateOptions::default()
        })),
        ..tracking(&base, PathShape::Cubic)
    });
    let c = p.command.as_ref().unwrap();
    let tension = |t: f64| -> Vector6<f64> {
        let last = *c.t.last().unwrap();
        if t > last {
            return Vector6::from(c.terminal);
        }
        let k = c.t.partition_point(|&tk| tk <= t).clamp(1, c.t.len() - 1) - 1;
        let s = (t - c.t[k]) / (c.t[k + 1] - c.t[k]);
        Vector6::from(c.tension[k]) * (1.0 - s) + Vector6::from(c.tension[k + 1]) * s
    };
    let arm = &model.arm;
    let f = |t: f64, y: &Vector4<f64>| {
        let theta = Vector2::new(y[0], y[1]);
        let omega = Vector2::new(y[2], y[3]);
        let tau = model.muscles.moment_arms(arm, &theta) * tension(t);
        let rhs = tau - arm.velocity_terms(&theta, &omega) - arm.damping() * omega;
        let acc = arm.mass_matrix(&theta).try_inverse().unwrap() * rhs;
        Vector4::new(omega[0], omega[1], acc[0], acc[1])
    };
    let sim = p.simulation.as_ref().unwrap();
    let h: f64 = 1e-4;
    let mut y = Vector4::new(p.start_joint[0], p.start_joint[1], 0.0, 0.0);
    let mut t = 0.0;
    let mut worst: f64 = 0.0;
    for (k, &ts) in sim.t.iter().enumerate() {
        while t < ts - 1e-12 {
            // Substeps that never cross a command instant.
            let next_instant =
                c.t.iter()
                    .copied()
                    .find(|&tk| tk > t + 1e-12)
                    .unwrap_or(f64::MAX);
            let step = h.min(ts - t).min(next_instant - t);
            let mid = t + 0.5 * step;
            // Evaluate inside the substep so the piece is unambiguous.
            let k1 = f(t + 1e-13, &y);
            let k2 = f(mid, &(y + k1 * (0.5 * step)));
            let k3 = f(mid, &(y + k2 * (0.5 * step)));
            let k4 = f(t + step - 1e-13, &(y + k3 * step));
            y += (k1 + (k2 + k3) * 2.0 + k4) * (step / 6.0);
            t += step;
        }
        let x = arm.forward(&Vector2::new(y[0], y[1]));
        worst = worst.max((x - Vector2::from(sim.x[k])).norm());
    }
    assert!(worst <= 1e-6, "independent RK4 differs by {worst} m");
}

#[test]
fn terminals_and_bad_fields_are_checked() {
    let base = scenarios::get("fig4").unwrap();
    let conventional = plan(&PlanRequest {
        terminal: Some(Terminal::Method(TerminalMethod::Conventional)),
        simulate: Some(Simulate::Enabled(false)),
        ..tracking(&base, PathShape::Cubic)
    });
    let reference = plan(&PlanRequest {
        method: Method::Conventional,
        simulate: Some(Simulate::Enabled(false)),
        ..base.clone()
    });
    assert_eq!(conventional.tension, reference.tension);
    let refused = |req: PlanRequest, code: ErrorCode, field: &str| {
        let e = planner::plan(&req).unwrap_err();
        assert_eq!((e.code, e.field.as_deref()), (code, Some(field)), "{e}");
    };
    let with = |f: &dyn Fn(&mut PlanRequest)| {
        let mut r = tracking(&base, PathShape::Cubic);
        f(&mut r);
        r
    };
    for dt in [0.0, 0.2, 0.3, f64::NAN] {
        let code = if dt.is_nan() {
            ErrorCode::NotFinite
        } else {
            ErrorCode::OutOfRange
        };
        refused(with(&|r| r.command_dt = Some(dt)), code, "command_dt");
    }
    refused(
        with(&|r| r.terminal = Some(Terminal::KE([-900.0, 0.0, 0.0, 0.0, 0.0, 0.0]))),
        ErrorCode::Infeasible,
        "terminal",
    );
    refused(
        with(&|r| r.terminal = Some(Terminal::KE([f64::NAN; 6]))),
        ErrorCode::NotFinite,
        "terminal",
    );
    refused(
        PlanRequest {
            command_dt: Some(0.01),
            ..base.clone()
        },
        ErrorCode::InvalidRequest,
        "command_dt",
    );
    refused(
        with(&|r| r.k_e = Some([50.0; 6])),
        ErrorCode::InvalidRequest,
        "k_e",
    );
}
