//! Where the controller PC sends set-points: one [`Sink`] trait, five
//! transports (`udp://`, `serial://`, `stdout`, `sim`, and `ros2://` — a
//! ROS 2 topic, with the `ros2` feature: [`ros2`]), and a [`SinkRunner`]
//! that owns the sink on its own thread.
//!
//! The runner ([`runner`]) decouples the link from the transport and from
//! the network's timing: it owns the sink on a thread of its own and writes
//! each set-point when the jitter buffer says it is due. A transport slower
//! than the stream (a serial line at 115 200 baud carries ≈ 1 300 lines/s
//! at most) drops the *oldest* buffered set-points rather than falling
//! further behind, so the rig is never more than [`QUEUE_FRAMES`] behind the
//! stream; and a safe set-point the bridge generates itself (watchdog,
//! e-stop, link loss, shutdown) discards the buffer and goes next, never
//! stuck behind a backlog. CAN (untestable here: no kernel support) would
//! be one more `Sink`.

use std::time::Duration;

use futures_util::future::BoxFuture;
use musculoplan_api::bridge::{SinkFrame, Telemetry};
use nalgebra::{Vector2, Vector6};
use tokio::io::AsyncWriteExt;
use tokio::time::Instant;

pub use super::jitter::QUEUE_FRAMES;
use super::rig::{RigError, SimRig};
use crate::bridge::shared::codec::{self, CodecError};
use crate::planner::Model;
use crate::robustness::sampling::Rng;

pub mod ros2;
pub mod runner;

pub use runner::{RunnerConfig, SinkRunner, SinkStats};

/// Default serial baud rate.
pub const DEFAULT_BAUD: u32 = 115_200;
/// Default start of the simulated rig: Fig. 4's `x0` \[m\].
pub const DEFAULT_SIM_START: [f64; 2] = [0.2, 0.4];
/// Largest `pose_noise` of the simulated rig \[rad\]: the calibration's
/// linearised weighting holds up to 0.1 rad (docs/calibration.md §10).
pub const MAX_POSE_NOISE: f64 = 0.1;
/// How often the runner lets a sink catch up while no frame arrives.
pub const POLL_INTERVAL: Duration = Duration::from_millis(5);

/// A sink that cannot be opened or written.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SinkError {
    /// The sink specification does not parse.
    #[error("invalid sink {spec:?}: {reason}")]
    Spec {
        /// The specification given.
        spec: String,
        /// What is wrong.
        reason: String,
    },
    /// A transport error.
    #[error("{sink}: {source}")]
    Io {
        /// Sink kind.
        sink: &'static str,
        /// The error.
        #[source]
        source: std::io::Error,
    },
    /// Opening the serial port failed.
    #[error("serial port {path}: {reason}")]
    Serial {
        /// Device path.
        path: String,
        /// The error.
        reason: String,
    },
    /// Encoding failed.
    #[error(transparent)]
    Codec(#[from] CodecError),
    /// The simulated rig failed.
    #[error(transparent)]
    Rig(#[from] RigError),
    /// The ROS 2 sink failed.
    #[error("ros2 {topic}: {reason}")]
    Ros2 {
        /// The ROS topic.
        topic: String,
        /// What failed.
        reason: String,
    },
    /// A write did not complete in time.
    #[error("{sink}: write timed out after {ms} ms")]
    Timeout {
        /// Sink kind.
        sink: &'static str,
        /// The timeout \[ms\].
        ms: u64,
    },
    /// The sink's thread could not be given its real-time priority.
    #[error("sink-priority {priority}: {reason}")]
    Realtime {
        /// The `SCHED_FIFO` priority asked for.
        priority: u8,
        /// Why the system refused it.
        reason: String,
    },
}

/// Encoding of a frame on a byte transport.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Format {
    /// The binary layout (UDP) or the `$MPB1` line (serial).
    Native,
    /// A JSON [`SinkFrame`].
    Json,
}

/// The simulated rig of a `sim` sink.
#[derive(Debug, Clone, PartialEq)]
pub struct SimSpec {
    /// Initial end-point \[m\]; the rig starts there at rest.
    pub start: [f64; 2],
    /// The rig's true arm: the paper's, or an `ArmSpec` JSON file (the
    /// schema of a request's `arm`) standing for a rig that differs from the
    /// server's nominal model.
    pub model: Model,
    /// σ of the Gaussian error added to each reported joint angle \[rad\]
    /// (the end point is reported where the noisy angles put it); 0: exact.
    pub pose_noise: f64,
    /// Seed of the noise.
    pub seed: u64,
}

impl Default for SimSpec {
    fn default() -> SimSpec {
        SimSpec {
            start: DEFAULT_SIM_START,
            model: Model::paper(),
            pose_noise: 0.0,
            seed: 0,
        }
    }
}

impl SimSpec {
    /// Parses the `sim` sink's query parameters (taken by `take`); each
    /// error names its parameter.
    fn parse(mut take: impl FnMut(&str) -> Option<String>) -> Result<SimSpec, String> {
        let mut spec = SimSpec::default();
        if let Some(s) = take("start") {
            let v: Vec<f64> = s
                .split(',')
                .map(|x| x.trim().parse::<f64>())
                .collect::<Result<_, _>>()
                .map_err(|_| "start must be X,Y in metres".to_string())?;
            spec.start = match v[..] {
                [x, y] if x.is_finite() && y.is_finite() => [x, y],
                _ => return Err("start must be X,Y in metres".into()),
            };
        }
        if let Some(path) = take("arm") {
            let text = std::fs::read_to_string(&path)
                .map_err(|e| format!("arm: cannot read {path:?}: {e}"))?;
            let arm: musculoplan_api::ArmSpec = serde_json::from_str(&text)
                .map_err(|e| format!("arm: {path:?} is not an arm (ArmSpec JSON): {e}"))?;
            spec.model = Model::from_spec(Some(&arm)).map_err(|e| format!("arm: {path:?}: {e}"))?;
        }
        if let Some(s) = take("pose_noise") {
            spec.pose_noise = s
                .parse::<f64>()
                .ok()
                .filter(|sigma| (0.0..=MAX_POSE_NOISE).contains(sigma))
                .ok_or_else(|| {
                    format!(
                        "pose_noise must be a joint-angle σ in 0..={MAX_POSE_NOISE} rad, not {s:?}"
                    )
                })?;
        }
        if let Some(s) = take("seed") {
            spec.seed = s
                .parse()
                .map_err(|_| format!("seed must be an unsigned 64-bit integer, not {s:?}"))?;
        }
        Ok(spec)
    }
}

/// A parsed `--sink` argument.
#[derive(Debug, Clone, PartialEq)]
pub enum SinkSpec {
    /// `stdout`: NDJSON, one frame per line.
    Stdout,
    /// `sim[?start=X,Y][&arm=FILE][&pose_noise=σ][&seed=N]`.
    Sim(Box<SimSpec>),
    /// `udp://HOST:PORT[?format=json]`.
    Udp {
        /// `HOST:PORT`.
        addr: String,
        /// Datagram encoding.
        format: Format,
    },
    /// `serial:///dev/…[?baud=N][&format=json]`.
    Serial {
        /// Device path.
        path: String,
        /// Baud rate.
        baud: u32,
        /// Line encoding.
        format: Format,
    },
    /// `ros2:///TOPIC[?domain=N]`.
    #[cfg(feature = "ros2")]
    Ros2(ros2::Ros2Spec),
}

impl std::str::FromStr for SinkSpec {
    type Err = SinkError;

    fn from_str(spec: &str) -> Result<SinkSpec, SinkError> {
        let err = |reason: &str| SinkError::Spec {
            spec: spec.to_string(),
            reason: reason.to_string(),
        };
        let (head, query) = spec.split_once('?').unwrap_or((spec, ""));
        let mut params = Vec::new();
        for pair in query.split('&').filter(|p| !p.is_empty()) {
            let (k, v) = pair
                .split_once('=')
                .ok_or_else(|| err("query parameters must be key=value"))?;
            params.push((k, v));
        }
        let mut take = |key: &str| {
            params
                .iter()
                .position(|(k, _)| *k == key)
                .map(|i| params.remove(i).1)
        };
        let format = match take("format") {
            None | Some("binary") | Some("line") => Format::Native,
            Some("json") => Format::Json,
            Some(other) => return Err(err(&format!("unknown format {other:?}"))),
        };
        let parsed = if head == "stdout" {
            SinkSpec::Stdout
        } else if head == "sim" {
            SinkSpec::Sim(Box::new(
                SimSpec::parse(|k| take(k).map(str::to_string)).map_err(|r| err(&r))?,
            ))
        } else if let Some(addr) = head.strip_prefix("udp://") {
            if addr.is_empty() || !addr.contains(':') {
                return Err(err("udp sink needs HOST:PORT"));
            }
            SinkSpec::Udp {
                addr: addr.to_string(),
                format,
            }
        } else if let Some(path) = head.strip_prefix("serial://") {
            if !path.starts_with('/') {
                return Err(err("serial sink needs an absolute device path"));
            }
            let baud = match take("baud") {
                None => DEFAULT_BAUD,
                Some(b) => b
                    .parse()
                    .ok()
                    .filter(|&b| b > 0)
                    .ok_or_else(|| err("baud must be a positive integer"))?,
            };
            SinkSpec::Serial {
                path: path.to_string(),
                baud,
                format,
            }
        } else if let Some(rest) = head.strip_prefix("ros2://") {
            ros2::Ros2Spec::parse(rest, |k| take(k).map(str::to_string))
                .and_then(ros2::Ros2Spec::into_sink_spec)
                .map_err(|r| err(&r))?
        } else {
            return Err(err(
                "expected udp://HOST:PORT, serial:///dev/..., ros2:///TOPIC, stdout or sim",
            ));
        };
        if let Some((k, _)) = params.first() {
            return Err(err(&format!("unknown parameter {k:?}")));
        }
        Ok(parsed)
    }
}

impl SinkSpec {
    /// Opens the sink.
    pub async fn open(&self) -> Result<Box<dyn Sink>, SinkError> {
        Ok(match self {
            SinkSpec::Stdout => Box::new(StdoutSink {
                out: std::io::stdout(),
            }),
            SinkSpec::Sim(spec) => Box::new(SimSink::new(spec)?),
            SinkSpec::Udp { addr, format } => Box::new(UdpSink::connect(addr, *format).await?),
            SinkSpec::Serial { path, baud, format } => {
                Box::new(SerialSink::open(path, *baud, *format)?)
            }
            #[cfg(feature = "ros2")]
            SinkSpec::Ros2(spec) => Box::new(ros2::Ros2Sink::open(spec)?),
        })
    }
}

/// A destination for set-points.
pub trait Sink: Send {
    /// Kind, for display (`udp`, `serial`, `stdout`, `sim`, `ros2`).
    fn kind(&self) -> &'static str;
    /// Writes one frame.
    fn send<'a>(&'a mut self, frame: &'a SinkFrame) -> BoxFuture<'a, Result<(), SinkError>>;
    /// Catches up with wall-clock time while no frame arrives (the
    /// simulated rig keeps moving). Default: nothing.
    fn poll(&mut self) -> Result<(), SinkError> {
        Ok(())
    }
    /// What the sink reports about the rig (simulated rigs only).
    fn telemetry(&self) -> Option<Telemetry> {
        None
    }
    /// Flushes before exit.
    fn flush(&mut self) -> BoxFuture<'_, Result<(), SinkError>>;
}

/// NDJSON on standard output.
struct StdoutSink {
    out: std::io::Stdout,
}

impl StdoutSink {
    /// Writes and flushes in place: sinks run on the runner's own thread,
    /// where a blocking write delays nothing else, and a direct write keeps
    /// the hand-off to a blocking pool out of the sink's timing.
    fn write(&mut self, bytes: &[u8]) -> Result<(), SinkError> {
        use std::io::Write;
        let mut out = self.out.lock();
        out.write_all(bytes)
            .and_then(|()| out.flush())
            .map_err(|source| SinkError::Io {
                sink: "stdout",
                source,
            })
    }
}

impl Sink for StdoutSink {
    fn kind(&self) -> &'static str {
        "stdout"
    }

    fn send<'a>(&'a mut self, frame: &'a SinkFrame) -> BoxFuture<'a, Result<(), SinkError>> {
        Box::pin(async move {
            let mut line = codec::encode_json(frame)?;
            line.push('\n');
            self.write(line.as_bytes())
        })
    }

    fn flush(&mut self) -> BoxFuture<'_, Result<(), SinkError>> {
        Box::pin(async move { self.write(&[]) })
    }
}

/// One datagram per frame.
pub struct UdpSink {
    socket: tokio::net::UdpSocket,
    format: Format,
}

impl UdpSink {
    /// Resolves `addr` and connects a socket of the same family to it.
    pub async fn connect(addr: &str, format: Format) -> Result<UdpSink, SinkError> {
        let io = |source| SinkError::Io {
            sink: "udp",
            source,
        };
        let target = tokio::net::lookup_host(addr)
            .await
            .map_err(io)?
            .next()
            .ok_or_else(|| SinkError::Spec {
                spec: addr.to_string(),
                reason: "resolves to no address".into(),
            })?;
        let local = if target.is_ipv4() {
            "0.0.0.0:0"
        } else {
            "[::]:0"
        };
        let socket = tokio::net::UdpSocket::bind(local).await.map_err(io)?;
        socket.connect(target).await.map_err(io)?;
        Ok(UdpSink { socket, format })
    }
}

impl Sink for UdpSink {
    fn kind(&self) -> &'static str {
        "udp"
    }

    fn send<'a>(&'a mut self, frame: &'a SinkFrame) -> BoxFuture<'a, Result<(), SinkError>> {
        Box::pin(async move {
            let io = |source| SinkError::Io {
                sink: "udp",
                source,
            };
            match self.format {
                Format::Native => self.socket.send(&codec::encode_binary(frame)).await,
                Format::Json => {
                    self.socket
                        .send(codec::encode_json(frame)?.as_bytes())
                        .await
                }
            }
            .map(drop)
            .map_err(io)
        })
    }

    fn flush(&mut self) -> BoxFuture<'_, Result<(), SinkError>> {
        Box::pin(async { Ok(()) })
    }
}

/// One line per frame on a serial port.
pub struct SerialSink {
    port: tokio_serial::SerialStream,
    format: Format,
}

impl SerialSink {
    /// Opens `path` at `baud`, 8N1, exclusively.
    pub fn open(path: &str, baud: u32, format: Format) -> Result<SerialSink, SinkError> {
        use tokio_serial::SerialPortBuilderExt;
        let port = tokio_serial::new(path, baud)
            .open_native_async()
            .map_err(|e| SinkError::Serial {
                path: path.to_string(),
                reason: e.to_string(),
            })?;
        Ok(SerialSink { port, format })
    }
}

impl Sink for SerialSink {
    fn kind(&self) -> &'static str {
        "serial"
    }

    fn send<'a>(&'a mut self, frame: &'a SinkFrame) -> BoxFuture<'a, Result<(), SinkError>> {
        Box::pin(async move {
            let line = match self.format {
                Format::Native => codec::encode_line(frame),
                Format::Json => codec::encode_json(frame)? + "\n",
            };
            self.port
                .write_all(line.as_bytes())
                .await
                .map_err(|source| SinkError::Io {
                    sink: "serial",
                    source,
                })
        })
    }

    fn flush(&mut self) -> BoxFuture<'_, Result<(), SinkError>> {
        Box::pin(async move {
            self.port.flush().await.map_err(|source| SinkError::Io {
                sink: "serial",
                source,
            })
        })
    }
}

/// A simulated rig integrating the arm's dynamics in real time under the
/// received tensions (zero-order hold between frames), reporting its pose
/// as a sensor would: with the spec's seeded noise, drawn afresh each time
/// the state advances.
pub struct SimSink {
    rig: SimRig,
    tension: Vector6<f64>,
    last: Instant,
    model: Model,
    pose_noise: f64,
    rng: Rng,
    reading: Telemetry,
}

impl SimSink {
    /// The spec's arm at rest with its end-point at `start`, under zero
    /// tension.
    pub fn new(spec: &SimSpec) -> Result<SimSink, SinkError> {
        let model = spec.model.clone();
        let rig = SimRig::at_rest(
            model.arm,
            model.muscles.clone(),
            &Vector2::from(spec.start),
            model.branch,
        )?;
        let mut sink = SimSink {
            rig,
            tension: Vector6::zeros(),
            last: Instant::now(),
            model,
            pose_noise: spec.pose_noise,
            rng: Rng::new(spec.seed),
            reading: Telemetry {
                t: 0.0,
                joint: [0.0; 2],
                joint_velocity: [0.0; 2],
                end_point: [0.0; 2],
            },
        };
        sink.read();
        Ok(sink)
    }

    /// Takes a new reading of the rig's state.
    fn read(&mut self) {
        let (th, w) = (*self.rig.theta(), *self.rig.theta_dot());
        let measured = if self.pose_noise > 0.0 {
            th + Vector2::new(self.rng.gaussian(), self.rng.gaussian()) * self.pose_noise
        } else {
            th
        };
        let x = self.model.arm.forward(&measured);
        self.reading = Telemetry {
            t: self.rig.time(),
            joint: [measured[0], measured[1]],
            joint_velocity: [w[0], w[1]],
            end_point: [x[0], x[1]],
        };
    }

    /// Integrates up to now with the tension held.
    fn catch_up(&mut self) -> Result<(), SinkError> {
        let now = Instant::now();
        let mut left = now.saturating_duration_since(self.last).as_secs_f64();
        // Integrate in pieces: a stalled process must not exceed one call's
        // interval limit.
        while left > 0.0 {
            let step = left.min(1.0);
            self.rig.advance(step, &self.tension)?;
            left -= step;
        }
        self.last = now;
        self.read();
        Ok(())
    }

    /// The simulated rig (its true state, without the reading's noise).
    pub fn rig(&self) -> &SimRig {
        &self.rig
    }
}

impl Sink for SimSink {
    fn kind(&self) -> &'static str {
        "sim"
    }

    fn send<'a>(&'a mut self, frame: &'a SinkFrame) -> BoxFuture<'a, Result<(), SinkError>> {
        Box::pin(async move {
            self.catch_up()?;
            self.tension = Vector6::from(frame.tension);
            Ok(())
        })
    }

    fn poll(&mut self) -> Result<(), SinkError> {
        self.catch_up()
    }

    fn telemetry(&self) -> Option<Telemetry> {
        Some(self.reading)
    }

    fn flush(&mut self) -> BoxFuture<'_, Result<(), SinkError>> {
        Box::pin(async move { self.catch_up() })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sink_specs_parse() {
        let p = |s: &str| s.parse::<SinkSpec>();
        assert_eq!(p("stdout").unwrap(), SinkSpec::Stdout);
        assert_eq!(p("sim").unwrap(), SinkSpec::Sim(Box::default()));
        assert_eq!(
            p("sim?start=-0.2,0.3&pose_noise=0.0017&seed=9").unwrap(),
            SinkSpec::Sim(Box::new(SimSpec {
                start: [-0.2, 0.3],
                pose_noise: 0.0017,
                seed: 9,
                ..SimSpec::default()
            }))
        );
        assert_eq!(
            p("udp://127.0.0.1:9000?format=json").unwrap(),
            SinkSpec::Udp {
                addr: "127.0.0.1:9000".into(),
                format: Format::Json
            }
        );
        assert_eq!(
            p("serial:///dev/ttyACM0?baud=921600").unwrap(),
            SinkSpec::Serial {
                path: "/dev/ttyACM0".into(),
                baud: 921_600,
                format: Format::Native
            }
        );
        for bad in [
            "udp://nohost",
            "serial://dev/tty",
            "serial:///dev/tty?baud=0",
            "sim?start=1",
            "sim?start=nan,0",
            "sim?pose_noise=-0.001",
            "sim?pose_noise=0.2",
            "sim?pose_noise=nan",
            "sim?seed=-1",
            "sim?arm=/nonexistent/arm.json",
            "stdout?colour=red",
            "can://can0",
            "udp://h:1?format=xml",
            "ros2://",
            "ros2:///",
            "ros2:///a//b",
            "ros2:///cmd?domain=233",
        ] {
            assert!(p(bad).is_err(), "{bad} accepted");
        }
        for (bad, parameter) in [
            ("sim?pose_noise=0.5", "pose_noise"),
            ("sim?seed=x", "seed"),
            ("sim?arm=/nonexistent/arm.json", "arm"),
            ("ros2://", "topic"),
            ("ros2://robot/cmd", "topic"),
            ("ros2:///cmd?domain=x", "domain"),
        ] {
            let e = p(bad).unwrap_err().to_string();
            assert!(e.contains(parameter), "{bad}: {e}");
        }
    }

    #[cfg(feature = "ros2")]
    #[test]
    fn ros2_sink_specs_parse() {
        assert_eq!(
            "ros2:///tension_controller/commands?domain=3"
                .parse::<SinkSpec>()
                .unwrap(),
            SinkSpec::Ros2(ros2::Ros2Spec {
                topic: "/tension_controller/commands".into(),
                domain: 3
            })
        );
        let e = "ros2:///cmd?dommain=3"
            .parse::<SinkSpec>()
            .unwrap_err()
            .to_string();
        assert!(e.contains("unknown parameter \"dommain\""), "{e}");
    }

    #[cfg(not(feature = "ros2"))]
    #[test]
    fn the_ros2_sink_says_it_needs_its_feature() {
        let e = "ros2:///tension_controller/commands"
            .parse::<SinkSpec>()
            .unwrap_err()
            .to_string();
        assert!(e.contains("needs the `ros2` feature"), "{e}");
    }

    fn temp_file(name: &str, text: &str) -> std::path::PathBuf {
        let path = std::env::temp_dir().join(format!("musculoplan-{}-{name}", std::process::id()));
        std::fs::write(&path, text).unwrap();
        path
    }

    #[test]
    fn the_sim_rig_takes_its_own_arm() {
        let mut model = Model::paper();
        model.muscles.muscles[2].insertion.at[0] += 0.003;
        let path = temp_file(
            "arm.json",
            &serde_json::to_string(&model.to_spec()).unwrap(),
        );
        let spec: SinkSpec = format!("sim?arm={}", path.display()).parse().unwrap();
        assert_eq!(
            spec,
            SinkSpec::Sim(Box::new(SimSpec {
                model,
                ..SimSpec::default()
            }))
        );
        // A file that is not an arm, and an arm the model refuses, name `arm`.
        for (name, text) in [
            ("bad.json", "{\"links\": 3}"),
            (
                "neg.json",
                &serde_json::to_string(&{
                    let mut m = Model::paper();
                    m.arm.links[0].mass = -1.0;
                    m.to_spec()
                })
                .unwrap(),
            ),
        ] {
            let path = temp_file(name, text);
            let e = format!("sim?arm={}", path.display())
                .parse::<SinkSpec>()
                .unwrap_err()
                .to_string();
            assert!(e.contains("arm:"), "{e}");
        }
    }

    #[test]
    fn the_sim_rig_reports_its_pose_with_seeded_noise() {
        let exact = SimSink::new(&SimSpec::default()).unwrap();
        let noisy = |seed| {
            SimSink::new(&SimSpec {
                pose_noise: 0.0017,
                seed,
                ..SimSpec::default()
            })
            .unwrap()
        };
        let truth = exact.telemetry().unwrap();
        assert_eq!(
            truth.joint,
            [exact.rig().theta()[0], exact.rig().theta()[1]]
        );
        let (a, b, c) = (noisy(3), noisy(3), noisy(4));
        let (ta, tb, tc) = (
            a.telemetry().unwrap(),
            b.telemetry().unwrap(),
            c.telemetry().unwrap(),
        );
        assert_eq!(ta, tb, "the same seed reads the same");
        assert_ne!(ta.joint, tc.joint);
        let model = Model::paper();
        let mut errors = Vec::new();
        let mut sink = noisy(5);
        for _ in 0..2000 {
            sink.read();
            let r = sink.telemetry().unwrap();
            let x = model.arm.forward(&Vector2::from(r.joint));
            assert!(
                (x - Vector2::from(r.end_point)).norm() < 1e-15,
                "the point follows the joints"
            );
            errors.extend((0..2).map(|j| r.joint[j] - truth.joint[j]));
        }
        // The true state is untouched, and the errors have the declared σ.
        assert_eq!(sink.rig().theta(), exact.rig().theta());
        let rms = (errors.iter().map(|e| e * e).sum::<f64>() / errors.len() as f64).sqrt();
        assert!((rms / 0.0017 - 1.0).abs() < 0.05, "rms {rms}");
    }
}
