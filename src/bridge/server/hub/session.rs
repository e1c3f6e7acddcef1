//! One rig's session, free of I/O: [`SessionCore`] turns the events of a
//! connection (hub commands, execution ticks, client messages, heartbeat
//! ticks, shutdown) into the [`Replies`] the WebSocket loop sends, streams
//! the running execution's frames, journals them in batches, and aborts the
//! execution when the client falls silent, trips its watchdog or vanishes.

use std::sync::{Arc, Mutex};
use std::time::Duration;

use musculoplan_api::bridge::{
    ClientMessage, EstopNotice, ExecutionNotice, ExecutionState, Frame, LinkState, ServerHeartbeat,
    ServerMessage,
};
use tokio::time::Instant;

use super::execution::ExecShared;
use super::registry::{Hub, RigInfo};
use super::runs::Live;
use super::{lock, unix_now};
use crate::bridge::server::journal::{self, FRAME_BATCH};
use crate::bridge::shared::profile::Profile;
use crate::bridge::shared::timing::IntervalStats;
use crate::bridge::shared::timing::REANCHOR;

/// How late a tick may be served and still send its own frame. After a
/// stall of the server the execution clock catches up (the WebSocket loop's
/// interval bursts): every tick the stall delayed is served at once, in
/// order, with the set-point of its own instant, and the bridge's jitter
/// buffer puts the frames back in their slots by their `t`, so a short
/// stall costs the sink nothing. A tick later than this is skipped (counted
/// in `timing.skipped`): the buffer would re-anchor on a frame that late
/// anyway ([`REANCHOR`]), and an old set-point is no use to the rig.
pub const CATCH_UP: Duration = REANCHOR;

/// Commands to a rig's session.
#[derive(Debug)]
pub enum Command {
    /// Start streaming an execution.
    Start(Box<Profile>, Arc<ExecShared>),
    /// Release an execution smoothly (asked by the credential `by`).
    Stop {
        /// The execution.
        id: u64,
        /// Who asked.
        by: Arc<str>,
    },
    /// The credential that opened the session was revoked: abort the
    /// execution and close.
    Revoke {
        /// The credential's id.
        credential: Arc<str>,
    },
    /// Drop to safe at once (pressed by the credential `by`).
    Estop {
        /// Why.
        reason: String,
        /// Who pressed it.
        by: Arc<str>,
    },
}

#[derive(Debug)]
struct Running {
    shared: Arc<ExecShared>,
    id: u64,
    profile: Profile,
    start: Option<Instant>,
    first_seq: u64,
    last_k: Option<u64>,
    skipped: u64,
    sends: IntervalStats,
    batch: Vec<u8>,
    batch_first: u64,
    batch_count: usize,
    stopping: bool,
}

/// What a session sends in reply to one event (at most a frame and a notice).
#[derive(Debug, Default, PartialEq)]
pub struct Replies {
    /// Messages to send, in order.
    pub messages: Vec<ServerMessage>,
    /// Close the connection with this reason after sending.
    pub close: Option<String>,
}

impl Replies {
    fn one(m: ServerMessage) -> Replies {
        Replies {
            messages: vec![m],
            close: None,
        }
    }
}

/// One rig's session logic, free of I/O.
#[derive(Debug)]
pub struct SessionCore {
    hub: Hub,
    rig: String,
    session: u64,
    info: Arc<Mutex<RigInfo>>,
    /// The credential that opened the session: the journal's author of
    /// what the rig's side causes (a watchdog trip, silence, a disconnect).
    by: Arc<str>,
    seq: u64,
    current: Option<Running>,
    started: Instant,
    last_heard: Instant,
    closed: bool,
}

impl SessionCore {
    /// The session of a rig whose hello was just accepted.
    pub(super) fn new(
        hub: Hub,
        rig: String,
        session: u64,
        info: Arc<Mutex<RigInfo>>,
        by: Arc<str>,
    ) -> Self {
        SessionCore {
            hub,
            rig,
            session,
            info,
            by,
            seq: 0,
            current: None,
            started: Instant::now(),
            last_heard: Instant::now(),
            closed: false,
        }
    }

    /// Rig id.
    pub fn rig(&self) -> &str {
        &self.rig
    }

    /// The tick period of the running execution, if any.
    pub fn tick_period(&self) -> Option<Duration> {
        self.current
            .as_ref()
            .map(|r| Duration::from_secs_f64(1.0 / r.profile.rate_hz()))
    }

    /// Whether an execution runs.
    pub fn running(&self) -> Option<u64> {
        self.current.as_ref().map(|r| r.id)
    }

    pub(super) fn notice(id: u64, state: ExecutionState, reason: Option<String>) -> ServerMessage {
        ServerMessage::Execution(ExecutionNotice { id, state, reason })
    }

    /// Ends the running execution; an abort is journalled as an event
    /// caused by the credential `by` (`None`: by the server itself).
    /// `setpoint` is the final frame's tension when the end streamed one.
    fn finish(
        &mut self,
        state: ExecutionState,
        reason: Option<String>,
        by: Option<&str>,
        setpoint: Option<[f64; 6]>,
    ) -> Option<ServerMessage> {
        let mut run = self.current.take()?;
        let journal = self.hub.journal();
        if run.batch_count > 0 {
            journal.frames(
                run.id,
                run.batch_first,
                run.batch_count,
                std::mem::take(&mut run.batch),
            );
        }
        // The rig is freed before the end is published: whoever sees the
        // terminal state (a calibration run going on to its next pose, a
        // script polling the status) may start the next execution at once.
        {
            let mut i = lock(&self.info);
            if let Some(sp) = setpoint {
                i.setpoint = sp;
            }
            i.busy = false;
            i.execution = None;
        }
        // The end is queued to the journal under the status lock: whoever
        // sees the terminal state and then flushes the journal finds the
        // abort event and the final row in it.
        let status = run.shared.update(|s| {
            s.state = state;
            s.reason = reason.clone();
            s.ended = Some(unix_now());
            s.command_duration = run.profile.command_duration();
            s.hold = run.profile.hold();
            s.release = run.profile.release();
            s.timing = run.sends.summary(run.skipped);
            if state == ExecutionState::Aborted {
                journal.event(
                    run.id,
                    unix_now(),
                    "abort",
                    reason.clone().unwrap_or_default(),
                    by,
                );
            }
            journal.update(&*s);
            s.clone()
        });
        tracing::info!(rig = %self.rig, id = run.id, state = state.as_str(), ?reason, frames = status.frames_sent, "execution ended");
        Some(Self::notice(run.id, state, reason))
    }

    /// A command from the hub.
    pub fn on_command(&mut self, cmd: Command, now: Instant) -> Replies {
        match cmd {
            Command::Start(profile, shared) => {
                let id = shared.status().id;
                if self.hub.estopped() || self.current.is_some() {
                    let reason = if self.hub.estopped() {
                        "e-stop latched"
                    } else {
                        "rig busy"
                    };
                    shared.update(|s| {
                        s.state = ExecutionState::Aborted;
                        s.reason = Some(reason.into());
                        s.ended = Some(unix_now());
                        self.hub.journal().update(&*s);
                    });
                    if self.current.is_none() {
                        let mut i = lock(&self.info);
                        i.busy = false;
                        i.execution = None;
                    }
                    return Replies::default();
                }
                shared.update(|s| {
                    s.state = ExecutionState::Running;
                    self.hub.journal().update(&*s);
                });
                self.current = Some(Running {
                    shared,
                    id,
                    profile: *profile,
                    start: None,
                    first_seq: self.seq + 1,
                    last_k: None,
                    skipped: 0,
                    sends: IntervalStats::default(),
                    batch: Vec::with_capacity(FRAME_BATCH * journal::FRAME_RECORD),
                    batch_first: self.seq + 1,
                    batch_count: 0,
                    stopping: false,
                });
                let _ = now;
                Replies::one(Self::notice(id, ExecutionState::Running, None))
            }
            Command::Stop { id, by } => {
                if let Some(run) = self.current.as_mut().filter(|r| r.id == id) {
                    let release = run.profile.release();
                    run.stopping = true;
                    if run.profile.stop(release) {
                        self.hub.journal().event(
                            id,
                            unix_now(),
                            "stop",
                            format!("release over {:.3} s", run.profile.release()),
                            Some(&by),
                        );
                    }
                }
                Replies::default()
            }
            Command::Revoke { credential } => {
                let reason = format!("credential {:?} revoked", &*credential);
                let mut r = Replies::default();
                if let Some(n) =
                    self.finish(ExecutionState::Aborted, Some(reason.clone()), None, None)
                {
                    r.messages.push(n);
                }
                r.close = Some(reason);
                r
            }
            Command::Estop { reason, by } => {
                let mut r = Replies::one(ServerMessage::Estop(EstopNotice {
                    reason: reason.clone(),
                }));
                {
                    let mut i = lock(&self.info);
                    i.setpoint = *i.limits.safe();
                }
                if let Some(n) = self.finish(
                    ExecutionState::Aborted,
                    Some(format!("e-stop: {reason}")),
                    Some(&by),
                    None,
                ) {
                    r.messages.push(n);
                }
                r
            }
        }
    }

    /// A tick of the execution's clock, scheduled at `deadline` (actual
    /// time `now`): the frame of that tick, and the end notice after the
    /// final frame; nothing for a tick more than [`CATCH_UP`] late.
    pub fn on_tick(&mut self, deadline: Instant, now: Instant) -> Replies {
        let Some(run) = self.current.as_mut() else {
            return Replies::default();
        };
        let start = *run.start.get_or_insert(deadline);
        if now.saturating_duration_since(deadline) > CATCH_UP {
            // Counted as skipped by the next tick served.
            return Replies::default();
        }
        let rate = run.profile.rate_hz();
        let k = (deadline.saturating_duration_since(start).as_secs_f64() * rate).round() as u64;
        if let Some(last) = run.last_k {
            // Ticks past the final one hold no set-point: not skipped.
            run.skipped += k.min(run.profile.final_tick()).saturating_sub(last + 1);
        }
        let Some(sp) = run.profile.next(k) else {
            return Replies::default();
        };
        run.last_k = Some(sp.k);
        self.seq += 1;
        let frame = Frame {
            seq: self.seq,
            t: sp.t,
            tension: sp.tension,
            phase: sp.phase,
        };
        run.sends
            .record(now.saturating_duration_since(self.started).as_secs_f64());
        journal::encode_frame(&mut run.batch, &frame);
        run.batch_count += 1;
        if run.batch_count >= FRAME_BATCH {
            self.hub.journal().frames(
                run.id,
                run.batch_first,
                run.batch_count,
                std::mem::replace(
                    &mut run.batch,
                    Vec::with_capacity(FRAME_BATCH * journal::FRAME_RECORD),
                ),
            );
            run.batch_first = self.seq + 1;
            run.batch_count = 0;
        }
        let first = run.first_seq;
        let started = run.shared.update(|s| {
            let first_frame = s.started.is_none();
            if first_frame {
                s.started = Some(unix_now());
                s.first_seq = Some(first);
            }
            s.frames_sent += 1;
            s.last_seq = Some(frame.seq);
            s.phase = Some(frame.phase);
            s.last_setpoint = Some(frame.tension);
            first_frame.then(|| s.clone())
        });
        if let Some(s) = started {
            self.hub.journal().update(&s);
        }
        let tension = frame.tension;
        let mut r = Replies::one(ServerMessage::Frame(frame));
        if run.profile.is_finished() {
            let state = if run.stopping {
                ExecutionState::Stopped
            } else {
                ExecutionState::Completed
            };
            let reason = run.stopping.then(|| "stopped on request".to_string());
            if let Some(n) = self.finish(state, reason, None, Some(tension)) {
                r.messages.push(n);
            }
        } else {
            lock(&self.info).setpoint = tension;
        }
        r
    }

    /// A text message from the client.
    pub fn on_client_text(&mut self, text: &str, now: Instant) -> Replies {
        self.last_heard = now;
        match serde_json::from_str::<ClientMessage>(text) {
            Ok(ClientMessage::Heartbeat(hb)) => {
                {
                    let mut i = lock(&self.info);
                    i.state = hb.state;
                    i.telemetry = hb.telemetry;
                    if self.current.is_none() && i.limits.check("setpoint", &hb.setpoint).is_ok() {
                        i.setpoint = hb.setpoint;
                    }
                }
                // A client that tripped its watchdog (or saw an e-stop)
                // during this execution will not follow it any more.
                let tripped = matches!(hb.state, LinkState::Watchdog | LinkState::Estop)
                    && self
                        .current
                        .as_ref()
                        .is_some_and(|r| hb.last_seq.is_some_and(|s| s >= r.first_seq));
                if tripped {
                    let why = format!("the client reported {:?}", hb.state).to_lowercase();
                    let mut r = Replies::default();
                    let by = self.by.clone();
                    if let Some(n) =
                        self.finish(ExecutionState::Aborted, Some(why), Some(&by), None)
                    {
                        r.messages.push(n);
                    }
                    return r;
                }
                Replies::default()
            }
            Ok(ClientMessage::Hello(_)) => Replies::default(),
            Err(e) => {
                tracing::warn!(rig = %self.rig, "unreadable client message: {e}");
                Replies::default()
            }
        }
    }

    /// Any other sign of life from the client (ping, pong, binary).
    pub fn on_client_activity(&mut self, now: Instant) {
        self.last_heard = now;
    }

    /// The heartbeat tick: the server's heartbeat, or — if the client has
    /// been silent for the timeout — the abort and a close.
    pub fn on_heartbeat_due(&mut self, now: Instant) -> Replies {
        let timeout = self.hub.config().timeout;
        if now.saturating_duration_since(self.last_heard) > timeout {
            let reason = format!("client silent for more than {} ms", timeout.as_millis());
            let mut r = Replies::default();
            let by = self.by.clone();
            if let Some(n) = self.finish(
                ExecutionState::Aborted,
                Some(reason.clone()),
                Some(&by),
                None,
            ) {
                r.messages.push(n);
            }
            r.close = Some(reason);
            return r;
        }
        Replies::one(ServerMessage::Heartbeat(ServerHeartbeat {
            time: now.saturating_duration_since(self.started).as_secs_f64(),
            last_seq: self.seq,
        }))
    }

    /// Server shutdown: abort and close.
    pub fn on_shutdown(&mut self) -> Replies {
        let mut r = Replies::default();
        if let Some(n) = self.finish(
            ExecutionState::Aborted,
            Some("server shutting down".into()),
            None,
            None,
        ) {
            r.messages.push(n);
        }
        r.close = Some("server shutting down".into());
        r
    }

    /// The connection is gone (or is being closed): abort the execution and
    /// free the rig's slot. Idempotent.
    pub fn on_disconnect(&mut self, reason: &str) {
        let by = self.by.clone();
        self.finish(
            ExecutionState::Aborted,
            Some(format!("client disconnected: {reason}")),
            Some(&by),
            None,
        );
        if !self.closed {
            self.closed = true;
            self.hub.release(&self.rig, self.session);
        }
    }
}

impl Drop for SessionCore {
    fn drop(&mut self) {
        self.on_disconnect("session ended");
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bridge::server::hub::SLEW_HEADROOM;
    use crate::bridge::server::hub::testing::{
        by, command, connected, hello, hub, request, stream,
    };
    use crate::bridge::shared::profile::{ProfileSpec, Target};
    use crate::bridge::shared::safety::Limits;
    use musculoplan_api::bridge::Phase;

    #[tokio::test]
    async fn an_execution_streams_every_frame_in_order_and_is_journalled() {
        let h = hub().await;
        let (mut core, mut rx) = connected(&h, "r").await;
        let target = [10.0, 150.0, 0.0, 5.0, 60.0, 200.0];
        let st = h
            .executions()
            .start(&request("r"), target, "{\"x\":1}".into(), &by(&h))
            .await
            .unwrap();
        assert_eq!(st.state, ExecutionState::Pending);
        let t0 = Instant::now();
        let cmd = rx.try_recv().unwrap();
        let r = core.on_command(cmd, t0);
        assert_eq!(
            r.messages,
            vec![SessionCore::notice(st.id, ExecutionState::Running, None)]
        );
        let expected = {
            let limits = Limits::new(hello().limits)
                .unwrap()
                .narrow(None, None, Some(2000.0 * SLEW_HEADROOM))
                .unwrap();
            Profile::new(
                limits,
                &ProfileSpec {
                    start: [0.0; 6],
                    target: Target::Constant(target),
                    ramp: 0.2,
                    hold: 0.3,
                    release: 0.1,
                    rate_hz: 100.0,
                },
            )
            .unwrap()
        };
        let (frames, end) = stream(&mut core, t0, 0);
        assert_eq!(end.unwrap().state, ExecutionState::Completed);
        assert_eq!(frames.len() as u64, expected.frame_count());
        assert!(frames.iter().zip(1..).all(|(f, seq)| f.seq == seq));
        assert_eq!(frames.last().unwrap().phase, Phase::Safe);
        assert!(
            frames
                .iter()
                .any(|f| f.phase == Phase::Hold && f.tension == target)
        );
        let s = h.executions().get(st.id).await.unwrap();
        assert_eq!(
            (s.state, s.frames_sent, s.first_seq, s.last_seq),
            (
                ExecutionState::Completed,
                frames.len() as u64,
                Some(1),
                Some(frames.len() as u64)
            )
        );
        let timing = s.timing.unwrap();
        assert_eq!(timing.skipped, 0);
        assert!((timing.mean_ms - 10.0).abs() < 1e-6 && timing.std_ms < 1e-6);
        h.journal().flush().await.unwrap();
        assert_eq!(h.journal().frames_of(st.id).await.unwrap(), frames);
        assert_eq!(
            h.journal()
                .get::<musculoplan_api::bridge::ExecutionStatus>(st.id)
                .await
                .unwrap()
                .unwrap(),
            s
        );
        assert_eq!(
            h.executions().list(Some("r".into()), 10).await.unwrap()[0].id,
            st.id
        );
        // The rig is free again, back at its safe set-point.
        let st2 = h
            .executions()
            .start(&request("r"), target, "{}".into(), &by(&h))
            .await
            .unwrap();
        assert_eq!(st2.start_setpoint, Some([0.0; 6]));
    }

    #[tokio::test]
    async fn a_tracking_command_streams_resampled_and_is_journalled() {
        let h = hub().await;
        let (mut core, mut rx) = connected(&h, "r").await;
        let c = command();
        let st = h
            .executions()
            .start(&request("r"), c.clone(), "{}".into(), &by(&h))
            .await
            .unwrap();
        let t0 = Instant::now();
        core.on_command(rx.try_recv().unwrap(), t0);
        let (frames, end) = stream(&mut core, t0, 0);
        assert_eq!(end.unwrap().state, ExecutionState::Completed);
        // After the ramp (whole ticks at 100 Hz), frame k is the command at
        // (k − k0) / 100 Hz: the instants, the values between them, then the
        // terminal tension for the hold.
        let rate = 100.0;
        let k0 = (st.ramp * rate).round() as u64;
        assert_eq!(k0 as f64 / rate, st.ramp);
        let held: Vec<_> = frames.iter().filter(|f| f.phase == Phase::Hold).collect();
        assert_eq!(((held[0].t * rate).round() as u64), k0);
        for f in &held {
            let k = (f.t * rate).round() as u64;
            let want: [f64; 6] = c.at((k - k0) as f64 / rate).into();
            assert_eq!(f.tension, want, "t = {}", f.t);
        }
        // 0.2 s of command and 0.3 s of hold, then the release.
        assert!(held.len() >= 50, "{}", held.len());
        assert_eq!(held[10].tension, <[f64; 6]>::from(c.tension[1]));
        assert_eq!(frames.last().unwrap().phase, Phase::Safe);
        h.journal().flush().await.unwrap();
        assert_eq!(h.journal().frames_of(st.id).await.unwrap(), frames);
        let s = h.executions().get(st.id).await.unwrap();
        assert_eq!((s.command_duration, s.hold), (Some(0.2), 0.3));
    }

    /// A session on rig "r" running a 10 s hold of 100 N, its start taken.
    async fn holding_100_n(
        h: &Hub,
    ) -> (
        SessionCore,
        tokio::sync::mpsc::UnboundedReceiver<Command>,
        musculoplan_api::bridge::ExecutionStatus,
        Instant,
    ) {
        let (mut core, mut rx) = connected(h, "r").await;
        let mut req = request("r");
        req.hold = 10.0;
        let st = h
            .executions()
            .start(&req, [100.0; 6], "{}".into(), &by(h))
            .await
            .unwrap();
        let t0 = Instant::now();
        core.on_command(rx.try_recv().unwrap(), t0);
        (core, rx, st, t0)
    }

    #[tokio::test]
    async fn a_stall_is_caught_up_with_each_ticks_own_frame_up_to_the_bound() {
        let h = hub().await;
        let (mut core, mut rx, st, t0) = holding_100_n(&h).await;
        let period = core.tick_period().unwrap(); // 10 ms: CATCH_UP is 2 periods
        let mut sent = Vec::new();
        let mut tick = |n: u32, at: Instant| {
            for m in core.on_tick(t0 + period * n, at).messages {
                if let ServerMessage::Frame(f) = m {
                    sent.push((n, f.t));
                }
            }
        };
        for n in 0..10 {
            tick(n, t0 + period * n);
        }
        // A 35 ms stall: ticks 10..=13 are served together at 13.5 periods,
        // as the bursting interval hands them out. 10 and 11 are more than
        // CATCH_UP late; 12 and 13 still carry their own set-points.
        let late = t0 + period * 13 + period / 2;
        for n in 10..=13 {
            tick(n, late);
        }
        tick(14, t0 + period * 14);
        let ticks: Vec<u32> = sent.iter().map(|&(n, _)| n).collect();
        assert_eq!(ticks, [0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 12, 13, 14]);
        // Each frame's `t` is its own tick's time, not the time it was sent.
        assert!(
            sent.iter()
                .all(|&(n, t)| (t - n as f64 * 0.01).abs() < 1e-9)
        );
        h.executions().stop(st.id, &by(&h)).await.unwrap();
        core.on_command(rx.try_recv().unwrap(), t0);
        let (_, end) = stream(&mut core, t0, 15);
        assert_eq!(end.unwrap().state, ExecutionState::Stopped);
        let s = h.executions().get(st.id).await.unwrap();
        assert_eq!(s.timing.unwrap().skipped, 2);
    }

    #[tokio::test]
    async fn the_end_of_an_execution_is_published_only_once_the_rig_is_free() {
        let h = hub().await;
        let (mut core, mut rx, st, t0) = holding_100_n(&h).await;
        h.executions().stop(st.id, &by(&h)).await.unwrap();
        core.on_command(rx.try_recv().unwrap(), t0);
        // The tick of the final frame, from a copy of the released profile.
        let mut copy = core.current.as_ref().unwrap().profile.clone();
        let last = (0..).find(|&k| copy.next(k).is_some() && copy.is_finished());
        let last = u32::try_from(last.unwrap()).unwrap();
        let period = core.tick_period().unwrap();
        for n in 0..last {
            core.on_tick(t0 + period * n, t0 + period * n);
        }
        let shared = core.current.as_ref().unwrap().shared.clone();
        let info = core.info.clone();
        // The final tick runs on another thread while the rig's lock is
        // held here: the end must not be published before the lock is had.
        let held = lock(&info);
        let streaming = std::thread::spawn(move || {
            let at = t0 + period * last;
            core.on_tick(at, at).messages
        });
        let mut seen = Vec::new();
        for _ in 0..100 {
            seen.push(shared.status().state);
            std::thread::sleep(std::time::Duration::from_millis(1));
        }
        assert!(held.busy);
        drop(held);
        assert!(
            seen.iter().all(|s| !s.is_terminal()),
            "published as ended while the rig was still held: {seen:?}"
        );
        let messages = streaming.join().unwrap();
        assert!(matches!(
            messages.last(),
            Some(ServerMessage::Execution(e)) if e.state == ExecutionState::Stopped
        ));
        let i = lock(&info);
        assert!(!i.busy && i.execution.is_none());
        assert_eq!(i.setpoint, [0.0; 6], "the final, safe frame's set-point");
        assert_eq!(shared.status().state, ExecutionState::Stopped);
    }

    #[tokio::test]
    async fn stop_releases_smoothly_and_ends_stopped() {
        let h = hub().await;
        let (mut core, mut rx, st, t0) = holding_100_n(&h).await;
        let period = core.tick_period().unwrap();
        for n in 0..50 {
            core.on_tick(t0 + period * n, t0 + period * n);
        }
        h.executions().stop(st.id, &by(&h)).await.unwrap();
        assert!(
            core.on_command(rx.try_recv().unwrap(), t0)
                .messages
                .is_empty()
        );
        let (frames, end) = stream(&mut core, t0, 50);
        let end = end.unwrap();
        assert_eq!(end.state, ExecutionState::Stopped);
        assert!(
            frames[..frames.len() - 1]
                .iter()
                .all(|f| f.phase == Phase::Release)
        );
        assert_eq!(frames.last().unwrap().tension, [0.0; 6]);
        // Slew: 2000 N/s at 100 Hz ⇒ ≤ 20 N per frame.
        assert!(
            frames
                .windows(2)
                .all(|w| (0..6).all(|j| (w[1].tension[j] - w[0].tension[j]).abs() <= 20.0 + 1e-9))
        );
        assert_eq!(
            h.executions().get(st.id).await.unwrap().state,
            ExecutionState::Stopped
        );
    }

    #[tokio::test]
    async fn silence_disconnection_and_a_client_watchdog_abort() {
        let h = hub().await;
        // Silence.
        let (mut core, mut rx) = connected(&h, "r").await;
        let st = h
            .executions()
            .start(&request("r"), [50.0; 6], "{}".into(), &by(&h))
            .await
            .unwrap();
        let t0 = Instant::now();
        core.on_command(rx.try_recv().unwrap(), t0);
        core.on_tick(t0, t0);
        core.on_client_text(
            r#"{"type":"heartbeat","last_seq":1,"setpoint":[0,0,0,0,0,0],"state":"streaming"}"#,
            t0,
        );
        assert!(matches!(
            core.on_heartbeat_due(t0 + Duration::from_millis(400))
                .messages[0],
            ServerMessage::Heartbeat(_)
        ));
        let r = core.on_heartbeat_due(t0 + Duration::from_millis(501));
        assert!(r.close.unwrap().contains("silent"));
        let s = h.executions().get(st.id).await.unwrap();
        assert_eq!(s.state, ExecutionState::Aborted);
        assert!(s.reason.unwrap().contains("silent"));
        // Disconnection.
        let st = h
            .executions()
            .start(&request("r"), [50.0; 6], "{}".into(), &by(&h))
            .await
            .unwrap();
        core.on_command(rx.try_recv().unwrap(), t0);
        core.on_tick(t0, t0);
        core.on_disconnect("reset by peer");
        let s = h.executions().get(st.id).await.unwrap();
        assert_eq!(s.state, ExecutionState::Aborted);
        assert!(s.reason.unwrap().contains("disconnected"));
        assert!(h.status().rigs.is_empty());
        // A client that tripped its watchdog during this execution.
        let (mut core, mut rx) = connected(&h, "r").await;
        let st = h
            .executions()
            .start(&request("r"), [50.0; 6], "{}".into(), &by(&h))
            .await
            .unwrap();
        core.on_command(rx.try_recv().unwrap(), t0);
        let f = core.on_tick(t0, t0);
        let ServerMessage::Frame(first) = &f.messages[0] else {
            panic!()
        };
        // A stale report from before this execution does not abort it.
        let stale = format!(
            r#"{{"type":"heartbeat","last_seq":{},"setpoint":[0,0,0,0,0,0],"state":"watchdog"}}"#,
            first.seq - 1
        );
        assert!(core.on_client_text(&stale, t0).messages.is_empty());
        assert_eq!(core.running(), Some(st.id));
        let hb = format!(
            r#"{{"type":"heartbeat","last_seq":{},"setpoint":[0,0,0,0,0,0],"state":"watchdog"}}"#,
            first.seq
        );
        let r = core.on_client_text(&hb, t0);
        assert!(
            matches!(&r.messages[0], ServerMessage::Execution(n) if n.state == ExecutionState::Aborted)
        );
        assert!(
            h.executions()
                .get(st.id)
                .await
                .unwrap()
                .reason
                .unwrap()
                .contains("watchdog")
        );
    }
}
