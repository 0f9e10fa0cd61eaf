//! `--set path.to.field=value`: override any field of a scene. The path is
//! dot-separated; list items are numbered from 0; enum variant names may be
//! left out (`protocol.confining_stress` reaches into `Biaxial`). The value
//! is JSON (a number, `true`, `"text"`, `[1, 2]`, `{"Fixed": 1e-5}`), or a
//! bare word taken as text.
use serde_json::Value;

use super::Scene;

pub fn apply(scene: &Scene, assignment: &str) -> Result<Scene, String> {
    let (path, raw) = assignment
        .split_once('=')
        .ok_or_else(|| format!("--set `{assignment}`: expected path.to.field=value"))?;
    let path = path.trim();
    if path.is_empty() {
        return Err(format!("--set `{assignment}`: empty field path"));
    }
    let value: Value =
        serde_json::from_str(raw.trim()).unwrap_or_else(|_| Value::String(raw.trim().to_string()));
    let mut doc = serde_json::to_value(scene).map_err(|e| format!("--set: {e}"))?;
    let mut cur = &mut doc;
    let parts: Vec<&str> = path.split('.').collect();
    for (k, part) in parts.iter().enumerate() {
        cur = step(cur, part)
            .map_err(|e| format!("--set `{path}`: {e} (at `{}`)", parts[..=k].join(".")))?;
    }
    *cur = value;
    serde_json::from_value(doc).map_err(|e| format!("--set `{path}`: {e}"))
}

fn is_variant(key: &str) -> bool {
    key.chars().next().is_some_and(|c| c.is_ascii_uppercase())
}

fn step<'a>(cur: &'a mut Value, part: &str) -> Result<&'a mut Value, String> {
    // Look through a single-key enum wrapper unless the path names it.
    let wrapped = matches!(cur, Value::Object(map) if map.len() == 1
        && !map.contains_key(part)
        && map.keys().next().is_some_and(|k| is_variant(k)));
    if wrapped {
        let Value::Object(map) = cur else {
            unreachable!()
        };
        let inner = map.values_mut().next().unwrap();
        return step(inner, part);
    }
    match cur {
        Value::Object(map) => {
            if !map.contains_key(part) {
                let mut known: Vec<_> = map.keys().cloned().collect();
                known.sort();
                // Optional fields absent in the document may still be set.
                if known.is_empty() {
                    return Err(format!("no field `{part}`"));
                }
                map.insert(part.to_string(), Value::Null);
            }
            Ok(map.get_mut(part).unwrap())
        }
        Value::Array(items) => {
            let n = items.len();
            let i: usize = part
                .parse()
                .map_err(|_| format!("`{part}` is not a list index"))?;
            items
                .get_mut(i)
                .ok_or_else(|| format!("index {i} out of range (list has {n} items)"))
        }
        _ => Err(format!("cannot descend into a value with `{part}`")),
    }
}
