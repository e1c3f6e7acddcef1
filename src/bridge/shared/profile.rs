//! The set-point generator of one execution: ramp → hold → release.
//!
//! The paper applies its command as a step, `α(t) = v` (Eq. 10). A real rig
//! must not see a step: the ramp blends from the rig's current set-point to
//! the target with the quintic smoothstep `s(u) = 10u³ − 15u⁴ + 6u⁵`, whose
//! first and second derivatives vanish at both ends (no jump in set-point,
//! rate or acceleration). Its peak slope is `s'(½) = 15/8`, so a blend over
//! `T` changes muscle j at most at `15/8 · |Δ_j| / T`; the ramp is
//! lengthened to keep that under the slew limit. The hold is the paper's
//! constant command; the release blends back to the safe set-point the same
//! way. Every output then passes a [`SlewLimiter`] (clamp + slew limit) as
//! a second, independent guard.
//!
//! A tracking command ([`Target::Command`]) takes the hold's place: the
//! ramp blends to the command's first value and ends on a tick `k₀`; tick
//! `k` then carries `command.at((k − k₀) / rate_hz)` (the planner's own
//! interpolation, sampled on whole ticks so that the frames hit the
//! instants and the step at `T` exactly), the command's terminal tension is
//! held for `hold` seconds after `T`, and the release starts from it. The
//! command must pass [`command::check`] first: its
//! own changes are the plan, so one the slew limit would cut is refused,
//! never smoothed.
//!
//! Frames are indexed by tick `k` at `t = k / rate_hz`. A sender that falls
//! behind may skip ticks (pass a larger `k`): the next frame carries the
//! set-point of its own time, still limited.

use musculoplan_api::bridge::{MAX_RATE_HZ, Phase};

use super::command::{self, CommandError};
use super::safety::{LimitError, Limits, SLEW_MARGIN, SlewLimiter};
use crate::tracking::TensionCommand;

/// Peak slope of the smoothstep, `max s'(u) = s'(½) = 15/8`.
pub const PEAK_SLOPE: f64 = 15.0 / 8.0;
/// Longest ramp or release that may be requested \[s\].
pub const MAX_BLEND: f64 = 60.0;
/// Longest hold that may be requested \[s\].
pub const MAX_HOLD: f64 = 3600.0;
/// Longest execution, after lengthening the blends \[s\].
pub const MAX_DURATION: f64 = 4.0 * 3600.0;

/// A profile that cannot be generated.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum ProfileError {
    /// A duration or rate is NaN or infinite.
    #[error("{what} is not a finite number")]
    NotFinite {
        /// `ramp`, `hold`, `release` or `rate_hz`.
        what: &'static str,
    },
    /// A duration or rate is outside its range.
    #[error("{what} = {value} is outside {min}..{max}")]
    OutOfRange {
        /// `ramp`, `hold`, `release`, `rate_hz` or `duration`.
        what: &'static str,
        /// The value.
        value: f64,
        /// Smallest accepted.
        min: f64,
        /// Largest accepted.
        max: f64,
    },
    /// A set-point violates the limits.
    #[error(transparent)]
    Limit(#[from] LimitError),
    /// A tracking command cannot be streamed as it is.
    #[error(transparent)]
    Command(#[from] CommandError),
}

/// The quintic smoothstep `s(u) = u³(10 − 15u + 6u²)`, clamped to `[0, 1]`.
pub fn smoothstep(u: f64) -> f64 {
    let u = u.clamp(0.0, 1.0);
    u * u * u * (10.0 + u * (-15.0 + 6.0 * u))
}

/// What an execution streams between its ramp and its release.
#[derive(Debug, Clone, PartialEq)]
pub enum Target {
    /// A constant tension, held \[N\].
    Constant([f64; 6]),
    /// A tracking command, followed from its first value, then its
    /// terminal tension held.
    Command(TensionCommand),
}

impl Target {
    /// Where the ramp ends \[N\].
    pub fn first(&self) -> [f64; 6] {
        match self {
            Target::Constant(x) => *x,
            Target::Command(c) => c.at(0.0).into(),
        }
    }

    /// What is held last and released from \[N\].
    pub fn last(&self) -> [f64; 6] {
        match self {
            Target::Constant(x) => *x,
            Target::Command(c) => c.terminal.into(),
        }
    }
}

impl From<[f64; 6]> for Target {
    fn from(x: [f64; 6]) -> Self {
        Target::Constant(x)
    }
}

impl From<TensionCommand> for Target {
    fn from(c: TensionCommand) -> Self {
        Target::Command(c)
    }
}

/// What an execution asks for.
#[derive(Debug, Clone, PartialEq)]
pub struct ProfileSpec {
    /// The rig's current set-point, where the ramp starts \[N\].
    pub start: [f64; 6],
    /// What follows the ramp.
    pub target: Target,
    /// Shortest ramp \[s\].
    pub ramp: f64,
    /// Hold \[s\].
    pub hold: f64,
    /// Shortest release \[s\].
    pub release: f64,
    /// Set-point rate \[Hz\].
    pub rate_hz: f64,
}

/// How a segment's set-point moves.
#[derive(Debug, Clone, PartialEq)]
enum Shape {
    /// The smoothstep from `from` to `to` over the segment.
    Blend { from: [f64; 6], to: [f64; 6] },
    /// `command.at((k − k0) / rate_hz)` at tick `k`; `last` is the last
    /// tick at or before `T`.
    Command {
        command: TensionCommand,
        k0: u64,
        last: u64,
    },
}

/// One piece of the profile on `[t0, t1)`.
#[derive(Debug, Clone, PartialEq)]
struct Segment {
    phase: Phase,
    t0: f64,
    t1: f64,
    shape: Shape,
}

impl Segment {
    fn blend(phase: Phase, t0: f64, t1: f64, from: [f64; 6], to: [f64; 6]) -> Segment {
        Segment {
            phase,
            t0,
            t1,
            shape: Shape::Blend { from, to },
        }
    }

    /// Whether tick `k` at time `t` falls in the segment. A command's own
    /// ticks up to `T` do whatever the hold after it lasts: with no hold,
    /// `t0 + T` may round below the time of the tick at `T`, which must
    /// still carry the last instant's value.
    fn contains(&self, k: u64, t: f64) -> bool {
        t < self.t1 || matches!(self.shape, Shape::Command { last, .. } if k <= last)
    }

    /// The set-point of tick `k` at time `t`.
    fn value(&self, k: u64, t: f64, rate_hz: f64) -> [f64; 6] {
        match &self.shape {
            Shape::Blend { from, to } => {
                let s = if self.t1 > self.t0 {
                    smoothstep((t - self.t0) / (self.t1 - self.t0))
                } else {
                    1.0
                };
                // Clamped between the end points: rounding in `s` must not overshoot.
                std::array::from_fn(|j| {
                    let (a, b) = (from[j], to[j]);
                    (a + (b - a) * s).clamp(a.min(b), a.max(b))
                })
            }
            Shape::Command { command, k0, .. } => {
                command.at(k.saturating_sub(*k0) as f64 / rate_hz).into()
            }
        }
    }
}

/// A set-point produced by [`Profile::next`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Setpoint {
    /// Tick index.
    pub k: u64,
    /// Execution time `k / rate_hz` \[s\].
    pub t: f64,
    /// Phase.
    pub phase: Phase,
    /// Tension \[N\], within the limits.
    pub tension: [f64; 6],
    /// Whether the second guard changed the blended value.
    pub limited: bool,
}

/// The set-point generator of one execution.
#[derive(Debug, Clone, PartialEq)]
pub struct Profile {
    limiter: SlewLimiter,
    rate_hz: f64,
    segments: Vec<Segment>,
    end: f64,
    ramp: f64,
    command: Option<f64>,
    hold: f64,
    release: f64,
    last: Option<(u64, f64, Phase)>,
    finished: bool,
}

fn duration(what: &'static str, value: f64, max: f64) -> Result<f64, ProfileError> {
    if !value.is_finite() {
        return Err(ProfileError::NotFinite { what });
    }
    if !(0.0..=max).contains(&value) {
        return Err(ProfileError::OutOfRange {
            what,
            value,
            min: 0.0,
            max,
        });
    }
    Ok(value)
}

impl Profile {
    /// Plans ramp, hold (or command, then hold) and release within
    /// `limits`. The target and start must lie within the limits (a target
    /// outside is refused, not clamped: clamping would move the equilibrium
    /// the plan computed); a command must pass
    /// [`command::check`].
    pub fn new(limits: Limits, spec: &ProfileSpec) -> Result<Profile, ProfileError> {
        if !spec.rate_hz.is_finite() {
            return Err(ProfileError::NotFinite { what: "rate_hz" });
        }
        if !(spec.rate_hz > 0.0 && spec.rate_hz <= MAX_RATE_HZ) {
            return Err(ProfileError::OutOfRange {
                what: "rate_hz",
                value: spec.rate_hz,
                min: 0.0,
                max: MAX_RATE_HZ,
            });
        }
        let ramp = duration("ramp", spec.ramp, MAX_BLEND)?;
        let hold = duration("hold", spec.hold, MAX_HOLD)?;
        let release = duration("release", spec.release, MAX_BLEND)?;
        match &spec.target {
            Target::Constant(x) => limits.check("target", x)?,
            Target::Command(c) => command::check(c, &limits, spec.rate_hz)?,
        }
        limits.check("setpoint", &spec.start)?;
        let safe = *limits.safe();
        let (first, last) = (spec.target.first(), spec.target.last());
        let mut ramp = ramp.max(limits.min_duration(&spec.start, &first, PEAK_SLOPE) * SLEW_MARGIN);
        let release = release.max(limits.min_duration(&last, &safe, PEAK_SLOPE) * SLEW_MARGIN);
        // A command starts on a tick, so that its frames sample it at whole
        // ticks of its own time (the instants and `T` land on frames exactly).
        let (command, middle_shape) = match &spec.target {
            Target::Constant(x) => (None, Shape::Blend { from: *x, to: *x }),
            Target::Command(c) => {
                let k0 = (ramp * spec.rate_hz).ceil() as u64;
                ramp = k0 as f64 / spec.rate_hz;
                let shape = Shape::Command {
                    command: c.clone(),
                    k0,
                    last: k0 + command::last_frame(c.arrival(), spec.rate_hz),
                };
                (Some(c.arrival()), shape)
            }
        };
        let middle = command.unwrap_or(0.0) + hold;
        let end = ramp + middle + release;
        if end > MAX_DURATION {
            return Err(ProfileError::OutOfRange {
                what: "duration",
                value: end,
                min: 0.0,
                max: MAX_DURATION,
            });
        }
        let segments = vec![
            Segment::blend(Phase::Ramp, 0.0, ramp, spec.start, first),
            Segment {
                phase: Phase::Hold,
                t0: ramp,
                t1: ramp + middle,
                shape: middle_shape,
            },
            Segment::blend(Phase::Release, ramp + middle, end, last, safe),
        ];
        Ok(Profile {
            limiter: SlewLimiter::new(limits, &spec.start),
            rate_hz: spec.rate_hz,
            segments,
            end,
            ramp,
            command,
            hold,
            release,
            last: None,
            finished: false,
        })
    }

    /// Effective ramp duration \[s\].
    pub fn ramp(&self) -> f64 {
        self.ramp
    }

    /// A command's duration \[s\] (its `T`, shortened by a stop); `None`
    /// for a constant target.
    pub fn command_duration(&self) -> Option<f64> {
        self.command
    }

    /// Hold duration \[s\], after the command if any (shortened by a stop).
    pub fn hold(&self) -> f64 {
        self.hold
    }

    /// Effective release duration \[s\].
    pub fn release(&self) -> f64 {
        self.release
    }

    /// Time at which the set-point reaches the safe set-point \[s\].
    pub fn duration(&self) -> f64 {
        self.end
    }

    /// Set-point rate \[Hz\].
    pub fn rate_hz(&self) -> f64 {
        self.rate_hz
    }

    /// The limits enforced.
    pub fn limits(&self) -> &Limits {
        self.limiter.limits()
    }

    /// Whether the final (safe) frame has been produced.
    pub fn is_finished(&self) -> bool {
        self.finished
    }

    /// Tick of the final frame when no tick is skipped: the first `k` with
    /// `k / rate_hz ≥ duration`.
    pub fn final_tick(&self) -> u64 {
        let mut k = (self.end * self.rate_hz).ceil().max(0.0) as u64;
        while k > 0 && self.time(k - 1) >= self.end {
            k -= 1;
        }
        while self.time(k) < self.end {
            k += 1;
        }
        k
    }

    /// Frames produced when no tick is skipped: ticks `0..=final_tick`.
    pub fn frame_count(&self) -> u64 {
        self.final_tick() + 1
    }

    fn time(&self, k: u64) -> f64 {
        k as f64 / self.rate_hz
    }

    /// The set-point of tick `k` (ticks must increase; a smaller or equal
    /// `k` is taken as the next tick). `None` once finished. The final frame
    /// has phase `safe` and is produced once the limited set-point has
    /// reached the safe set-point; until then, late ticks keep releasing.
    pub fn next(&mut self, k: u64) -> Option<Setpoint> {
        if self.finished {
            return None;
        }
        let k = match self.last {
            Some((last, _, _)) if k <= last => last + 1,
            _ => k,
        };
        let t = self.time(k);
        let dt = self.last.map_or(0.0, |(_, last_t, _)| t - last_t);
        let (phase, desired) = match self.segments.iter().find(|s| s.contains(k, t)) {
            Some(seg) => (seg.phase, seg.value(k, t, self.rate_hz)),
            None => (Phase::Release, *self.limiter.limits().safe()),
        };
        let out = self.limiter.step(&desired, dt);
        let phase = if t >= self.end && out.value == *self.limiter.limits().safe() {
            self.finished = true;
            Phase::Safe
        } else {
            phase
        };
        self.last = Some((k, t, phase));
        Some(Setpoint {
            k,
            t,
            phase,
            tension: out.value,
            limited: out.limited,
        })
    }

    /// Cuts the ramp, command or hold short: from the last frame's time, release
    /// smoothly from the current set-point to the safe one over at least
    /// `min_release` seconds (lengthened for the slew limit). A profile
    /// already releasing (or finished) is left alone. Returns whether the
    /// profile changed.
    pub fn stop(&mut self, min_release: f64) -> bool {
        let (t_s, phase) = self.last.map_or((0.0, Phase::Ramp), |(_, t, p)| (t, p));
        if self.finished || phase == Phase::Release || phase == Phase::Safe {
            return false;
        }
        let min_release = if min_release.is_finite() {
            min_release.clamp(0.0, MAX_BLEND)
        } else {
            self.release
        };
        let from = *self.limiter.current();
        let safe = *self.limiter.limits().safe();
        let release = min_release
            .max(self.limiter.limits().min_duration(&from, &safe, PEAK_SLOPE) * SLEW_MARGIN);
        let commanded = self.command.unwrap_or(0.0);
        self.command = self.command.map(|c| (t_s - self.ramp).clamp(0.0, c));
        self.hold = (t_s - self.ramp - commanded).clamp(0.0, self.hold);
        self.release = release;
        self.end = t_s + release;
        self.segments = vec![Segment::blend(Phase::Release, t_s, self.end, from, safe)];
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use musculoplan_api::bridge::RigLimits;
    use proptest::prelude::*;
    use proptest::test_runner::RngSeed;

    fn limits(slew: f64) -> Limits {
        Limits::new(RigLimits {
            v_min: [0.0; 6],
            v_max: [500.0; 6],
            slew,
            safe: [0.0; 6],
        })
        .unwrap()
    }

    fn spec(target: [f64; 6]) -> ProfileSpec {
        ProfileSpec {
            start: [0.0; 6],
            target: Target::Constant(target),
            ramp: 1.0,
            hold: 2.0,
            release: 0.5,
            rate_hz: 200.0,
        }
    }

    fn run(p: &mut Profile) -> Vec<Setpoint> {
        let mut out = Vec::new();
        let mut k = 0;
        while let Some(sp) = p.next(k) {
            out.push(sp);
            k += 1;
        }
        out
    }

    const TARGET: [f64; 6] = [10.0, 480.0, 250.0, 0.0, 33.0, 499.0];

    #[test]
    fn smoothstep_has_the_documented_shape() {
        assert_eq!(
            (smoothstep(0.0), smoothstep(1.0), smoothstep(0.5)),
            (0.0, 1.0, 0.5)
        );
        assert_eq!((smoothstep(-3.0), smoothstep(7.0)), (0.0, 1.0));
        // Peak slope 15/8 at ½, by central differences.
        let h = 1e-6;
        let slope = |u: f64| (smoothstep(u + h) - smoothstep(u - h)) / (2.0 * h);
        assert!((slope(0.5) - PEAK_SLOPE).abs() < 1e-6);
        for i in 1..100 {
            assert!(slope(i as f64 / 100.0) <= PEAK_SLOPE + 1e-6);
        }
        // Zero slope and curvature at the ends (no step in rate or acceleration).
        assert!(slope(h) < 1e-9 && slope(1.0 - h) < 1e-9);
    }

    #[test]
    fn ramp_hold_release_is_continuous_slew_limited_and_ends_safe() {
        let l = limits(1000.0);
        let mut p = Profile::new(l, &spec(TARGET)).unwrap();
        let frames = run(&mut p);
        let dt = 1.0 / 200.0;
        assert_eq!(frames.len() as u64, p.frame_count());
        assert_eq!(frames[0].tension, [0.0; 6]);
        assert_eq!(frames[0].phase, Phase::Ramp);
        let last = frames.last().unwrap();
        assert_eq!((last.phase, last.tension), (Phase::Safe, [0.0; 6]));
        assert!(last.t >= p.duration());
        for w in frames.windows(2) {
            assert_eq!(w[1].k, w[0].k + 1);
            for j in 0..6 {
                assert!((w[1].tension[j] - w[0].tension[j]).abs() <= 1000.0 * dt * (1.0 + 1e-9));
            }
        }
        // The second guard never had to bite on a well-formed profile.
        assert!(frames.iter().all(|f| !f.limited));
        // Hold frames are the target exactly; phases come in order.
        let holds: Vec<_> = frames.iter().filter(|f| f.phase == Phase::Hold).collect();
        assert!(!holds.is_empty());
        assert!(holds.iter().all(|f| f.tension == TARGET));
        let order = |p: Phase| p.code();
        assert!(
            frames
                .windows(2)
                .all(|w| order(w[0].phase) <= order(w[1].phase))
        );
        // Ramp is 1 s (slew 1000 N/s suffices for 499 N in 1 s: 15/8·499 = 936 N/s).
        assert_eq!(p.ramp(), 1.0);
        assert_eq!(
            frames.iter().filter(|f| f.phase == Phase::Ramp).count(),
            200
        );
    }

    #[test]
    fn the_ramp_never_starts_with_a_step() {
        // The first step is the smoothstep's u³ tail: 10 (dt/T)³ Δ.
        let mut p = Profile::new(limits(1000.0), &spec(TARGET)).unwrap();
        let f = run(&mut p);
        let u = 1.0 / (200.0 * p.ramp());
        for (j, target) in TARGET.iter().enumerate() {
            let step = (f[1].tension[j] - f[0].tension[j]).abs();
            assert!(
                step <= 10.0 * u.powi(3) * target * 1.0001,
                "m{}: {step}",
                j + 1
            );
        }
        // Second differences stay within the smoothstep's peak curvature
        // 10/√3 Δ/T² (a bounded acceleration of the set-point).
        let dt = 1.0 / 200.0;
        for w in f.windows(3).filter(|w| w[2].phase == Phase::Ramp) {
            for (j, target) in TARGET.iter().enumerate() {
                let acc = (w[2].tension[j] - 2.0 * w[1].tension[j] + w[0].tension[j]) / (dt * dt);
                assert!(acc.abs() <= 10.0 / 3f64.sqrt() * target / (p.ramp() * p.ramp()) * 1.01);
            }
        }
    }

    #[test]
    fn blends_are_lengthened_to_respect_the_slew_limit() {
        let mut s = spec([500.0; 6]);
        s.ramp = 0.0;
        s.release = 0.01;
        let p = Profile::new(limits(100.0), &s).unwrap();
        // 15/8 · 500 / 100 = 9.375 s.
        assert!((p.ramp() - 9.375).abs() < 1e-4 && p.ramp() >= 9.375);
        assert!((p.release() - 9.375).abs() < 1e-4);
        let mut p = p;
        let f = run(&mut p);
        for w in f.windows(2) {
            for j in 0..6 {
                assert!((w[1].tension[j] - w[0].tension[j]).abs() <= 100.0 / 200.0 * (1.0 + 1e-9));
            }
        }
        let limited: Vec<_> = f.iter().filter(|f| f.limited).collect();
        assert!(limited.is_empty(), "{limited:?}");
    }

    #[test]
    fn frame_count_is_duration_times_rate_plus_the_final_frame() {
        for (rate, ramp, hold, release) in [
            (1000.0, 0.5, 1.0, 0.5),
            (333.0, 0.3, 0.7, 0.2),
            (50.0, 0.0, 0.0, 0.0),
            (7.0, 1.0, 0.01, 1.0),
        ] {
            let s = ProfileSpec {
                start: [0.0; 6],
                target: Target::Constant([1.0; 6]),
                ramp,
                hold,
                release,
                rate_hz: rate,
            };
            let mut p = Profile::new(limits(1000.0), &s).unwrap();
            let n = p.frame_count();
            let d = p.duration();
            assert_eq!(
                n,
                (d * rate - 1e-9).ceil() as u64 + 1,
                "rate {rate}, duration {d}"
            );
            assert_eq!(run(&mut p).len() as u64, n);
        }
    }

    #[test]
    fn hostile_requests_are_refused_with_the_culprit() {
        let l = limits(1000.0);
        let mut t = TARGET;
        t[4] = f64::NAN;
        assert!(matches!(
            Profile::new(l, &spec(t)),
            Err(ProfileError::Limit(LimitError::OutOfRange {
                what: "target",
                muscle: 4,
                ..
            }))
        ));
        t[4] = 500.1;
        assert!(matches!(
            Profile::new(l, &spec(t)),
            Err(ProfileError::Limit(LimitError::OutOfRange {
                what: "target",
                muscle: 4,
                ..
            }))
        ));
        t[4] = -1.0;
        assert!(Profile::new(l, &spec(t)).is_err());
        let mut s = spec(TARGET);
        s.rate_hz = 1000.5;
        assert!(matches!(
            Profile::new(l, &s),
            Err(ProfileError::OutOfRange {
                what: "rate_hz",
                ..
            })
        ));
        s.rate_hz = f64::NAN;
        assert!(matches!(
            Profile::new(l, &s),
            Err(ProfileError::NotFinite { what: "rate_hz" })
        ));
        let mut s = spec(TARGET);
        s.hold = -1.0;
        assert!(matches!(
            Profile::new(l, &s),
            Err(ProfileError::OutOfRange { what: "hold", .. })
        ));
        s.hold = f64::INFINITY;
        assert!(matches!(
            Profile::new(l, &s),
            Err(ProfileError::NotFinite { what: "hold" })
        ));
        let mut s = spec(TARGET);
        s.start[0] = 600.0;
        assert!(matches!(
            Profile::new(l, &s),
            Err(ProfileError::Limit(LimitError::OutOfRange {
                what: "setpoint",
                ..
            }))
        ));
        // A slew so slow that the blends exceed the longest execution.
        let s = spec([500.0; 6]);
        assert!(matches!(
            Profile::new(limits(0.1), &s),
            Err(ProfileError::OutOfRange {
                what: "duration",
                ..
            })
        ));
    }

    #[test]
    fn stop_releases_smoothly_from_where_it_is() {
        let l = limits(1000.0);
        let mut p = Profile::new(l, &spec(TARGET)).unwrap();
        let mut frames = Vec::new();
        for k in 0..300 {
            frames.push(p.next(k).unwrap()); // 1.5 s: into the hold
        }
        assert_eq!(frames.last().unwrap().phase, Phase::Hold);
        assert!(p.stop(0.2));
        assert!((p.release() - 0.2).abs() < 1e-12 || p.release() > 0.2);
        assert!((p.hold() - 0.495).abs() < 1e-9, "{}", p.hold());
        let mut k = 300;
        while let Some(sp) = p.next(k) {
            frames.push(sp);
            k += 1;
        }
        let tail = &frames[300..];
        assert!(
            tail[..tail.len() - 1]
                .iter()
                .all(|f| f.phase == Phase::Release)
        );
        assert_eq!(tail.last().unwrap().phase, Phase::Safe);
        for w in frames.windows(2) {
            for j in 0..6 {
                assert!((w[1].tension[j] - w[0].tension[j]).abs() <= 1000.0 / 200.0 * (1.0 + 1e-9));
            }
        }
        // 15/8 · 499 / 1000 = 0.936 s ≥ 0.2 s requested.
        assert!((p.release() - 15.0 / 8.0 * 499.0 / 1000.0).abs() < 1e-5);
        // Stopping again (releasing or finished) changes nothing.
        assert!(!p.stop(0.0));
    }

    #[test]
    fn skipped_ticks_carry_the_setpoint_of_their_own_time() {
        let mut p = Profile::new(limits(1000.0), &spec(TARGET)).unwrap();
        p.next(0).unwrap();
        // Half-way through the 1 s ramp: the smoothstep is at ½.
        let b = p.next(100).unwrap();
        assert_eq!(b.phase, Phase::Ramp);
        for (b, target) in b.tension.iter().zip(TARGET) {
            assert!((b - target / 2.0).abs() < 1e-9);
        }
        // Straight past the end: the safe frame, then nothing.
        let c = p.next(10_000).unwrap();
        assert_eq!((c.phase, c.tension), (Phase::Safe, [0.0; 6]));
        assert!(p.next(10_001).is_none() && p.is_finished());
        // Ticks never go backwards.
        let mut p = Profile::new(limits(1000.0), &spec(TARGET)).unwrap();
        p.next(5);
        assert_eq!(p.next(2).unwrap().k, 6);
    }

    /// 40 → 100 N on m2 over 0.3 s (200 N/s), m5 from 20 N down to 5 N,
    /// the rest at 0, ending at T = 0.3 s on its terminal tension.
    fn tracking_command() -> TensionCommand {
        use nalgebra::Vector6;
        TensionCommand {
            t: vec![0.0, 0.1, 0.2, 0.3],
            tension: vec![
                Vector6::new(0.0, 40.0, 0.0, 0.0, 20.0, 0.0),
                Vector6::new(0.0, 60.0, 0.0, 0.0, 15.0, 0.0),
                Vector6::new(0.0, 80.0, 0.0, 0.0, 10.0, 0.0),
                Vector6::new(0.0, 100.0, 0.0, 0.0, 5.0, 0.0),
            ],
            terminal: Vector6::new(0.0, 100.0, 0.0, 0.0, 5.0, 0.0),
        }
    }

    fn tracking_spec(command: TensionCommand) -> ProfileSpec {
        ProfileSpec {
            target: Target::Command(command),
            ..spec(TARGET)
        }
    }

    #[test]
    fn a_command_is_streamed_resampled_after_the_ramp_then_its_terminal_held() {
        let c = tracking_command();
        let mut p = Profile::new(limits(1000.0), &tracking_spec(c.clone())).unwrap();
        // The 1 s ramp suffices (15/8 · 40 N ≪ 1000 N/s) and is whole ticks.
        assert_eq!(
            (p.ramp(), p.command_duration(), p.hold()),
            (1.0, Some(0.3), 2.0)
        );
        let frames = run(&mut p);
        assert_eq!(frames.len() as u64, p.frame_count());
        let k0 = 200;
        assert!(frames[..k0].iter().all(|f| f.phase == Phase::Ramp));
        // Frame k0 + n is command.at(n / rate), bit for bit, through the
        // command and the hold of its terminal tension.
        let held: Vec<_> = frames.iter().filter(|f| f.phase == Phase::Hold).collect();
        assert_eq!(held[0].k, k0 as u64);
        assert!(held.windows(2).all(|w| w[1].k == w[0].k + 1) && held.len() >= 460);
        for f in &held {
            let n = f.k - k0 as u64;
            let want: [f64; 6] = c.at(n as f64 / 200.0).into();
            assert_eq!(f.tension, want, "tick {}", f.k);
        }
        assert_eq!(held[0].tension, [0.0, 40.0, 0.0, 0.0, 20.0, 0.0]);
        assert_eq!(held[60].tension, [0.0, 100.0, 0.0, 0.0, 5.0, 0.0]);
        // Continuous into the command, never limited, released to safe.
        assert!(frames.iter().all(|f| !f.limited));
        for w in frames.windows(2) {
            for j in 0..6 {
                assert!((w[1].tension[j] - w[0].tension[j]).abs() <= 1000.0 / 200.0);
            }
        }
        let last = frames.last().unwrap();
        assert_eq!((last.phase, last.tension), (Phase::Safe, [0.0; 6]));
        assert!((p.duration() - (1.0 + 0.3 + 2.0 + p.release())).abs() < 1e-12);
    }

    #[test]
    fn without_a_hold_the_tick_at_t_still_carries_the_last_instant() {
        // 1 s + 0.3 s rounds to the time of tick 260 itself, where the
        // release would start; the tick at T is the command's, the step to
        // the terminal tension comes on the next one.
        let mut c = tracking_command();
        c.terminal[1] = 101.0;
        let mut s = tracking_spec(c);
        s.hold = 0.0;
        let mut p = Profile::new(limits(1000.0), &s).unwrap();
        let frames = run(&mut p);
        let at_t = &frames[260];
        assert_eq!((at_t.phase, at_t.tension[1]), (Phase::Hold, 100.0));
        let after = &frames[261];
        assert_eq!(after.phase, Phase::Release);
        assert!((after.tension[1] - 101.0).abs() < 1e-3, "{after:?}");
        assert!(frames.iter().all(|f| !f.limited));
    }

    #[test]
    fn a_command_starts_on_a_tick_and_ramps_from_the_rigs_setpoint() {
        // A slew-lengthened ramp of 15/8 · 40 / 250 = 0.3 s, rounded up to
        // a whole tick at 200 Hz.
        let mut s = tracking_spec(tracking_command());
        s.ramp = 0.0;
        s.start = [0.0, 0.0, 0.0, 0.0, 20.0, 0.0];
        let mut p = Profile::new(limits(250.0), &s).unwrap();
        let need = 15.0 / 8.0 * 40.0 / 250.0 * SLEW_MARGIN;
        assert!(
            p.ramp() >= need && p.ramp() < need + 1.0 / 200.0,
            "{}",
            p.ramp()
        );
        assert_eq!(p.ramp() * 200.0, (p.ramp() * 200.0).round());
        let frames = run(&mut p);
        assert_eq!(frames[0].tension, s.start);
        let first = frames.iter().find(|f| f.phase == Phase::Hold).unwrap();
        assert_eq!(first.t, p.ramp());
        assert_eq!(first.tension, [0.0, 40.0, 0.0, 0.0, 20.0, 0.0]);
        assert!(frames.iter().all(|f| !f.limited));
    }

    #[test]
    fn a_command_the_limits_cannot_follow_is_refused_not_smoothed() {
        // 200 N/s on m2 under a 150 N/s limit.
        let e = Profile::new(limits(150.0), &tracking_spec(tracking_command())).unwrap_err();
        assert!(
            matches!(&e, ProfileError::Command(CommandError::Slew { field, muscle: 1, .. }) if field == "command.tension[1]"),
            "{e:?}"
        );
        let mut c = tracking_command();
        c.terminal[0] = 600.0;
        assert!(matches!(
            Profile::new(limits(1000.0), &tracking_spec(c)),
            Err(ProfileError::Command(CommandError::Limit { .. }))
        ));
        // The rate is checked before the command is resampled at it.
        let mut s = tracking_spec(tracking_command());
        s.rate_hz = 0.0;
        assert!(matches!(
            Profile::new(limits(1000.0), &s),
            Err(ProfileError::OutOfRange {
                what: "rate_hz",
                ..
            })
        ));
    }

    #[test]
    fn stop_during_a_command_releases_from_where_it_is() {
        let mut p = Profile::new(limits(1000.0), &tracking_spec(tracking_command())).unwrap();
        // 1 s of ramp, then 0.15 s into the command.
        let frames: Vec<_> = (0..=230).map(|k| p.next(k).unwrap()).collect();
        let at = frames.last().unwrap().tension;
        assert_eq!(at[1], 70.0);
        assert!(p.stop(0.2));
        assert!((p.command_duration().unwrap() - 0.15).abs() < 1e-12);
        assert_eq!(p.hold(), 0.0);
        let mut k = 231;
        let mut tail = Vec::new();
        while let Some(sp) = p.next(k) {
            tail.push(sp);
            k += 1;
        }
        assert!(
            tail[..tail.len() - 1]
                .iter()
                .all(|f| f.phase == Phase::Release)
        );
        assert!(tail.iter().all(|f| !f.limited && f.tension[1] <= at[1]));
        assert_eq!(tail.last().unwrap().tension, [0.0; 6]);
    }

    proptest! {
        #![proptest_config(ProptestConfig {
            // A fixed seed: every run draws the same cases, so a failure
            // reproduces and a pass means the same thing each time.
            rng_seed: RngSeed::Fixed(0x7072_6f66),
            ..ProptestConfig::with_cases(64)
        })]
        /// Any admissible start and target, any rate and durations, any
        /// pattern of skipped ticks: every set-point is within the limits
        /// and moves at most slew·Δt; the last one is the safe set-point.
        #[test]
        fn every_setpoint_is_bounded_and_slew_limited(
            start in proptest::array::uniform6(0.0..500.0f64),
            target in proptest::array::uniform6(0.0..500.0f64),
            rate in 1.0..1000.0f64,
            ramp in 0.0..2.0f64,
            hold in 0.0..1.0f64,
            slew in 100.0..5000.0f64,
            skips in proptest::collection::vec(1u64..5, 1..64),
            stop_at in proptest::option::of(0usize..3000),
        ) {
            let l = limits(slew);
            let s = ProfileSpec { start, target: Target::Constant(target), ramp, hold, release: ramp, rate_hz: rate };
            let mut p = Profile::new(l, &s).unwrap();
            let mut k = 0;
            let mut prev: Option<Setpoint> = None;
            let mut i = 0;
            while let Some(sp) = p.next(k) {
                for j in 0..6 {
                    prop_assert!(sp.tension[j].is_finite() && (0.0..=500.0).contains(&sp.tension[j]));
                    if let Some(pr) = prev {
                        prop_assert!((sp.tension[j] - pr.tension[j]).abs() <= slew * (sp.t - pr.t) * (1.0 + 1e-9) + 1e-9);
                    }
                }
                if Some(i) == stop_at { p.stop(0.1); }
                prev = Some(sp);
                k += skips[i % skips.len()];
                i += 1;
                prop_assert!(i < 10_000_000);
            }
            let last = prev.unwrap();
            prop_assert_eq!(last.phase, Phase::Safe);
            prop_assert_eq!(last.tension, [0.0; 6]);
        }
    }
}
