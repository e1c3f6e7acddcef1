//! Tension limits and the slew limiter: the two checks every set-point
//! passes on the server *and* again on the controller PC before it reaches
//! a motor (defence in depth).
//!
//! The paper's command is a constant tension `α = v` (Eqs. 10–11) bounded by
//! `0 ≤ v ≤ v_max` (Eq. 21). A rig adds its own limits: a per-muscle range
//! `[v_min, v_max]` (muscles only pull, so `v_min ≥ 0`), a slew limit (no
//! set-point may change faster than `slew` N/s, so the motors never see a
//! step) and a safe set-point inside the range.

use musculoplan_api::bridge::RigLimits;

/// Largest tension any rig may declare \[N\].
pub const MAX_TENSION: f64 = 1e5;
/// Slowest slew limit accepted \[N/s\]; below it a ramp would take hours.
pub const MIN_SLEW: f64 = 0.1;
/// Fastest slew limit accepted \[N/s\].
pub const MAX_SLEW: f64 = 1e6;
/// Relative margin on the slew a generated set-point stream may use: a
/// profile's blends are lengthened by it and a tracking command's frames
/// must keep under the limit divided by it, so that rounding never makes
/// the [`SlewLimiter`] bite on a well-formed stream.
pub const SLEW_MARGIN: f64 = 1.0 + 1e-6;

/// A limit that cannot be honoured.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum LimitError {
    /// A value is NaN or infinite.
    #[error("{what} is not a finite number")]
    NotFinite {
        /// What was not finite (`v_min[2]`, `slew`, ...).
        what: String,
    },
    /// A per-muscle bound is negative, inverted or too large.
    #[error("muscle m{} has v_min = {v_min} N, v_max = {v_max} N; need 0 ≤ v_min ≤ v_max ≤ {MAX_TENSION} N", muscle + 1)]
    Bounds {
        /// 0-based muscle index.
        muscle: usize,
        /// Its lower bound \[N\].
        v_min: f64,
        /// Its upper bound \[N\].
        v_max: f64,
    },
    /// The slew limit is outside `[MIN_SLEW, MAX_SLEW]`.
    #[error("slew = {slew} N/s is outside {MIN_SLEW}..{MAX_SLEW} N/s")]
    Slew {
        /// The offending value \[N/s\].
        slew: f64,
    },
    /// A set-point lies outside the range.
    #[error("{what} of muscle m{} is {value} N, outside {v_min}..{v_max} N", muscle + 1)]
    OutOfRange {
        /// Which set-point (`safe`, `target`, `setpoint`).
        what: &'static str,
        /// 0-based muscle index.
        muscle: usize,
        /// The value \[N\].
        value: f64,
        /// Lower bound \[N\].
        v_min: f64,
        /// Upper bound \[N\].
        v_max: f64,
    },
}

/// Validated [`RigLimits`]: finite, `0 ≤ v_min ≤ safe ≤ v_max ≤ MAX_TENSION`
/// per muscle, `MIN_SLEW ≤ slew ≤ MAX_SLEW`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Limits(RigLimits);

impl Limits {
    /// Validates a rig's declaration.
    pub fn new(raw: RigLimits) -> Result<Limits, LimitError> {
        for (name, values) in [
            ("v_min", &raw.v_min),
            ("v_max", &raw.v_max),
            ("safe", &raw.safe),
        ] {
            if let Some(j) = values.iter().position(|v| !v.is_finite()) {
                return Err(LimitError::NotFinite {
                    what: format!("{name}[{j}]"),
                });
            }
        }
        if !raw.slew.is_finite() {
            return Err(LimitError::NotFinite {
                what: "slew".into(),
            });
        }
        for j in 0..6 {
            let (lo, hi) = (raw.v_min[j], raw.v_max[j]);
            if !(0.0 <= lo && lo <= hi && hi <= MAX_TENSION) {
                return Err(LimitError::Bounds {
                    muscle: j,
                    v_min: lo,
                    v_max: hi,
                });
            }
        }
        if !(MIN_SLEW..=MAX_SLEW).contains(&raw.slew) {
            return Err(LimitError::Slew { slew: raw.slew });
        }
        let limits = Limits(raw);
        limits.check("safe", &raw.safe)?;
        Ok(limits)
    }

    /// The raw limits (for the wire).
    pub fn raw(&self) -> &RigLimits {
        &self.0
    }

    /// Lower bounds \[N\].
    pub fn v_min(&self) -> &[f64; 6] {
        &self.0.v_min
    }

    /// Upper bounds \[N\].
    pub fn v_max(&self) -> &[f64; 6] {
        &self.0.v_max
    }

    /// Slew limit \[N/s\].
    pub fn slew(&self) -> f64 {
        self.0.slew
    }

    /// Safe set-point \[N\].
    pub fn safe(&self) -> &[f64; 6] {
        &self.0.safe
    }

    /// Checks that a set-point is finite and within the range.
    pub fn check(&self, what: &'static str, x: &[f64; 6]) -> Result<(), LimitError> {
        for (j, &value) in x.iter().enumerate() {
            let (v_min, v_max) = (self.0.v_min[j], self.0.v_max[j]);
            if !(value.is_finite() && v_min <= value && value <= v_max) {
                return Err(LimitError::OutOfRange {
                    what,
                    muscle: j,
                    value,
                    v_min,
                    v_max,
                });
            }
        }
        Ok(())
    }

    /// The intersection with other bounds: each range and the slew limit can
    /// only shrink. The safe set-point stays this one's and must remain inside.
    pub fn narrow(
        &self,
        v_min: Option<&[f64; 6]>,
        v_max: Option<&[f64; 6]>,
        slew: Option<f64>,
    ) -> Result<Limits, LimitError> {
        for (name, values) in [("v_min", v_min), ("v_max", v_max)] {
            if let Some(j) = values.and_then(|v| v.iter().position(|x| !x.is_finite())) {
                return Err(LimitError::NotFinite {
                    what: format!("{name}[{j}]"),
                });
            }
        }
        if slew.is_some_and(|s| !s.is_finite()) {
            return Err(LimitError::NotFinite {
                what: "slew".into(),
            });
        }
        let mut raw = self.0;
        for j in 0..6 {
            if let Some(lo) = v_min {
                raw.v_min[j] = raw.v_min[j].max(lo[j]);
            }
            if let Some(hi) = v_max {
                raw.v_max[j] = raw.v_max[j].min(hi[j]);
            }
        }
        if let Some(s) = slew {
            raw.slew = raw.slew.min(s);
        }
        Limits::new(raw)
    }

    /// The intersection with another rig declaration (server caps ∩ rig).
    /// The safe set-point is `other`'s (the rig's).
    pub fn intersect(&self, rig: &RigLimits) -> Result<Limits, LimitError> {
        let rig = Limits::new(*rig)?;
        let mut raw = *rig.raw();
        for j in 0..6 {
            raw.v_min[j] = raw.v_min[j].max(self.0.v_min[j]);
            raw.v_max[j] = raw.v_max[j].min(self.0.v_max[j]);
        }
        raw.slew = raw.slew.min(self.0.slew);
        Limits::new(raw)
    }

    /// Clamps a set-point into the range; a non-finite component takes
    /// `fallback`'s value. Returns whether anything changed.
    pub fn clamp(&self, x: &[f64; 6], fallback: &[f64; 6]) -> ([f64; 6], bool) {
        let mut out = *x;
        let mut changed = false;
        for j in 0..6 {
            let v = if x[j].is_finite() { x[j] } else { fallback[j] };
            let c = v.clamp(self.0.v_min[j], self.0.v_max[j]);
            changed |= c != x[j] || !x[j].is_finite();
            out[j] = c;
        }
        (out, changed)
    }

    /// Shortest time in which a smooth blend with peak slope
    /// `peak_factor · |Δ| / T` can move from `a` to `b` within the slew limit.
    pub fn min_duration(&self, a: &[f64; 6], b: &[f64; 6], peak_factor: f64) -> f64 {
        let delta = a
            .iter()
            .zip(b)
            .map(|(x, y)| (x - y).abs())
            .fold(0.0, f64::max);
        peak_factor * delta / self.0.slew
    }
}

/// A set-point after the limiter.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Limited {
    /// The set-point \[N\]: finite and within the range.
    pub value: [f64; 6],
    /// Whether the limiter changed the request (clamped, slew-limited, or a
    /// non-finite component held).
    pub limited: bool,
}

/// Clamps every set-point into the range and limits its change to
/// `slew · dt` per muscle. Its output is always finite and within the range
/// whatever the input; a non-finite requested component holds its value.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SlewLimiter {
    limits: Limits,
    current: [f64; 6],
}

impl SlewLimiter {
    /// Starts at `start` (clamped into the range; non-finite components
    /// start at the safe set-point).
    pub fn new(limits: Limits, start: &[f64; 6]) -> SlewLimiter {
        let (current, _) = limits.clamp(start, limits.safe());
        SlewLimiter { limits, current }
    }

    /// The limits enforced.
    pub fn limits(&self) -> &Limits {
        &self.limits
    }

    /// The last output \[N\].
    pub fn current(&self) -> &[f64; 6] {
        &self.current
    }

    /// Moves towards `desired` by at most `slew · dt` per muscle, inside the
    /// range. A negative or non-finite `dt` counts as zero (no motion).
    pub fn step(&mut self, desired: &[f64; 6], dt: f64) -> Limited {
        let dt = if dt.is_finite() && dt > 0.0 { dt } else { 0.0 };
        let max_step = self.limits.slew() * dt;
        let mut limited = false;
        for (j, &want) in desired.iter().enumerate() {
            let (lo, hi) = (self.limits.v_min()[j], self.limits.v_max()[j]);
            let next = if want.is_finite() {
                let c = self.current[j];
                want.clamp(c - max_step, c + max_step).clamp(lo, hi)
            } else {
                self.current[j]
            };
            limited |= next != want;
            self.current[j] = next;
        }
        Limited {
            value: self.current,
            limited,
        }
    }
}

/// A slew limiter on wall-clock time for a stream that arrives with jitter:
/// a token bucket per muscle. Each muscle earns `slew · elapsed` of
/// allowed change, up to a burst of `slew · burst`, and spends what it
/// moves. So over any interval `Δt` a set-point moves at most
/// `slew · (Δt + burst)` — the physical rate bound — while a well-formed
/// stream whose frames bunch up by less than `burst` is never limited
/// (a per-frame `slew · Δt` rule would cut the second of two bunched frames
/// and make the rig lag). Output always finite and within the range.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SlewBudget {
    limits: Limits,
    current: [f64; 6],
    credit: [f64; 6],
    burst: f64,
}

impl SlewBudget {
    /// Starts at `start` (clamped; non-finite → safe) with a full bucket
    /// of `burst` seconds (a non-finite or negative burst counts as zero).
    pub fn new(limits: Limits, start: &[f64; 6], burst: f64) -> SlewBudget {
        let burst = if burst.is_finite() && burst > 0.0 {
            burst
        } else {
            0.0
        };
        let (current, _) = limits.clamp(start, limits.safe());
        SlewBudget {
            limits,
            current,
            credit: [limits.slew() * burst; 6],
            burst,
        }
    }

    /// The limits enforced.
    pub fn limits(&self) -> &Limits {
        &self.limits
    }

    /// The last output \[N\].
    pub fn current(&self) -> &[f64; 6] {
        &self.current
    }

    /// Moves towards `desired` after `elapsed` seconds of wall time (a
    /// negative or non-finite `elapsed` earns nothing); a non-finite
    /// component holds its value.
    pub fn step(&mut self, desired: &[f64; 6], elapsed: f64) -> Limited {
        let elapsed = if elapsed.is_finite() && elapsed > 0.0 {
            elapsed
        } else {
            0.0
        };
        let cap = self.limits.slew() * self.burst;
        let mut limited = false;
        for (j, &want) in desired.iter().enumerate() {
            let credit = (self.credit[j] + self.limits.slew() * elapsed).min(cap);
            let c = self.current[j];
            let (lo, hi) = (self.limits.v_min()[j], self.limits.v_max()[j]);
            let next = if want.is_finite() {
                want.clamp(c - credit, c + credit).clamp(lo, hi)
            } else {
                c
            };
            limited |= next != want;
            self.credit[j] = (credit - (next - c).abs()).max(0.0);
            self.current[j] = next;
        }
        Limited {
            value: self.current,
            limited,
        }
    }

    /// Jumps to the safe set-point (the stop path), unlimited and uncharged.
    pub fn to_safe(&mut self) -> [f64; 6] {
        self.current = *self.limits.safe();
        self.current
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;
    use proptest::test_runner::RngSeed;

    pub(crate) fn rig() -> RigLimits {
        RigLimits {
            v_min: [0.0, 0.0, 5.0, 0.0, 0.0, 0.0],
            v_max: [500.0, 400.0, 500.0, 300.0, 500.0, 500.0],
            slew: 1000.0,
            safe: [0.0, 0.0, 5.0, 0.0, 0.0, 0.0],
        }
    }

    #[test]
    fn invalid_declarations_name_the_culprit() {
        let mut r = rig();
        r.v_min[3] = 301.0;
        assert_eq!(
            Limits::new(r),
            Err(LimitError::Bounds {
                muscle: 3,
                v_min: 301.0,
                v_max: 300.0
            })
        );
        let mut r = rig();
        r.v_max[1] = f64::INFINITY;
        assert!(
            matches!(Limits::new(r), Err(LimitError::NotFinite { what }) if what == "v_max[1]")
        );
        let mut r = rig();
        r.slew = 0.0;
        assert_eq!(Limits::new(r), Err(LimitError::Slew { slew: 0.0 }));
        let mut r = rig();
        r.safe[2] = 0.0; // below the pretension
        assert!(matches!(
            Limits::new(r),
            Err(LimitError::OutOfRange {
                what: "safe",
                muscle: 2,
                ..
            })
        ));
        let mut r = rig();
        r.v_min[0] = -1.0; // muscles only pull
        assert!(matches!(
            Limits::new(r),
            Err(LimitError::Bounds { muscle: 0, .. })
        ));
    }

    #[test]
    fn narrowing_only_shrinks() {
        let l = Limits::new(rig()).unwrap();
        let n = l
            .narrow(
                None,
                Some(&[600.0, 100.0, 600.0, 600.0, 600.0, 600.0]),
                Some(5000.0),
            )
            .unwrap();
        assert_eq!(n.v_max(), &[500.0, 100.0, 500.0, 300.0, 500.0, 500.0]);
        assert_eq!(n.slew(), 1000.0);
        assert!(l.narrow(None, None, Some(f64::NAN)).is_err());
        assert!(l.narrow(Some(&[f64::NAN; 6]), None, None).is_err());
        // Narrowing below the safe set-point cannot be honoured.
        assert!(matches!(
            l.narrow(Some(&[1.0; 6]), None, None),
            Err(LimitError::OutOfRange { what: "safe", .. })
        ));
        let caps = Limits::new(RigLimits {
            v_min: [0.0; 6],
            v_max: [200.0; 6],
            slew: 500.0,
            safe: [0.0; 6],
        })
        .unwrap();
        let both = caps.intersect(&rig()).unwrap();
        assert_eq!(both.v_max(), &[200.0; 6]);
        assert_eq!(both.v_min()[2], 5.0);
        assert_eq!(both.slew(), 500.0);
        assert_eq!(both.safe(), &rig().safe);
    }

    #[test]
    fn bunched_frames_of_a_well_formed_stream_pass_the_budget() {
        // A ramp at 90% of the slew limit sampled every 2 ms, delivered in
        // bunches of four (6 ms late, then three at once).
        let l = Limits::new(rig()).unwrap();
        let mut b = SlewBudget::new(l, &[0.0, 0.0, 5.0, 0.0, 0.0, 0.0], 0.02);
        let mut last_arrival = 0.0;
        for k in 1..100u32 {
            let value = 0.9 * 1000.0 * 0.002 * k as f64;
            let arrival = 0.002 * (4 * k.div_ceil(4)) as f64 + 0.0005;
            let out = b.step(
                &[value, value, 5.0 + value, value.min(300.0), value, value],
                arrival - last_arrival,
            );
            last_arrival = arrival;
            assert!(!out.limited, "frame {k} limited");
        }
        // After a pause, a hostile step moves at most slew·burst = 20 N.
        let out = b.step(&[500.0; 6], 10.0);
        assert!(out.limited);
        assert!(
            (out.value[0] - (178.2 + 20.0)).abs() < 1e-9,
            "{:?}",
            out.value
        );
    }

    #[test]
    fn to_safe_jumps_without_slew() {
        let l = Limits::new(rig()).unwrap();
        let mut s = SlewBudget::new(l, &[300.0, 300.0, 300.0, 300.0, 300.0, 300.0], 0.02);
        assert_eq!(s.current()[3], 300.0);
        assert_eq!(s.to_safe(), rig().safe);
        assert_eq!(s.current(), &rig().safe);
        // The jump is not charged: the bucket still allows its full burst.
        let out = s.step(&[500.0; 6], 0.0);
        assert_eq!(out.value[0], 20.0);
    }

    fn hostile() -> impl Strategy<Value = f64> {
        prop_oneof![
            -1e6..1e6f64,
            Just(f64::NAN),
            Just(f64::INFINITY),
            Just(f64::NEG_INFINITY),
            Just(-0.0),
            Just(1e300),
        ]
    }

    proptest! {
        #![proptest_config(ProptestConfig {
            // A fixed seed: every run draws the same cases, so a failure
            // reproduces and a pass means the same thing each time.
            rng_seed: RngSeed::Fixed(0x7361_6665),
            ..ProptestConfig::with_cases(256)
        })]
        /// Over any run of frames the budget moves each muscle at most
        /// slew·(elapsed + burst); the output is always bounded and finite.
        #[test]
        fn budget_bounds_the_real_time_rate(
            start in proptest::array::uniform6(hostile()),
            asks in proptest::collection::vec((proptest::array::uniform6(hostile()), prop_oneof![0.0..0.005f64, Just(f64::NAN), Just(-1.0), Just(1e9)]), 1..60),
        ) {
            let l = Limits::new(rig()).unwrap();
            let burst = 0.02;
            let mut b = SlewBudget::new(l, &start, burst);
            let mut trail = vec![(0.0, *b.current())];
            let mut clock = 0.0;
            for (ask, dt) in asks {
                let out = b.step(&ask, dt);
                // Credit saturates after `burst`, so counting a long pause as
                // 1 s only tightens the bound (and keeps the clock precise).
                if dt.is_finite() && dt > 0.0 { clock += dt.min(1.0); }
                for j in 0..6 {
                    prop_assert!(out.value[j].is_finite());
                    prop_assert!(out.value[j] >= l.v_min()[j] && out.value[j] <= l.v_max()[j]);
                }
                trail.push((clock, out.value));
            }
            // Total variation over every window [i, k].
            for i in 0..trail.len() {
                let mut tv = [0.0f64; 6];
                for k in i + 1..trail.len() {
                    for (j, tv) in tv.iter_mut().enumerate() {
                        *tv += (trail[k].1[j] - trail[k - 1].1[j]).abs();
                        let window = trail[k].0 - trail[i].0;
                        prop_assert!(*tv <= l.slew() * (window + burst) * (1.0 + 1e-9) + 1e-6,
                            "m{} moved {} in {} s", j + 1, tv, window);
                    }
                }
            }
        }

        /// Whatever is asked, at whatever (even hostile) time step, the
        /// output is finite, within the range, and moves at most slew·dt.
        #[test]
        fn limiter_output_is_bounded_and_slew_limited(
            start in proptest::array::uniform6(hostile()),
            asks in proptest::collection::vec((proptest::array::uniform6(hostile()), prop_oneof![0.0..0.01f64, Just(f64::NAN), Just(-1.0), Just(1e9)]), 1..40),
        ) {
            let l = Limits::new(rig()).unwrap();
            let mut s = SlewLimiter::new(l, &start);
            for j in 0..6 {
                prop_assert!(s.current()[j] >= l.v_min()[j] && s.current()[j] <= l.v_max()[j]);
            }
            for (ask, dt) in asks {
                let before = *s.current();
                let out = s.step(&ask, dt);
                let budget = if dt.is_finite() && dt > 0.0 { l.slew() * dt } else { 0.0 };
                for j in 0..6 {
                    let v = out.value[j];
                    prop_assert!(v.is_finite());
                    prop_assert!(v >= l.v_min()[j] && v <= l.v_max()[j], "m{} = {}", j + 1, v);
                    prop_assert!((v - before[j]).abs() <= budget * (1.0 + 1e-12) + 1e-12);
                    if v != ask[j] { prop_assert!(out.limited); }
                }
            }
        }
    }
}
