//! A tracking command as the bridge streams it: the checks it must pass
//! before a rig sees any of it.
//!
//! A tracking plan's command (`core`'s [`TensionCommand`]) is linear in
//! time between its instants and steps to its terminal tension at the last
//! instant `T`. The bridge streams it resampled at the execution's rate,
//! frame `n` of the command being `command.at(n / rate_hz)`, so the rig
//! sees exactly the tension the planner's simulation integrated, sampled.
//! Unlike a constant target, which the profile reaches by a blend of its
//! own choosing, the command's own changes *are* the plan: a command that
//! would change a muscle faster than the slew limit between two frames (the
//! step at `T` included, which happens within one frame) is refused, never
//! smoothed, since smoothing it would silently run a different plan. So is
//! one with a value outside the rig's limits, a non-finite number, or a
//! malformed shape.

use musculoplan_api::bridge::ExecutionCommand;

use super::safety::{LimitError, Limits, SLEW_MARGIN};
use crate::error::ErrorCode;
use crate::planner::MAX_ARRIVAL_TIME;
use crate::tracking::TensionCommand;

/// A command the bridge refuses to stream. `field` is the path of the
/// culprit in an execution request (`command.tension[12]`,
/// `command.terminal`, ...).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum CommandError {
    /// Too few instants, lengths that differ, instants that do not start
    /// at 0 or do not increase.
    #[error("{field}: {reason}")]
    Shape {
        /// The culprit.
        field: String,
        /// What is wrong.
        reason: String,
    },
    /// A number is NaN or infinite.
    #[error("{field} is not a finite number")]
    NotFinite {
        /// The culprit, down to the number (`command.tension[3][1]`).
        field: String,
    },
    /// The command lasts longer than the longest arrival time a plan has.
    #[error("{field}: the command lasts {value} s, longer than {MAX_ARRIVAL_TIME} s")]
    TooLong {
        /// `command.t[K]`, the last instant.
        field: String,
        /// `T` \[s\].
        value: f64,
    },
    /// A value is outside the rig's limits.
    #[error("{field}: {source}")]
    Limit {
        /// The culprit.
        field: String,
        /// Which muscle, and the limits.
        source: LimitError,
    },
    /// Two consecutive frames of the resampled command differ by more than
    /// the slew limit allows.
    #[error(
        "{field}: m{} would change at {need:.1} N/s between the command's frames at t = {from} s and {to} s ({rate_hz} Hz), above the execution's slew limit of {limit:.1} N/s; refused rather than smoothed",
        muscle + 1
    )]
    Slew {
        /// `command.tension[k]` (the instant ending the segment of the
        /// later frame) or `command.terminal` (the step at `T`).
        field: String,
        /// 0-based muscle index.
        muscle: usize,
        /// The rate the command needs \[N/s\].
        need: f64,
        /// The execution's slew limit \[N/s\].
        limit: f64,
        /// Command time of the earlier frame \[s\].
        from: f64,
        /// Command time of the later frame \[s\].
        to: f64,
        /// The frame rate \[Hz\].
        rate_hz: f64,
    },
}

impl CommandError {
    /// The request field at fault.
    pub fn field(&self) -> &str {
        match self {
            CommandError::Shape { field, .. }
            | CommandError::NotFinite { field }
            | CommandError::TooLong { field, .. }
            | CommandError::Limit { field, .. }
            | CommandError::Slew { field, .. } => field,
        }
    }

    /// The class of the error (`error.code` of its body).
    pub fn code(&self) -> ErrorCode {
        match self {
            CommandError::Shape { .. } => ErrorCode::InvalidRequest,
            CommandError::NotFinite { .. } => ErrorCode::NotFinite,
            CommandError::TooLong { .. }
            | CommandError::Limit { .. }
            | CommandError::Slew { .. } => ErrorCode::OutOfRange,
        }
    }
}

fn shape(field: impl Into<String>, reason: String) -> CommandError {
    CommandError::Shape {
        field: field.into(),
        reason,
    }
}

fn finite(field: &str, values: &[f64]) -> Result<(), CommandError> {
    match values.iter().position(|v| !v.is_finite()) {
        None => Ok(()),
        Some(j) => Err(CommandError::NotFinite {
            field: format!("{field}[{j}]"),
        }),
    }
}

/// The command of an execution request, as the planner's type. The
/// residual, which the bridge does not stream, must still have one finite
/// value per instant: a mismatch means a mangled command. Everything else
/// is checked by [`check`] (through the profile) against the rig.
pub fn from_wire(c: &ExecutionCommand) -> Result<TensionCommand, CommandError> {
    if let Some(residual) = &c.residual {
        if residual.len() != c.t.len() {
            return Err(shape(
                "command.residual",
                format!("has {} values for {} instants", residual.len(), c.t.len()),
            ));
        }
        finite("command.residual", residual)?;
    }
    Ok(TensionCommand::from_arrays(&c.t, &c.tension, &c.terminal))
}

/// Checks that `c` can be streamed at `rate_hz` within `limits` as it is:
/// at least two instants, one tension per instant, `t[0] = 0`, strictly
/// increasing, `T` ≤ the longest arrival time; every value finite and
/// within the limits; and no muscle faster than the slew limit between
/// consecutive frames `command.at(n / rate_hz)`, up to the first frame past
/// `T` (the step to the terminal tension). `rate_hz` must be valid.
pub fn check(c: &TensionCommand, limits: &Limits, rate_hz: f64) -> Result<(), CommandError> {
    let n = c.t.len();
    if n < 2 {
        return Err(shape(
            "command.t",
            format!("needs at least two instants (0 and T), got {n}"),
        ));
    }
    if c.tension.len() != n {
        return Err(shape(
            "command.tension",
            format!("has {} values for {n} instants", c.tension.len()),
        ));
    }
    finite("command.t", &c.t)?;
    if c.t[0] != 0.0 {
        return Err(shape(
            "command.t[0]",
            format!(
                "must be 0 (the command starts where the ramp ends), got {}",
                c.t[0]
            ),
        ));
    }
    if let Some(k) = (1..n).find(|&k| c.t[k] <= c.t[k - 1]) {
        return Err(shape(
            format!("command.t[{k}]"),
            format!(
                "{} s does not come after t[{}] = {} s: instants must increase",
                c.t[k],
                k - 1,
                c.t[k - 1]
            ),
        ));
    }
    if c.arrival() > MAX_ARRIVAL_TIME {
        return Err(CommandError::TooLong {
            field: format!("command.t[{}]", n - 1),
            value: c.arrival(),
        });
    }
    let values = c
        .tension
        .iter()
        .enumerate()
        .map(|(k, x)| (format!("command.tension[{k}]"), x))
        .chain(std::iter::once((
            "command.terminal".to_string(),
            &c.terminal,
        )));
    for (field, x) in values {
        let x: [f64; 6] = (*x).into();
        finite(&field, &x)?;
        limits
            .check("tension", &x)
            .map_err(|source| CommandError::Limit {
                field: field.clone(),
                source,
            })?;
    }
    slew(c, limits.slew(), rate_hz)
}

/// The last frame `n` of a command resampled at `rate_hz` whose time
/// `n / rate_hz` is at or before its end `arrival`: the next frame is the
/// first of the terminal tension.
pub(super) fn last_frame(arrival: f64, rate_hz: f64) -> u64 {
    let mut n = (arrival * rate_hz).floor().max(0.0) as u64;
    while n > 0 && n as f64 / rate_hz > arrival {
        n -= 1;
    }
    while (n + 1) as f64 / rate_hz <= arrival {
        n += 1;
    }
    n
}

/// The slew of the resampled command: what the profile's limiter would
/// have to cut, with the profile's own margin so that it never does.
fn slew(c: &TensionCommand, limit: f64, rate_hz: f64) -> Result<(), CommandError> {
    let last = last_frame(c.arrival(), rate_hz);
    let max_step = limit / rate_hz / SLEW_MARGIN;
    let mut before = c.at(0.0);
    for frame in 1..=last + 1 {
        let (from, to) = ((frame - 1) as f64 / rate_hz, frame as f64 / rate_hz);
        let now = c.at(to);
        if let Some(muscle) = (0..6).find(|&j| (now[j] - before[j]).abs() > max_step) {
            let field = if frame > last {
                "command.terminal".to_string()
            } else {
                format!("command.tension[{}]", c.t.partition_point(|&t| t < to))
            };
            return Err(CommandError::Slew {
                field,
                muscle,
                need: (now[muscle] - before[muscle]).abs() * rate_hz,
                limit,
                from,
                to,
                rate_hz,
            });
        }
        before = now;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use musculoplan_api::bridge::{Interpolation, RigLimits};
    use nalgebra::Vector6;

    fn limits(slew: f64) -> Limits {
        Limits::new(RigLimits {
            v_min: [0.0; 6],
            v_max: [200.0; 6],
            slew,
            safe: [0.0; 6],
        })
        .unwrap()
    }

    /// 0 → 10 N over 0.1 s on every muscle (100 N/s), then 10 → 20 N over
    /// 0.1 s (100 N/s), terminal 20 N: no step at T.
    fn command() -> TensionCommand {
        TensionCommand {
            t: vec![0.0, 0.1, 0.2],
            tension: vec![
                Vector6::repeat(0.0),
                Vector6::repeat(10.0),
                Vector6::repeat(20.0),
            ],
            terminal: Vector6::repeat(20.0),
        }
    }

    fn field(r: Result<(), CommandError>) -> (String, ErrorCode) {
        let e = r.unwrap_err();
        (e.field().to_string(), e.code())
    }

    #[test]
    fn a_command_within_the_limits_passes() {
        assert_eq!(check(&command(), &limits(100.5), 500.0), Ok(()));
        // 100 N/s is the command's own rate whatever the frame rate.
        assert_eq!(check(&command(), &limits(100.5), 40.0), Ok(()));
    }

    #[test]
    fn the_last_frame_is_the_last_at_or_before_t() {
        for (arrival, rate, last) in [
            (0.2, 500.0, 100),
            (0.2005, 500.0, 100),
            (0.3, 200.0, 60),
            (0.7, 1000.0, 700),
            (1.0, 3.0, 3),
            (0.01, 40.0, 0),
        ] {
            let n = last_frame(arrival, rate);
            assert_eq!(n, last, "T = {arrival} s at {rate} Hz");
            assert!(n as f64 / rate <= arrival && (n + 1) as f64 / rate > arrival);
        }
    }

    #[test]
    fn a_command_faster_than_the_slew_limit_is_refused_naming_the_instant() {
        let e = check(&command(), &limits(99.0), 500.0).unwrap_err();
        let CommandError::Slew {
            field,
            muscle,
            need,
            limit,
            from,
            to,
            ..
        } = &e
        else {
            panic!("{e:?}")
        };
        // The first frame pair already lies in the segment ending at t[1].
        assert_eq!(
            (field.as_str(), *muscle, *from, *to),
            ("command.tension[1]", 0, 0.0, 0.002)
        );
        assert!((need - 100.0).abs() < 1e-9 && *limit == 99.0, "{e}");
        assert_eq!(e.code(), ErrorCode::OutOfRange);
        assert!(e.to_string().contains("100.0 N/s"), "{e}");
        // Only the second segment too fast: named by its end instant.
        let mut c = command();
        c.tension[2] = Vector6::new(10.0, 10.0, 10.0, 10.0, 40.0, 10.0);
        c.terminal = c.tension[2];
        let e = check(&c, &limits(150.0), 500.0).unwrap_err();
        assert!(
            matches!(&e, CommandError::Slew { field, muscle: 4, .. } if field == "command.tension[2]"),
            "{e:?}"
        );
    }

    #[test]
    fn the_step_to_the_terminal_tension_happens_within_one_frame() {
        // A 1 N step at T: 500 N/s at 500 Hz, 50 N/s at 50 Hz.
        let mut c = command();
        c.terminal[2] = 21.0;
        let e = check(&c, &limits(300.0), 500.0).unwrap_err();
        assert!(
            matches!(&e, CommandError::Slew { field, muscle: 2, need, .. }
                if field == "command.terminal" && (need - 500.0).abs() < 1e-6),
            "{e:?}"
        );
        assert_eq!(check(&c, &limits(300.0), 50.0), Ok(()));
        // T off the frame grid: the frame pair straddling T holds the step.
        let mut c = command();
        c.t[2] = 0.2005;
        c.terminal[2] = 21.0;
        assert_eq!(
            field(check(&c, &limits(300.0), 500.0)),
            ("command.terminal".into(), ErrorCode::OutOfRange)
        );
    }

    #[test]
    fn malformed_or_out_of_range_commands_are_refused_naming_the_field() {
        let l = limits(1000.0);
        let edited = |edit: &dyn Fn(&mut TensionCommand)| {
            let mut c = command();
            edit(&mut c);
            c
        };
        let cases = [
            (
                edited(&|c| c.t.truncate(1)),
                "command.t",
                ErrorCode::InvalidRequest,
            ),
            (
                edited(&|c| {
                    c.tension.pop();
                }),
                "command.tension",
                ErrorCode::InvalidRequest,
            ),
            (
                edited(&|c| c.t[0] = 0.01),
                "command.t[0]",
                ErrorCode::InvalidRequest,
            ),
            (
                edited(&|c| c.t[2] = 0.1),
                "command.t[2]",
                ErrorCode::InvalidRequest,
            ),
            (
                edited(&|c| c.t[1] = f64::NAN),
                "command.t[1]",
                ErrorCode::NotFinite,
            ),
            (
                edited(&|c| c.t[2] = 61.0),
                "command.t[2]",
                ErrorCode::OutOfRange,
            ),
            (
                edited(&|c| c.tension[1][3] = f64::INFINITY),
                "command.tension[1][3]",
                ErrorCode::NotFinite,
            ),
            (
                edited(&|c| c.tension[1][3] = 200.5),
                "command.tension[1]",
                ErrorCode::OutOfRange,
            ),
            (
                edited(&|c| c.tension[0][0] = -0.5),
                "command.tension[0]",
                ErrorCode::OutOfRange,
            ),
            (
                edited(&|c| c.terminal[5] = f64::NAN),
                "command.terminal[5]",
                ErrorCode::NotFinite,
            ),
            (
                edited(&|c| c.terminal[5] = 250.0),
                "command.terminal",
                ErrorCode::OutOfRange,
            ),
        ];
        for (c, want, code) in cases {
            assert_eq!(
                field(check(&c, &l, 500.0)),
                (want.to_string(), code),
                "{c:?}"
            );
        }
        let e = {
            let mut c = command();
            c.tension[1][3] = 200.5;
            check(&c, &l, 500.0).unwrap_err()
        };
        assert!(
            e.to_string().contains("m4") && e.to_string().contains("200.5"),
            "{e}"
        );
    }

    #[test]
    fn the_wire_command_is_the_planners_with_a_checked_residual() {
        let c = command();
        let wire = ExecutionCommand {
            t: c.t.clone(),
            tension: c.tension.iter().map(|x| (*x).into()).collect(),
            hold: Interpolation::Linear,
            terminal: c.terminal.into(),
            residual: Some(vec![0.0; 3]),
        };
        assert_eq!(from_wire(&wire), Ok(c));
        let short = ExecutionCommand {
            residual: Some(vec![0.0; 2]),
            ..wire.clone()
        };
        assert_eq!(from_wire(&short).unwrap_err().field(), "command.residual");
        let nan = ExecutionCommand {
            residual: Some(vec![0.0, f64::NAN, 0.0]),
            ..wire
        };
        assert_eq!(
            from_wire(&nan).unwrap_err(),
            CommandError::NotFinite {
                field: "command.residual[1]".into()
            }
        );
    }
}
