//! The service's limits ([`Config`]): compute workers of each lane, queue,
//! compute time limit, body size, cost bound and shutdown grace, whatever set them (the `serve` flags of
//! [`super::args`], or a test).

use std::num::NonZeroUsize;
use std::time::Duration;

/// Service limits, independent of how they were configured.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Config {
    /// Compute workers of the small lane (≥ 1): plans, figures of one plan,
    /// coarse grids ([`super::lane`]).
    pub workers: usize,
    /// Compute workers of the study lane (≥ 1): studies, batches,
    /// experiments, calibrations, long simulations, dense grids.
    pub study_workers: usize,
    /// Waiting slots behind each lane's workers (0 = none: a busy lane
    /// answers 503).
    pub queue: usize,
    /// Compute limit per request, queueing included.
    pub compute_timeout: Duration,
    /// Largest request body, in bytes.
    pub body_limit: usize,
    /// After a shutdown signal: how long the listener keeps accepting,
    /// `/readyz` answering 503 `draining` and new work 503, so that a load
    /// balancer's probe sees it before connections are refused.
    pub drain_grace: Duration,
    /// Largest predicted cost of one request, in integrator steps (the
    /// cost model of docs/model.md §24): a request over it is refused
    /// (422) before it runs.
    pub max_cost: u64,
}

impl Config {
    /// Default queue length: enough for a lab's burst of scripted requests.
    pub const DEFAULT_QUEUE: usize = 64;
    /// Default body limit: a 64-request batch with custom arms fits easily.
    pub const DEFAULT_BODY_LIMIT: usize = 1 << 20;
    /// Default drain grace: two probes of a readiness check every 2 s
    /// (deploy/kubernetes) fall inside it.
    pub const DEFAULT_DRAIN_GRACE: Duration = Duration::from_secs(5);
}

impl Default for Config {
    fn default() -> Self {
        Config {
            workers: default_workers(),
            study_workers: default_workers(),
            queue: Self::DEFAULT_QUEUE,
            compute_timeout: Duration::from_secs(30),
            body_limit: Self::DEFAULT_BODY_LIMIT,
            drain_grace: Self::DEFAULT_DRAIN_GRACE,
            max_cost: crate::cost::DEFAULT_MAX_COST,
        }
    }
}

/// One worker more than there are cores. A worker's permit is held from
/// the moment its job is handed to a blocking thread until the job ends, so
/// with `workers = cores` each hand-off (semaphore wake-up on the runtime,
/// then the blocking thread's wake-up) leaves a core idle: under the load test
/// of docs/benchmarks.md only 1.65 of 2 cores were busy (2,110 req/s). The extra worker keeps
/// a job ready to fill that gap (2,535 req/s, p99 19.2 → 16.2 ms;
/// docs/benchmarks.md), at the price of at most one job's worth of time
/// slicing.
pub(super) fn default_workers() -> usize {
    std::thread::available_parallelism().map_or(1, NonZeroUsize::get) + 1
}
