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

mod execution;
mod rig;
mod sink;
mod socket;

pub use execution::{
    BridgeStatus, EstopResponse, ExecutionCommand, ExecutionList, ExecutionRequest, ExecutionState,
    ExecutionStatus, Interpolation, RigStatus, TimingStats,
};
pub use rig::{LinkState, Phase, RigLimits, Telemetry};
pub use sink::{FrameSource, SinkFrame};
pub use socket::{
    ClientHeartbeat, ClientMessage, EstopNotice, ExecutionNotice, Frame, Hello, ServerHeartbeat,
    ServerMessage, Welcome,
};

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
