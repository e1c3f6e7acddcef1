//! The decoders of the requests' unions — [`Bound`], [`Terminal`],
//! [`Simulate`] and [`SensitivityBound`] — written out rather than derived.
//!
//! Each dispatches on the JSON type it meets. A value of no allowed form is
//! refused at the union's own path with a message listing the forms
//! (`v_max`: "invalid type: map, expected a number of newtons, or an array
//! of six (m1..m6)"), and an error inside a form keeps its own path and
//! message (`simulate.dt`, `v_max[3]`). serde's untagged derive tries each
//! form on a buffered copy of the value, which loses the inner error and
//! reads a struct from an array; its externally tagged derive answers `{}`
//! or `1.2` with a syntax error of valid JSON.

use std::fmt;

use serde::de::{self, Deserialize, Deserializer, IgnoredAny, MapAccess, SeqAccess, Visitor};

use crate::plan::{Bound, SensitivityBound, Simulate, SimulateOptions, Terminal, TerminalMethod};

/// Reads exactly six numbers (a per-muscle vector, m1..m6); a shorter or
/// longer array is refused with its length and what `expected` allows.
fn six<'de, A: SeqAccess<'de>>(
    mut seq: A,
    expected: &dyn de::Expected,
) -> Result<[f64; 6], A::Error> {
    let mut out = [0.0; 6];
    for (i, slot) in out.iter_mut().enumerate() {
        *slot = seq
            .next_element()?
            .ok_or_else(|| de::Error::invalid_length(i, expected))?;
    }
    let mut len = 6;
    while seq.next_element::<IgnoredAny>()?.is_some() {
        len += 1;
    }
    if len > 6 {
        return Err(de::Error::invalid_length(len, expected));
    }
    Ok(out)
}

/// Implements `expecting` from a constant.
macro_rules! expecting {
    ($text:expr) => {
        fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
            f.write_str($text)
        }
    };
}

impl<'de> Deserialize<'de> for Bound {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        struct Forms;
        impl<'de> Visitor<'de> for Forms {
            type Value = Bound;
            expecting!("a number of newtons, or an array of six (m1..m6)");
            fn visit_f64<E: de::Error>(self, v: f64) -> Result<Bound, E> {
                Ok(Bound::Scalar(v))
            }
            fn visit_u64<E: de::Error>(self, v: u64) -> Result<Bound, E> {
                Ok(Bound::Scalar(v as f64))
            }
            fn visit_i64<E: de::Error>(self, v: i64) -> Result<Bound, E> {
                Ok(Bound::Scalar(v as f64))
            }
            fn visit_seq<A: SeqAccess<'de>>(self, seq: A) -> Result<Bound, A::Error> {
                six(seq, &self).map(Bound::PerMuscle)
            }
        }
        deserializer.deserialize_any(Forms)
    }
}

impl<'de> Deserialize<'de> for Terminal {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        struct Forms;
        impl<'de> Visitor<'de> for Forms {
            type Value = Terminal;
            expecting!("\"shaped\", \"conventional\", or an array of six numbers (a k_e)");
            fn visit_str<E: de::Error>(self, v: &str) -> Result<Terminal, E> {
                match v {
                    "shaped" => Ok(Terminal::Method(TerminalMethod::Shaped)),
                    "conventional" => Ok(Terminal::Method(TerminalMethod::Conventional)),
                    _ => Err(de::Error::invalid_value(de::Unexpected::Str(v), &self)),
                }
            }
            fn visit_seq<A: SeqAccess<'de>>(self, seq: A) -> Result<Terminal, A::Error> {
                six(seq, &self).map(Terminal::KE)
            }
        }
        deserializer.deserialize_any(Forms)
    }
}

impl<'de> Deserialize<'de> for Simulate {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        struct Forms;
        impl<'de> Visitor<'de> for Forms {
            type Value = Simulate;
            expecting!(
                "true, false, or an object with only the fields duration, dt and integrator \
                 (dp45|rk4)"
            );
            fn visit_bool<E: de::Error>(self, v: bool) -> Result<Simulate, E> {
                Ok(Simulate::Enabled(v))
            }
            fn visit_map<A: MapAccess<'de>>(self, map: A) -> Result<Simulate, A::Error> {
                SimulateOptions::deserialize(de::value::MapAccessDeserializer::new(map))
                    .map(Simulate::Options)
            }
        }
        deserializer.deserialize_any(Forms)
    }
}

impl<'de> Deserialize<'de> for SensitivityBound {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        struct Forms;
        const FORMS: &str =
            "an object with one field, `absolute` or `relative` (a number): {\"relative\": 1.2}";
        impl<'de> Visitor<'de> for Forms {
            type Value = SensitivityBound;
            expecting!(FORMS);
            fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<Self::Value, A::Error> {
                let Some(key) = map.next_key::<String>()? else {
                    return Err(de::Error::custom(format!(
                        "expected {FORMS}, got an empty object"
                    )));
                };
                let bound = match key.as_str() {
                    "absolute" => SensitivityBound::Absolute(map.next_value()?),
                    "relative" => SensitivityBound::Relative(map.next_value()?),
                    _ => return Err(de::Error::unknown_field(&key, &["absolute", "relative"])),
                };
                if map.next_key::<IgnoredAny>()?.is_some() {
                    return Err(de::Error::custom(format!(
                        "expected {FORMS}, got more than one field"
                    )));
                }
                Ok(bound)
            }
        }
        deserializer.deserialize_any(Forms)
    }
}

#[cfg(test)]
mod tests {
    use crate::decode::decode_json;
    use crate::plan::{Bound, SensitivityBound, Simulate, SimulateOptions, Terminal};

    #[test]
    fn every_form_of_every_union_decodes_as_its_variant() {
        let bound = |s: &str| decode_json::<Bound>(s.as_bytes()).unwrap();
        assert_eq!(bound("500"), Bound::Scalar(500.0));
        assert_eq!(bound("-2"), Bound::Scalar(-2.0));
        assert_eq!(bound("2.5"), Bound::Scalar(2.5));
        assert_eq!(
            bound("[1, 2, 3, 4, 5, 6.5]"),
            Bound::PerMuscle([1.0, 2.0, 3.0, 4.0, 5.0, 6.5])
        );
        let terminal = |s: &str| decode_json::<Terminal>(s.as_bytes()).unwrap();
        assert_eq!(
            terminal("\"shaped\""),
            Terminal::Method(crate::TerminalMethod::Shaped)
        );
        assert_eq!(terminal("[1,1,1,1,1,1]"), Terminal::KE([1.0; 6]));
        let simulate = |s: &str| decode_json::<Simulate>(s.as_bytes()).unwrap();
        assert_eq!(simulate("false"), Simulate::Enabled(false));
        assert_eq!(
            simulate("{}"),
            Simulate::Options(SimulateOptions::default())
        );
        let bound = |s: &str| decode_json::<SensitivityBound>(s.as_bytes()).unwrap();
        assert_eq!(bound(r#"{"relative": 1}"#), SensitivityBound::Relative(1.0));
        assert_eq!(
            bound(r#"{"absolute": 0.03}"#),
            SensitivityBound::Absolute(0.03)
        );
        // What each serialises to decodes back.
        for b in [
            SensitivityBound::Relative(1.2),
            SensitivityBound::Absolute(0.05),
        ] {
            assert_eq!(
                decode_json::<SensitivityBound>(&serde_json::to_vec(&b).unwrap()).unwrap(),
                b
            );
        }
    }
}
