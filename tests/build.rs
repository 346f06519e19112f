//! Emits into `OUT_DIR` the module the suite compiles besides the committed ones:
//! `links3_rolled.rs`, three links with `jacobians`, `linearize`, `flat_map`, `step` and
//! `step_jacobian` rolled (`budget::Rolling::Always`, their form in the modules above 20, 18, 22
//! and 33 links), which `suite::jacobians`, `suite::flat_map` and `suite::rolled_step` check
//! against the committed unrolled `links3` and against the interpreter of its own trace.

use std::path::PathBuf;

use quadcable_codegen::budget::Rolling;
use quadcable_codegen::{generate, Options};

fn main() {
    let out = PathBuf::from(std::env::var_os("OUT_DIR").expect("cargo sets OUT_DIR"));
    let opts = Options {
        rolling: Rolling::Always,
        ..Options::new(3).only(&[
            "forward_dynamics",
            "jacobians",
            "linearize",
            "flat_map",
            "step",
            "step_jacobian",
        ])
    };
    let module = generate(&opts).unwrap_or_else(|e| panic!("generating links3_rolled: {e}"));
    let path = out.join("links3_rolled.rs");
    std::fs::write(&path, module.source)
        .unwrap_or_else(|e| panic!("writing {}: {e}", path.display()));
    println!("cargo:rerun-if-changed=build.rs");
}
