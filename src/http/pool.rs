//! The bounded compute pool. CPU work (a plan solves a cone program and
//! integrates an ODE; a potential grid evaluates up to 10⁶ poses) never runs
//! on the async runtime: it goes to tokio's blocking threads, gated by two
//! semaphores.
//!
//! - `running` has one permit per worker: at most `workers` jobs compute at
//!   once, so however many requests arrive the CPU holds at most that many
//!   computations (the server's default is one more than the cores, to
//!   cover the hand-off between jobs: see `default_workers` in `http`).
//! - `admitted` has `workers + queue` permits, taken with `try_acquire`: a
//!   job that finds no permit is refused at once (503 + `Retry-After`)
//!   instead of queueing without bound.
//!
//! Every job gets its own [`Cancel`] token and runs inside its scope, so
//! every long loop of the numerics checks it (`musculoplan_core::cancel`).
//! The pool sets it when the limit passes (the request answers 504 at
//! once) and when the awaiting future is dropped (the client went away), so
//! an abandoned computation stops within one unit of work — an integrator
//! step, a plant, a potential row — instead of holding a worker until it
//! would have finished. Both permits move into the blocking closure, so
//! they are released when the computation really returns, never earlier:
//! the cores stay accounted for while a cancelled job unwinds.

use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Duration;

use musculoplan_core::cancel::Cancel;
use serde::Serialize;
use tokio::sync::Semaphore;
use utoipa::ToSchema;

use crate::error::ErrorCode;

/// Why a job did not produce its value.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum PoolError {
    /// Every worker is busy and the queue is full.
    #[error("all {workers} workers are busy and the queue of {queue} is full; retry later")]
    Overloaded {
        /// Workers of the pool.
        workers: usize,
        /// Queue slots of the pool.
        queue: usize,
    },
    /// Waiting plus computing took longer than the limit.
    #[error("the computation did not finish within {limit_ms} ms")]
    Timeout {
        /// The limit \[ms\].
        limit_ms: u128,
    },
    /// The job panicked (a bug; the payload is logged by the caller).
    #[error("the computation failed unexpectedly")]
    Panicked,
}

impl PoolError {
    /// The error class clients see.
    pub fn code(&self) -> ErrorCode {
        match self {
            PoolError::Overloaded { .. } => ErrorCode::Overloaded,
            PoolError::Timeout { .. } => ErrorCode::Timeout,
            PoolError::Panicked => ErrorCode::Internal,
        }
    }
}

/// A snapshot of the pool's occupancy.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, ToSchema)]
pub struct PoolStats {
    /// Workers (jobs that may compute at once).
    pub workers: usize,
    /// Queue slots behind the workers.
    pub queue: usize,
    /// Worker permits held by computing jobs.
    pub busy: usize,
    /// Jobs admitted and waiting for a worker.
    pub queued: usize,
}

/// The bounded pool; cheap to clone (shared).
#[derive(Debug, Clone)]
pub struct Pool {
    inner: Arc<Inner>,
}

#[derive(Debug)]
struct Inner {
    lane: &'static str,
    workers: usize,
    queue: usize,
    timeout: Duration,
    admitted: Arc<Semaphore>,
    running: Arc<Semaphore>,
    busy: AtomicUsize,
    queued: AtomicUsize,
}

/// Which occupancy counter a [`Held`] guard holds.
#[derive(Debug, Clone, Copy)]
enum Slot {
    Queued,
    Busy,
}

/// Adds `n` to a counter and takes it off again when dropped, so that a job
/// abandoned at any await point (timeout, client gone) is uncounted.
struct Held {
    pool: Arc<Inner>,
    slot: Slot,
    n: usize,
}

impl Held {
    fn new(pool: &Arc<Inner>, slot: Slot, n: usize) -> Self {
        pool.counter(slot).fetch_add(n, Ordering::SeqCst);
        pool.publish();
        Held {
            pool: Arc::clone(pool),
            slot,
            n,
        }
    }
}

impl Drop for Held {
    fn drop(&mut self) {
        self.pool
            .counter(self.slot)
            .fetch_sub(self.n, Ordering::SeqCst);
        self.pool.publish();
    }
}

impl Inner {
    fn counter(&self, slot: Slot) -> &AtomicUsize {
        match slot {
            Slot::Queued => &self.queued,
            Slot::Busy => &self.busy,
        }
    }

    fn publish(&self) {
        let lane = self.lane;
        metrics::gauge!("musculoplan_pool_queued", "lane" => lane)
            .set(self.queued.load(Ordering::SeqCst) as f64);
        metrics::gauge!("musculoplan_pool_busy", "lane" => lane)
            .set(self.busy.load(Ordering::SeqCst) as f64);
    }
}

/// Sets a job's token when dropped: when `run` returns (past the limit, the
/// job is still running and stops), and when its future is dropped at an
/// await point (the client disconnected).
struct CancelOnDrop(Cancel);

impl Drop for CancelOnDrop {
    fn drop(&mut self) {
        self.0.cancel();
    }
}

impl Pool {
    /// A pool of `workers` (at least 1) compute slots and `queue` waiting
    /// slots; a job's wait plus compute is limited to `timeout`. Its gauges
    /// carry the label `lane` (`small`, `study`: [`super::lane`]).
    pub fn new(lane: &'static str, workers: usize, queue: usize, timeout: Duration) -> Self {
        let workers = workers.max(1);
        metrics::gauge!("musculoplan_pool_workers", "lane" => lane).set(workers as f64);
        metrics::gauge!("musculoplan_pool_queue_capacity", "lane" => lane).set(queue as f64);
        let inner = Arc::new(Inner {
            lane,
            workers,
            queue,
            timeout,
            admitted: Arc::new(Semaphore::new(workers + queue)),
            running: Arc::new(Semaphore::new(workers)),
            busy: AtomicUsize::new(0),
            queued: AtomicUsize::new(0),
        });
        inner.publish();
        Pool { inner }
    }

    /// Current occupancy.
    pub fn stats(&self) -> PoolStats {
        PoolStats {
            workers: self.inner.workers,
            queue: self.inner.queue,
            busy: self.inner.busy.load(Ordering::SeqCst),
            queued: self.inner.queued.load(Ordering::SeqCst),
        }
    }

    /// Whether a job of weight 1 would be admitted now.
    pub fn has_capacity(&self) -> bool {
        self.inner.admitted.available_permits() > 0
    }

    /// Run `job` on a blocking thread once a worker is free, inside the
    /// scope of its own [`Cancel`] token, which it is also handed (a
    /// parallel loop scopes each item in it). `weight` is the number of
    /// workers the job occupies (clamped to `1..=workers`): a batch that
    /// computes its plans in parallel takes several.
    ///
    /// Errors: [`PoolError::Overloaded`] at once when the job cannot even
    /// queue; [`PoolError::Timeout`] when waiting plus computing exceeds the
    /// limit (the token is set: the job stops at its next checkpoint and
    /// holds its worker until then); [`PoolError::Panicked`] if the job
    /// panicked. Dropping the returned future sets the token too.
    pub async fn run<T, F>(&self, weight: usize, job: F) -> Result<T, PoolError>
    where
        T: Send + 'static,
        F: FnOnce(&Cancel) -> T + Send + 'static,
    {
        let inner = &self.inner;
        let cancel = Cancel::new();
        let _cancel_on_drop = CancelOnDrop(cancel.clone());
        let weight = weight.clamp(1, inner.workers) as u32;
        let admitted = match inner.admitted.clone().try_acquire_many_owned(weight) {
            Ok(permit) => permit,
            Err(_) => {
                metrics::counter!("musculoplan_pool_rejections_total").increment(1);
                return Err(PoolError::Overloaded {
                    workers: inner.workers,
                    queue: inner.queue,
                });
            }
        };
        let work = async {
            let queued = Held::new(inner, Slot::Queued, 1);
            let running = inner
                .running
                .clone()
                .acquire_many_owned(weight)
                .await
                .map_err(|_| PoolError::Panicked)?; // never closed
            drop(queued);
            let busy = Held::new(inner, Slot::Busy, weight as usize);
            let token = cancel.clone();
            let handle = tokio::task::spawn_blocking(move || {
                let _held = (admitted, running, busy);
                token.scope(|| job(&token))
            });
            handle.await.map_err(|e| {
                tracing::error!(error = %e, "compute job failed");
                PoolError::Panicked
            })
        };
        match tokio::time::timeout(inner.timeout, work).await {
            Ok(result) => result,
            Err(_) => {
                // `_cancel_on_drop` sets the token as this returns.
                metrics::counter!("musculoplan_pool_timeouts_total").increment(1);
                Err(PoolError::Timeout {
                    limit_ms: inner.timeout.as_millis(),
                })
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::mpsc;

    /// Occupy one worker until the returned sender is dropped or sent to.
    async fn occupy(
        pool: &Pool,
    ) -> (
        mpsc::Sender<()>,
        tokio::task::JoinHandle<Result<(), PoolError>>,
    ) {
        let (tx, rx) = mpsc::channel::<()>();
        let p = pool.clone();
        let job = tokio::spawn(async move {
            p.run(1, move |_| {
                let _ = rx.recv();
            })
            .await
        });
        while pool.stats().busy == 0 {
            tokio::task::yield_now().await;
        }
        (tx, job)
    }

    #[tokio::test]
    async fn runs_jobs_and_returns_their_values() {
        let pool = Pool::new("test", 2, 0, Duration::from_secs(60));
        let v = pool.run(1, |_| (1..=10).sum::<u32>()).await.unwrap();
        assert_eq!(v, 55);
        assert_eq!(pool.stats().busy, 0);
    }

    #[tokio::test]
    async fn a_full_pool_refuses_at_once_and_recovers() {
        let pool = Pool::new("test", 1, 0, Duration::from_secs(60));
        let (tx, job) = occupy(&pool).await;
        assert!(!pool.has_capacity());
        assert_eq!(
            pool.run(1, |_| ()).await,
            Err(PoolError::Overloaded {
                workers: 1,
                queue: 0
            })
        );
        tx.send(()).unwrap();
        job.await.unwrap().unwrap();
        assert_eq!(pool.run(1, |_| 7).await, Ok(7));
    }

    #[tokio::test]
    async fn queued_jobs_wait_for_a_worker() {
        let pool = Pool::new("test", 1, 1, Duration::from_secs(60));
        let (tx, job) = occupy(&pool).await;
        let p = pool.clone();
        let waiting = tokio::spawn(async move { p.run(1, |_| 3).await });
        while pool.stats().queued == 0 {
            tokio::task::yield_now().await;
        }
        // Queue (1) and worker (1) full: a third job is refused.
        assert!(matches!(
            pool.run(1, |_| 0).await,
            Err(PoolError::Overloaded { .. })
        ));
        tx.send(()).unwrap();
        job.await.unwrap().unwrap();
        assert_eq!(waiting.await.unwrap(), Ok(3));
        assert_eq!(
            pool.stats(),
            PoolStats {
                workers: 1,
                queue: 1,
                busy: 0,
                queued: 0
            }
        );
    }

    #[tokio::test]
    async fn a_queued_job_times_out_and_is_uncounted() {
        let pool = Pool::new("test", 1, 1, Duration::from_millis(20));
        let (tx, job) = occupy(&pool).await;
        // The worker is held for longer than the limit: the queued job must time out.
        assert_eq!(
            pool.run(1, |_| ()).await,
            Err(PoolError::Timeout { limit_ms: 20 })
        );
        assert_eq!(pool.stats().queued, 0);
        // The occupying job timed out too, but still holds its worker.
        assert_eq!(job.await.unwrap(), Err(PoolError::Timeout { limit_ms: 20 }));
        assert_eq!(pool.stats().busy, 1);
        tx.send(()).unwrap();
        while pool.stats().busy != 0 {
            tokio::task::yield_now().await;
        }
        assert!(pool.has_capacity());
    }

    /// Wait until no worker is busy; bounded so that a job that ignores its
    /// token fails the test instead of hanging it.
    async fn until_idle(pool: &Pool) {
        let deadline = std::time::Instant::now() + Duration::from_secs(5);
        while pool.stats().busy != 0 {
            assert!(std::time::Instant::now() < deadline, "the job still runs");
            tokio::time::sleep(Duration::from_millis(1)).await;
        }
    }

    #[tokio::test]
    async fn a_timed_out_job_is_cancelled_and_frees_its_worker() {
        let pool = Pool::new("test", 1, 0, Duration::from_millis(20));
        // Without cancellation this job would never end.
        let r = pool
            .run(1, |_| {
                while musculoplan_core::cancel::checkpoint().is_ok() {
                    std::thread::yield_now();
                }
            })
            .await;
        assert_eq!(r, Err(PoolError::Timeout { limit_ms: 20 }));
        until_idle(&pool).await;
        assert_eq!(pool.run(1, |_| 4).await, Ok(4));
    }

    #[tokio::test]
    async fn dropping_the_request_cancels_its_job() {
        let pool = Pool::new("test", 1, 0, Duration::from_secs(60));
        let p = pool.clone();
        let request = tokio::spawn(async move {
            p.run(1, |cancel| {
                while !cancel.is_cancelled() {
                    std::thread::yield_now();
                }
            })
            .await
        });
        while pool.stats().busy == 0 {
            tokio::task::yield_now().await;
        }
        request.abort();
        until_idle(&pool).await;
    }

    #[tokio::test]
    async fn a_panicking_job_is_an_error_and_frees_its_worker() {
        let pool = Pool::new("test", 1, 0, Duration::from_secs(60));
        let r: Result<(), _> = pool.run(1, |_| panic!("boom")).await;
        assert_eq!(r, Err(PoolError::Panicked));
        assert_eq!(pool.run(1, |_| 1).await, Ok(1));
    }

    #[tokio::test]
    async fn weight_takes_several_workers() {
        let pool = Pool::new("test", 2, 0, Duration::from_secs(60));
        let (tx, job) = occupy(&pool).await;
        // One of two workers busy, no queue: a weight-2 job cannot be admitted.
        assert!(matches!(
            pool.run(2, |_| ()).await,
            Err(PoolError::Overloaded { .. })
        ));
        tx.send(()).unwrap();
        job.await.unwrap().unwrap();
        assert_eq!(pool.run(5, |_| 2).await, Ok(2)); // clamped to 2
    }
}
