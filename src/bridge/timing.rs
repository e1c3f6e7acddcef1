//! Interval statistics of a frame stream — the jitter an execution's status
//! and the controller PC's receipts report (docs/bridge.md, "Timing") — by
//! Welford's running mean and variance: constant memory at any rate.

use musculoplan_api::bridge::TimingStats;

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

#[cfg(test)]
mod tests {
    use super::*;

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
