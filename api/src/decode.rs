//! The request decoders shared by the service's JSON routes and its CLI,
//! so that the same bytes give the same [`ErrorDetail`]: serde_json's
//! failures sorted into the wire's codes (docs/model.md §17), with the path
//! of the field at fault.

use crate::objects::ObjectsOnly;
use crate::{ErrorCode, ErrorDetail};

/// Decodes a JSON document into a wire type, reporting the field path of a
/// shape error (`arm.muscles[2].origin.body: invalid type ...`).
///
/// Syntax errors (not JSON at all, truncated) are [`ErrorCode::InvalidJson`]
/// with no field; well-formed JSON of the wrong shape (unknown field, wrong
/// type, missing field) is [`ErrorCode::InvalidRequest`] with the path.
///
/// A struct is read from a JSON object only, at every depth (never from
/// an array of its fields in order, which serde would accept): an array
/// there is [`ErrorCode::InvalidRequest`] at the struct's path, "must be an
/// object".
///
/// A leading UTF-8 byte-order mark (which some Windows editors write) is
/// skipped. An array longer than its schema allows (`start: [x, y, z]`) is a
/// shape error too, not the syntax error serde_json classes it as.
pub fn decode_json<T: serde::de::DeserializeOwned>(bytes: &[u8]) -> Result<T, ErrorDetail> {
    let bytes = bytes.strip_prefix(UTF8_BOM).unwrap_or(bytes);
    let mut de = serde_json::Deserializer::from_slice(bytes);
    let mut track = serde_path_to_error::Track::new();
    let result = T::deserialize(ObjectsOnly(serde_path_to_error::Deserializer::new(
        &mut de, &mut track,
    )))
    .map_err(|e| serde_path_to_error::Error::new(track.path(), e));
    let value = result.map_err(|e| {
        let path = e.path().to_string();
        let inner = e.into_inner();
        let mut message = inner.to_string();
        let code = match inner.classify() {
            serde_json::error::Category::Data => ErrorCode::InvalidRequest,
            // Inside a value, "trailing characters" can only be the end of
            // a fixed-length array that is not there: well-formed JSON of
            // the wrong shape.
            serde_json::error::Category::Syntax
                if path != "." && message.starts_with("trailing characters") =>
            {
                message = format!("too many elements for this array ({message})");
                ErrorCode::InvalidRequest
            }
            // `1e999` is well-formed JSON whose value no f64 holds: the
            // same refusal as any other non-finite number, at its field.
            serde_json::error::Category::Syntax if message.starts_with("number out of range") => {
                message = format!("must be a finite number ({message})");
                ErrorCode::NotFinite
            }
            // Any other syntax error of a document that parses as JSON
            // is the decoder meeting a value it cannot read there: the
            // field's shape, not the document's syntax, is at fault.
            serde_json::error::Category::Syntax
                if path != "."
                    && serde_json::from_slice::<serde::de::IgnoredAny>(bytes).is_ok() =>
            {
                message = format!("not of this field's form ({message})");
                ErrorCode::InvalidRequest
            }
            _ => ErrorCode::InvalidJson,
        };
        // serde reports a missing field at its parent's path; name the
        // field itself (`goal`, `arm.links[0].mass`).
        let missing = message
            .strip_prefix("missing field `")
            .and_then(|rest| rest.split('`').next());
        let field = match (path.as_str(), missing) {
            (".", Some(name)) => Some(name.to_string()),
            (".", None) => None,
            (parent, Some(name)) => Some(format!("{parent}.{name}")),
            (parent, None) => Some(parent.to_string()),
        };
        ErrorDetail {
            code,
            field,
            message,
        }
    })?;
    de.end().map_err(|e| ErrorDetail {
        code: ErrorCode::InvalidJson,
        field: None,
        message: e.to_string(),
    })?;
    Ok(value)
}

/// The UTF-8 byte-order mark.
const UTF8_BOM: &[u8] = b"\xEF\xBB\xBF";

/// Decodes a request body, which must be a JSON object: serde would
/// otherwise read an array positionally as a request (`[null, [0.2, 0.4],
/// [-0.2, 0.2]]` as `arm`, `start`, `goal`), which the contract does not
/// allow. Syntax errors keep their [`ErrorCode::InvalidJson`].
pub fn decode_object<T: serde::de::DeserializeOwned>(bytes: &[u8]) -> Result<T, ErrorDetail> {
    let text = bytes.strip_prefix(UTF8_BOM).unwrap_or(bytes);
    if text.iter().find(|b| !b.is_ascii_whitespace()) == Some(&b'{') {
        return decode_json(text);
    }
    let got = match decode_json::<serde_json::Value>(text)? {
        serde_json::Value::Array(_) => {
            "an array (several plan requests go to /v1/batch as {\"requests\": [...]})"
        }
        serde_json::Value::Number(_) => "a number",
        serde_json::Value::String(_) => "a string",
        serde_json::Value::Bool(_) => "a boolean",
        serde_json::Value::Null => "null",
        serde_json::Value::Object(_) => return decode_json(text),
    };
    Err(ErrorDetail {
        code: ErrorCode::InvalidRequest,
        field: None,
        message: format!("expected an object, got {got}"),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::PlanRequest;

    fn refusal(body: &str) -> ErrorDetail {
        decode_object::<PlanRequest>(body.as_bytes()).unwrap_err()
    }

    #[test]
    fn syntax_is_invalid_json_and_shape_is_invalid_request_at_its_field() {
        let e = refusal("not json");
        assert_eq!((e.code, e.field), (ErrorCode::InvalidJson, None));
        let e = refusal(r#"{"start": [0.2, 0.4], "goal": ["#);
        assert_eq!(e.code, ErrorCode::InvalidJson);
        let e = refusal(r#"{"start": [0.2, 0.4, 0.1], "goal": [0, 0.3]}"#);
        assert_eq!(e.code, ErrorCode::InvalidRequest);
        assert_eq!(e.field.as_deref(), Some("start"));
        let e = refusal(r#"{"start": [0.2, 0.4]}"#);
        assert_eq!(
            (e.code, e.field.as_deref()),
            (ErrorCode::InvalidRequest, Some("goal"))
        );
        let e = refusal(r#"{"start": [0.2, 0.4], "goal": [1e999, 0]}"#);
        assert_eq!(
            (e.code, e.field.as_deref()),
            (ErrorCode::NotFinite, Some("goal[0]"))
        );
    }

    #[test]
    fn an_enum_of_the_wrong_shape_is_invalid_request_listing_its_names() {
        let plan = |method: &str| {
            format!(r#"{{"start": [0.2, 0.4], "goal": [-0.2, 0.2], "method": {method}}}"#)
        };
        let names = "one of `shaped`, `conventional`, `tracking`";
        for method in [
            "{}",
            "5",
            "[\"shaped\"]",
            "null",
            r#"{"shaped": null, "x": 1}"#,
        ] {
            let e = refusal(&plan(method));
            assert_eq!(e.code, ErrorCode::InvalidRequest, "{method}: {e:?}");
            assert_eq!(e.field.as_deref(), Some("method"), "{method}: {e:?}");
            if method != r#"{"shaped": null, "x": 1}"# {
                assert!(e.message.contains(names), "{method}: {e:?}");
            }
        }
        let e = refusal(&plan(r#""fast""#));
        assert!(e.message.contains("unknown variant `fast`"), "{e:?}");
        for (method, expected) in [
            (r#""tracking""#, crate::Method::Tracking),
            (r#"{"conventional": null}"#, crate::Method::Conventional),
        ] {
            let request: PlanRequest = decode_object(plan(method).as_bytes()).unwrap();
            assert_eq!(request.method, expected);
        }
    }

    #[test]
    fn a_request_must_be_an_object_and_may_start_with_a_bom() {
        let e = refusal("[null, [0.2, 0.4], [-0.2, 0.2]]");
        assert_eq!((e.code, e.field), (ErrorCode::InvalidRequest, None));
        let bom = "\u{feff}{\"start\": [0.2, 0.4], \"goal\": [-0.2, 0.2]}";
        assert!(decode_object::<PlanRequest>(bom.as_bytes()).is_ok());
    }
}
