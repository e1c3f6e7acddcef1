//! The cost bound around the pool: a request's predicted cost (the core's
//! [`cost`](crate::cost) model, docs/model.md §24) is checked against the
//! server's `--max-cost` before it is queued — 422 naming the field that
//! dominates, with the cost and the bound — and a request that runs out of
//! time answers a 504 that says what it cost and which fields reduce it.

use musculoplan_core::cancel::Cancel;
use musculoplan_core::cost::Cost;

use super::AppState;
use super::error::ApiError;
use super::pool::{Pool, PoolError};
use crate::error::ErrorCode;

/// Refuse `cost` over the server's bound, else run `job` on `pool` (see
/// [`Pool::run`]); a timeout's message names the cost and its fields.
pub async fn run<T, F>(
    state: &AppState,
    pool: &Pool,
    weight: usize,
    cost: Cost,
    job: F,
) -> Result<T, ApiError>
where
    T: Send + 'static,
    F: FnOnce(&Cancel) -> T + Send + 'static,
{
    cost.check(state.config().max_cost)?;
    pool.run(weight, job).await.map_err(|e| match e {
        PoolError::Timeout { .. } => timed_out(&e, &cost),
        e => ApiError::from(e),
    })
}

/// The 504 of a request that ran out of time: the limit, the predicted
/// cost, and the fields that dominate it, largest first.
fn timed_out(e: &PoolError, cost: &Cost) -> ApiError {
    let fields: Vec<&str> = cost
        .reducible()
        .into_iter()
        .take(3)
        .map(|t| t.field.as_str())
        .collect();
    let reduce = if fields.is_empty() {
        String::new()
    } else {
        format!("; reduce {} to make it cheaper", fields.join(", "))
    };
    ApiError::new(
        ErrorCode::Timeout,
        format!(
            "{e} and was stopped; the request was predicted to cost {} (docs/model.md §24){reduce}",
            cost.summary()
        ),
    )
}
