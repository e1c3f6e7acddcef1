//! A rig's side of the vocabulary, shared by the WebSocket messages, the
//! execution API and the sink frames: the phase a set-point belongs to,
//! the rig's tension limits, its link state and a simulated rig's
//! telemetry.

use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn phases_round_trip_by_code_and_word() {
        for p in [Phase::Ramp, Phase::Hold, Phase::Release, Phase::Safe] {
            assert_eq!(Phase::from_code(p.code()), Some(p));
            assert_eq!(Phase::from_word(p.as_str()), Some(p));
        }
        assert_eq!(Phase::from_code(4), None);
    }
}
