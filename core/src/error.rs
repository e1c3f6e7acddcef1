//! Errors. Numerics modules return [`ModelError`] (which value, which limit);
//! the planner attaches the request field that caused it and turns it into
//! the one client-facing [`Error`], whose [`ErrorCode`] the HTTP layer maps
//! to a status code in exactly one place. [`Error::model`] is the one place
//! a model error becomes a code.

use std::fmt;

/// The wire's error classes, defined by the `api` crate with the rest of the
/// error object. Re-exported here because every numerics module that refuses
/// a request names its code next to the domain error it maps
/// (`crate::error::{Error, ErrorCode}`).
pub use musculoplan_api::ErrorCode;
use musculoplan_api::ErrorDetail;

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

    /// A refusal of the wire itself (a body that does not decode, see
    /// [`musculoplan_api::decode`]), answered like the planner's own.
    pub fn from_detail(e: ErrorDetail) -> Self {
        Error {
            code: e.code,
            field: e.field,
            message: e.message,
        }
    }

    /// The wire form of this error (docs/model.md §17).
    pub fn to_body(&self) -> musculoplan_api::ErrorBody {
        ErrorDetail {
            code: self.code,
            field: self.field.clone(),
            message: self.message.clone(),
        }
        .into()
    }
}
