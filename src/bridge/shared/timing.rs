//! Interval statistics of a frame stream, in constant memory at any rate:
//! [`IntervalStats`], the jitter an execution's status and the controller
//! PC's receipts report (docs/bridge.md, "Timing"), by Welford's running
//! mean and variance; and [`WriteTiming`], how faithfully a sink's writes
//! reproduce the stream's own spacing (quantiles from a histogram, the
//! figures of "Timing at the sink"); and [`REANCHOR`], how far off its
//! schedule a frame may be before the controller's jitter buffer starts the
//! stream over, which also bounds how late the server catches up.

use std::time::Duration;

use musculoplan_api::bridge::TimingStats;

/// A frame further than this from its due time re-anchors the
/// controller's jitter buffer.
pub const REANCHOR: Duration = Duration::from_millis(20);

/// Running statistics of the intervals between events.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct IntervalStats {
    last: Option<f64>,
    n: u64,
    mean: f64,
    m2: f64,
    min: f64,
    max: f64,
}

impl IntervalStats {
    /// Records an event at time `t` \[s\]; the interval to the previous event
    /// enters the statistics. Non-finite or backward times are ignored.
    pub fn record(&mut self, t: f64) {
        if !t.is_finite() {
            return;
        }
        if let Some(last) = self.last {
            let dt = t - last;
            if dt < 0.0 {
                return;
            }
            self.n += 1;
            let delta = dt - self.mean;
            self.mean += delta / self.n as f64;
            self.m2 += delta * (dt - self.mean);
            if self.n == 1 {
                self.min = dt;
                self.max = dt;
            } else {
                self.min = self.min.min(dt);
                self.max = self.max.max(dt);
            }
        }
        self.last = Some(t);
    }

    /// Intervals recorded.
    pub fn count(&self) -> u64 {
        self.n
    }

    /// The statistics in milliseconds, once an interval was recorded;
    /// `skipped` is passed through.
    pub fn summary(&self, skipped: u64) -> Option<TimingStats> {
        (self.n > 0).then(|| TimingStats {
            intervals: self.n,
            mean_ms: self.mean * 1e3,
            std_ms: (self.m2 / self.n as f64).max(0.0).sqrt() * 1e3,
            min_ms: self.min * 1e3,
            max_ms: self.max * 1e3,
            skipped,
        })
    }
}

/// Width of a [`WriteTiming`] histogram bin \[s\].
const WRITE_BIN: f64 = 10e-6;
/// Bins of a [`WriteTiming`] histogram: errors up to 20 ms are resolved to
/// a bin, larger ones only counted (and the largest kept exactly).
const WRITE_BINS: usize = 2000;
/// Consecutive set-points further apart in `t` than this belong to
/// different streams (between executions): their interval is not counted.
const WRITE_MAX_STEP: f64 = 0.1;

/// The error |Δwrite − Δt| between consecutive set-points a sink wrote:
/// Δt is the stream's own spacing (the execution times `t`), Δwrite the
/// spacing of the writes on the controller PC's clock.
#[derive(Debug, Clone)]
pub struct WriteTiming {
    /// `t` and write instant \[s\] of the last set-point.
    last: Option<(f64, f64)>,
    bins: Box<[u64]>,
    /// Errors beyond the last bin.
    over: u64,
    n: u64,
    max: f64,
}

/// Quantiles of a [`WriteTiming`] in milliseconds (to the 10 µs bin above;
/// beyond 20 ms, the largest error).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct WriteTimingSummary {
    /// Intervals counted.
    pub intervals: u64,
    /// Median error \[ms\].
    pub p50_ms: f64,
    /// 99th percentile \[ms\].
    pub p99_ms: f64,
    /// 99.9th percentile \[ms\].
    pub p999_ms: f64,
    /// Largest error \[ms\].
    pub max_ms: f64,
    /// Intervals off by more than 1 ms.
    pub over_1ms: u64,
}

impl Default for WriteTiming {
    fn default() -> Self {
        WriteTiming {
            last: None,
            bins: vec![0; WRITE_BINS].into_boxed_slice(),
            over: 0,
            n: 0,
            max: 0.0,
        }
    }
}

impl WriteTiming {
    /// Records the write, at `written` \[s\] on any monotonic clock, of the
    /// set-point of execution time `t` \[s\]. An interval whose `t` step is
    /// not in (0, 100 ms] (a repeat, a new stream) is not counted.
    pub fn record(&mut self, t: f64, written: f64) {
        if !(t.is_finite() && written.is_finite()) {
            return;
        }
        if let Some((t0, w0)) = self.last {
            let step = t - t0;
            if step > 0.0 && step <= WRITE_MAX_STEP {
                let error = ((written - w0) - step).abs();
                self.n += 1;
                self.max = self.max.max(error);
                match usize::try_from((error / WRITE_BIN) as u64) {
                    Ok(bin) if bin < WRITE_BINS => self.bins[bin] += 1,
                    _ => self.over += 1,
                }
            }
        }
        self.last = Some((t, written));
    }

    /// The error below which a fraction `q` of the intervals fall \[s\].
    fn quantile(&self, q: f64) -> f64 {
        let rank = (q * self.n as f64).ceil().max(1.0) as u64;
        let mut seen = 0;
        for (bin, &count) in self.bins.iter().enumerate() {
            seen += count;
            if seen >= rank {
                return ((bin + 1) as f64 * WRITE_BIN).min(self.max);
            }
        }
        self.max
    }

    /// The quantiles so far, once an interval was counted.
    pub fn summary(&self) -> Option<WriteTimingSummary> {
        let over_1ms_from = (1e-3 / WRITE_BIN) as usize;
        (self.n > 0).then(|| WriteTimingSummary {
            intervals: self.n,
            p50_ms: self.quantile(0.5) * 1e3,
            p99_ms: self.quantile(0.99) * 1e3,
            p999_ms: self.quantile(0.999) * 1e3,
            max_ms: self.max * 1e3,
            over_1ms: self.bins[over_1ms_from..].iter().sum::<u64>() + self.over,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn write_timing_counts_the_error_against_the_streams_own_spacing() {
        let mut w = WriteTiming::default();
        assert_eq!(w.summary(), None);
        // 1 kHz: 990 writes 3 µs late of their slot in turn, then one 2.5 ms
        // stall (its interval and the next are off by 2.5 ms), then 30 ms
        // late (beyond the histogram).
        let mut written = 0.0;
        for k in 0..1000 {
            let t = k as f64 * 1e-3;
            written = t + if k % 2 == 1 { 3e-6 } else { 0.0 };
            if k == 500 {
                written += 2.5e-3;
            }
            if k == 900 {
                written += 30e-3;
            }
            w.record(t, written);
        }
        // A repeat (t does not advance) and a new stream (t restarts) are
        // not intervals; the new stream's own are.
        w.record(0.999, written + 1e-3);
        w.record(0.0, written + 5.0);
        w.record(1e-3, written + 5.0 + 1e-3);
        let s = w.summary().unwrap();
        assert_eq!(s.intervals, 999 + 1);
        // 996 intervals off by 3 µs (the first 10 µs bin), two by about
        // 2.5 ms, two by about 30 ms (the largest from a slot 3 µs late:
        // 29.997 ms); the new stream's one exactly on time.
        assert!((s.p50_ms - 0.010).abs() < 1e-12, "{s:?}");
        assert!((s.p99_ms - 0.010).abs() < 1e-12, "{s:?}");
        assert!((s.p999_ms - 29.997).abs() < 1e-6, "{s:?}");
        assert!((s.max_ms - 29.997).abs() < 1e-6, "{s:?}");
        assert_eq!(s.over_1ms, 4);
        w.record(f64::NAN, 0.0);
        assert_eq!(w.summary().unwrap().intervals, 1000);
    }

    #[test]
    fn matches_the_two_pass_statistics() {
        let times = [0.0, 0.002, 0.0041, 0.0059, 0.008, 0.0103, 0.012, 0.0139];
        let mut s = IntervalStats::default();
        for t in times {
            s.record(t);
        }
        s.record(f64::NAN);
        s.record(0.001); // backwards: ignored
        let d: Vec<f64> = times.windows(2).map(|w| w[1] - w[0]).collect();
        let mean = d.iter().sum::<f64>() / d.len() as f64;
        let var = d.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / d.len() as f64;
        let sum = s.summary(3).unwrap();
        assert_eq!(sum.intervals, 7);
        assert!((sum.mean_ms - mean * 1e3).abs() < 1e-12);
        assert!((sum.std_ms - var.sqrt() * 1e3).abs() < 1e-9);
        assert!((sum.min_ms - 1.7).abs() < 1e-9 && (sum.max_ms - 2.3).abs() < 1e-9);
        assert_eq!(sum.skipped, 3);
        assert_eq!(IntervalStats::default().summary(0), None);
    }
}
