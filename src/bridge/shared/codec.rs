//! Encodings of a [`SinkFrame`] for the rig: the binary UDP datagram, the
//! serial text line, and JSON (layouts documented in
//! `musculoplan_api::bridge`).
//!
//! Tensions are rounded *toward zero* when narrowed (to `f32` in the binary
//! layout, to 3 decimals in the line format): muscles only pull and every
//! tension is ≥ 0, so rounding down can never push a set-point above the
//! rig's `v_max`.

use musculoplan_api::bridge::{
    FrameSource, Phase, SINK_FRAME_LEN, SINK_LAYOUT_VERSION, SINK_MAGIC, SinkFrame,
};

/// Prefix of a serial line (with the layout version).
pub const LINE_TAG: &str = "MPB1";

/// A datagram or line that is not a valid frame.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum CodecError {
    /// Wrong datagram length.
    #[error("datagram has {got} bytes, expected {expected}")]
    Length {
        /// Bytes received.
        got: usize,
        /// Bytes expected.
        expected: usize,
    },
    /// Wrong magic bytes.
    #[error("bad magic {got:?}")]
    Magic {
        /// The first four bytes.
        got: [u8; 4],
    },
    /// Unknown layout version.
    #[error("layout version {got}, expected {SINK_LAYOUT_VERSION}")]
    Version {
        /// The version byte.
        got: u8,
    },
    /// Checksum mismatch.
    #[error("checksum {got:#x} does not match the computed {computed:#x}")]
    Checksum {
        /// Checksum carried by the frame.
        got: u32,
        /// Checksum of the content.
        computed: u32,
    },
    /// A field has an invalid value.
    #[error("field {field}: {reason}")]
    Field {
        /// Field name.
        field: &'static str,
        /// What is wrong.
        reason: String,
    },
    /// A JSON frame does not parse.
    #[error("invalid JSON frame: {0}")]
    Json(String),
}

/// CRC-32 (IEEE 802.3: reflected, polynomial `0xEDB88320`, initial value
/// and final XOR `0xFFFFFFFF`), bitwise: 60-byte frames do not need a table.
pub fn crc32(bytes: &[u8]) -> u32 {
    let mut crc = 0xFFFF_FFFFu32;
    for &b in bytes {
        crc ^= u32::from(b);
        for _ in 0..8 {
            let mask = (crc & 1).wrapping_neg();
            crc = (crc >> 1) ^ (0xEDB8_8320 & mask);
        }
    }
    !crc
}

/// `x` as `f32`, rounded toward zero.
pub fn f32_toward_zero(x: f64) -> f32 {
    let y = x as f32;
    if f64::from(y).abs() > x.abs() {
        if y > 0.0 { y.next_down() } else { y.next_up() }
    } else {
        y
    }
}

/// `x ≥ 0` truncated to a multiple of 1 mN, never above `x`.
fn millis_toward_zero(x: f64) -> f64 {
    let mut n = (x * 1000.0).trunc();
    if (n / 1000.0).abs() > x.abs() {
        n -= n.signum();
    }
    n / 1000.0
}

const FLAG_LIMITED: u8 = 1;

/// The 60-byte binary datagram of layout version 1.
pub fn encode_binary(f: &SinkFrame) -> [u8; SINK_FRAME_LEN] {
    let mut b = [0u8; SINK_FRAME_LEN];
    b[0..4].copy_from_slice(&SINK_MAGIC);
    b[4] = SINK_LAYOUT_VERSION;
    b[5] = f.phase.code();
    b[6] = if f.limited { FLAG_LIMITED } else { 0 };
    b[7] = f.source.code();
    b[8..16].copy_from_slice(&f.seq.to_le_bytes());
    b[16..24].copy_from_slice(&f.server_seq.to_le_bytes());
    b[24..32].copy_from_slice(&f.t.to_le_bytes());
    for (j, &x) in f.tension.iter().enumerate() {
        b[32 + 4 * j..36 + 4 * j].copy_from_slice(&f32_toward_zero(x).to_le_bytes());
    }
    let crc = crc32(&b[..56]);
    b[56..60].copy_from_slice(&crc.to_le_bytes());
    b
}

fn array<const N: usize>(b: &[u8], at: usize) -> [u8; N] {
    std::array::from_fn(|i| b[at + i])
}

/// Decodes a binary datagram, checking length, magic, version, CRC and
/// every code.
pub fn decode_binary(b: &[u8]) -> Result<SinkFrame, CodecError> {
    if b.len() != SINK_FRAME_LEN {
        return Err(CodecError::Length {
            got: b.len(),
            expected: SINK_FRAME_LEN,
        });
    }
    let magic = array::<4>(b, 0);
    if magic != SINK_MAGIC {
        return Err(CodecError::Magic { got: magic });
    }
    if b[4] != SINK_LAYOUT_VERSION {
        return Err(CodecError::Version { got: b[4] });
    }
    let got = u32::from_le_bytes(array(b, 56));
    let computed = crc32(&b[..56]);
    if got != computed {
        return Err(CodecError::Checksum { got, computed });
    }
    let phase = Phase::from_code(b[5]).ok_or_else(|| CodecError::Field {
        field: "phase",
        reason: format!("unknown code {}", b[5]),
    })?;
    if b[6] & !FLAG_LIMITED != 0 {
        return Err(CodecError::Field {
            field: "flags",
            reason: format!("reserved bits set in {:#04x}", b[6]),
        });
    }
    let source = FrameSource::from_code(b[7]).ok_or_else(|| CodecError::Field {
        field: "source",
        reason: format!("unknown code {}", b[7]),
    })?;
    Ok(SinkFrame {
        seq: u64::from_le_bytes(array(b, 8)),
        server_seq: u64::from_le_bytes(array(b, 16)),
        t: f64::from_le_bytes(array(b, 24)),
        tension: std::array::from_fn(|j| f64::from(f32::from_le_bytes(array(b, 32 + 4 * j)))),
        phase,
        limited: b[6] & FLAG_LIMITED != 0,
        source,
    })
}

fn xor_checksum(body: &str) -> u8 {
    body.bytes().fold(0, |acc, b| acc ^ b)
}

/// The serial line of layout version 1, with its `\r\n`.
pub fn encode_line(f: &SinkFrame) -> String {
    use std::fmt::Write;
    let mut body = format!(
        "{LINE_TAG},{},{},{:.6},{},{},{}",
        f.seq,
        f.server_seq,
        f.t,
        f.phase.as_str(),
        if f.limited { FLAG_LIMITED } else { 0 },
        f.source.as_str()
    );
    for &x in &f.tension {
        // Writing to a String cannot fail.
        let _ = write!(body, ",{:.3}", millis_toward_zero(x));
    }
    format!("${body}*{:02X}\r\n", xor_checksum(&body))
}

fn field<T: std::str::FromStr>(name: &'static str, text: &str) -> Result<T, CodecError> {
    text.parse().map_err(|_| CodecError::Field {
        field: name,
        reason: format!("cannot parse {text:?}"),
    })
}

/// Decodes one serial line (with or without its line ending).
pub fn decode_line(line: &str) -> Result<SinkFrame, CodecError> {
    let line = line.trim_end_matches(['\r', '\n']);
    let bad = |reason: &str| CodecError::Field {
        field: "line",
        reason: reason.to_string(),
    };
    let rest = line
        .strip_prefix('$')
        .ok_or_else(|| bad("does not start with '$'"))?;
    let (body, cs) = rest
        .rsplit_once('*')
        .ok_or_else(|| bad("no '*' checksum"))?;
    let got = u8::from_str_radix(cs, 16).map_err(|_| bad("checksum is not two hex digits"))?;
    let computed = xor_checksum(body);
    if cs.len() != 2 || got != computed {
        return Err(CodecError::Checksum {
            got: got.into(),
            computed: computed.into(),
        });
    }
    let parts: Vec<&str> = body.split(',').collect();
    if parts.len() != 13 || parts[0] != LINE_TAG {
        return Err(bad("expected MPB1 and 12 fields"));
    }
    let phase = Phase::from_word(parts[4]).ok_or_else(|| CodecError::Field {
        field: "phase",
        reason: format!("unknown phase {:?}", parts[4]),
    })?;
    let flags: u8 = field("flags", parts[5])?;
    if flags & !FLAG_LIMITED != 0 {
        return Err(CodecError::Field {
            field: "flags",
            reason: format!("reserved bits set in {flags}"),
        });
    }
    let source = FrameSource::from_word(parts[6]).ok_or_else(|| CodecError::Field {
        field: "source",
        reason: format!("unknown source {:?}", parts[6]),
    })?;
    let mut tension = [0.0; 6];
    for (j, t) in tension.iter_mut().enumerate() {
        *t = field("tension", parts[7 + j])?;
    }
    Ok(SinkFrame {
        seq: field("seq", parts[1])?,
        server_seq: field("server_seq", parts[2])?,
        t: field("t", parts[3])?,
        tension,
        phase,
        limited: flags & FLAG_LIMITED != 0,
        source,
    })
}

/// One JSON frame (no line ending).
pub fn encode_json(f: &SinkFrame) -> Result<String, CodecError> {
    serde_json::to_string(f).map_err(|e| CodecError::Json(e.to_string()))
}

/// Decodes one JSON frame.
pub fn decode_json(text: &str) -> Result<SinkFrame, CodecError> {
    serde_json::from_str(text).map_err(|e| CodecError::Json(e.to_string()))
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;
    use proptest::test_runner::RngSeed;

    fn frame() -> SinkFrame {
        SinkFrame {
            seq: 0x0102_0304_0506_0708,
            server_seq: 42,
            t: 1.25,
            tension: [0.0, 0.1, 250.0, 499.999_999, 1e-7, 500.0],
            phase: Phase::Hold,
            limited: true,
            source: FrameSource::Watchdog,
        }
    }

    #[test]
    fn crc32_matches_the_standard_check_value() {
        // The CRC-32/ISO-HDLC check value of "123456789".
        assert_eq!(crc32(b"123456789"), 0xCBF4_3926);
        assert_eq!(crc32(b""), 0);
    }

    #[test]
    fn binary_layout_is_the_documented_one() {
        let f = frame();
        let b = encode_binary(&f);
        assert_eq!(&b[0..4], b"MPBF");
        assert_eq!((b[4], b[5], b[6], b[7]), (1, 1, 1, 1));
        assert_eq!(&b[8..16], &[8, 7, 6, 5, 4, 3, 2, 1]); // little-endian
        assert_eq!(u64::from_le_bytes(b[16..24].try_into().unwrap()), 42);
        assert_eq!(f64::from_le_bytes(b[24..32].try_into().unwrap()), 1.25);
        assert_eq!(f32::from_le_bytes(b[40..44].try_into().unwrap()), 250.0);
        assert_eq!(
            u32::from_le_bytes(b[56..60].try_into().unwrap()),
            crc32(&b[..56])
        );
        let d = decode_binary(&b).unwrap();
        assert_eq!(
            (d.seq, d.server_seq, d.t, d.phase, d.limited, d.source),
            (f.seq, f.server_seq, f.t, f.phase, f.limited, f.source)
        );
        for j in 0..6 {
            assert!(d.tension[j] <= f.tension[j], "rounded toward zero");
            assert!((d.tension[j] - f.tension[j]).abs() <= f.tension[j] * 1.2e-7);
        }
    }

    #[test]
    fn corrupt_datagrams_are_rejected() {
        let b = encode_binary(&frame());
        assert!(matches!(
            decode_binary(&b[..59]),
            Err(CodecError::Length { got: 59, .. })
        ));
        for i in 0..SINK_FRAME_LEN {
            for bit in 0..8 {
                let mut c = b;
                c[i] ^= 1 << bit;
                assert!(
                    decode_binary(&c).is_err(),
                    "flip byte {i} bit {bit} went unnoticed"
                );
            }
        }
        // A valid CRC over an invalid code is still refused.
        let mut c = b;
        c[5] = 9;
        let crc = crc32(&c[..56]);
        c[56..].copy_from_slice(&crc.to_le_bytes());
        assert!(matches!(
            decode_binary(&c),
            Err(CodecError::Field { field: "phase", .. })
        ));
    }

    #[test]
    fn serial_lines_round_trip_and_check() {
        let f = frame();
        let line = encode_line(&f);
        assert!(line.starts_with("$MPB1,72623859790382856,42,1.250000,hold,1,watchdog,0.000,0.100,250.000,499.999,0.000,500.000*"));
        assert!(line.ends_with("\r\n"));
        let d = decode_line(&line).unwrap();
        assert_eq!(
            (d.seq, d.phase, d.source, d.limited),
            (f.seq, f.phase, f.source, f.limited)
        );
        assert_eq!(d.tension, [0.0, 0.1, 250.0, 499.999, 0.0, 500.0]);
        let bad = line.replacen("hold", "safe", 1);
        assert!(matches!(
            decode_line(&bad),
            Err(CodecError::Checksum { .. })
        ));
        assert!(decode_line("MPB1,1,2").is_err());
        assert!(decode_line("$MPB1,1*00").is_err());
    }

    #[test]
    fn the_documented_line_decodes() {
        // docs/bridge.md's example line.
        let f = decode_line(
            "$MPB1,42,40,0.078000,ramp,0,server,0.000,0.000,56.313,0.000,38.052,38.710*75\r\n",
        )
        .unwrap();
        assert_eq!(
            (f.seq, f.server_seq, f.phase, f.source),
            (42, 40, Phase::Ramp, FrameSource::Server)
        );
        assert_eq!(f.tension[2], 56.313);
    }

    #[test]
    fn json_round_trips() {
        let f = frame();
        assert_eq!(decode_json(&encode_json(&f).unwrap()).unwrap(), f);
        assert!(decode_json("{\"seq\":1}").is_err());
    }

    proptest! {
        #![proptest_config(ProptestConfig {
            // A fixed seed: every run draws the same cases, so a failure
            // reproduces and a pass means the same thing each time.
            rng_seed: RngSeed::Fixed(0x636f_6465),
            ..ProptestConfig::with_cases(256)
        })]
        /// Narrowing never rounds a tension up (so never above v_max).
        #[test]
        fn narrowing_rounds_toward_zero(x in 0.0..1e5f64) {
            let y = f32_toward_zero(x);
            prop_assert!(f64::from(y) <= x);
            prop_assert!(x - f64::from(y) <= x * 1.2e-7 + 1e-45);
            let m = millis_toward_zero(x);
            let printed: f64 = format!("{m:.3}").parse().unwrap();
            prop_assert!(printed <= x && x - printed < 1e-3 + 1e-9);
        }

        #[test]
        fn any_frame_survives_both_encodings(
            seq in any::<u64>(), server_seq in any::<u64>(), t in 0.0..1e4f64,
            tension in proptest::array::uniform6(0.0..1e5f64), phase in 0u8..4, source in 0u8..6, limited in any::<bool>(),
        ) {
            let f = SinkFrame { seq, server_seq, t, tension, phase: Phase::from_code(phase).unwrap(),
                                limited, source: FrameSource::from_code(source).unwrap() };
            let b = decode_binary(&encode_binary(&f)).unwrap();
            prop_assert_eq!((b.seq, b.server_seq, b.t, b.phase, b.source, b.limited),
                            (f.seq, f.server_seq, f.t, f.phase, f.source, f.limited));
            let l = decode_line(&encode_line(&f)).unwrap();
            prop_assert_eq!((l.seq, l.server_seq, l.phase, l.source, l.limited),
                            (f.seq, f.server_seq, f.phase, f.source, f.limited));
            prop_assert!((l.t - f.t).abs() <= 5e-7);
            for j in 0..6 {
                prop_assert!(b.tension[j] <= f.tension[j] && l.tension[j] <= f.tension[j]);
            }
        }
    }
}
