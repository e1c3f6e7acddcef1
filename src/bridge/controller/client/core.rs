//! [`ClientCore`]: the controller PC's decisions, free of I/O — which
//! frames to forward (in order, finite, not latched), the slew budget that
//! limits them against wall-clock time, the catch-up after a stall, the
//! watchdog, the latch after a watchdog trip or an e-stop, and the safe
//! set-point on every way out. Time is passed in, so the tests drive the
//! watchdog exactly.

use std::time::Duration;

use musculoplan_api::bridge::{
    ClientHeartbeat, ExecutionNotice, ExecutionState, Frame, FrameSource, LinkState, Phase,
    SinkFrame, Telemetry, TimingStats,
};
use tokio::time::Instant;

use crate::bridge::shared::safety::{Limits, SlewBudget};
use crate::bridge::shared::timing::IntervalStats;

/// Burst of the bridge's slew budget ([`SlewBudget`]): the arrival jitter
/// a well-formed stream may have without being limited, and the most a
/// set-point can move at once after a pause, `slew · MAX_FRAME_DT`.
pub const MAX_FRAME_DT: Duration = Duration::from_millis(20);

/// Why a frame was not forwarded.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DropReason {
    /// Latched after a watchdog trip or e-stop.
    Latched,
    /// `seq` not above the last applied one.
    OutOfOrder {
        /// The frame's seq.
        seq: u64,
        /// The last applied seq.
        last: u64,
    },
    /// A time or tension is not finite.
    NotFinite,
}

/// Per-execution receive statistics.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ExecutionReceipt {
    /// Execution id, if announced.
    pub id: Option<u64>,
    /// Frames applied.
    pub applied: u64,
    /// Frames dropped.
    pub dropped: u64,
    /// Frames whose set-point the bridge had to limit.
    pub limited: u64,
    /// Arrival intervals of applied frames.
    pub arrivals: IntervalStats,
}

impl ExecutionReceipt {
    /// The arrival timing.
    pub fn timing(&self) -> Option<TimingStats> {
        self.arrivals.summary(0)
    }
}

/// The bridge's decisions, free of I/O: time is passed in, so that the
/// watchdog's timing is tested exactly, without sleeping.
#[derive(Debug, Clone)]
pub struct ClientCore {
    limiter: SlewBudget,
    watchdog: Duration,
    epoch: Instant,
    last_applied_at: Option<Instant>,
    last_frame_at: Option<Instant>,
    armed: bool,
    latched: Option<LinkState>,
    state: LinkState,
    last_seq: Option<u64>,
    last_server_seq: u64,
    last_t: f64,
    applied: u64,
    dropped: u64,
    receipt: ExecutionReceipt,
    /// The last server frame and its clamped set-point, while the slew
    /// budget still holds the sink short of it.
    pending: Option<(Frame, [f64; 6])>,
}

impl ClientCore {
    /// A bridge whose rig is (to be) at its safe set-point.
    pub fn new(limits: Limits, watchdog: Duration, now: Instant) -> ClientCore {
        ClientCore {
            limiter: SlewBudget::new(limits, limits.safe(), MAX_FRAME_DT.as_secs_f64()),
            watchdog,
            epoch: now,
            last_applied_at: None,
            last_frame_at: None,
            armed: false,
            latched: None,
            state: LinkState::Idle,
            last_seq: None,
            last_server_seq: 0,
            last_t: 0.0,
            applied: 0,
            dropped: 0,
            receipt: ExecutionReceipt::default(),
            pending: None,
        }
    }

    /// The rig's limits.
    pub fn limits(&self) -> &Limits {
        self.limiter.limits()
    }

    /// Set-point the sink was last given.
    pub fn setpoint(&self) -> &[f64; 6] {
        self.limiter.current()
    }

    /// Link state.
    pub fn state(&self) -> LinkState {
        self.state
    }

    /// The current execution's statistics.
    pub fn receipt(&self) -> &ExecutionReceipt {
        &self.receipt
    }

    /// A new WebSocket session: sequence numbers restart.
    pub fn new_session(&mut self) {
        self.last_seq = None;
        self.applied = 0;
        self.dropped = 0;
    }

    fn local(&mut self, source: FrameSource, now: Instant) -> SinkFrame {
        let tension = self.limiter.to_safe();
        self.armed = false;
        self.pending = None;
        self.last_applied_at = Some(now);
        SinkFrame {
            seq: 0,
            server_seq: self.last_server_seq,
            t: self.last_t,
            tension,
            phase: Phase::Safe,
            limited: false,
            source,
        }
    }

    /// The safe set-point at startup, before any connection.
    pub fn startup(&mut self, now: Instant) -> SinkFrame {
        self.local(FrameSource::Startup, now)
    }

    /// Validates and limits a server frame.
    pub fn on_frame(&mut self, f: &Frame, now: Instant) -> Result<SinkFrame, DropReason> {
        let verdict = if self.latched.is_some() {
            Err(DropReason::Latched)
        } else if let Some(last) = self.last_seq.filter(|&last| f.seq <= last) {
            Err(DropReason::OutOfOrder { seq: f.seq, last })
        } else if !f.t.is_finite() || !f.tension.iter().all(|x| x.is_finite()) {
            Err(DropReason::NotFinite)
        } else {
            Ok(())
        };
        if let Err(reason) = verdict {
            self.dropped += 1;
            self.receipt.dropped += 1;
            return Err(reason);
        }
        let elapsed = self
            .last_applied_at
            .map_or(Duration::ZERO, |at| now.saturating_duration_since(at));
        let (clamped, _) = self
            .limiter
            .limits()
            .clamp(&f.tension, self.limiter.current());
        let out = self.limiter.step(&f.tension, elapsed.as_secs_f64());
        let at_safe = out.value == *self.limiter.limits().safe();
        // A "safe" frame the bridge could not follow all the way is still
        // on its way there.
        let phase = match f.phase {
            Phase::Safe if !at_safe => Phase::Release,
            p => p,
        };
        self.pending = (out.value != clamped).then_some((*f, clamped));
        // After the server's final (safe) frame nothing more is coming: the
        // catch-up, not the watchdog, finishes the way to safe.
        self.armed = f.phase != Phase::Safe;
        self.state = if self.armed || self.pending.is_some() {
            LinkState::Streaming
        } else {
            LinkState::Idle
        };
        self.last_applied_at = Some(now);
        self.last_frame_at = Some(now);
        self.last_seq = Some(f.seq);
        self.last_server_seq = f.seq;
        self.last_t = f.t;
        self.applied += 1;
        self.receipt.applied += 1;
        self.receipt.limited += u64::from(out.limited);
        self.receipt
            .arrivals
            .record(now.saturating_duration_since(self.epoch).as_secs_f64());
        Ok(SinkFrame {
            seq: 0,
            server_seq: f.seq,
            t: f.t,
            tension: out.value,
            phase,
            limited: out.limited,
            source: FrameSource::Server,
        })
    }

    /// Whether the slew budget holds the sink short of the last frame.
    pub fn lagging(&self) -> bool {
        self.pending.is_some()
    }

    /// Moves on towards the last frame's set-point after its slew budget
    /// held the sink short of it (a stall, then a burst of frames, or the
    /// stream's last frame): repeats that frame with the then-allowed
    /// set-point. `None` when not lagging. Does not feed the watchdog.
    pub fn catch_up(&mut self, now: Instant) -> Option<SinkFrame> {
        let (f, clamped) = self.pending?;
        let elapsed = self
            .last_applied_at
            .map_or(Duration::ZERO, |at| now.saturating_duration_since(at));
        let out = self.limiter.step(&clamped, elapsed.as_secs_f64());
        self.last_applied_at = Some(now);
        let reached = out.value == clamped;
        let at_safe = out.value == *self.limiter.limits().safe();
        let phase = match f.phase {
            Phase::Safe if !at_safe => Phase::Release,
            p => p,
        };
        if reached {
            self.pending = None;
            if !self.armed {
                self.state = LinkState::Idle;
            }
        }
        Some(SinkFrame {
            seq: 0,
            server_seq: f.seq,
            t: f.t,
            tension: out.value,
            phase,
            limited: out.value != f.tension,
            source: FrameSource::Server,
        })
    }

    /// When the watchdog fires if no frame arrives (armed while a stream is
    /// running, until its final, safe frame).
    pub fn watchdog_deadline(&self) -> Option<Instant> {
        self.last_frame_at
            .filter(|_| self.armed)
            .map(|at| at + self.watchdog)
    }

    /// The watchdog's safe frame, if it is due at `now`; latches.
    pub fn on_watchdog(&mut self, now: Instant) -> Option<SinkFrame> {
        let due = self.watchdog_deadline().is_some_and(|d| now >= d);
        due.then(|| {
            self.latched = Some(LinkState::Watchdog);
            self.state = LinkState::Watchdog;
            self.local(FrameSource::Watchdog, now)
        })
    }

    /// An e-stop: the safe set-point at once; latches.
    pub fn on_estop(&mut self, now: Instant) -> SinkFrame {
        self.latched = Some(LinkState::Estop);
        self.state = LinkState::Estop;
        self.local(FrameSource::Estop, now)
    }

    /// The link is gone: the safe set-point at once. The next session
    /// starts unlatched only if nothing latched this one.
    pub fn on_link_lost(&mut self, now: Instant) -> SinkFrame {
        if self.latched.is_none() {
            self.state = LinkState::Idle;
        }
        self.local(FrameSource::LinkLost, now)
    }

    /// Shutting down: the safe set-point.
    pub fn on_shutdown(&mut self, now: Instant) -> SinkFrame {
        self.local(FrameSource::Shutdown, now)
    }

    /// An execution notice. A new execution clears the latch and starts a
    /// new receipt; a terminal one returns the finished receipt.
    pub fn on_execution(&mut self, n: &ExecutionNotice) -> Option<ExecutionReceipt> {
        match n.state {
            ExecutionState::Running | ExecutionState::Pending => {
                self.latched = None;
                if self.state != LinkState::Streaming {
                    self.state = LinkState::Idle;
                }
                self.receipt = ExecutionReceipt {
                    id: Some(n.id),
                    ..ExecutionReceipt::default()
                };
                None
            }
            _ => Some(std::mem::take(&mut self.receipt)),
        }
    }

    /// The heartbeat to send.
    pub fn heartbeat(&self, telemetry: Option<Telemetry>, sink_errors: u64) -> ClientHeartbeat {
        ClientHeartbeat {
            last_seq: self.last_seq,
            setpoint: *self.setpoint(),
            state: self.state,
            applied: self.applied,
            dropped: self.dropped,
            sink_errors,
            telemetry,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use musculoplan_api::bridge::RigLimits;

    fn limits() -> Limits {
        Limits::new(RigLimits {
            v_min: [0.0; 6],
            v_max: [100.0; 6],
            slew: 1000.0,
            safe: [0.0; 6],
        })
        .unwrap()
    }

    fn frame(seq: u64, tension: [f64; 6], phase: Phase) -> Frame {
        Frame {
            seq,
            t: seq as f64 * 0.001,
            tension,
            phase,
        }
    }

    fn core() -> (ClientCore, Instant) {
        let t0 = Instant::now();
        (ClientCore::new(limits(), Duration::from_millis(50), t0), t0)
    }

    fn ms(n: u64) -> Duration {
        Duration::from_millis(n)
    }

    #[test]
    fn watchdog_fires_exactly_at_the_timeout_and_latches() {
        let (mut c, t0) = core();
        assert_eq!(
            c.watchdog_deadline(),
            None,
            "idle at safe: nothing to guard"
        );
        c.on_frame(&frame(1, [0.5; 6], Phase::Ramp), t0).unwrap();
        let last = t0 + ms(1);
        c.on_frame(&frame(2, [1.0; 6], Phase::Ramp), last).unwrap();
        assert_eq!(c.watchdog_deadline(), Some(last + ms(50)));
        assert_eq!(c.on_watchdog(last + ms(49)), None);
        let f = c.on_watchdog(last + ms(50)).unwrap();
        assert_eq!(
            (f.phase, f.source, f.tension),
            (Phase::Safe, FrameSource::Watchdog, [0.0; 6])
        );
        assert_eq!(c.state(), LinkState::Watchdog);
        assert_eq!(c.on_watchdog(last + ms(200)), None, "fires once");
        // Latched: late frames of the same execution do not restart motion.
        assert_eq!(
            c.on_frame(&frame(3, [1.0; 6], Phase::Hold), last + ms(60)),
            Err(DropReason::Latched)
        );
        // A new execution unlatches.
        c.on_execution(&ExecutionNotice {
            id: 2,
            state: ExecutionState::Running,
            reason: None,
        });
        assert!(
            c.on_frame(&frame(4, [0.0; 6], Phase::Ramp), last + ms(70))
                .is_ok()
        );
    }

    #[test]
    fn watchdog_is_disarmed_at_the_safe_setpoint() {
        let (mut c, t0) = core();
        c.on_frame(&frame(1, [0.5; 6], Phase::Release), t0).unwrap();
        assert!(c.watchdog_deadline().is_some());
        let f = c
            .on_frame(&frame(2, [0.0; 6], Phase::Safe), t0 + ms(1))
            .unwrap();
        assert_eq!(f.phase, Phase::Safe);
        assert_eq!(c.watchdog_deadline(), None);
        assert_eq!(c.state(), LinkState::Idle);
    }

    #[test]
    fn out_of_order_duplicate_and_non_finite_frames_are_dropped() {
        let (mut c, t0) = core();
        c.on_frame(&frame(5, [0.0; 6], Phase::Ramp), t0).unwrap();
        assert_eq!(
            c.on_frame(&frame(5, [0.0; 6], Phase::Ramp), t0 + ms(1)),
            Err(DropReason::OutOfOrder { seq: 5, last: 5 })
        );
        assert_eq!(
            c.on_frame(&frame(3, [0.0; 6], Phase::Ramp), t0 + ms(2)),
            Err(DropReason::OutOfOrder { seq: 3, last: 5 })
        );
        let mut nan = frame(6, [0.0; 6], Phase::Ramp);
        nan.tension[2] = f64::NAN;
        assert_eq!(c.on_frame(&nan, t0 + ms(3)), Err(DropReason::NotFinite));
        let mut bad_t = frame(6, [0.0; 6], Phase::Ramp);
        bad_t.t = f64::INFINITY;
        assert_eq!(c.on_frame(&bad_t, t0 + ms(3)), Err(DropReason::NotFinite));
        assert_eq!(c.heartbeat(None, 0).dropped, 4);
        // Dropped frames do not feed the watchdog.
        assert_eq!(c.watchdog_deadline(), Some(t0 + ms(50)));
        // A new session restarts the numbering.
        c.new_session();
        assert!(
            c.on_frame(&frame(1, [0.0; 6], Phase::Ramp), t0 + ms(4))
                .is_ok()
        );
    }

    #[test]
    fn hostile_setpoints_are_clamped_and_slew_limited_by_wall_clock() {
        let (mut c, t0) = core();
        // A step to 10× v_max after a long pause: the credit is capped at
        // MAX_FRAME_DT, so the sink moves at most slew · 20 ms = 20 N.
        c.on_frame(&frame(1, [0.0; 6], Phase::Ramp), t0).unwrap();
        let f = c
            .on_frame(&frame(2, [1000.0; 6], Phase::Hold), t0 + ms(5000))
            .unwrap();
        assert!(f.limited);
        assert!(
            f.tension.iter().all(|&x| (x - 20.0).abs() < 1e-9),
            "{:?}",
            f.tension
        );
        // 1 ms later: 1 N more, never above v_max however long it goes on.
        let f = c
            .on_frame(&frame(3, [1000.0; 6], Phase::Hold), t0 + ms(5001))
            .unwrap();
        assert!(f.tension.iter().all(|&x| (x - 21.0).abs() < 1e-9));
        let mut t = t0 + ms(5001);
        for seq in 4..400 {
            t += ms(1);
            let f = c
                .on_frame(&frame(seq, [1000.0; 6], Phase::Hold), t)
                .unwrap();
            assert!(f.tension.iter().all(|&x| x <= 100.0));
        }
        assert_eq!(c.setpoint(), &[100.0; 6]);
        // A "safe" frame the limiter cannot reach at once is reported as
        // release, and the bridge catches up on its own (the stream is over:
        // no watchdog): a full 20 N bucket at once, then 1 N per ms.
        let f = c
            .on_frame(&frame(400, [0.0; 6], Phase::Safe), t + ms(1))
            .unwrap();
        assert_eq!(f.phase, Phase::Release);
        assert_eq!(f.tension, [80.0; 6]);
        assert_eq!(c.watchdog_deadline(), None);
        assert_eq!(c.receipt().limited, c.receipt().applied - 1);
        let mut steps = Vec::new();
        let mut at = t + ms(1);
        while c.lagging() {
            at += ms(2);
            steps.push(c.catch_up(at).unwrap());
        }
        assert_eq!(steps.len(), 40);
        assert!(
            steps[..39]
                .iter()
                .all(|s| s.phase == Phase::Release && s.server_seq == 400)
        );
        assert!(
            steps
                .windows(2)
                .all(|w| (w[0].tension[0] - w[1].tension[0] - 2.0).abs() < 1e-9)
        );
        let last = steps.last().unwrap();
        assert_eq!(
            (last.phase, last.tension, last.limited),
            (Phase::Safe, [0.0; 6], false)
        );
        assert_eq!(c.state(), LinkState::Idle);
        assert_eq!(c.catch_up(at + ms(2)), None);
    }

    #[test]
    fn estop_and_link_loss_go_to_safe_at_once() {
        let (mut c, t0) = core();
        let mut t = t0;
        for seq in 1..100 {
            t += ms(1);
            c.on_frame(&frame(seq, [100.0; 6], Phase::Ramp), t).unwrap();
        }
        // A full 20 N bucket, then 1 N per ms: at v_max long before frame 99.
        assert_eq!(c.setpoint(), &[100.0; 6]);
        let f = c.on_estop(t);
        assert_eq!(
            (f.tension, f.phase, f.source),
            ([0.0; 6], Phase::Safe, FrameSource::Estop)
        );
        assert_eq!(c.watchdog_deadline(), None);
        assert_eq!(
            c.on_frame(&frame(100, [1.0; 6], Phase::Ramp), t),
            Err(DropReason::Latched)
        );
        let f = c.on_link_lost(t);
        assert_eq!((f.tension, f.source), ([0.0; 6], FrameSource::LinkLost));
        assert_eq!(
            c.state(),
            LinkState::Estop,
            "the latch survives reconnection"
        );
    }
}
