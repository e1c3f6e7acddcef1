//! [`JitterBuffer`]: the controller PC's re-timing of set-points on its own
//! clock, free of I/O (time is passed in).
//!
//! Frames leave the server paced by its timer and cross the network, so
//! they arrive with the jitter of both. The buffer holds a few of them and
//! releases each at a *due* instant derived from its execution time `t`:
//! `due = anchor + (t − t_anchor) + offset`. At the anchor `offset` is the
//! buffer's delay `D = depth · period` (the period is learnt from the `t`
//! steps), so a frame may arrive up to `D` late and still be released on
//! time; the sink sees the stream's own spacing instead of its arrivals.
//!
//! - **Anchoring.** The first frame of a stream is held until the second
//!   tells the period; the buffer then anchors on the newest frame. A safe
//!   frame (nothing follows it) or a frame held for [`MAX_HOLD`] anchors at
//!   once, so the buffer never adds more than that.
//! - **Late frames** (due before they arrive: an underrun) are released at
//!   once and counted; the anchor stays, so the frames after them are on
//!   time again.
//! - **Clock drift.** The server's `t` and the local clock drift apart by
//!   the two oscillators' error (tens of ppm). The buffer follows a
//!   smoothed arrival margin (due − arrival, ideally `D`) and moves
//!   `offset` towards keeping it at `D`, by at most [`MAX_DRIFT`] of stream
//!   time per frame: a 100 ppm drift is tracked, and one frame's interval
//!   changes by at most 1 µs at 1 kHz. A frame more than [`REANCHOR`] off
//!   its due time (a stall, a jump in `t`) re-anchors the stream.
//! - **Order and bounds.** Due instants never decrease; frames whose `t`
//!   does not advance (the bridge's catch-up repeats) go out right after
//!   their predecessor; at [`QUEUE_FRAMES`] frames the oldest is dropped.
//! - **Bypass.** A frame the bridge generated itself (watchdog, e-stop,
//!   link loss, shutdown) discards everything held and is due at once; the
//!   stream re-anchors afterwards. Depth 0 releases every frame on arrival.

use std::collections::VecDeque;
use std::time::{Duration, Instant};

use musculoplan_api::bridge::{FrameSource, Phase, SinkFrame};

use crate::bridge::shared::timing::REANCHOR;

/// Default depth of `musculoplan bridge --jitter-frames`: 8 ms at 1 kHz,
/// 16 ms at 500 Hz, more than the server's stalls measured on a shared
/// 2-core machine (docs/bridge.md "Timing at the sink"), which the server
/// catches up frame by frame.
pub const DEFAULT_JITTER_FRAMES: usize = 8;
/// Largest accepted depth (16 ms of delay at 1 kHz).
pub const MAX_JITTER_FRAMES: usize = 16;
/// Set-points held before the oldest is dropped (32 ms at 1 kHz).
pub const QUEUE_FRAMES: usize = 32;
/// Longest a frame is held before the stream is anchored.
pub const MAX_HOLD: Duration = Duration::from_millis(20);
/// Fastest drift correction, as a fraction of stream time (1000 ppm).
pub const MAX_DRIFT: f64 = 1e-3;
/// Weight of one frame in the smoothed arrival margin (≈ 64 frames).
const MARGIN_WEIGHT: f64 = 1.0 / 64.0;

/// What the buffer did, beyond releasing frames.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct JitterStats {
    /// Frames that arrived after their due time (released at once).
    pub late: u64,
    /// Frames dropped: the oldest of a full buffer, or discarded by a
    /// frame the bridge generated itself.
    pub dropped: u64,
    /// Times the stream was re-anchored after being more than
    /// [`REANCHOR`] off.
    pub reanchored: u64,
}

/// The mapping from a stream's `t` to local due instants.
#[derive(Debug, Clone, Copy)]
struct Anchor {
    at: Instant,
    t: f64,
    /// Seconds added to `t − t_anchor`: the delay, corrected for drift.
    offset: f64,
    /// Smoothed `due − arrival` of advancing frames \[s\].
    margin: f64,
}

impl Anchor {
    fn new(at: Instant, t: f64, delay: f64) -> Anchor {
        Anchor {
            at,
            t,
            offset: delay,
            margin: delay,
        }
    }

    /// Due time of `t`, in seconds after the anchor instant.
    fn due_secs(&self, t: f64) -> f64 {
        t - self.t + self.offset
    }

    fn instant(&self, secs: f64) -> Instant {
        if secs >= 0.0 {
            self.at + Duration::from_secs_f64(secs)
        } else {
            self.at
                .checked_sub(Duration::from_secs_f64(-secs))
                .unwrap_or(self.at)
        }
    }
}

#[derive(Debug, Clone, Copy)]
struct Slot {
    frame: SinkFrame,
    /// `None` while the stream is not anchored yet.
    due: Option<Instant>,
}

/// The re-timing buffer; see the module docs.
#[derive(Debug, Clone)]
pub struct JitterBuffer {
    depth: usize,
    slots: VecDeque<Slot>,
    anchor: Option<Anchor>,
    /// Arrival of the oldest frame held unanchored.
    held_since: Option<Instant>,
    /// The last stream frame's `t`.
    last_t: Option<f64>,
    /// The last `t` step of the stream \[s\].
    period: Option<f64>,
    /// The latest due instant handed out (due instants never decrease).
    last_due: Option<Instant>,
    stats: JitterStats,
}

impl JitterBuffer {
    /// A buffer `depth` frames deep (0: release on arrival), capped at
    /// [`MAX_JITTER_FRAMES`].
    pub fn new(depth: usize) -> JitterBuffer {
        JitterBuffer {
            depth: depth.min(MAX_JITTER_FRAMES),
            slots: VecDeque::new(),
            anchor: None,
            held_since: None,
            last_t: None,
            period: None,
            last_due: None,
            stats: JitterStats::default(),
        }
    }

    /// The depth in frames.
    pub fn depth(&self) -> usize {
        self.depth
    }

    /// Counters so far.
    pub fn stats(&self) -> JitterStats {
        self.stats
    }

    /// Frames held.
    pub fn len(&self) -> usize {
        self.slots.len()
    }

    /// Whether nothing is held.
    pub fn is_empty(&self) -> bool {
        self.slots.is_empty()
    }

    /// The buffer's delay `D` \[s\], once the period is known.
    fn delay(&self) -> f64 {
        self.period.map_or(0.0, |p| p * self.depth as f64)
    }

    /// Drops everything held and forgets the stream; returns how many
    /// frames were dropped.
    pub fn discard(&mut self) -> usize {
        let n = self.slots.len();
        self.slots.clear();
        self.anchor = None;
        self.held_since = None;
        self.last_t = None;
        self.period = None;
        self.last_due = None;
        self.stats.dropped += n as u64;
        n
    }

    /// Takes in a frame arriving at `now`.
    pub fn push(&mut self, frame: SinkFrame, now: Instant) {
        if frame.source != FrameSource::Server {
            self.discard();
            self.enqueue(frame, Some(now));
            return;
        }
        if self.depth == 0 {
            self.enqueue(frame, Some(now));
            return;
        }
        if self.last_t.is_some_and(|last| frame.t < last) {
            // `t` went back: a new stream, whose period is yet unknown.
            self.anchor = None;
            self.period = None;
            self.last_t = None;
        }
        let advancing = self.last_t.is_none_or(|last| frame.t > last);
        if advancing {
            if let Some(last) = self.last_t {
                self.period = Some(frame.t - last);
            }
            self.last_t = Some(frame.t);
        }
        let Some(mut anchor) = self.anchor else {
            self.enqueue(frame, None);
            self.held_since.get_or_insert(now);
            if self.period.is_some() || frame.phase == Phase::Safe {
                self.anchor_at(now);
            }
            return;
        };
        let delay = self.delay();
        let now_secs = now.saturating_duration_since(anchor.at).as_secs_f64();
        let mut due = anchor.due_secs(frame.t);
        if advancing {
            let margin = due - now_secs;
            let reach = REANCHOR.as_secs_f64();
            if margin < -reach || margin > delay + reach {
                self.stats.reanchored += 1;
                anchor = Anchor::new(now, frame.t, delay);
                due = delay;
            } else {
                if margin < 0.0 {
                    // A stall, not drift: it does not move the estimate.
                    self.stats.late += 1;
                } else {
                    anchor.margin += (margin - anchor.margin) * MARGIN_WEIGHT;
                    let step = MAX_DRIFT * self.period.unwrap_or(0.0);
                    anchor.offset += (delay - anchor.margin).clamp(-step, step);
                }
            }
            self.anchor = Some(anchor);
        }
        let due = anchor.instant(due).max(now);
        self.enqueue(frame, Some(due));
    }

    /// Anchors the stream on its newest frame at `now` and gives every
    /// held frame its due time.
    fn anchor_at(&mut self, now: Instant) {
        let Some(newest) = self.slots.back().map(|s| s.frame.t) else {
            return;
        };
        let anchor = Anchor::new(now, newest, self.delay());
        self.anchor = Some(anchor);
        self.held_since = None;
        for slot in self.slots.iter_mut().filter(|s| s.due.is_none()) {
            let due = anchor.instant(anchor.due_secs(slot.frame.t)).max(now);
            let due = self.last_due.map_or(due, |d| due.max(d));
            self.last_due = Some(due);
            slot.due = Some(due);
        }
    }

    fn enqueue(&mut self, frame: SinkFrame, due: Option<Instant>) {
        if self.slots.len() >= QUEUE_FRAMES {
            self.slots.pop_front();
            self.stats.dropped += 1;
            if self.slots.iter().all(|s| s.due.is_none()) {
                self.held_since = None;
            }
        }
        let due = due.map(|d| {
            let d = self.last_due.map_or(d, |last| d.max(last));
            self.last_due = Some(d);
            d
        });
        self.slots.push_back(Slot { frame, due });
    }

    /// When the next frame is due (or the held stream anchors); `None`
    /// when nothing is held.
    pub fn next_due(&self) -> Option<Instant> {
        let front = self.slots.front()?;
        front
            .due
            .or_else(|| self.held_since.map(|at| at + MAX_HOLD))
    }

    /// The next frame, if it is due at `now`.
    pub fn pop(&mut self, now: Instant) -> Option<SinkFrame> {
        if self.anchor.is_none() && self.held_since.is_some_and(|at| now >= at + MAX_HOLD) {
            self.anchor_at(now);
        }
        if self.slots.front()?.due? > now {
            return None;
        }
        self.slots.pop_front().map(|s| s.frame)
    }

    /// The next frame whatever its due time (closing: write what is held).
    pub fn pop_any(&mut self) -> Option<SinkFrame> {
        self.slots.pop_front().map(|s| s.frame)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const PERIOD: Duration = Duration::from_millis(1);

    fn frame(n: u64) -> SinkFrame {
        SinkFrame {
            seq: 0,
            server_seq: n,
            t: n as f64 * PERIOD.as_secs_f64(),
            tension: [n as f64; 6],
            phase: Phase::Hold,
            limited: false,
            source: FrameSource::Server,
        }
    }

    fn us(n: u64) -> Duration {
        Duration::from_micros(n)
    }

    /// A released frame: when it arrived and when it left.
    #[derive(Debug, Clone, Copy)]
    struct Out {
        arrived: Duration,
        left: Duration,
        frame: SinkFrame,
    }

    /// Drives the buffer on an exact clock as the runner does: pushes each
    /// arrival at its time and pops at every due instant in between.
    fn run(b: &mut JitterBuffer, t0: Instant, arrivals: &[(Duration, SinkFrame)]) -> Vec<Out> {
        let mut out = Vec::new();
        let mut arrived = std::collections::HashMap::new();
        let mut next = arrivals.iter().peekable();
        let mut at = Duration::ZERO;
        loop {
            while let Some((a, f)) = next.next_if(|(a, _)| *a <= at) {
                arrived.insert(f.server_seq, *a);
                b.push(*f, t0 + *a);
            }
            while let Some(frame) = b.pop(t0 + at) {
                let arrived = arrived[&frame.server_seq];
                out.push(Out {
                    arrived,
                    left: at,
                    frame,
                });
            }
            let due = b.next_due().map(|d| d.saturating_duration_since(t0));
            at = match (due, next.peek().map(|(a, _)| *a)) {
                (Some(d), Some(a)) => d.min(a),
                (Some(d), None) => d,
                (None, Some(a)) => a,
                (None, None) => return out,
            }
            .max(at);
        }
    }

    fn intervals(out: &[Out]) -> Vec<f64> {
        out.windows(2)
            .map(|w| (w[1].left - w[0].left).as_secs_f64())
            .collect()
    }

    /// Largest |interval − period| \[s\].
    fn worst(out: &[Out], period: f64) -> f64 {
        intervals(out)
            .iter()
            .map(|d| (d - period).abs())
            .fold(0.0, f64::max)
    }

    /// Arrivals of frames `from..=to` at 1 kHz, frame k at
    /// `(k + shift)·period·scale` plus a repeating jitter of up to 900 µs.
    fn stream(from: u64, to: u64, scale: f64) -> Vec<(Duration, SinkFrame)> {
        const JITTER: [u64; 8] = [0, 900, 100, 0, 600, 300, 0, 50];
        (from..=to)
            .map(|k| {
                let at = PERIOD.mul_f64(k as f64 * scale) + us(JITTER[k as usize % 8]);
                (at, frame(k))
            })
            .collect()
    }

    /// Drift correction moves one interval by at most this (plus rounding).
    const STEP: f64 = MAX_DRIFT * 1e-3 + 1e-8;

    #[test]
    fn jittery_arrivals_leave_in_order_at_the_stream_rate() {
        let t0 = Instant::now();
        let arrivals = stream(1, 500, 1.0);
        let out = run(&mut JitterBuffer::new(3), t0, &arrivals);
        assert_eq!(out.len(), 500);
        assert!(out.iter().zip(1..).all(|(o, n)| o.frame.server_seq == n));
        // Anchored when frame 2 arrives (2.1 ms): frame 2 is due 3 ms later,
        // frame 1 one period before it.
        assert_eq!(out[0].left, us(4100));
        assert_eq!(out[1].left, us(5100));
        assert!(worst(&out, 1e-3) <= STEP, "{}", worst(&out, 1e-3));
        assert!(out.iter().all(|o| o.left >= o.arrived));
        // Without the buffer the sink sees the arrivals' jitter.
        let raw = run(&mut JitterBuffer::new(0), t0, &arrivals);
        assert!(raw.iter().all(|o| o.left == o.arrived));
        assert!((worst(&raw, 1e-3) - 0.9e-3).abs() < 1e-9);
    }

    #[test]
    fn the_depth_sets_what_is_held_and_the_delay() {
        let t0 = Instant::now();
        for depth in [1usize, 3, 8] {
            let mut b = JitterBuffer::new(depth);
            let mut most = 0;
            for k in 1..=100u64 {
                b.push(frame(k), t0 + PERIOD * k as u32);
                most = most.max(b.len());
                while b.pop(t0 + PERIOD * k as u32).is_some() {}
            }
            // Anchored on frame 2 at 2 ms: frame k leaves at k + depth ms,
            // so depth + 1 frames are held when one arrives.
            assert_eq!(most, depth + 1, "depth {depth}");
            assert_eq!(b.len(), depth);
            assert_eq!(b.next_due(), Some(t0 + PERIOD * 101));
        }
        assert_eq!(JitterBuffer::new(99).depth(), MAX_JITTER_FRAMES);
        // Depth 0 holds nothing back.
        let mut b = JitterBuffer::new(0);
        b.push(frame(1), t0);
        assert_eq!(b.pop(t0).map(|f| f.server_seq), Some(1));
    }

    #[test]
    fn an_underrun_releases_the_late_frames_at_once_and_keeps_the_rate() {
        let t0 = Instant::now();
        // The link stalls: frames 21..=34 (in order behind one another)
        // all arrive at 35 ms; the rest on time.
        let mut arrivals: Vec<_> = (1..=80u64).map(|k| (PERIOD * k as u32, frame(k))).collect();
        for a in &mut arrivals[20..34] {
            a.0 = us(35_000);
        }
        let mut b = JitterBuffer::new(3);
        let out = run(&mut b, t0, &arrivals);
        assert_eq!(out.len(), 80);
        assert!(out.iter().zip(1..).all(|(o, n)| o.frame.server_seq == n));
        // Frame k is due at k + 3 ms: 21..=31 were due before 35 ms.
        assert_eq!(b.stats().late, 11);
        assert_eq!(b.stats().reanchored, 0);
        assert!(out[20..32].iter().all(|o| o.left == us(35_000)));
        // Then on schedule again, give or take the drift estimate's nudge.
        for o in &out[32..] {
            let due = PERIOD * (o.frame.server_seq as u32 + 3);
            assert!(o.left.abs_diff(due) <= us(50), "{o:?}");
        }
        assert!(worst(&out[32..], 1e-3) <= STEP);
    }

    #[test]
    fn a_late_frame_is_released_on_arrival_and_the_rest_stay_on_time() {
        let t0 = Instant::now();
        // Frame 20, due at 23 ms, arrives at 23.5 ms with 21..=23 behind it.
        let mut arrivals: Vec<_> = (1..=40u64).map(|k| (PERIOD * k as u32, frame(k))).collect();
        for a in &mut arrivals[19..23] {
            a.0 = us(23_500);
        }
        let mut b = JitterBuffer::new(3);
        let out = run(&mut b, t0, &arrivals);
        let left: Vec<_> = out.iter().map(|o| (o.frame.server_seq, o.left)).collect();
        assert_eq!(left[18], (19, us(22_000)));
        assert_eq!(left[19], (20, us(23_500)));
        assert_eq!(left[20], (21, us(24_000)));
        assert_eq!(b.stats().late, 1);
        for &(n, at) in &left[21..] {
            assert!(
                at.abs_diff(PERIOD * (n as u32 + 3)) <= us(50),
                "{n}: {at:?}"
            );
        }
    }

    #[test]
    fn a_safe_frame_of_the_bridge_discards_the_buffer_and_goes_at_once() {
        let t0 = Instant::now();
        let mut b = JitterBuffer::new(3);
        for k in 1..=3u64 {
            b.push(frame(k), t0 + PERIOD * k as u32);
        }
        let now = t0 + us(3500);
        assert_eq!(b.pop(now), None, "frame 1 is due at 4 ms");
        let watchdog = SinkFrame {
            source: FrameSource::Watchdog,
            phase: Phase::Safe,
            tension: [0.0; 6],
            ..frame(3)
        };
        b.push(watchdog, now);
        assert_eq!(b.len(), 1);
        assert_eq!(b.pop(now).map(|f| f.source), Some(FrameSource::Watchdog));
        assert_eq!(b.stats().dropped, 3);
        // The next stream anchors afresh: held until its second frame.
        b.push(frame(10), now + PERIOD);
        assert_eq!(b.pop(now + PERIOD * 2), None);
        assert_eq!(b.next_due(), Some(now + PERIOD + MAX_HOLD));
        b.push(frame(11), now + PERIOD * 2);
        assert_eq!(b.next_due(), Some(now + PERIOD * 4));
    }

    #[test]
    fn the_buffer_follows_a_drifting_server_clock() {
        let t0 = Instant::now();
        for ppm in [200.0, -200.0] {
            let scale = 1.0 + ppm * 1e-6;
            let arrivals = stream(1, 60_000, scale);
            let mut b = JitterBuffer::new(3);
            let out = run(&mut b, t0, &arrivals);
            assert_eq!(out.len(), 60_000);
            // 60 s at 200 ppm is 12 ms of drift, 12 frames: uncorrected the
            // buffer would underrun (or fill) long before the end.
            assert_eq!(b.stats(), JitterStats::default(), "{ppm} ppm");
            let tail = &out[50_000..];
            // Each interval is the stream's own within the correction's
            // step; on average the local clock's.
            assert!(worst(tail, 1e-3) <= STEP, "{ppm} ppm");
            let mean =
                (tail[tail.len() - 1].left - tail[0].left).as_secs_f64() / (tail.len() - 1) as f64;
            assert!((mean / 1e-3 - scale).abs() < 2e-6, "{ppm} ppm: {mean}");
            let delay = tail
                .iter()
                .map(|o| (o.left - o.arrived).as_secs_f64())
                .sum::<f64>()
                / tail.len() as f64;
            assert!((delay - 3e-3).abs() < 20e-6, "{ppm} ppm: delay {delay}");
        }
    }

    #[test]
    fn repeats_follow_their_frame_and_a_new_stream_reanchors() {
        let t0 = Instant::now();
        let mut b = JitterBuffer::new(2);
        b.push(frame(1), t0 + PERIOD);
        b.push(frame(2), t0 + PERIOD * 2);
        // A catch-up repeat of frame 2 (same t) leaves right after it.
        b.push(
            SinkFrame {
                server_seq: 3,
                ..frame(2)
            },
            t0 + PERIOD * 3,
        );
        let out: Vec<_> = std::iter::from_fn(|| b.pop(t0 + PERIOD * 4))
            .map(|f| f.server_seq)
            .collect();
        assert_eq!(out, [1, 2, 3]);
        // `t` back to 0: a new execution, held until its period is known.
        b.push(frame(0), t0 + PERIOD * 10);
        assert_eq!(b.pop(t0 + PERIOD * 10), None);
        b.push(frame(1), t0 + PERIOD * 11);
        assert_eq!(b.next_due(), Some(t0 + PERIOD * 12));
        // A frame far behind its due time (a 30 ms stall) re-anchors.
        assert_eq!(b.pop(t0 + PERIOD * 13).map(|f| f.server_seq), Some(0));
        assert_eq!(b.pop(t0 + PERIOD * 13).map(|f| f.server_seq), Some(1));
        b.push(frame(2), t0 + PERIOD * 43);
        assert_eq!(b.stats().reanchored, 1);
        assert_eq!(b.next_due(), Some(t0 + PERIOD * 45));
    }

    #[test]
    fn a_lone_safe_frame_goes_at_once_and_a_held_frame_at_most_max_hold_late() {
        let t0 = Instant::now();
        let mut b = JitterBuffer::new(3);
        b.push(
            SinkFrame {
                phase: Phase::Safe,
                ..frame(1)
            },
            t0,
        );
        assert_eq!(b.pop(t0).map(|f| f.phase), Some(Phase::Safe));
        let mut b = JitterBuffer::new(3);
        b.push(frame(1), t0);
        assert_eq!(b.pop(t0 + MAX_HOLD - us(1)), None);
        assert_eq!(b.pop(t0 + MAX_HOLD).map(|f| f.server_seq), Some(1));
    }

    #[test]
    fn a_full_buffer_drops_the_oldest() {
        let t0 = Instant::now();
        let mut b = JitterBuffer::new(0);
        for k in 1..=40u64 {
            b.push(frame(k), t0);
        }
        assert_eq!(b.len(), QUEUE_FRAMES);
        assert_eq!(b.stats().dropped, 40 - QUEUE_FRAMES as u64);
        assert_eq!(
            b.pop_any().map(|f| f.server_seq),
            Some(40 - QUEUE_FRAMES as u64 + 1)
        );
    }
}
