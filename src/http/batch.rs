//! `POST /v1/batch`: several plans in one request, answered in order (the
//! wire types are `musculoplan_api::batch`'s).

use axum::body::{Body, Bytes};
use axum::extract::State;
use axum::http::{HeaderValue, header};
use axum::response::Response;
pub use musculoplan_api::batch::{BatchRequest, BatchResponse, BatchResult};
use musculoplan_api::{PlanRequest, PlanResponse};
use rayon::prelude::*;

use super::error::ApiError;
use super::error_catalogue::JsonBodyErrors;
use super::json::{ApiJson, finite_answer};
use super::lane::Work;
use super::{AppState, budget};
use crate::cancel::{Cancel, Cancelled, checkpoint};
use crate::error::{Error, ErrorCode};

/// Most plan requests one batch may hold.
pub const MAX_BATCH: usize = 64;

/// The outcome of one plan of a batch, as its slot of the response; a plan
/// holding a NaN or an infinity is an `internal` error in its slot
/// ([`finite_answer`]).
fn result_of(r: Result<PlanResponse, Error>) -> BatchResult {
    match r
        .map_err(ApiError::from)
        .and_then(|plan| finite_answer(&plan).map(|()| plan))
    {
        Ok(plan) => BatchResult::Plan(Box::new(plan)),
        Err(e) => BatchResult::Error(e.0.to_body()),
    }
}

/// Why a batch has no encoded results.
#[derive(Debug, thiserror::Error)]
pub enum Encoded {
    /// The computation's token was set (each item checks it first, and its
    /// plan at every long loop).
    #[error(transparent)]
    Cancelled(#[from] Cancelled),
    /// A result did not encode (a bug).
    #[error(transparent)]
    Json(#[from] serde_json::Error),
}

/// Plans every request on rayon's pool and encodes each result right after
/// it is planned, on the same thread: `parts[i]` is
/// `serde_json::to_vec(&BatchResult)` of request `i`. Each item runs under
/// the caller's [`Cancel`] token.
///
/// Why not plan, then let axum's `Json` encode: the nine paper presets with
/// their default 5 s simulations answer about 4 MB of JSON, and encoding it on
/// one async thread took as long as planning on all cores
/// (docs/benchmarks.md). Encoding here spreads it over the cores and keeps
/// this CPU work inside the worker pool's accounting.
pub fn plan_and_encode(requests: &[PlanRequest]) -> Result<Vec<Vec<u8>>, Encoded> {
    let cancel = Cancel::current();
    let parts = requests
        .par_iter()
        .map(|r| {
            cancel.scope(|| {
                checkpoint()?;
                Ok(serde_json::to_vec(&result_of(crate::planner::plan(r)))?)
            })
        })
        .collect::<Result<Vec<_>, Encoded>>()?;
    // A plan cancelled midway reads as its error slot: the batch is void.
    checkpoint()?;
    Ok(parts)
}

/// The body `{"results":[p0,p1,…]}` as chunks around the encoded results
/// `p_i`, which are moved, not copied: a second buffer of the whole response
/// would double the memory a large batch needs.
fn body_chunks(parts: Vec<Vec<u8>>) -> Vec<Bytes> {
    let mut chunks = Vec::with_capacity(2 * parts.len() + 1);
    chunks.push(Bytes::from_static(br#"{"results":["#));
    for (i, part) in parts.into_iter().enumerate() {
        if i > 0 {
            chunks.push(Bytes::from_static(b","));
        }
        chunks.push(Bytes::from(part));
    }
    chunks.push(Bytes::from_static(b"]}"));
    chunks
}

/// Plan every request of the list (in parallel) and answer them in order.
/// A request that fails yields its error object in its slot; the batch as
/// a whole fails only when it is malformed, too long, or the server is busy.
#[utoipa::path(
    post,
    path = "/v1/batch",
    tag = "planning",
    request_body(
        content = BatchRequest,
        example = json!({"requests": [
            {"start": [0.2, 0.4], "goal": [-0.2, 0.2], "method": "conventional", "simulate": false},
            {"start": [-0.2, 0.3], "goal": [-0.094, 0.406], "arrival_time": 1.0, "simulate": false},
            {"start": [-0.2, 0.3], "goal": [0.9, 0.0], "simulate": false}
        ]})
    ),
    responses(
        (status = 200, description = "One result per request, in order", body = BatchResponse),
        JsonBodyErrors,
    )
)]
pub async fn batch(
    State(state): State<AppState>,
    ApiJson(batch): ApiJson<BatchRequest>,
) -> Result<Response, ApiError> {
    let n = batch.requests.len();
    if !(1..=MAX_BATCH).contains(&n) {
        return Err(Error::field(
            ErrorCode::OutOfRange,
            "requests",
            format!("a batch holds 1 to {MAX_BATCH} requests, not {n}"),
        )
        .into());
    }
    // Its answers are held until the last is sent: bounded in sum.
    crate::answer_size::check_batch(&batch.requests)?;
    // The batch is spread over the cores: it occupies up to `n` workers.
    let cost = crate::cost::batch(&batch.requests);
    let parts = budget::run(&state, state.pool_for(Work::Study), n, cost, move |_| {
        plan_and_encode(&batch.requests)
    })
    .await?
    .map_err(|e| match e {
        Encoded::Cancelled(c) => ApiError::from(Error::cancelled(c)),
        Encoded::Json(e) => ApiError::internal(e),
    })?;
    let chunks = body_chunks(parts);
    let length: usize = chunks.iter().map(Bytes::len).sum();
    let stream =
        futures_util::stream::iter(chunks.into_iter().map(Ok::<_, std::convert::Infallible>));
    let mut response = Response::new(Body::from_stream(stream));
    let headers = response.headers_mut();
    headers.insert(
        header::CONTENT_TYPE,
        HeaderValue::from_static("application/json"),
    );
    // A streamed body has no length of its own; hyper frames it by this header.
    headers.insert(header::CONTENT_LENGTH, HeaderValue::from(length));
    Ok(response)
}

#[cfg(test)]
mod tests {
    use super::*;
    use musculoplan_api::{Method, Simulate};

    fn requests() -> Vec<PlanRequest> {
        let mut reqs: Vec<PlanRequest> = crate::scenarios::all()
            .into_iter()
            .map(|(_, r)| r)
            .collect();
        for r in &mut reqs {
            r.simulate = Some(Simulate::Enabled(false));
        }
        reqs.insert(1, PlanRequest::new([0.2, 0.4], [0.9, 0.0])); // unreachable
        reqs[2].method = Method::Conventional;
        reqs
    }

    fn concatenated(parts: Vec<Vec<u8>>) -> Vec<u8> {
        body_chunks(parts).concat()
    }

    #[test]
    fn the_chunks_are_the_bytes_of_the_whole_response() {
        let results: Vec<BatchResult> = requests()
            .iter()
            .map(|r| result_of(crate::planner::plan(r)))
            .collect();
        let parts: Vec<Vec<u8>> = results
            .iter()
            .map(|r| serde_json::to_vec(r).unwrap())
            .collect();
        let first = parts[0].clone();
        let whole = serde_json::to_vec(&BatchResponse { results }).unwrap();
        assert_eq!(concatenated(parts), whole);
        let mut one = br#"{"results":["#.to_vec();
        one.extend_from_slice(&first);
        one.extend_from_slice(b"]}");
        assert_eq!(concatenated(vec![first]), one);
    }

    #[test]
    fn plan_and_encode_answers_every_request_in_order() {
        let reqs = requests();
        let body = concatenated(plan_and_encode(&reqs).unwrap());
        let decoded: BatchResponse = serde_json::from_slice(&body).unwrap();
        assert_eq!(decoded.results.len(), reqs.len());
        for (i, (got, req)) in decoded.results.iter().zip(&reqs).enumerate() {
            match (got, crate::planner::plan(req)) {
                (BatchResult::Plan(got), Ok(want)) => {
                    assert_eq!(got.method, want.method, "results[{i}]");
                    for j in 0..6 {
                        let (g, w) = (got.tension[j], want.tension[j]);
                        // Decimal round trip: equal to within the parser's last bit.
                        assert!(
                            (g - w).abs() <= 4.0 * f64::EPSILON * w.abs(),
                            "results[{i}]"
                        );
                    }
                }
                (BatchResult::Error(got), Err(want)) => assert_eq!(*got, want.to_body()),
                (got, want) => panic!("results[{i}]: {got:?} vs {want:?}"),
            }
        }
        assert!(matches!(decoded.results[1], BatchResult::Error(_)));
    }
}
