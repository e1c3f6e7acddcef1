//! How much an answer holds, predicted from the request alone: the memory
//! a batch keeps from its first plan until its last is sent
//! (docs/model.md §24, "Answer size").
//!
//! The cost model ([`crate::cost`]) bounds the work; it does not bound the
//! answer. A simulation's work does not depend on its output step (samples
//! come from the integrator's dense output), but its answer does: one plan
//! at `dt` = 10⁻⁴ s over 10 s answers 100,001 samples, about 9 MB of JSON,
//! while costing 10⁵ steps, 0.02 % of the default bound. One plan is bounded
//! by its own limits (at most 100,001 samples, 10⁶ grid cells); a batch of
//! 64 such plans would hold about 600 MB, so a batch's answers are bounded
//! in sum.

use musculoplan_api::{Method, PlanRequest};

use crate::cost::{cells, instants};
use crate::error::{Error, ErrorCode, Num};
use crate::planner::simulation_options;
use crate::simulation::{MAX_SAMPLES, output_samples};

/// Bytes of compact JSON per simulation sample (time, joint angles and
/// speeds, end point: 90 bytes measured on Fig. 4), rounded up.
pub const SAMPLE_BYTES: u64 = 100;

/// Bytes per potential-grid cell (one number or `null`: 16 measured); a
/// grid counts at most its limit of cells.
pub const CELL_BYTES: u64 = 20;

/// Bytes per tracking-command instant (its time and six tensions).
pub const INSTANT_BYTES: u64 = 130;

/// Most bytes a batch's answers may hold together, about: 25 plans of the
/// longest simulation output a plan may have, 18 tracking plans of 60 s at
/// 1 ms (13.5 MB each), or 500 of the default 5 s at 1 ms.
pub const MAX_BATCH_BYTES: u64 = 256_000_000;

/// One part of an answer's size, with the request field that scales it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Part {
    /// Request field (`simulate.dt`, `potential.resolution`, `command_dt`).
    pub field: &'static str,
    /// Bytes, about.
    pub bytes: u64,
}

/// The parts of `req`'s answer, largest first. Each count is clamped to the
/// limit its validation enforces (a request beyond a limit is refused by
/// that limit's own error).
pub fn parts(req: &PlanRequest) -> Vec<Part> {
    let mut parts = Vec::new();
    if let Some(o) = simulation_options(req) {
        let samples = output_samples(o.duration, o.dt)
            .unwrap_or(0)
            .min(MAX_SAMPLES);
        parts.push(Part {
            field: "simulate.dt",
            bytes: samples as u64 * SAMPLE_BYTES,
        });
    }
    if let Some(g) = &req.potential {
        parts.push(Part {
            field: "potential.resolution",
            bytes: cells(g) * CELL_BYTES,
        });
    }
    if req.method == Method::Tracking {
        parts.push(Part {
            field: "command_dt",
            bytes: instants(req) * INSTANT_BYTES,
        });
    }
    parts.sort_by_key(|p| std::cmp::Reverse(p.bytes));
    parts
}

/// `Ok` if the answers to `reqs`, one batch, hold at most
/// [`MAX_BATCH_BYTES`]; else 422 `out_of_range` naming the largest part of
/// the largest answer (`requests[i].simulate.dt`, the first of equals),
/// with both sizes.
pub fn check_batch(reqs: &[PlanRequest]) -> Result<(), Error> {
    let sizes: Vec<Vec<Part>> = reqs.iter().map(parts).collect();
    let total: u64 = sizes.iter().flatten().map(|p| p.bytes).sum();
    if total <= MAX_BATCH_BYTES {
        return Ok(());
    }
    let (i, largest) = sizes
        .iter()
        .enumerate()
        .filter_map(|(i, p)| p.first().map(|p| (i, p)))
        .min_by_key(|(_, p)| std::cmp::Reverse(p.bytes))
        .expect("a size over the bound has a part");
    Err(Error::field(
        ErrorCode::OutOfRange,
        format!("requests[{i}].{}", largest.field),
        format!(
            "the batch's answers would hold about {} MB of JSON, over the {} MB a batch may \
             answer (docs/model.md §24); the largest is this field's, about {} MB: coarsen it, \
             or send the batch in parts",
            Num(megabytes(total)),
            Num(megabytes(MAX_BATCH_BYTES)),
            Num(megabytes(largest.bytes))
        ),
    ))
}

/// `bytes` in MB to one decimal.
fn megabytes(bytes: u64) -> f64 {
    (bytes as f64 / 1e5).round() / 10.0
}

#[cfg(test)]
mod tests {
    use super::*;
    use musculoplan_api::{GridSpec, Simulate, SimulateOptions};

    fn fine(duration: f64) -> PlanRequest {
        PlanRequest {
            simulate: Some(Simulate::Options(SimulateOptions {
                duration,
                dt: 1e-4,
                ..SimulateOptions::default()
            })),
            ..PlanRequest::new([0.2, 0.4], [-0.2, 0.2])
        }
    }

    #[test]
    fn a_plan_answers_its_samples_grid_and_command() {
        // The default 5 s at 1 ms: 5,001 samples.
        let default = PlanRequest::new([0.2, 0.4], [-0.2, 0.2]);
        assert_eq!(
            parts(&default),
            vec![Part {
                field: "simulate.dt",
                bytes: 5_001 * SAMPLE_BYTES
            }]
        );
        let req = PlanRequest {
            method: Method::Tracking,
            arrival_time: 1.0,
            command_dt: Some(0.001),
            simulate: Some(Simulate::Enabled(false)),
            potential: Some(GridSpec {
                x: [-0.3, 0.3],
                y: [0.1, 0.5],
                resolution: [100, 50],
            }),
            ..default
        };
        // T = 1 s at 1 ms: 1,001 instants; 5,000 cells.
        assert_eq!(
            parts(&req),
            vec![
                Part {
                    field: "command_dt",
                    bytes: 1_001 * INSTANT_BYTES
                },
                Part {
                    field: "potential.resolution",
                    bytes: 5_000 * CELL_BYTES
                },
            ]
        );
    }

    #[test]
    fn a_batch_of_fine_simulations_is_refused_naming_the_largest() {
        // 25 plans of 10 s at 0.1 ms, 100,001 samples each, fit; two more
        // are just over.
        let mut reqs = vec![fine(10.0); 25];
        assert!(check_batch(&reqs).is_ok());
        reqs.push(fine(5.0));
        reqs.push(fine(10.0));
        let e = check_batch(&reqs).unwrap_err();
        assert_eq!(e.code, ErrorCode::OutOfRange);
        assert_eq!(e.field.as_deref(), Some("requests[0].simulate.dt"));
        assert!(e.message.contains("about 265 MB"), "{}", e.message);
        // 64 default plans are well within.
        let defaults = vec![PlanRequest::new([0.2, 0.4], [-0.2, 0.2]); 64];
        assert!(check_batch(&defaults).is_ok());
    }
}
