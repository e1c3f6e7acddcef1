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
    #[error("link {} {parameter} = {} is not valid: {valid}", .link + 1, Num(*.value))]
    InvalidLink {
        /// 0 = link 1, 1 = link 2.
        link: usize,
        /// `mass`, `length`, `com`, `inertia` or `viscosity`.
        parameter: &'static str,
        /// The offending value.
        value: f64,
        /// The valid range, in words (`must satisfy 0 ≤ com ≤ length = 0.25 m`).
        valid: String,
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
        /// The point \[m\].
        point: [f64; 2],
        /// Its distance from the shoulder \[m\].
        radius: f64,
        /// Smallest admissible distance \[m\].
        inner: f64,
        /// Largest admissible distance \[m\].
        outer: f64,
    },
    /// The end-point Jacobian is singular at this pose.
    #[error("the arm is singular at θ = [{}, {}]", theta[0], theta[1])]
    Singular {
        /// The pose \[rad\].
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
        /// The pose \[rad\].
        theta: [f64; 2],
        /// Smallest singular value of `W` \[m\].
        sigma_min: f64,
    },
}

/// A number as a message shows it: plain where that is short (`0.25`,
/// `300`), in scientific notation otherwise (`1e308`, not 309 digits).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Num(pub f64);

impl fmt::Display for Num {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let x = self.0.abs();
        if x == 0.0 || !x.is_finite() || (1e-4..1e7).contains(&x) {
            write!(f, "{}", self.0)
        } else {
            write!(f, "{:e}", self.0)
        }
    }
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

    /// A cancelled computation (see [`crate::cancel`]): the class of one
    /// that ran out of time (`timeout`), with no field — the request was
    /// valid, it was just no longer waited for. A plain function, not a
    /// `From`, so that `?` on an `Error` never needs its source spelled out.
    pub fn cancelled(e: crate::cancel::Cancelled) -> Self {
        Error {
            code: ErrorCode::Timeout,
            field: None,
            message: e.to_string(),
        }
    }

    /// Appends a hint on what to change to the message.
    pub fn with_hint(mut self, hint: &str) -> Self {
        self.message = format!("{} ({hint})", self.message);
        self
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
///
/// A leading UTF-8 byte-order mark (which some Windows editors write) is
/// skipped. An array longer than its schema allows (`start: [x, y, z]`) is a
/// shape error too, not the syntax error serde_json classes it as.
pub fn decode_json<T: serde::de::DeserializeOwned>(bytes: &[u8]) -> Result<T, Error> {
    let bytes = bytes.strip_prefix(UTF8_BOM).unwrap_or(bytes);
    let mut de = serde_json::Deserializer::from_slice(bytes);
    let result: Result<T, _> = serde_path_to_error::deserialize(&mut de);
    let value = result.map_err(|e| {
        let path = e.path().to_string();
        let inner = e.into_inner();
        let mut message = inner.to_string();
        let code = match inner.classify() {
            serde_json::error::Category::Data => ErrorCode::InvalidRequest,
            // Inside a value, "trailing characters" can only be the end of
            // a fixed-length array that is not there: well-formed JSON of
            // the wrong shape.
            serde_json::error::Category::Syntax
                if path != "." && message.starts_with("trailing characters") =>
            {
                message = format!("too many elements for this array ({message})");
                ErrorCode::InvalidRequest
            }
            // `1e999` is well-formed JSON whose value no f64 holds: the
            // same refusal as any other non-finite number, at its field.
            serde_json::error::Category::Syntax if message.starts_with("number out of range") => {
                message = format!("must be a finite number ({message})");
                ErrorCode::NotFinite
            }
            _ => ErrorCode::InvalidJson,
        };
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

/// The UTF-8 byte-order mark.
const UTF8_BOM: &[u8] = b"\xEF\xBB\xBF";

/// Decodes a request body, which must be a JSON object: serde would
/// otherwise read an array positionally as a request (`[null, [0.2, 0.4],
/// [-0.2, 0.2]]` as `arm`, `start`, `goal`), which the contract does not
/// allow. Syntax errors keep their [`ErrorCode::InvalidJson`].
pub fn decode_object<T: serde::de::DeserializeOwned>(bytes: &[u8]) -> Result<T, Error> {
    let text = bytes.strip_prefix(UTF8_BOM).unwrap_or(bytes);
    if text.iter().find(|b| !b.is_ascii_whitespace()) == Some(&b'{') {
        return decode_json(text);
    }
    let got = match decode_json::<serde_json::Value>(text)? {
        serde_json::Value::Array(_) => {
            "an array (several plan requests go to /v1/batch as {\"requests\": [...]})"
        }
        serde_json::Value::Number(_) => "a number",
        serde_json::Value::String(_) => "a string",
        serde_json::Value::Bool(_) => "a boolean",
        serde_json::Value::Null => "null",
        serde_json::Value::Object(_) => return decode_json(text),
    };
    Err(Error {
        code: ErrorCode::InvalidRequest,
        field: None,
        message: format!("expected an object, got {got}"),
    })
}
