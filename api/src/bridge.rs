//! Motor-bridge wire types (v1): the WebSocket protocol between the service
//! and a controller PC, the execution API, and the frames a rig receives.
//!
//! # Roles
//! The **service** turns a plan's tension command — a constant tension (a
//! plan's `tension`, Eqs. 10–11) or a tracking plan's time-varying
//! `command` — into a stream of set-points: a smooth ramp from the rig's
//! current set-point to the command's first value, the command (a hold of
//! the constant, or the tracking command resampled at the stream's rate,
//! then its terminal tension held), and a release back to the rig's safe
//! set-point. The **controller PC** (`musculoplan bridge`) holds one
//! WebSocket per rig (`GET /v1/bridge?rig=ID`, `Authorization: Bearer
//! TOKEN`), re-checks every set-point against the rig's limits and forwards
//! it to a **sink** (UDP, serial, a ROS 2 topic, stdout or a simulated rig).
//!
//! # WebSocket messages
//! Every message is one JSON text message with a `"type"` tag.
//!
//! Client → server ([`ClientMessage`]):
//! 1. `hello` first, within the server's hello timeout: protocol version, the
//!    rig's limits ([`RigLimits`]), its current set-point and watchdog.
//! 2. `heartbeat` every `heartbeat_ms` (from the welcome): last applied
//!    sequence number, applied set-point, link state, optional telemetry.
//!
//! Server → client ([`ServerMessage`]):
//! - `welcome` once, after a valid hello: session id, heartbeat interval and
//!   timeout, and the effective limits (the intersection of the rig's and the
//!   server's).
//! - `frame` ([`Frame`]): `{"type":"frame","seq":17,"t":0.034,
//!   "tension":[..6 N..],"phase":"ramp"}`, at a steady `rate_hz` while an
//!   execution runs. `seq` increases by one per frame within a session (a
//!   WebSocket connection) and restarts with each new session; `t` is the
//!   execution's time \[s\] since its first frame.
//! - `heartbeat` every `heartbeat_ms`.
//! - `execution`: an execution started or ended on this rig.
//! - `estop`: drop to the safe set-point now.
//!
//! A server that hears nothing from the client for `timeout_ms` aborts the
//! running execution and closes the connection; a client that hears nothing
//! for `timeout_ms` reconnects. Frames are the only messages the client's
//! watchdog counts.
//!
//! # Sink frames
//! What the controller PC writes to the rig is a [`SinkFrame`]: the server's
//! frame after the bridge's own clamp and slew limit, renumbered with the
//! bridge's own `seq` (monotonic for the bridge's lifetime, across
//! reconnects), plus where it came from ([`FrameSource`]).
//!
//! ## UDP binary layout, version 1 (little-endian, 60 bytes)
//! | offset | size | type | field |
//! |---|---|---|---|
//! | 0 | 4 | bytes | magic `"MPBF"` ([`SINK_MAGIC`]) |
//! | 4 | 1 | u8 | layout version = 1 ([`SINK_LAYOUT_VERSION`]) |
//! | 5 | 1 | u8 | phase: 0 ramp, 1 hold, 2 release, 3 safe |
//! | 6 | 1 | u8 | flags: bit 0 = the bridge clamped or slew-limited this set-point; other bits 0 |
//! | 7 | 1 | u8 | source: 0 server, 1 watchdog, 2 e-stop, 3 link lost, 4 shutdown, 5 startup |
//! | 8 | 8 | u64 | `seq`: bridge output counter, +1 per frame |
//! | 16 | 8 | u64 | `server_seq`: the server frame's `seq` (the last one, for local frames) |
//! | 24 | 8 | f64 | `t`: execution time \[s\] |
//! | 32 | 24 | 6 × f32 | tension m1..m6 \[N\] |
//! | 56 | 4 | u32 | CRC-32 (IEEE 802.3, reflected, poly `0xEDB88320`, init and final XOR `0xFFFFFFFF`) of bytes 0..56 |
//!
//! A receiver must drop a datagram whose length, magic, version or CRC is
//! wrong; it must apply set-points only in increasing `seq`.
//!
//! With `?format=json` each datagram is instead one [`SinkFrame`] as JSON.
//!
//! ## Serial line format, version 1
//! One ASCII line per frame, NMEA style:
//! `$MPB1,<seq>,<server_seq>,<t>,<phase>,<flags>,<source>,<T1>,…,<T6>*<CS>\r\n`
//! with `t` to 6 decimals, tensions in newtons to 3 decimals, `phase` and
//! `source` as words (`ramp`, `watchdog`, …), `flags` decimal, and `CS` two
//! upper-case hex digits: the XOR of every byte between `$` and `*`.
//! With `?format=json` each line is a [`SinkFrame`] as JSON.

use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

use crate::tagged::tagged_schema;
use crate::{Bound, PlanRequest};

/// Protocol version of the WebSocket messages in this module.
pub const PROTOCOL_VERSION: u32 = 1;
/// Highest set-point rate an execution may ask for [Hz].
pub const MAX_RATE_HZ: f64 = 1000.0;
/// First four bytes of a binary sink datagram.
pub const SINK_MAGIC: [u8; 4] = *b"MPBF";
/// Version of the binary sink layout (byte 4).
pub const SINK_LAYOUT_VERSION: u8 = 1;
/// Size of a binary sink datagram [bytes].
pub const SINK_FRAME_LEN: usize = 60;

/// Phase of an execution a set-point belongs to.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum Phase {
    /// Smooth blend from the rig's set-point to the target tension (a
    /// command's first value).
    Ramp,
    /// The plan's command: the target tension held constant (the paper's
    /// step input, Eq. 10), or a tracking command followed, then its
    /// terminal tension held.
    Hold,
    /// Smooth blend from the current set-point back to the safe set-point.
    Release,
    /// The rig's safe set-point (end of an execution, stop, e-stop, watchdog).
    Safe,
}

impl Phase {
    /// Wire word of the phase.
    pub fn as_str(self) -> &'static str {
        match self {
            Phase::Ramp => "ramp",
            Phase::Hold => "hold",
            Phase::Release => "release",
            Phase::Safe => "safe",
        }
    }

    /// Code of the phase in the binary layout (byte 5).
    pub fn code(self) -> u8 {
        match self {
            Phase::Ramp => 0,
            Phase::Hold => 1,
            Phase::Release => 2,
            Phase::Safe => 3,
        }
    }

    /// Inverse of [`Phase::code`].
    pub fn from_code(code: u8) -> Option<Phase> {
        Some(match code {
            0 => Phase::Ramp,
            1 => Phase::Hold,
            2 => Phase::Release,
            3 => Phase::Safe,
            _ => return None,
        })
    }

    /// Inverse of [`Phase::as_str`].
    pub fn from_word(word: &str) -> Option<Phase> {
        [Phase::Ramp, Phase::Hold, Phase::Release, Phase::Safe]
            .into_iter()
            .find(|p| p.as_str() == word)
    }
}

/// One tension set-point streamed by the server.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, ToSchema)]
#[schema(example = json!({"seq": 17, "t": 0.034, "tension": [0.0, 12.5, 3.1, 0.0, 7.2, 4.4], "phase": "ramp"}))]
pub struct Frame {
    /// Sequence number: +1 per frame within a session, from 1.
    pub seq: u64,
    /// Execution time of this set-point [s] (0 at the first frame).
    pub t: f64,
    /// Tension m1..m6 [N], within the rig's limits.
    pub tension: [f64; 6],
    /// Phase of the execution.
    pub phase: Phase,
}

/// A rig's tension limits, declared by its controller PC.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
#[schema(example = json!({"v_min": [0.0, 0.0, 0.0, 0.0, 0.0, 0.0], "v_max": [500.0, 500.0, 500.0, 500.0, 500.0, 500.0], "slew": 2000.0, "safe": [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]}))]
pub struct RigLimits {
    /// Lowest tension per muscle [N] (a pretension, or 0).
    pub v_min: [f64; 6],
    /// Highest tension per muscle [N].
    pub v_max: [f64; 6],
    /// Largest rate of change of any muscle's set-point [N/s].
    pub slew: f64,
    /// The rig's safe set-point [N], within `[v_min, v_max]`: where the
    /// watchdog, an e-stop and the end of every execution leave it.
    pub safe: [f64; 6],
}

/// Messages from the controller PC.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "snake_case")]
pub enum ClientMessage {
    /// First message of a session.
    Hello(Hello),
    /// Liveness and the rig's applied state.
    Heartbeat(ClientHeartbeat),
}

/// `hello`: who the rig is and what it accepts.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct Hello {
    /// [`PROTOCOL_VERSION`] the client speaks.
    pub protocol: u32,
    /// The rig's limits.
    pub limits: RigLimits,
    /// The set-point the rig holds now [N]; the next ramp starts here.
    pub setpoint: [f64; 6],
    /// The client's watchdog timeout [ms]: the server refuses rates that
    /// would not feed it at least twice per timeout.
    pub watchdog_ms: u64,
    /// Kind of sink (`udp`, `serial`, `ros2`, `stdout`, `sim`), for display.
    pub sink: String,
    /// Client software and version, for display.
    #[serde(default)]
    pub agent: String,
}

/// State of the link as the client sees it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum LinkState {
    /// At the safe set-point, no execution streaming.
    Idle,
    /// Applying streamed frames.
    Streaming,
    /// The watchdog fired: the rig was put to its safe set-point.
    Watchdog,
    /// An e-stop put the rig to its safe set-point.
    Estop,
}

/// Client `heartbeat`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct ClientHeartbeat {
    /// Last server `seq` applied in this session.
    #[serde(default)]
    pub last_seq: Option<u64>,
    /// Set-point the sink holds [N].
    pub setpoint: [f64; 6],
    /// Link state.
    pub state: LinkState,
    /// Frames applied in this session.
    #[serde(default)]
    pub applied: u64,
    /// Frames dropped in this session (out of order, duplicate, malformed).
    #[serde(default)]
    pub dropped: u64,
    /// Sink writes that failed since the bridge started.
    #[serde(default)]
    pub sink_errors: u64,
    /// What a simulated rig reports about itself.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub telemetry: Option<Telemetry>,
}

/// State of a simulated rig (the `sim` sink). A real rig is sensor-less
/// (the point of the paper) and sends none.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct Telemetry {
    /// Simulated time since the sink started [s].
    pub t: f64,
    /// Joint angles [rad].
    pub joint: [f64; 2],
    /// Joint velocities [rad/s].
    pub joint_velocity: [f64; 2],
    /// End-point position, Eq. (6) [m].
    pub end_point: [f64; 2],
}

/// Messages from the server.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "snake_case")]
pub enum ServerMessage {
    /// Answer to a valid hello.
    Welcome(Welcome),
    /// A set-point.
    Frame(Frame),
    /// Liveness.
    Heartbeat(ServerHeartbeat),
    /// An execution started or ended on this rig.
    Execution(ExecutionNotice),
    /// Emergency stop: go to the safe set-point now, without a ramp.
    Estop(EstopNotice),
}

// A `oneOf` with a discriminator in the OpenAPI document (see `tagged`):
// the tags are serde's `snake_case` of the variant names.
tagged_schema!(
    ClientMessage,
    "type",
    "Messages from the controller PC.",
    [
        ("hello", Hello, "First message of a session."),
        (
            "heartbeat",
            ClientHeartbeat,
            "Liveness and the rig's applied state."
        ),
    ]
);

tagged_schema!(
    ServerMessage,
    "type",
    "Messages from the server.",
    [
        ("welcome", Welcome, "Answer to a valid hello."),
        ("frame", Frame, "A set-point."),
        ("heartbeat", ServerHeartbeat, "Liveness."),
        (
            "execution",
            ExecutionNotice,
            "An execution started or ended on this rig."
        ),
        (
            "estop",
            EstopNotice,
            "Emergency stop: go to the safe set-point now, without a ramp."
        ),
    ]
);

/// `welcome`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct Welcome {
    /// Server's [`PROTOCOL_VERSION`].
    pub protocol: u32,
    /// The rig id of this session.
    pub rig: String,
    /// Session id (unique per server process).
    pub session: u64,
    /// Heartbeat interval expected from the client [ms].
    pub heartbeat_ms: u64,
    /// Silence after which either side gives up on the other [ms].
    pub timeout_ms: u64,
    /// Effective limits: the rig's intersected with the server's.
    pub limits: RigLimits,
}

/// Server `heartbeat`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct ServerHeartbeat {
    /// Seconds since the session started.
    pub time: f64,
    /// Last frame `seq` sent in this session (0: none yet).
    pub last_seq: u64,
}

/// `execution`: a state change of an execution on this rig.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct ExecutionNotice {
    /// Execution id.
    pub id: u64,
    /// New state.
    pub state: ExecutionState,
    /// Why it ended, for terminal states.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reason: Option<String>,
}

/// `estop`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct EstopNotice {
    /// Who or what pulled it.
    pub reason: String,
}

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

/// Where a sink frame came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum FrameSource {
    /// A server frame (after the bridge's own limits).
    Server,
    /// The bridge's watchdog: no frame within the timeout.
    Watchdog,
    /// An e-stop from the server.
    Estop,
    /// The connection to the server was lost.
    LinkLost,
    /// The bridge is shutting down.
    Shutdown,
    /// The bridge started: the rig is put to its safe set-point before any
    /// connection.
    Startup,
}

impl FrameSource {
    /// Wire word.
    pub fn as_str(self) -> &'static str {
        match self {
            FrameSource::Server => "server",
            FrameSource::Watchdog => "watchdog",
            FrameSource::Estop => "estop",
            FrameSource::LinkLost => "link_lost",
            FrameSource::Shutdown => "shutdown",
            FrameSource::Startup => "startup",
        }
    }

    /// Code in the binary layout (byte 7).
    pub fn code(self) -> u8 {
        match self {
            FrameSource::Server => 0,
            FrameSource::Watchdog => 1,
            FrameSource::Estop => 2,
            FrameSource::LinkLost => 3,
            FrameSource::Shutdown => 4,
            FrameSource::Startup => 5,
        }
    }

    /// Inverse of [`FrameSource::code`].
    pub fn from_code(code: u8) -> Option<FrameSource> {
        FrameSource::ALL.into_iter().find(|s| s.code() == code)
    }

    /// Inverse of [`FrameSource::as_str`].
    pub fn from_word(word: &str) -> Option<FrameSource> {
        FrameSource::ALL.into_iter().find(|s| s.as_str() == word)
    }

    const ALL: [FrameSource; 6] = [
        FrameSource::Server,
        FrameSource::Watchdog,
        FrameSource::Estop,
        FrameSource::LinkLost,
        FrameSource::Shutdown,
        FrameSource::Startup,
    ];
}

/// A set-point as the rig receives it (module docs: layouts).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct SinkFrame {
    /// Bridge output counter: +1 per frame, never reset while the bridge runs.
    pub seq: u64,
    /// The server frame's `seq` (the last one seen, for local frames).
    pub server_seq: u64,
    /// Execution time [s].
    pub t: f64,
    /// Tension m1..m6 [N], within the rig's limits.
    pub tension: [f64; 6],
    /// Phase.
    pub phase: Phase,
    /// Whether the bridge clamped or slew-limited this set-point.
    pub limited: bool,
    /// Origin of the frame.
    pub source: FrameSource,
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    #[test]
    fn frames_are_tagged_json_with_the_issue_fields() {
        let f = Frame {
            seq: 3,
            t: 0.25,
            tension: [1.0, 2.0, 3.0, 4.0, 5.0, 6.0],
            phase: Phase::Hold,
        };
        let text = serde_json::to_string(&ServerMessage::Frame(f)).unwrap();
        let v: serde_json::Value = serde_json::from_str(&text).unwrap();
        assert_eq!(v["type"], "frame");
        assert_eq!(v["seq"], 3);
        assert_eq!(v["t"], 0.25);
        assert_eq!(v["phase"], "hold");
        assert_eq!(v["tension"].as_array().unwrap().len(), 6);
        assert_eq!(
            serde_json::from_str::<ServerMessage>(&text).unwrap(),
            ServerMessage::Frame(f)
        );
    }

    #[test]
    fn codes_and_words_round_trip() {
        for p in [Phase::Ramp, Phase::Hold, Phase::Release, Phase::Safe] {
            assert_eq!(Phase::from_code(p.code()), Some(p));
            assert_eq!(Phase::from_word(p.as_str()), Some(p));
        }
        assert_eq!(Phase::from_code(4), None);
        for s in FrameSource::ALL {
            assert_eq!(FrameSource::from_code(s.code()), Some(s));
            assert_eq!(FrameSource::from_word(s.as_str()), Some(s));
        }
        for s in ["pending", "running", "completed", "stopped", "aborted"] {
            assert_eq!(ExecutionState::from_word(s).unwrap().as_str(), s);
        }
    }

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
    fn tagged_unions_map_every_serde_tag_to_its_component() {
        use utoipa::openapi::RefOr;
        use utoipa::openapi::schema::Schema;
        use utoipa::{PartialSchema, ToSchema};

        let hello = Hello {
            protocol: PROTOCOL_VERSION,
            limits: RigLimits {
                v_min: [0.0; 6],
                v_max: [10.0; 6],
                slew: 100.0,
                safe: [0.0; 6],
            },
            setpoint: [0.0; 6],
            watchdog_ms: 100,
            sink: "sim".into(),
            agent: String::new(),
        };
        let heartbeat = ClientHeartbeat {
            last_seq: None,
            setpoint: [0.0; 6],
            state: LinkState::Idle,
            applied: 0,
            dropped: 0,
            sink_errors: 0,
            telemetry: None,
        };
        let frame = Frame {
            seq: 1,
            t: 0.0,
            tension: [0.0; 6],
            phase: Phase::Ramp,
        };
        let welcome = Welcome {
            protocol: PROTOCOL_VERSION,
            rig: "a".into(),
            session: 1,
            heartbeat_ms: 100,
            timeout_ms: 1000,
            limits: hello.limits,
        };
        let client = [
            (ClientMessage::Hello(hello.clone()), "Hello"),
            (ClientMessage::Heartbeat(heartbeat), "ClientHeartbeat"),
        ]
        .map(|(m, payload)| (serde_json::to_value(m).unwrap(), payload));
        let server = [
            (ServerMessage::Welcome(welcome), "Welcome"),
            (ServerMessage::Frame(frame), "Frame"),
            (
                ServerMessage::Heartbeat(ServerHeartbeat {
                    time: 0.0,
                    last_seq: 0,
                }),
                "ServerHeartbeat",
            ),
            (
                ServerMessage::Execution(ExecutionNotice {
                    id: 1,
                    state: ExecutionState::Running,
                    reason: None,
                }),
                "ExecutionNotice",
            ),
            (
                ServerMessage::Estop(EstopNotice { reason: "x".into() }),
                "EstopNotice",
            ),
        ]
        .map(|(m, payload)| (serde_json::to_value(m).unwrap(), payload));

        fn check(
            union: &str,
            schema: RefOr<Schema>,
            components: Vec<(String, RefOr<Schema>)>,
            messages: &[(serde_json::Value, &str)],
        ) {
            let RefOr::T(Schema::OneOf(one_of)) = schema else {
                panic!("{union} is not a oneOf");
            };
            let d = one_of.discriminator.expect("a discriminator");
            assert_eq!(d.property_name, "type");
            assert_eq!(d.mapping.len(), messages.len(), "{union}");
            assert_eq!(one_of.items.len(), messages.len(), "{union}");
            for (message, payload) in messages {
                let tag = message["type"].as_str().unwrap();
                let target = &d.mapping[tag];
                let name = target.strip_prefix("#/components/schemas/").unwrap();
                // The component of the tag exists, and is the payload with the tag.
                let component = components
                    .iter()
                    .find(|(n, _)| n == name)
                    .unwrap_or_else(|| panic!("{union}: no component {name}"));
                let value = serde_json::to_value(&component.1).unwrap();
                let all_of = value["allOf"].as_array().unwrap();
                assert_eq!(
                    all_of[0]["$ref"],
                    format!("#/components/schemas/{payload}"),
                    "{name}"
                );
                assert_eq!(all_of[1]["properties"]["type"]["enum"], json!([tag]));
                assert_eq!(all_of[1]["required"], json!(["type"]));
                // The payload is registered too.
                assert!(components.iter().any(|(n, _)| n == payload), "{payload}");
                let refs = serde_json::to_value(&one_of.items).unwrap();
                assert!(refs.as_array().unwrap().contains(&json!({"$ref": target})));
            }
        }
        let mut components = Vec::new();
        <ClientMessage as ToSchema>::schemas(&mut components);
        check(
            "ClientMessage",
            ClientMessage::schema(),
            components,
            &client,
        );
        let mut components = Vec::new();
        <ServerMessage as ToSchema>::schemas(&mut components);
        check(
            "ServerMessage",
            ServerMessage::schema(),
            components,
            &server,
        );
    }

    #[test]
    fn client_messages_parse() {
        let hb =
            r#"{"type":"heartbeat","last_seq":9,"setpoint":[0,0,0,0,0,0],"state":"streaming"}"#;
        match serde_json::from_str::<ClientMessage>(hb).unwrap() {
            ClientMessage::Heartbeat(h) => {
                assert_eq!(h.last_seq, Some(9));
                assert_eq!(h.state, LinkState::Streaming);
            }
            other => panic!("{other:?}"),
        }
    }
}
