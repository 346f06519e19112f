//! The runtime's flat map on `f64`, with the square root of `runtime/f64.rs` (the lane types and
//! SIMD wrappers, which the flat map does not read, left out).

/// The scalar type.
pub type Real = f64;

/// Square root, as the emitted code calls it.
fn sqrt(x: Real) -> Real {
    libm::sqrt(x)
}

#[allow(clippy::duplicate_mod, reason = "the runtime on each scalar type")]
#[path = "../../src/emit/runtime/flat_jets.rs"]
pub mod flat_jets;
