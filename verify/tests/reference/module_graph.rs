//! The module graph written in `src/lib.rs` ("# Module graph") is the graph of the sources, and
//! it has no circle, neither between files nor between the top-level modules.
//!
//! The sources' graph is read from every path that starts with `crate::` or `super::` (outside
//! comments and outside the unit-test module at the end of a file). Inside the crate, code names
//! the file that defines an item: a path through a folder's re-exports (`crate::case::validate`
//! instead of `crate::case::validation::validate`) hides an arrow and is refused, and a folder's
//! `mod.rs` may only declare its files and re-export their items.

use std::collections::{BTreeMap, BTreeSet};
use std::fs;
use std::path::{Path, PathBuf};

type Graph = BTreeMap<String, BTreeSet<String>>;

fn src() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("src")
}

fn read(path: &Path) -> String {
    fs::read_to_string(path).unwrap_or_else(|e| panic!("cannot read {}: {e}", path.display()))
}

fn words(text: &str) -> BTreeSet<String> {
    text.split_whitespace().map(str::to_string).collect()
}

/// The graph of the ```` ```text ```` block of the "# Module graph" section of `lib.rs`.
fn documented(lib: &str) -> Graph {
    let doc: Vec<&str> = lib
        .lines()
        .filter_map(|l| l.strip_prefix("//!"))
        .map(|l| l.strip_prefix(' ').unwrap_or(l))
        .collect();
    let start = doc
        .iter()
        .position(|l| l.trim() == "# Module graph")
        .expect("lib.rs has a # Module graph section");
    let block = doc[start..]
        .iter()
        .skip_while(|l| l.trim() != "```text")
        .skip(1)
        .take_while(|l| l.trim() != "```");
    let mut graph = Graph::new();
    let mut last: Option<String> = None;
    for line in block {
        match line.split_once("->") {
            Some((node, deps)) => {
                let node = node.trim().to_string();
                assert!(
                    graph.insert(node.clone(), words(deps)).is_none(),
                    "{node} is listed twice"
                );
                last = Some(node);
            }
            None => {
                let node = last.as_ref().expect("a continuation line follows a node");
                graph.entry(node.clone()).or_default().extend(words(line));
            }
        }
    }
    assert!(!graph.is_empty(), "the module graph of lib.rs is empty");
    graph
}

/// The code of a file: comments removed, up to the unit-test module (`#[cfg(test)]`).
fn code(text: &str) -> String {
    let mut out = String::new();
    for line in text.lines() {
        if line.trim_start().starts_with("#[cfg(test)]") {
            break;
        }
        out.push_str(line.find("//").map_or(line, |i| &line[..i]));
        out.push('\n');
    }
    out
}

fn is_ident(c: char) -> bool {
    c.is_alphanumeric() || c == '_'
}

/// Parses a path (or `use` tree) starting at `pos`: segments joined by `::`, with `{a, b::c}`
/// groups expanded. Returns the paths and the position after them.
fn tree(chars: &[char], mut pos: usize) -> (Vec<Vec<String>>, usize) {
    let skip_ws = |mut p: usize| {
        while p < chars.len() && chars[p].is_whitespace() {
            p += 1;
        }
        p
    };
    let mut segments = Vec::new();
    loop {
        pos = skip_ws(pos);
        if chars.get(pos) == Some(&'{') {
            let mut out = Vec::new();
            pos += 1;
            loop {
                pos = skip_ws(pos);
                match chars.get(pos) {
                    Some('}') | None => break,
                    Some(',') => pos += 1,
                    Some(_) => {
                        let (subs, next) = tree(chars, pos);
                        assert!(next > pos, "cannot read the group at {pos}");
                        out.extend(subs.into_iter().map(|s| [segments.clone(), s].concat()));
                        pos = next;
                    }
                }
            }
            return (out, pos + 1);
        }
        let start = pos;
        while pos < chars.len() && (is_ident(chars[pos]) || chars[pos] == '*') {
            pos += 1;
        }
        if pos == start {
            break;
        }
        segments.push(chars[start..pos].iter().collect());
        let after = skip_ws(pos);
        if chars.get(after) == Some(&':') && chars.get(after + 1) == Some(&':') {
            pos = after + 2;
        } else {
            break;
        }
    }
    (vec![segments], pos)
}

/// Every `crate::` and `super::` path of `code`, from the crate root; `folder` is the folder of
/// the file (`super` of a file in it is the folder, `super` of a top-level file is the root).
fn paths(code: &str, folder: Option<&str>) -> Vec<Vec<String>> {
    let chars: Vec<char> = code.chars().collect();
    let mut out = Vec::new();
    let mut pos = 0;
    while pos < chars.len() {
        let boundary = pos == 0 || !(is_ident(chars[pos - 1]) || chars[pos - 1] == ':');
        let rest: String = chars[pos..chars.len().min(pos + 7)].iter().collect();
        let prefix = match rest.as_str() {
            "crate::" if boundary => Some(Vec::new()),
            "super::" if boundary => Some(folder.map(|f| vec![f.to_string()]).unwrap_or_default()),
            _ => None,
        };
        match prefix {
            Some(prefix) => {
                let (found, next) = tree(&chars, pos + 7);
                out.extend(found.into_iter().map(|p| [prefix.clone(), p].concat()));
                pos = next.max(pos + 7);
            }
            None => pos += 1,
        }
    }
    out
}

/// The modules: top-level name -> its files (empty for a file module).
fn modules() -> BTreeMap<String, BTreeSet<String>> {
    let mut out = BTreeMap::new();
    for entry in fs::read_dir(src()).expect("src/") {
        let path = entry.expect("entry").path();
        let name = path
            .file_stem()
            .and_then(|s| s.to_str())
            .expect("a UTF-8 file name")
            .to_string();
        if path.is_dir() {
            assert!(
                path.join("mod.rs").is_file(),
                "{} has no mod.rs",
                path.display()
            );
            let mut files = BTreeSet::new();
            for file in fs::read_dir(&path).expect("a folder") {
                let file = file.expect("entry").path();
                assert!(!file.is_dir(), "{}: one folder level only", file.display());
                let stem = file.file_stem().and_then(|s| s.to_str()).expect("UTF-8");
                if stem != "mod" && file.extension().is_some_and(|e| e == "rs") {
                    files.insert(stem.to_string());
                }
            }
            out.insert(name, files);
        } else if path.extension().is_some_and(|e| e == "rs") && name != "lib" {
            out.insert(name, BTreeSet::new());
        }
    }
    out
}

/// The node a path from the root names, or why it names none.
fn node(path: &[String], modules: &BTreeMap<String, BTreeSet<String>>) -> Result<String, String> {
    let full = format!("crate::{}", path.join("::"));
    let top = path.first().ok_or_else(|| format!("{full}: empty path"))?;
    let files = modules
        .get(top)
        .ok_or_else(|| format!("{full}: not a module of the crate (a root re-export?)"))?;
    if files.is_empty() {
        return Ok(top.clone());
    }
    match path.get(1) {
        Some(file) if files.contains(file) => Ok(format!("{top}::{file}")),
        _ => Err(format!(
            "{full}: goes through the re-exports of {top}/mod.rs; name the defining file"
        )),
    }
}

/// The graph of the sources.
fn actual() -> Graph {
    let modules = modules();
    let mut graph = Graph::new();
    let mut errors = Vec::new();
    for (top, files) in &modules {
        let mut sources = Vec::new();
        if files.is_empty() {
            sources.push((top.clone(), None, src().join(format!("{top}.rs"))));
        } else {
            check_facade(top, files, &read(&src().join(top).join("mod.rs")));
            for f in files {
                let path = src().join(top).join(format!("{f}.rs"));
                sources.push((format!("{top}::{f}"), Some(top.as_str()), path));
            }
        }
        for (name, folder, path) in sources {
            let deps = graph.entry(name.clone()).or_default();
            for p in paths(&code(&read(&path)), folder) {
                match node(&p, &modules) {
                    Ok(n) if n != name => {
                        deps.insert(n);
                    }
                    Ok(_) => {}
                    Err(e) => errors.push(format!("{}: {e}", path.display())),
                }
            }
        }
    }
    assert!(errors.is_empty(), "{}", errors.join("\n"));
    graph
}

/// A folder's `mod.rs` declares its files and re-exports their items, nothing else.
fn check_facade(top: &str, files: &BTreeSet<String>, text: &str) {
    let code = code(text);
    let mut declared = BTreeSet::new();
    for statement in code.split(';').map(str::trim).filter(|s| !s.is_empty()) {
        let words: Vec<&str> = statement.split_whitespace().collect();
        let first = |w: &str| w.split("::").next().unwrap_or_default().to_string();
        match words.as_slice() {
            ["pub", "mod", file] => {
                declared.insert(file.to_string());
            }
            ["pub", "use", path, ..] if files.contains(&first(path)) => {}
            _ => panic!("{top}/mod.rs: `{statement}` is neither a file nor a re-export of one"),
        }
    }
    assert_eq!(&declared, files, "{top}/mod.rs declares exactly its files");
}

/// The nodes of `graph` in an order where every node follows its dependencies, or a node on a
/// circle.
fn topological(graph: &Graph) -> Result<Vec<String>, String> {
    let mut done: Vec<String> = Vec::new();
    let mut left: BTreeSet<&String> = graph.keys().collect();
    while !left.is_empty() {
        let ready: Vec<&String> = left
            .iter()
            .copied()
            .filter(|n| graph[*n].iter().all(|d| done.contains(d)))
            .collect();
        if ready.is_empty() {
            return Err(format!(
                "no order: {left:?} lie on a circle or depend on one"
            ));
        }
        for n in ready {
            left.remove(n);
            done.push(n.clone());
        }
    }
    Ok(done)
}

fn top_level(graph: &Graph) -> Graph {
    let top = |n: &str| n.split("::").next().unwrap_or(n).to_string();
    let mut out = Graph::new();
    for (n, deps) in graph {
        let entry = out.entry(top(n)).or_default();
        entry.extend(deps.iter().map(|d| top(d)).filter(|d| *d != top(n)));
    }
    out
}

#[test]
fn the_documented_graph_is_the_graph_of_the_sources() {
    let doc = documented(&read(&src().join("lib.rs")));
    let actual = actual();
    let nodes: BTreeSet<&String> = doc.keys().chain(actual.keys()).collect();
    let mut diff = Vec::new();
    for n in nodes {
        let (d, a) = (doc.get(n), actual.get(n));
        if d != a {
            diff.push(format!("{n}: lib.rs says {d:?}, the sources have {a:?}"));
        }
    }
    assert!(diff.is_empty(), "\n{}", diff.join("\n"));
}

#[test]
fn the_graph_has_no_circle() {
    let graph = actual();
    topological(&graph).expect("the file graph is acyclic");
    // The model is a root: it depends on nothing (the message helpers of `case` are roots too).
    assert!(
        graph.get("model").is_some_and(|d| d.is_empty()),
        "{graph:?}"
    );
    topological(&top_level(&graph)).expect("the top-level graph is acyclic");
}

#[test]
fn the_reader_finds_paths_and_circles() {
    let code = "use crate::{dense, case::validation::{validate, X}};\n\
                let a = super::error::finite(m)?; let t = foo::crate::x; let b = crate::chart::hat(&v);";
    let found = paths(code, Some("linear"));
    let expect: Vec<Vec<&str>> = vec![
        vec!["dense"],
        vec!["case", "validation", "validate"],
        vec!["case", "validation", "X"],
        vec!["linear", "error", "finite"],
        vec!["chart", "hat"],
    ];
    assert_eq!(found, expect);
    let modules = BTreeMap::from([
        (
            "case".to_string(),
            BTreeSet::from(["validation".to_string()]),
        ),
        ("dense".to_string(), BTreeSet::new()),
    ]);
    let name = |p: &[&str]| {
        node(
            &p.iter().map(|s| s.to_string()).collect::<Vec<_>>(),
            &modules,
        )
    };
    assert_eq!(
        name(&["case", "validation", "validate"]),
        Ok("case::validation".into())
    );
    assert!(
        name(&["case", "validate"]).is_err(),
        "a re-export hides the file"
    );
    assert!(
        name(&["Params"]).is_err(),
        "a root re-export hides the module"
    );
    let circle = Graph::from([
        ("a".to_string(), BTreeSet::from(["b".to_string()])),
        ("b".to_string(), BTreeSet::from(["a".to_string()])),
    ]);
    assert!(topological(&circle).is_err());
}
