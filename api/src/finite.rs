//! Every number on the wire is finite. serde_json writes NaN and ±∞ as
//! `null`, which a client reads as "absent" or fails to decode, so a
//! responder checks its answer with [`non_finite`] before sending it:
//! validation keeps inputs within the ranges whose results are finite, and
//! this check turns a numerical failure past them into a logged server
//! fault rather than a `null`.

use std::fmt;

use serde::Serialize;
use serde::ser;

/// The path of the first NaN or infinite number in `value` as serde
/// serialises it (`std[0].origin[1]`), or `None` when every number is finite.
pub fn non_finite<T: Serialize + ?Sized>(value: &T) -> Option<String> {
    let mut path = Vec::new();
    match value.serialize(Probe::new(&mut path)) {
        Err(Found::NonFinite(at)) => Some(at),
        Ok(()) | Err(Found::Other) => None,
    }
}

/// Why a walk stopped.
#[derive(Debug)]
enum Found {
    /// A non-finite number, at this path.
    NonFinite(String),
    /// The value's own serialisation failed; encoding it will say why.
    Other,
}

impl fmt::Display for Found {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Found::NonFinite(at) => write!(f, "non-finite number at {at}"),
            Found::Other => f.write_str("not serialisable"),
        }
    }
}

impl std::error::Error for Found {}

impl ser::Error for Found {
    fn custom<T: fmt::Display>(_: T) -> Self {
        Found::Other
    }
}

/// A serializer that writes nothing and stops at the first non-finite
/// number; `path` holds the segments down to the value it serialises
/// (`.std`, `[0]`).
struct Probe<'a> {
    path: &'a mut Vec<String>,
    /// The next element's index, in a sequence.
    index: usize,
    /// Whether this compound pushed a variant's name (popped at its end).
    variant: bool,
}

impl<'a> Probe<'a> {
    fn new(path: &'a mut Vec<String>) -> Self {
        Probe {
            path,
            index: 0,
            variant: false,
        }
    }

    /// Serialises `value` one segment further down.
    fn child<T: Serialize + ?Sized>(&mut self, segment: String, value: &T) -> Result<(), Found> {
        self.path.push(segment);
        value.serialize(Probe::new(self.path))?;
        self.path.pop();
        Ok(())
    }

    fn element<T: Serialize + ?Sized>(&mut self, value: &T) -> Result<(), Found> {
        let segment = format!("[{}]", self.index);
        self.index += 1;
        self.child(segment, value)
    }

    fn number(self, v: f64) -> Result<(), Found> {
        if v.is_finite() {
            return Ok(());
        }
        let at = self.path.concat();
        let at = at.strip_prefix('.').unwrap_or(&at);
        Err(Found::NonFinite(if at.is_empty() {
            ".".into()
        } else {
            at.into()
        }))
    }

    fn enter_variant(self, variant: &str) -> Self {
        self.path.push(format!(".{variant}"));
        Probe {
            variant: true,
            ..self
        }
    }

    fn end(self) -> Result<(), Found> {
        if self.variant {
            self.path.pop();
        }
        Ok(())
    }
}

/// Accepts a scalar that holds no float.
macro_rules! accept {
    ($($method:ident: $ty:ty)*) => {$(
        fn $method(self, _: $ty) -> Result<(), Found> {
            Ok(())
        }
    )*};
}

impl<'a> ser::Serializer for Probe<'a> {
    type Ok = ();
    type Error = Found;
    type SerializeSeq = Self;
    type SerializeTuple = Self;
    type SerializeTupleStruct = Self;
    type SerializeTupleVariant = Self;
    type SerializeMap = Self;
    type SerializeStruct = Self;
    type SerializeStructVariant = Self;

    accept! {
        serialize_bool: bool serialize_i8: i8 serialize_i16: i16 serialize_i32: i32
        serialize_i64: i64 serialize_i128: i128 serialize_u8: u8 serialize_u16: u16
        serialize_u32: u32 serialize_u64: u64 serialize_u128: u128 serialize_char: char
        serialize_str: &str serialize_bytes: &[u8] serialize_unit_struct: &'static str
    }

    fn serialize_f32(self, v: f32) -> Result<(), Found> {
        self.number(f64::from(v))
    }

    fn serialize_f64(self, v: f64) -> Result<(), Found> {
        self.number(v)
    }

    fn serialize_none(self) -> Result<(), Found> {
        Ok(())
    }

    fn serialize_some<T: Serialize + ?Sized>(self, value: &T) -> Result<(), Found> {
        value.serialize(self)
    }

    fn serialize_unit(self) -> Result<(), Found> {
        Ok(())
    }

    fn serialize_unit_variant(self, _: &'static str, _: u32, _: &'static str) -> Result<(), Found> {
        Ok(())
    }

    fn serialize_newtype_struct<T: Serialize + ?Sized>(
        self,
        _: &'static str,
        value: &T,
    ) -> Result<(), Found> {
        value.serialize(self)
    }

    fn serialize_newtype_variant<T: Serialize + ?Sized>(
        mut self,
        _: &'static str,
        _: u32,
        variant: &'static str,
        value: &T,
    ) -> Result<(), Found> {
        self.child(format!(".{variant}"), value)
    }

    fn serialize_seq(self, _: Option<usize>) -> Result<Self, Found> {
        Ok(self)
    }

    fn serialize_tuple(self, _: usize) -> Result<Self, Found> {
        Ok(self)
    }

    fn serialize_tuple_struct(self, _: &'static str, _: usize) -> Result<Self, Found> {
        Ok(self)
    }

    fn serialize_tuple_variant(
        self,
        _: &'static str,
        _: u32,
        variant: &'static str,
        _: usize,
    ) -> Result<Self, Found> {
        Ok(self.enter_variant(variant))
    }

    fn serialize_map(self, _: Option<usize>) -> Result<Self, Found> {
        Ok(self)
    }

    fn serialize_struct(self, _: &'static str, _: usize) -> Result<Self, Found> {
        Ok(self)
    }

    fn serialize_struct_variant(
        self,
        _: &'static str,
        _: u32,
        variant: &'static str,
        _: usize,
    ) -> Result<Self, Found> {
        Ok(self.enter_variant(variant))
    }
}

/// Implements the sequence-like compounds: each element one index further.
macro_rules! elements {
    ($($trait:ident::$method:ident)*) => {$(
        impl ser::$trait for Probe<'_> {
            type Ok = ();
            type Error = Found;
            fn $method<T: Serialize + ?Sized>(&mut self, value: &T) -> Result<(), Found> {
                self.element(value)
            }
            fn end(self) -> Result<(), Found> {
                Probe::end(self)
            }
        }
    )*};
}

elements! {
    SerializeSeq::serialize_element SerializeTuple::serialize_element
    SerializeTupleStruct::serialize_field SerializeTupleVariant::serialize_field
}

/// Implements the struct-like compounds: each field by name.
macro_rules! fields {
    ($($trait:ident)*) => {$(
        impl ser::$trait for Probe<'_> {
            type Ok = ();
            type Error = Found;
            fn serialize_field<T: Serialize + ?Sized>(
                &mut self,
                key: &'static str,
                value: &T,
            ) -> Result<(), Found> {
                self.child(format!(".{key}"), value)
            }
            fn end(self) -> Result<(), Found> {
                Probe::end(self)
            }
        }
    )*};
}

fields! { SerializeStruct SerializeStructVariant }

impl ser::SerializeMap for Probe<'_> {
    type Ok = ();
    type Error = Found;

    fn serialize_key<T: Serialize + ?Sized>(&mut self, key: &T) -> Result<(), Found> {
        // A map's key names the next value's segment (`[m1]`).
        let name = match serde_json::to_value(key) {
            Ok(serde_json::Value::String(s)) => s,
            Ok(other) => other.to_string(),
            Err(_) => String::new(),
        };
        self.path.push(format!("[{name}]"));
        Ok(())
    }

    fn serialize_value<T: Serialize + ?Sized>(&mut self, value: &T) -> Result<(), Found> {
        value.serialize(Probe::new(self.path))?;
        self.path.pop();
        Ok(())
    }

    fn end(self) -> Result<(), Found> {
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::non_finite;
    use crate::calibration::AttachmentStd;
    use std::collections::BTreeMap;

    #[test]
    fn names_the_first_non_finite_number() {
        let std = vec![AttachmentStd {
            name: "m1".into(),
            origin: [0.001, f64::NAN],
            insertion: [f64::INFINITY, 0.0],
        }];
        assert_eq!(non_finite(&std).as_deref(), Some("[0].origin[1]"));
        assert_eq!(non_finite(&f64::NEG_INFINITY).as_deref(), Some("."));
        let map = BTreeMap::from([("a", vec![1.0]), ("b", vec![2.0, f64::NAN])]);
        assert_eq!(non_finite(&map).as_deref(), Some("[b][1]"));
        assert_eq!(non_finite(&Some(f32::NAN)).as_deref(), Some("."));
    }

    #[test]
    fn finite_values_pass() {
        let std = AttachmentStd {
            name: "m1".into(),
            origin: [0.001, 1e-300],
            insertion: [f64::MAX, -0.0],
        };
        assert_eq!(non_finite(&std), None);
        assert_eq!(non_finite(&(None::<f64>, "x", 3u8)), None);
    }
}
