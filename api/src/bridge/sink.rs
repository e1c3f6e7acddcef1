//! What the controller PC writes to its rig: a [`SinkFrame`] and where it
//! came from ([`FrameSource`]); the binary and serial layouts are in the
//! [module](super)'s tour.

use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

use super::Phase;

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

    #[test]
    fn sources_round_trip_by_code_and_word() {
        for s in FrameSource::ALL {
            assert_eq!(FrameSource::from_code(s.code()), Some(s));
            assert_eq!(FrameSource::from_word(s.as_str()), Some(s));
        }
    }
}
