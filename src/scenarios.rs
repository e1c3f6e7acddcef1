//! TEMPORARY SHIM (http branch), replaced by the lead's scenarios at the merge.
#![allow(missing_docs)]
use musculoplan_api::PlanRequest;

pub fn all() -> Vec<(String, PlanRequest)> {
    vec![
        ("fig4".into(), PlanRequest::new([0.2, 0.4], [-0.2, 0.2])),
        ("table3-a".into(), PlanRequest::new([-0.2, 0.3], [-0.094, 0.406])),
    ]
}

pub fn get(name: &str) -> Option<PlanRequest> {
    all().into_iter().find(|(n, _)| n == name).map(|(_, r)| r)
}
