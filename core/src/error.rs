//! Errors. Numerics modules return [`ModelError`] (which value, which limit);
//! the planner attaches the request field that caused it and turns it into
//! the one client-facing [`Error`], whose [`ErrorCode`] the HTTP layer maps
//! to a status code in exactly one place.

use std::fmt;

/// A failure of the model itself: bad parameters or a pose where an
/// equation of the paper has no (well-conditioned) solution.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum ModelError {
    /// A link parameter of Table 1 is missing its physical meaning.
    #[error("link {link} {parameter} = {value} is not valid")]
    InvalidLink {
        /// 0 = link 1, 1 = link 2.
        link: usize,
        /// `mass`, `length`, `com`, `inertia` or `viscosity`.
        parameter: &'static str,
        /// The offending value.
        value: f64,
    },
    /// A coordinate is NaN or infinite.
    #[error("{what} is not a finite number")]
    NonFinite {
        /// What was not finite.
        what: &'static str,
    },
    /// Outside the reachable annulus (or too close to its singular edge).
    #[error(
        "point [{}, {}] is at distance {radius:.4} m from the shoulder; reachable (non-singular) distances are {inner:.4}..{outer:.4} m",
        point[0], point[1]
    )]
    Unreachable {
        /// The point [m].
        point: [f64; 2],
        /// Its distance from the shoulder [m].
        radius: f64,
        /// Smallest admissible distance [m].
        inner: f64,
        /// Largest admissible distance [m].
        outer: f64,
    },
    /// The end-point Jacobian is singular at this pose.
    #[error("the arm is singular at θ = [{}, {}]", theta[0], theta[1])]
    Singular {
        /// The pose [rad].
        theta: [f64; 2],
    },
    /// A muscle's attachment violates the arrangement's rules.
    #[error("muscle m{} {reason}", muscle + 1)]
    InvalidMuscle {
        /// 0-based muscle index.
        muscle: usize,
        /// What is wrong.
        reason: String,
    },
    /// `W(θd)` has rank < 2: no internal force can hold this goal (Eq. 12).
    #[error(
        "W(θ) at θ = [{}, {}] has rank < 2 (smallest singular value {sigma_min:.3e} m)",
        theta[0], theta[1]
    )]
    RankDeficient {
        /// The pose [rad].
        theta: [f64; 2],
        /// Smallest singular value of `W` [m].
        sigma_min: f64,
    },
}

/// Machine-readable error class. The wire string is [`ErrorCode::as_str`].
///
/// Deliberately exhaustive (not `#[non_exhaustive]`): the codes are the wire
/// contract, and the server's code → status map must fail to compile when a
/// code is added without a status.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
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
}

impl ErrorCode {
    /// The `error.code` string of the wire contract.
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
        }
    }
}

impl fmt::Display for ErrorCode {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

/// A request the planner cannot answer, with the field that caused it.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{}: {message}", field.as_deref().unwrap_or("request"))]
pub struct Error {
    /// Class of the error.
    pub code: ErrorCode,
    /// Request field path (`goal`, `arm.muscles[2].insertion`, ...), if any.
    pub field: Option<String>,
    /// Human-readable reason.
    pub message: String,
}

impl Error {
    /// An error about one field.
    pub fn field(code: ErrorCode, field: impl Into<String>, message: impl Into<String>) -> Self {
        Error {
            code,
            field: Some(field.into()),
            message: message.into(),
        }
    }

    /// A model error attributed to a request field.
    pub fn model(field: impl Into<String>, err: &ModelError) -> Self {
        let code = match err {
            ModelError::InvalidLink { .. } => ErrorCode::OutOfRange,
            ModelError::NonFinite { .. } => ErrorCode::NotFinite,
            ModelError::Unreachable { .. } => ErrorCode::Unreachable,
            ModelError::Singular { .. } | ModelError::RankDeficient { .. } => ErrorCode::Singular,
            ModelError::InvalidMuscle { .. } => ErrorCode::InvalidArrangement,
        };
        Error::field(code, field, err.to_string())
    }

    /// Prefixes the message with what was being done.
    pub fn with_context(mut self, context: &str) -> Self {
        self.message = format!("{context}: {}", self.message);
        self
    }

    /// The wire form of this error (docs/model.md §17).
    pub fn to_body(&self) -> musculoplan_api::ErrorBody {
        musculoplan_api::ErrorBody {
            error: musculoplan_api::ErrorDetail {
                code: self.code.as_str().to_string(),
                field: self.field.clone(),
                message: self.message.clone(),
            },
        }
    }
}

/// Decodes a JSON document into a wire type, reporting the field path of a
/// shape error (`arm.muscles[2].origin.body: invalid type ...`).
///
/// Syntax errors (not JSON at all, truncated) are [`ErrorCode::InvalidJson`]
/// with no field; well-formed JSON of the wrong shape (unknown field, wrong
/// type, missing field) is [`ErrorCode::InvalidRequest`] with the path.
pub fn decode_json<T: serde::de::DeserializeOwned>(bytes: &[u8]) -> Result<T, Error> {
    let mut de = serde_json::Deserializer::from_slice(bytes);
    let result: Result<T, _> = serde_path_to_error::deserialize(&mut de);
    let value = result.map_err(|e| {
        let path = e.path().to_string();
        let inner = e.into_inner();
        let code = match inner.classify() {
            serde_json::error::Category::Data => ErrorCode::InvalidRequest,
            _ => ErrorCode::InvalidJson,
        };
        let message = inner.to_string();
        // serde reports a missing field at its parent's path; name the
        // field itself (`goal`, `arm.links[0].mass`).
        let missing = message
            .strip_prefix("missing field `")
            .and_then(|rest| rest.split('`').next());
        let field = match (path.as_str(), missing) {
            (".", Some(name)) => Some(name.to_string()),
            (".", None) => None,
            (parent, Some(name)) => Some(format!("{parent}.{name}")),
            (parent, None) => Some(parent.to_string()),
        };
        Error {
            code,
            field,
            message,
        }
    })?;
    de.end().map_err(|e| Error {
        code: ErrorCode::InvalidJson,
        field: None,
        message: e.to_string(),
    })?;
    Ok(value)
}
