//! The profile's tests: the blend's shape and durations, refused requests,
//! stops, skipped ticks, tracking commands, and a property test that every
//! set-point is bounded and slew-limited.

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
