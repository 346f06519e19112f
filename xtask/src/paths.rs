//! Where things are in the workspace.

use std::path::{Path, PathBuf};

/// The workspace root (the parent of this crate's folder).
pub fn project_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .map(Path::to_path_buf)
        .unwrap_or_else(|| PathBuf::from("."))
}

/// `generated/src`, where the committed modules live.
pub fn generated_src() -> PathBuf {
    project_root().join("generated").join("src")
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The project owns its copies of the shared formats; they stay identical to the shared
    /// originals, which other tools read (`../shared` beside the checkout, as on CI).
    #[test]
    fn the_format_pages_are_the_shared_ones() {
        let shared = project_root().join("../shared/formats");
        if !shared.is_dir() {
            eprintln!("SKIPPED: no {} beside this checkout", shared.display());
            return;
        }
        for page in ["case-json.md", "trajectory-json.md"] {
            let ours = std::fs::read_to_string(project_root().join("docs").join(page)).unwrap();
            let theirs = std::fs::read_to_string(shared.join(page)).unwrap();
            assert!(
                ours == theirs,
                "docs/{page} differs from ../shared/formats/{page}"
            );
        }
    }
}
