//! Deciding from a rig's pose reports that it has come to rest under a
//! constant tension, and averaging its pose once it has: the measuring step
//! of a calibration run (docs/calibration.md), free of I/O — the readings
//! and the time are passed in.
//!
//! The rig counts as at rest after [`STILL_READINGS`] distinct readings in
//! a row whose joint speed `‖θ̇‖` is below the threshold; the next
//! `samples` readings, all still, are averaged. A reading that moves
//! again starts the count over: a pose averaged across a motion is not a
//! rest pose. When `settle` runs out first, the pose is the mean of the
//! last `samples` readings and is marked not at rest, so that the fit can
//! leave it out rather than treat a moving arm as an equilibrium.

use musculoplan_api::bridge::Telemetry;

/// Still readings in a row before the sampling starts.
pub const STILL_READINGS: u32 = 3;

/// How a pose is measured.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RestSettings {
    /// Joint speed below which a reading is still [rad/s].
    pub rest_speed: f64,
    /// Readings averaged per pose (at least 1).
    pub samples: usize,
    /// Time after reaching the tension at which the pose is taken even
    /// if the rig is not at rest \[s\].
    pub settle: f64,
}

/// A measured pose.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pose {
    /// Mean joint angles \[rad\].
    pub joints: [f64; 2],
    /// Mean end point \[m\].
    pub point: [f64; 2],
    /// Readings averaged.
    pub samples: usize,
    /// Whether every averaged reading was still, after
    /// [`STILL_READINGS`] still ones.
    pub at_rest: bool,
    /// Time of the first averaged reading, from reaching the tension \[s\].
    pub settle_time: f64,
}

/// What the detector says after a poll.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Step {
    /// Keep holding and polling.
    Wait,
    /// The pose is measured.
    Done(Pose),
    /// `settle` ran out and the rig never reported its pose.
    NoReadings,
}

/// The rest detector of one pose.
#[derive(Debug, Clone)]
pub struct RestDetector {
    settings: RestSettings,
    last_t: Option<f64>,
    still: u32,
    /// The readings of the current run, each with the time it was polled;
    /// once the rig is at rest, the averaged ones.
    run: Vec<(f64, Telemetry)>,
    /// The latest readings, at most `samples`, for a pose taken at the
    /// settle time.
    recent: Vec<(f64, Telemetry)>,
}

impl RestDetector {
    /// A detector for one pose.
    pub fn new(settings: RestSettings) -> Self {
        RestDetector {
            settings: RestSettings {
                samples: settings.samples.max(1),
                ..settings
            },
            last_t: None,
            still: 0,
            run: Vec::new(),
            recent: Vec::new(),
        }
    }

    /// The rig's latest report (if it sent one) at `now` seconds after the
    /// tension was reached. A report seen before (the same `t`) is not a
    /// new reading.
    pub fn poll(&mut self, reading: Option<&Telemetry>, now: f64) -> Step {
        if let Some(r) = reading.filter(|r| self.last_t != Some(r.t)) {
            self.last_t = Some(r.t);
            if self.recent.len() == self.settings.samples {
                self.recent.remove(0);
            }
            self.recent.push((now, *r));
            let speed = r.joint_velocity[0].hypot(r.joint_velocity[1]);
            if speed < self.settings.rest_speed {
                self.still += 1;
                if self.still > STILL_READINGS {
                    self.run.push((now, *r));
                    if self.run.len() == self.settings.samples {
                        return Step::Done(mean(&self.run, true));
                    }
                }
            } else {
                self.still = 0;
                self.run.clear();
            }
        }
        if now >= self.settings.settle {
            return if self.recent.is_empty() {
                Step::NoReadings
            } else {
                Step::Done(mean(&self.recent, false))
            };
        }
        Step::Wait
    }
}

fn mean(readings: &[(f64, Telemetry)], at_rest: bool) -> Pose {
    let n = readings.len() as f64;
    let avg = |f: fn(&Telemetry) -> [f64; 2]| {
        let s = readings.iter().fold([0.0; 2], |a, (_, r)| {
            let v = f(r);
            [a[0] + v[0], a[1] + v[1]]
        });
        [s[0] / n, s[1] / n]
    };
    Pose {
        joints: avg(|r| r.joint),
        point: avg(|r| r.end_point),
        samples: readings.len(),
        at_rest,
        settle_time: readings[0].0,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const SETTINGS: RestSettings = RestSettings {
        rest_speed: 5e-3,
        samples: 4,
        settle: 10.0,
    };

    fn reading(t: f64, joint: [f64; 2], speed: f64) -> Telemetry {
        Telemetry {
            t,
            joint,
            joint_velocity: [speed, 0.0],
            end_point: [joint[0] / 10.0, joint[1] / 10.0],
        }
    }

    #[test]
    fn a_still_rig_is_averaged_after_three_still_readings() {
        let mut d = RestDetector::new(SETTINGS);
        let mut steps = Vec::new();
        for k in 0..7 {
            let t = 0.1 * k as f64;
            steps.push(d.poll(Some(&reading(t, [1.0 + k as f64, 2.0], 1e-3)), t));
        }
        assert!(steps[..6].iter().all(|s| *s == Step::Wait), "{steps:?}");
        // Readings 3..=6 are averaged: joints 4, 5, 6, 7.
        let Step::Done(p) = steps[6] else {
            panic!("{steps:?}")
        };
        assert_eq!(p.joints, [5.5, 2.0]);
        assert_eq!(p.point, [0.55, 0.2]);
        assert_eq!((p.samples, p.at_rest), (4, true));
        assert!((p.settle_time - 0.3).abs() < 1e-12);
    }

    #[test]
    fn repeated_reports_are_one_reading_and_motion_restarts_the_count() {
        let mut d = RestDetector::new(SETTINGS);
        // The same report polled ten times is one reading.
        for k in 0..10 {
            assert_eq!(
                d.poll(Some(&reading(0.0, [1.0, 1.0], 0.0)), 0.01 * k as f64),
                Step::Wait
            );
        }
        // Still, still, still, one sample, then a motion: all over again.
        for k in 1..5 {
            let t = k as f64;
            assert_eq!(d.poll(Some(&reading(t, [1.0, 1.0], 0.0)), t), Step::Wait);
        }
        assert_eq!(
            d.poll(Some(&reading(5.0, [9.0, 9.0], 0.1)), 5.0),
            Step::Wait
        );
        let mut last = Step::Wait;
        for k in 6..13 {
            let t = k as f64 * 0.5;
            last = d.poll(Some(&reading(t, [2.0, 3.0], 0.0)), t);
            if k < 12 {
                assert_eq!(last, Step::Wait, "reading {k}");
            }
        }
        let Step::Done(p) = last else {
            panic!("{last:?}")
        };
        assert_eq!((p.joints, p.at_rest), ([2.0, 3.0], true));
    }

    #[test]
    fn the_settle_time_takes_the_latest_readings_marked_not_at_rest() {
        let mut d = RestDetector::new(SETTINGS);
        for k in 0..20 {
            let t = 0.5 * k as f64;
            let s = d.poll(Some(&reading(t, [k as f64, 0.0], 0.1)), t);
            assert_eq!(s, Step::Wait, "{t}");
        }
        let Step::Done(p) = d.poll(None, 10.0) else {
            panic!()
        };
        // The last four: joints 16..=19.
        assert_eq!((p.joints, p.samples, p.at_rest), ([17.5, 0.0], 4, false));
        assert_eq!(p.settle_time, 8.0);
    }

    #[test]
    fn a_silent_rig_is_reported_at_the_settle_time() {
        let mut d = RestDetector::new(SETTINGS);
        assert_eq!(d.poll(None, 9.9), Step::Wait);
        assert_eq!(d.poll(None, 10.0), Step::NoReadings);
    }
}
