//! The paper's reference cases (docs/model.md §16), shipped as ready-to-POST
//! requests: Fig. 4–7 and the eight directions of Table 3.

use musculoplan_api::{
    Bound, Method, PathShape, PlanRequest, PlanResponse, Simulate, SimulateOptions, Solver,
};

use crate::error::{Error, ErrorCode};
use crate::planner;

/// Table 3: goal name, position \[m\] and arrival time `T` \[s\], from the
/// initial position `[−0.2, 0.3]`.
pub const TABLE3: [(&str, [f64; 2], f64); 8] = [
    ("a", [-0.094, 0.406], 1.0),
    ("b", [-0.200, 0.450], 0.08),
    ("c", [-0.306, 0.406], 1.4),
    ("d", [-0.350, 0.300], 1.4),
    ("e", [-0.306, 0.194], 1.4),
    ("f", [-0.200, 0.150], 0.7),
    ("g", [-0.094, 0.194], 1.4),
    ("h", [-0.050, 0.300], 1.4),
];

fn preset(start: [f64; 2], goal: [f64; 2], arrival_time: f64) -> PlanRequest {
    PlanRequest {
        arrival_time,
        samples: 4,
        v_max: Bound::Scalar(500.0),
        ..PlanRequest::new(start, goal)
    }
}

/// Every preset, in the paper's order: `fig4`, then `table3-a` .. `table3-h`.
pub fn all() -> Vec<(String, PlanRequest)> {
    let mut out = vec![("fig4".to_string(), preset([0.2, 0.4], [-0.2, 0.2], 0.5))];
    out.extend(
        TABLE3
            .iter()
            .map(|&(name, goal, t)| (format!("table3-{name}"), preset([-0.2, 0.3], goal, t))),
    );
    out
}

/// One preset by name.
pub fn get(name: &str) -> Option<PlanRequest> {
    all().into_iter().find(|(n, _)| n == name).map(|(_, r)| r)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn table3_goals_lie_on_the_circle_of_radius_0_15() {
        for (name, goal, _) in TABLE3 {
            let r = ((goal[0] + 0.2f64).powi(2) + (goal[1] - 0.3f64).powi(2)).sqrt();
            assert!((r - 0.15).abs() < 1.5e-3, "{name}: {r}");
        }
        assert_eq!(all().len(), 9);
        assert_eq!(get("table3-b").unwrap().arrival_time, 0.08);
        assert!(get("nope").is_none());
    }
}

/// One preset planned five ways: conventional (Eq. 28), shaped by the SOCP
/// and by the paper's Nelder–Mead, and tracked along the cubic and the
/// quintic path (docs/model.md §22), each simulated.
#[derive(Debug, Clone)]
pub struct Comparison {
    /// Preset name.
    pub name: String,
    /// The preset request (as shaped/SOCP).
    pub request: PlanRequest,
    /// Conventional PTP control, `k_e = 50·1`.
    pub conventional: Result<PlanResponse, Error>,
    /// Shaped, SOCP solver.
    pub socp: Result<PlanResponse, Error>,
    /// Shaped, augmented-Lagrangian Nelder–Mead.
    pub nelder_mead: Result<PlanResponse, Error>,
    /// Tracking along the paper's cubic, ending on the shaped tension.
    pub tracking: Result<PlanResponse, Error>,
    /// Tracking along the minimum-jerk quintic.
    pub tracking_quintic: Result<PlanResponse, Error>,
}

/// Horizon used for the comparisons \[s\]: long enough for the conventional
/// input's slow settling (docs/model.md §6: up to ≈ 3.4 s).
pub const COMPARISON_HORIZON: f64 = 10.0;

/// Plans and simulates the presets named (`fig4`, `table3` for all eight
/// directions, `table3-a`.., or `all`), in parallel.
pub fn compare(selection: &str) -> Option<Vec<Comparison>> {
    let chosen: Vec<(String, PlanRequest)> = all()
        .into_iter()
        .filter(|(n, _)| match selection {
            "all" => true,
            "table3" => n.starts_with("table3-"),
            s => n == s,
        })
        .collect();
    if chosen.is_empty() {
        return None;
    }
    let sim = Simulate::Options(SimulateOptions {
        duration: COMPARISON_HORIZON,
        dt: 0.001,
        ..SimulateOptions::default()
    });
    let mut requests = Vec::new();
    for (_, r) in &chosen {
        let base = PlanRequest {
            simulate: Some(sim),
            ..r.clone()
        };
        requests.push(PlanRequest {
            method: Method::Conventional,
            ..base.clone()
        });
        requests.push(base.clone());
        requests.push(PlanRequest {
            solver: Solver::NelderMead,
            ..base.clone()
        });
        requests.push(PlanRequest {
            method: Method::Tracking,
            ..base.clone()
        });
        requests.push(PlanRequest {
            method: Method::Tracking,
            path: PathShape::Quintic,
            ..base
        });
    }
    let mut results = planner::batch(&requests).into_iter();
    Some(
        chosen
            .into_iter()
            .map(|(name, request)| Comparison {
                name,
                request,
                conventional: results.next().unwrap_or_else(missing),
                socp: results.next().unwrap_or_else(missing),
                nelder_mead: results.next().unwrap_or_else(missing),
                tracking: results.next().unwrap_or_else(missing),
                tracking_quintic: results.next().unwrap_or_else(missing),
            })
            .collect(),
    )
}

fn missing() -> Result<PlanResponse, Error> {
    Err(Error {
        code: ErrorCode::SolverFailed,
        field: None,
        message: "no result".to_string(),
    })
}

/// The comparison as a Markdown table (docs/paper-scenarios.md).
pub fn markdown(rows: &[Comparison]) -> String {
    let mut out = String::from(
        "| scenario | goal [m] | T [s] | method | f(k_e) [N m] | tension m1..m6 [N] | iterations / evaluations | solve [ms] | 5% settling [s] | max deviation [mm] | RMS path error [mm] | final error [mm] |\n\
         |---|---|---|---|---|---|---|---|---|---|---|---|\n",
    );
    for c in rows {
        for (label, r) in [
            ("conventional", &c.conventional),
            ("shaped (socp)", &c.socp),
            ("shaped (nelder_mead)", &c.nelder_mead),
            ("tracking (cubic)", &c.tracking),
            ("tracking (quintic)", &c.tracking_quintic),
        ] {
            let head = format!(
                "| {} | [{:.3}, {:.3}] | {} | {label} |",
                c.name, c.request.goal[0], c.request.goal[1], c.request.arrival_time
            );
            match r {
                Ok(p) => {
                    let m = p.metrics.as_ref();
                    let tension: Vec<String> =
                        p.tension.iter().map(|t| format!("{t:.1}")).collect();
                    out.push_str(&format!(
                        "{head} {:.4} | {} | {} / {} | {:.2} | {} | {:.1} | {:.3} | {:.4} |\n",
                        p.optimizer.objective,
                        tension.join(", "),
                        p.optimizer.iterations,
                        p.optimizer.evaluations,
                        p.optimizer.solve_seconds * 1e3,
                        m.and_then(|m| m.settling_time)
                            .map_or("never".to_string(), |t| format!("{t:.3}")),
                        m.map_or(f64::NAN, |m| m.max_deviation * 1e3),
                        m.map_or(f64::NAN, |m| m.rms_path_error * 1e3),
                        m.map_or(f64::NAN, |m| m.final_error * 1e3),
                    ));
                }
                Err(e) => out.push_str(&format!("{head} error: {e} | | | | | | | |\n")),
            }
        }
    }
    out
}
