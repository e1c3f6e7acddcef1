//! The committed `openapi.yaml` is what the code generates, and the
//! document covers every route with its error responses.
//! Regenerate with `cargo run -- openapi > openapi.yaml`.

use musculoplan::http::openapi;
use serde_json::Value;

#[test]
fn committed_openapi_yaml_is_up_to_date() {
    let committed = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/openapi.yaml"))
        .expect("openapi.yaml at the repository root");
    let generated = openapi::yaml();
    assert!(
        committed == generated,
        "openapi.yaml is stale: run `cargo run -- openapi > openapi.yaml` and commit it"
    );
}

#[test]
fn every_route_is_documented_with_its_errors() {
    let doc: Value = serde_json::to_value(openapi::openapi()).unwrap();
    assert_eq!(doc["openapi"], "3.1.0");
    let paths = doc["paths"].as_object().unwrap();
    let expected = [
        ("post", "/v1/plan"),
        ("post", "/v1/batch"),
        ("post", "/v1/potential"),
        ("post", "/v1/plot/{kind}"),
        ("get", "/v1/defaults"),
        ("post", "/v1/robustness"),
        ("post", "/v1/calibrate"),
        ("post", "/v1/calibrate/experiment"),
        ("get", "/v1/scenarios"),
        ("get", "/v1/scenarios/{name}"),
        ("get", "/healthz"),
        ("get", "/readyz"),
        ("get", "/metrics"),
        ("get", "/openapi.json"),
        ("get", "/v1/bridge"),
        ("get", "/v1/bridge/status"),
        ("post", "/v1/bridge/estop"),
        ("post", "/v1/bridge/estop/reset"),
        ("post", "/v1/executions"),
        ("get", "/v1/executions"),
        ("get", "/v1/executions/{id}"),
        ("get", "/v1/executions/{id}/frames"),
        ("post", "/v1/executions/{id}/stop"),
        ("post", "/v1/calibrations"),
        ("get", "/v1/calibrations"),
        ("get", "/v1/calibrations/{id}"),
        ("post", "/v1/calibrations/{id}/stop"),
    ];
    let mut documented: Vec<(String, String)> = paths
        .iter()
        .flat_map(|(p, item)| {
            item.as_object()
                .unwrap()
                .keys()
                .map(move |m| (m.clone(), p.clone()))
        })
        .collect();
    documented.sort();
    let mut want: Vec<(String, String)> = expected
        .iter()
        .map(|(m, p)| (m.to_string(), p.to_string()))
        .collect();
    want.sort();
    assert_eq!(documented, want);

    let error_ref = "#/components/schemas/ErrorBody";
    for path in ["/v1/plan", "/v1/batch", "/v1/potential", "/v1/plot/{kind}"] {
        let responses = &paths[path]["post"]["responses"];
        for status in ["200", "400", "413", "415", "422", "500", "503", "504"] {
            let r = &responses[status];
            assert!(r.is_object(), "{path} lacks {status}");
            if status != "200" {
                let content = &r["content"]["application/json"];
                assert_eq!(content["schema"]["$ref"], error_ref, "{path} {status}");
                assert!(
                    content.get("example").is_some() || content.get("examples").is_some(),
                    "{path} {status} has no example"
                );
            }
        }
        assert!(
            responses["503"]["headers"]["Retry-After"].is_object(),
            "{path}"
        );
        assert!(
            paths[path]["post"]["requestBody"]["content"]["application/json"].is_object(),
            "{path}"
        );
    }
    assert_eq!(
        paths["/v1/scenarios/{name}"]["get"]["responses"]["404"]["content"]["application/json"]["schema"]
            ["$ref"],
        error_ref
    );
    // Every referenced schema exists.
    let schemas = doc["components"]["schemas"].as_object().unwrap();
    let text = doc.to_string();
    for r in text.split("\"#/components/schemas/").skip(1) {
        let name = r.split('"').next().unwrap();
        assert!(schemas.contains_key(name), "missing schema {name}");
    }
}

#[test]
fn tagged_unions_are_one_of_references_with_a_discriminator() {
    let doc: Value = serde_json::to_value(openapi::openapi()).unwrap();
    let schemas = doc["components"]["schemas"].as_object().unwrap();
    // No inline `allOf` alternative anywhere (utoipa's form of a tagged
    // enum, which generators cannot dispatch on).
    fn one_of_items<'a>(v: &'a Value, out: &mut Vec<&'a Value>) {
        match v {
            Value::Object(map) => {
                if let Some(Value::Array(items)) = map.get("oneOf") {
                    out.extend(items);
                }
                map.values().for_each(|v| one_of_items(v, out));
            }
            Value::Array(items) => items.iter().for_each(|v| one_of_items(v, out)),
            _ => {}
        }
    }
    let mut items = Vec::new();
    one_of_items(&doc, &mut items);
    for item in items {
        assert!(
            item.get("allOf").is_none(),
            "an inline allOf in a oneOf: {item}"
        );
    }
    for (union, tags) in [
        ("ClientMessage", &["hello", "heartbeat"][..]),
        (
            "ServerMessage",
            &["welcome", "frame", "heartbeat", "execution", "estop"][..],
        ),
    ] {
        let schema = &schemas[union];
        let d = &schema["discriminator"];
        assert_eq!(d["propertyName"], "type", "{union}");
        let mapping = d["mapping"].as_object().unwrap();
        let mut keys: Vec<&str> = mapping.keys().map(String::as_str).collect();
        let mut want = tags.to_vec();
        keys.sort();
        want.sort();
        assert_eq!(keys, want, "{union}");
        let refs: Vec<&Value> = schema["oneOf"]
            .as_array()
            .unwrap()
            .iter()
            .map(|i| &i["$ref"])
            .collect();
        for (tag, target) in mapping {
            assert!(refs.contains(&target), "{union}: {target} not in oneOf");
            let name = target
                .as_str()
                .unwrap()
                .strip_prefix("#/components/schemas/")
                .unwrap();
            // The alternative holds the tag, required, with its one value.
            let tag_object = &schemas[name]["allOf"][1];
            assert_eq!(
                tag_object["required"],
                serde_json::json!(["type"]),
                "{name}"
            );
            assert_eq!(
                tag_object["properties"]["type"]["enum"],
                serde_json::json!([tag]),
                "{name}"
            );
        }
    }
}

#[test]
fn error_examples_use_the_wire_codes() {
    // Each documented error example's code maps back to the documented status.
    let doc: Value = serde_json::to_value(openapi::openapi()).unwrap();
    for (path, item) in doc["paths"].as_object().unwrap() {
        for (method, op) in item.as_object().unwrap() {
            for (status, r) in op["responses"].as_object().unwrap() {
                let Some(content) = r["content"].get("application/json") else {
                    continue;
                };
                if content["schema"]["$ref"] != "#/components/schemas/ErrorBody" {
                    continue;
                }
                let examples: Vec<&Value> = match content.get("examples") {
                    Some(ex) => ex
                        .as_object()
                        .unwrap()
                        .values()
                        .map(|e| &e["value"])
                        .collect(),
                    None => vec![&content["example"]],
                };
                for ex in examples {
                    let code = ex["error"]["code"].as_str().unwrap();
                    assert_eq!(
                        status_for(code),
                        status.parse::<u16>().unwrap(),
                        "{method} {path} {status}: {code}"
                    );
                }
            }
        }
    }
}

/// The status of a wire code, by way of the server's own mapping.
fn status_for(code: &str) -> u16 {
    let c = musculoplan_api::ErrorCode::from_wire(code).unwrap();
    musculoplan::http::error::status_of(c).as_u16()
}
