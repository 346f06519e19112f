//! The C ABI wrappers of the folder `QUADCABLE_CAPI_DIR`, mounted as modules (see `build.rs`):
//! `<module>` (the generated module) and `<module>_capi` (its `extern "C"` functions).
//!
//! An rlib without a panic handler, so that the static library (`quadcable-staticlib`) and the
//! no-panic proof (`quadcable-no-panic-proof`) can each bring their own.
#![no_std]
#![deny(missing_docs)]

include!(concat!(env!("OUT_DIR"), "/modules.rs"));
