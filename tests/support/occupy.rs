//! Saturation made deterministic: a test holds workers of a server's own
//! pool with jobs that block until it releases them, so no assertion
//! depends on how fast this machine is.

use std::sync::mpsc;
use std::time::Duration;

use musculoplan::http::{Pool, PoolError};
use tokio::task::JoinHandle;

/// Hold `n` workers of `pool` until the returned sender is dropped.
pub async fn occupy(
    pool: &Pool,
    n: usize,
) -> (mpsc::Sender<()>, Vec<JoinHandle<Result<(), PoolError>>>) {
    let (tx, rx) = mpsc::channel::<()>();
    let rx = std::sync::Arc::new(std::sync::Mutex::new(rx));
    let before = pool.stats().busy;
    let jobs = (0..n)
        .map(|_| {
            let (pool, rx) = (pool.clone(), rx.clone());
            tokio::spawn(async move {
                pool.run(1, move |_| {
                    // Each job waits for its own release message (or the sender's drop).
                    let _ = rx.lock().map(|r| r.recv());
                })
                .await
            })
        })
        .collect();
    wait_until(|| pool.stats().busy == before + n).await;
    (tx, jobs)
}

/// Poll `cond` every 2 ms until it holds.
pub async fn wait_until(mut cond: impl FnMut() -> bool) {
    while !cond() {
        tokio::time::sleep(Duration::from_millis(2)).await;
    }
}
