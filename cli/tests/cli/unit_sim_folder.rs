//! The tests of `sim::folder` (`cli/src/sim/folder.rs`), through its public API.

use quadcable_cli::sim::folder::*;
use std::path::Path;

#[test]
fn a_name_is_one_plain_path_component() {
    for (name, folder) in [
        ("paper-n5", "paper-n5"),
        ("..", "scenario"),
        (".", "scenario"),
        ("", "scenario"),
        ("../../x", "x"),
        ("/etc/passwd", "etc-passwd"),
        ("a/b", "a-b"),
        ("a\\b", "a-b"),
        ("C:\\Windows", "C--Windows"),
        (".hidden", "hidden"),
        ("--out", "out"),
        ("my run (2)", "my-run--2-"),
        ("über", "ber"),
    ] {
        let got = folder_name(name);
        assert_eq!(got, folder, "{name:?}");
        let p = Path::new(&got);
        assert_eq!(p.components().count(), 1, "{name:?}");
        assert!(matches!(
            p.components().next(),
            Some(std::path::Component::Normal(_))
        ));
    }
    assert_eq!(folder_name(&"x".repeat(500)).len(), MAX_NAME);
}
