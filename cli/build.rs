//! Writes two files into `OUT_DIR` for the subjects of `quadcable verify`:
//!
//! - `committed_modules.rs`: the macros `with_f64_module!` and `for_each_module!` over the modules
//!   of `quadcable-generated`, read from the `pub mod` lines of `generated/src/lib.rs`, so that a
//!   regenerated module set needs no edit here;
//! - `<module>_capi.rs` for each of them: its C ABI wrappers, emitted by
//!   `quadcable_codegen::c_abi::emit_c_abi` exactly as `cargo xtask gen --c-header` writes them,
//!   and `c_abi_modules.rs`, which mounts them beside their modules (`src/subjects/capi.rs`);
//! - with the `faults` feature, `f32_constant_modules.rs`: two single-precision one-link modules
//!   baked with the paper's parameters, one as emitted and one with a constant written wrongly
//!   (the seeded fault `wrong_f32_constant`, `src/faults/f32_constant.rs`). The interpreter
//!   evaluates traces in `f64`, so a fault of the `f32` emission needs compiled `f32` code.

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
            catalog: quadcable_codegen::crate_lib::crate_catalog()
                .unwrap_or_else(|e| panic!("the built-in declarations: {e}")),
        })
        .unwrap_or_else(|e| panic!("emit_c_abi({name}): {e}"));
        write(&out.join(&abi.rust_file), &abi.rust);
        writeln!(
            mounts,
            "use quadcable_generated::{name};\n\
             /// The C ABI wrappers of `{name}`, as `cargo xtask gen --c-header` emits them (some\n\
             /// of its length constants are for C callers only).\n\
             #[allow(dead_code)]\n\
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
            "    c_abi_module!({name}, {name}_capi, {real}, {links}),",
            real = scalar(m),
            links = m.links
        )
        .unwrap();
    }
    mounts.push_str("];\n");
    write(&out.join("c_abi_modules.rs"), &mounts);

    if std::env::var_os("CARGO_FEATURE_FAULTS").is_some() {
        f32_constant_modules(&out);
    }
}

/// The parameters the `wrong_f32_constant` modules are baked with: the paper's example
/// (`quadcable_verify::linear::prop2::paper_params`) with one link.
const PAPER_M: f64 = 0.5;
const PAPER_J: [[f64; 3]; 3] = [
    [0.557e-2, 0.0, 0.0],
    [0.0, 0.557e-2, 0.0],
    [0.0, 0.0, 1.05e-2],
];
const PAPER_G: f64 = 9.81;
const PAPER_MI: f64 = 0.1;
const PAPER_LI: f64 = 0.1;

/// Significant digits of the wrongly written constant, as a careless port would type it.
const WRONG_DIGITS: i32 = 4;

/// Emits the one-link `f32` module baked with the paper's parameters twice: as the generator
/// emits it, and with the baked constant `1/J_11` (`= 1/J_22`, the factor of eq. (Wdot) that
/// turns the roll and pitch moments into angular accelerations) rounded to [`WRONG_DIGITS`]
/// significant digits wherever it occurs (179.53322 written 179.5, 1.9e-4 of itself).
fn f32_constant_modules(out: &std::path::Path) {
    let opts = quadcable_codegen::Options {
        scalar: ScalarType::F32,
        baked: Some(quadcable_codegen::BakedParams {
            m: PAPER_M,
            j: PAPER_J,
            g: PAPER_G,
            mi: vec![PAPER_MI],
            li: vec![PAPER_LI],
        }),
        ..quadcable_codegen::Options::new(1)
    };
    let source = quadcable_codegen::generate(&opts)
        .unwrap_or_else(|e| panic!("generating the baked f32 module: {e}"))
        .source;
    // The emitter prints an f32 constant as its shortest round-trip decimal (`{:?}`).
    let exact = format!("{:?}", (1.0 / PAPER_J[0][0]) as f32);
    let wrong = significant(1.0 / PAPER_J[0][0], WRONG_DIGITS);
    assert_ne!(exact, wrong, "rounding must change the constant");
    let (faulty, count) = replace_literal(&source, &exact, &wrong);
    let forward = source
        .split("pub fn forward_dynamics(")
        .nth(1)
        .and_then(|body| body.split("\n    }\n").next())
        .unwrap_or("");
    assert!(
        replace_literal(forward, &exact, &wrong).1 == 2,
        "1/J_11 = {exact} is not the factor of the two roll and pitch rows of forward_dynamics"
    );
    write(&out.join("links1_f32_paper.rs"), &source);
    write(&out.join("links1_f32_paper_wrong_constant.rs"), &faulty);
    let mount = format!(
        "// Written by cli/build.rs (`faults` feature): the modules of the seeded fault\n\
         // `wrong_f32_constant`.\n\n\
         /// The parameters both modules are baked with (the paper's, one link): `m`.\n\
         pub const M: f64 = {PAPER_M:?};\n\
         /// `J`, rows.\n\
         pub const J: [[f64; 3]; 3] = {PAPER_J:?};\n\
         /// `g`.\n\
         pub const G: f64 = {PAPER_G:?};\n\
         /// `m_1`.\n\
         pub const MI: [f64; 1] = [{PAPER_MI:?}];\n\
         /// `l_1`.\n\
         pub const LI: [f64; 1] = [{PAPER_LI:?}];\n\
         /// The constant `1/J_11` as emitted, as the faulty module writes it, and how often.\n\
         pub const WRONG_CONSTANT: (&str, &str, usize) = ({exact:?}, {wrong:?}, {count});\n\n\
         /// The module as the generator emits it.\n\
         #[rustfmt::skip]\n\
         #[allow(clippy::all, missing_docs)]\n\
         pub mod correct {{\n    \
         include!(concat!(env!(\"OUT_DIR\"), \"/links1_f32_paper.rs\"));\n}}\n\n\
         /// The module with `1/J_11` rounded to {WRONG_DIGITS} significant digits.\n\
         #[rustfmt::skip]\n\
         #[allow(clippy::all, missing_docs)]\n\
         pub mod wrong_constant {{\n    \
         include!(concat!(env!(\"OUT_DIR\"), \"/links1_f32_paper_wrong_constant.rs\"));\n}}\n"
    );
    write(&out.join("f32_constant_modules.rs"), &mount);
}

/// `x` rounded to `digits` significant digits, as a decimal literal (`179.5` for 179.53 and 4).
fn significant(x: f64, digits: i32) -> String {
    let decimals = (digits - 1 - x.abs().log10().floor() as i32).max(0) as usize;
    let text = format!("{x:.decimals$}");
    if text.contains('.') {
        text
    } else {
        format!("{text}.0")
    }
}

/// `text` with every literal equal to `from` (not part of a longer number or name) replaced by
/// `to`, and the number of replacements.
fn replace_literal(text: &str, from: &str, to: &str) -> (String, usize) {
    let part = |c: char| c.is_ascii_alphanumeric() || c == '.' || c == '_';
    let mut result = String::with_capacity(text.len());
    let mut count = 0;
    let mut rest = text;
    while let Some(at) = rest.find(from) {
        let before = rest[..at].chars().last().or_else(|| result.chars().last());
        let after = rest[at + from.len()..].chars().next();
        result.push_str(&rest[..at]);
        if before.is_some_and(part) || after.is_some_and(part) {
            result.push_str(from);
        } else {
            result.push_str(to);
            count += 1;
        }
        rest = &rest[at + from.len()..];
    }
    result.push_str(rest);
    (result, count)
}

/// Writes `text` to `path` unless it already holds it (keeps rebuilds quiet).
fn write(path: &std::path::Path, text: &str) {
    if std::fs::read_to_string(path).is_ok_and(|old| old == text) {
        return;
    }
    std::fs::write(path, text).unwrap_or_else(|e| panic!("cannot write {}: {e}", path.display()));
}
