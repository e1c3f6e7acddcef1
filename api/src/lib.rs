//! Wire types of the musculoplan v1 contract (docs/model.md §17).
//!
//! This crate has no HTTP or numerics dependency so that any client (a lab
//! tool, the controller PC's bridge) can depend on it alone. Field names are
//! fixed: extend, never rename. Requests reject unknown fields so that a typo
//! never silently falls back to a default. Units are SI: metres, radians,
//! seconds, newtons, newton-metres.
//!
//! # A tour of the modules
//! - [`plan`]: `POST /v1/plan` and `POST /v1/potential` — the request (arm,
//!   start, goal, the paper's parameters) and the response (tension,
//!   optimiser report, stability, sensitivity, simulated path);
//! - [`batch`]: several plan requests in one body, answered in order;
//! - [`robustness`]: the Monte Carlo study of a plan over random plants;
//! - [`calibration`]: the arrangement fitted to measured rest poses, and
//!   the design of the tensions to measure them with;
//! - [`calibration_run`]: a calibration run on a rig over the motor bridge;
//! - [`bridge`]: the motor bridge — its WebSocket messages, executions and
//!   the frames a rig's sink receives;
//! - [`error`]: the error object of every refusal and its [`ErrorCode`]s;
//! - [`decode`]: the request decoders that sort serde's failures into
//!   those codes, with the path of the field at fault; with them `objects`
//!   (a struct is read from a JSON object only, at any depth) and `unions`
//!   (the decoders of the unions `Bound`, `Terminal`, `Simulate` and
//!   `SensitivityBound`, whose refusals list the allowed forms);
//! - [`finite`]: the check that an answer holds only finite numbers
//!   (serde_json would write NaN and ±∞ as `null`);
//! - `client` (feature `client`): a typed async client of every route.
//!
//! Every type of [`plan`] and [`error`] is re-exported at the crate root
//! (`musculoplan_api::PlanRequest`, `musculoplan_api::ErrorCode`).
//!
//! # Client
//! With the `client` feature, `client::Client` calls every route of the
//! service with these types (async, reqwest without a TLS backend), and
//! answers a refusal as `client::ClientError::Api` carrying the status and
//! the server's [`ErrorBody`]:
//!
//! ```toml
//! musculoplan-api = { version = "0.1", features = ["client"] }
//! ```
#![cfg_attr(
    feature = "client",
    doc = r#"
```no_run
use musculoplan_api::client::{Client, ClientError};
use musculoplan_api::PlanRequest;

async fn plan() -> Result<(), ClientError> {
    let client = Client::builder("http://127.0.0.1:8080")
        .timeout(std::time::Duration::from_secs(60))
        .build()?;
    let plan = client.plan(&PlanRequest::new([0.2, 0.4], [-0.2, 0.2])).await?;
    println!("k_e = {:?}", plan.k_e);
    Ok(())
}
```
"#
)]

pub mod batch;
pub mod bridge;
pub mod calibration;
pub mod calibration_run;
#[cfg(feature = "client")]
pub mod client;
pub mod decode;
pub mod error;
pub mod finite;
mod objects;
pub mod plan;
pub mod robustness;
mod tagged;
mod unions;

pub use error::{ErrorBody, ErrorCode, ErrorDetail};
pub use plan::{
    ArmSpec, AttachmentSpec, Backend, Bound, CommandReport, DesiredReport, Elbow, GridSpec,
    IntegratorKind, LeastTension, LeastTensionSkip, LinkSpec, Method, Metrics, MuscleSpec,
    OMITTED_METHOD_HEADER, OptimizerReport, PathShape, PlanRequest, PlanResponse, PlantEquilibrium,
    PotentialGrid, Sensitivity, SensitivityBound, Simulate, SimulateOptions, SimulationReport,
    Solver, StabilityReport, Terminal, TerminalMethod,
};
