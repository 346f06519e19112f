//! Generates the cable dynamics this firmware flies with, into OUT_DIR: the two variants of
//! `functions.rs`, each with the firmware's own function `hook_load`.

use std::path::PathBuf;

use quadcable_codegen::generate;

mod functions;

fn main() {
    let out = PathBuf::from(std::env::var_os("OUT_DIR").expect("cargo sets OUT_DIR"));
    for (name, opts) in functions::variants() {
        let module = generate(&opts).unwrap_or_else(|e| panic!("generating {name}: {e}"));
        std::fs::write(out.join(name), module.source)
            .unwrap_or_else(|e| panic!("writing {name}: {e}"));
    }
    println!("cargo:rerun-if-changed=build.rs");
    println!("cargo:rerun-if-changed=functions.rs");
}
