//! `sweep.csv`: one row per point — `name`, `scene`, `seed`, each override
//! as a column, every number of the run's `summary.json` (nested numbers
//! flattened with dotted names, list items numbered; texts, booleans and
//! nulls left out), `cpu_seconds` (of the child processes), `status`
//! (`done`, `failed`, `interrupted`, `pending`) and `error` (the failure's
//! first line). A summary field whose name is already a column is written
//! as `summary.<name>` (e.g. `summary.cpu_seconds`, the stepping loop's).
use std::collections::BTreeSet;
use std::path::Path;

use serde_json::Value;

use super::exec::Outcome;
use super::points::Point;

/// The numbers of a JSON value with dotted names, in document order.
pub fn flatten(prefix: &str, v: &Value, out: &mut Vec<(String, serde_json::Number)>) {
    let join = |k: &str| {
        if prefix.is_empty() {
            k.to_string()
        } else {
            format!("{prefix}.{k}")
        }
    };
    match v {
        Value::Number(n) => out.push((prefix.to_string(), n.clone())),
        Value::Object(map) => {
            for (k, x) in map {
                flatten(&join(k), x, out);
            }
        }
        Value::Array(items) => {
            for (i, x) in items.iter().enumerate() {
                flatten(&join(&i.to_string()), x, out);
            }
        }
        _ => {}
    }
}

/// The flattened numbers of `dir/summary.json` (none when it is missing
/// or unreadable), each as its JSON text gives it.
pub fn summary_numbers(dir: &Path) -> Vec<(String, serde_json::Number)> {
    let mut out = Vec::new();
    if let Some(v) = std::fs::read_to_string(dir.join("summary.json"))
        .ok()
        .and_then(|t| serde_json::from_str::<Value>(&t).ok())
    {
        flatten("", &v, &mut out);
    }
    out
}

/// The override paths of the points, in order of first appearance.
fn override_columns(points: &[Point]) -> Vec<String> {
    let mut seen = BTreeSet::new();
    let mut cols = Vec::new();
    for p in points {
        for (path, _) in &p.sets {
            if seen.insert(path.clone()) {
                cols.push(path.clone());
            }
        }
    }
    cols
}

/// The table as CSV text; `runs_dir` holds the points' run directories.
pub fn render(points: &[Point], outcomes: &[Outcome], runs_dir: &Path) -> Result<String, String> {
    let overrides = override_columns(points);
    let mut fixed: BTreeSet<String> = ["name", "scene", "seed", "cpu_seconds", "status", "error"]
        .into_iter()
        .map(String::from)
        .collect();
    fixed.extend(overrides.iter().cloned());
    let rename = |k: String| {
        if fixed.contains(&k) {
            format!("summary.{k}")
        } else {
            k
        }
    };
    let numbers: Vec<Vec<(String, serde_json::Number)>> = points
        .iter()
        .map(|p| {
            summary_numbers(&runs_dir.join(&p.name))
                .into_iter()
                .map(|(k, x)| (rename(k), x))
                .collect()
        })
        .collect();
    let mut seen = BTreeSet::new();
    let mut summary_cols = Vec::new();
    for row in &numbers {
        for (k, _) in row {
            if seen.insert(k.clone()) {
                summary_cols.push(k.clone());
            }
        }
    }
    let mut w = csv::Writer::from_writer(Vec::new());
    let mut header: Vec<String> = vec!["name".into(), "scene".into(), "seed".into()];
    header.extend(overrides.iter().cloned());
    header.extend(summary_cols.iter().cloned());
    header.extend(["cpu_seconds".into(), "status".into(), "error".into()]);
    w.write_record(&header).map_err(|e| e.to_string())?;
    for ((p, o), nums) in points.iter().zip(outcomes).zip(&numbers) {
        let mut row = vec![p.name.clone(), p.scene_name.clone(), p.seed.to_string()];
        row.extend(
            overrides
                .iter()
                .map(|c| p.value_of(c).unwrap_or("").to_string()),
        );
        row.extend(summary_cols.iter().map(|c| {
            nums.iter()
                .find(|(k, _)| k == c)
                .map_or(String::new(), |(_, x)| x.to_string())
        }));
        row.push(o.cpu_seconds.map_or(String::new(), |x| format!("{x:.3}")));
        row.push(o.status.word().to_string());
        row.push(o.status.error());
        w.write_record(&row).map_err(|e| e.to_string())?;
    }
    let bytes = w.into_inner().map_err(|e| e.to_string())?;
    String::from_utf8(bytes).map_err(|e| e.to_string())
}

/// Write the table to `path` atomically.
pub fn write(
    path: &Path,
    points: &[Point],
    outcomes: &[Outcome],
    runs_dir: &Path,
) -> Result<(), String> {
    let text = render(points, outcomes, runs_dir)?;
    crate::core::output::write_atomic(path, text.as_bytes())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nested_numbers_get_dotted_names() {
        let v: Value = serde_json::from_str(
            r#"{"a": 1, "b": {"c": 2.5, "d": "x"}, "e": [{"f": 3}], "g": null, "h": true}"#,
        )
        .unwrap();
        let mut out = Vec::new();
        flatten("", &v, &mut out);
        let out: Vec<(String, f64)> = out
            .into_iter()
            .map(|(k, n)| (k, n.as_f64().unwrap()))
            .collect();
        assert_eq!(
            out,
            vec![
                ("a".to_string(), 1.0),
                ("b.c".to_string(), 2.5),
                ("e.0.f".to_string(), 3.0)
            ]
        );
    }
}
