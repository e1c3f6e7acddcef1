//! [`SinkRunner`]: owns a [`Sink`] on a thread of its own and writes each
//! set-point when the jitter buffer says it is due.
//!
//! The client hands it each set-point without waiting, into a
//! [`JitterBuffer`] that re-times them on the controller PC's clock
//! (`--jitter-frames`, docs/bridge.md "Timing at the sink"). The thread
//! sleeps until [`RunnerConfig::spin`] before the next frame is due and
//! spins for the rest (`--sink-spin-us`), then writes it, so the sink sees the stream's own rate rather than
//! its arrivals. On a machine shared with other work a sleeping thread of
//! ordinary priority can wake milliseconds late; `--sink-priority` puts
//! this one thread (and nothing else of the bridge) under `SCHED_FIFO`, as a
//! real-time control loop runs, so that ordinary processes no longer delay
//! its writes. A transport slower than the stream drops the *oldest*
//! buffered set-points rather than falling further behind, and a safe
//! set-point the bridge generates itself discards the buffer and goes next.
//! Each write is bounded by a timeout.

use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Duration;

use musculoplan_api::bridge::{FrameSource, SinkFrame, Telemetry};
use tokio::sync::{oneshot, watch};

use super::{POLL_INTERVAL, Sink, SinkError};
use crate::bridge::controller::jitter::JitterBuffer;
use crate::bridge::shared::timing::{WriteTiming, WriteTimingSummary};

/// Highest `SCHED_FIFO` priority accepted for the sink's thread (Linux's
/// range is 1–99).
pub const MAX_PRIORITY: u8 = 99;

/// How a [`SinkRunner`] runs its sink.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RunnerConfig {
    /// Longest a write may take (the bridge uses its watchdog timeout).
    pub write_timeout: Duration,
    /// Depth of the jitter buffer in frames (0: write on arrival).
    pub jitter_frames: usize,
    /// `SCHED_FIFO` priority of the runner's thread (1..=[`MAX_PRIORITY`]);
    /// `None`: ordinary scheduling.
    pub priority: Option<u8>,
    /// How long before a due time the thread stops sleeping and spins
    /// (at most [`MAX_SPIN`]): a wake-up later than this writes late. Each
    /// frame costs up to this much CPU.
    pub spin: Duration,
}

/// Puts the calling thread under `SCHED_FIFO` at `priority`.
#[cfg(unix)]
fn realtime(priority: u8) -> Result<(), String> {
    use thread_priority::{
        Error, RealtimeThreadSchedulePolicy, ThreadPriority, ThreadSchedulePolicy,
        set_thread_priority_and_policy, thread_native_id,
    };
    let value = ThreadPriority::try_from(priority).map_err(str::to_string)?;
    let policy = ThreadSchedulePolicy::Realtime(RealtimeThreadSchedulePolicy::Fifo);
    set_thread_priority_and_policy(thread_native_id(), value, policy).map_err(|e| match e {
        Error::OS(code) => format!(
            "{} (SCHED_FIFO needs CAP_SYS_NICE or an RLIMIT_RTPRIO of at least {priority})",
            std::io::Error::from_raw_os_error(code)
        ),
        other => other.to_string(),
    })
}

#[cfg(not(unix))]
fn realtime(_priority: u8) -> Result<(), String> {
    Err("real-time scheduling is implemented for Unix only".into())
}

/// Counters of a [`SinkRunner`].
#[derive(Debug, Default)]
pub struct SinkCounters {
    submitted: AtomicU64,
    written: AtomicU64,
    errors: AtomicU64,
}

/// A snapshot of [`SinkCounters`] and the jitter buffer's counters.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
pub struct SinkStats {
    /// Frames handed to the runner.
    pub submitted: u64,
    /// Frames written to the transport.
    pub written: u64,
    /// Frames dropped unwritten: the oldest of a full buffer, or buffered
    /// frames a safe set-point superseded.
    pub dropped: u64,
    /// Frames that reached the jitter buffer after their due time.
    pub late: u64,
    /// Writes that failed or timed out.
    pub errors: u64,
}

#[derive(Debug)]
struct Queue {
    buffer: JitterBuffer,
    closed: bool,
}

#[derive(Debug)]
struct Shared {
    queue: std::sync::Mutex<Queue>,
    wake: std::sync::Condvar,
    /// Bumped by every submit that moves the next due time: ends the
    /// runner's spin before the old one.
    submits: AtomicU64,
    counters: SinkCounters,
    /// The server's set-points' write instants against their `t`.
    writes: std::sync::Mutex<WriteTiming>,
    /// Origin of the write instants recorded in `writes`.
    origin: std::time::Instant,
}

impl Shared {
    fn lock(&self) -> std::sync::MutexGuard<'_, Queue> {
        // The critical sections only move frames in and out: a panic
        // elsewhere cannot leave the queue inconsistent.
        self.queue.lock().unwrap_or_else(|p| p.into_inner())
    }

    fn snapshot(&self) -> SinkStats {
        let jitter = self.lock().buffer.stats();
        let c = &self.counters;
        SinkStats {
            submitted: c.submitted.load(Ordering::Relaxed),
            written: c.written.load(Ordering::Relaxed),
            dropped: jitter.dropped,
            late: jitter.late,
            errors: c.errors.load(Ordering::Relaxed),
        }
    }

    fn close(&self) {
        self.lock().closed = true;
        self.wake.notify_one();
    }
}

/// Owns a sink on its own thread; see the module docs.
pub struct SinkRunner {
    shared: Arc<Shared>,
    telemetry: watch::Receiver<Option<Telemetry>>,
    kind: &'static str,
    done: Option<oneshot::Receiver<Option<Telemetry>>>,
}

impl SinkRunner {
    /// Starts the runner's thread (under `SCHED_FIFO` if `config` asks
    /// for a priority; refused → [`SinkError::Realtime`], nothing runs).
    pub fn spawn(sink: Box<dyn Sink>, config: RunnerConfig) -> Result<SinkRunner, SinkError> {
        let shared = Arc::new(Shared {
            queue: std::sync::Mutex::new(Queue {
                buffer: JitterBuffer::new(config.jitter_frames),
                closed: false,
            }),
            wake: std::sync::Condvar::new(),
            submits: AtomicU64::new(0),
            counters: SinkCounters::default(),
            writes: std::sync::Mutex::new(WriteTiming::default()),
            origin: std::time::Instant::now(),
        });
        let (tel_tx, telemetry) = watch::channel(sink.telemetry());
        let (done_tx, done) = oneshot::channel();
        let (ready_tx, ready) = std::sync::mpsc::sync_channel(1);
        let kind = sink.kind();
        let thread_shared = shared.clone();
        std::thread::Builder::new()
            .name(format!("sink-{kind}"))
            .spawn(move || {
                let scheduled = config.priority.map_or(Ok(()), |priority| {
                    realtime(priority).map_err(|reason| SinkError::Realtime { priority, reason })
                });
                let failed = scheduled.is_err();
                let _ = ready_tx.send(scheduled);
                if failed {
                    return;
                }
                let telemetry = run_sink(sink, &thread_shared, &tel_tx, config);
                let _ = done_tx.send(telemetry);
            })
            .map_err(|source| SinkError::Io { sink: kind, source })?;
        // The thread reports at once, before it touches the sink.
        match ready.recv() {
            Ok(Ok(())) => {}
            Ok(Err(e)) => return Err(e),
            Err(_) => {
                return Err(SinkError::Io {
                    sink: kind,
                    source: std::io::Error::other("the sink's thread ended at start"),
                });
            }
        }
        Ok(SinkRunner {
            shared,
            telemetry,
            kind,
            done: Some(done),
        })
    }

    /// Sink kind.
    pub fn kind(&self) -> &'static str {
        self.kind
    }

    /// Hands a frame to the jitter buffer without waiting. A frame the
    /// bridge generated itself (not from the server) replaces everything
    /// buffered and is written next. Its `seq` is assigned at write time.
    pub fn submit(&self, frame: SinkFrame) {
        self.shared
            .counters
            .submitted
            .fetch_add(1, Ordering::Relaxed);
        let rescheduled = {
            let mut q = self.shared.lock();
            let before = q.buffer.next_due();
            q.buffer.push(frame, std::time::Instant::now());
            q.buffer.next_due() != before
        };
        // Behind a held frame a new one changes nothing the thread waits
        // for: waking it (a futex call, a spurious wake-up) is only worth
        // it when the next due time moved.
        if rescheduled {
            self.shared.submits.fetch_add(1, Ordering::Release);
            self.shared.wake.notify_one();
        }
    }

    /// Latest telemetry.
    pub fn telemetry(&self) -> Option<Telemetry> {
        *self.telemetry.borrow()
    }

    /// Counters so far.
    pub fn stats(&self) -> SinkStats {
        self.shared.snapshot()
    }

    /// How faithfully the writes of the server's set-points reproduced the
    /// stream's spacing since the last call (`None`: no interval yet);
    /// starts afresh.
    pub fn take_write_timing(&self) -> Option<WriteTimingSummary> {
        let mut w = self.shared.writes.lock().unwrap_or_else(|p| p.into_inner());
        std::mem::take(&mut *w).summary()
    }

    /// Writes what is buffered, flushes, stops the thread and returns the
    /// final telemetry.
    pub async fn close(mut self) -> (SinkStats, Option<Telemetry>) {
        self.shared.close();
        let telemetry = match self.done.take() {
            Some(done) => done.await.unwrap_or(None),
            None => None,
        };
        (self.shared.snapshot(), telemetry)
    }
}

impl Drop for SinkRunner {
    fn drop(&mut self) {
        self.shared.close();
    }
}

/// Default of [`RunnerConfig::spin`]: more than the kernel's timer slack
/// (50 µs) and the wake-up latency of most wake-ups on a lightly loaded
/// machine.
pub const DEFAULT_SPIN: Duration = Duration::from_micros(200);
/// Largest [`RunnerConfig::spin`]: a whole period at 1 kHz.
pub const MAX_SPIN: Duration = Duration::from_millis(1);

/// What the runner does next.
enum Next {
    Write(SinkFrame),
    Poll,
    Stop,
}

/// Waits for the next frame to be due (or a sink poll), sleeping until
/// `spin` before it and spinning for the rest, so that a write starts
/// within microseconds of its due time.
fn next(shared: &Shared, last_poll: std::time::Instant, spin: Duration) -> Next {
    let mut q = shared.lock();
    loop {
        let now = std::time::Instant::now();
        let frame = if q.closed {
            q.buffer.pop_any()
        } else {
            q.buffer.pop(now)
        };
        if let Some(frame) = frame {
            return Next::Write(frame);
        }
        if q.closed {
            return Next::Stop;
        }
        let poll_at = last_poll + POLL_INTERVAL;
        let wake = q.buffer.next_due().map_or(poll_at, |d| d.min(poll_at));
        if wake <= now {
            return Next::Poll;
        }
        if wake - now > spin {
            q = shared
                .wake
                .wait_timeout(q, wake - now - spin)
                .unwrap_or_else(|p| p.into_inner())
                .0;
        } else {
            let submits = shared.submits.load(Ordering::Acquire);
            drop(q);
            while std::time::Instant::now() < wake
                && shared.submits.load(Ordering::Acquire) == submits
            {
                std::hint::spin_loop();
            }
            q = shared.lock();
        }
    }
}

/// The runner thread: its own single-threaded runtime drives the sink's
/// writes, so that nothing else shares the thread that keeps the time.
fn run_sink(
    mut sink: Box<dyn Sink>,
    shared: &Shared,
    telemetry: &watch::Sender<Option<Telemetry>>,
    config: RunnerConfig,
) -> Option<Telemetry> {
    let write_timeout = config.write_timeout;
    let kind = sink.kind();
    let runtime = match tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
    {
        Ok(rt) => rt,
        Err(e) => {
            tracing::error!(sink = kind, "cannot start the sink's runtime: {e}");
            return sink.telemetry();
        }
    };
    let timed_out = || SinkError::Timeout {
        sink: kind,
        ms: write_timeout.as_millis() as u64,
    };
    let counters = &shared.counters;
    let mut seq = 0u64;
    let mut last_poll = std::time::Instant::now();
    loop {
        match next(shared, last_poll, config.spin.min(MAX_SPIN)) {
            Next::Stop => break,
            Next::Poll => {
                last_poll = std::time::Instant::now();
                if let Err(e) = sink.poll() {
                    tracing::warn!(sink = kind, "sink poll failed: {e}");
                }
            }
            Next::Write(mut frame) => {
                seq += 1;
                frame.seq = seq;
                let at = std::time::Instant::now();
                let write = async { tokio::time::timeout(write_timeout, sink.send(&frame)).await };
                let result = runtime.block_on(write).unwrap_or_else(|_| Err(timed_out()));
                match result {
                    Ok(()) => {
                        counters.written.fetch_add(1, Ordering::Relaxed);
                        if frame.source == FrameSource::Server {
                            let written = at.duration_since(shared.origin).as_secs_f64();
                            let mut w = shared.writes.lock().unwrap_or_else(|p| p.into_inner());
                            w.record(frame.t, written);
                        }
                    }
                    Err(e) => {
                        let n = counters.errors.fetch_add(1, Ordering::Relaxed);
                        // Log the first error and then every thousandth: a
                        // dead transport at 1 kHz must not flood the log.
                        if n.is_multiple_of(1000) {
                            tracing::warn!(sink = kind, errors = n + 1, "sink write failed: {e}");
                        }
                    }
                }
            }
        }
        telemetry.send_replace(sink.telemetry());
    }
    let flush = async { tokio::time::timeout(write_timeout, sink.flush()).await };
    if let Err(e) = runtime.block_on(flush).unwrap_or_else(|_| Err(timed_out())) {
        tracing::warn!(sink = kind, "sink flush failed: {e}");
    }
    sink.telemetry()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bridge::controller::sink::QUEUE_FRAMES;
    use futures_util::future::BoxFuture;
    use musculoplan_api::bridge::{FrameSource, Phase};

    /// A sink that records frames and can be held back.
    struct Recorder {
        frames: Arc<std::sync::Mutex<Vec<SinkFrame>>>,
        gate: Arc<tokio::sync::Semaphore>,
    }

    impl Sink for Recorder {
        fn kind(&self) -> &'static str {
            "recorder"
        }
        fn send<'a>(&'a mut self, frame: &'a SinkFrame) -> BoxFuture<'a, Result<(), SinkError>> {
            Box::pin(async move {
                self.gate.acquire().await.map(|p| p.forget()).ok();
                self.frames.lock().unwrap().push(*frame);
                Ok(())
            })
        }
        fn flush(&mut self) -> BoxFuture<'_, Result<(), SinkError>> {
            Box::pin(async { Ok(()) })
        }
    }

    fn frame(server_seq: u64, source: FrameSource) -> SinkFrame {
        SinkFrame {
            seq: 0,
            server_seq,
            t: 0.0,
            tension: [server_seq as f64; 6],
            phase: Phase::Hold,
            limited: false,
            source,
        }
    }

    fn config(jitter_frames: usize) -> RunnerConfig {
        RunnerConfig {
            write_timeout: Duration::from_secs(60),
            jitter_frames,
            priority: None,
            spin: DEFAULT_SPIN,
        }
    }

    #[tokio::test]
    async fn the_runner_keeps_order_drops_the_oldest_and_lets_safe_frames_jump() {
        // Without a jitter buffer, and with one (whose frames, all at
        // t = 0, are held until closing or a safe frame).
        for depth in [0, 3] {
            runner_keeps_order(depth).await;
        }
    }

    /// A runner on a [`Recorder`] whose writes wait for `gate`'s permits.
    fn held_back(
        depth: usize,
    ) -> (
        SinkRunner,
        Arc<std::sync::Mutex<Vec<SinkFrame>>>,
        Arc<tokio::sync::Semaphore>,
    ) {
        let frames = Arc::new(std::sync::Mutex::new(Vec::new()));
        let gate = Arc::new(tokio::sync::Semaphore::new(0));
        let recorder = Recorder {
            frames: frames.clone(),
            gate: gate.clone(),
        };
        let runner = SinkRunner::spawn(Box::new(recorder), config(depth)).unwrap();
        (runner, frames, gate)
    }

    async fn runner_keeps_order(depth: usize) {
        let (runner, frames, gate) = held_back(depth);
        // The transport is stuck: 100 frames queue up, the oldest are dropped.
        for seq in 1..=100 {
            runner.submit(frame(seq, FrameSource::Server));
        }
        tokio::task::yield_now().await;
        gate.add_permits(1000);
        let (stats, _) = runner.close().await;
        let got = frames.lock().unwrap().clone();
        // The thread may have taken one frame (whichever was oldest when it
        // woke) and stuck on it before the queue filled; after it come the
        // newest QUEUE_FRAMES of the rest, in order.
        let first = got[0].server_seq;
        let newest = 100 - QUEUE_FRAMES as u64 + 1;
        let rest: Vec<u64> = got[1..].iter().map(|f| f.server_seq).collect();
        assert_eq!(
            rest,
            (newest.max(first + 1)..=100).collect::<Vec<_>>(),
            "first written: {first}"
        );
        assert!(
            got.windows(2)
                .all(|w| w[1].seq == w[0].seq + 1 && w[1].server_seq > w[0].server_seq)
        );
        assert_eq!(stats.submitted, 100);
        assert_eq!(stats.written + stats.dropped, 100);

        // A watchdog frame replaces the backlog and is written next.
        let (runner, frames, gate) = held_back(depth);
        for seq in 1..=10 {
            runner.submit(frame(seq, FrameSource::Server));
        }
        runner.submit(frame(10, FrameSource::Watchdog));
        runner.submit(frame(11, FrameSource::Server));
        gate.add_permits(1000);
        let (stats, _) = runner.close().await;
        let got: Vec<(u64, FrameSource)> = frames
            .lock()
            .unwrap()
            .iter()
            .map(|f| (f.server_seq, f.source))
            .collect();
        let wd = got
            .iter()
            .position(|g| g.1 == FrameSource::Watchdog)
            .unwrap();
        assert!(wd <= 1, "the safe frame went next: {got:?}");
        assert_eq!(got[wd + 1..], [(11, FrameSource::Server)]);
        assert_eq!(stats.written + stats.dropped, 12);
    }

    /// A sink that only names its thread (`sink-` and its kind).
    struct Probe(&'static str);

    impl Sink for Probe {
        fn kind(&self) -> &'static str {
            self.0
        }
        fn send<'a>(&'a mut self, _: &'a SinkFrame) -> BoxFuture<'a, Result<(), SinkError>> {
            Box::pin(async { Ok(()) })
        }
        fn flush(&mut self) -> BoxFuture<'_, Result<(), SinkError>> {
            Box::pin(async { Ok(()) })
        }
    }

    /// Scheduling policy and real-time priority of this process's thread
    /// named `name`, from `/proc` (fields 41 and 40 of its `stat`).
    #[cfg(target_os = "linux")]
    fn scheduling_of(name: &str) -> Option<(u32, u32)> {
        // Other tests' threads come and go meanwhile: one that vanished is
        // skipped, not an answer.
        for task in std::fs::read_dir("/proc/self/task").ok()?.flatten() {
            let dir = task.path();
            let Ok(comm) = std::fs::read_to_string(dir.join("comm")) else {
                continue;
            };
            if comm.trim_end() != name {
                continue;
            }
            let stat = std::fs::read_to_string(dir.join("stat")).ok()?;
            // Fields after the parenthesised name, which may hold spaces.
            let rest: Vec<&str> = stat.rsplit_once(')')?.1.split_whitespace().collect();
            let field = |n: usize| rest.get(n - 3)?.parse::<u32>().ok();
            return Some((field(41)?, field(40)?));
        }
        None
    }

    #[cfg(target_os = "linux")]
    #[tokio::test]
    async fn a_sink_priority_runs_the_thread_under_sched_fifo_or_is_refused_by_name() {
        let asked = RunnerConfig {
            priority: Some(7),
            ..config(0)
        };
        match SinkRunner::spawn(Box::new(Probe("prio-fifo")), asked) {
            Ok(runner) => {
                const SCHED_FIFO: u32 = 1;
                assert_eq!(scheduling_of("sink-prio-fifo"), Some((SCHED_FIFO, 7)));
                runner.close().await;
            }
            // Without CAP_SYS_NICE or RLIMIT_RTPRIO: the error says which
            // flag, which priority and what the system needs.
            Err(e) => {
                let text = e.to_string();
                assert!(
                    matches!(e, SinkError::Realtime { priority: 7, .. }),
                    "{e:?}"
                );
                assert!(
                    text.starts_with("sink-priority 7: ") && text.contains("CAP_SYS_NICE"),
                    "{text}"
                );
            }
        }
        // Without a priority the thread is scheduled as any other.
        let runner = SinkRunner::spawn(Box::new(Probe("prio-other")), config(0)).unwrap();
        const SCHED_OTHER: u32 = 0;
        assert_eq!(scheduling_of("sink-prio-other"), Some((SCHED_OTHER, 0)));
        runner.close().await;
    }
}
