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
