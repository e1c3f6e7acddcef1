//! The execution API: `POST /v1/executions` (a tension, a plan or a
//! tracking command to stream to a rig), an execution's status and
//! timing, the list of them, the bridge's status and the e-stop's answer.

use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

use super::{LinkState, Phase, RigLimits, Telemetry};
use crate::{Bound, PlanRequest};

/// `POST /v1/executions`: run a tension command on a rig.
///
/// Give exactly one of `tension` (e.g. a plan response's `tension`), `plan`
/// (a plan request, planned first) or `command` (a tracking plan
/// response's `command`). The set-points ramp from the rig's current
/// set-point to the target (a command's first value) over `ramp` seconds
/// (lengthened if needed so that no muscle changes faster than the slew
/// limit). A constant target is then held for `hold` seconds; a command
/// (given, or planned by a `"method": "tracking"` plan) is streamed
/// resampled at `rate_hz`, then its `terminal` is held for `hold` seconds.
/// The set-points finally release back to the rig's safe set-point over
/// `release` seconds. A command the rig cannot follow as given (a value
/// outside its limits, a change faster than its slew limit) is refused,
/// never clamped or smoothed.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
#[schema(example = json!({"rig": "lab-arm-1", "tension": [0.0, 41.2, 73.5, 0.0, 12.9, 0.0], "ramp": 1.0, "hold": 8.0, "rate_hz": 500}))]
pub struct ExecutionRequest {
    /// Rig id (its controller PC must be connected).
    pub rig: String,
    /// Target tension m1..m6 [N]; must lie within the limits.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tension: Option<[f64; 6]>,
    /// A plan request whose `tension` is the target, or, for `"method":
    /// "tracking"`, whose `command` is streamed.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub plan: Option<PlanRequest>,
    /// A time-varying command to stream (a tracking plan response's
    /// `command`, as it is).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub command: Option<ExecutionCommand>,
    /// Shortest ramp duration [s].
    #[serde(default = "default_ramp")]
    #[schema(default = 1.0, minimum = 0.0, maximum = 60.0)]
    pub ramp: f64,
    /// How long the target, or a command's `terminal` after the command,
    /// is held [s].
    #[serde(default = "default_hold")]
    #[schema(default = 5.0, minimum = 0.0, maximum = 3600.0)]
    pub hold: f64,
    /// Shortest release duration [s]; omitted → `ramp`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schema(minimum = 0.0, maximum = 60.0)]
    pub release: Option<f64>,
    /// Set-point rate [Hz], at most 1000.
    #[serde(default = "default_rate")]
    #[schema(default = 500.0, minimum = 1.0, maximum = 1000.0)]
    pub rate_hz: f64,
    /// Narrows the rig's lower limit [N] (never widens it).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub v_min: Option<Bound>,
    /// Narrows the rig's upper limit [N] (never widens it).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub v_max: Option<Bound>,
    /// Narrows the rig's slew limit [N/s] (never widens it).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub slew: Option<f64>,
}

/// A tension command that varies in time, as a tracking plan response's
/// `command` carries it: `tension[k]` at `t[k]`, linear in time between
/// instants, then `terminal` from the last instant `T` on (a step at `T`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
#[schema(example = json!({"t": [0.0, 0.5, 1.0], "tension": [[0.0, 10.0, 40.0, 0.0, 20.0, 30.0], [0.0, 30.0, 60.0, 0.0, 25.0, 35.0], [0.0, 20.0, 50.0, 0.0, 30.0, 40.0]], "hold": "linear", "terminal": [0.0, 20.0, 50.0, 0.0, 30.0, 40.0]}))]
pub struct ExecutionCommand {
    /// Command instants [s]: `t[0] = 0`, strictly increasing; the last is
    /// the command's duration `T`, at most 60 s.
    pub t: Vec<f64>,
    /// The tension at each instant, m1..m6 [N]: one per instant, within the
    /// rig's limits.
    pub tension: Vec<[f64; 6]>,
    /// How the command runs between instants: `linear`.
    #[serde(default)]
    pub hold: Interpolation,
    /// The tension held from `T` on [N], within the rig's limits.
    pub terminal: [f64; 6],
    /// The planner's torque residual at each instant [N m], as a plan
    /// response reports it: optional, one per instant; journalled with the
    /// request, not streamed.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub residual: Option<Vec<f64>>,
}

/// How a command runs between its instants.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum Interpolation {
    /// Linear in time, as the planner's simulation integrates it.
    #[default]
    Linear,
}

fn default_ramp() -> f64 {
    1.0
}
fn default_hold() -> f64 {
    5.0
}
fn default_rate() -> f64 {
    500.0
}

impl ExecutionRequest {
    /// A request for `tension` on `rig` with every default.
    pub fn with_tension(rig: impl Into<String>, tension: [f64; 6]) -> Self {
        ExecutionRequest {
            rig: rig.into(),
            tension: Some(tension),
            plan: None,
            command: None,
            ramp: default_ramp(),
            hold: default_hold(),
            release: None,
            rate_hz: default_rate(),
            v_min: None,
            v_max: None,
            slew: None,
        }
    }
}

/// Life cycle of an execution.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum ExecutionState {
    /// Accepted, not streaming yet.
    Pending,
    /// Streaming frames.
    Running,
    /// Ramp, hold and release ran to the end.
    Completed,
    /// Stopped on request: released smoothly to the safe set-point.
    Stopped,
    /// Ended abnormally (e-stop, client silent or gone, server shutdown):
    /// the rig was sent to its safe set-point without a ramp, or lost.
    Aborted,
}

impl ExecutionState {
    /// Whether the execution has ended.
    pub fn is_terminal(self) -> bool {
        matches!(
            self,
            ExecutionState::Completed | ExecutionState::Stopped | ExecutionState::Aborted
        )
    }

    /// Wire word of the state.
    pub fn as_str(self) -> &'static str {
        match self {
            ExecutionState::Pending => "pending",
            ExecutionState::Running => "running",
            ExecutionState::Completed => "completed",
            ExecutionState::Stopped => "stopped",
            ExecutionState::Aborted => "aborted",
        }
    }

    /// Inverse of [`ExecutionState::as_str`].
    pub fn from_word(word: &str) -> Option<ExecutionState> {
        [
            ExecutionState::Pending,
            ExecutionState::Running,
            ExecutionState::Completed,
            ExecutionState::Stopped,
            ExecutionState::Aborted,
        ]
        .into_iter()
        .find(|s| s.as_str() == word)
    }
}

/// Send-side timing of an execution's frames, measured by the server.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct TimingStats {
    /// Number of intervals measured (frames − 1).
    pub intervals: u64,
    /// Mean interval between frames [ms].
    pub mean_ms: f64,
    /// Standard deviation of the interval (the jitter) [ms].
    pub std_ms: f64,
    /// Shortest interval [ms].
    pub min_ms: f64,
    /// Longest interval [ms].
    pub max_ms: f64,
    /// Ticks skipped because the sender fell behind (their set-points were
    /// never sent; the next frame carries the then-current one).
    pub skipped: u64,
}

/// State and record of one execution.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct ExecutionStatus {
    /// Execution id.
    pub id: u64,
    /// Rig id.
    pub rig: String,
    /// Life-cycle state.
    pub state: ExecutionState,
    /// Why it ended (or `null` while it runs / if it completed).
    #[serde(default)]
    pub reason: Option<String>,
    /// When it was accepted [Unix s].
    pub created: f64,
    /// When its first frame was sent [Unix s].
    #[serde(default)]
    pub started: Option<f64>,
    /// When it ended [Unix s].
    #[serde(default)]
    pub ended: Option<f64>,
    /// Frames sent so far.
    pub frames_sent: u64,
    /// Session `seq` of the first frame.
    #[serde(default)]
    pub first_seq: Option<u64>,
    /// Session `seq` of the last frame.
    #[serde(default)]
    pub last_seq: Option<u64>,
    /// Phase of the last frame.
    #[serde(default)]
    pub phase: Option<Phase>,
    /// Target tension [N]: the constant one, or a command's `terminal`.
    pub target: [f64; 6],
    /// Set-point the ramp started from [N].
    #[serde(default)]
    pub start_setpoint: Option<[f64; 6]>,
    /// Last set-point sent [N].
    #[serde(default)]
    pub last_setpoint: Option<[f64; 6]>,
    /// Effective limits.
    pub limits: RigLimits,
    /// Set-point rate [Hz].
    pub rate_hz: f64,
    /// Effective ramp duration [s] (≥ the requested one).
    pub ramp: f64,
    /// A command's effective duration [s], streamed after the ramp (its
    /// `T`, shortened by a stop); absent for a constant target.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub command_duration: Option<f64>,
    /// Hold duration [s] (after the command, if any).
    pub hold: f64,
    /// Effective release duration [s].
    pub release: f64,
    /// Send-side timing, once frames flowed.
    #[serde(default)]
    pub timing: Option<TimingStats>,
}

/// `GET /v1/executions`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct ExecutionList {
    /// Executions, newest first.
    pub executions: Vec<ExecutionStatus>,
}

/// One connected rig.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct RigStatus {
    /// Rig id.
    pub rig: String,
    /// Session id.
    pub session: u64,
    /// When the session started [Unix s].
    pub connected: f64,
    /// Effective limits.
    pub limits: RigLimits,
    /// Sink kind the client reported.
    pub sink: String,
    /// Last set-point the client reported or the server sent [N].
    pub setpoint: [f64; 6],
    /// Client's link state from its last heartbeat.
    pub state: LinkState,
    /// Running execution, if any.
    #[serde(default)]
    pub execution: Option<u64>,
    /// Telemetry from the last heartbeat (simulated rigs).
    #[serde(default)]
    pub telemetry: Option<Telemetry>,
}

/// `GET /v1/bridge`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct BridgeStatus {
    /// Whether the e-stop is latched (new executions are refused).
    pub estop: bool,
    /// Connected rigs.
    pub rigs: Vec<RigStatus>,
}

/// `POST /v1/bridge/estop`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct EstopResponse {
    /// Whether the e-stop is latched now.
    pub estop: bool,
    /// Rigs told to go to their safe set-point.
    pub rigs: Vec<String>,
    /// Executions aborted.
    pub aborted: Vec<u64>,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn execution_requests_reject_unknown_fields_and_take_defaults() {
        let r: ExecutionRequest =
            serde_json::from_str(r#"{"rig":"a","tension":[1,2,3,4,5,6]}"#).unwrap();
        assert_eq!(
            r,
            ExecutionRequest::with_tension("a", [1.0, 2.0, 3.0, 4.0, 5.0, 6.0])
        );
        let e = serde_json::from_str::<ExecutionRequest>(
            r#"{"rig":"a","tension":[1,2,3,4,5,6],"rate":10}"#,
        )
        .unwrap_err();
        assert!(e.to_string().contains("unknown field `rate`"), "{e}");
    }

    #[test]
    fn a_plan_responses_command_is_an_execution_command_as_it_is() {
        let report = crate::CommandReport {
            t: vec![0.0, 0.01, 0.02],
            tension: vec![[1.0; 6], [2.0; 6], [3.0; 6]],
            hold: "linear".into(),
            terminal: [2.5; 6],
            residual: vec![0.0, 1e-12, 0.0],
        };
        let body = serde_json::json!({"rig": "a", "command": report});
        let r: ExecutionRequest = serde_json::from_value(body).unwrap();
        let c = r.command.unwrap();
        assert_eq!((c.t, c.tension), (report.t, report.tension));
        assert_eq!(
            (c.hold, c.terminal),
            (Interpolation::Linear, report.terminal)
        );
        assert_eq!(c.residual, Some(report.residual));
        // `hold` defaults to linear, and nothing else is accepted.
        let c: ExecutionCommand = serde_json::from_str(
            r#"{"t":[0,1],"tension":[[0,0,0,0,0,0],[1,1,1,1,1,1]],"terminal":[1,1,1,1,1,1]}"#,
        )
        .unwrap();
        assert_eq!((c.hold, c.residual), (Interpolation::Linear, None));
        for bad in [
            r#"{"t":[0,1],"tension":[],"terminal":[1,1,1,1,1,1],"hold":"cubic"}"#,
            r#"{"t":[0,1],"tension":[],"terminal":[1,1,1,1,1,1],"dt":0.01}"#,
        ] {
            assert!(
                serde_json::from_str::<ExecutionCommand>(bad).is_err(),
                "{bad}"
            );
        }
    }

    #[test]
    fn states_round_trip_by_word() {
        for s in ["pending", "running", "completed", "stopped", "aborted"] {
            assert_eq!(ExecutionState::from_word(s).unwrap().as_str(), s);
        }
    }
}
