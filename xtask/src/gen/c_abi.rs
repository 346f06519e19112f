//! The C ABI of a module (`cargo xtask gen --c-header`, and every committed module for
//! `cargo xtask firmware`): `<module>_capi.rs` (`extern "C"` wrappers) and `quadcable_<module>.h`.

use std::path::{Path, PathBuf};

use quadcable_codegen::c_abi::{emit_c_abi, CAbiSpec};
use quadcable_codegen::crate_lib::ModuleSpec;
use quadcable_codegen::ensure_file_contents;
use quadcable_codegen::spec::Catalog;

type Error = Box<dyn std::error::Error>;

/// Writes `<module>_capi.rs` and `quadcable_<module>.h` for `spec` into `dir` (the C ABI of
/// `cargo xtask gen --c-header`); `command` is the module's own generating command.
pub fn write_c_abi(
    spec: ModuleSpec,
    baked: bool,
    command: &str,
    dir: &Path,
    catalog: Catalog,
) -> Result<(), Error> {
    for (path, lines, changed) in write_c_abi_files(spec, baked, command, dir, catalog)? {
        println!(
            "{} ({lines} lines, {})",
            path.display(),
            if changed { "written" } else { "unchanged" }
        );
    }
    Ok(())
}

/// Writes the two C ABI files; (path, lines, whether it changed) of each.
pub fn write_c_abi_files(
    spec: ModuleSpec,
    baked: bool,
    command: &str,
    dir: &Path,
    catalog: Catalog,
) -> Result<Vec<(PathBuf, usize, bool)>, Error> {
    let abi = emit_c_abi(&CAbiSpec {
        module: spec,
        baked,
        command: format!("{command} --c-header"),
        catalog,
    })?;
    let mut written = Vec::new();
    for (file, text) in [(&abi.rust_file, &abi.rust), (&abi.header_file, &abi.header)] {
        let path = dir.join(file);
        let changed = ensure_file_contents(&path, text, false, command)?;
        written.push((path, text.lines().count(), changed));
    }
    Ok(written)
}

#[cfg(test)]
mod tests {
    use super::*;
    use quadcable_codegen::ScalarType;

    #[test]
    fn c_abi_files_are_written_next_to_the_module() {
        let dir = std::env::temp_dir().join(format!("quadcable-capi-test-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let spec = ModuleSpec {
            links: 2,
            scalar: ScalarType::F32,
        };
        let catalog = quadcable_codegen::crate_lib::crate_catalog().unwrap();
        let command = "cargo xtask gen --links 2 --scalar f32";
        write_c_abi(spec, false, command, &dir, catalog).unwrap();
        let rust = std::fs::read_to_string(dir.join("links2_f32_capi.rs")).unwrap();
        let header = std::fs::read_to_string(dir.join("quadcable_links2_f32.h")).unwrap();
        assert!(rust.contains("`cargo xtask gen --links 2 --scalar f32 --c-header`"));
        assert!(header.contains("int quadcable_links2_f32_jacobians("));
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
