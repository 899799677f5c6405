//! A validator for the subset of JSON Schema (draft 2020-12) that docs/schema/opq.schema.json
//! uses: `$ref` to `#/$defs/NAME`, `type`, `enum`, `const`, `properties`, `required`,
//! `additionalProperties`, `items`, `prefixItems`, `minItems`, `maxItems`, `minimum`,
//! `maximum`, `oneOf` and `anyOf`. A keyword outside the subset is an error, so that the
//! schema cannot say more than is checked.

use serde_json::Value;

/// The schema file of the repository.
pub fn opq_schema() -> Value {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/docs/schema/opq.schema.json");
    serde_json::from_str(&std::fs::read_to_string(path).expect("the schema file exists")).expect("the schema is JSON")
}

/// Checks `doc` against the definition `$defs/NAME` of `root`; the errors name the place
/// in `doc` (a JSON pointer) and the rule it breaks.
pub fn validate(root: &Value, name: &str, doc: &Value) -> Result<(), Vec<String>> {
    let mut errors = Vec::new();
    let def = root["$defs"].get(name).unwrap_or_else(|| panic!("the schema has no $defs/{name}"));
    check(root, def, doc, "", &mut errors);
    if errors.is_empty() { Ok(()) } else { Err(errors) }
}

const IGNORED: [&str; 4] = ["description", "title", "$schema", "$id"];

fn type_ok(t: &str, v: &Value) -> bool {
    match t {
        "object" => v.is_object(),
        "array" => v.is_array(),
        "string" => v.is_string(),
        "number" => v.is_number(),
        "integer" => v.is_u64() || v.is_i64() || v.as_f64().is_some_and(|x| x.fract() == 0.0),
        "boolean" => v.is_boolean(),
        "null" => v.is_null(),
        other => panic!("unknown type `{other}` in the schema"),
    }
}

fn check(root: &Value, schema: &Value, v: &Value, at: &str, errors: &mut Vec<String>) {
    let Some(rules) = schema.as_object() else { panic!("a schema at {at} is not an object: {schema}") };
    let place = if at.is_empty() { "/" } else { at };
    macro_rules! fail {
        ($($t:tt)*) => { errors.push(format!("{place}: {}", format!($($t)*))) };
    }
    for (k, rule) in rules {
        match k.as_str() {
            k if IGNORED.contains(&k) => {}
            "$ref" => {
                let name = rule.as_str().and_then(|r| r.strip_prefix("#/$defs/")).expect("a local $ref");
                let def = root["$defs"].get(name).unwrap_or_else(|| panic!("no $defs/{name}"));
                let mut inner = Vec::new();
                check(root, def, v, at, &mut inner);
                errors.append(&mut inner);
                return check_rest(root, rules, v, at, errors);
            }
            "type" => {
                let ok = match rule {
                    Value::String(t) => type_ok(t, v),
                    Value::Array(ts) => ts.iter().any(|t| type_ok(t.as_str().expect("a type name"), v)),
                    _ => panic!("bad `type`"),
                };
                if !ok {
                    fail!("{v} is not of type {rule}");
                }
            }
            "enum" => {
                if !rule.as_array().expect("an enum list").contains(v) {
                    fail!("{v} is not one of {rule}");
                }
            }
            "const" => {
                if rule != v {
                    fail!("{v} is not {rule}");
                }
            }
            "minimum" => {
                if v.as_f64().is_some_and(|x| x < rule.as_f64().expect("a number")) {
                    fail!("{v} is below {rule}");
                }
            }
            "maximum" => {
                if v.as_f64().is_some_and(|x| x > rule.as_f64().expect("a number")) {
                    fail!("{v} is above {rule}");
                }
            }
            "required" => {
                if let Some(o) = v.as_object() {
                    for r in rule.as_array().expect("a list") {
                        let r = r.as_str().expect("a key");
                        if !o.contains_key(r) {
                            fail!("the key `{r}` is missing");
                        }
                    }
                }
            }
            "properties" | "additionalProperties" => {}
            "items" | "prefixItems" | "minItems" | "maxItems" => {}
            "oneOf" | "anyOf" => {
                let matching = rule
                    .as_array()
                    .expect("a list")
                    .iter()
                    .filter(|s| {
                        let mut e = Vec::new();
                        check(root, s, v, at, &mut e);
                        e.is_empty()
                    })
                    .count();
                let ok = if k == "oneOf" { matching == 1 } else { matching >= 1 };
                if !ok {
                    fail!("{matching} of the alternatives of `{k}` match");
                }
            }
            other => panic!("the schema uses `{other}`, which this validator does not check"),
        }
    }
    check_rest(root, rules, v, at, errors);
}

/// The rules about an object's members and an array's elements.
fn check_rest(root: &Value, rules: &serde_json::Map<String, Value>, v: &Value, at: &str, errors: &mut Vec<String>) {
    if let Some(o) = v.as_object() {
        let props = rules.get("properties").and_then(Value::as_object);
        for (key, member) in o {
            let here = format!("{at}/{key}");
            match (props.and_then(|p| p.get(key)), rules.get("additionalProperties")) {
                (Some(s), _) => check(root, s, member, &here, errors),
                (None, Some(Value::Bool(false))) => errors.push(format!("{here}: the key is not in the schema")),
                (None, Some(s @ Value::Object(_))) => check(root, s, member, &here, errors),
                (None, _) => {}
            }
        }
    }
    if let Some(a) = v.as_array() {
        let prefix = rules.get("prefixItems").and_then(Value::as_array).map_or(&[][..], Vec::as_slice);
        for (i, e) in a.iter().enumerate() {
            let here = format!("{at}/{i}");
            match (prefix.get(i), rules.get("items")) {
                (Some(s), _) => check(root, s, e, &here, errors),
                (None, Some(s)) => check(root, s, e, &here, errors),
                (None, None) => {}
            }
        }
        if let Some(n) = rules.get("minItems").and_then(Value::as_u64)
            && (a.len() as u64) < n
        {
            errors.push(format!("{at}: fewer than {n} items"));
        }
        if let Some(n) = rules.get("maxItems").and_then(Value::as_u64)
            && (a.len() as u64) > n
        {
            errors.push(format!("{at}: more than {n} items"));
        }
    }
}
