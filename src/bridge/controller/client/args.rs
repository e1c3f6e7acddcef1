//! `musculoplan bridge`'s command line ([`BridgeArgs`]) and its validation
//! into the [`Config`] the loop runs with: rig id, server URL (and its TLS
//! trust), token, the rig's limits, watchdog, jitter buffer, sink and
//! backoff.

use std::path::PathBuf;
use std::sync::Arc;
use std::time::Duration;

use musculoplan_api::bridge::RigLimits;

use crate::bridge::controller::jitter::{DEFAULT_JITTER_FRAMES, MAX_JITTER_FRAMES};
use crate::bridge::controller::sink::runner::{DEFAULT_SPIN, MAX_PRIORITY, MAX_SPIN};
use crate::bridge::controller::sink::{SinkError, SinkSpec};
use crate::bridge::shared::rig_id::valid_rig_id;
use crate::bridge::shared::safety::{LimitError, Limits};
use crate::bridge::shared::token::Token;

/// Command-line arguments of `musculoplan bridge`.
#[derive(Debug, Clone, clap::Args)]
pub struct BridgeArgs {
    /// Server base URL, e.g. `wss://lab-server:8443` or `ws://10.0.0.2:8080`
    /// (`/v1/bridge` is appended when the URL has no path).
    #[arg(long)]
    pub server: String,
    /// CA certificate(s) (PEM) to trust for a `wss://` server instead of
    /// the system's roots (e.g. a lab's own CA, or a self-signed server
    /// certificate).
    #[arg(long)]
    pub ca: Option<PathBuf>,
    /// Rig id (`A–Z a–z 0–9 . _ -`, at most 64).
    #[arg(long)]
    pub rig: String,
    /// Sink: `udp://HOST:PORT[?format=json]`, `serial:///dev/…[?baud=N][&format=json]`,
    /// `ros2:///TOPIC[?domain=N]` (built with the `ros2` feature), `stdout` or
    /// `sim[?start=X,Y][&arm=FILE][&pose_noise=RAD][&seed=N]`.
    #[arg(long)]
    pub sink: String,
    /// The rig's bearer token: read from `MUSCULOPLAN_BRIDGE_TOKEN` only,
    /// never a flag, so that it does not show in `ps`.
    #[arg(skip = std::env::var("MUSCULOPLAN_BRIDGE_TOKEN").ok().map(Token::from))]
    pub token: Option<Token>,
    /// Watchdog in ms: no frame for this long → the sink gets the safe set-point.
    #[arg(long, default_value_t = 50)]
    pub watchdog_ms: u64,
    /// Jitter buffer depth in frames: the sink gets each set-point this many
    /// stream periods after it was due, re-timed on this machine's clock
    /// (0: written on arrival, with the network's jitter; at most 16).
    #[arg(long, default_value_t = DEFAULT_JITTER_FRAMES)]
    pub jitter_frames: usize,
    /// Run the sink's thread under `SCHED_FIFO` at this priority (1–99), as
    /// a real-time control loop: ordinary processes then cannot delay its
    /// writes. Needs `CAP_SYS_NICE` or an `RLIMIT_RTPRIO` at least this high;
    /// refused, the bridge does not start. Default: ordinary scheduling.
    #[arg(long)]
    pub sink_priority: Option<u8>,
    /// µs before each write at which the sink's thread stops sleeping and
    /// spins (at most 1000): a wake-up later than this writes late, and
    /// each frame costs up to this much CPU.
    #[arg(long, default_value_t = DEFAULT_SPIN.as_micros() as u64)]
    pub sink_spin_us: u64,
    /// Safe set-point in N: one value for all muscles or six, comma-separated.
    #[arg(
        long,
        value_delimiter = ',',
        default_value = "0",
        allow_negative_numbers = true
    )]
    pub safe_tension: Vec<f64>,
    /// Lowest tension in N: one value or six.
    #[arg(
        long,
        value_delimiter = ',',
        default_value = "0",
        allow_negative_numbers = true
    )]
    pub v_min: Vec<f64>,
    /// Highest tension in N: one value or six.
    #[arg(
        long,
        value_delimiter = ',',
        default_value = "500",
        allow_negative_numbers = true
    )]
    pub v_max: Vec<f64>,
    /// Slew limit in N/s.
    #[arg(long, default_value_t = 2000.0)]
    pub slew: f64,
    /// First reconnection delay in ms; doubles per failure.
    #[arg(long, default_value_t = 100)]
    pub backoff_min_ms: u64,
    /// Longest reconnection delay in ms.
    #[arg(long, default_value_t = 5000)]
    pub backoff_max_ms: u64,
}

/// A bridge that cannot start.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ClientError {
    /// No token in the environment.
    #[error(
        "set MUSCULOPLAN_BRIDGE_TOKEN to the rig's bearer token (never a flag: command lines show in `ps`)"
    )]
    Token,
    /// An argument is invalid.
    #[error("--{arg}: {reason}")]
    Arg {
        /// The argument.
        arg: &'static str,
        /// What is wrong.
        reason: String,
    },
    /// The limits are inconsistent.
    #[error(transparent)]
    Limit(#[from] LimitError),
    /// The sink cannot be opened.
    #[error(transparent)]
    Sink(#[from] SinkError),
}

fn six(arg: &'static str, v: &[f64]) -> Result<[f64; 6], ClientError> {
    match *v {
        [x] => Ok([x; 6]),
        [a, b, c, d, e, f] => Ok([a, b, c, d, e, f]),
        _ => Err(ClientError::Arg {
            arg,
            reason: format!("give 1 or 6 values, not {}", v.len()),
        }),
    }
}

/// The validated configuration of a bridge.
#[derive(Debug, Clone)]
pub struct Config {
    /// WebSocket URL including `?rig=`.
    pub url: String,
    /// The TLS configuration of a `wss://` URL.
    pub tls: Option<Arc<rustls::ClientConfig>>,
    /// Bearer token.
    pub token: Token,
    /// Rig id.
    pub rig: String,
    /// The rig's limits.
    pub limits: Limits,
    /// Watchdog timeout.
    pub watchdog: Duration,
    /// Jitter buffer depth in frames (0: off).
    pub jitter_frames: usize,
    /// `SCHED_FIFO` priority of the sink's thread (`None`: ordinary).
    pub sink_priority: Option<u8>,
    /// The sink thread's spin before each write.
    pub sink_spin: Duration,
    /// Sink.
    pub sink: SinkSpec,
    /// Backoff bounds.
    pub backoff: (Duration, Duration),
}

impl Config {
    /// Validates the arguments.
    pub fn from_args(args: &BridgeArgs) -> Result<Config, ClientError> {
        if !valid_rig_id(&args.rig) {
            return Err(ClientError::Arg {
                arg: "rig",
                reason: format!("{:?} is not 1–64 of A–Z a–z 0–9 . _ -", args.rig),
            });
        }
        let token = match &args.token {
            Some(t) if !t.expose().trim().is_empty() => t.clone(),
            _ => return Err(ClientError::Token),
        };
        let base = args.server.trim_end_matches('/');
        let (rest, secure) = match (base.strip_prefix("wss://"), base.strip_prefix("ws://")) {
            (Some(rest), _) => (rest, true),
            (None, Some(rest)) => (rest, false),
            (None, None) => {
                return Err(ClientError::Arg {
                    arg: "server",
                    reason: format!("{base:?} must start with wss:// or ws://"),
                });
            }
        };
        let tls = match (secure, &args.ca) {
            (true, ca) => Some(
                crate::tls::client_config(ca.as_deref())
                    .map_err(|reason| ClientError::Arg { arg: "ca", reason })?,
            ),
            (false, Some(_)) => {
                return Err(ClientError::Arg {
                    arg: "ca",
                    reason: "a CA is for a wss:// server".into(),
                });
            }
            (false, None) => None,
        };
        if rest.is_empty() || rest.contains('?') {
            return Err(ClientError::Arg {
                arg: "server",
                reason: format!("{base:?} needs HOST:PORT and no query"),
            });
        }
        let url = if rest.contains('/') {
            format!("{base}?rig={}", args.rig)
        } else {
            format!("{base}/v1/bridge?rig={}", args.rig)
        };
        if !(1..=60_000).contains(&args.watchdog_ms) {
            return Err(ClientError::Arg {
                arg: "watchdog-ms",
                reason: format!("{} is outside 1..60000", args.watchdog_ms),
            });
        }
        if args.jitter_frames > MAX_JITTER_FRAMES {
            return Err(ClientError::Arg {
                arg: "jitter-frames",
                reason: format!("{} is above {MAX_JITTER_FRAMES}", args.jitter_frames),
            });
        }
        if let Some(p) = args.sink_priority
            && !(1..=MAX_PRIORITY).contains(&p)
        {
            return Err(ClientError::Arg {
                arg: "sink-priority",
                reason: format!("{p} is outside 1..={MAX_PRIORITY}"),
            });
        }
        if args.sink_spin_us > MAX_SPIN.as_micros() as u64 {
            return Err(ClientError::Arg {
                arg: "sink-spin-us",
                reason: format!("{} is above {}", args.sink_spin_us, MAX_SPIN.as_micros()),
            });
        }
        if args.backoff_min_ms == 0 || args.backoff_min_ms > args.backoff_max_ms {
            return Err(ClientError::Arg {
                arg: "backoff-min-ms",
                reason: "need 0 < backoff-min-ms ≤ backoff-max-ms".into(),
            });
        }
        let limits = Limits::new(RigLimits {
            v_min: six("v-min", &args.v_min)?,
            v_max: six("v-max", &args.v_max)?,
            slew: args.slew,
            safe: six("safe-tension", &args.safe_tension)?,
        })?;
        Ok(Config {
            url,
            tls,
            token,
            rig: args.rig.clone(),
            limits,
            watchdog: Duration::from_millis(args.watchdog_ms),
            jitter_frames: args.jitter_frames,
            sink_priority: args.sink_priority,
            sink_spin: Duration::from_micros(args.sink_spin_us),
            sink: args.sink.parse()?,
            backoff: (
                Duration::from_millis(args.backoff_min_ms),
                Duration::from_millis(args.backoff_max_ms),
            ),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn args() -> BridgeArgs {
        BridgeArgs {
            server: "ws://127.0.0.1:8080".into(),
            ca: None,
            rig: "lab-1".into(),
            sink: "stdout".into(),
            token: Some("x".repeat(20).into()),
            watchdog_ms: 50,
            jitter_frames: 3,
            sink_priority: None,
            sink_spin_us: 200,
            safe_tension: vec![0.0],
            v_min: vec![0.0],
            v_max: vec![500.0],
            slew: 2000.0,
            backoff_min_ms: 100,
            backoff_max_ms: 5000,
        }
    }

    #[test]
    fn arguments_are_validated() {
        let c = Config::from_args(&args()).unwrap();
        assert_eq!(c.url, "ws://127.0.0.1:8080/v1/bridge?rig=lab-1");
        let mut a = args();
        a.server = "ws://h:1/custom/".into();
        assert_eq!(
            Config::from_args(&a).unwrap().url,
            "ws://h:1/custom?rig=lab-1"
        );
        assert!(c.tls.is_none());
        // wss:// with a CA that is not a certificate is refused at start.
        a.server = "wss://h:1".into();
        a.ca = Some(PathBuf::from("Cargo.toml"));
        let e = Config::from_args(&a).unwrap_err().to_string();
        assert!(
            e.starts_with("--ca: ") && e.contains("no PEM certificate"),
            "{e}"
        );
        for tweak in [
            (|a: &mut BridgeArgs| a.rig = "lab 1".into()) as fn(&mut BridgeArgs),
            |a| a.rig = String::new(),
            |a| a.server = "http://h:1".into(),
            |a| a.server = "https://h:1".into(),
            |a| a.token = Some(" ".into()),
            |a| a.token = None,
            |a| a.ca = Some("ca.pem".into()),
            |a| a.v_max = vec![1.0, 2.0],
            |a| a.safe_tension = vec![600.0],
            |a| a.v_min = vec![-1.0],
            |a| a.slew = 0.0,
            |a| a.watchdog_ms = 0,
            |a| a.jitter_frames = 17,
            |a| a.sink_priority = Some(0),
            |a| a.sink_priority = Some(100),
            |a| a.sink_spin_us = 1001,
            |a| a.backoff_min_ms = 10_000,
            |a| a.sink = "can://can0".into(),
        ] {
            let mut a = args();
            tweak(&mut a);
            assert!(Config::from_args(&a).is_err(), "{a:?}");
        }
    }
}
