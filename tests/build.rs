//! Emits into `OUT_DIR` the module the suite compiles besides the committed ones:
//! `links3_rolled.rs`, three links with `jacobians`, `linearize` and `flat_map` rolled
//! (`budget::Rolling::Always`, their form in the modules above 20, 18 and 22 links), which
//! `suite::jacobians` and `suite::flat_map` check against the committed unrolled `links3` and
//! against the interpreter of its own trace.

use std::path::PathBuf;

use quadcable_codegen::budget::Rolling;
use quadcable_codegen::{generate, Options};

fn main() {
    let out = PathBuf::from(std::env::var_os("OUT_DIR").expect("cargo sets OUT_DIR"));
    let opts = Options {
        rolling: Rolling::Always,
        ..Options::new(3).only(&["forward_dynamics", "jacobians", "linearize", "flat_map"])
    };
    let module = generate(&opts).unwrap_or_else(|e| panic!("generating links3_rolled: {e}"));
    let path = out.join("links3_rolled.rs");
    std::fs::write(&path, module.source)
        .unwrap_or_else(|e| panic!("writing {}: {e}", path.display()));
    println!("cargo:rerun-if-changed=build.rs");
}
