//! Mounts the C ABI wrapper files of `QUADCABLE_CAPI_DIR` (written by `cargo xtask gen --c-header
//! --out DIR` or by `cargo xtask firmware`) as modules of this crate.
//!
//! For every `<module>_capi.rs` carrying the `// quadcable-capi:` marker line, `modules.rs` gets
//! the module itself (`<module>.rs` from the same folder when present, else
//! `quadcable_generated::<module>`) and the wrappers as its sibling, plus a `for_each_module!`
//! macro listing them for the no-panic proof.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

struct Found {
    module: String,
    baked: bool,
    wrapper: PathBuf,
    source: Option<PathBuf>,
}

fn fail(msg: String) -> ! {
    eprintln!("quadcable-capi: {msg}");
    std::process::exit(1)
}

fn marker(text: &str) -> Option<(String, bool)> {
    let line = text
        .lines()
        .take(8)
        .find_map(|l| l.strip_prefix("// quadcable-capi: "))?;
    let mut module = None;
    let mut baked = None;
    for field in line.split_whitespace() {
        match field.split_once('=') {
            Some(("module", v)) => module = Some(v.to_string()),
            Some(("params", "baked")) => baked = Some(true),
            Some(("params", "runtime")) => baked = Some(false),
            _ => {}
        }
    }
    Some((module?, baked?))
}

fn valid_ident(s: &str) -> bool {
    s.starts_with("links") && s.bytes().all(|b| b.is_ascii_alphanumeric() || b == b'_')
}

fn scan(dir: &Path) -> Vec<Found> {
    let entries = std::fs::read_dir(dir).unwrap_or_else(|e| {
        fail(format!(
            "cannot read QUADCABLE_CAPI_DIR = {}: {e}",
            dir.display()
        ))
    });
    let mut found = Vec::new();
    for entry in entries {
        let path = match entry {
            Ok(e) => e.path(),
            Err(e) => fail(format!("{}: {e}", dir.display())),
        };
        let Some(file) = path.file_name().and_then(|f| f.to_str()) else {
            continue;
        };
        let Some(stem) = file.strip_suffix("_capi.rs") else {
            continue;
        };
        let text = std::fs::read_to_string(&path)
            .unwrap_or_else(|e| fail(format!("cannot read {}: {e}", path.display())));
        let Some((module, baked)) = marker(&text) else {
            fail(format!(
                "{} has no `// quadcable-capi:` marker line; regenerate it with \
                 `cargo xtask gen --links N --c-header --out DIR`",
                path.display()
            ));
        };
        if module != stem || !valid_ident(&module) {
            fail(format!(
                "{}: the marker names module `{module}`, the file name `{stem}`",
                path.display()
            ));
        }
        let source = dir.join(format!("{module}.rs"));
        if baked && !source.is_file() {
            fail(format!(
                "{}: a baked module's wrappers need the module next to them ({})",
                path.display(),
                source.display()
            ));
        }
        found.push(Found {
            module,
            baked,
            wrapper: path.clone(),
            source: source.is_file().then_some(source),
        });
    }
    found.sort_by(|a, b| a.module.cmp(&b.module));
    found
}

fn main() {
    println!("cargo:rerun-if-env-changed=QUADCABLE_CAPI_DIR");
    println!("cargo:rerun-if-changed=build.rs");
    let Some(dir) = std::env::var_os("QUADCABLE_CAPI_DIR") else {
        fail(
            "set QUADCABLE_CAPI_DIR to a folder of C ABI files: `cargo xtask gen --links N \
             --c-header --out DIR` writes one, `cargo xtask firmware` writes one for every \
             committed module"
                .to_string(),
        );
    };
    let dir = PathBuf::from(dir);
    if dir.is_relative() {
        fail(format!(
            "QUADCABLE_CAPI_DIR = {} must be an absolute path (build scripts run in the \
             package folder)",
            dir.display()
        ));
    }
    let dir = dir
        .canonicalize()
        .unwrap_or_else(|e| fail(format!("QUADCABLE_CAPI_DIR = {}: {e}", dir.display())));
    println!("cargo:rerun-if-changed={}", dir.display());
    let found = scan(&dir);
    if found.is_empty() {
        fail(format!(
            "no `<module>_capi.rs` in QUADCABLE_CAPI_DIR = {}",
            dir.display()
        ));
    }
    let mut out = String::new();
    let mut list = String::new();
    for f in &found {
        let m = &f.module;
        let lit = |p: &Path| format!("{:?}", p.display().to_string());
        match &f.source {
            Some(src) => {
                println!("cargo:rerun-if-changed={}", src.display());
                let _ = writeln!(
                    out,
                    "/// The module `{m}` from QUADCABLE_CAPI_DIR.\n#[rustfmt::skip]\n\
                     pub mod {m} {{ include!({}); }}",
                    lit(src)
                );
            }
            None => {
                let _ = writeln!(
                    out,
                    "/// The committed module `{m}`.\npub use quadcable_generated::{m};"
                );
            }
        }
        println!("cargo:rerun-if-changed={}", f.wrapper.display());
        let _ = writeln!(
            out,
            "/// C ABI of `{m}` (`quadcable_{m}_*`).\n#[rustfmt::skip]\n\
             pub mod {m}_capi {{ include!({}); }}",
            lit(&f.wrapper)
        );
        let kind = if f.baked { "baked" } else { "runtime" };
        let _ = writeln!(
            list,
            "        $mac!({kind}, {m}, {m}_capi, quadcable_{m}_forward_dynamics, \
             quadcable_{m}_jacobians, quadcable_{m}_linearize, quadcable_{m}_flat_map, \
             quadcable_{m}_track);"
        );
    }
    let _ = write!(
        out,
        "/// Invokes `$mac!(runtime|baked, module, capi_module, fd_fn, jac_fn, lin_fn, flat_fn,\n\
         /// track_fn)` for every\n\
         /// mounted module.\n#[macro_export]\nmacro_rules! for_each_module {{\n    ($mac:ident) => {{\n\
         {list}    }};\n}}\n"
    );
    let out_dir = PathBuf::from(std::env::var_os("OUT_DIR").unwrap_or_else(|| {
        fail("OUT_DIR is not set (run through cargo)".to_string());
    }));
    let path = out_dir.join("modules.rs");
    if let Err(e) = std::fs::write(&path, out) {
        fail(format!("cannot write {}: {e}", path.display()));
    }
}
