//! What the hub refuses ([`HubError`]) and why it cannot start
//! ([`HubStartError`]).
//!
//! A refusal carries its facts as fields (the rig, the execution, the
//! request field at fault) and its class as an [`ErrorCode`]; the HTTP
//! layer alone turns that code into a status (`crate::http::error::status_of`),
//! so the bridge has no table of statuses of its own.

use super::config::MIN_TOKEN_LEN;
use crate::bridge::server::credentials::{CredentialsError, Denied};
use crate::bridge::server::journal::JournalError;
use crate::bridge::shared::command::CommandError;
use crate::error::{Error, ErrorCode};

/// A request the bridge refuses.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum HubError {
    /// No token is configured.
    #[error("the motor bridge is disabled: no bridge token is configured on the server")]
    Disabled,
    /// Missing or wrong credentials.
    #[error("{reason}")]
    Unauthorized {
        /// What was wrong.
        reason: &'static str,
    },
    /// A valid credential asked for what its role does not allow.
    #[error(transparent)]
    Forbidden(#[from] Denied),
    /// The credential already holds its most sessions.
    #[error("credential {id:?} already holds {max} rig sessions, its limit")]
    TooManySessions {
        /// The credential.
        id: String,
        /// [`HubConfig::max_sessions_per_credential`](super::HubConfig::max_sessions_per_credential).
        max: usize,
    },
    /// The rig already has a session.
    #[error("rig {rig:?} is already connected (one controller per rig)")]
    RigConnected {
        /// Rig id.
        rig: String,
    },
    /// Every rig slot of the server is taken.
    #[error("the bridge already serves {max} rigs, its limit: disconnect one first")]
    TooManyRigs {
        /// [`HubConfig::max_rigs`](super::HubConfig::max_rigs).
        max: usize,
    },
    /// The rig has no session.
    #[error("rig {rig:?} is not connected")]
    RigNotConnected {
        /// Rig id.
        rig: String,
    },
    /// The rig is running another execution.
    #[error("rig {rig:?} is busy{}", execution.map(|e| format!(" with execution {e}")).unwrap_or_default())]
    RigBusy {
        /// Rig id.
        rig: String,
        /// The running execution.
        execution: Option<u64>,
    },
    /// The rig is held by a calibration run, between or during its poses.
    #[error(
        "rig {rig:?} is running calibration {calibration}: stop it first (POST /v1/calibrations/{calibration}/stop)"
    )]
    RigCalibrating {
        /// Rig id.
        rig: String,
        /// The calibration run.
        calibration: u64,
    },
    /// The e-stop is latched.
    #[error(
        "the e-stop is latched: reset it (POST /v1/bridge/estop/reset) before starting executions"
    )]
    Estopped,
    /// No such execution.
    #[error("no execution {id}")]
    NotFound {
        /// The id asked for.
        id: u64,
    },
    /// No such calibration run.
    #[error("no calibration {id}")]
    NoCalibration {
        /// The id asked for.
        id: u64,
    },
    /// A field is invalid.
    #[error("{field}: {message}")]
    Invalid {
        /// Request field.
        field: String,
        /// What is wrong.
        message: String,
    },
    /// A tracking command the rig cannot follow as it is (given as
    /// `command`, or planned from `plan`).
    #[error("{}{source}", if *planned { "the planned " } else { "" })]
    Command {
        /// What is wrong, and where in the command.
        source: CommandError,
        /// Whether the command came from the request's `plan`.
        planned: bool,
    },
    /// The journal failed.
    #[error(transparent)]
    Journal(#[from] JournalError),
}

impl From<CommandError> for HubError {
    fn from(source: CommandError) -> Self {
        HubError::Command {
            source,
            planned: false,
        }
    }
}

impl HubError {
    /// The class of the error, `error.code` of its body.
    pub fn code(&self) -> ErrorCode {
        match self {
            HubError::Disabled => ErrorCode::BridgeDisabled,
            HubError::TooManyRigs { .. } => ErrorCode::TooManyRigs,
            HubError::Unauthorized { .. } => ErrorCode::Unauthorized,
            HubError::Forbidden(_) => ErrorCode::Forbidden,
            HubError::TooManySessions { .. } => ErrorCode::TooManySessions,
            HubError::RigConnected { .. } => ErrorCode::RigConnected,
            HubError::RigNotConnected { .. } => ErrorCode::RigNotConnected,
            HubError::RigBusy { .. } | HubError::RigCalibrating { .. } => ErrorCode::RigBusy,
            HubError::Estopped => ErrorCode::EstopLatched,
            HubError::NotFound { .. } | HubError::NoCalibration { .. } => ErrorCode::NotFound,
            HubError::Invalid { .. } => ErrorCode::OutOfRange,
            HubError::Command { source, .. } => source.code(),
            HubError::Journal(_) => ErrorCode::Internal,
        }
    }

    /// The request field at fault.
    pub fn field(&self) -> Option<&str> {
        match self {
            HubError::Invalid { field, .. } => Some(field),
            // A planned command's fields are the plan response's, not the
            // request's: the request's culprit is its `plan`.
            HubError::Command { planned: true, .. } => Some("plan"),
            HubError::Command { source, .. } => Some(source.field()),
            HubError::RigConnected { .. }
            | HubError::RigNotConnected { .. }
            | HubError::RigBusy { .. }
            | HubError::RigCalibrating { .. }
            | HubError::TooManyRigs { .. } => Some("rig"),
            HubError::Forbidden(Denied::OtherRig { .. } | Denied::NotRig { .. }) => Some("rig"),
            _ => None,
        }
    }

    /// The client-facing error; a journal failure is a server fault whose
    /// details must not reach the client, so it is returned apart.
    pub fn into_error(self) -> Result<Error, JournalError> {
        if let HubError::Journal(fault) = self {
            return Err(fault);
        }
        Ok(Error {
            code: self.code(),
            field: self.field().map(str::to_string),
            message: self.to_string(),
        })
    }

    pub(super) fn invalid(field: impl Into<String>, message: impl ToString) -> HubError {
        HubError::Invalid {
            field: field.into(),
            message: message.to_string(),
        }
    }
}

/// A hub that cannot start.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum HubStartError {
    /// The token is too short.
    #[error("the bridge token must have at least {MIN_TOKEN_LEN} bytes")]
    WeakToken,
    /// The credentials cannot be used.
    #[error(transparent)]
    Credentials(#[from] CredentialsError),
    /// The caps are invalid.
    #[error("bridge caps: {0}")]
    Caps(#[from] crate::bridge::shared::safety::LimitError),
    /// Heartbeat, silence or hello timeout out of range.
    #[error(transparent)]
    Timing(#[from] super::config::TimingError),
    /// The journal cannot be opened.
    #[error(transparent)]
    Journal(#[from] JournalError),
}
