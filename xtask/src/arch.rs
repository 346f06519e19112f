//! `cargo xtask arch`: the crate graph against the rules of docs/architecture.md. The rules are
//! read from that page's `rules` block, so the page and the check cannot drift apart; any
//! forbidden arrow is an error (exit code 1) naming the path that makes it.
//!
//! A rule is one line: `A only B C ...` (the direct normal dependencies of `A` are among
//! `B C ...`, or none), `A never B C ...` (no path of normal or build dependencies leads from `A`
//! to any of them), `nothing uses A` (no package depends on `A`, in any kind).

use std::collections::{BTreeMap, BTreeSet, VecDeque};
use std::process::Command;

use serde_json::Value;

use crate::paths::project_root;

type Error = Box<dyn std::error::Error>;

/// Arguments of `cargo xtask arch`.
#[derive(clap::Args, Debug)]
pub struct ArchArgs {
    /// Also print every workspace crate's direct normal dependencies.
    #[arg(long)]
    pub graph: bool,
}

/// One rule of the `rules` block.
#[derive(Clone, Debug, PartialEq, Eq)]
enum Rule {
    Only(String, BTreeSet<String>),
    Never(String, BTreeSet<String>),
    NothingUses(String),
}

/// The dependency graph by package name: kind-tagged direct edges.
#[derive(Default)]
struct Graph {
    /// `(dependency, kind)` per package; kind is `normal`, `build` or `dev`.
    edges: BTreeMap<String, BTreeSet<(String, String)>>,
    workspace: BTreeSet<String>,
}

/// Runs `cargo xtask arch`.
pub fn run(args: ArchArgs) -> Result<(), Error> {
    let doc_path = project_root().join("docs").join("architecture.md");
    let doc = std::fs::read_to_string(&doc_path)
        .map_err(|e| format!("cannot read {}: {e}", doc_path.display()))?;
    let rules = parse_rules(&doc)?;
    let graph = metadata_graph()?;
    if args.graph {
        for name in &graph.workspace {
            let deps: Vec<&str> = graph.direct(name, &["normal"]).collect();
            println!("{name} -> {}", deps.join(", "));
        }
    }
    let violations = check(&rules, &graph);
    for v in &violations {
        eprintln!("forbidden: {v}");
    }
    if violations.is_empty() {
        println!(
            "crate graph: {} rules of docs/architecture.md hold for {} workspace crates",
            rules.len(),
            graph.workspace.len()
        );
        Ok(())
    } else {
        Err(format!("{} forbidden dependency arrow(s)", violations.len()).into())
    }
}

/// The lines of the first fenced block whose info string is `rules`.
fn parse_rules(doc: &str) -> Result<Vec<Rule>, Error> {
    let mut lines = doc.lines().skip_while(|l| l.trim() != "```rules");
    if lines.next().is_none() {
        return Err("docs/architecture.md has no ```rules block".into());
    }
    let mut rules = Vec::new();
    for line in lines.take_while(|l| l.trim() != "```") {
        let words: Vec<&str> = line.split_whitespace().collect();
        let set = |w: &[&str]| w.iter().map(|s| s.to_string()).collect::<BTreeSet<_>>();
        let rule = match words.as_slice() {
            [] => continue,
            ["nothing", "uses", a] => Rule::NothingUses(a.to_string()),
            [a, "only", rest @ ..] => Rule::Only(a.to_string(), set(rest)),
            [a, "never", rest @ ..] if !rest.is_empty() => Rule::Never(a.to_string(), set(rest)),
            _ => return Err(format!("docs/architecture.md: unreadable rule `{line}`").into()),
        };
        rules.push(rule);
    }
    if rules.is_empty() {
        return Err("docs/architecture.md: the rules block is empty".into());
    }
    Ok(rules)
}

/// The resolved graph of `cargo metadata` (features unified over the workspace: a superset of
/// what any one package builds, so a rule that holds here holds for every build).
fn metadata_graph() -> Result<Graph, Error> {
    let cargo = std::env::var_os("CARGO").unwrap_or_else(|| "cargo".into());
    let out = Command::new(cargo)
        .args(["metadata", "--format-version", "1", "--manifest-path"])
        .arg(project_root().join("Cargo.toml"))
        .output()
        .map_err(|e| format!("cannot run cargo metadata: {e}"))?;
    if !out.status.success() {
        return Err(format!(
            "cargo metadata failed: {}",
            String::from_utf8_lossy(&out.stderr)
        )
        .into());
    }
    let meta: Value = serde_json::from_slice(&out.stdout)?;
    graph_from_metadata(&meta)
}

fn graph_from_metadata(meta: &Value) -> Result<Graph, Error> {
    let bad = || "cargo metadata: unexpected JSON".to_string();
    let names: BTreeMap<&str, &str> = meta["packages"]
        .as_array()
        .ok_or_else(bad)?
        .iter()
        .filter_map(|p| Some((p["id"].as_str()?, p["name"].as_str()?)))
        .collect();
    let name = |id: &str| names.get(id).map(|s| s.to_string()).ok_or_else(bad);
    let mut graph = Graph::default();
    for id in meta["workspace_members"].as_array().ok_or_else(bad)? {
        graph.workspace.insert(name(id.as_str().ok_or_else(bad)?)?);
    }
    for node in meta["resolve"]["nodes"].as_array().ok_or_else(bad)? {
        let from = name(node["id"].as_str().ok_or_else(bad)?)?;
        let edges = graph.edges.entry(from).or_default();
        for dep in node["deps"].as_array().ok_or_else(bad)? {
            let to = name(dep["pkg"].as_str().ok_or_else(bad)?)?;
            for kind in dep["dep_kinds"].as_array().ok_or_else(bad)? {
                let kind = kind["kind"].as_str().unwrap_or("normal").to_string();
                edges.insert((to.clone(), kind));
            }
        }
    }
    Ok(graph)
}

impl Graph {
    fn direct<'a>(&'a self, from: &str, kinds: &'a [&str]) -> impl Iterator<Item = &'a str> {
        self.edges
            .get(from)
            .into_iter()
            .flatten()
            .filter(move |(_, k)| kinds.contains(&k.as_str()))
            .map(|(d, _)| d.as_str())
            .collect::<BTreeSet<_>>()
            .into_iter()
    }

    /// A shortest path of normal or build dependencies from `from` to `to`, if any.
    fn path(&self, from: &str, to: &str) -> Option<Vec<String>> {
        let mut prev: BTreeMap<String, String> = BTreeMap::new();
        let mut queue = VecDeque::from([from.to_string()]);
        let mut seen = BTreeSet::from([from.to_string()]);
        while let Some(at) = queue.pop_front() {
            if at == to {
                let mut path = vec![at.clone()];
                while let Some(p) = prev.get(path.last()?) {
                    path.push(p.clone());
                }
                path.reverse();
                return Some(path);
            }
            for next in self.direct(&at, &["normal", "build"]) {
                if seen.insert(next.to_string()) {
                    prev.insert(next.to_string(), at.clone());
                    queue.push_back(next.to_string());
                }
            }
        }
        None
    }
}

/// Every violated rule, as a sentence.
fn check(rules: &[Rule], graph: &Graph) -> Vec<String> {
    let mut out = Vec::new();
    for rule in rules {
        match rule {
            Rule::Only(a, allowed) => {
                if !graph.edges.contains_key(a) {
                    out.push(format!("the rule names `{a}`, which is not in the graph"));
                }
                for d in graph.direct(a, &["normal"]) {
                    if !allowed.contains(d) {
                        out.push(format!("{a} -> {d} (only {allowed:?} are allowed)"));
                    }
                }
            }
            Rule::Never(a, banned) => {
                if !graph.edges.contains_key(a) {
                    out.push(format!("the rule names `{a}`, which is not in the graph"));
                }
                for b in banned {
                    if let Some(path) = graph.path(a, b) {
                        out.push(format!("{a} -> {b} via {}", path.join(" -> ")));
                    }
                }
            }
            Rule::NothingUses(a) => {
                for (from, edges) in &graph.edges {
                    if let Some((_, kind)) = edges.iter().find(|(d, _)| d == a) {
                        out.push(format!("{from} -> {a} ({kind}); nothing may depend on {a}"));
                    }
                }
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn graph(edges: &[(&str, &str, &str)]) -> Graph {
        let mut g = Graph::default();
        for (a, b, kind) in edges {
            g.workspace.insert(a.to_string());
            g.edges
                .entry(a.to_string())
                .or_default()
                .insert((b.to_string(), kind.to_string()));
            g.edges.entry(b.to_string()).or_default();
        }
        g
    }

    #[test]
    fn each_kind_of_rule_finds_its_arrow() {
        let g = graph(&[
            ("xtask", "codegen", "normal"),
            ("codegen", "syn", "normal"),
            ("codegen", "faer", "build"),
            ("verify", "faer", "normal"),
            ("verify", "tests", "dev"),
            ("generated", "libm", "normal"),
            ("generated", "proptest", "dev"),
        ]);
        let doc = "x\n```rules\nxtask never faer\ngenerated only libm\nnothing uses tests\n```\n";
        let rules = parse_rules(doc).unwrap();
        assert_eq!(rules.len(), 3);
        let v = check(&rules, &g);
        assert_eq!(v.len(), 2, "{v:?}");
        assert!(v[0].contains("xtask -> codegen -> faer"), "{v:?}");
        assert!(v[1].contains("verify -> tests (dev)"), "{v:?}");
        // A dev-dependency is no arrow of `only` or `never`.
        let ok = parse_rules("```rules\ngenerated only libm\nverify never tests\n```").unwrap();
        assert!(check(&ok, &g).is_empty());
    }

    #[test]
    fn unreadable_or_missing_rules_are_errors() {
        assert!(parse_rules("no block").is_err());
        assert!(parse_rules("```rules\nxtask likes faer\n```").is_err());
        assert!(parse_rules("```rules\n```").is_err());
        let g = graph(&[("a", "b", "normal")]);
        let v = check(&parse_rules("```rules\nmissing never b\n```").unwrap(), &g);
        assert_eq!(v.len(), 1);
    }

    #[test]
    fn the_committed_rules_are_readable() {
        let doc = std::fs::read_to_string(project_root().join("docs/architecture.md")).unwrap();
        assert!(parse_rules(&doc).unwrap().len() >= 5);
    }
}
