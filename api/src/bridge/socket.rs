//! The WebSocket messages between the server and a controller PC: the
//! client's `hello` and heartbeats, the server's welcome, frames,
//! heartbeats and notices (the protocol of the [module](super)'s tour).

use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

use super::{ExecutionState, LinkState, Phase, RigLimits, Telemetry};
use crate::tagged::tagged_schema;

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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bridge::PROTOCOL_VERSION;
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
