//! No circles between the files of granbub-sim, granbub-dem and granbub-sweep: the `crate::` and
//! `super::` paths of each source file name the modules (files) it uses; a file never uses, even
//! through others, a file that uses it. A folder's `mod.rs` declares and re-exports its children:
//! those paths are not imports.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// The module path of a source file under `src` (`lib.rs` is the root, `a/mod.rs` is `a`).
fn module_of(src: &Path, file: &Path) -> Vec<String> {
    let rel = file.strip_prefix(src).unwrap();
    let mut parts: Vec<String> = rel
        .iter()
        .map(|p| p.to_string_lossy().trim_end_matches(".rs").to_string())
        .collect();
    if parts.last().is_some_and(|p| p == "mod" || p == "lib") {
        parts.pop();
    }
    parts
}

fn files(dir: &Path, out: &mut Vec<PathBuf>) {
    for e in std::fs::read_dir(dir).unwrap().flatten() {
        let p = e.path();
        if p.is_dir() {
            files(&p, out);
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(p);
        }
    }
}

/// The code of a file without its comments (line comments and doc comments).
fn code(text: &str) -> String {
    text.lines()
        .map(|l| match l.find("//") {
            Some(i) => &l[..i],
            None => l,
        })
        .collect::<Vec<_>>()
        .join("\n")
}

/// The identifiers after each occurrence of `prefix` (`crate::a::b::C` gives `[a, b, C]`).
fn paths_after<'a>(text: &'a str, prefix: &str) -> Vec<Vec<&'a str>> {
    let mut v = Vec::new();
    let mut rest = text;
    while let Some(i) = rest.find(prefix) {
        let before = rest[..i].chars().last();
        rest = &rest[i + prefix.len()..];
        if before.is_some_and(|c| c.is_alphanumeric() || c == '_') {
            continue;
        }
        let mut segs = Vec::new();
        let mut r = rest;
        loop {
            let end = r
                .find(|c: char| !(c.is_alphanumeric() || c == '_'))
                .unwrap_or(r.len());
            if end == 0 {
                break;
            }
            segs.push(&r[..end]);
            if r[end..].starts_with("::") {
                r = &r[end + 2..];
            } else {
                break;
            }
        }
        v.push(segs);
    }
    v
}

/// The longest module of `modules` that `path` (absolute segments) names.
fn resolve(modules: &BTreeSet<Vec<String>>, path: &[String]) -> Option<Vec<String>> {
    (1..=path.len())
        .rev()
        .map(|n| path[..n].to_vec())
        .find(|m| modules.contains(m))
}

/// Whether `to` is a child (or deeper) of the folder module `from` (`a/mod.rs` declares and
/// re-exports `a/b.rs`: not an import between rooms).
fn below(from: &[String], to: &[String]) -> bool {
    to.len() > from.len() && to[..from.len()] == *from
}

fn circles(crate_dir: &Path) -> Vec<Vec<String>> {
    let src = crate_dir.join("src");
    let mut all = Vec::new();
    files(&src, &mut all);
    let mut modules = BTreeSet::new();
    let mut dirs = BTreeSet::new();
    for f in &all {
        let m = module_of(&src, f);
        if f.file_name().is_some_and(|n| n == "mod.rs") {
            dirs.insert(m.clone());
        }
        modules.insert(m);
    }
    let mut edges: BTreeMap<Vec<String>, BTreeSet<Vec<String>>> = BTreeMap::new();
    for f in &all {
        let m = module_of(&src, f);
        if m.is_empty() {
            continue; // lib.rs declares everything
        }
        let text = code(&std::fs::read_to_string(f).unwrap());
        // `super::` of a.rs and of a/mod.rs alike is a's parent
        let parent: Vec<String> = m[..m.len() - 1].to_vec();
        let mut used = Vec::new();
        for p in paths_after(&text, "crate::") {
            used.push(p.iter().map(|s| s.to_string()).collect::<Vec<_>>());
        }
        for p in paths_after(&text, "super::") {
            let mut abs = parent.clone();
            abs.extend(p.iter().map(|s| s.to_string()));
            used.push(abs);
        }
        let from = m.clone();
        for u in used {
            if let Some(to) = resolve(&modules, &u) {
                let declares = dirs.contains(&from) && below(&from, &to);
                if to != from && !to.is_empty() && !declares {
                    edges.entry(from.clone()).or_default().insert(to);
                }
            }
        }
    }
    // a circle: a room that reaches itself
    let mut found = Vec::new();
    for start in edges.keys() {
        let mut seen = BTreeSet::new();
        let mut stack: Vec<Vec<String>> = edges[start].iter().cloned().collect();
        while let Some(n) = stack.pop() {
            if &n == start {
                found.push(start.clone());
                break;
            }
            if seen.insert(n.clone()) {
                if let Some(next) = edges.get(&n) {
                    stack.extend(next.iter().cloned());
                }
            }
        }
    }
    found
}

#[test]
fn no_circles_between_files() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).parent().unwrap();
    for krate in ["granbub-sim", "granbub-dem", "granbub-sweep"] {
        let c = circles(&root.join(krate));
        assert!(c.is_empty(), "{krate}: files in a circle of imports: {c:?}");
    }
}

#[test]
fn the_check_finds_a_circle() {
    let d = tempfile::tempdir().unwrap();
    let src = d.path().join("src");
    std::fs::create_dir_all(&src).unwrap();
    std::fs::write(src.join("lib.rs"), "mod a;\nmod b;\n").unwrap();
    std::fs::write(src.join("a.rs"), "use crate::b::B;\npub struct A;\n").unwrap();
    std::fs::write(src.join("b.rs"), "use crate::a::A;\npub struct B;\n").unwrap();
    assert_eq!(circles(d.path()).len(), 2);
    std::fs::write(src.join("b.rs"), "// use crate::a::A;\npub struct B;\n").unwrap();
    assert!(circles(d.path()).is_empty());
}
