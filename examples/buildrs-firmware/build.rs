//! Generates the cable dynamics this firmware flies with, into OUT_DIR.
//!
//! Two variants of the same 3-link cable: `runtime` takes parameters at run time (`Model::new`),
//! `baked` folds this aircraft's parameters into constants and uses `f32` for a single-precision FPU.

use std::path::PathBuf;

use quadcable_codegen::{generate, BakedParams, Options, ScalarType};

fn main() {
    let out = PathBuf::from(std::env::var_os("OUT_DIR").expect("cargo sets OUT_DIR"));
    let runtime = Options::new(3);
    let baked = Options {
        scalar: ScalarType::F32,
        baked: Some(BakedParams {
            m: 0.755,
            j: [[0.0082, 0.0, 0.0], [0.0, 0.0082, 0.0], [0.0, 0.0, 0.0148]],
            g: 9.81,
            mi: vec![0.012, 0.012, 0.012],
            li: vec![0.5 / 3.0; 3],
        }),
        ..runtime.clone()
    };
    for (name, opts) in [("runtime.rs", runtime), ("baked.rs", baked)] {
        let module = generate(&opts).unwrap_or_else(|e| panic!("generating {name}: {e}"));
        std::fs::write(out.join(name), module.source)
            .unwrap_or_else(|e| panic!("writing {name}: {e}"));
    }
    println!("cargo:rerun-if-changed=build.rs");
}
