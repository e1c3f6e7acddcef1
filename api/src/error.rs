//! The error vocabulary of the wire (docs/model.md §17): every refusal is
//! the object `{"error": {"code", "field", "message"}}` ([`ErrorBody`]),
//! whose `code` is one [`ErrorCode`].
//!
//! A code is a snake_case string on the wire (`unreachable`,
//! `payload_too_large`). Codes are only ever added, never renamed. A client
//! built against an older version of this crate does not know a code that
//! a newer server added: decoding such an [`ErrorDetail`] fails, so the
//! typed client (feature `client`) reads the error object with the raw
//! string first and answers `ClientError::UnknownCode` with the code as
//! sent, rather than losing the refusal in a decode error.

use std::fmt;

use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

/// Machine-readable error class, one snake_case string on the wire. Codes
/// are added, never renamed; a client that meets a code it does not know
/// can still act on the HTTP status.
//
// Deliberately exhaustive (not `#[non_exhaustive]`): the codes are the wire
// contract, and the server's code → status map must fail to compile when a
// code is added without a status.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum ErrorCode {
    /// The body is not JSON, or not of the request's shape.
    InvalidJson,
    /// Well-formed JSON of the wrong shape (unknown field, wrong type).
    InvalidRequest,
    /// A malformed request line (a path parameter that does not parse).
    BadRequest,
    /// A field has a value outside its documented range.
    OutOfRange,
    /// A number is NaN or infinite.
    NotFinite,
    /// A point is outside the workspace.
    Unreachable,
    /// A pose is singular.
    Singular,
    /// The muscle arrangement is not valid.
    InvalidArrangement,
    /// No tension satisfies the bounds (Eq. 21).
    Infeasible,
    /// The optimiser failed.
    SolverFailed,
    /// The simulation failed.
    SimulationFailed,
    /// A requested feature is not available.
    NotImplemented,
    /// The request body exceeds the server's limit.
    PayloadTooLarge,
    /// The body is not declared as `application/json`.
    UnsupportedMediaType,
    /// No route matches the path, or a named resource does not exist.
    NotFound,
    /// The route exists but not for this HTTP method.
    MethodNotAllowed,
    /// The client took too long to send its request.
    RequestTimeout,
    /// The worker pool and its queue are full; retry later.
    Overloaded,
    /// The computation did not finish within the server's time limit.
    Timeout,
    /// An unexpected server fault (details are logged, never returned).
    Internal,
    /// The motor bridge has no bearer token configured: it is off, never open.
    BridgeDisabled,
    /// The bearer token of the motor bridge is missing or wrong.
    Unauthorized,
    /// The bridge credential is valid but its role does not allow this.
    Forbidden,
    /// The bridge credential already holds its most rig sessions.
    TooManySessions,
    /// Every rig slot of the motor bridge is taken.
    TooManyRigs,
    /// The rig already has a controller connected (one per rig).
    RigConnected,
    /// The rig has no controller connected.
    RigNotConnected,
    /// The rig is running another execution.
    RigBusy,
    /// The motor bridge's e-stop is latched until it is reset.
    EstopLatched,
    /// A rig id is missing or not of the allowed characters.
    InvalidRig,
    /// The bridge's socket route was called without a WebSocket upgrade.
    UpgradeRequired,
}

impl ErrorCode {
    /// Every code, in declaration order.
    pub const ALL: [ErrorCode; 31] = [
        ErrorCode::InvalidJson,
        ErrorCode::InvalidRequest,
        ErrorCode::BadRequest,
        ErrorCode::OutOfRange,
        ErrorCode::NotFinite,
        ErrorCode::Unreachable,
        ErrorCode::Singular,
        ErrorCode::InvalidArrangement,
        ErrorCode::Infeasible,
        ErrorCode::SolverFailed,
        ErrorCode::SimulationFailed,
        ErrorCode::NotImplemented,
        ErrorCode::PayloadTooLarge,
        ErrorCode::UnsupportedMediaType,
        ErrorCode::NotFound,
        ErrorCode::MethodNotAllowed,
        ErrorCode::RequestTimeout,
        ErrorCode::Overloaded,
        ErrorCode::Timeout,
        ErrorCode::Internal,
        ErrorCode::BridgeDisabled,
        ErrorCode::Unauthorized,
        ErrorCode::Forbidden,
        ErrorCode::TooManySessions,
        ErrorCode::TooManyRigs,
        ErrorCode::RigConnected,
        ErrorCode::RigNotConnected,
        ErrorCode::RigBusy,
        ErrorCode::EstopLatched,
        ErrorCode::InvalidRig,
        ErrorCode::UpgradeRequired,
    ];

    /// The `error.code` string of the wire contract (what serde writes).
    pub fn as_str(self) -> &'static str {
        match self {
            ErrorCode::InvalidJson => "invalid_json",
            ErrorCode::InvalidRequest => "invalid_request",
            ErrorCode::BadRequest => "bad_request",
            ErrorCode::OutOfRange => "out_of_range",
            ErrorCode::NotFinite => "not_finite",
            ErrorCode::Unreachable => "unreachable",
            ErrorCode::Singular => "singular",
            ErrorCode::InvalidArrangement => "invalid_arrangement",
            ErrorCode::Infeasible => "infeasible",
            ErrorCode::SolverFailed => "solver_failed",
            ErrorCode::SimulationFailed => "simulation_failed",
            ErrorCode::NotImplemented => "not_implemented",
            ErrorCode::PayloadTooLarge => "payload_too_large",
            ErrorCode::UnsupportedMediaType => "unsupported_media_type",
            ErrorCode::NotFound => "not_found",
            ErrorCode::MethodNotAllowed => "method_not_allowed",
            ErrorCode::RequestTimeout => "request_timeout",
            ErrorCode::Overloaded => "overloaded",
            ErrorCode::Timeout => "timeout",
            ErrorCode::Internal => "internal",
            ErrorCode::BridgeDisabled => "bridge_disabled",
            ErrorCode::Unauthorized => "unauthorized",
            ErrorCode::Forbidden => "forbidden",
            ErrorCode::TooManySessions => "too_many_sessions",
            ErrorCode::TooManyRigs => "too_many_rigs",
            ErrorCode::RigConnected => "rig_connected",
            ErrorCode::RigNotConnected => "rig_not_connected",
            ErrorCode::RigBusy => "rig_busy",
            ErrorCode::EstopLatched => "estop_latched",
            ErrorCode::InvalidRig => "invalid_rig",
            ErrorCode::UpgradeRequired => "upgrade_required",
        }
    }

    /// The code of a wire string, or `None` for a string this version of
    /// the contract does not know.
    pub fn from_wire(code: &str) -> Option<ErrorCode> {
        ErrorCode::ALL.into_iter().find(|c| c.as_str() == code)
    }
}

impl fmt::Display for ErrorCode {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

/// Error body of every failed request.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[schema(example = json!({"error": {"code": "unreachable", "field": "goal", "message": "point [0.9, 0] is at distance 0.9000 m from the shoulder; reachable (non-singular) distances are 0.0820..0.5480 m"}}))]
pub struct ErrorBody {
    /// The error.
    pub error: ErrorDetail,
}

impl From<ErrorDetail> for ErrorBody {
    fn from(error: ErrorDetail) -> Self {
        ErrorBody { error }
    }
}

/// Machine-readable error.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct ErrorDetail {
    /// Error class: `invalid_json`, `out_of_range`, `not_finite`, `unreachable`,
    /// `singular`, `invalid_arrangement`, `infeasible`, `solver_failed`, ...
    pub code: ErrorCode,
    /// The request field at fault (`goal`, `arm.muscles[2]`, ...), if any.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub field: Option<String>,
    /// Human-readable reason.
    pub message: String,
}

/// `field: message`, or `request: message` without a field.
impl fmt::Display for ErrorDetail {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let field = self.field.as_deref().unwrap_or("request");
        write!(f, "{field}: {}", self.message)
    }
}

impl std::error::Error for ErrorDetail {}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn all_lists_every_code_once_in_declaration_order() {
        for (i, code) in ErrorCode::ALL.into_iter().enumerate() {
            assert_eq!(code as usize, i, "{code}");
        }
    }

    #[test]
    fn the_wire_string_is_what_serde_writes_and_reads() {
        for code in ErrorCode::ALL {
            let wire = serde_json::to_value(code).unwrap();
            assert_eq!(wire, code.as_str());
            assert_eq!(serde_json::from_value::<ErrorCode>(wire).unwrap(), code);
            assert_eq!(ErrorCode::from_wire(code.as_str()), Some(code));
        }
        assert_eq!(ErrorCode::from_wire("a_code_from_the_future"), None);
    }

    #[test]
    fn a_detail_without_field_omits_it() {
        let detail = ErrorDetail {
            code: ErrorCode::Overloaded,
            field: None,
            message: "busy".into(),
        };
        let json = serde_json::to_string(&ErrorBody::from(detail.clone())).unwrap();
        assert_eq!(json, r#"{"error":{"code":"overloaded","message":"busy"}}"#);
        assert_eq!(detail.to_string(), "request: busy");
    }
}
