//! Exact comparison of JSON bodies with library results, naming the first
//! differing field. Included with `#[path = "support/compare.rs"] mod compare;`
//! by the tests that compare.

use serde_json::Value;

/// Drop the one field that legitimately differs between two runs of the
/// same plan: the solver's wall time.
pub fn without_timing(mut v: Value) -> Value {
    if let Some(opt) = v.get_mut("optimizer").and_then(Value::as_object_mut) {
        opt.remove("solve_seconds");
    }
    v
}

/// Assert `got == want`, naming the first differing field.
pub fn assert_same(got: &Value, want: &Value, what: &str) {
    if let Some((path, g, w)) = first_difference(got, want, String::new()) {
        panic!("{what}: field `{path}` differs: got {g}, want {w}");
    }
}

fn first_difference(got: &Value, want: &Value, path: String) -> Option<(String, String, String)> {
    match (got, want) {
        (Value::Object(g), Value::Object(w)) => {
            for key in g.keys().chain(w.keys()) {
                let sub = if path.is_empty() {
                    key.clone()
                } else {
                    format!("{path}.{key}")
                };
                match (g.get(key), w.get(key)) {
                    (Some(a), Some(b)) => {
                        if let Some(d) = first_difference(a, b, sub) {
                            return Some(d);
                        }
                    }
                    (a, b) => return Some((sub, format!("{a:?}"), format!("{b:?}"))),
                }
            }
            None
        }
        (Value::Array(g), Value::Array(w)) if g.len() == w.len() => g
            .iter()
            .zip(w)
            .enumerate()
            .find_map(|(i, (a, b))| first_difference(a, b, format!("{path}[{i}]"))),
        _ if got == want => None,
        _ => Some((path, short(got), short(want))),
    }
}

fn short(v: &Value) -> String {
    let s = v.to_string();
    match s.char_indices().nth(200) {
        Some((i, _)) => format!("{}… ({} chars)", &s[..i], s.len()),
        None => s,
    }
}
