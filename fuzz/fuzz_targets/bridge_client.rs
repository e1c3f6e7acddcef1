//! The controller PC's decisions (`musculoplan::bridge::controller::client::ClientCore`)
//! under a hostile or broken server: arbitrary rig limits, then an arbitrary
//! sequence of frames (any seq, time, tension — NaN, ∞, negative, huge —
//! and phase), execution notices, e-stops, link losses, watchdog checks,
//! catch-ups and clock advances.
//!
//! Whatever arrives, every set-point the sink is given must be finite and
//! within the rig's `[v_min, v_max]`; between two bridge-generated safe
//! set-points, no muscle may move more than `slew · (Δt + MAX_FRAME_DT)`
//! over any window `Δt` (docs/bridge.md, "Safety behaviour"); after a
//! watchdog trip or an e-stop no server frame may reach the sink until a new
//! execution is announced; applied server frames have increasing `seq`
//! within a session.

#![no_main]

use std::time::Duration;

use tokio::time::Instant;

use libfuzzer_sys::arbitrary::{Result as ArbResult, Unstructured};
use libfuzzer_sys::fuzz_target;
use musculoplan::bridge::controller::client::{ClientCore, DropReason, MAX_FRAME_DT};
use musculoplan::bridge::shared::safety::Limits;
use musculoplan_api::bridge::{
    ExecutionNotice, ExecutionState, Frame, FrameSource, Phase, RigLimits, SinkFrame,
};

const PHASES: [Phase; 4] = [Phase::Ramp, Phase::Hold, Phase::Release, Phase::Safe];
const STATES: [ExecutionState; 5] = [
    ExecutionState::Pending,
    ExecutionState::Running,
    ExecutionState::Completed,
    ExecutionState::Stopped,
    ExecutionState::Aborted,
];

fn tension(u: &mut Unstructured) -> ArbResult<f64> {
    Ok(match u.int_in_range(0u8..=4)? {
        0 => f64::from_bits(u.arbitrary()?),
        1 => *u.choose(&[
            f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
            -0.0,
            1e300,
            -1e300,
        ])?,
        _ => f64::from(u.int_in_range(0u32..=1_200_000)?) / 1000.0,
    })
}

fn limits(u: &mut Unstructured) -> ArbResult<Limits> {
    let mut raw = RigLimits {
        v_min: [0.0; 6],
        v_max: [500.0; 6],
        slew: 2000.0,
        safe: [0.0; 6],
    };
    for j in 0..6 {
        raw.v_min[j] = f64::from(u.int_in_range(0u16..=100)?);
        raw.v_max[j] = raw.v_min[j] + f64::from(u.int_in_range(0u16..=1000)?);
        raw.safe[j] = raw.v_min[j];
    }
    raw.slew = f64::from(u.int_in_range(1u32..=100_000)?) / 10.0;
    Ok(Limits::new(raw).expect("constructed within the documented ranges"))
}

struct Checker {
    limits: Limits,
    /// Server-sourced outputs since the last bridge-generated safe jump:
    /// (time [s], set-point).
    window: Vec<(f64, [f64; 6])>,
    latched: bool,
}

impl Checker {
    fn output(&mut self, f: &SinkFrame, now: f64) {
        for j in 0..6 {
            let x = f.tension[j];
            assert!(x.is_finite(), "non-finite set-point {f:?}");
            assert!(
                x >= self.limits.v_min()[j] && x <= self.limits.v_max()[j],
                "m{} = {x} outside [{}, {}]",
                j + 1,
                self.limits.v_min()[j],
                self.limits.v_max()[j]
            );
        }
        if f.source != FrameSource::Server {
            // The stop path jumps to safe, unlimited by design.
            assert_eq!(&f.tension, self.limits.safe());
            self.window.clear();
            self.window.push((now, f.tension));
            return;
        }
        let burst = MAX_FRAME_DT.as_secs_f64();
        let slew = self.limits.slew();
        for (t0, x0) in &self.window {
            let allowed = slew * (now - t0 + burst);
            for (j, (x, x0)) in f.tension.iter().zip(x0).enumerate() {
                let moved = (x - x0).abs();
                assert!(
                    moved <= allowed * (1.0 + 1e-12) + 1e-9,
                    "m{} moved {moved} N in {} s (allowed {allowed})",
                    j + 1,
                    now - t0
                );
            }
        }
        self.window.push((now, f.tension));
    }
}

fn run(u: &mut Unstructured) -> ArbResult<()> {
    let limits = limits(u)?;
    let epoch = Instant::now();
    let mut elapsed = Duration::ZERO;
    let watchdog = Duration::from_millis(u.int_in_range(1u64..=500)?);
    let mut core = ClientCore::new(limits, watchdog, epoch);
    let mut check = Checker {
        limits,
        window: Vec::new(),
        latched: false,
    };
    let start = core.startup(epoch);
    check.output(&start, 0.0);
    let mut last_seq: Option<u64> = None;
    let mut seq = 0u64;
    for _ in 0..u.int_in_range(0u16..=400)? {
        let now = epoch + elapsed;
        let secs = elapsed.as_secs_f64();
        match u.int_in_range(0u8..=9)? {
            // Frames, most often in order.
            0..=3 => {
                seq = match u.int_in_range(0u8..=7)? {
                    0 => u.arbitrary()?,
                    1 => seq.saturating_sub(u.int_in_range(0u64..=3)?),
                    _ => seq.saturating_add(1),
                };
                let f = Frame {
                    seq,
                    t: tension(u)?,
                    tension: [
                        tension(u)?,
                        tension(u)?,
                        tension(u)?,
                        tension(u)?,
                        tension(u)?,
                        tension(u)?,
                    ],
                    phase: *u.choose(&PHASES)?,
                };
                match core.on_frame(&f, now) {
                    Ok(out) => {
                        assert!(!check.latched, "a frame passed the latch");
                        assert!(f.t.is_finite() && f.tension.iter().all(|x| x.is_finite()));
                        assert!(
                            last_seq.is_none_or(|l| f.seq > l),
                            "seq {} after {last_seq:?}",
                            f.seq
                        );
                        last_seq = Some(f.seq);
                        check.output(&out, secs);
                    }
                    Err(DropReason::Latched) => assert!(check.latched),
                    Err(_) => {}
                }
            }
            4 => elapsed += Duration::from_micros(u.int_in_range(0u64..=200_000)?),
            5 => {
                if let Some(out) = core.on_watchdog(now) {
                    check.latched = true;
                    check.output(&out, secs);
                }
            }
            6 => {
                if let Some(out) = core.catch_up(now) {
                    check.output(&out, secs);
                }
            }
            7 => {
                let n = ExecutionNotice {
                    id: u.arbitrary()?,
                    state: *u.choose(&STATES)?,
                    reason: None,
                };
                core.on_execution(&n);
                if matches!(n.state, ExecutionState::Running | ExecutionState::Pending) {
                    check.latched = false;
                }
            }
            8 => {
                let out = core.on_estop(now);
                check.latched = true;
                check.output(&out, secs);
            }
            _ => {
                let out = core.on_link_lost(now);
                check.output(&out, secs);
                if u.arbitrary()? {
                    core.new_session();
                    last_seq = None;
                }
            }
        }
    }
    let out = core.on_shutdown(epoch + elapsed);
    check.output(&out, elapsed.as_secs_f64());
    Ok(())
}

fuzz_target!(|data: &[u8]| {
    let _ = run(&mut Unstructured::new(data));
});
