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
mod tests;
