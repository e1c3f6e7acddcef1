//! The `ros2:///TOPIC[?domain=N]` sink: every set-point published as a
//! ROS 2 `std_msgs/msg/Float64MultiArray` (the six tensions in `data`, an
//! empty layout), the message ros2_control's `forward_command_controller`
//! (and `effort_controllers/JointGroupEffortController`) takes on
//! `~/commands`.
//!
//! No ROS installation is needed: RustDDS speaks DDS/RTPS itself, and this
//! module applies the conventions every ROS 2 middleware uses on DDS — the
//! DDS topic is `rt` + the ROS name, the type `std_msgs::msg::dds_::
//! Float64MultiArray_`, the payload little-endian CDR. CDR carries no type
//! tags, so the structs here mirror the `.msg` files field for field, in
//! order; a unit test pins their bytes.
//!
//! QoS: reliable, keep-last 1 — a newer set-point supersedes an older one
//! not yet delivered, so the rig is never fed a backlog — and
//! transient-local, so that a subscriber that joins late (a restarted
//! controller) gets the current set-point at once; volatile subscribers,
//! such as the controllers' own, match it too. Closing the sink waits
//! (within the write timeout) until every matched subscriber has
//! acknowledged the last set-point: the safe one published at shutdown
//! reaches the controller before the bridge exits.
//!
//! The URL's parsing is always built, so that a build without the `ros2`
//! feature still reports a malformed URL before saying the feature is
//! missing; the publisher needs the feature.

/// Highest ROS domain id: DDS maps domains to UDP ports, and above 232 they
/// leave the port range.
pub const MAX_DOMAIN: u16 = 232;

/// What a build without the `ros2` feature answers to a `ros2://` sink.
pub const NOT_BUILT: &str = "the ros2 sink needs the `ros2` feature, which this build leaves out \
     (cargo build --release --features ros2)";

/// A parsed `ros2:///TOPIC[?domain=N]` sink.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Ros2Spec {
    /// Fully qualified ROS topic name, e.g. `/tension_controller/commands`.
    pub topic: String,
    /// ROS domain id (default 0).
    pub domain: u16,
}

impl Ros2Spec {
    /// Parses what follows `ros2://` (an empty host, then the topic) and the
    /// sink's query parameters (taken by `take`); each error names its
    /// parameter.
    pub fn parse(
        rest: &str,
        mut take: impl FnMut(&str) -> Option<String>,
    ) -> Result<Ros2Spec, String> {
        let Some(topic) = rest.strip_prefix('/') else {
            return Err(if rest.is_empty() {
                "topic missing: ros2:///NAMESPACE/NAME".into()
            } else {
                format!(
                    "topic: ros2 sinks take no host ({rest:?}): ros2:///NAMESPACE/NAME, \
                     DDS discovers its peers"
                )
            });
        };
        let topic = format!("/{topic}");
        check_topic(&topic)?;
        let domain = match take("domain") {
            None => 0,
            Some(d) => d
                .parse::<u16>()
                .ok()
                .filter(|&d| d <= MAX_DOMAIN)
                .ok_or_else(|| {
                    format!("domain must be a ROS domain id in 0..={MAX_DOMAIN}, not {d:?}")
                })?,
        };
        Ok(Ros2Spec { topic, domain })
    }

    /// The sink, in a build that has it: the URL is checked first either
    /// way, so that its mistakes are reported before the missing feature.
    pub fn into_sink_spec(self) -> Result<super::SinkSpec, String> {
        #[cfg(feature = "ros2")]
        return Ok(super::SinkSpec::Ros2(self));
        #[cfg(not(feature = "ros2"))]
        return Err(NOT_BUILT.to_string());
    }

    /// The DDS topic the ROS topic travels on.
    pub fn dds_topic(&self) -> String {
        format!("rt{}", self.topic)
    }
}

/// The ROS 2 rules for a fully qualified topic name: `/`-separated tokens
/// of `A–Z a–z 0–9 _`, none empty or starting with a digit, no repeated
/// underscores. `~` and `{}` substitutions need a node, which the sink does
/// not impersonate: the controller's `~/commands` is written out.
fn check_topic(topic: &str) -> Result<(), String> {
    let bad = |why: &str| Err(format!("topic {topic:?} {why}"));
    if topic == "/" {
        return Err("topic missing: ros2:///NAMESPACE/NAME".into());
    }
    if topic.contains(['~', '{', '}']) {
        return bad(
            "must be fully qualified: a controller's ~/commands is /CONTROLLER_NAME/commands",
        );
    }
    for token in topic[1..].split('/') {
        if token.is_empty() {
            return bad("has an empty name (a repeated or trailing /)");
        }
        if let Some(c) = token
            .chars()
            .find(|c| !(c.is_ascii_alphanumeric() || *c == '_'))
        {
            return bad(&format!("has {c:?}: names are A–Z a–z 0–9 _"));
        }
        if token.starts_with(|c: char| c.is_ascii_digit()) {
            return bad(&format!("has {token:?}, which starts with a digit"));
        }
        if token.contains("__") {
            return bad(&format!("has {token:?}, with a repeated underscore"));
        }
    }
    Ok(())
}

#[cfg(feature = "ros2")]
pub use self::publisher::{
    DDS_TYPE, Float64MultiArray, MultiArrayDimension, MultiArrayLayout, Ros2Sink,
};

#[cfg(feature = "ros2")]
mod publisher {
    use futures_util::future::BoxFuture;
    use musculoplan_api::bridge::SinkFrame;
    use rustdds::no_key::DataWriterCdr;
    use rustdds::policy::{Durability, History, Reliability};
    use rustdds::{DomainParticipant, QosPolicyBuilder, TopicKind};
    use serde::Serialize;

    use super::Ros2Spec;
    use crate::bridge::controller::sink::{Sink, SinkError};

    /// The DDS type name of `std_msgs/msg/Float64MultiArray`.
    pub const DDS_TYPE: &str = "std_msgs::msg::dds_::Float64MultiArray_";

    /// `std_msgs/msg/MultiArrayDimension`.
    #[derive(Debug, Clone, PartialEq, Eq, Serialize)]
    pub struct MultiArrayDimension {
        /// Label of the dimension.
        pub label: String,
        /// Its size.
        pub size: u32,
        /// Its stride.
        pub stride: u32,
    }

    /// `std_msgs/msg/MultiArrayLayout`.
    #[derive(Debug, Clone, PartialEq, Eq, Default, Serialize)]
    pub struct MultiArrayLayout {
        /// The dimensions (none: a flat array).
        pub dim: Vec<MultiArrayDimension>,
        /// Padding elements at the front of `data`.
        pub data_offset: u32,
    }

    /// `std_msgs/msg/Float64MultiArray`.
    #[derive(Debug, Clone, PartialEq, Default, Serialize)]
    pub struct Float64MultiArray {
        /// The layout.
        pub layout: MultiArrayLayout,
        /// The values.
        pub data: Vec<f64>,
    }

    impl Float64MultiArray {
        /// A frame's six tensions, in muscle order, with the empty layout
        /// `forward_command_controller` expects.
        pub fn of_frame(frame: &SinkFrame) -> Float64MultiArray {
            Float64MultiArray {
                layout: MultiArrayLayout::default(),
                data: frame.tension.to_vec(),
            }
        }
    }

    /// Publishes each frame on a ROS 2 topic; see the module docs.
    pub struct Ros2Sink {
        writer: DataWriterCdr<Float64MultiArray>,
        topic: String,
        // Dropped last: the participant owns the threads the writer sends with.
        _participant: DomainParticipant,
    }

    impl Ros2Sink {
        /// Joins the spec's domain and creates the topic's writer.
        pub fn open(spec: &Ros2Spec) -> Result<Ros2Sink, SinkError> {
            let fail = |what: &str, e: &dyn std::fmt::Display| SinkError::Ros2 {
                topic: spec.topic.clone(),
                reason: format!("{what}: {e}"),
            };
            let participant = DomainParticipant::new(spec.domain)
                .map_err(|e| fail(&format!("cannot join domain {}", spec.domain), &e))?;
            let qos = QosPolicyBuilder::new()
                .reliability(Reliability::Reliable {
                    max_blocking_time: rustdds::Duration::from_millis(100),
                })
                .history(History::KeepLast { depth: 1 })
                .durability(Durability::TransientLocal)
                .build();
            let topic = participant
                .create_topic(
                    spec.dds_topic(),
                    DDS_TYPE.to_string(),
                    &qos,
                    TopicKind::NoKey,
                )
                .map_err(|e| fail("cannot create the topic", &e))?;
            let writer = participant
                .create_publisher(&qos)
                .and_then(|p| p.create_datawriter_no_key_cdr::<Float64MultiArray>(&topic, None))
                .map_err(|e| fail("cannot create the writer", &e))?;
            Ok(Ros2Sink {
                writer,
                topic: spec.topic.clone(),
                _participant: participant,
            })
        }
    }

    impl Sink for Ros2Sink {
        fn kind(&self) -> &'static str {
            "ros2"
        }

        fn send<'a>(&'a mut self, frame: &'a SinkFrame) -> BoxFuture<'a, Result<(), SinkError>> {
            Box::pin(async move {
                self.writer
                    .async_write(Float64MultiArray::of_frame(frame), None)
                    .await
                    .map_err(|e| SinkError::Ros2 {
                        topic: self.topic.clone(),
                        reason: e.to_string(),
                    })
            })
        }

        fn flush(&mut self) -> BoxFuture<'_, Result<(), SinkError>> {
            Box::pin(async move {
                self.writer
                    .async_wait_for_acknowledgments()
                    .await
                    .map(drop)
                    .map_err(|e| SinkError::Ros2 {
                        topic: self.topic.clone(),
                        reason: format!("waiting for acknowledgements: {e}"),
                    })
            })
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(rest: &str, query: &[(&str, &str)]) -> Result<Ros2Spec, String> {
        let mut params: Vec<(String, String)> = query
            .iter()
            .map(|(k, v)| (k.to_string(), v.to_string()))
            .collect();
        Ros2Spec::parse(rest, |key| {
            let i = params.iter().position(|(k, _)| k == key)?;
            Some(params.remove(i).1)
        })
    }

    #[test]
    fn topics_and_domains_parse() {
        let spec = parse("/tension_controller/commands", &[("domain", "7")]).unwrap();
        assert_eq!(
            spec,
            Ros2Spec {
                topic: "/tension_controller/commands".into(),
                domain: 7
            }
        );
        assert_eq!(spec.dds_topic(), "rt/tension_controller/commands");
        assert_eq!(parse("/cmd", &[]).unwrap().domain, 0);
        assert_eq!(parse("/a/b_2/c", &[("domain", "232")]).unwrap().domain, 232);
    }

    #[test]
    fn bad_topics_and_domains_name_the_parameter() {
        for (rest, query, says) in [
            ("", &[][..], "topic missing"),
            ("/", &[], "topic missing"),
            ("host/commands", &[], "topic: ros2 sinks take no host"),
            ("/a//b", &[], "empty name"),
            ("/a/b/", &[], "empty name"),
            ("/~/commands", &[], "fully qualified"),
            ("/{ns}/commands", &[], "fully qualified"),
            ("/a-b", &[], "'-'"),
            ("/arm/2nd", &[], "starts with a digit"),
            ("/a__b", &[], "repeated underscore"),
            ("/cmd", &[("domain", "233")], "domain must be"),
            ("/cmd", &[("domain", "-1")], "domain must be"),
            (
                "/cmd",
                &[("domain", "x")],
                "domain must be a ROS domain id in 0..=232",
            ),
            ("/cmd", &[("domain", "")], "domain must be"),
        ] {
            let e = parse(rest, query).unwrap_err();
            assert!(e.contains(says), "{rest:?} {query:?}: {e}");
            let parameter = if says.starts_with("domain") {
                "domain"
            } else {
                "topic"
            };
            assert!(
                e.contains(parameter),
                "{rest:?}: {e} does not name {parameter}"
            );
        }
    }

    /// The bytes the writer puts on the wire (after the 4-byte
    /// encapsulation header) are the XCDR1 little-endian encoding of the
    /// `.msg` layout: a length-prefixed `dim` sequence, `data_offset`, a
    /// length-prefixed `data` sequence whose doubles are 8-aligned.
    #[cfg(feature = "ros2")]
    #[test]
    fn the_message_is_the_ros_layout_in_cdr() {
        use musculoplan_api::bridge::{FrameSource, Phase, SinkFrame};
        use rustdds::CDRSerializerAdapter;
        use rustdds::no_key::SerializerAdapter;

        fn cdr(m: &Float64MultiArray) -> Vec<u8> {
            CDRSerializerAdapter::<Float64MultiArray>::to_bytes(m)
                .unwrap()
                .to_vec()
        }
        let tension = [12.5, 0.1, 250.0, 33.333_333, 499.9, 0.0];
        let frame = SinkFrame {
            seq: 3,
            server_seq: 9,
            t: 0.25,
            tension,
            phase: Phase::Hold,
            limited: false,
            source: FrameSource::Server,
        };
        let mut want = Vec::new();
        want.extend(0u32.to_le_bytes()); // layout.dim: empty
        want.extend(0u32.to_le_bytes()); // layout.data_offset
        want.extend(6u32.to_le_bytes()); // data: 6 doubles
        want.extend([0; 4]); // to an 8-byte boundary
        for x in tension {
            want.extend(x.to_le_bytes());
        }
        assert_eq!(cdr(&Float64MultiArray::of_frame(&frame)), want);

        // A dimension: its label is a NUL-terminated string, then padding
        // to the next u32.
        let labelled = Float64MultiArray {
            layout: MultiArrayLayout {
                dim: vec![MultiArrayDimension {
                    label: "m".into(),
                    size: 6,
                    stride: 6,
                }],
                data_offset: 1,
            },
            data: vec![-1.5],
        };
        let mut want = Vec::new();
        want.extend(1u32.to_le_bytes());
        want.extend(2u32.to_le_bytes()); // "m" and its NUL
        want.extend([b'm', 0, 0, 0]);
        want.extend(6u32.to_le_bytes());
        want.extend(6u32.to_le_bytes());
        want.extend(1u32.to_le_bytes());
        want.extend(1u32.to_le_bytes());
        want.extend([0; 4]);
        want.extend((-1.5f64).to_le_bytes());
        assert_eq!(cdr(&labelled), want);
    }
}
