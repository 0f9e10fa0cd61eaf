//! The crate's layering: every dependency between top-level modules of
//! `src/` points one way. The edges are the `crate::` paths of the code
//! (comments excluded: a doc link is not a dependency); a cycle fails the
//! test with its modules and the file that closes it.
use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// Edges between top-level modules: (from, to) → the files that use it.
type Edges = BTreeMap<(String, String), BTreeSet<String>>;

/// The top-level module a source file belongs to (`src/a.rs` and
/// `src/a/…` → `a`); `lib.rs` and `main.rs` belong to none.
fn top_module(rel: &Path) -> Option<String> {
    let first = rel.components().next()?.as_os_str().to_str()?;
    let name = first.strip_suffix(".rs").unwrap_or(first);
    (name != "lib" && name != "main").then(|| name.to_string())
}

/// The code of a line without its `//` comment (a `//` inside a string
/// literal is rare enough in this crate to be cut too: it only hides edges
/// of that line's tail).
fn code_of(line: &str) -> &str {
    line.find("//").map_or(line, |i| &line[..i])
}

fn ident_at(s: &str) -> &str {
    let end = s
        .find(|c: char| !(c.is_ascii_alphanumeric() || c == '_'))
        .unwrap_or(s.len());
    &s[..end]
}

/// The top-level modules named after `crate::` in `code`, including each
/// item of a `crate::{a::X, b::{Y, Z}}` group.
fn crate_targets(code: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut rest = code;
    while let Some(i) = rest.find("crate::") {
        let before = rest[..i].chars().next_back();
        rest = &rest[i + "crate::".len()..];
        if before.is_some_and(|c| c.is_ascii_alphanumeric() || c == '_') {
            continue; // e.g. `grainbox_crate::`
        }
        if let Some(group) = rest.strip_prefix('{') {
            let mut depth = 0usize;
            let mut item_start = true;
            for (k, c) in group.char_indices() {
                match c {
                    '{' => depth += 1,
                    '}' if depth == 0 => break,
                    '}' => depth -= 1,
                    ',' if depth == 0 => item_start = true,
                    c if item_start && !c.is_whitespace() => {
                        item_start = false;
                        let id = ident_at(&group[k..]);
                        if !id.is_empty() {
                            out.push(id.to_string());
                        }
                    }
                    _ => {}
                }
            }
        } else {
            let id = ident_at(rest);
            if !id.is_empty() {
                out.push(id.to_string());
            }
        }
    }
    out
}

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for entry in std::fs::read_dir(dir).expect("read src/") {
        let path = entry.expect("dir entry").path();
        if path.is_dir() {
            rust_files(&path, out);
        } else if path.extension().is_some_and(|e| e == "rs") {
            out.push(path);
        }
    }
}

/// Edges from (file, text) pairs; `modules` are the crate's top-level
/// modules (a `crate::` path to anything else, e.g. a re-exported item at
/// the root, is no module edge).
fn edges_of(files: &[(PathBuf, String)], modules: &BTreeSet<String>) -> Edges {
    let mut edges = Edges::new();
    for (rel, text) in files {
        let Some(from) = top_module(rel) else {
            continue;
        };
        for line in text.lines() {
            for to in crate_targets(code_of(line)) {
                if to != from && modules.contains(&to) {
                    edges
                        .entry((from.clone(), to))
                        .or_default()
                        .insert(rel.display().to_string());
                }
            }
        }
    }
    edges
}

/// Every cycle found by a depth-first search: the modules in order, and
/// the files of the edge that closes it.
fn cycles(edges: &Edges) -> Vec<(Vec<String>, BTreeSet<String>)> {
    let mut next: BTreeMap<&str, Vec<&str>> = BTreeMap::new();
    for (a, b) in edges.keys() {
        next.entry(a).or_default().push(b);
        next.entry(b).or_default();
    }
    // 0 = unseen, 1 = on the stack, 2 = done.
    let mut state: BTreeMap<&str, u8> = next.keys().map(|&k| (k, 0)).collect();
    let mut found = Vec::new();
    fn visit<'a>(
        m: &'a str,
        next: &BTreeMap<&'a str, Vec<&'a str>>,
        state: &mut BTreeMap<&'a str, u8>,
        stack: &mut Vec<&'a str>,
        edges: &Edges,
        found: &mut Vec<(Vec<String>, BTreeSet<String>)>,
    ) {
        state.insert(m, 1);
        stack.push(m);
        for &n in &next[m] {
            match state[n] {
                0 => visit(n, next, state, stack, edges, found),
                1 => {
                    let start = stack.iter().position(|&s| s == n).unwrap();
                    let mut path: Vec<String> =
                        stack[start..].iter().map(|s| s.to_string()).collect();
                    path.push(n.to_string());
                    let files = edges[&(m.to_string(), n.to_string())].clone();
                    found.push((path, files));
                }
                _ => {}
            }
        }
        stack.pop();
        state.insert(m, 2);
    }
    let keys: Vec<&str> = next.keys().copied().collect();
    for k in keys {
        if state[k] == 0 {
            visit(k, &next, &mut state, &mut Vec::new(), edges, &mut found);
        }
    }
    found
}

fn report(found: &[(Vec<String>, BTreeSet<String>)]) -> String {
    found
        .iter()
        .map(|(path, files)| {
            let closing = files.iter().cloned().collect::<Vec<_>>().join(", ");
            format!("cycle {} (closed by {closing})", path.join(" → "))
        })
        .collect::<Vec<_>>()
        .join("\n")
}

#[test]
fn top_level_modules_depend_one_way() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut paths = Vec::new();
    rust_files(&src, &mut paths);
    let files: Vec<(PathBuf, String)> = paths
        .iter()
        .map(|p| {
            let rel = p.strip_prefix(&src).unwrap().to_path_buf();
            (rel, std::fs::read_to_string(p).expect("read source"))
        })
        .collect();
    let modules: BTreeSet<String> = files.iter().filter_map(|(r, _)| top_module(r)).collect();
    assert!(
        modules.len() >= 10,
        "expected the crate's layers, found {modules:?}"
    );
    let edges = edges_of(&files, &modules);
    assert!(
        edges.len() >= 20,
        "too few module edges ({}): the scan reads nothing",
        edges.len()
    );
    let found = cycles(&edges);
    assert!(found.is_empty(), "{}", report(&found));
}

#[test]
fn the_checker_names_a_cycle_and_its_closing_file() {
    let f = |p: &str, t: &str| (PathBuf::from(p), t.to_string());
    let files = vec![
        f("a/mod.rs", "use crate::b::X;\n"),
        f(
            "b.rs",
            "// crate::c::Doc is a comment\nuse crate::{c::Y, a};\n",
        ),
        f("c/deep.rs", "fn f() { crate::a::g(); }\n"),
        f("lib.rs", "pub use crate::a::X;\n"),
    ];
    let modules: BTreeSet<String> = ["a", "b", "c"].iter().map(|s| s.to_string()).collect();
    let edges = edges_of(&files, &modules);
    assert_eq!(edges.len(), 4, "{edges:?}");
    let found = cycles(&edges);
    let text = report(&found);
    assert!(text.contains("a → b → a"), "{text}");
    assert!(text.contains("closed by b.rs"), "{text}");
    assert!(text.contains("c/deep.rs"), "{text}");
    // Without the back edges, no cycle.
    let one_way = vec![
        f("a/mod.rs", "use crate::b::X;\n"),
        f("b.rs", "use crate::c::Y;\n"),
    ];
    assert!(cycles(&edges_of(&one_way, &modules)).is_empty());
}
