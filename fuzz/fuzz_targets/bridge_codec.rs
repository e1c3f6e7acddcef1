//! The rig-frame codecs (`musculoplan::bridge::shared::codec`, layouts in
//! docs/bridge.md) and the bridge's JSON messages
//! (`musculoplan_api::bridge`), fed with arbitrary bytes.
//!
//! The first byte picks what the rest is:
//! - 0: a UDP datagram for `decode_binary`. Accepted ⇒ re-encoding gives the
//!   same 60 bytes (the layout has one encoding per frame).
//! - 1: a serial line for `decode_line`. Accepted ⇒ encoding and decoding
//!   again keeps every field (tensions toward zero by < 1 mN, time to the
//!   line's 6 decimals).
//! - 2: a `SinkFrame` built from the bytes: both encodings decode back to
//!   it, tensions narrowed toward zero (never above what was sent).
//! - 3: a WebSocket text message, parsed as `ServerMessage` and as
//!   `ClientMessage`; accepted ⇒ a JSON round trip gives it back.
//!
//! None of it may panic.

#![no_main]

use libfuzzer_sys::arbitrary::{Result as ArbResult, Unstructured};
use libfuzzer_sys::fuzz_target;
use musculoplan::bridge::shared::codec::{decode_binary, decode_line, encode_binary, encode_line};
use musculoplan::bridge::shared::safety::MAX_TENSION;
use musculoplan_api::bridge::{ClientMessage, FrameSource, Phase, ServerMessage, SinkFrame};

const PHASES: [Phase; 4] = [Phase::Ramp, Phase::Hold, Phase::Release, Phase::Safe];
const SOURCES: [FrameSource; 6] = [
    FrameSource::Server,
    FrameSource::Watchdog,
    FrameSource::Estop,
    FrameSource::LinkLost,
    FrameSource::Shutdown,
    FrameSource::Startup,
];

/// A float that is often in the bridge's range `[0, MAX_TENSION]`, and
/// otherwise any bit pattern (NaN, ∞, subnormal, huge, negative).
fn number(u: &mut Unstructured) -> ArbResult<f64> {
    Ok(match u.int_in_range(0u8..=3)? {
        0 => f64::from_bits(u.arbitrary()?),
        1 => f64::from(u.int_in_range(0u32..=100_000_000)?) / 1000.0,
        _ => u.int_in_range(0u32..=u32::MAX)? as f64 / u32::MAX as f64 * MAX_TENSION,
    })
}

fn frame(u: &mut Unstructured) -> ArbResult<SinkFrame> {
    Ok(SinkFrame {
        seq: u.arbitrary()?,
        server_seq: u.arbitrary()?,
        t: number(u)?,
        tension: [
            number(u)?,
            number(u)?,
            number(u)?,
            number(u)?,
            number(u)?,
            number(u)?,
        ],
        phase: *u.choose(&PHASES)?,
        limited: u.arbitrary()?,
        source: *u.choose(&SOURCES)?,
    })
}

fn same_bits(a: f64, b: f64) -> bool {
    a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan())
}

/// `got` is `sent` narrowed toward zero by at most `step` (in the bridge's
/// range, where the line's 3 decimals are exact to well below 1 mN).
fn narrowed(sent: f64, got: f64, step: f64) -> bool {
    if sent.is_nan() {
        return got.is_nan();
    }
    if !(0.0..=MAX_TENSION).contains(&sent) {
        return true; // outside any rig's limits: only "no panic" applies
    }
    // Plus the parse back: the f64 of the written decimal may lie a few
    // ulps below it.
    got <= sent && got >= sent - step - 8.0 * f64::EPSILON * sent && got >= 0.0
}

fn check_binary(bytes: &[u8]) {
    if let Ok(f) = decode_binary(bytes) {
        let again = encode_binary(&f);
        if f.tension.iter().all(|x| !x.is_nan()) {
            assert_eq!(&again[..], bytes, "{f:?}");
        } else {
            // A NaN's payload may change through f64; everything else may not.
            let g = decode_binary(&again).expect("re-encoded frame decodes");
            assert!(
                g.tension
                    .iter()
                    .zip(&f.tension)
                    .all(|(a, b)| same_bits(*a, *b))
            );
            assert_eq!(&again[..32], &bytes[..32]);
        }
    }
}

fn check_line(text: &str) {
    let Ok(f) = decode_line(text) else { return };
    let line = encode_line(&f);
    let g = decode_line(&line).unwrap_or_else(|e| panic!("{line:?} of {f:?}: {e}"));
    assert_eq!(
        (g.seq, g.server_seq, g.phase, g.limited, g.source),
        (f.seq, f.server_seq, f.phase, f.limited, f.source)
    );
    for (a, b) in f.tension.iter().zip(&g.tension) {
        assert!(narrowed(*a, *b, 1e-3), "{a} → {b} via {line:?}");
    }
    if f.t.is_finite() && f.t.abs() < 1e9 {
        assert!(
            (g.t - f.t).abs() <= 5e-7 * (1.0 + f.t.abs()),
            "{} → {}",
            f.t,
            g.t
        );
    }
    // Not asserted: that a second round gives the same text. A decoded
    // "16429.136" is the f64 just below 16429.136, which the encoder (toward
    // zero, by design) writes as "16429.135": every decode → encode round
    // may drop 1 mN, never add one (checked above).
}

fn check_frame(f: &SinkFrame) {
    let b = encode_binary(f);
    let g = decode_binary(&b).unwrap_or_else(|e| panic!("{f:?}: {e}"));
    assert_eq!(
        (g.seq, g.server_seq, g.phase, g.limited, g.source),
        (f.seq, f.server_seq, f.phase, f.limited, f.source)
    );
    assert!(same_bits(g.t, f.t));
    for (a, b) in f.tension.iter().zip(&g.tension) {
        // f32 has 24 bits: the narrowing is < 2⁻²³ relative, or one
        // subnormal step (2⁻¹⁴⁹) near zero.
        assert!(
            narrowed(*a, *b, a.abs() * 2f64.powi(-23) + 2f64.powi(-149)),
            "{a} → {b}"
        );
    }
    check_binary(&b);
    let line = encode_line(f);
    let g = decode_line(&line).unwrap_or_else(|e| panic!("{line:?}: {e}"));
    assert_eq!(
        (g.seq, g.server_seq, g.phase, g.limited, g.source),
        (f.seq, f.server_seq, f.phase, f.limited, f.source)
    );
    for (a, b) in f.tension.iter().zip(&g.tension) {
        assert!(narrowed(*a, *b, 1e-3), "{a} → {b} via {line:?}");
    }
    check_line(&line);
}

fn check_json(bytes: &[u8]) {
    if let Ok(m) = serde_json::from_slice::<ServerMessage>(bytes) {
        let text = serde_json::to_string(&m).expect("serialises");
        let back: ServerMessage = serde_json::from_str(&text).expect("parses back");
        // NaN cannot come from JSON; ∞ neither (serde_json rejects it), so
        // the round trip is exact.
        assert_eq!(back, m, "{text}");
    }
    if let Ok(m) = serde_json::from_slice::<ClientMessage>(bytes) {
        let text = serde_json::to_string(&m).expect("serialises");
        let back: ClientMessage = serde_json::from_str(&text).expect("parses back");
        assert_eq!(back, m, "{text}");
    }
}

fuzz_target!(|data: &[u8]| {
    let Some((&mode, rest)) = data.split_first() else {
        return;
    };
    match mode % 4 {
        0 => check_binary(rest),
        1 => {
            if let Ok(text) = std::str::from_utf8(rest) {
                check_line(text);
            }
        }
        2 => {
            if let Ok(f) = frame(&mut Unstructured::new(rest)) {
                check_frame(&f);
            }
        }
        _ => check_json(rest),
    }
});
