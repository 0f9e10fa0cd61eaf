//! `--set path.to.field=value`: override any field of a scene. The path is
//! dot-separated; list items are numbered from 0, in brackets or as a part
//! of their own (`interactions[1].params.friction` and
//! `interactions.1.params.friction` are the same field); enum variant names
//! may be left out (`protocol.confining_stress` reaches into `Biaxial`). The
//! value is JSON (a number, `true`, `"text"`, `[1, 2]`, `{"Fixed": 1e-5}`),
//! or a bare word taken as text.
use serde_json::Value;

use super::Scene;
use super::error::{OverrideProblem, SceneError};

/// The scene with one assignment `path.to.field=value` applied; errors are
/// [`SceneError::Override`], naming the path and where along it it failed.
pub fn apply(scene: &Scene, assignment: &str) -> Result<Scene, SceneError> {
    let (path, raw) = assignment
        .split_once('=')
        .ok_or_else(|| failed(assignment, None, OverrideProblem::NoValue))?;
    let path = path.trim();
    if path.is_empty() {
        return Err(failed(assignment, None, OverrideProblem::EmptyPath));
    }
    let value: Value =
        serde_json::from_str(raw.trim()).unwrap_or_else(|_| Value::String(raw.trim().to_string()));
    let rejected =
        |e: serde_json::Error| failed(path, None, OverrideProblem::Rejected(e.to_string()));
    let mut doc = serde_json::to_value(scene).map_err(rejected)?;
    let mut cur = &mut doc;
    for part in parts(path)? {
        cur = step(cur, &part).map_err(|p| failed(path, Some(&path[..part.end]), p))?;
    }
    *cur = value;
    serde_json::from_value(doc).map_err(rejected)
}

fn failed(path: &str, at: Option<&str>, problem: OverrideProblem) -> SceneError {
    SceneError::Override {
        path: path.to_string(),
        at: at.map(str::to_string),
        problem,
    }
}

/// One step along a field path.
#[derive(Debug, PartialEq)]
struct Part<'a> {
    /// A field name, or a list index as written.
    text: &'a str,
    /// Written in brackets (`[1]`): a list index, never a field.
    bracket: bool,
    /// Where the step ends in the path (for the "at" of an error).
    end: usize,
}

/// The steps of `path`: its dot-separated parts, each a name followed by
/// any number of `[N]`.
fn parts(path: &str) -> Result<Vec<Part<'_>>, SceneError> {
    let mut out = Vec::new();
    let mut start = 0;
    for seg in path.split('.') {
        let bad = |at: usize| {
            failed(
                path,
                Some(&path[..at]),
                OverrideProblem::Brackets {
                    part: seg.to_string(),
                },
            )
        };
        let name_end = seg.find('[').unwrap_or(seg.len());
        if name_end > 0 || name_end == seg.len() {
            out.push(Part {
                text: &seg[..name_end],
                bracket: false,
                end: start + name_end,
            });
        }
        let mut rest = &seg[name_end..];
        let mut pos = start + name_end;
        while !rest.is_empty() {
            let close = rest.find(']').filter(|_| rest.starts_with('['));
            let Some(close) = close else {
                return Err(bad(start + seg.len()));
            };
            out.push(Part {
                text: &rest[1..close],
                bracket: true,
                end: pos + close + 1,
            });
            rest = &rest[close + 1..];
            pos += close + 1;
        }
        start += seg.len() + 1;
    }
    Ok(out)
}

fn is_variant(key: &str) -> bool {
    key.chars().next().is_some_and(|c| c.is_ascii_uppercase())
}

fn step<'a>(cur: &'a mut Value, part: &Part) -> Result<&'a mut Value, OverrideProblem> {
    let name = part.text;
    // Look through a single-key enum wrapper unless the path names it.
    let wrapped = matches!(cur, Value::Object(map) if map.len() == 1
        && (part.bracket || !map.contains_key(name))
        && map.keys().next().is_some_and(|k| is_variant(k)));
    if wrapped {
        let Value::Object(map) = cur else {
            unreachable!()
        };
        let Some(inner) = map.values_mut().next() else {
            unreachable!()
        };
        return step(inner, part);
    }
    match cur {
        Value::Object(_) if part.bracket => Err(OverrideProblem::NotAList {
            part: name.to_string(),
        }),
        Value::Object(map) => {
            // Optional fields absent in the document may still be set.
            if map.is_empty() {
                return Err(OverrideProblem::NoField {
                    name: name.to_string(),
                });
            }
            Ok(map.entry(name.to_string()).or_insert(Value::Null))
        }
        Value::Array(items) => {
            let len = items.len();
            let index: usize = name.parse().map_err(|_| OverrideProblem::NotAnIndex {
                part: name.to_string(),
            })?;
            items
                .get_mut(index)
                .ok_or(OverrideProblem::IndexOutOfRange { index, len })
        }
        _ if part.bracket => Err(OverrideProblem::NotAList {
            part: name.to_string(),
        }),
        _ => Err(OverrideProblem::NotAContainer {
            part: name.to_string(),
        }),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scene() -> Scene {
        super::super::parse(
            r#"(
    name: "t",
    materials: [(name: "grain", density: 2700.0)],
    interactions: [
        (materials: ("grain", "grain"), law: "linear", params: {"friction": 0.2}),
        (materials: ("grain", "grain"), law: "linear", params: {"friction": 0.3}),
    ],
    particles: List([(pos: (0.0, 0.0), shape: Disk(radius: 0.1), material: "grain")]),
    walls: Box((width: 1.0, height: 1.0, material: "grain")),
)"#,
            "t",
        )
        .unwrap()
    }

    #[test]
    fn bracket_and_dotted_index_reach_the_same_field() {
        let s = scene();
        let a = apply(&s, "interactions[1].params.friction=0").unwrap();
        let b = apply(&s, "interactions.1.params.friction=0").unwrap();
        assert_eq!(a, b);
        assert_eq!(a.interactions[1].params["friction"], 0.0);
        assert_eq!(a.interactions[0].params["friction"], 0.2);
        // Into an enum's list, and an item of a tuple.
        let c = apply(&s, "particles[0].pos[1]=0.5").unwrap();
        let d = apply(&s, "particles.0.pos.1=0.5").unwrap();
        assert_eq!(c, d);
        let crate::scene::ParticleSource::List(list) = &c.particles else {
            panic!("not a list")
        };
        assert_eq!(list[0].pos, (0.0, 0.5));
        let e = apply(&s, "interactions[0].materials[1]=\"x\"").unwrap();
        assert_eq!(e.interactions[0].materials.1, "x");
    }

    #[test]
    fn index_out_of_range_names_the_path_and_the_length() {
        let s = scene();
        for (set, at) in [
            ("interactions[7].params.friction=0", "interactions[7]"),
            ("interactions.7.params.friction=0", "interactions.7"),
        ] {
            let e = apply(&s, set).unwrap_err();
            let SceneError::Override {
                path,
                at: Some(a),
                problem: OverrideProblem::IndexOutOfRange { index: 7, len: 2 },
            } = &e
            else {
                panic!("{set}: {e:?}")
            };
            assert_eq!((path.as_str(), a.as_str()), (&set[..set.len() - 2], at));
            let msg = e.to_string();
            assert!(msg.contains(at) && msg.contains("2 items"), "{msg}");
        }
    }

    #[test]
    fn unknown_field_names_the_field() {
        let s = scene();
        for set in ["interactions[0].lw=linear", "interactions.0.lw=linear"] {
            let e = apply(&s, set).unwrap_err();
            assert!(
                matches!(
                    &e,
                    SceneError::Override {
                        problem: OverrideProblem::Rejected(m), ..
                    } if m.contains("lw")
                ),
                "{set}: {e:?}"
            );
            assert!(e.to_string().contains("interactions"), "{e}");
        }
    }

    #[test]
    fn bad_indices_and_brackets_are_errors() {
        let s = scene();
        let cases = [
            ("interactions[x].law=linear", "is not a list index"),
            ("interactions[1.law=linear", "bad list index"),
            ("interactions[1]x.law=linear", "bad list index"),
            ("walls[0].width=2", "not a list"),
            ("name[0]=x", "not a list"),
            ("interactions[0].law.x=1", "cannot descend"),
        ];
        for (set, needle) in cases {
            let e = apply(&s, set).expect_err(set).to_string();
            assert!(e.contains(needle), "{set}: {e}");
        }
    }

    #[test]
    fn parts_of_a_path() {
        let p = parts("a[1][2].b").unwrap();
        let t: Vec<_> = p.iter().map(|p| (p.text, p.bracket, p.end)).collect();
        assert_eq!(
            t,
            [
                ("a", false, 1),
                ("1", true, 4),
                ("2", true, 7),
                ("b", false, 9)
            ]
        );
    }
}
