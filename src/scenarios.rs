//! The paper's reference cases (design.md §6), shipped as ready-to-POST
//! requests: Fig. 4–7 and the eight directions of Table 3.

use musculoplan_api::{Bound, PlanRequest};

/// Table 3: goal name, position [m] and arrival time `T` [s], from the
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
