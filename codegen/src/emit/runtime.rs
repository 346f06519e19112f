//! The runtime of the emitted modules: the lane types of the batch bodies (`Lanes`, `Half`), the
//! fused multiply-adds of the AVX2 and AVX-512 entry points (`Fused`, `Fma256`, `Fma512`,
//! `realign_frame`) and the paired Jacobian columns (`Pair`).
//!
//! It is ordinary Rust, in `runtime/`, written once for both scalar types: `f64.rs` and `f32.rs`
//! set `Real`, the lane counts, the lane-by-lane helpers and the x86-64 intrinsics, and mount the
//! shared files with `#[path]`. rustfmt and clippy read it through the test `tests/runtime.rs`,
//! which mounts both and checks the arithmetic. A module finds it in one of two places
//! ([`Runtime`]): inlined as a private module at the end of the file (standalone, the default: the
//! file is self-contained, for a build script's `include!`), or in the `runtime` module of the
//! crate, which [`crate_files`] writes once for all the modules of the generated crate.

use proc_macro2::TokenStream;
use quote::quote;

use super::ScalarType;
use crate::GenError;

/// Where an emitted module finds its runtime.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Runtime {
    /// The module carries its own copy, a private module at its end: one self-contained file
    /// (for `include!` from a build script's output).
    #[default]
    Inline,
    /// The module uses `crate::runtime::<scalar>`, written once per crate by
    /// [`crate::crate_lib::emit_lib`] (the generated crate).
    Crate,
}

/// The runtime sources, by file name.
const FILES: &[(&str, &str)] = &[
    ("f32.rs", include_str!("runtime/f32.rs")),
    ("f64.rs", include_str!("runtime/f64.rs")),
    ("flat_jets.rs", include_str!("runtime/flat_jets.rs")),
    ("fused.rs", include_str!("runtime/fused.rs")),
    ("lanes.rs", include_str!("runtime/lanes.rs")),
    ("pair.rs", include_str!("runtime/pair.rs")),
    ("rkmk.rs", include_str!("runtime/rkmk.rs")),
    ("sse2.rs", include_str!("runtime/sse2.rs")),
];

/// The name of the private module that holds an inlined runtime.
const INLINE_MODULE: &str = "quadcable_runtime";

/// States per batch: one AVX-512 register of lanes (8 f64, 16 f32), two AVX2 registers. Four f64
/// lanes on AVX2 reached only 0.30x the single-state time per state: eight keep two states'
/// independent work beside every operation of the dependency chain (docs/performance.md, batch
/// rows). `runtime/f64.rs` and `runtime/f32.rs` state the same counts as `LANES`.
pub(super) fn lane_count(scalar: ScalarType) -> usize {
    match scalar {
        ScalarType::F64 => 8,
        ScalarType::F32 => 16,
    }
}

fn source(file: &str) -> Result<&'static str, GenError> {
    FILES
        .iter()
        .find(|(name, _)| *name == file)
        .map(|(_, text)| *text)
        .ok_or_else(|| GenError::Internal(format!("no runtime file `{file}`")))
}

/// The file that instantiates the runtime on `scalar`.
fn scalar_file(scalar: ScalarType) -> String {
    format!("{}.rs", scalar.name())
}

/// A module mounted from another file: `#[path = "FILE"]`, maybe more attributes, then
/// `mod NAME;` (or `pub mod NAME;`).
struct Mount<'a> {
    /// Line of the `#[path]` attribute.
    path_line: usize,
    /// Line of the `mod` item.
    mod_line: usize,
    file: &'a str,
}

/// The mounts of `text`, in order.
fn mounts(text: &str) -> Result<Vec<Mount<'_>>, GenError> {
    let lines: Vec<&str> = text.lines().collect();
    let mut found = Vec::new();
    for (k, line) in lines.iter().enumerate() {
        let Some(rest) = line.trim().strip_prefix("#[path = \"") else {
            continue;
        };
        let file = rest
            .strip_suffix("\"]")
            .ok_or_else(|| GenError::Internal(format!("malformed runtime mount `{line}`")))?;
        let mod_line = (k + 1..lines.len())
            .find(|&j| !lines[j].trim_start().starts_with("#["))
            .filter(|&j| {
                let item = lines[j].trim();
                item.strip_prefix("pub ")
                    .unwrap_or(item)
                    .starts_with("mod ")
                    && item.ends_with(';')
            })
            .ok_or_else(|| GenError::Internal(format!("`{line}` mounts no `mod NAME;`")))?;
        found.push(Mount {
            path_line: k,
            mod_line,
            file,
        });
    }
    Ok(found)
}

/// Appends `text` to `out`, each non-empty line indented by `indent` spaces (the runtime has no
/// string literal that spans lines, so this changes no value).
fn push_indented(out: &mut String, text: &str, indent: usize) {
    for line in text.lines() {
        if !line.is_empty() {
            out.extend(std::iter::repeat_n(' ', indent));
            out.push_str(line);
        }
        out.push('\n');
    }
}

/// `text` with every mounted file inlined (`mod NAME { .. }`, the file's text inside), at
/// `indent`.
fn inline_mounts(out: &mut String, text: &str, indent: usize) -> Result<(), GenError> {
    let mounts = mounts(text)?;
    for (k, line) in text.lines().enumerate() {
        if mounts.iter().any(|m| m.path_line == k) {
            continue;
        }
        match mounts.iter().find(|m| m.mod_line == k) {
            Some(m) => {
                let head = line.trim_end().trim_end_matches(';');
                push_indented(out, &format!("{head} {{"), indent);
                inline_mounts(out, source(m.file)?, indent + 4)?;
                push_indented(out, "}", indent);
            }
            None => push_indented(out, line, indent),
        }
    }
    Ok(())
}

/// The runtime on `scalar` as the private module at the end of a standalone module.
pub(super) fn inline(scalar: ScalarType) -> Result<String, GenError> {
    // A comment, not a doc comment: the module's own documentation is the inner one of the
    // scalar file.
    let mut out = String::from(
        "\n// The runtime of this module: quadcable-codegen's hand-written `emit/runtime` on the \
         module's\n// scalar type (its lane types and SIMD wrappers). The modules of the \
         quadcable-generated crate\n// share one copy instead.\n",
    );
    out.push_str(&format!("mod {INLINE_MODULE} {{\n"));
    inline_mounts(&mut out, source(&scalar_file(scalar))?, 4)?;
    out.push_str("}\n");
    Ok(out)
}

/// The `use` items through which a module on `scalar` reads its runtime (with `Pair` when
/// `paired`, `flat_jets` with `jet_loops`, `rkmk` with `stage_loops`). Inlined, they may go unused: a file `include!`d into a private module re-exports
/// `Lanes` to no one, which is no fault of the file (its own unused items are dead code, which
/// such a module allows).
pub(super) fn imports(
    runtime: Runtime,
    scalar: ScalarType,
    paired: bool,
    batch: bool,
    jet_loops: bool,
    stage_loops: bool,
) -> TokenStream {
    let (path, allow) = match runtime {
        Runtime::Inline => {
            let m = quote::format_ident!("{}", INLINE_MODULE);
            (quote!(self::#m), quote!(#[allow(unused_imports)]))
        }
        Runtime::Crate => {
            let s = quote::format_ident!("{}", scalar.name());
            (quote!(crate::runtime::#s), quote!())
        }
    };
    let pair = if paired {
        quote! { #allow use #path::Pair; }
    } else {
        quote! {}
    };
    let fused = if batch {
        quote! {
            #[cfg(target_arch = "x86_64")]
            #allow
            use #path::{realign_frame, Fma256, Fma512, Fused};
        }
    } else {
        quote! {}
    };
    let jets = if jet_loops {
        quote! { #allow use #path::flat_jets; }
    } else {
        quote! {}
    };
    let stages = if stage_loops {
        quote! { #allow use #path::rkmk; }
    } else {
        quote! {}
    };
    quote! {
        #allow
        pub use #path::{Half, Lanes, HALF, LANES};
        #fused
        #pair
        #jets
        #stages
    }
}

/// The files of the crate's `runtime` module for modules on `scalars`: (path below `src/`, text),
/// each scalar file and the files it mounts, verbatim under a header.
pub fn crate_files(scalars: &[ScalarType]) -> Result<Vec<(String, String)>, GenError> {
    let mut files: Vec<String> = Vec::new();
    for &s in scalars {
        let file = scalar_file(s);
        let mounted = mounts(source(&file)?)?;
        files.extend(mounted.iter().map(|m| m.file.to_string()));
        files.push(file);
    }
    files.sort();
    files.dedup();
    files
        .into_iter()
        .map(|file| {
            let header = format!(
                "// @generated by `cargo xtask gen` (quadcable-codegen): its runtime source \
                 `{file}`, verbatim.\n// Do not edit by hand; `cargo xtask gen --check` fails \
                 when this copy is stale.\n\n"
            );
            Ok((
                format!("runtime/{file}"),
                format!("{header}{}", source(&file)?),
            ))
        })
        .collect()
}

/// The declaration of the crate's `runtime` module in `lib.rs`, for modules on `scalars`.
pub fn crate_module(scalars: &[ScalarType]) -> TokenStream {
    let mut names: Vec<&str> = scalars.iter().map(|s| s.name()).collect();
    names.sort_unstable();
    names.dedup();
    let names = names.into_iter().map(|n| quote::format_ident!("{}", n));
    quote! {
        /// The runtime the modules share (their lane types and SIMD wrappers, quadcable-codegen's
        /// hand-written `emit/runtime`), once per scalar type.
        mod runtime {
            #(pub mod #names;)*
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Inlining keeps every line of the scalar file and of each mounted file, drops only the
    /// `#[path]` attributes, and turns each `mod NAME;` into a block.
    #[test]
    fn inlining_replaces_each_mount_by_its_file() {
        for scalar in [ScalarType::F64, ScalarType::F32] {
            let text = inline(scalar).unwrap();
            assert!(!text.contains("#[path"), "{text}");
            assert!(text.contains("\n    pub mod lanes {\n"), "{text}");
            let lanes = source("lanes.rs").unwrap();
            for line in lanes.lines().filter(|l| !l.is_empty()) {
                assert!(text.contains(&format!("        {line}\n")), "{line}");
            }
            assert_eq!(text.contains("pub struct Pair"), scalar == ScalarType::F64);
            let opens = text.matches('{').count();
            assert_eq!(opens, text.matches('}').count());
        }
    }

    #[test]
    fn crate_files_are_the_sources_under_a_header() {
        let files = crate_files(&[ScalarType::F32, ScalarType::F64]).unwrap();
        let names: Vec<&str> = files.iter().map(|(p, _)| p.as_str()).collect();
        assert_eq!(
            names,
            [
                "runtime/f32.rs",
                "runtime/f64.rs",
                "runtime/flat_jets.rs",
                "runtime/fused.rs",
                "runtime/lanes.rs",
                "runtime/pair.rs",
                "runtime/rkmk.rs",
                "runtime/sse2.rs"
            ]
        );
        for (path, text) in &files {
            let file = path.trim_start_matches("runtime/");
            assert!(text.starts_with("// @generated"));
            assert!(text.ends_with(source(file).unwrap()));
        }
        // `Pair` is mounted by the f64 runtime only.
        let f32_only = crate_files(&[ScalarType::F32]).unwrap();
        assert!(f32_only.iter().all(|(p, _)| p != "runtime/pair.rs"));
    }

    #[test]
    fn a_mount_without_its_module_is_an_error() {
        assert!(mounts("#[path = \"lanes.rs\"]\nfn f() {}\n").is_err());
        let ok = mounts("#[path = \"a.rs\"]\n#[cfg(test)]\npub mod a;\n").unwrap();
        assert_eq!(
            (ok[0].path_line, ok[0].mod_line, ok[0].file),
            (0, 2, "a.rs")
        );
    }
}
