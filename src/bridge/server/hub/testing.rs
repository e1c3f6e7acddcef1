//! Shared fixtures of the hub's unit tests: a hub with a token, a rig's
//! hello, an execution request, a connected session, and an exact clock
//! that streams a session's execution to its end.

use musculoplan_api::bridge::{
    ExecutionNotice, ExecutionRequest, Frame, Hello, PROTOCOL_VERSION, RigLimits, ServerMessage,
};
use nalgebra::Vector6;
use tokio::sync::mpsc;
use tokio::time::Instant;

use super::{Command, Hub, HubConfig, SessionCore};
use crate::bridge::server::credentials::Credential;
use crate::tracking::TensionCommand;

pub(super) const TOKEN: &str = "0123456789abcdef-test";

pub(super) async fn hub() -> Hub {
    Hub::new(HubConfig {
        token: Some(TOKEN.into()),
        ..HubConfig::default()
    })
    .await
    .unwrap()
}

/// The hex SHA-256 of a token, as a credentials file holds it.
pub(super) fn sha256_hex(token: &str) -> String {
    use sha2::Digest;
    sha2::Sha256::digest(token.as_bytes())
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect()
}

/// The credential of [`TOKEN`] on `h` (the shared token: every role).
pub(super) fn by(h: &Hub) -> Credential {
    h.authorize(Some(format!("Bearer {TOKEN}").as_bytes()))
        .unwrap()
}

pub(super) fn hello() -> Hello {
    Hello {
        protocol: PROTOCOL_VERSION,
        limits: RigLimits {
            v_min: [0.0; 6],
            v_max: [200.0; 6],
            slew: 2000.0,
            safe: [0.0; 6],
        },
        setpoint: [0.0; 6],
        watchdog_ms: 50,
        sink: "sim".into(),
        agent: "test".into(),
    }
}

pub(super) fn request(rig: &str) -> ExecutionRequest {
    ExecutionRequest {
        ramp: 0.2,
        hold: 0.3,
        release: Some(0.1),
        rate_hz: 100.0,
        ..ExecutionRequest::with_tension(rig, [10.0, 150.0, 0.0, 5.0, 60.0, 200.0])
    }
}

/// A tracking command within [`hello`]'s limits at [`request`]'s rate:
/// instants 0.1 s apart, m3 rising at 1000 N/s then 300 N/s, m6 at
/// 300 N/s, the terminal tension the last instant's.
pub(super) fn command() -> TensionCommand {
    TensionCommand {
        t: vec![0.0, 0.1, 0.2],
        tension: vec![
            Vector6::new(0.0, 5.0, 20.0, 0.0, 10.0, 30.0),
            Vector6::new(0.0, 5.0, 120.0, 0.0, 10.0, 60.0),
            Vector6::new(0.0, 5.0, 150.0, 0.0, 10.0, 90.0),
        ],
        terminal: Vector6::new(0.0, 5.0, 150.0, 0.0, 10.0, 90.0),
    }
}

pub(super) async fn connected(
    h: &Hub,
    rig: &str,
) -> (SessionCore, mpsc::UnboundedReceiver<Command>) {
    let (core, rx, welcome) = h.reserve(rig, &by(h)).unwrap().activate(&hello()).unwrap();
    assert_eq!(welcome.rig, rig);
    assert_eq!(welcome.limits.v_max, [200.0; 6]);
    (core, rx)
}

/// Runs the session's ticks on an exact clock until the execution ends.
pub(super) fn stream(
    core: &mut SessionCore,
    t0: Instant,
    from_tick: u32,
) -> (Vec<Frame>, Option<ExecutionNotice>) {
    let period = core.tick_period().unwrap();
    let mut frames = Vec::new();
    for n in from_tick.. {
        let at = t0 + period * n;
        for m in core.on_tick(at, at).messages {
            match m {
                ServerMessage::Frame(f) => frames.push(f),
                ServerMessage::Execution(e) => return (frames, Some(e)),
                other => panic!("unexpected {other:?}"),
            }
        }
        assert!(n < 100_000);
    }
    unreachable!()
}
