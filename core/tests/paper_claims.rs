//! The paper's claims (§§5–6) reproduced on the default arrangement
//! (docs/model.md §16), planning and simulating each scenario three ways.

use musculoplan_api::{PlanRequest, PlanResponse, Simulate};
use musculoplan_core::planner;
use musculoplan_core::scenarios::{self, COMPARISON_HORIZON};

fn ok<'a>(
    name: &str,
    what: &str,
    r: &'a Result<PlanResponse, musculoplan_core::error::Error>,
) -> &'a PlanResponse {
    r.as_ref().unwrap_or_else(|e| panic!("{name} {what}: {e}"))
}

#[test]
fn both_methods_converge_within_bounds_and_shaping_reduces_the_bulge() {
    let rows = scenarios::compare("all").expect("presets");
    assert_eq!(rows.len(), 9);
    eprintln!("scenario      settling conv / shaped [s]   deviation conv / shaped [mm]");
    for c in &rows {
        let conv = ok(&c.name, "conventional", &c.conventional);
        let socp = ok(&c.name, "socp", &c.socp);
        let nm = ok(&c.name, "nelder_mead", &c.nelder_mead);
        for (what, p) in [("conventional", conv), ("socp", socp), ("nelder_mead", nm)] {
            // Eq. (21): 0 ≤ v ≤ v_max.
            assert!(
                p.tension
                    .iter()
                    .all(|&t| (-1e-6..=500.0 + 1e-6).contains(&t)),
                "{} {what}: {:?}",
                c.name,
                p.tension
            );
            let m = p.metrics.as_ref().expect("simulated");
            assert!(
                p.stability.stable,
                "{} {what}: {:?}",
                c.name, p.stability.eigenvalues
            );
            assert!(
                m.converged && m.final_error < 1e-3,
                "{} {what} ends {:.3} mm off after {COMPARISON_HORIZON} s",
                c.name,
                m.final_error * 1e3
            );
            assert!(m.settling_time.is_some());
        }
        let (mc, ms) = (
            conv.metrics.as_ref().unwrap(),
            socp.metrics.as_ref().unwrap(),
        );
        eprintln!(
            "{:12}  {:.3} / {:.3}                {:.1} / {:.1}",
            c.name,
            mc.settling_time.unwrap(),
            ms.settling_time.unwrap(),
            mc.max_deviation * 1e3,
            ms.max_deviation * 1e3
        );
        // The shaped path bulges less — except at B, whose T = 0.08 s asks
        // for a fast move the internal force cannot produce without
        // saturating (m1, m6 at v_max): see docs/paper-scenarios.md.
        if c.name != "table3-b" {
            assert!(
                ms.max_deviation < mc.max_deviation,
                "{}: shaped {:.1} mm vs conventional {:.1} mm",
                c.name,
                ms.max_deviation * 1e3,
                mc.max_deviation * 1e3
            );
        }
        // The paper's Nelder–Mead reaches the certified SOCP optimum: never
        // below its lower bound, within 2 % of it. The certificate is the
        // first stage's (before the least-tension stage).
        let first = |r: &PlanResponse| r.optimizer.first_stage_objective.unwrap();
        let (fs, fn_) = (first(socp), first(nm));
        let gap = socp.optimizer.gap.expect("SOCP certifies its gap");
        assert!(
            fn_ >= fs - gap - 1e-9,
            "{}: NM {fn_} below SOCP bound {}",
            c.name,
            fs - gap
        );
        assert!(fn_ <= 1.02 * fs, "{}: NM {fn_} vs SOCP {fs}", c.name);
        // Shaping never fits the computed torques worse than Eq. (28)'s input.
        assert!(fs <= conv.optimizer.objective + 1e-9);
    }
}

#[test]
fn fig4_bulge_matches_the_design_figures() {
    let rows = scenarios::compare("fig4").unwrap();
    let c = &rows[0];
    let conv = c.conventional.as_ref().unwrap().metrics.clone().unwrap();
    let socp = c.socp.as_ref().unwrap().metrics.clone().unwrap();
    // docs/model.md §6: 65 mm → 23 mm.
    assert!(
        (conv.max_deviation - 0.065).abs() < 2e-3,
        "{}",
        conv.max_deviation
    );
    assert!(
        (socp.max_deviation - 0.023).abs() < 2e-3,
        "{}",
        socp.max_deviation
    );
}

/// Without the stiffness requirement (the paper's problem exactly), the
/// optimum for goal E leaves the goal an unstable equilibrium on this
/// arrangement; `min_stiffness` (default 0.5 N m/rad) is what keeps the
/// paper's convergence claim true.
#[test]
fn paper_problem_alone_can_destabilise_goal_e() {
    let base = scenarios::get("table3-e").unwrap();
    let raw = PlanRequest {
        min_stiffness: None,
        simulate: Some(Simulate::Enabled(false)),
        ..base.clone()
    };
    let p = planner::plan(&raw).unwrap();
    assert!(
        !p.stability.stable && p.stability.eigenvalues[0] < 0.0,
        "{:?}",
        p.stability
    );
    let stiff = planner::plan(&PlanRequest {
        simulate: Some(Simulate::Enabled(false)),
        ..base
    })
    .unwrap();
    assert!(
        stiff.stability.eigenvalues[0] >= 0.5 - 1e-6,
        "{:?}",
        stiff.stability
    );
    // The requirement costs little fit (< 2 % of Eq. 17).
    assert!(stiff.optimizer.objective <= 1.02 * p.optimizer.objective);
    assert!(stiff.optimizer.objective >= p.optimizer.objective - 1e-9);
}

/// `peak_speed` is |J θ̇| from the state: at least every chord speed between
/// output samples, and close to the largest of them at a fine output step.
#[test]
fn peak_speed_bounds_the_chord_speeds() {
    let mut req = scenarios::get("fig4").unwrap();
    req.simulate = Some(Simulate::Options(musculoplan_api::SimulateOptions {
        duration: 2.0,
        dt: 1e-3,
        ..Default::default()
    }));
    let p = planner::plan(&req).unwrap();
    let sim = p.simulation.unwrap();
    let chord = sim
        .x
        .windows(2)
        .zip(sim.t.windows(2))
        .map(|(x, t)| (x[1][0] - x[0][0]).hypot(x[1][1] - x[0][1]) / (t[1] - t[0]))
        .fold(0.0, f64::max);
    let peak = p.metrics.unwrap().peak_speed;
    assert!(peak >= chord - 1e-12, "{peak} < {chord}");
    assert!(peak <= chord * 1.001, "{peak} vs {chord}");
}
