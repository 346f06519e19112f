//! Writes two files into `OUT_DIR` for the subjects of `quadcable verify`:
//!
//! - `committed_modules.rs`: the macros `with_f64_module!` and `for_each_module!` over the modules
//!   of `quadcable-generated`, read from the `pub mod` lines of `generated/src/lib.rs`, so that a
//!   regenerated module set needs no edit here;
//! - `<module>_capi.rs` for each of them: its C ABI wrappers, emitted by
//!   `quadcable_codegen::c_abi::emit_c_abi` exactly as `cargo xtask gen --c-header` writes them,
//!   and `c_abi_modules.rs`, which mounts them beside their modules (`src/subjects/capi.rs`).

use std::fmt::Write as _;
use std::path::PathBuf;

use quadcable_codegen::c_abi::{emit_c_abi, CAbiSpec};
use quadcable_codegen::crate_lib::ModuleSpec;
use quadcable_codegen::ScalarType;

fn main() {
    let out = PathBuf::from(std::env::var_os("OUT_DIR").expect("cargo sets OUT_DIR"));
    let manifest = PathBuf::from(std::env::var_os("CARGO_MANIFEST_DIR").expect("cargo sets it"));
    let lib = manifest.join("../generated/src/lib.rs");
    println!("cargo:rerun-if-changed={}", lib.display());
    println!("cargo:rerun-if-changed=build.rs");
    let text = std::fs::read_to_string(&lib)
        .unwrap_or_else(|e| panic!("cannot read {}: {e}", lib.display()));
    let mut modules: Vec<ModuleSpec> = text
        .lines()
        .filter_map(|l| l.trim().strip_prefix("pub mod ")?.strip_suffix(';'))
        .filter_map(ModuleSpec::from_name)
        .collect();
    modules.sort();
    assert!(
        !modules.is_empty(),
        "no `pub mod linksN;` line in {}",
        lib.display()
    );

    let scalar = |m: &ModuleSpec| match m.scalar {
        ScalarType::F32 => "f32",
        ScalarType::F64 => "f64",
    };
    let mut list = String::from(
        "// Written by cli/build.rs from the `pub mod` lines of generated/src/lib.rs.\n\n\
         /// `$body!(module)` for the committed `f64` module with `$n` links, else `$none`.\n\
         macro_rules! with_f64_module {\n    ($n:expr, $body:ident, $none:expr) => {\n        \
         match $n {\n",
    );
    for m in modules.iter().filter(|m| m.scalar == ScalarType::F64) {
        writeln!(list, "            {} => $body!({}),", m.links, m.name()).unwrap();
    }
    list.push_str(
        "            _ => $none,\n        }\n    };\n}\n\n\
         /// `$body!(module, scalar, links)` once per committed module, in one invocation.\n\
         macro_rules! for_each_module {\n    ($body:ident) => {\n        $body! {\n",
    );
    for m in &modules {
        writeln!(
            list,
            "            ({}, {}, {}),",
            m.name(),
            scalar(m),
            m.links
        )
        .unwrap();
    }
    list.push_str("        }\n    };\n}\n");
    write(&out.join("committed_modules.rs"), &list);

    let mut mounts =
        String::from("// Written by cli/build.rs: the C ABI of every committed module.\n\n");
    for m in &modules {
        let name = m.name();
        let abi = emit_c_abi(&CAbiSpec {
            module: *m,
            baked: false,
            command: format!("{} --c-header", m.command()),
        })
        .unwrap_or_else(|e| panic!("emit_c_abi({name}): {e}"));
        write(&out.join(&abi.rust_file), &abi.rust);
        writeln!(
            mounts,
            "use quadcable_generated::{name};\n\
             /// The C ABI wrappers of `{name}`, as `cargo xtask gen --c-header` emits them.\n\
             mod {name}_capi {{\n    include!(concat!(env!(\"OUT_DIR\"), \"/{file}\"));\n}}\n",
            file = abi.rust_file
        )
        .unwrap();
    }
    mounts.push_str(
        "/// Every committed module's C ABI subject.\nconst MODULES: &[GeneratedCApi] = &[\n",
    );
    for m in &modules {
        let name = m.name();
        writeln!(
            mounts,
            "    c_abi_module!({name}, {name}_capi, {real}, {links}, quadcable_{name}_forward_dynamics, \
             quadcable_{name}_jacobians, quadcable_{name}_linearize),",
            real = scalar(m),
            links = m.links
        )
        .unwrap();
    }
    mounts.push_str("];\n");
    write(&out.join("c_abi_modules.rs"), &mounts);
}

/// Writes `text` to `path` unless it already holds it (keeps rebuilds quiet).
fn write(path: &std::path::Path, text: &str) {
    if std::fs::read_to_string(path).is_ok_and(|old| old == text) {
        return;
    }
    std::fs::write(path, text).unwrap_or_else(|e| panic!("cannot write {}: {e}", path.display()));
}
