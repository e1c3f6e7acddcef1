//! The sinks, end to end: what a rig receives over UDP (binary layout,
//! decoded by a test socket), a serial line (through a pseudo-terminal
//! pair) and standard output equals what the server sent (its journal),
//! frame for frame, within the documented rounding toward zero.

mod bridge_common;

use std::collections::HashMap;
use std::time::Duration;

use bridge_common::{Bridge, Server, TOKEN, UdpProbe};
use musculoplan::bridge::controller::sink::runner::DEFAULT_SPIN;
use musculoplan::bridge::controller::sink::{RunnerConfig, SinkRunner, SinkSpec};
use musculoplan::bridge::shared::codec;
use musculoplan_api::bridge::{Frame, FrameSource, Phase, SinkFrame};
use serde_json::json;
use tokio::io::{AsyncBufReadExt, BufReader};

const SECS: Duration = Duration::from_secs(10);
const TARGET: [f64; 6] = [12.5, 0.1, 250.0, 33.333_333, 499.9, 0.0];

fn short(rig: &str) -> serde_json::Value {
    json!({"rig": rig, "tension": TARGET, "ramp": 0.2, "hold": 0.2, "release": 0.2, "rate_hz": 250})
}

/// Runs one execution on `rig` and returns the frames the server sent.
async fn execute(server: &Server, rig: &str) -> Vec<Frame> {
    let api = server.api();
    let (code, st) = api.post("/v1/executions", Some(short(rig))).await;
    assert_eq!(code, 201, "{st}");
    let id = st["id"].as_u64().unwrap();
    let end = api.wait_terminal(id, SECS).await;
    assert_eq!(end["state"], "completed", "{end}");
    let (_, frames) = api.get(&format!("/v1/executions/{id}/frames")).await;
    serde_json::from_value(frames).unwrap()
}

/// What the sink received is what the server sent (its journal): in order,
/// each set-point the server's — rounded toward zero by `narrow` — or, where
/// the bridge's slew budget held it back (a stall of the shared CI cores),
/// on its way there; nothing lost unaccounted (`summary` counts drops).
fn check_against_journal(
    got: &[SinkFrame],
    sent: &[Frame],
    summary: &serde_json::Value,
    narrow: impl Fn(f64) -> f64,
) {
    let by_seq: HashMap<u64, &Frame> = sent.iter().map(|f| (f.seq, f)).collect();
    // The bridge's own numbering: +1 per frame written, no gaps.
    assert!(got.windows(2).all(|w| w[1].seq == w[0].seq + 1));
    let mut prev: Option<&SinkFrame> = None;
    let mut exact = 0;
    for f in got.iter().filter(|f| f.source == FrameSource::Server) {
        let s = by_seq[&f.server_seq];
        assert!((f.t - s.t).abs() <= 5e-7);
        if let Some(p) = prev {
            assert!(f.server_seq >= p.server_seq, "in order");
        }
        if f.limited {
            let p = prev.expect("the first frame starts at the rig's set-point");
            for j in 0..6 {
                let (from, to, at) = (p.tension[j], narrow(s.tension[j]), f.tension[j]);
                assert!(
                    (at - from) * (to - from) >= -1e-6
                        && (at - from).abs() <= (to - from).abs() + 1e-4,
                    "m{} of seq {}: {at} is not on the way from {from} to {to}",
                    j + 1,
                    f.server_seq
                );
            }
        } else {
            assert_eq!(f.phase, s.phase, "{f:?}");
            for j in 0..6 {
                assert_eq!(
                    f.tension[j],
                    narrow(s.tension[j]),
                    "m{} of seq {}",
                    j + 1,
                    f.server_seq
                );
                assert!(f.tension[j] <= s.tension[j], "rounded toward zero");
            }
            exact += 1;
        }
        prev = Some(f);
    }
    let last = prev.unwrap();
    assert_eq!(
        (last.phase, last.tension, last.server_seq),
        (Phase::Safe, [0.0; 6], sent.last().unwrap().seq)
    );
    let distinct: std::collections::HashSet<u64> = got
        .iter()
        .filter(|f| f.source == FrameSource::Server)
        .map(|f| f.server_seq)
        .collect();
    let sink = &summary["sink"];
    let (written, dropped, submitted) = (
        sink["written"].as_u64().unwrap(),
        sink["dropped"].as_u64().unwrap(),
        sink["submitted"].as_u64().unwrap(),
    );
    assert_eq!(written + dropped, submitted, "{summary}");
    assert!(
        distinct.len() as u64 + dropped >= sent.len() as u64,
        "{} of {} frames, {dropped} dropped",
        distinct.len(),
        sent.len()
    );
    eprintln!(
        "sink received {} of {} frames ({exact} exact, {} limited on the way), {dropped} dropped by the sink queue",
        distinct.len(),
        sent.len(),
        got.iter().filter(|f| f.limited).count()
    );
    assert!(
        sent.iter()
            .any(|f| f.phase == Phase::Hold && f.tension == TARGET)
    );
}

fn to_f32(x: f64) -> f64 {
    f64::from(codec::f32_toward_zero(x))
}

fn to_millis(x: f64) -> f64 {
    // What the line carries: 3 decimals, toward zero, parsed back.
    codec::decode_line(&codec::encode_line(&SinkFrame {
        seq: 0,
        server_seq: 0,
        t: 0.0,
        tension: [x; 6],
        phase: Phase::Safe,
        limited: false,
        source: FrameSource::Server,
    }))
    .unwrap()
    .tension[0]
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn udp_datagrams_decode_to_the_frames_the_server_sent() {
    let _serial = bridge_common::serial().await;
    let server = Server::start(Some(TOKEN)).await;
    let probe = UdpProbe::bind().await;
    let mut bridge = Bridge::spawn(
        &server.ws(),
        "udp",
        &probe.url(),
        &["--watchdog-ms", "1000"],
    );
    bridge.event("connected", SECS).await;
    // Read while the execution streams: a socket nobody reads holds only
    // ≈ 256 small datagrams before the kernel drops the rest.
    let reader = tokio::spawn(async move {
        probe
            .until(SECS, |f| {
                f.source == FrameSource::Server && f.phase == Phase::Safe
            })
            .await
    });
    let sent = execute(&server, "udp").await;
    let got: Vec<SinkFrame> = reader.await.unwrap().into_iter().map(|(_, f)| f).collect();
    assert_eq!((got[0].seq, got[0].source), (1, FrameSource::Startup));
    let summary = bridge.terminate().await;
    check_against_journal(&got, &sent, &summary, to_f32);
    server.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn serial_lines_through_a_pty_pair_decode_to_the_frames_the_server_sent() {
    let _serial = bridge_common::serial().await;
    // The test holds the master side, the bridge opens the slave by path.
    let (master, slave) = tokio_serial::SerialStream::pair().expect("pty pair");
    let path = tokio_serial::SerialPort::name(&slave).expect("pty name");
    let server = Server::start(Some(TOKEN)).await;
    let sink = format!("serial://{path}?baud=115200");
    let mut bridge = Bridge::spawn(&server.ws(), "tty", &sink, &["--watchdog-ms", "1000"]);
    bridge.event("connected", SECS).await;
    let mut lines = BufReader::new(master).lines();
    let sent = execute(&server, "tty").await;
    let mut got = Vec::new();
    loop {
        let line = tokio::time::timeout(SECS, lines.next_line())
            .await
            .expect("a line")
            .unwrap()
            .expect("open");
        let f = codec::decode_line(&line).unwrap_or_else(|e| panic!("{line:?}: {e}"));
        got.push(f);
        if f.source == FrameSource::Server && f.phase == Phase::Safe {
            break;
        }
    }
    let summary = bridge.terminate().await;
    check_against_journal(&got, &sent, &summary, to_millis);
    // Shutdown writes the safe set-point last.
    let line = tokio::time::timeout(SECS, lines.next_line())
        .await
        .unwrap()
        .unwrap()
        .unwrap();
    let f = codec::decode_line(&line).unwrap();
    assert_eq!((f.source, f.tension), (FrameSource::Shutdown, [0.0; 6]));
    drop(slave);
    server.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn stdout_is_ndjson_of_the_frames_the_server_sent() {
    let _serial = bridge_common::serial().await;
    let server = Server::start(Some(TOKEN)).await;
    let mut bridge = Bridge::spawn(&server.ws(), "out", "stdout", &["--watchdog-ms", "1000"]);
    bridge.event("connected", SECS).await;
    let sent = execute(&server, "out").await;
    let mut got = Vec::new();
    loop {
        let line = tokio::time::timeout(SECS, bridge.stdout.recv())
            .await
            .unwrap()
            .unwrap();
        let f: SinkFrame = serde_json::from_str(&line).unwrap();
        got.push(f);
        if f.source == FrameSource::Server && f.phase == Phase::Safe {
            break;
        }
    }
    let summary = bridge.terminate().await;
    check_against_journal(&got, &sent, &summary, |x| x);
    server.stop().await;
}

#[tokio::test]
async fn udp_json_format_carries_the_same_frame() {
    let probe = UdpProbe::bind().await;
    let spec: SinkSpec = format!("{}?format=json", probe.url()).parse().unwrap();
    let config = RunnerConfig {
        write_timeout: Duration::from_millis(100),
        jitter_frames: 0,
        priority: None,
        spin: DEFAULT_SPIN,
    };
    let runner = SinkRunner::spawn(spec.open().await.unwrap(), config).unwrap();
    let frame = SinkFrame {
        seq: 0,
        server_seq: 7,
        t: 0.5,
        tension: TARGET,
        phase: Phase::Hold,
        limited: false,
        source: FrameSource::Server,
    };
    runner.submit(frame);
    let mut buf = [0u8; 2048];
    let n = tokio::time::timeout(SECS, probe.socket.recv(&mut buf))
        .await
        .unwrap()
        .unwrap();
    let got = codec::decode_json(std::str::from_utf8(&buf[..n]).unwrap()).unwrap();
    assert_eq!(got, SinkFrame { seq: 1, ..frame });
    let (stats, _) = runner.close().await;
    assert_eq!((stats.submitted, stats.written, stats.errors), (1, 1, 0));
}
