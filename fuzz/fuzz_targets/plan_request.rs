//! Bytes → `decode_json::<PlanRequest>` → `planner::plan`: the whole path a
//! `POST /v1/plan` body (or `musculoplan plan` input) takes.
//!
//! Neither step may panic on any input. To keep each execution in the
//! millisecond range, work that validation *accepts* but that is merely
//! large (a long simulation, a fine potential grid, many path samples) is
//! scaled down before planning. Values that validation rejects are passed
//! through unchanged, so the rejection paths are fuzzed as they are; the
//! scaled values stay inside the accepted ranges, so the compute paths are
//! fuzzed too. Nothing is skipped.

#![no_main]

use libfuzzer_sys::fuzz_target;
use musculoplan_api::decode::decode_json;
use musculoplan::{planner, potential, simulation};
use musculoplan_api::{PlanRequest, Simulate, SimulateOptions};

/// Longest simulated horizon per execution [s].
const MAX_FUZZ_DURATION: f64 = 0.25;
/// Largest potential grid per execution (cells per axis).
const MAX_FUZZ_AXIS: u32 = 16;
/// Most desired-path samples per execution (`n` of Eq. 23).
const MAX_FUZZ_SAMPLES: u32 = 32;

fn cap(req: &mut PlanRequest) {
    if (1..=planner::MAX_SAMPLES).contains(&req.samples) {
        req.samples = req.samples.min(MAX_FUZZ_SAMPLES);
    }
    let opts = match req.simulate {
        None | Some(Simulate::Enabled(true)) => Some(SimulateOptions::default()),
        Some(Simulate::Options(o)) => Some(o),
        Some(Simulate::Enabled(false)) => None,
    };
    if let Some(mut o) = opts {
        let accepted = o.duration > 0.0
            && o.duration <= simulation::MAX_DURATION
            && o.dt >= simulation::MIN_DT
            && o.dt <= o.duration
            && (o.duration / o.dt).ceil() + 1.0 <= simulation::MAX_SAMPLES as f64;
        if accepted && o.duration > MAX_FUZZ_DURATION {
            // Keep the number of output samples ≤ the original's, and dt ≤ duration.
            o.duration = MAX_FUZZ_DURATION;
            o.dt = o.dt.min(o.duration);
            req.simulate = Some(Simulate::Options(o));
        }
    }
    if let Some(g) = &mut req.potential {
        let [nx, ny] = g.resolution;
        let cells = u64::from(nx) * u64::from(ny);
        if nx >= 2 && ny >= 2 && cells <= potential::MAX_GRID_CELLS as u64 {
            g.resolution = [nx.min(MAX_FUZZ_AXIS), ny.min(MAX_FUZZ_AXIS)];
        }
    }
}

fuzz_target!(|data: &[u8]| {
    let Ok(mut req) = decode_json::<PlanRequest>(data) else {
        return;
    };
    cap(&mut req);
    if let Ok(resp) = planner::plan(&req) {
        // serde_json writes a NaN or ∞ as `null`: a plan must carry `null`
        // only where the contract allows it (docs/model.md §17).
        let json = serde_json::to_value(&resp).expect("a plan serialises");
        check_nulls(&json, "", &req);
    }
});

/// Panics on a `null` outside an unreachable potential cell, a run that
/// never settled or the sensitivity of an unstable goal.
fn check_nulls(v: &serde_json::Value, path: &str, req: &PlanRequest) {
    match v {
        serde_json::Value::Null => assert!(
            path.starts_with("potential.values")
                || path == "metrics.settling_time"
                || path == "sensitivity.drift_per_mm"
                || path == "sensitivity.muscles",
            "null at {path} for {req:?}"
        ),
        serde_json::Value::Array(a) => a.iter().for_each(|x| check_nulls(x, path, req)),
        serde_json::Value::Object(o) => o.iter().for_each(|(k, x)| {
            let p = if path.is_empty() {
                k.clone()
            } else {
                format!("{path}.{k}")
            };
            check_nulls(x, &p, req)
        }),
        _ => {}
    }
}
