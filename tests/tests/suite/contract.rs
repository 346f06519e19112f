//! The documents and manifests against what they describe: `docs/limits.md` against the
//! constants it names, the install line of the README, the `rust-version` of every crate.

/// The limits, by the name `docs/limits.md` gives them, and their values.
fn constants() -> Vec<(&'static str, f64)> {
    vec![
        (
            "quadcable_verify::case::MAX_DOCUMENT_BYTES",
            quadcable_verify::case::MAX_DOCUMENT_BYTES as f64,
        ),
        (
            "quadcable_verify::case::MAX_LINKS",
            quadcable_verify::case::MAX_LINKS as f64,
        ),
        (
            "quadcable_verify::trajectory::MAX_SMOOTHNESS",
            quadcable_verify::trajectory::MAX_SMOOTHNESS as f64,
        ),
        (
            "quadcable_cli::flat::MAX_TIMES",
            quadcable_cli::flat::MAX_TIMES as f64,
        ),
        (
            "quadcable_sim::slack::MAX_GRID_POINTS",
            quadcable_sim::slack::MAX_GRID_POINTS as f64,
        ),
        (
            "quadcable_sim::scenario::MAX_STEPS",
            quadcable_sim::scenario::MAX_STEPS,
        ),
        (
            "quadcable_sim::scenario::MAX_RECORDS",
            quadcable_sim::scenario::MAX_RECORDS as f64,
        ),
        (
            "quadcable_sim::scenario::MAX_SNAPSHOTS",
            quadcable_sim::scenario::MAX_SNAPSHOTS as f64,
        ),
        (
            "quadcable_sim::scenario::MIN_RTOL",
            quadcable_sim::scenario::MIN_RTOL,
        ),
        (
            "quadcable_cli::sim::folder::MAX_NAME",
            quadcable_cli::sim::folder::MAX_NAME as f64,
        ),
    ]
}

#[test]
fn the_limits_page_states_every_limit_with_its_value() {
    let page = include_str!("../../../docs/limits.md");
    let rows: Vec<Vec<&str>> = page
        .lines()
        .filter(|l| l.starts_with("| ") && l.contains('`'))
        .map(|l| l.split('|').map(str::trim).collect())
        .collect();
    let constants = constants();
    assert_eq!(rows.len(), constants.len(), "one row per limit");
    for (name, value) in constants {
        let row = rows
            .iter()
            .find(|r| r.get(2) == Some(&format!("`{name}`").as_str()))
            .unwrap_or_else(|| panic!("no row for {name}"));
        let stated: f64 = row[3]
            .split_whitespace()
            .next()
            .and_then(|v| v.parse().ok())
            .unwrap_or_else(|| panic!("{name}: value {:?}", row[3]));
        assert_eq!(stated, value, "{name}");
    }
    // The generator's link limit is the format's.
    assert_eq!(
        quadcable_verify::case::MAX_LINKS,
        quadcable_codegen::MAX_LINKS
    );
}

/// Every crate of both workspaces (the root's and `firmware/`'s) states its `rust-version`.
#[test]
fn every_crate_states_its_rust_version() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("workspace root")
        .to_path_buf();
    let mut manifests = Vec::new();
    for dir in ["", "firmware", "examples"] {
        for entry in std::fs::read_dir(root.join(dir)).expect("folder").flatten() {
            let m = entry.path().join("Cargo.toml");
            if m.is_file() {
                manifests.push(m);
            }
        }
    }
    assert!(manifests.len() >= 14, "{manifests:?}");
    for m in manifests {
        let text = std::fs::read_to_string(&m).expect("manifest");
        if !text.contains("[package]") {
            continue;
        }
        assert!(
            text.lines().any(|l| l.starts_with("rust-version")),
            "{} states no rust-version",
            m.display()
        );
    }
    for ws in ["Cargo.toml", "firmware/Cargo.toml"] {
        let text = std::fs::read_to_string(root.join(ws)).expect("workspace");
        assert!(text.contains("rust-version = \"1.89\""), "{ws}");
    }
}

/// The README installs the binary with the versions the tests ran.
#[test]
fn the_readme_installs_with_the_lock_file() {
    let readme = include_str!("../../../README.md");
    assert!(readme.contains("cargo install --locked --path cli"));
    assert!(!readme.contains("cargo install --path cli"));
    assert!(readme.contains("docs/limits.md"));
}
