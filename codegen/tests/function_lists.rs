//! The prose lists of every function (README.md, docs/generator.md, between `<!-- functions -->`
//! and `<!-- /functions -->`) name the functions of the declarations, in the catalog's order.

use quadcable_codegen::Options;

/// The backticked names that open the list items between the markers of `file`.
fn listed(file: &str) -> Vec<String> {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("..")
        .join(file);
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{file}: {e}"));
    let start = text
        .find("<!-- functions -->")
        .unwrap_or_else(|| panic!("{file} has no `<!-- functions -->` list"));
    let end = text[start..]
        .find("<!-- /functions -->")
        .unwrap_or_else(|| panic!("{file}: the list has no `<!-- /functions -->`"));
    text[start..start + end]
        .lines()
        .filter_map(|l| l.strip_prefix("- `"))
        .filter_map(|l| l.split('`').next())
        .map(str::to_string)
        .collect()
}

#[test]
fn the_prose_lists_of_functions_are_the_declared_ones() {
    let catalog = Options::new(5)
        .catalog()
        .expect("the built-in declarations are valid");
    let declared: Vec<String> = catalog.functions.iter().map(|f| f.name.clone()).collect();
    assert!(declared.len() >= 10, "{declared:?}");
    for file in ["README.md", "docs/generator.md"] {
        assert_eq!(
            listed(file),
            declared,
            "{file} lists other functions than the specs"
        );
    }
}
