//! Path metrics of a simulated point-to-point movement (docs/model.md §15).
//!
//! The paper judges its shaped input by the end-point path: whether it
//! converges to the goal `x_f` (Eqs. 10–14 guarantee it only for a stable
//! equilibrium), how long it takes to enter and stay in the 5% band (the
//! "5% settling time" used to match Eq. (28) to the shaped input), and how far
//! the path bulges away from the straight segment `x_0 → x_f` that the desired
//! trajectory of Eq. (22) follows. These are computed here from sampled end
//! points alone, so they apply equally to a simulation and to a measured run.

use nalgebra::Vector2;
use thiserror::Error;

/// Fraction of the start–goal distance that defines the settling band.
pub const SETTLING_FRACTION: f64 = 0.05;

/// Metrics of one sampled end-point path.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PathMetrics {
    /// `|x(t_end) − x_f|` \[m\].
    pub final_error: f64,
    /// First sample time from which `|x − x_f| ≤ band` holds at every later
    /// sample \[s\], with `band = 0.05·|x_f − x_0|` (or, when `x_0 = x_f`, the
    /// convergence tolerance, since a zero-width band cannot be met by a
    /// numerically computed path). `None` when the last sample is outside the
    /// band. A path that is inside from the first sample settles at `t[0]`.
    pub settling_time: Option<f64>,
    /// Largest distance from a sample to the straight segment `x_0 → x_f` \[m\]
    /// (point-to-segment distance: overshooting past `x_f` along the line
    /// counts as deviation).
    pub max_deviation: f64,
    /// RMS over samples of `|x(t_i) − x_d(t_i)|` \[m\], `x_d` the caller's
    /// desired path (Eq. (22), held at `x_f` after `T`).
    pub rms_path_error: f64,
    /// `final_error ≤ tolerance` and the path settled.
    pub converged: bool,
}

/// Why path metrics could not be computed.
#[derive(Debug, Clone, Copy, PartialEq, Error)]
#[non_exhaustive]
pub enum MetricsError {
    /// No samples.
    #[error("the path has no samples")]
    Empty,
    /// Time and position arrays differ in length.
    #[error("{times} sample times but {points} points")]
    LengthMismatch {
        /// Number of sample times.
        times: usize,
        /// Number of points.
        points: usize,
    },
    /// A sample time or point is not finite.
    #[error("sample {index} is not finite")]
    NonFiniteSample {
        /// Index of the sample.
        index: usize,
    },
    /// The desired path returned a non-finite point.
    #[error("desired path is not finite at sample {index} (t = {t} s)")]
    NonFiniteDesired {
        /// Index of the sample.
        index: usize,
        /// Its time \[s\].
        t: f64,
    },
    /// Sample times do not strictly increase.
    #[error("sample time {t} s at index {index} does not exceed the previous {previous} s")]
    TimeNotIncreasing {
        /// Index of the offending sample.
        index: usize,
        /// Its time \[s\].
        t: f64,
        /// The previous sample's time \[s\].
        previous: f64,
    },
    /// Start or goal is not finite.
    #[error("start or goal is not finite")]
    NonFiniteEndpoint,
    /// The convergence tolerance is not finite and non-negative.
    #[error("tolerance {value} m must be finite and >= 0")]
    Tolerance {
        /// Offending tolerance \[m\].
        value: f64,
    },
}

/// Distance from `p` to the segment `a → b` (to `a` itself when `a = b`).
pub fn point_segment_distance(p: Vector2<f64>, a: Vector2<f64>, b: Vector2<f64>) -> f64 {
    Segment::new(a, b).distance(p)
}

/// The segment `a → b` with the per-segment part of
/// [`point_segment_distance`] done once, for the distances of many points.
struct Segment {
    a: Vector2<f64>,
    ab: Vector2<f64>,
    len2: f64,
}

impl Segment {
    fn new(a: Vector2<f64>, b: Vector2<f64>) -> Self {
        let ab = b - a;
        Segment {
            a,
            ab,
            len2: ab.norm_squared(),
        }
    }

    fn distance(&self, p: Vector2<f64>) -> f64 {
        let (a, ab) = (self.a, self.ab);
        if self.len2 == 0.0 {
            return (p - a).norm();
        }
        // Parameter of the orthogonal projection, clamped onto the segment.
        let s = ((p - a).dot(&ab) / self.len2).clamp(0.0, 1.0);
        (p - (a + ab * s)).norm()
    }
}

/// Computes [`PathMetrics`] of the sampled path `x(t)` of a movement from
/// `start` to `goal`, against the desired path `desired(t)`; `tolerance` \[m\]
/// is the final error below which the movement counts as converged (e.g.
/// 1e-3).
pub fn path_metrics(
    t: &[f64],
    x: &[Vector2<f64>],
    start: Vector2<f64>,
    goal: Vector2<f64>,
    desired: impl Fn(f64) -> Vector2<f64>,
    tolerance: f64,
) -> Result<PathMetrics, MetricsError> {
    if t.len() != x.len() {
        return Err(MetricsError::LengthMismatch {
            times: t.len(),
            points: x.len(),
        });
    }
    if t.is_empty() {
        return Err(MetricsError::Empty);
    }
    if !(start.iter().chain(goal.iter()).all(|v| v.is_finite())) {
        return Err(MetricsError::NonFiniteEndpoint);
    }
    if !(tolerance.is_finite() && tolerance >= 0.0) {
        return Err(MetricsError::Tolerance { value: tolerance });
    }

    let distance = (goal - start).norm();
    let band = if distance > 0.0 {
        SETTLING_FRACTION * distance
    } else {
        tolerance
    };

    let segment = Segment::new(start, goal);
    let mut max_deviation: f64 = 0.0;
    let mut sum_sq = 0.0;
    // Index just after the last sample outside the band.
    let mut settle_index = 0;
    for (i, (&ti, xi)) in t.iter().zip(x).enumerate() {
        if !(ti.is_finite() && xi.iter().all(|v| v.is_finite())) {
            return Err(MetricsError::NonFiniteSample { index: i });
        }
        if i > 0 {
            let previous = t[i - 1];
            if ti <= previous {
                return Err(MetricsError::TimeNotIncreasing {
                    index: i,
                    t: ti,
                    previous,
                });
            }
        }
        if (xi - goal).norm() > band {
            settle_index = i + 1;
        }
        max_deviation = max_deviation.max(segment.distance(*xi));
        let xd = desired(ti);
        if !xd.iter().all(|v| v.is_finite()) {
            return Err(MetricsError::NonFiniteDesired { index: i, t: ti });
        }
        sum_sq += (xi - xd).norm_squared();
    }

    let n = t.len();
    let final_error = (x[n - 1] - goal).norm();
    let settling_time = t.get(settle_index).copied();
    Ok(PathMetrics {
        final_error,
        settling_time,
        max_deviation,
        rms_path_error: (sum_sq / n as f64).sqrt(),
        converged: final_error <= tolerance && settling_time.is_some(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    fn v(x: f64, y: f64) -> Vector2<f64> {
        Vector2::new(x, y)
    }

    /// Samples at t = i/64, i = 0..=n (exact binary fractions, so that band
    /// membership is not decided by rounding).
    fn times(n: usize) -> Vec<f64> {
        (0..=n).map(|i| i as f64 / 64.0).collect()
    }

    const START: [f64; 2] = [0.2, 0.4];
    const GOAL: [f64; 2] = [-0.2, 0.2];

    fn start() -> Vector2<f64> {
        v(START[0], START[1])
    }
    fn goal() -> Vector2<f64> {
        v(GOAL[0], GOAL[1])
    }

    #[test]
    fn straight_line_at_constant_speed() {
        // x(t) = start + (goal − start)·t over t ∈ [0, 1], then held.
        let t = times(128);
        let lerp = |s: f64| start() + (goal() - start()) * s.min(1.0);
        let x: Vec<_> = t.iter().map(|&ti| lerp(ti)).collect();
        let m = path_metrics(&t, &x, start(), goal(), lerp, 1e-3).unwrap();
        assert!(m.max_deviation < 1e-15, "{}", m.max_deviation);
        assert!(m.rms_path_error < 1e-15);
        assert!(m.final_error < 1e-15);
        // |x − goal| = (1 − t)·L ≤ 0.05·L first at t = 61/64 (60/64 < 0.95).
        assert_eq!(m.settling_time, Some(61.0 / 64.0));
        assert!(m.converged);
    }

    #[test]
    fn rms_error_of_a_constant_offset_is_the_offset() {
        let t = times(64);
        let desired = |s: f64| start() + (goal() - start()) * s;
        let offset = v(0.003, -0.004);
        let x: Vec<_> = t.iter().map(|&ti| desired(ti) + offset).collect();
        let m = path_metrics(&t, &x, start(), goal(), desired, 1e-3).unwrap();
        assert!((m.rms_path_error - 0.005).abs() < 1e-15);
        // The offset is not parallel to the segment, so it is also a deviation;
        // its perpendicular part is |offset × u| for the unit direction u.
        let u = (goal() - start()).normalize();
        let perp = (offset.x * u.y - offset.y * u.x).abs();
        assert!(m.max_deviation >= perp - 1e-15);
        // Ends 5 mm from the goal: settled (band 22 mm) but not converged.
        assert!((m.final_error - 0.005).abs() < 1e-15);
        assert!(m.settling_time.is_some());
        assert!(!m.converged);
    }

    #[test]
    fn semicircle_deviates_by_its_radius() {
        // Half circle on the diameter start→goal, radius r, traversed at
        // uniform angular speed π rad/s; an odd sample count puts a sample on
        // the apex.
        let centre = (start() + goal()) / 2.0;
        let r = (goal() - start()).norm() / 2.0;
        let phi0 = (start() - centre).y.atan2((start() - centre).x);
        let t = times(64);
        let x: Vec<_> = t
            .iter()
            .map(|&ti| {
                let phi = phi0 + PI * ti;
                centre + v(phi.cos(), phi.sin()) * r
            })
            .collect();
        let m = path_metrics(&t, &x, start(), goal(), |_| goal(), 1e-3).unwrap();
        assert!(
            (m.max_deviation - r).abs() < 1e-12,
            "{} vs {r}",
            m.max_deviation
        );
        assert!(m.final_error < 1e-12);
    }

    #[test]
    fn overshoot_along_the_line_counts_as_deviation() {
        // Points on the line through start and goal but past the goal: zero
        // distance to the line, 0.1 m to the segment.
        let u = (goal() - start()).normalize();
        let x = vec![start(), goal() + u * 0.1, goal()];
        let t = vec![0.0, 1.0, 2.0];
        let m = path_metrics(&t, &x, start(), goal(), |_| goal(), 1e-3).unwrap();
        assert!((m.max_deviation - 0.1).abs() < 1e-15);
        // Past the start too.
        let x = vec![start() - u * 0.07, goal()];
        let m = path_metrics(&t[..2], &x, start(), goal(), |_| goal(), 1e-3).unwrap();
        assert!((m.max_deviation - 0.07).abs() < 1e-15);
    }

    #[test]
    fn settling_time_is_the_last_entry_into_the_band() {
        // Band = 0.05·L. Distances to the goal (as fractions of L) per sample:
        // enter at 3, leave at 5, re-enter at 7 for good.
        let l = (goal() - start()).norm();
        let frac = [1.0, 0.5, 0.2, 0.04, 0.01, 0.08, 0.06, 0.03, 0.0, 0.02];
        let dir = v(0.6, 0.8);
        let x: Vec<_> = frac.iter().map(|&f| goal() + dir * (f * l)).collect();
        let t: Vec<f64> = (0..frac.len()).map(|i| 0.25 * i as f64).collect();
        let m = path_metrics(&t, &x, start(), goal(), |_| goal(), 0.1 * l).unwrap();
        assert_eq!(m.settling_time, Some(1.75));
        assert!(m.converged);
    }

    #[test]
    fn a_path_that_never_settles_has_none() {
        let l = (goal() - start()).norm();
        let dir = v(1.0, 0.0);
        let frac = [1.0, 0.5, 0.03, 0.2];
        let x: Vec<_> = frac.iter().map(|&f| goal() + dir * (f * l)).collect();
        let t = vec![0.0, 1.0, 2.0, 3.0];
        let m = path_metrics(&t, &x, start(), goal(), |_| goal(), 1.0).unwrap();
        assert_eq!(m.settling_time, None);
        // Within the (generous) tolerance but unsettled: not converged.
        assert!(m.final_error <= 1.0);
        assert!(!m.converged);
    }

    #[test]
    fn start_equal_to_goal() {
        let p = v(-0.1, 0.3);
        let t = vec![0.0, 0.5, 1.0];
        // Staying put (to rounding) settles at once.
        let x = vec![p, p + v(1e-12, 0.0), p];
        let m = path_metrics(&t, &x, p, p, |_| p, 1e-3).unwrap();
        assert_eq!(m.settling_time, Some(0.0));
        assert!(m.converged);
        assert!(m.max_deviation < 1e-11);
        // Wandering 2 mm away and back: the band is the tolerance.
        let x = vec![p, p + v(0.002, 0.0), p];
        let m = path_metrics(&t, &x, p, p, |_| p, 1e-3).unwrap();
        assert_eq!(m.settling_time, Some(1.0));
        assert!((m.max_deviation - 0.002).abs() < 1e-15);
    }

    #[test]
    fn single_sample() {
        let m = path_metrics(&[0.0], &[start()], start(), goal(), |_| start(), 1e-3).unwrap();
        assert_eq!(m.settling_time, None);
        assert_eq!(m.rms_path_error, 0.0);
    }

    #[test]
    fn invalid_inputs_are_errors() {
        let s = start();
        let g = goal();
        let d = |_: f64| g;
        assert_eq!(
            path_metrics(&[], &[], s, g, d, 1e-3),
            Err(MetricsError::Empty)
        );
        assert_eq!(
            path_metrics(&[0.0, 1.0], &[s], s, g, d, 1e-3),
            Err(MetricsError::LengthMismatch {
                times: 2,
                points: 1
            })
        );
        assert_eq!(
            path_metrics(&[0.0, 1.0], &[s, v(f64::NAN, 0.0)], s, g, d, 1e-3),
            Err(MetricsError::NonFiniteSample { index: 1 })
        );
        assert_eq!(
            path_metrics(&[0.0, 1.0, 1.0], &[s, g, g], s, g, d, 1e-3),
            Err(MetricsError::TimeNotIncreasing {
                index: 2,
                t: 1.0,
                previous: 1.0
            })
        );
        assert_eq!(
            path_metrics(&[0.0], &[s], v(f64::INFINITY, 0.0), g, d, 1e-3),
            Err(MetricsError::NonFiniteEndpoint)
        );
        assert_eq!(
            path_metrics(&[0.0], &[s], s, g, d, -1.0),
            Err(MetricsError::Tolerance { value: -1.0 })
        );
        assert_eq!(
            path_metrics(
                &[0.0, 2.0],
                &[s, g],
                s,
                g,
                |t| if t > 1.0 { v(f64::NAN, 0.0) } else { g },
                1e-3
            ),
            Err(MetricsError::NonFiniteDesired { index: 1, t: 2.0 })
        );
    }

    #[test]
    fn point_segment_distance_cases() {
        let a = v(0.0, 0.0);
        let b = v(2.0, 0.0);
        assert_eq!(point_segment_distance(v(1.0, 3.0), a, b), 3.0);
        assert_eq!(point_segment_distance(v(5.0, 4.0), a, b), 5.0);
        assert_eq!(point_segment_distance(v(-3.0, -4.0), a, b), 5.0);
        assert_eq!(point_segment_distance(v(3.0, 4.0), a, a), 5.0);
    }
}
